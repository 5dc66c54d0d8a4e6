#include "scene/camera.h"

#include <algorithm>
#include <cmath>

#include <glm/gtc/matrix_transform.hpp>

namespace dfm::scene {

CameraBasis camera_basis(const Camera& camera) {
  glm::vec3 forward = camera.target - camera.eye;
  if (glm::dot(forward, forward) < 1e-20f) forward = glm::vec3(0, 0, -1);
  forward = glm::normalize(forward);
  glm::vec3 up = camera.up;
  glm::vec3 right = glm::cross(forward, up);
  if (glm::dot(right, right) < 1e-12f) {
    // Up parallel to the view: pick the world axis least aligned with it.
    const glm::vec3 a = std::fabs(forward.y) < 0.9f ? glm::vec3(0, 1, 0) : glm::vec3(0, 0, -1);
    right = glm::cross(forward, a);
  }
  right = glm::normalize(right);
  return {forward, right, glm::cross(right, forward)};
}

float camera_space_depth(const Camera& camera, glm::vec3 point) {
  const glm::vec3 v = camera_basis(camera).forward;
  return glm::dot(point, v) - glm::dot(camera.eye, v);
}

float window_depth(const Camera& camera, float z) {
  const float n = camera.near_plane, f = camera.far_plane;
  float ndc;
  if (camera.projection == Projection::kPerspective) {
    ndc = (f + n) / (f - n) + (1.0f / z) * (-2.0f * f * n / (f - n));  // eq. 5.1
  } else {
    ndc = (2.0f * z - f - n) / (f - n);
  }
  return 0.5f * ndc + 0.5f;
}

float depth_from_window(const Camera& camera, float window) {
  const float n = camera.near_plane, f = camera.far_plane;
  const float ndc = 2.0f * window - 1.0f;
  if (camera.projection == Projection::kPerspective) {
    return (-2.0f * f * n / (f - n)) / (ndc - (f + n) / (f - n));  // eq. 5.1 solved for z
  }
  return 0.5f * (ndc * (f - n) + f + n);
}

Ray pixel_ray(const Camera& camera, float x, float y, int width, int height) {
  const CameraBasis b = camera_basis(camera);
  const glm::vec2 ndc(2.0f * (x + 0.5f) / float(width) - 1.0f,
                      1.0f - 2.0f * (y + 0.5f) / float(height));
  const float aspect = float(width) / float(height);
  if (camera.projection == Projection::kOrthographic) {
    const float half_h = 0.5f * camera.ortho_height;
    return {camera.eye + b.right * (ndc.x * aspect * half_h) + b.up * (ndc.y * half_h), b.forward};
  }
  const float t = std::tan(glm::radians(camera.fov_y_degrees) * 0.5f);
  return {camera.eye, glm::normalize(b.forward + b.right * (ndc.x * aspect * t) + b.up * (ndc.y * t))};
}

glm::mat4 view_matrix(const Camera& camera) {
  const CameraBasis b = camera_basis(camera);
  return glm::lookAt(camera.eye, camera.eye + b.forward, b.up);
}

glm::mat4 projection_matrix(const Camera& camera, float aspect) {
  if (camera.projection == Projection::kPerspective)
    return glm::perspective(glm::radians(camera.fov_y_degrees), aspect, camera.near_plane,
                            camera.far_plane);
  const float h = 0.5f * camera.ortho_height, w = h * aspect;
  return glm::ortho(-w, w, -h, h, camera.near_plane, camera.far_plane);
}

Camera frame_ball(const Camera& camera, glm::vec3 center, float radius, float aspect) {
  if (!std::isfinite(center.x) || !std::isfinite(center.y) || !std::isfinite(center.z)) {
    return camera;
  }
  if (!(std::isfinite(radius) && radius >= kMinFrameRadius)) radius = kMinFrameRadius;
  if (!(std::isfinite(aspect) && aspect > 0.0f)) aspect = 1.0f;
  const float room = radius * kFrameMargin;  // the radius the view must hold
  Camera out = camera;
  const glm::vec3 forward = camera_basis(camera).forward;
  float distance;
  if (camera.projection == Projection::kOrthographic) {
    // The view is ortho_height tall and aspect * ortho_height wide.
    out.ortho_height = 2.0f * room / std::min(1.0f, aspect);
    distance = std::max(glm::length(camera.target - camera.eye), 2.0f * room);
  } else {
    // A ball at distance d is seen under the half-angle a = asin(r / d) and covers
    // tan(a) / tan(half fov) of the view's half-width: make that 1 / kFrameMargin on the
    // narrower side.
    const float tan_v = std::tan(glm::radians(camera.fov_y_degrees) * 0.5f);
    const float half_angle = std::atan(tan_v * std::min(1.0f, aspect) / kFrameMargin);
    // At very wide angles that is barely more than the radius: keep the ball's near side
    // beyond the near plane.
    distance = std::max(radius / std::sin(half_angle), radius + 2.0f * camera.near_plane);
  }
  out.eye = center - forward * distance;
  out.target = center;
  return out;
}

}  // namespace dfm::scene
