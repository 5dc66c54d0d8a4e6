// The hull of the scene's bounded objects (codegen/scene_tables.h ObjectsHull), GLSL only,
// in both programs: outside it every bounded object's field is at least outside_kappa
// times the distance to it. The templates' candidate grid bounds the field outside the
// grid with it (sdf/scene_grid.glsl); shadow rays stop once it is behind them
// (raymarch.frag's dfm_shadow_floor, which the generator emits). lo > hi: no bounded
// objects. Copied once per invocation by dfm_prepare_hull() (the generated dfm_prepare()
// calls it), as scene_grid.glsl copies its uniforms, and for the same reason.
uniform vec3 u_hull_lo;
uniform vec3 u_hull_hi;
uniform float u_outside_kappa;
// The unbounded objects that the shadow floor does not bound: the straight-line
// program's unbounded objects (the floor holds where they are all root planes), the
// templates' unbounded objects that are not hoisted (it holds where there are none).
uniform int u_unbounded_objects;

vec3 g_hull_lo, g_hull_hi;
float g_outside_kappa;
int g_unbounded_objects;

void dfm_prepare_hull() {
  const vec3 kLargest = vec3(3.4e38);
  g_hull_lo = min(u_hull_lo, kLargest);
  g_hull_hi = min(u_hull_hi, kLargest);
  g_outside_kappa = max(u_outside_kappa, 0.0);
  g_unbounded_objects = max(u_unbounded_objects, 0);
}

// A floor under the bounded objects' field along the rest of a ray: for every u in
// [t, end], their field at q + dir (u - t) is at least this times u (dir a unit vector, q
// the ray's point at parameter t > 0). Outside the hull and moving away from it, the
// distance to the hull is convex along the ray, so it stays above its tangent D + s (u - t),
// and (D + s (u - t)) / u is monotone: its least value is at an end. 0 inside the hull or
// moving toward it.
float dfm_rest_floor(vec3 q, vec3 dir, float t, float end) {
  if (any(greaterThan(g_hull_lo, g_hull_hi))) return 1.0e20;  // no bounded objects
  vec3 off = q - clamp(q, g_hull_lo, g_hull_hi);
  float d = length(off);
  float s = d > 0.0 ? dot(off, dir) / d : -1.0;
  if (s < 0.0) return 0.0;
  return g_outside_kappa * min(d / t, (d + s * (end - t)) / end);
}
