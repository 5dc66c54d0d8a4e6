// Client-side camera control (thesis §5.2.1 "Interaction Tasks", §5.3.1): orbit around the
// centre of interest, pan, zoom. The GUI changes its copy of a viewer's camera with these
// functions and sends the result with UpdateViewer; the server only renders what it gets.
// The basis and pixel conventions are those of dfm.proto's Camera (the server's
// scene/camera.h), restated here because the client depends on the proto alone.
#pragma once

#include <glm/glm.hpp>

#include "dfm.pb.h"

namespace dfm::gui {

glm::vec3 to_glm(const v1::Vec3& v);
void set_vec3(v1::Vec3* out, glm::vec3 v);

struct CameraBasis {
  glm::vec3 forward;  // unit, eye toward target
  glm::vec3 right;    // unit
  glm::vec3 up;       // unit, orthogonal to both
};
CameraBasis camera_basis(const v1::Camera& camera);

// The proto's documented defaults for unset fields (up (0,1,0), fov 45°, ortho height 6).
float effective_fov_y(const v1::Camera& camera);
float effective_ortho_height(const v1::Camera& camera);

// The Front, Left and Top cameras (and any orthographic one) have a fixed direction: they
// pan and zoom but never orbit (§5.3.1).
bool is_fixed_direction(const v1::Camera& camera);

// Turns the eye around the target: `dx`, `dy` in pixels of mouse motion (right, down).
// The elevation stays within ±89° of the horizon so the view never flips over the pole;
// the distance to the target is kept. A fixed-direction camera is left unchanged (false).
bool orbit(v1::Camera* camera, float dx, float dy);

// Moves eye and target together in the view plane so that the scene follows the mouse at
// the depth of the target: `dx`, `dy` pixels of motion in a layout cell `cell_height`
// pixels high.
void pan(v1::Camera* camera, float dx, float dy, int cell_height);

// Wheel zoom: `steps` > 0 zooms in. Perspective cameras move the eye toward the target
// (never closer than 0.05); orthographic ones shrink the visible height instead.
void zoom(v1::Camera* camera, float steps);

// World units covered by one pixel at the target's depth (pan speed, tests).
float world_per_pixel(const v1::Camera& camera, int cell_height);

// Where world point `p` shows in a layout cell `width` x `height` pixels (origin top-left,
// pixel centres at .5 as the server's ray marcher casts its rays: raymarch.frag); false
// when `p` is not in front of the camera.
bool project_to_cell(const v1::Camera& camera, glm::vec3 p, int width, int height, glm::vec2* pixel);

// `p` moved in the view plane through it so that it follows the cursor: `delta` pixels
// (right, down) in a cell `cell_height` pixels high, at p's depth (a light gizmo's drag).
glm::vec3 move_in_view_plane(const v1::Camera& camera, glm::vec3 p, glm::vec2 delta, int cell_height);

}  // namespace dfm::gui
