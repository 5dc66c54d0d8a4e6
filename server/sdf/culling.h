// Culling (issue 17): conservative bounds of a program's objects and a bounding volume
// hierarchy over them (the ObjectBounds / BvhNode contract of sdf/program.h), shared by
// the CPU evaluator (evaluator.h) and the renderer's data-driven shader. Pure, GLM only.
//
// Bounds come from abstract interpretation of each object's instructions: a stack of
// boxes mirrors the hit stack and a stack of open pushes the point stack, so every rule
// is local to one instruction (culling.cpp states and proves each against
// shaders/sdf/*.glsl). A box carries a factor kappa in (0, 1]: outside [lo, hi] the
// object's field is at least kappa times the Euclidean distance to the box.
//
// Three outcomes per object:
//   bounded, lo <= hi   the promise above; in the BVH.
//   bounded, lo > hi    the object is the empty field, exactly (kEmptyDistance, leaf -1)
//                       everywhere (a grid naming no asset, or CSG that leaves nothing);
//                       in neither the BVH nor unbounded_objects: an evaluator skips it.
//                       An evaluator that found no distance below kEmptyDistance must
//                       fall back to the plain fold (ties with the empty field then
//                       decide the leaf), as the CPU evaluator does.
//   not bounded         no promise (planes, half-spaces, infinite repetition, ...): in
//                       unbounded_objects, evaluated at every point.
// Every bound also absorbs float rounding: boxes are padded by a small multiple of the
// magnitudes met on the way and kappa is lowered by kKappaSlack, so a culled evaluation
// that prunes on kappa * distance > best (strictly) equals the unculled one exactly.
#pragma once

#include <cstddef>
#include <limits>

#include "sdf/program.h"

namespace dfm::sdf {

// Leaves of the BVH hold at most this many objects.
constexpr uint32_t kBvhLeafSize = 4;

// Below this kappa a bound is worthless (a cone flattened to a disk): unbounded instead.
constexpr float kMinKappa = 1.0e-4f;

// Relative slack taken off every kappa (see above).
constexpr float kKappaSlack = 1.0e-5f;

// The bounds of one object of `program` for its current parameters (program.params).
// `program.objects[index]` must exist; its code must be balanced (the flattener asserts).
ObjectBounds compute_object_bounds(const Program& program, size_t index);

// Rebuilds object_bounds, unbounded_objects, bvh and bvh_objects from program.objects,
// object_code and params. O(n log n) in the number of objects; the BVH is a binned SAH
// split over box centroids (median split where centroids coincide), node 0 the root,
// the children of an internal node adjacent (first, first + 1).
void build_culling(Program& program);

// Euclidean distance from `p` to the box [lo, hi]; 0 inside. For a non-empty box.
inline float box_distance(glm::vec3 p, glm::vec3 lo, glm::vec3 hi) {
  const glm::vec3 d = glm::max(glm::max(lo - p, p - hi), glm::vec3(0.0f));
  return glm::length(d);
}

// The lower bound a box with factor kappa gives on its objects' field at p: kappa times
// the distance outside the box, and nothing (-infinity) inside it or on it, where the
// field may be anything down to the depth of the object.
inline float field_lower_bound(glm::vec3 p, glm::vec3 lo, glm::vec3 hi, float kappa) {
  const float d = box_distance(p, lo, hi);
  return d > 0.0f ? kappa * d : -std::numeric_limits<float>::infinity();
}

}  // namespace dfm::sdf
