#include "render/image_io.h"

#include <fstream>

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
