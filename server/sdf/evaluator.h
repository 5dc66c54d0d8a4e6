// CPU evaluator of a compiled scene (sdf::Program): the reference the GPU is tested
// against, and the engine behind distance queries, picking fallbacks and mesh export.
#pragma once

#include <cstddef>
#include <cstdint>

#include "sdf/program.h"

namespace dfm::sdf {

struct Sample {
  float distance;
  uint32_t id;  // pick id of the object that produced the distance; 0 = background
};

// Computes max_object_point_depth and max_object_hit_depth of `program.objects`; false if
// any object's code is malformed the way compute_stack_depths means (each object must
// leave exactly one hit with the point stack back at the input point).
bool compute_object_stack_depths(Program& program);

// How evaluate_distances runs a program. All give the same distances bit for bit (a
// point map with a positive factor commutes with min, and rounding is monotonic); the
// winning leaf can differ from kWhole's only where two objects tie exactly.
enum class EvalPath {
  kAuto,     // kCulled when at least kMinCulledObjects objects are in the BVH, else kWhole
  kWhole,    // program.code: the unculled evaluation
  kObjects,  // every object (program.objects) in order, folded by op_union: unculled,
             // and equal to kCulled in leaves too
  kCulled,   // the BVH (sdf/culling.h): per point, the unbounded objects, then the BVH
             // nearest first, pruning a node or object whose kappa * distance exceeds the
             // best distance so far; ties keep the lower object index. Needs objects and
             // current culling data (build_culling), else runs kWhole.
};

// Where kAuto starts culling: below it the whole program is cheaper. Measured with
// bench/culling_bench on spheres and boxes under transforms: culled and whole break even
// between 8 and 16 such objects; objects of more instructions favour culling earlier.
constexpr size_t kMinCulledObjects = 16;

// Evaluates one point; convenient, not fast.
Sample evaluate_distance(const Program& program, glm::vec3 point, EvalPath path = EvalPath::kAuto);

// Evaluates `count` points into distances[i] and ids[i] (ids may be null), in blocks
// of points per instruction so dispatch cost is amortized, on `threads` threads
// (0 = all hardware threads). Batches below a few thousand points stay on the caller's
// thread. `program` must have passed compute_stack_depths, and for kObjects and kCulled
// compute_object_stack_depths (the flattener runs both). `leaves`, when not null,
// receives the index of the leaf that won (-1 for none): it picks the colour, and a
// union's pick id hides it.
void evaluate_distances(const Program& program, const glm::vec3* points, size_t count,
                        float* distances, uint32_t* ids, unsigned threads = 0,
                        int32_t* leaves = nullptr, EvalPath path = EvalPath::kAuto);

}  // namespace dfm::sdf
