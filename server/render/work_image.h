// The colour map of the work image (Fig. 4.14, §5.3.2), the same as raymarch.frag's
// work_image_color(): f = steps / max_steps, linear, through black (f = 0), blue (0.2),
// cyan (0.4), green (0.6), yellow (0.8) and red (1), each channel a linear ramp between
// neighbouring stops. The shader writes it without display gamma, so an 8-bit pixel maps
// back to f within 0.2 / 255 (a step count within one step up to max_steps = 1275).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>

#include <glm/glm.hpp>

namespace dfm::render {

// The colour of f in [0, 1] (clamped), channels in [0, 1].
inline glm::vec3 work_image_color(float f) {
  const float s = std::clamp(f, 0.0f, 1.0f) * 5.0f;
  if (s < 1.0f) return {0.0f, 0.0f, s};
  if (s < 2.0f) return {0.0f, s - 1.0f, 1.0f};
  if (s < 3.0f) return {0.0f, 1.0f, 3.0f - s};
  if (s < 4.0f) return {s - 3.0f, 1.0f, 0.0f};
  return {1.0f, 5.0f - s, 0.0f};
}

struct WorkImageSample {
  float fraction = 0;  // steps / max_steps
  float error = 0;     // distance of the pixel from the map, in 8-bit units (0 on the map)
};

// Inverts the map for an 8-bit pixel: the f whose colour lies nearest, and how far off the
// map the pixel is (a pixel of another mode, or of an overlay, lies far off it).
inline WorkImageSample work_image_fraction(uint8_t r, uint8_t g, uint8_t b) {
  const glm::vec3 c(r, g, b);
  WorkImageSample best{0.0f, 1e30f};
  constexpr int kSamples = 5 * 255;  // every 8-bit level of every segment
  for (int i = 0; i <= kSamples; ++i) {
    const float f = float(i) / float(kSamples);
    const float e = glm::length(work_image_color(f) * 255.0f - c);
    if (e < best.error) best = {f, e};
  }
  return best;
}

}  // namespace dfm::render
