// A viewer's camera (DESIGN.md "Coordinates"; §5.3, §5.5): eye, target, up and vertical
// field of view, or an orthographic view of a given height for the Front, Left and Top
// cameras. The same numbers drive ray generation in the shader and the projection of
// rasterized overlays, so depth (eq. 5.1) agrees between the two.
#pragma once

#include <glm/glm.hpp>

namespace dfm::scene {

enum class Projection { kPerspective, kOrthographic };

struct Camera {
  glm::vec3 eye{0.0f, 2.0f, 8.0f};
  glm::vec3 target{0.0f, 0.5f, 0.0f};
  glm::vec3 up{0.0f, 1.0f, 0.0f};
  float fov_y_degrees = 45.0f;  // perspective
  float ortho_height = 6.0f;    // orthographic: world units from bottom to top of the view
  Projection projection = Projection::kPerspective;
  float near_plane = 0.05f;
  float far_plane = 200.0f;
};

struct CameraBasis {
  glm::vec3 forward;  // v, unit, from eye toward target
  glm::vec3 right;    // unit
  glm::vec3 up;       // unit, orthogonal to forward and right
};

// Orthonormal basis; an up vector parallel to the view direction is replaced by a
// perpendicular one rather than producing NaNs.
CameraBasis camera_basis(const Camera& camera);

// z = p·v − c·v: the distance of `point` from the image plane through the eye (§5.5).
float camera_space_depth(const Camera& camera, glm::vec3 point);

// Window depth in [0, 1] of a camera-space depth z, as OpenGL's depth range maps it:
// eq. 5.1 for perspective, the linear glOrtho mapping for orthographic cameras.
float window_depth(const Camera& camera, float z);

// Inverse of window_depth: the camera-space depth z of a window depth in [0, 1).
float depth_from_window(const Camera& camera, float window);

struct Ray {
  glm::vec3 origin;
  glm::vec3 direction;  // unit
};
// The primary ray through the centre of pixel (x, y) of a width x height image, rows
// counted from the top, exactly as the ray-marching shader generates it.
Ray pixel_ray(const Camera& camera, float x, float y, int width, int height);

// View and projection matrices matching the ray generation (for rasterized overlays).
glm::mat4 view_matrix(const Camera& camera);
glm::mat4 projection_matrix(const Camera& camera, float aspect);

// Framing (FrameSelection, the F key): how much room a framed ball leaves around it, as a
// factor on its radius (1 would touch the view's edges).
constexpr float kFrameMargin = 1.25f;
// Balls smaller than this (a point, an empty or degenerate bound) are framed at this radius.
constexpr float kMinFrameRadius = 0.25f;

// `camera` moved to frame the ball of `radius` about `center` in a view of `aspect`
// (width / height): it looks at the centre along the direction it looked before (the up
// vector, fov and projection kept), from the distance (perspective) or with the view
// height (orthographic) at which the ball, seen from its centre's direction, covers
// 1 / kFrameMargin of the narrower side of the view. An orthographic eye keeps its distance to the target unless that would put
// it inside the ball. A non-finite or too small radius counts as kMinFrameRadius; an aspect
// that is not positive and finite counts as 1; a non-finite centre leaves the camera
// unchanged. Near and far planes are not changed.
Camera frame_ball(const Camera& camera, glm::vec3 center, float radius, float aspect);

}  // namespace dfm::scene
