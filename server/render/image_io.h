// PNG encoding and decoding through stb (stb_image_write / stb_image). 8-bit RGB or
// RGBA, rows top to bottom.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace dfm::render {

struct Image {
  int width = 0;
  int height = 0;
  int channels = 0;           // 3 or 4
  std::vector<uint8_t> pixels;  // width * height * channels, top row first
};

// Encodes to PNG in memory; empty on failure.
std::vector<uint8_t> encode_png(const Image& image);
// Writes a PNG file; false with a reason in *error.
bool write_png(const std::string& path, const Image& image, std::string* error);
// Reads a PNG (or any format stb_image reads) as RGB; false with a reason in *error.
bool read_image_rgb(const std::string& path, Image* image, std::string* error);

}  // namespace dfm::render
