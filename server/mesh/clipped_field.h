// The distance field as the exporters see it: the scene's field intersected with the
// export box (max(field, box distance), §3.6), so that an object the box cuts is closed
// along the cut and everything on or outside the box's surface counts as outside.
// Internal to the mesh layer.
#pragma once

#include <algorithm>
#include <cstddef>
#include <vector>

#include "sdf/evaluator.h"
#include "sdf/program.h"

namespace dfm::mesh {

// True when `program` is well-formed and its recorded stack depths are the ones its code
// needs (the evaluator trusts them), so it can be evaluated safely.
inline bool program_is_valid(const sdf::Program& program) {
  sdf::Program copy = program;
  return sdf::compute_stack_depths(copy) && copy.max_point_depth <= program.max_point_depth &&
         copy.max_hit_depth <= program.max_hit_depth;
}

class ClippedField {
 public:
  ClippedField(const sdf::Program& program, glm::vec3 box_min, glm::vec3 box_max, bool clip = true)
      : program_(program),
        centre_(0.5f * (box_min + box_max)),
        half_(0.5f * (box_max - box_min)),
        clip_(clip) {}

  const sdf::Program& program() const { return program_; }

  // eq. 3.3, the exact box distance, here of the export box.
  float box_distance(glm::vec3 p) const {
    const glm::vec3 q = glm::abs(p - centre_) - half_;
    return glm::length(glm::max(q, glm::vec3(0.0f))) + std::min(std::max(q.x, std::max(q.y, q.z)), 0.0f);
  }

  float clip(glm::vec3 p, float d) const { return clip_ ? std::max(d, box_distance(p)) : d; }

  // One point, on the caller's thread.
  float operator()(glm::vec3 p) const {
    return clip(p, sdf::evaluate_distance(program_, p).distance);
  }

  // A batch, multithreaded by the evaluator.
  void evaluate(const glm::vec3* points, size_t count, float* distances) const {
    sdf::evaluate_distances(program_, points, count, distances, nullptr, 0);
    if (clip_) {
      for (size_t i = 0; i < count; ++i) distances[i] = clip(points[i], distances[i]);
    }
  }

  std::vector<float> evaluate(const std::vector<glm::vec3>& points) const {
    std::vector<float> d(points.size());
    evaluate(points.data(), points.size(), d.data());
    return d;
  }

 private:
  const sdf::Program& program_;
  glm::vec3 centre_, half_;
  bool clip_;
};

}  // namespace dfm::mesh
