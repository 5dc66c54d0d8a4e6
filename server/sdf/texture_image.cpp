#include "sdf/texture_image.h"

#include <cmath>

namespace dfm::sdf {

float texel_luminance(const uint8_t* rgba) {
  return (0.2126f * float(rgba[0]) + 0.7152f * float(rgba[1]) + 0.0722f * float(rgba[2])) / 255.0f;
}

void compute_luminance_step(TextureImage& image) {
  const int n = TextureImage::kLayerSize;
  std::vector<float> lum(size_t(n) * n);
  for (size_t i = 0; i < lum.size(); ++i) lum[i] = texel_luminance(&image.rgba[4 * i]);
  float step = 0.0f;
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      const float v = lum[size_t(y) * n + x];
      // wrap-around neighbours too: GL_REPEAT filters across the edges
      step = std::fmax(step, std::fabs(v - lum[size_t(y) * n + (x + 1) % n]));
      step = std::fmax(step, std::fabs(v - lum[size_t((y + 1) % n) * n + x]));
    }
  image.max_luminance_step = step;
}

namespace {

// GL's texel selection for GL_LINEAR (OpenGL 4.5 §8.14.2): u = s * size - 1/2, the two
// texels floor(u) and floor(u) + 1 wrapped, weight fract(u).
void linear_taps(float s, int size, int* i0, int* i1, float* w) {
  const float u = s * float(size) - 0.5f;
  const float f = std::floor(u);
  *w = u - f;
  const long long i = static_cast<long long>(f);
  const long long m = size;
  *i0 = int(((i % m) + m) % m);
  *i1 = int((((i + 1) % m) + m) % m);
}

}  // namespace

glm::vec4 sample_texture(const TextureImage& image, glm::vec2 st) {
  const int n = TextureImage::kLayerSize;
  if (!std::isfinite(st.x) || !std::isfinite(st.y)) return glm::vec4(0.0f);
  // Reduce first: large coordinates keep their fraction exactly.
  st -= glm::floor(st);
  int x0, x1, y0, y1;
  float wx, wy;
  linear_taps(st.x, n, &x0, &x1, &wx);
  linear_taps(st.y, n, &y0, &y1, &wy);
  auto texel = [&](int x, int y) {
    const uint8_t* t = &image.rgba[(size_t(y) * n + x) * 4];
    return glm::vec4(t[0], t[1], t[2], t[3]) / 255.0f;
  };
  return glm::mix(glm::mix(texel(x0, y0), texel(x1, y0), wx), glm::mix(texel(x0, y1), texel(x1, y1), wx), wy);
}

float sample_luminance(const TextureImage& image, glm::vec2 st) {
  const glm::vec4 c = sample_texture(image, st);
  return 0.2126f * c.r + 0.7152f * c.g + 0.0722f * c.b;
}

}  // namespace dfm::sdf
