// An image texture as the renderer samples it (§5.9.2, §5.9.3): one layer of the GPU's
// texture array (render/image_textures.h), a fixed kLayerSize square of 8-bit RGBA with
// row 0 at the bottom (t = 0), sampled with wrap-around and bilinear filtering exactly as
// GL_REPEAT and GL_LINEAR do. The CPU evaluator samples displacement maps through
// sample_texture, so CPU and GPU displace alike. GLM only.
#pragma once

#include <cstdint>
#include <vector>

#include "sdf/glsl.h"

namespace dfm::sdf {

struct TextureImage {
  // Every image is resampled to this square on load: a texture array has one layer size,
  // and s and t cover the image once whatever its aspect (§5.9.2's atlases did the same
  // with two sizes).
  static constexpr int kLayerSize = 1024;
  std::vector<uint8_t> rgba;  // kLayerSize^2 texels, x fastest, row 0 at the bottom
  // The largest difference of luminance (texture_luminance, in [0, 1]) between two
  // texels that share an edge: bilinear filtering changes luminance by at most this per
  // texel, which bounds a displacement map's slope (scene/flatten.cpp).
  float max_luminance_step = 0.0f;

  size_t byte_size() const { return rgba.size(); }
  bool valid() const { return rgba.size() == size_t(kLayerSize) * kLayerSize * 4; }
};

// Luminance of 8-bit RGB as stored (Rec. 709 weights on the encoded values): a
// displacement map's height in [0, 1], the same in GLSL (shaders/sdf/materials.glsl).
float texel_luminance(const uint8_t* rgba);

// Sets max_luminance_step from the texels.
void compute_luminance_step(TextureImage& image);

// GL_LINEAR with GL_REPEAT at texture coordinates `st`: RGBA in [0, 1].
glm::vec4 sample_texture(const TextureImage& image, glm::vec2 st);
// The luminance of sample_texture.
float sample_luminance(const TextureImage& image, glm::vec2 st);

}  // namespace dfm::sdf
