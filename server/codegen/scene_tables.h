// The data the shader's scene function reads for large scenes (issue 17), so that its
// source follows the kinds of objects a scene holds, not their number.
//
// Objects (sdf::SceneObject) that share a shape — the same instructions with their
// parameter slots at the same places relative to the object's own — share a *template*:
// one generated straight-line function that takes the object's slot bases and first leaf
// as arguments. Five thousand spheres each under its own rigid_transform are one
// template; adding or deleting one is data.
//
// A uniform grid over the bounded objects holds per cell the objects that can be nearest
// anywhere in the cell (a candidate list) and a lower bound on the rest: the field there
// is min(candidates, bound), equal to the full field wherever the full field is below the
// bound, never above it (sphere tracing stays safe). Candidates of cell C are the objects
// j with kappa_j * dist(C, box_j) <= f(c) + L * h (c its centre, h its half diagonal, L
// the scene's Lipschitz factor, f evaluated on the CPU): every other object is farther
// than the field anywhere in C, so dropping it changes nothing. A list longer than
// kMaxCandidates keeps the nearest boxes and makes the first dropped one's lower bound the
// cell's bound. Unbounded objects (planes, ...) are evaluated everywhere. The bound is at
// most f(c) + L * h too, which every point of C has a field below, so it changes no full
// field value; but then min(candidates without some of the unbounded objects, bound) is
// also a lower bound on the field of everything but those, which the scene function
// leaves in g_scene_rest (planes along the ray, shaders/raymarch.frag): every dropped
// object is above the bound (an unbounded plane may have kept the list short).
//
// Why not a BVH walked per point, or a generic interpreter: on llvmpipe every branch of an
// `if` runs under a mask, so a data-driven switch over opcodes, or a traversal loop whose
// iterations do different work, pays for all of it at every step (measured 60x slower than
// straight-line code on the demo, bench/render_scale_bench). Here each loop iteration does
// the same thing: one candidate through the template dispatch.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "scene/flatten.h"

