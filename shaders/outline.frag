#version 330 core
// The selection outline (§5.6): yellow where the id target changes between the selected
// object and anything else, in a 3x3 neighbourhood, so the line is two pixels wide (one
// on each side of the edge). Ids at or above u_handle_base + 1 are manipulator handles,
// drawn over the object: neither inside nor outside, so no outline runs along them.
uniform usampler2D u_ids;
uniform uint u_selected;
uniform uint u_handle_base;
layout(location = 0) out vec4 o_color;

bool is_handle(uint id) { return id > u_handle_base; }

void main() {
  ivec2 size = textureSize(u_ids, 0);
  ivec2 p = ivec2(gl_FragCoord.xy);
  uint id = texelFetch(u_ids, p, 0).r;
  if (is_handle(id)) discard;
  bool inside = id == u_selected;
  for (int dy = -1; dy <= 1; ++dy) {
    for (int dx = -1; dx <= 1; ++dx) {
      ivec2 q = p + ivec2(dx, dy);
      if (any(lessThan(q, ivec2(0))) || any(greaterThanEqual(q, size))) continue;
      uint other = texelFetch(u_ids, q, 0).r;
      if (is_handle(other)) continue;
      if ((other == u_selected) != inside) {
        o_color = vec4(1.0, 221.0 / 255.0, 0.0, 1.0);
        return;
      }
    }
  }
  discard;
}
