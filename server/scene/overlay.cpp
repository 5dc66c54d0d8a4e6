#include "scene/overlay.h"

#include <algorithm>
#include <cmath>

namespace dfm::scene {

float world_per_pixel(const Camera& camera, glm::vec3 point, int height) {
  const float h = float(std::max(height, 1));
  if (camera.projection == Projection::kOrthographic) return camera.ortho_height / h;
  const float z = std::max(camera_space_depth(camera, point), camera.near_plane);
  return 2.0f * z * std::tan(glm::radians(camera.fov_y_degrees) * 0.5f) / h;
}

namespace {

void tri(OverlayDraw& d, glm::vec3 a, glm::vec3 b, glm::vec3 c, uint32_t color, uint32_t id) {
  d.triangles.push_back({a, color, id});
  d.triangles.push_back({b, color, id});
  d.triangles.push_back({c, color, id});
}

// Any unit vector perpendicular to v.
glm::vec3 perpendicular(glm::vec3 v) {
  const glm::vec3 other = std::abs(v.x) < 0.9f ? glm::vec3(1, 0, 0) : glm::vec3(0, 1, 0);
  return glm::normalize(glm::cross(v, other));
}

}  // namespace

void add_line(OverlayDraw& draw, glm::vec3 a, glm::vec3 b, float width_px, uint32_t color,
              uint32_t id, int viewport_height) {
  const Camera& cam = draw.camera;
  const CameraBasis basis = camera_basis(cam);
  const glm::vec3 dir = b - a;
  if (glm::dot(dir, dir) < 1e-20f) return;
  // Offset across the line, in the plane facing the camera; each end gets its own width so
  // that lines running into the distance keep their pixel width.
  auto side_at = [&](glm::vec3 p) {
    const glm::vec3 view = cam.projection == Projection::kOrthographic ? basis.forward
                                                                       : glm::normalize(p - cam.eye);
    glm::vec3 side = glm::cross(dir, view);
    const float len = glm::length(side);
    side = len > 1e-12f ? side / len : perpendicular(dir);
    return side * (0.5f * width_px * world_per_pixel(cam, p, viewport_height));
  };
  const glm::vec3 sa = side_at(a), sb = side_at(b);
  tri(draw, a - sa, a + sa, b + sb, color, id);
  tri(draw, a - sa, b + sb, b - sb, color, id);
}

void add_cone(OverlayDraw& draw, glm::vec3 base, glm::vec3 tip, float radius, uint32_t color,
              uint32_t id) {
  const glm::vec3 axis = glm::normalize(tip - base);
  const glm::vec3 u = perpendicular(axis), v = glm::cross(axis, u);
  constexpr int kSegments = 16;
  for (int i = 0; i < kSegments; ++i) {
    const float a0 = 6.2831853f * float(i) / kSegments, a1 = 6.2831853f * float(i + 1) / kSegments;
    const glm::vec3 p0 = base + radius * (std::cos(a0) * u + std::sin(a0) * v);
    const glm::vec3 p1 = base + radius * (std::cos(a1) * u + std::sin(a1) * v);
    tri(draw, p0, p1, tip, color, id);
    tri(draw, p1, p0, base, color, id);
  }
}

void add_cube(OverlayDraw& draw, glm::vec3 c, float h, uint32_t color, uint32_t id) {
  const glm::vec3 corner[8] = {c + glm::vec3(-h, -h, -h), c + glm::vec3(h, -h, -h),
                               c + glm::vec3(h, h, -h),   c + glm::vec3(-h, h, -h),
                               c + glm::vec3(-h, -h, h),  c + glm::vec3(h, -h, h),
                               c + glm::vec3(h, h, h),    c + glm::vec3(-h, h, h)};
  const int faces[6][4] = {{0, 1, 2, 3}, {4, 5, 6, 7}, {0, 1, 5, 4},
                           {2, 3, 7, 6}, {1, 2, 6, 5}, {0, 3, 7, 4}};
  for (const auto& f : faces) {
    tri(draw, corner[f[0]], corner[f[1]], corner[f[2]], color, id);
    tri(draw, corner[f[0]], corner[f[2]], corner[f[3]], color, id);
  }
}

GridPlane grid_plane(const Camera& camera) {
  const glm::vec3 f = camera_basis(camera).forward;
  if (camera.projection == Projection::kPerspective) return GridPlane::kXZ;
  const glm::vec3 a = glm::abs(f);
  if (a.z >= a.x && a.z >= a.y) return GridPlane::kXY;
  if (a.x >= a.y) return GridPlane::kYZ;
  return GridPlane::kXZ;
}

OverlayDraw build_grid(const Camera& camera, int width, int height) {
  OverlayDraw d;
  d.camera = camera;
  d.depth_test = true;
  d.depth_bias = 0.002f;
  d.blend = true;
  const GridPlane plane = grid_plane(camera);
  d.surface_normal = plane == GridPlane::kXZ ? glm::vec3(0, 1, 0) : plane == GridPlane::kXY ? glm::vec3(0, 0, 1) : glm::vec3(1, 0, 0);
  auto point = [plane](float u, float v) {
    switch (plane) {
      case GridPlane::kXZ: return glm::vec3(u, 0, v);
      case GridPlane::kXY: return glm::vec3(u, v, 0);
      case GridPlane::kYZ: return glm::vec3(0, u, v);
    }
    return glm::vec3(u, 0, v);
  };
  constexpr int kExtent = 20;
  for (int i = -kExtent; i <= kExtent; ++i) {
    const bool major = i % 5 == 0;
    const bool axis = i == 0;
    const uint32_t color = axis ? rgba(0.25f, 0.25f, 0.28f, 0.75f)
                           : major ? rgba(0.30f, 0.30f, 0.33f, 0.45f)
                                   : rgba(0.35f, 0.35f, 0.38f, 0.25f);
    const float w = axis ? 1.6f : major ? 1.2f : 1.0f;
    // Lines in pieces, so that the far ends do not stretch one quad across the view.
    for (int k = -kExtent; k < kExtent; k += 2) {
      add_line(d, point(float(i), float(k)), point(float(i), float(k + 2)), w, color, 0, height);
      add_line(d, point(float(k), float(i)), point(float(k + 2), float(i)), w, color, 0, height);
    }
  }
  (void)width;
  return d;
}

OverlayDraw build_axes_inset(const Camera& camera, int width, int height) {
  OverlayDraw d;
  const int size = std::max(24, std::min({72, width / 4, height / 4}));
  d.viewport[0] = 6;
  d.viewport[1] = 6;
  d.viewport[2] = size;
  d.viewport[3] = size;
  const CameraBasis b = camera_basis(camera);
  d.camera.projection = Projection::kOrthographic;
  d.camera.ortho_height = 2.6f;
  d.camera.eye = -b.forward * 5.0f;
  d.camera.target = glm::vec3(0.0f);
  d.camera.up = b.up;
  d.camera.near_plane = 0.1f;
  d.camera.far_plane = 20.0f;
  const glm::vec3 axes[3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  const uint32_t colors[3] = {rgba(0.90f, 0.20f, 0.20f), rgba(0.25f, 0.80f, 0.25f),
                              rgba(0.25f, 0.45f, 0.95f)};
  for (int i = 0; i < 3; ++i) {
    add_line(d, glm::vec3(0.0f), axes[i] * 0.8f, 3.0f, colors[i], 0, size);
    add_cone(d, axes[i] * 0.8f, axes[i] * 1.1f, 0.12f, colors[i], 0);
  }
  return d;
}

}  // namespace dfm::scene
