#include "camera_math.h"

#include <algorithm>
#include <cmath>

namespace dfm::gui {
namespace {

constexpr float kOrbitRadiansPerPixel = 0.008f;
constexpr float kMaxElevation = glm::radians(89.0f);
constexpr float kZoomPerStep = 0.85f;  // one wheel notch: 15 % closer
constexpr float kMinDistance = 0.05f;
constexpr float kMinOrthoHeight = 0.01f;

glm::vec3 effective_up(const v1::Camera& c) {
  const glm::vec3 up = to_glm(c.up());
  return glm::dot(up, up) < 1e-12f ? glm::vec3(0, 1, 0) : up;
}

}  // namespace

glm::vec3 to_glm(const v1::Vec3& v) { return {v.x(), v.y(), v.z()}; }

void set_vec3(v1::Vec3* out, glm::vec3 v) {
  out->set_x(v.x);
  out->set_y(v.y);
  out->set_z(v.z);
}

CameraBasis camera_basis(const v1::Camera& camera) {
  glm::vec3 forward = to_glm(camera.target()) - to_glm(camera.eye());
  if (glm::dot(forward, forward) < 1e-20f) forward = glm::vec3(0, 0, -1);
  forward = glm::normalize(forward);
  glm::vec3 right = glm::cross(forward, effective_up(camera));
  if (glm::dot(right, right) < 1e-12f) {
    // Same rule as the server: up parallel to the view picks the least aligned world axis.
    const glm::vec3 a = std::fabs(forward.y) < 0.9f ? glm::vec3(0, 1, 0) : glm::vec3(0, 0, -1);
    right = glm::cross(forward, a);
  }
  right = glm::normalize(right);
  return {forward, right, glm::cross(right, forward)};
}

float effective_fov_y(const v1::Camera& camera) {
  return camera.fov_y() > 0.0f ? camera.fov_y() : 45.0f;
}

float effective_ortho_height(const v1::Camera& camera) {
  return camera.ortho_height() > 0.0f ? camera.ortho_height() : 6.0f;
}

bool is_fixed_direction(const v1::Camera& camera) {
  return camera.projection() == v1::Camera::ORTHOGRAPHIC;
}

bool orbit(v1::Camera* camera, float dx, float dy) {
  if (is_fixed_direction(*camera)) return false;
  const glm::vec3 target = to_glm(camera->target());
  const glm::vec3 offset = to_glm(camera->eye()) - target;
  const float distance = glm::length(offset);
  if (distance < 1e-6f) return false;
  // Spherical coordinates about the world's y axis (y is up, §3.2): azimuth in the ground
  // plane, elevation above it.
  float azimuth = std::atan2(offset.x, offset.z);
  float elevation = std::asin(std::clamp(offset.y / distance, -1.0f, 1.0f));
  azimuth -= dx * kOrbitRadiansPerPixel;
  elevation = std::clamp(elevation + dy * kOrbitRadiansPerPixel, -kMaxElevation, kMaxElevation);
  const glm::vec3 dir(std::cos(elevation) * std::sin(azimuth), std::sin(elevation),
                      std::cos(elevation) * std::cos(azimuth));
  set_vec3(camera->mutable_eye(), target + dir * distance);
  set_vec3(camera->mutable_up(), glm::vec3(0, 1, 0));
  return true;
}

float world_per_pixel(const v1::Camera& camera, int cell_height) {
  const float h = float(std::max(1, cell_height));
  if (camera.projection() == v1::Camera::ORTHOGRAPHIC) return effective_ortho_height(camera) / h;
  const float distance = glm::length(to_glm(camera.eye()) - to_glm(camera.target()));
  return 2.0f * distance * std::tan(glm::radians(effective_fov_y(camera)) * 0.5f) / h;
}

bool project_to_cell(const v1::Camera& camera, glm::vec3 p, int width, int height, glm::vec2* pixel) {
  const CameraBasis b = camera_basis(camera);
  const glm::vec3 v = p - to_glm(camera.eye());
  const float z = glm::dot(v, b.forward);
  const float aspect = float(std::max(1, width)) / float(std::max(1, height));
  glm::vec2 ndc;
  if (camera.projection() == v1::Camera::ORTHOGRAPHIC) {
    const float half_h = 0.5f * effective_ortho_height(camera);
    ndc = {glm::dot(v, b.right) / (aspect * half_h), glm::dot(v, b.up) / half_h};
  } else {
    if (z <= 1e-6f) return false;
    const float t = std::tan(glm::radians(effective_fov_y(camera)) * 0.5f);
    ndc = {glm::dot(v, b.right) / (z * aspect * t), glm::dot(v, b.up) / (z * t)};
  }
  // ndc = 2 (pixel + 0.5) / size - 1, with y up in GL's window coordinates.
  *pixel = {(ndc.x + 1.0f) * 0.5f * float(width) - 0.5f, (1.0f - ndc.y) * 0.5f * float(height) - 0.5f};
  return true;
}

glm::vec3 move_in_view_plane(const v1::Camera& camera, glm::vec3 p, glm::vec2 delta, int cell_height) {
  const CameraBasis b = camera_basis(camera);
  float s = effective_ortho_height(camera) / float(std::max(1, cell_height));
  if (camera.projection() != v1::Camera::ORTHOGRAPHIC) {
    const float z = std::max(1e-3f, glm::dot(p - to_glm(camera.eye()), b.forward));
    s = 2.0f * z * std::tan(glm::radians(effective_fov_y(camera)) * 0.5f) / float(std::max(1, cell_height));
  }
  return p + (delta.x * b.right - delta.y * b.up) * s;
}

void pan(v1::Camera* camera, float dx, float dy, int cell_height) {
  const CameraBasis b = camera_basis(*camera);
  const float s = world_per_pixel(*camera, cell_height);
  // Dragging right moves the scene right, so the camera moves left (and up for a drag down).
  const glm::vec3 delta = (-dx * b.right + dy * b.up) * s;
  set_vec3(camera->mutable_eye(), to_glm(camera->eye()) + delta);
  set_vec3(camera->mutable_target(), to_glm(camera->target()) + delta);
}

void zoom(v1::Camera* camera, float steps) {
  const float factor = std::pow(kZoomPerStep, steps);
  if (camera->projection() == v1::Camera::ORTHOGRAPHIC) {
    camera->set_ortho_height(std::max(kMinOrthoHeight, effective_ortho_height(*camera) * factor));
    return;
  }
  const glm::vec3 target = to_glm(camera->target());
  const glm::vec3 offset = to_glm(camera->eye()) - target;
  const float distance = glm::length(offset);
  if (distance < 1e-6f) return;
  const float next = std::max(kMinDistance, distance * factor);
  set_vec3(camera->mutable_eye(), target + offset * (next / distance));
}

}  // namespace dfm::gui
