// The demo scene (scene/demo_scene.cpp) written by hand: the same primitives, placements
// and colours as literals, for bench/frame_bench.cpp. It is assembled with the same
// library and the same frame code (shaders/raymarch.frag: lights, shadows, AO, step
// limits) as the generated shader, so the two differ only in how the distance function
// was written: the ratio of their frame times is the cost of generation.
const vec3 dfm_hand_colors[6] = vec3[](vec3(0.78, 0.76, 0.72), vec3(0.86, 0.22, 0.18),
                                       vec3(0.22, 0.48, 0.86), vec3(0.28, 0.72, 0.34),
                                       vec3(0.92, 0.70, 0.18), vec3(0.66, 0.34, 0.80));
void dfm_prepare() {}
uint dfm_leaf_id(float leaf) { return leaf < 0.0 ? 0u : uint(leaf) + 1u; }
vec3 dfm_surface_albedo(vec3 p, float leaf) { return leaf < 0.0 ? vec3(0.0) : dfm_hand_colors[int(leaf)]; }
float dfm_leaf_grid_spacing(int leaf) { return 0.0; }  // no sampled grids
vec3 dfm_background(vec3 rd) {  // sdf/surface.glsl's gradient
  vec3 c = dfm_param(DFM_LIGHTING_SLOT + 1).rgb;
  return mix(c * 1.08, c * 0.72, 0.5 + 0.5 * rd.y);
}
#define DFM_DISPLACEMENT_MAPS 0
float g_displace_bound = 1.0;

// Planes along the ray (shaders/raymarch.frag): the ground y = 0 and the rest apart.
float g_scene_rest = 1.0e30;
vec2 dfm_ray_planes(vec3 p, vec3 rd) {
  return vec2(p.y, p.y <= 0.0 ? 0.0 : (rd.y < 0.0 ? p.y / -rd.y : 1.0e30));
}

// Shadow rays stop beyond every object (raymarch.frag): the objects' hull as literals
// (with a margin, and kappa 1/2 for the cylinder's and the cone's bounds), and the ground.
float dfm_shadow_floor(vec3 q, vec3 dir, float t, float end) {
  const vec3 lo = vec3(-3.8, 0.0, -2.5), hi = vec3(4.05, 1.65, 1.35);
  vec3 off = q - clamp(q, lo, hi);
  float d = length(off);
  float s = d > 0.0 ? dot(off, dir) / d : -1.0;
  if (s < 0.0) return 0.0;
  float r = 0.5 * min(d / t, (d + s * (end - t)) / end);
  float e = q.y + dir.y * (end - t);
  return min(r, (q.y <= 0.0 || e <= 0.0) ? 0.0 : min(q.y / t, e / end));
}

vec2 dfm_scene(vec3 p) {
  vec2 h = vec2(sd_sphere(p - vec3(-3.0, 0.75, 0.0), 0.75), 1.0);
  vec3 q = p - vec3(-1.5, 0.6, -1.6);
  const float c = 0.906307787, s = 0.422618262;  // cos, sin of 25 degrees about y
  q = vec3(c * q.x - s * q.z, q.y, s * q.x + c * q.z);
  h = op_union(h, vec2(sd_box_exact(q, vec3(1.2)), 2.0));
  h = op_union(h, vec2(sd_cylinder(p - vec3(0.0, 0.8, 0.4), 0.55, 1.6), 3.0));
  q = p - vec3(1.6, 1.5, -1.5);
  h = op_union(h, vec2(sd_cone(vec3(q.x, -q.y, -q.z), 0.7, 1.5), 4.0));
  h = op_union(h, vec2(sd_torus(p - vec3(3.0, 0.3, 0.3), 0.7, 0.3), 5.0));
  g_scene_rest = h.x;
  return (p.y <= h.x) ? vec2(p.y, 0.0) : h;  // the ground first on ties, as op_union keeps it
}
float dfm_scene_distance(vec3 p) { return dfm_scene(p).x; }
