#version 330 core
// Writes the overlay's colour and id. Depth-tested geometry (the grid) writes its depth
// with eq. 5.1 pulled toward the camera by a relative bias, so that it wins against a
// surface it lies on (a ground plane at y = 0, whose ray-marched hit stops up to epsilon
// short of the surface) and loses against anything in front of it.
in vec4 v_color;
flat in uint v_id;
in float v_depth;
uniform int u_orthographic;
uniform float u_near;
uniform float u_far;
uniform float u_depth_bias;  // fraction of the depth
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
  gl_FragDepth = window_depth(max(v_depth * (1.0 - u_depth_bias), u_near));
}
