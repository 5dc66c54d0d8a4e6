// Distance analysis (§5.10): sample points of a slice plane and the transfer functions
// that turn its distances into colours. Pure; the server evaluates the points with the CPU
// evaluator, the same distance function the renderer runs.
#pragma once

#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include "scene/overlay.h"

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

// Samples a side of the slice plane drawn in the 3D view (its spec's width and height).
constexpr int kSliceOverlaySamples = 65;

// Vertex positions of the drawn plane, row-major from the +v edge: unlike slice_points
// (pixel centres) they include the plane's edges and corners.
std::vector<glm::vec3> slice_vertex_points(const SliceSpec& spec);

// The slice plane in a 3D view: a grid of kSliceOverlaySamples² vertices coloured by the
// transfer function from `distances` (of slice_vertex_points(spec)), translucent and depth-tested, with a white outline.
OverlayDraw build_slice_overlay(const SliceSpec& spec, const std::vector<float>& distances,
                                const Camera& camera, int width, int height);

}  // namespace dfm::scene