namespace dfm::codegen {

// A template: the instruction shape of one or more objects.
struct ObjectTemplate {
  // The object's code, with slots relative to the base of its segment and leaf indices
  // relative to the object's first leaf. Segment s < prefix_count is the s-th transform
  // pushed onto the object from above (its own slots); segment prefix_count is the
  // object's own subtree. At most kMaxSegments segments; deeper prefixes fold into the
  // subtree's segment (their offsets then become part of the shape).
  std::vector<sdf::Instruction> code;
  std::vector<uint8_t> segment;  // by instruction: which base its slot is relative to
  uint32_t segments = 1;
  uint32_t max_point_depth = 1, max_hit_depth = 1;
  uint32_t leaves = 0;  // leaves in the object
};

constexpr uint32_t kMaxSegments = 4;
// Most templates a program holds; scenes with more distinct shapes use the straight-line
// program (their source grows with the scene anyway).
constexpr uint32_t kMaxTemplates = 48;
// Longer lists cost every ray that passes the cell (a loop iteration per candidate, some
// six fetches each); the nearest sixteen hold the nearest object wherever the field is
// below the seventeenth's bound, which far from surfaces (where lists grow) is nearly
// everywhere. 64 measured 5-15% slower frames (bench/frame_lab) for no visible change.
constexpr uint32_t kMaxCandidates = 16;
// Cells per bounded object: smaller cells have shorter lists (a candidate must be within
// the cell's field plus its half diagonal) at the cost of memory and rebuild time. With
// the unbounded objects out of the lists (hoisting, below), bench/frame_lab --bench-view
// measured 1,000 objects at 307 / 286 / 260 / 244 ms a frame with 8 / 16 / 32 / 64, and
// 10,000 at 404 / 380 / 389 ms with 16 / 32 / 64 (RSS 156 / 215 / 312 MB): past some
// 300,000 cells more cost memory and rebuild time (150 ms at 327,680 cells,
// bench/culling_bench) and no longer speed frames, hence the cap (32 per object at
// 10,000 objects).
constexpr size_t kCellsPerObject = 64;
constexpr size_t kMaxCells = 327680;
// The near part of a cell's list (CandidateGrid::cells) reaches this fraction of the
// cell's reach (L times its half diagonal) beyond the field at its centre. 0: shorter
// near lists, but the far part runs more often; 1: no far part. On the scale scene of
// 1,000 objects (bench/frame_lab 1000 --bench-view) 0, 0.5 and 1 measured 870, 830 and
// 960 ms of CPU a frame.
constexpr float kNearReach = 0.5f;

struct SceneTemplates {
  std::vector<ObjectTemplate> templates;
  // By object: its template, first leaf and segment bases.
  struct Placement {
    uint32_t template_index = 0;
    uint32_t first_leaf = 0;
    uint32_t bases[kMaxSegments] = {0, 0, 0, 0};
  };
  std::vector<Placement> objects;
  bool fits = true;  // false: more than kMaxTemplates shapes, or 2^kTemplateShift objects
};

// Groups the objects of `flat` by shape. Follows the topology only. An object with no
// transform above it whose shape under an identity rigid transform is the shape of some
// object that does stand under one takes that object's template, placed by the identity:
// adding a bare sphere to a large scene of spheres under their own rigid_transforms is an
// upload, not a compile. Other bare objects (a ground plane; a scene of bare objects) keep
// templates of their own and pay no transform. The identity reads the two slots past the
// parameters (identity_rigid_base), which the renderer uploads after them in every
// templates program: quaternion (0, 0, 0, 1), translation 0.
SceneTemplates find_templates(const scene::FlatScene& flat);
inline uint32_t identity_rigid_base(const sdf::Program& p) { return uint32_t(p.params.size()); }
constexpr uint32_t kIdentityRigidSlots = 2;

// The object and leaf tables (RGBA32UI texels), following the topology:
//   [0, 2 objects)     per object: (first leaf, bases 0..2), (base 3, template, 0, 0):
//                      a template of at most three segments reads only the first texel
//   [leaf_table, +leaves) per leaf: (pick id, colour slot, object, leaf within the object)
struct ObjectTables {
  std::vector<glm::uvec4> texels;
  int leaf_table = 0;
};
ObjectTables object_tables(const scene::FlatScene& flat, const SceneTemplates& t);

// The candidate grid (see above) for the current parameters.
struct CandidateGrid {
  glm::vec3 lo{0.0f}, hi{0.0f};  // the grid's box; cells of size `cell`
  glm::vec3 cell{1.0f};
  glm::ivec3 dims{0};            // 0: no bounded objects, no grid
  // The hull of the interior objects' boxes: every bounded object but the exterior ones.
  // The grid reaches a margin beyond it (three cells, and 5% of the hull's largest side)
  // so that the exact region covers every surface with room for ambient occlusion and the
  // start of shadow rays; outside the grid the interior objects' field is at least
  // outside_kappa * dist(p, hull), and the exterior ones are evaluated (exterior_objects).
  glm::vec3 hull_lo{0.0f}, hull_hi{0.0f};
  float outside_kappa = 1.0f;
  // Per cell (x fastest, then y, then z): (first candidate in `lists`, count, bound,
  // near count). A cell's list is split in two: the near part, the candidates whose lower
  // bound over the cell is at most the field at its centre plus kNearReach of its reach
  // (which holds the nearest object there), then the far part, none of whose fields is below far_bound[c] (the
  // least of their lower bounds). Wherever the near part's field is below far_bound, the
  // far part cannot be nearest and the shader skips it.
  std::vector<glm::vec4> cells;
  std::vector<float> far_bound;
  // Object indices: first the unbounded objects, then the exterior ones, then the cells'
  // lists.
  std::vector<uint32_t> lists;
  uint32_t unbounded = 0;
  uint32_t exterior = 0;
};
// Most exterior objects a grid leaves out of its box (exterior_objects).
constexpr size_t kMaxExterior = 16;
// The bounded objects (indices into `bounded`, which lists them) that lie apart from the
// rest: along some axis, beyond a gap between box centres wider than both the centres'
// spread along that axis and a tenth of their largest spread (each without the extremes at
// its ends). One sphere placed above a flat scene would otherwise stretch the grid's box
// (and every cell) twentyfold. Empty where there are more than kMaxExterior of them, or
// fewer than 8 objects.
std::vector<uint32_t> exterior_objects(const sdf::Program& program, const std::vector<uint32_t>& bounded);
// `target_cells`: about how many cells to use (0: kCellsPerObject per bounded object, at
// most kMaxCells).
CandidateGrid build_candidate_grid(const sdf::Program& program, float lipschitz, size_t target_cells = 0);

// The candidate lists as the shader reads them (shaders/sdf/scene_grid.glsl): each cell's
// list holds the unbounded objects and the cell's candidates, sorted by (template,
// object), so the generated scene function runs one loop per template, each iteration
// the same work on every SIMD lane (a dispatch over templates would run every template's
// code for every candidate). An entry (RGBA32UI) is (object | template << kTemplateShift,
// first leaf, base 0, base 1): what a template of at most two segments needs, in one
// fetch (llvmpipe pays some 25 instructions a fetched component, far more than a
// primitive costs, so the entry carries what the object table would). Entries
// [0, unbounded) are the list of points outside the grid; one padding entry ends the
// buffer (the loop reads one entry past a list's end).
//
// Each list is the near part (with the unbounded objects), a separator entry
// (kSeparator, bits of the far bound, far count, 0), then the far part; both parts sorted
// as above. The loops read the separator as the entry after the near part's last, so the
// far bound costs no fetch of its own; the far part's loops run only on the lanes whose
// field is still at or above it.
//
// Hoisting. The unbounded objects (a ground plane) are in every list, so every evaluation
// paid their entry and parameter fetches: 12% of the templates frame at 1,000 objects
// (bench/frame_lab). The program therefore holds the first few of them (in the lists'
// order) in registers: dfm_prepare() fetches their entries and parameters once per
// invocation, and the scene function evaluates them as straight-line code before the
// cell's list. Which templates those are is the program's *hoisting plan*
// (hoisting_plan(), fixed when it is generated). pack_grid gives each slot j of the plan
// the first unbounded object of its template not yet given one, and leaves the rest in
// every list as before, so a parameter edit that bounds or unbounds an object stays an
// upload. Entries [0, plan size) are the slots (bit j of `hoisted`: slot j holds an
// object), then [plan size, + outside) the list outside the grid (the unbounded objects
// not hoisted, and the exterior objects) and its separator, then the cells' lists. A template that can never be
// bounded (always_unbounded) and whose objects the plan holds all never reaches a list:
// the program has no loop for it (listed_templates), which saves 5% of the frame above
// (an empty loop's test, at every evaluation).
struct GpuGrid {
  // Per cell (first entry, near count with the unhoisted unbounded, bits of the bound,
  // 0): RGBA32UI, so that entry offsets stay exact past 2^24.
  std::vector<glm::uvec4> cells;
  std::vector<glm::uvec4> entries;
  uint32_t hoisted = 0;  // bit j: entry j holds the object of the plan's slot j
  uint32_t outside = 0;  // entries [plan size, + outside): the list outside the grid
  uint32_t unhoisted = 0;  // of those, the unbounded objects (the others are exterior)
};
constexpr uint32_t kTemplateShift = 24;  // objects below 2^24 (SceneTemplates::fits)
// The separator's first component: its template field (255) matches no template.
constexpr uint32_t kSeparator = 0xFF000000u;
static_assert(kMaxTemplates < (kSeparator >> kTemplateShift));
GpuGrid pack_grid(const CandidateGrid& grid, const SceneTemplates& templates,
                  const std::vector<uint32_t>& hoisting = {});

// The hoisting plan of a templates program for `flat` (see GpuGrid): the templates of
// its unbounded objects for the current parameters, in the lists' order (template, then
// object), at most kMaxHoisted, stopping at the first template that reads more than
// kMaxHoistedSlots slots (each is a vec4 of registers for the whole invocation).
constexpr size_t kMaxHoisted = 4;
constexpr size_t kMaxHoistedSlots = 8;
std::vector<uint32_t> hoisting_plan(const scene::FlatScene& flat, const SceneTemplates& templates);
static_assert(kMaxHoisted <= 32);  // GpuGrid::hoisted is a mask
// Whether every object of the template is unbounded for any parameters: pushes and pops
// around one plane or half-space (culling keeps an unbounded leaf unbounded through
// every push).
bool always_unbounded(const ObjectTemplate& t);
// By template: whether its objects can be in a cell's list under `plan` (see GpuGrid).
std::vector<bool> listed_templates(const SceneTemplates& t, const std::vector<uint32_t>& plan);

// The hull of the bounded objects' boxes for the current parameters (shaders/sdf/hull.glsl):
// outside it each bounded object's field is at least kappa times the distance to it. lo >
// hi where no object is bounded. `unbounded`: how many objects are not bounded.
struct ObjectsHull {
  glm::vec3 lo{1.0e30f}, hi{-1.0e30f};
  float kappa = 1.0f;
  uint32_t unbounded = 0;
};
ObjectsHull objects_hull(const sdf::Program& program);

// The culled field at p is min(its candidates' fields, this bound): the cell's bound
// inside the grid, outside_kappa * dist(p, hull) outside it, kEmptyDistance without a
// grid. Wherever the full field is below it the culled field equals the full field.
// Needs the grid's cells (not yet moved out).
float grid_bound_at(const CandidateGrid& grid, glm::vec3 p);

}  // namespace dfm::codegen
