// The flat form of a scene's distance field (§5.4.4): a post-order instruction stream
// over a point stack and a hit stack, plus the packed parameter buffer it reads. The
// same stream drives the CPU evaluator (evaluator.h) and the GLSL generator
// (codegen/), so the two evaluators share structure as well as math.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "sdf/distance_grid.h"
#include "sdf/texture_image.h"
#include "sdf/glsl.h"
#include "sdf/ops.h"

namespace dfm::sdf {

// The instructions (OpCode) and what each reads and does: sdf/ops.h.

struct Instruction {
  OpCode op;
  uint32_t slot = 0;  // first parameter slot (vec4 index) read by the instruction
  uint32_t arg = 0;   // leaf index for leaves, operand count for folds
};

// Distance reported where the scene holds no object at all. Finite so that sums and
// products in the renderer stay finite; far beyond any max-distance setting.
constexpr float kEmptyDistance = 1.0e20f;

// Where a program's grids lie in the renderer's one 3D texture (render/grid_textures.h):
// every grid is a block of its samples plus one texel of padding on each side (copies of
// its border samples), so a filter footprint that rounding pushes past a border sample
// reads the grid's own value, never a neighbour's. Computed by the flattener (pure), so
// the placement can travel in the parameter slots.
struct GridAtlas {
  glm::ivec3 size{0};               // texels per axis; zero when the program has no grids
  std::vector<glm::ivec3> offsets;  // by grid index: the texel holding sample (0, 0, 0)
  size_t texel_count() const { return size_t(size.x) * size_t(size.y) * size_t(size.z); }
};

// Texels of padding around every grid in the atlas (see GridAtlas).
constexpr int kGridAtlasPadding = 1;

// Culling (issue 17). The scene's distance field is the union of its objects: the
// subtrees below the chain of plain unions and point transforms that starts at the
// "Distance Field" node, each with the transforms above it distributed onto it (a point
// map with a positive distance factor commutes with min). An object's code is a
// self-contained stretch of Program::object_code that, run from the scene's point, leaves
// exactly one hit; the field is op_union folded over the objects in order (ties keep the
// earlier object), which equals Program::code's result.
struct SceneObject {
  uint32_t begin = 0;  // [begin, end) in Program::object_code
  uint32_t end = 0;
};

// Conservative bounds of one object for the current parameters (sdf/culling.h). Outside
// the box [lo, hi] the object's field (as evaluated, before any Lipschitz division) is at
// least kappa * (Euclidean distance from the point to the box); inside it nothing is
// promised. An object that is not `bounded` (planes, half-spaces, infinite repetition,
// domain maps without a box) has no such promise and is evaluated everywhere. An empty
// box (lo > hi on some axis) means the field is kEmptyDistance everywhere.
struct ObjectBounds {
  glm::vec3 lo{0.0f};
  glm::vec3 hi{0.0f};
  float kappa = 1.0f;  // in (0, 1]
  bool bounded = true;
};

// A node of the bounding volume hierarchy over the bounded objects. Internal nodes
// (count == 0) have children first and first + 1; leaves (count > 0) hold the objects
// bvh_objects[first, first + count). kappa is the smallest kappa below the node, so
// kappa * distance(p, [lo, hi]) is a lower bound on every object below it.
struct BvhNode {
  glm::vec3 lo{0.0f};
  glm::vec3 hi{0.0f};
  float kappa = 1.0f;
  uint32_t first = 0;
  uint32_t count = 0;
};

struct Program {
  std::vector<Instruction> code;
  std::vector<glm::vec4> params;        // the parameter buffer, by slot
  std::vector<uint32_t> leaf_pick_ids;  // leaf index -> object id reported for picking
  uint32_t max_point_depth = 1;         // stack depths needed by `code`
  uint32_t max_hit_depth = 1;
  // The sampled fields kGrid instructions read, each once however many nodes use it.
  // Immutable and shared with the scene's assets: copying a program copies pointers, and
  // the renderer compares them by identity to upload only when the set changes.
  std::vector<std::shared_ptr<const DistanceGrid>> grids;
  GridAtlas grid_atlas;                 // their placement in the GPU atlas
  // The images materials and displacement maps read: layer i of the renderer's texture
  // array (render/image_textures.h). Shared like the grids.
  std::vector<std::shared_ptr<const TextureImage>> images;

  // Culling (see SceneObject). Topology: written by the flattener with `code`.
  std::vector<Instruction> object_code;
  std::vector<SceneObject> objects;          // in union order
  uint32_t max_object_point_depth = 1;       // stack depths any one object needs
  uint32_t max_object_hit_depth = 1;
  // Parameters: rebuilt from `params` by build_culling (sdf/culling.h) whenever they are
  // packed, so they always describe the current values.
  std::vector<ObjectBounds> object_bounds;   // by object
  std::vector<uint32_t> unbounded_objects;   // indices of objects that are not bounded, ascending
  std::vector<BvhNode> bvh;                  // node 0 is the root; empty without bounded objects
  std::vector<uint32_t> bvh_objects;         // object indices, grouped by leaf
};

// Computes the stack depths of `program.code`; returns false if the stream is malformed
// (a fold over more hits than exist, unbalanced pushes, not exactly one final hit, a
// kGrid naming a grid the program does not hold).
bool compute_stack_depths(Program& program);

}  // namespace dfm::sdf
