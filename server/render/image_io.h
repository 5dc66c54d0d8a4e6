// Image encoding and decoding: PNG through stb (stb_image_write / stb_image), JPEG through
// libjpeg-turbo's TurboJPEG API. 8-bit RGB or RGBA, rows top to bottom.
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
// Encodes to baseline JPEG at `quality` (1-100) with 4:2:0 chroma subsampling, or 4:4:4
// at quality 90 and above; empty with a reason in *error on failure. Alpha is dropped.
std::vector<uint8_t> encode_jpeg(const Image& image, int quality, std::string* error);
// Decodes a JPEG to RGB; false with a reason in *error.
bool decode_jpeg(const std::vector<uint8_t>& jpeg, Image* image, std::string* error);

// Writes a PNG file; false with a reason in *error.
bool write_png(const std::string& path, const Image& image, std::string* error);
// Reads a PNG (or any format stb_image reads) as RGB; false with a reason in *error.
bool read_image_rgb(const std::string& path, Image* image, std::string* error);

}  // namespace dfm::render
