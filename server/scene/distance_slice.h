// Distance analysis (§5.10): sample points of a slice plane and the transfer functions
// that turn its distances into colours. Pure; the server evaluates the points with the CPU
// evaluator, the same distance function the renderer runs.
#pragma once

#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

namespace dfm::scene {

enum class SliceTransfer { kNone, kIsocontours, kInsideOutside, kStepped };

struct SliceSpec {
  glm::vec3 origin{0.0f};
  glm::vec3 u{1, 0, 0};  // half extents (dfm.proto SliceRequest)
  glm::vec3 v{0, 1, 0};
  int width = 256;
  int height = 256;
  SliceTransfer transfer = SliceTransfer::kNone;
  float contour_spacing = 0.25f;
  float range = 2.0f;
};

// Sample positions, row-major, top row (+v) first.
std::vector<glm::vec3> slice_points(const SliceSpec& spec);

// The colour (RGB, 0-255) of one distance under the spec's transfer function.
glm::u8vec3 slice_color(const SliceSpec& spec, float distance);

// RGB image (width * height * 3) of the distances.
std::vector<uint8_t> slice_image(const SliceSpec& spec, const std::vector<float>& distances);

}  // namespace dfm::scene
