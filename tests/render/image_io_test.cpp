// PNG and JPEG encoding (render/image_io.h): round trips, a frame's RGBA in each wire
// encoding (encode_rgba), and refusals of bad input.
#include <cmath>
#include <cstdlib>
#include <fstream>

#include <gtest/gtest.h>

#include "render/image_io.h"
#include "render/status_test_util.h"

namespace dfm::render {
namespace {

// A smooth gradient with a sharp-edged square: JPEG-friendly and easy to check.
Image test_image(int w, int h, int channels) {
  Image img{w, h, channels, std::vector<uint8_t>(size_t(w) * size_t(h) * size_t(channels))};
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      uint8_t* p = &img.pixels[(size_t(y) * size_t(w) + size_t(x)) * size_t(channels)];
      const bool square = x > w / 4 && x < w / 2 && y > h / 4 && y < h / 2;
      p[0] = uint8_t(255 * x / (w - 1));
      p[1] = uint8_t(255 * y / (h - 1));
      p[2] = square ? 255 : 40;
      if (channels == 4) p[3] = 255;
    }
  return img;
}

double mean_abs_rgb(const Image& a, const Image& b) {
  double sum = 0;
  for (size_t i = 0, j = 0; i < a.pixels.size(); i += size_t(a.channels), j += size_t(b.channels))
    for (size_t c = 0; c < 3; ++c) sum += std::abs(int(a.pixels[i + c]) - int(b.pixels[j + c]));
  return sum / (double(a.width) * a.height * 3);
}

TEST(ImageIo, PngRoundTripIsExact) {
  const Image img = test_image(67, 41, 3);
  const std::string path = std::string(DFM_TEST_OUTPUT_DIR) + "/roundtrip.png";
  ASSERT_TRUE(testing::succeeded(write_png(path, img)));
  const scene::Result<Image> back = read_image_rgb(path);
  ASSERT_TRUE(testing::succeeded(back));
  EXPECT_EQ(back.value().width, 67);
  EXPECT_EQ(back.value().height, 41);
  EXPECT_EQ(back.value().pixels, img.pixels);
}

TEST(ImageIo, JpegRoundTripIsCloseAndQualityTradesSize) {
  for (int channels : {3, 4}) {
    const Image img = test_image(160, 120, channels);
    const scene::Result<std::vector<uint8_t>> high = encode_jpeg(img, 95);
    ASSERT_TRUE(testing::succeeded(high));
    const scene::Result<std::vector<uint8_t>> low = encode_jpeg(img, 40);
    ASSERT_TRUE(testing::succeeded(low));
    EXPECT_LT(low.value().size(), high.value().size());
    EXPECT_LT(high.value().size(), img.pixels.size() / 4);  // it compresses
    scene::Result<Image> back = decode_jpeg(high.value());
    ASSERT_TRUE(testing::succeeded(back));
    ASSERT_EQ(back.value().width, 160);
    ASSERT_EQ(back.value().height, 120);
    EXPECT_LT(mean_abs_rgb(img, back.value()), 2.0);
    back = decode_jpeg(low.value());
    ASSERT_TRUE(testing::succeeded(back));
    EXPECT_LT(mean_abs_rgb(img, back.value()), 6.0);
    EXPECT_GT(mean_abs_rgb(img, back.value()), 0.1);  // lossy: it really is the low-quality stream
  }
}

// A failure whose message contains `needle`.
template <typename T>
::testing::AssertionResult fails_with(const scene::Result<T>& r, const std::string& needle) {
  if (r.ok()) return ::testing::AssertionFailure() << "succeeded";
  if (r.status().message().find(needle) == std::string::npos)
    return ::testing::AssertionFailure() << "message: " << r.status().message();
  return ::testing::AssertionSuccess();
}

TEST(ImageIo, BadInputIsRefusedWithAReason) {
  Image img = test_image(8, 8, 3);
  EXPECT_TRUE(fails_with(encode_jpeg(img, 0), "quality"));
  EXPECT_TRUE(fails_with(encode_jpeg(img, 101), "quality"));
  img.pixels.pop_back();
  EXPECT_TRUE(fails_with(encode_jpeg(img, 80), "RGB"));
  EXPECT_TRUE(encode_png(img).empty());
  EXPECT_TRUE(fails_with(decode_jpeg({0x12, 0x34, 0x56}), "JPEG"));
  const std::string junk = std::string(DFM_TEST_OUTPUT_DIR) + "/junk.png";
  std::ofstream(junk) << "not an image";
  EXPECT_TRUE(fails_with(read_image_rgb(junk), junk));
  const std::string missing = std::string(DFM_TEST_OUTPUT_DIR) + "/no_such_dir/out.png";
  const scene::Status unwritable = write_png(missing, test_image(4, 4, 3));
  ASSERT_FALSE(unwritable.ok());
  EXPECT_NE(unwritable.message().find(missing), std::string::npos) << unwritable.message();
}

// encode_rgba: a frame's RGBA as each wire encoding. Every one drops alpha and keeps the
// colours: raw exactly, PNG exactly (after decoding), JPEG closely.
TEST(ImageIo, EncodesRgbaFramesInEveryEncoding) {
  const Image rgba = test_image(96, 64, 4);
  Image rgb = test_image(96, 64, 3);
  // An alpha that is not 255 must not leak into the colours.
  std::vector<uint8_t> frame = rgba.pixels;
  for (size_t i = 3; i < frame.size(); i += 4) frame[i] = uint8_t(i % 251);

  const scene::Result<std::vector<uint8_t>> raw = encode_rgba(frame, 96, 64, ImageEncoding::kRawRgb, 80);
  ASSERT_TRUE(testing::succeeded(raw));
  EXPECT_EQ(raw.value(), rgb.pixels);

  const scene::Result<std::vector<uint8_t>> png = encode_rgba(frame, 96, 64, ImageEncoding::kPng, 80);
  ASSERT_TRUE(testing::succeeded(png));
  const std::string path = std::string(DFM_TEST_OUTPUT_DIR) + "/encode_rgba.png";
  std::ofstream(path, std::ios::binary)
      .write(reinterpret_cast<const char*>(png.value().data()), std::streamsize(png.value().size()));
  const scene::Result<Image> png_back = read_image_rgb(path);
  ASSERT_TRUE(testing::succeeded(png_back));
  EXPECT_EQ(png_back.value().pixels, rgb.pixels);

  const scene::Result<std::vector<uint8_t>> jpeg = encode_rgba(frame, 96, 64, ImageEncoding::kJpeg, 95);
  ASSERT_TRUE(testing::succeeded(jpeg));
  const scene::Result<Image> jpeg_back = decode_jpeg(jpeg.value());
  ASSERT_TRUE(testing::succeeded(jpeg_back));
  ASSERT_EQ(jpeg_back.value().width, 96);
  ASSERT_EQ(jpeg_back.value().height, 64);
  EXPECT_LT(mean_abs_rgb(rgb, jpeg_back.value()), 2.0);
  // The quality reaches the encoder: a lower one gives a smaller stream.
  const scene::Result<std::vector<uint8_t>> low = encode_rgba(frame, 96, 64, ImageEncoding::kJpeg, 30);
  ASSERT_TRUE(testing::succeeded(low));
  EXPECT_LT(low.value().size(), jpeg.value().size());
}

TEST(ImageIo, EncodeRgbaRefusesBadFrames) {
  const std::vector<uint8_t> frame(size_t(8) * 8 * 4, 128);
  for (ImageEncoding e : {ImageEncoding::kJpeg, ImageEncoding::kPng, ImageEncoding::kRawRgb}) {
    EXPECT_TRUE(fails_with(encode_rgba(frame, 8, 9, e, 80), "RGB"));  // too few bytes
    EXPECT_TRUE(fails_with(encode_rgba(frame, 0, 8, e, 80), "RGB"));
    EXPECT_TRUE(fails_with(encode_rgba({}, 8, 8, e, 80), "RGB"));
  }
  EXPECT_TRUE(fails_with(encode_rgba(frame, 8, 8, ImageEncoding::kJpeg, 0), "quality"));
  // The quality is only the JPEG's.
  EXPECT_TRUE(testing::succeeded(encode_rgba(frame, 8, 8, ImageEncoding::kPng, 0)));
}

}  // namespace
}  // namespace dfm::render
