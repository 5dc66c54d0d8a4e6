// Overlay geometry drawn over a viewer's ray-marched image (§5.5): the ground grid, the
// manipulators of the current mode (manipulator.h) and the orientation axes. Built here
// as plain triangles in world space, for one camera and viewport, so that it can be
// tested without GL; render/renderer.cpp rasterizes it.
#pragma once

#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include "scene/camera.h"

namespace dfm::scene {

struct OverlayVertex {
  glm::vec3 position;
  uint32_t rgba;  // R in the lowest byte
  uint32_t id;    // written to the id target
};

// One draw: triangles, with a camera and a viewport of its own (the axes inset uses a
// small corner viewport and a camera at the origin).
struct OverlayDraw {
  std::vector<OverlayVertex> triangles;  // 3 per triangle
  Camera camera;
  int viewport[4] = {0, 0, 0, 0};  // x, y (from the bottom, GL), width, height; 0 = whole
  bool depth_test = false;          // against the ray-marched depth
  float depth_bias = 0.0f;          // fraction of the depth (see overlay.frag)
  // Geometry lying on a surface with this normal (the ground grid: its plane): the bias
  // also covers how far short of that surface a ray's hit may stop, which grows as the
  // ray grazes it (overlay.frag). Zero: none.
  glm::vec3 surface_normal{0.0f};
  bool write_color = true;
  bool write_id = false;
  bool blend = false;
};

constexpr uint32_t rgba(float r, float g, float b, float a = 1.0f) {
  auto c = [](float v) { return uint32_t(v <= 0.0f ? 0.0f : v >= 1.0f ? 255.0f : v * 255.0f + 0.5f); };
  return c(r) | (c(g) << 8) | (c(b) << 16) | (c(a) << 24);
}

// World units covered by one pixel at `point` for a camera over a viewport `height`
// pixels tall: manipulators keep a constant size on screen with it.
float world_per_pixel(const Camera& camera, glm::vec3 point, int height);

// Appends a line from a to b drawn as a camera-facing quad `width_px` pixels wide.
void add_line(OverlayDraw& draw, glm::vec3 a, glm::vec3 b, float width_px, uint32_t color,
              uint32_t id, int viewport_height);
// Appends a cone (arrow head) from base centre `base` to `tip`, base radius `radius`.
void add_cone(OverlayDraw& draw, glm::vec3 base, glm::vec3 tip, float radius, uint32_t color,
              uint32_t id);
// Appends an axis-aligned cube of half size `h` at `center`.
void add_cube(OverlayDraw& draw, glm::vec3 center, float h, uint32_t color, uint32_t id);

// The plane a camera's grid lies in: the ground (x-z) for perspective cameras and cameras
// looking down; x-y for cameras looking along z (Front), y-z along x (Left).
enum class GridPlane { kXZ, kXY, kYZ };
GridPlane grid_plane(const Camera& camera);

// The ground grid for `camera`: lines every unit, brighter every fifth, fading with
// distance, depth-tested against the scene.
OverlayDraw build_grid(const Camera& camera, int width, int height);

// Orientation axes in the bottom-left corner of a width x height cell: x red, y green,
// z blue, seen in the camera's orientation.
OverlayDraw build_axes_inset(const Camera& camera, int width, int height);

}  // namespace dfm::scene
