// PNG and JPEG encoding (render/image_io.h): round trips and refusals of bad input.
#include <cmath>
#include <cstdlib>
#include <fstream>

#include <gtest/gtest.h>

#include "render/image_io.h"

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
  std::string error;
  ASSERT_TRUE(write_png(path, img, &error)) << error;
  Image back;
  ASSERT_TRUE(read_image_rgb(path, &back, &error)) << error;
  EXPECT_EQ(back.width, 67);
  EXPECT_EQ(back.height, 41);
  EXPECT_EQ(back.pixels, img.pixels);
}

TEST(ImageIo, JpegRoundTripIsCloseAndQualityTradesSize) {
  for (int channels : {3, 4}) {
    const Image img = test_image(160, 120, channels);
    std::string error;
    const std::vector<uint8_t> high = encode_jpeg(img, 95, &error);
    ASSERT_FALSE(high.empty()) << error;
    const std::vector<uint8_t> low = encode_jpeg(img, 40, &error);
    ASSERT_FALSE(low.empty()) << error;
    EXPECT_LT(low.size(), high.size());
    EXPECT_LT(high.size(), img.pixels.size() / 4);  // it compresses
    Image back;
    ASSERT_TRUE(decode_jpeg(high, &back, &error)) << error;
    ASSERT_EQ(back.width, 160);
    ASSERT_EQ(back.height, 120);
    EXPECT_LT(mean_abs_rgb(img, back), 2.0);
    ASSERT_TRUE(decode_jpeg(low, &back, &error)) << error;
    EXPECT_LT(mean_abs_rgb(img, back), 6.0);
    EXPECT_GT(mean_abs_rgb(img, back), 0.1);  // lossy: it really is the low-quality stream
  }
}

TEST(ImageIo, BadInputIsRefusedWithAReason) {
  std::string error;
  Image img = test_image(8, 8, 3);
  EXPECT_TRUE(encode_jpeg(img, 0, &error).empty());
  EXPECT_NE(error.find("quality"), std::string::npos);
  EXPECT_TRUE(encode_jpeg(img, 101, &error).empty());
  img.pixels.pop_back();
  EXPECT_TRUE(encode_jpeg(img, 80, &error).empty());
  EXPECT_NE(error.find("RGB"), std::string::npos);
  EXPECT_TRUE(encode_png(img).empty());
  Image out;
  EXPECT_FALSE(decode_jpeg({0x12, 0x34, 0x56}, &out, &error));
  EXPECT_NE(error.find("JPEG"), std::string::npos);
  const std::string junk = std::string(DFM_TEST_OUTPUT_DIR) + "/junk.png";
  std::ofstream(junk) << "not an image";
  EXPECT_FALSE(read_image_rgb(junk, &out, &error));
  EXPECT_NE(error.find(junk), std::string::npos);
}

}  // namespace
}  // namespace dfm::render
