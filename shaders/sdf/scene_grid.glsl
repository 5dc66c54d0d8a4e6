// The scene function of large scenes (issue 17, codegen/scene_tables.h): the field is
// the union of the scene's objects, each evaluated by the generated function of its
// template, and only the objects the candidate grid lists for the point's cell are
// evaluated. The generator emits dfm_scene() after this file: dfm_cell() finds the list,
// then one loop per template walks that template's entries (lists are sorted by
// template). GLSL only. The generator declares the three tables before this file, with
// their accessors dfm_object_texel, dfm_cell_texel and dfm_list_entry (texel fetches or
// image loads: codegen::TableAccess).
//
// dfm_objects (RGBA32UI, topology): per object (first leaf, bases 0..2), (base 3,
//   template, 0, 0); from u_leaf_table, per leaf (pick id, colour slot, object, leaf
//   within the object).
// dfm_cells (RGBA32UI, parameters): per cell (first entry, count, bits of the bound, 0).
// dfm_lists (RGBA32UI, parameters): entries (object | template << 24, first leaf, base 0,
//   base 1); [0, DFM_HOIST_SLOTS) the unbounded objects the program holds in registers
//   (bit j of u_hoisted: entry j holds one; the generated dfm_prepare() reads them;
//   scene_tables.h GpuGrid), then [DFM_HOIST_SLOTS, + u_unbounded) the list outside the
//   grid: the other unbounded objects (every cell's list holds those too) and the
//   exterior objects (bounded, but apart from the rest: the grid's box leaves them out).
// The result equals the full union wherever the full field is below the cell's bound
// (everywhere, for cells whose candidates all fit) and is never above it; ties keep the
// lower object index, as op_union keeps its first operand.

uniform int u_leaf_table;
uniform int u_hoisted;
uniform int u_unbounded;
uniform vec3 u_grid_lo;
uniform vec3 u_grid_cell;
uniform ivec3 u_grid_dims;       // (0, 0, 0): no bounded objects
// The hull of the objects inside the grid (all bounded objects but the exterior ones,
// codegen CandidateGrid): outside the grid their fields are at least outside_kappa
// (shaders/sdf/hull.glsl, emitted before this file) times the distance to it.
uniform vec3 u_grid_hull_lo;
uniform vec3 u_grid_hull_hi;

uint dfm_leaf_id(float leaf) {
  return leaf < 0.0 ? 0u : dfm_object_texel(u_leaf_table + int(leaf)).x;
}
int dfm_leaf_color_slot(int leaf) { return int(dfm_object_texel(u_leaf_table + leaf).y); }

// The grid's uniforms, copied once per invocation by dfm_prepare_grid() (which the
// generated dfm_prepare(), called from main(), calls first).
// llvmpipe reads a uniform component as a per-lane gather wherever it is read, and the
// compiler moves a plain copy's read back to its uses: dfm_cell() read eleven components
// at every evaluation so, 12% of the templates frame at 1,000 objects (bench/frame_lab).
// min() with the largest float and max() with 0 are the identity on every value the
// renderer sets (finite; dims, counts and kappa never negative) and keep each read here.
vec3 g_grid_lo, g_grid_cell, g_grid_hull_lo, g_grid_hull_hi;
ivec3 g_grid_dims;
int g_hoisted, g_unbounded;

void dfm_prepare_grid() {
  dfm_prepare_hull();
  const vec3 kLargest = vec3(3.4e38);
  g_grid_lo = min(u_grid_lo, kLargest);
  g_grid_cell = min(u_grid_cell, kLargest);
  g_grid_hull_lo = min(u_grid_hull_lo, kLargest);
  g_grid_hull_hi = min(u_grid_hull_hi, kLargest);
  g_grid_dims = max(u_grid_dims, ivec3(0));
  g_hoisted = max(u_hoisted, 0);
  g_unbounded = max(u_unbounded, 0);
}

// The list of p's cell, [first, first + count), and the bound below which the field of
// its candidates is the full field.
void dfm_cell(vec3 p, out int first, out int count, out float bound) {
  first = DFM_HOIST_SLOTS;
  count = g_unbounded;
  bound = 1.0e20;
  if (g_grid_dims.x > 0) {
    ivec3 c = ivec3(floor((p - g_grid_lo) / g_grid_cell));
    if (all(greaterThanEqual(c, ivec3(0))) && all(lessThan(c, g_grid_dims))) {
      uvec4 cell = dfm_cell_texel(c.x + g_grid_dims.x * (c.y + g_grid_dims.y * c.z));
      first = int(cell.x);
      count = int(cell.y);
      bound = uintBitsToFloat(cell.z);
    } else {
      bound = g_outside_kappa * length(max(max(g_grid_hull_lo - p, p - g_grid_hull_hi), vec3(0.0)));
    }
  }
}

// The point in the leaf's own frame (texturing, §4.5.1): its object's transforms.
vec3 dfm_leaf_point(vec3 p0, int leaf) {
  uvec4 l = dfm_object_texel(u_leaf_table + leaf);
  int object = int(l.z);
  uvec4 o0 = dfm_object_texel(2 * object);
  uvec4 o1 = dfm_object_texel(2 * object + 1);
  return dfm_object_point(p0, int(o1.y), ivec4(o0.yzw, o1.x), int(l.w));
}

// The leaf's grid spacing, 0 for a leaf that is not a grid (raymarch.frag's normal).
float dfm_leaf_grid_spacing(int leaf) {
  uvec4 l = dfm_object_texel(u_leaf_table + leaf);
  int object = int(l.z);
  uvec4 o0 = dfm_object_texel(2 * object);
  uvec4 o1 = dfm_object_texel(2 * object + 1);
  return dfm_object_grid_spacing(int(o1.y), ivec4(o0.yzw, o1.x), int(l.w));
}
