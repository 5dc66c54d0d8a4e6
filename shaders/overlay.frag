#version 330 core
// Writes the overlay's colour and id. Depth-tested geometry (the grid) writes its depth
// with eq. 5.1 pulled toward the camera by a relative bias, so that it wins against a
// surface it lies on (a ground plane at y = 0) and loses against anything in front of it.
// A ray-marched hit stops where the field is below epsilon, which along a ray meeting
// the surface at a grazing angle a is up to epsilon / sin(a) short of it: geometry on a
// surface of known normal is pulled forward by that much too (twice, for the normal's
// estimate), else a ground-grid line near the camera at a low angle broke into dashes.
in vec4 v_color;
flat in uint v_id;
in float v_depth;
in vec3 v_world;
uniform int u_orthographic;
uniform float u_near;
uniform float u_far;
uniform float u_depth_bias;  // fraction of the depth
uniform vec3 u_surface_normal;  // zero: not on a surface
uniform float u_march_epsilon;
uniform vec3 u_eye;
uniform vec3 u_forward;
layout(location = 0) out vec4 o_color;
layout(location = 1) out uint o_id;
float window_depth(float z) {
  float n = u_near, f = u_far;
  float ndc = (u_orthographic == 1) ? (2.0 * z - f - n) / (f - n)
                                    : (f + n) / (f - n) + (1.0 / z) * (-2.0 * f * n / (f - n));  // eq. 5.1
  return clamp(0.5 * ndc + 0.5, 0.0, 1.0);
}
void main() {
  o_color = v_color;
  o_id = v_id;
  float pull = v_depth * u_depth_bias;
  if (dot(u_surface_normal, u_surface_normal) > 0.0) {
    vec3 ray = u_orthographic == 1 ? u_forward : normalize(v_world - u_eye);
    float grazing = max(abs(dot(ray, u_surface_normal)), 0.02);
    pull += 2.0 * u_march_epsilon / grazing * abs(dot(ray, u_forward));  // along the ray, as depth
  }
  gl_FragDepth = window_depth(max(v_depth - pull, u_near));
}
