#include "scene/image_asset.h"

#include <algorithm>
#include <memory>
#include <vector>

#include <stb_image.h>
#include <stb_image_resize.h>
#include <turbojpeg.h>

namespace dfm::scene {
namespace {

struct Decoded {
  int width = 0, height = 0;
  std::vector<uint8_t> rgba;  // top row first
};

std::string limit_text() {
  return "images are PNG or JPEG files of at most " + std::to_string(kMaxImageFileBytes >> 20) +
         " MiB and " + std::to_string(kMaxImageSide) + " pixels on a side";
}

Status check_side(int w, int h) {
  if (w < 1 || h < 1 || w > kMaxImageSide || h > kMaxImageSide)
    return Status::invalid("the image is " + std::to_string(w) + " x " + std::to_string(h) +
                           " pixels; " + limit_text());
  return {};
}

Result<Decoded> decode_png(std::string_view bytes) {
  const auto* data = reinterpret_cast<const stbi_uc*>(bytes.data());
  const int size = int(bytes.size());
  int w = 0, h = 0, n = 0;
  // The header first: the size check runs before any pixel memory is taken.
  if (!stbi_info_from_memory(data, size, &w, &h, &n))
    return Status::invalid(std::string("damaged PNG file: ") +
                           (stbi_failure_reason() ? stbi_failure_reason() : "unreadable header"));
  if (Status s = check_side(w, h); !s.ok()) return s;
  stbi_uc* pixels = stbi_load_from_memory(data, size, &w, &h, &n, 4);
  if (!pixels)
    return Status::invalid(std::string("damaged PNG file: ") +
                           (stbi_failure_reason() ? stbi_failure_reason() : "unreadable"));
  Decoded d{w, h, std::vector<uint8_t>(pixels, pixels + size_t(w) * h * 4)};
  stbi_image_free(pixels);
  return d;
}

Result<Decoded> decode_jpeg(std::string_view bytes) {
  tjhandle handle = tjInitDecompress();
  if (!handle) return Status::invalid("libjpeg-turbo could not start a decoder");
  auto* data = reinterpret_cast<const unsigned char*>(bytes.data());
  const unsigned long size = static_cast<unsigned long>(bytes.size());
  int w = 0, h = 0, subsampling = 0, colorspace = 0;
  if (tjDecompressHeader3(handle, data, size, &w, &h, &subsampling, &colorspace) != 0 || w < 1 || h < 1) {
    std::string why = w < 1 || h < 1 ? "no frame header" : tjGetErrorStr2(handle);
    tjDestroy(handle);
    return Status::invalid("damaged JPEG file: " + why);
  }
  if (Status s = check_side(w, h); !s.ok()) {
    tjDestroy(handle);
    return s;
  }
  Decoded d{w, h, std::vector<uint8_t>(size_t(w) * h * 4)};
  const int r = tjDecompress2(handle, data, size, d.rgba.data(), w, w * 4, h, TJPF_RGBA, 0);
  // A warning (a truncated scan that still decoded) is an error here: the file is damaged.
  const bool failed = r != 0;
  std::string why = failed ? tjGetErrorStr2(handle) : "";
  tjDestroy(handle);
  if (failed) return Status::invalid("damaged JPEG file: " + why);
  return d;
}

// Resampled to the layer square (sRGB-aware, so edges do not darken; clamping at the
// borders, since only some maps wrap: longitude does, latitude does not), flipped so row 0
// is the bottom (t = 0).
std::shared_ptr<sdf::TextureImage> to_layer(const Decoded& d) {
  const int n = sdf::TextureImage::kLayerSize;
  auto layer = std::make_shared<sdf::TextureImage>();
  std::vector<uint8_t> resized(size_t(n) * n * 4);
  stbir_resize_uint8_srgb_edgemode(d.rgba.data(), d.width, d.height, 0, resized.data(), n, n, 0, 4, 3,
                                   0, STBIR_EDGE_CLAMP);
  layer->rgba.resize(resized.size());
  const size_t row = size_t(n) * 4;
  for (int y = 0; y < n; ++y)
    std::copy_n(&resized[size_t(n - 1 - y) * row], row, &layer->rgba[size_t(y) * row]);
  sdf::compute_luminance_step(*layer);
  return layer;
}

}  // namespace

std::string sniff_image_format(std::string_view b) {
  static const char kPng[] = "\x89PNG\r\n\x1a\n";
  if (b.size() >= 8 && b.substr(0, 8) == std::string_view(kPng, 8)) return "png";
  if (b.size() >= 3 && uint8_t(b[0]) == 0xFF && uint8_t(b[1]) == 0xD8 && uint8_t(b[2]) == 0xFF) return "jpeg";
  return "";
}

Result<Asset> decode_image_asset(std::string_view bytes, std::string name) {
  if (bytes.empty()) return Status::invalid("the image file is empty; " + limit_text());
  if (bytes.size() > kMaxImageFileBytes)
    return Status::invalid("the image file has " + std::to_string(bytes.size()) + " bytes; " + limit_text());
  const std::string format = sniff_image_format(bytes);
  if (format.empty()) return Status::invalid("not a PNG or JPEG image; " + limit_text());
  Result<Decoded> d = format == "png" ? decode_png(bytes) : decode_jpeg(bytes);
  if (!d.ok()) return d.status();
  Asset a;
  a.kind = AssetKind::kImage;
  a.name = name.empty() ? "Image" : std::move(name);
  a.format = format;
  a.width = d.value().width;
  a.height = d.value().height;
  a.encoded = std::make_shared<const std::string>(bytes);
  a.image = to_layer(d.value());
  if (Status s = validate_asset(a); !s.ok()) return s;
  return a;
}

std::vector<uint8_t> image_thumbnail(const sdf::TextureImage& image, int max_size, int* side) {
  const int n = sdf::TextureImage::kLayerSize;
  int factor = 1;
  while (max_size > 0 && n / factor > max_size && factor < n) factor *= 2;
  const int m = n / factor;
  *side = m;
  std::vector<uint8_t> out(size_t(m) * m * 4);
  for (int y = 0; y < m; ++y)
    for (int x = 0; x < m; ++x)
      for (int c = 0; c < 4; ++c) {
        unsigned sum = 0;
        for (int j = 0; j < factor; ++j)
          for (int i = 0; i < factor; ++i)
            sum += image.rgba[((size_t(y) * factor + j) * n + size_t(x) * factor + i) * 4 + c];
        // layer row 0 is the bottom; thumbnails are top row first
        out[((size_t(m - 1 - y)) * m + x) * 4 + c] = uint8_t(sum / unsigned(factor * factor));
      }
  return out;
}

}  // namespace dfm::scene
