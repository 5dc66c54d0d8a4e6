#include "render/image_io.h"

#include <fstream>

#include <turbojpeg.h>

#include <stb_image.h>
#include <stb_image_write.h>

namespace dfm::render {
namespace {

using scene::Result;
using scene::Status;

void append(void* context, void* data, int size) {
  auto* out = static_cast<std::vector<uint8_t>*>(context);
  const auto* bytes = static_cast<const uint8_t*>(data);
  out->insert(out->end(), bytes, bytes + size);
}

bool well_formed(const uint8_t* pixels, size_t size, int width, int height, int channels) {
  return pixels != nullptr && width > 0 && height > 0 && (channels == 3 || channels == 4) &&
         size == size_t(width) * size_t(height) * size_t(channels);
}

// encode_jpeg on pixels held elsewhere, so an RGBA frame is encoded without a copy.
Result<std::vector<uint8_t>> jpeg_from(const uint8_t* pixels, size_t size, int width, int height,
                                       int channels, int quality) {
  if (!well_formed(pixels, size, width, height, channels)) {
    return Status::invalid("not an 8-bit RGB or RGBA image");
  }
  if (quality < 1 || quality > 100) {
    return Status::invalid("JPEG quality must be in [1, 100], got " + std::to_string(quality));
  }
  tjhandle handle = tjInitCompress();
  if (!handle) return Status::precondition(std::string("tjInitCompress: ") + tjGetErrorStr2(nullptr));
  unsigned char* out = nullptr;
  unsigned long out_size = 0;
  const int format = channels == 4 ? TJPF_RGBA : TJPF_RGB;
  const int subsampling = quality >= 90 ? TJSAMP_444 : TJSAMP_420;
  const int rc = tjCompress2(handle, pixels, width, width * channels, height, format, &out,
                             &out_size, subsampling, quality, TJFLAG_FASTDCT);
  Result<std::vector<uint8_t>> jpeg = std::vector<uint8_t>();
  if (rc == 0) {
    jpeg.value().assign(out, out + out_size);
  } else {
    jpeg = Status::precondition(std::string("tjCompress2: ") + tjGetErrorStr2(handle));
  }
  tjFree(out);
  tjDestroy(handle);
  return jpeg;
}

std::vector<uint8_t> rgba_to_rgb(const std::vector<uint8_t>& rgba) {
  std::vector<uint8_t> rgb(rgba.size() / 4 * 3);
  for (size_t i = 0, j = 0; i + 3 < rgba.size(); i += 4, j += 3) {
    rgb[j] = rgba[i];
    rgb[j + 1] = rgba[i + 1];
    rgb[j + 2] = rgba[i + 2];
  }
  return rgb;
}

}  // namespace

std::vector<uint8_t> encode_png(const Image& image) {
  std::vector<uint8_t> out;
  if (!well_formed(image.pixels.data(), image.pixels.size(), image.width, image.height,
                   image.channels))
    return out;
  if (!stbi_write_png_to_func(append, &out, image.width, image.height, image.channels,
                              image.pixels.data(), image.width * image.channels))
    out.clear();
  return out;
}

Result<std::vector<uint8_t>> encode_jpeg(const Image& image, int quality) {
  return jpeg_from(image.pixels.data(), image.pixels.size(), image.width, image.height,
                   image.channels, quality);
}

Result<Image> decode_jpeg(const std::vector<uint8_t>& jpeg) {
  tjhandle handle = tjInitDecompress();
  if (!handle) return Status::precondition(std::string("tjInitDecompress: ") + tjGetErrorStr2(nullptr));
  Image image;
  int w = 0, h = 0, subsampling = 0, colorspace = 0;
  bool ok = tjDecompressHeader3(handle, jpeg.data(), jpeg.size(), &w, &h, &subsampling, &colorspace) == 0;
  if (ok) {
    image.width = w;
    image.height = h;
    image.channels = 3;
    image.pixels.assign(size_t(w) * size_t(h) * 3, 0);
    ok = tjDecompress2(handle, jpeg.data(), jpeg.size(), image.pixels.data(), w, w * 3, h, TJPF_RGB, 0) == 0;
  }
  Result<Image> result = ok ? Result<Image>(std::move(image))
                            : Result<Image>(Status::invalid(std::string("not a readable JPEG: ") +
                                                            tjGetErrorStr2(handle)));
  tjDestroy(handle);
  return result;
}

Status write_png(const std::string& path, const Image& image) {
  const std::vector<uint8_t> png = encode_png(image);
  if (png.empty()) {
    return Status::invalid("could not encode a " + std::to_string(image.width) + "x" +
                           std::to_string(image.height) + " image with " +
                           std::to_string(image.channels) + " channels as PNG");
  }
  std::ofstream f(path, std::ios::binary);
  f.write(reinterpret_cast<const char*>(png.data()), std::streamsize(png.size()));
  if (!f) return Status::precondition("could not write " + path);
  return {};
}

Result<Image> read_image_rgb(const std::string& path) {
  int w = 0, h = 0, n = 0;
  unsigned char* data = stbi_load(path.c_str(), &w, &h, &n, 3);
  if (!data) {
    return Status::invalid("could not read image " + path + ": " +
                           (stbi_failure_reason() ? stbi_failure_reason() : "unknown error"));
  }
  Image image;
  image.width = w;
  image.height = h;
  image.channels = 3;
  image.pixels.assign(data, data + size_t(w) * size_t(h) * 3);
  stbi_image_free(data);
  return image;
}

Result<std::vector<uint8_t>> encode_rgba(const std::vector<uint8_t>& rgba, int width, int height,
                                         ImageEncoding encoding, int jpeg_quality) {
  if (!well_formed(rgba.data(), rgba.size(), width, height, 4)) {
    return Status::invalid("not an 8-bit RGB or RGBA image");
  }
  switch (encoding) {
    case ImageEncoding::kJpeg:
      return jpeg_from(rgba.data(), rgba.size(), width, height, 4, jpeg_quality);
    case ImageEncoding::kPng: {
      std::vector<uint8_t> png = encode_png(Image{width, height, 3, rgba_to_rgb(rgba)});
      if (png.empty()) return Status::precondition("PNG encoding failed");
      return png;
    }
    case ImageEncoding::kRawRgb:
      return rgba_to_rgb(rgba);
  }
  return Status::invalid("unknown image encoding " + std::to_string(int(encoding)));
}

}  // namespace dfm::render
