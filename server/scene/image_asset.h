// Image assets (§5.9.2, §5.9.3): PNG or JPEG files that clients upload for colour
// textures, displacement maps and environments. Decoding validates everything a file
// could get wrong (not an image, damaged, too large) before anything is stored; the
// decoded image is resampled to the texture-array layer the renderer and the CPU
// evaluator sample (sdf/texture_image.h). PNG through stb_image, JPEG through
// libjpeg-turbo; no GL.
#pragma once

#include <string>
#include <string_view>

#include "scene/assets.h"
#include "scene/status.h"

namespace dfm::scene {

// "png", "jpeg", or "" when the bytes start like neither.
std::string sniff_image_format(std::string_view bytes);

// An image asset (kind kImage, id 0) from a file's bytes: INVALID_ARGUMENT naming the
// problem when they are not a PNG or JPEG, are damaged, exceed kMaxImageFileBytes or
// kMaxImageSide. An empty name becomes "Image".
Result<Asset> decode_image_asset(std::string_view bytes, std::string name);

// The texture layer as an 8-bit RGBA image, top row first, reduced (box filter) so its
// longer side is at most max_size (0: the whole layer): thumbnails.
std::vector<uint8_t> image_thumbnail(const sdf::TextureImage& image, int max_size, int* side);

}  // namespace dfm::scene
