// A sampled (explicit) distance field, §3.9: samples on a regular grid, trilinear inside
// the grid's box; outside, the distance to the box plus the value at the nearest boundary
// point. Shared by the mesh importer (mesh/), the scene's assets (scene/), the CPU
// evaluator (sdf/) and the GPU upload (render/). GLM only.
#pragma once

#include <cstddef>
#include <vector>

#include "sdf/glsl.h"

namespace dfm::sdf {

struct DistanceGrid {
  glm::ivec3 size{0};          // samples along x, y, z (each >= 2)
  glm::vec3 origin{0.0f};      // world position of sample (0, 0, 0)
  float spacing = 1.0f;        // world distance between neighbouring samples (> 0)
  std::vector<float> values;   // size.x * size.y * size.z samples, x fastest, then y, z

  size_t index(int x, int y, int z) const {
    return (static_cast<size_t>(z) * size.y + y) * size.x + x;
  }
  float at(int x, int y, int z) const { return values[index(x, y, z)]; }
  glm::vec3 box_min() const { return origin; }
  glm::vec3 box_max() const { return origin + glm::vec3(size - 1) * spacing; }
  size_t byte_size() const { return values.size() * sizeof(float); }
  bool valid() const {
    return size.x >= 2 && size.y >= 2 && size.z >= 2 && spacing > 0.0f &&
           values.size() == static_cast<size_t>(size.x) * size.y * size.z;
  }
};

}  // namespace dfm::sdf

namespace dfm::sdf {

// The grid's field at `p` (world units): trilinear between the eight samples around p
// inside the box; outside, |p - q| + field(q) with q the nearest point of the box. This
// is 1-Lipschitz inside the box wherever the samples are; outside it grows by up to √2
// per unit (a face plus the field's slope along it), so the catalogue gives the kind √2.
float sample_grid(const DistanceGrid& grid, glm::vec3 p);

}  // namespace dfm::sdf
