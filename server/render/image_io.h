// Image encoding and decoding: PNG through stb (stb_image_write / stb_image), JPEG through
// libjpeg-turbo's TurboJPEG API. 8-bit RGB or RGBA, rows top to bottom.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "scene/status.h"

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
// at quality 90 and above; fails with a reason. Alpha is dropped.
scene::Result<std::vector<uint8_t>> encode_jpeg(const Image& image, int quality);
// Decodes a JPEG to RGB; fails with a reason.
scene::Result<Image> decode_jpeg(const std::vector<uint8_t>& jpeg);

// Writes a PNG file; fails with a reason.
scene::Status write_png(const std::string& path, const Image& image);
// Reads a PNG (or any format stb_image reads) as RGB; fails with a reason.
scene::Result<Image> read_image_rgb(const std::string& path);

// How a frame's pixels travel (dfm.proto Encoding).
enum class ImageEncoding {
  kJpeg,    // encode_jpeg at the given quality; TurboJPEG reads the RGBA directly
  kPng,     // encode_png of the RGB (alpha dropped)
  kRawRgb,  // the RGB bytes, width * height * 3, top row first
};

// Encodes an RGBA frame (width * height * 4 bytes, top row first; alpha is dropped in
// every encoding). `jpeg_quality` is used by kJpeg only. Fails with a reason.
scene::Result<std::vector<uint8_t>> encode_rgba(const std::vector<uint8_t>& rgba, int width,
                                                int height, ImageEncoding encoding,
                                                int jpeg_quality);

}  // namespace dfm::render
