// The scene function of large scenes (issue 17, codegen/scene_tables.h): the field is
// the union of the scene's objects, each evaluated by the generated function of its
// template (dfm_object, emitted before this file), and only the objects the candidate
// grid lists for the point's cell are evaluated. GLSL only.
//
// dfm_objects (RGBA32UI, topology): per object (template, first leaf, 0, 0), (slot bases);
//   from u_leaf_table, per leaf (pick id, colour slot, object, leaf within the object).
// dfm_cells (RGBA32F, parameters): per cell (first candidate, count, bound, 0).
// dfm_lists (R32UI, parameters): object indices, the u_unbounded objects evaluated
//   everywhere first, then the cells' candidate lists.
// The result equals the full union wherever the full field is below the cell's bound
// (everywhere, for cells whose candidates all fit) and is never above it; ties keep the
// lower object index, as op_union keeps its first operand.

uniform usamplerBuffer dfm_objects;
uniform samplerBuffer dfm_cells;
uniform usamplerBuffer dfm_lists;
uniform int u_leaf_table;
uniform int u_unbounded;
uniform vec3 u_grid_lo;
uniform vec3 u_grid_cell;
uniform vec3 u_hull_lo;          // the bounded objects' hull (inside the grid)
uniform vec3 u_hull_hi;
uniform ivec3 u_grid_dims;       // (0, 0, 0): no bounded objects
uniform float u_outside_kappa;   // outside the grid: bounded fields >= this * dist(p, hull)

uint dfm_leaf_id(float leaf) {
  return leaf < 0.0 ? 0u : texelFetch(dfm_objects, u_leaf_table + int(leaf)).x;
}
int dfm_leaf_color_slot(int leaf) { return int(texelFetch(dfm_objects, u_leaf_table + leaf).y); }

vec2 dfm_scene(vec3 p) {
  float bound = 1.0e20;
  int first = 0;
  int count = 0;
  if (u_grid_dims.x > 0) {
    ivec3 c = ivec3(floor((p - u_grid_lo) / u_grid_cell));
    if (all(greaterThanEqual(c, ivec3(0))) && all(lessThan(c, u_grid_dims))) {
      vec4 cell = texelFetch(dfm_cells, c.x + u_grid_dims.x * (c.y + u_grid_dims.y * c.z));
      first = int(cell.x);
      count = int(cell.y);
      bound = cell.z;
    } else {
      bound = u_outside_kappa * length(max(max(u_hull_lo - p, p - u_hull_hi), vec3(0.0)));
    }
  }
  vec2 best = vec2(bound, -1.0);
  int best_object = 0x7fffffff;
  int total = u_unbounded + count;
  for (int i = 0; i < total; ++i) {
    int object = int(texelFetch(dfm_lists, i < u_unbounded ? i : first + i - u_unbounded).x);
    uvec4 r0 = texelFetch(dfm_objects, 2 * object);
    ivec4 bases = ivec4(texelFetch(dfm_objects, 2 * object + 1));
    vec2 h = dfm_object(p, int(r0.x), bases, int(r0.y));
    if (h.x < best.x || (h.x == best.x && object < best_object)) {
      best = h;
      best_object = object;
    }
  }
  return best;
}

// The point in the leaf's own frame (texturing, §4.5.1): its object's transforms.
vec3 dfm_leaf_point(vec3 p0, int leaf) {
  uvec4 l = texelFetch(dfm_objects, u_leaf_table + leaf);
  int object = int(l.z);
  uvec4 r0 = texelFetch(dfm_objects, 2 * object);
  return dfm_object_point(p0, int(r0.x), ivec4(texelFetch(dfm_objects, 2 * object + 1)), int(l.w));
}
