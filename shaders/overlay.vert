#version 330 core
// Overlay geometry (grid, manipulators, orientation axes) rasterized over the ray-marched
// image (§5.5). Positions are world space; colours RGBA8; ids the id target's value.
layout(location = 0) in vec3 a_position;
layout(location = 1) in vec4 a_color;
layout(location = 2) in uint a_id;
uniform mat4 u_view;
uniform mat4 u_projection;
out vec4 v_color;
flat out uint v_id;
out float v_depth;  // z = p·v − c·v, the distance from the image plane (§5.5)
out vec3 v_world;
void main() {
  v_world = a_position;
  vec4 eye = u_view * vec4(a_position, 1.0);
  v_depth = -eye.z;
  v_color = a_color;
  v_id = a_id;
  gl_Position = u_projection * eye;
}
