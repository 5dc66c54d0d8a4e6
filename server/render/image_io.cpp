#include "render/image_io.h"

#include <fstream>

#include <turbojpeg.h>

#include <stb_image.h>
#include <stb_image_write.h>

namespace dfm::render {
namespace {

void append(void* context, void* data, int size) {
  auto* out = static_cast<std::vector<uint8_t>*>(context);
  const auto* bytes = static_cast<const uint8_t*>(data);
  out->insert(out->end(), bytes, bytes + size);
}

}  // namespace

std::vector<uint8_t> encode_png(const Image& image) {
  std::vector<uint8_t> out;
  if (image.width <= 0 || image.height <= 0 || (image.channels != 3 && image.channels != 4) ||
      image.pixels.size() != size_t(image.width) * size_t(image.height) * size_t(image.channels))
    return out;
  if (!stbi_write_png_to_func(append, &out, image.width, image.height, image.channels,
                              image.pixels.data(), image.width * image.channels))
    out.clear();
  return out;
}

std::vector<uint8_t> encode_jpeg(const Image& image, int quality, std::string* error) {
  if (image.width <= 0 || image.height <= 0 || (image.channels != 3 && image.channels != 4) ||
      image.pixels.size() != size_t(image.width) * size_t(image.height) * size_t(image.channels)) {
    *error = "not an 8-bit RGB or RGBA image";
    return {};
  }
  if (quality < 1 || quality > 100) {
    *error = "JPEG quality must be in [1, 100], got " + std::to_string(quality);
    return {};
  }
  tjhandle handle = tjInitCompress();
  if (!handle) {
    *error = std::string("tjInitCompress: ") + tjGetErrorStr2(nullptr);
    return {};
  }
  unsigned char* out = nullptr;
  unsigned long size = 0;
  const int format = image.channels == 4 ? TJPF_RGBA : TJPF_RGB;
  const int subsampling = quality >= 90 ? TJSAMP_444 : TJSAMP_420;
  const int rc = tjCompress2(handle, image.pixels.data(), image.width, image.width * image.channels,
                             image.height, format, &out, &size, subsampling, quality, TJFLAG_FASTDCT);
  std::vector<uint8_t> jpeg;
  if (rc == 0) {
    jpeg.assign(out, out + size);
  } else {
    *error = std::string("tjCompress2: ") + tjGetErrorStr2(handle);
  }
  tjFree(out);
  tjDestroy(handle);
  return jpeg;
}

bool decode_jpeg(const std::vector<uint8_t>& jpeg, Image* image, std::string* error) {
  tjhandle handle = tjInitDecompress();
  if (!handle) {
    *error = std::string("tjInitDecompress: ") + tjGetErrorStr2(nullptr);
    return false;
  }
  int w = 0, h = 0, subsampling = 0, colorspace = 0;
  bool ok = tjDecompressHeader3(handle, jpeg.data(), jpeg.size(), &w, &h, &subsampling, &colorspace) == 0;
  if (ok) {
    image->width = w;
    image->height = h;
    image->channels = 3;
    image->pixels.assign(size_t(w) * size_t(h) * 3, 0);
    ok = tjDecompress2(handle, jpeg.data(), jpeg.size(), image->pixels.data(), w, w * 3, h, TJPF_RGB, 0) == 0;
  }
  if (!ok) *error = std::string("not a readable JPEG: ") + tjGetErrorStr2(handle);
  tjDestroy(handle);
  return ok;
}

bool write_png(const std::string& path, const Image& image, std::string* error) {
  const std::vector<uint8_t> png = encode_png(image);
  if (png.empty()) {
    *error = "could not encode a " + std::to_string(image.width) + "x" + std::to_string(image.height) +
             " image with " + std::to_string(image.channels) + " channels as PNG";
    return false;
  }
  std::ofstream f(path, std::ios::binary);
  f.write(reinterpret_cast<const char*>(png.data()), std::streamsize(png.size()));
  if (!f) {
    *error = "could not write " + path;
    return false;
  }
  return true;
}

bool read_image_rgb(const std::string& path, Image* image, std::string* error) {
  int w = 0, h = 0, n = 0;
  unsigned char* data = stbi_load(path.c_str(), &w, &h, &n, 3);
  if (!data) {
    *error = "could not read image " + path + ": " + (stbi_failure_reason() ? stbi_failure_reason() : "unknown error");
    return false;
  }
  image->width = w;
  image->height = h;
  image->channels = 3;
  image->pixels.assign(data, data + size_t(w) * size_t(h) * 3);
  stbi_image_free(data);
  return true;
}

}  // namespace dfm::render
