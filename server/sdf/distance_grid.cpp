#include "sdf/distance_grid.h"

#include <algorithm>
#include <cmath>

namespace dfm::sdf {

float sample_grid(const DistanceGrid& grid, glm::vec3 p) {
  const glm::vec3 lo = grid.box_min();
  const glm::vec3 hi = grid.box_max();
  const glm::vec3 q = glm::clamp(p, lo, hi);
  const float outside = glm::length(p - q);
  // Sample coordinates of q, and the cell it lies in (the last cell for q on the far face).
  const glm::vec3 s = (q - lo) / grid.spacing;
  const glm::ivec3 last = grid.size - 2;
  const glm::ivec3 c = glm::clamp(glm::ivec3(glm::floor(s)), glm::ivec3(0), last);
  const glm::vec3 f = glm::clamp(s - glm::vec3(c), glm::vec3(0.0f), glm::vec3(1.0f));
  auto lerp = [](float a, float b, float t) { return a + (b - a) * t; };
  const float c00 = lerp(grid.at(c.x, c.y, c.z), grid.at(c.x + 1, c.y, c.z), f.x);
  const float c10 = lerp(grid.at(c.x, c.y + 1, c.z), grid.at(c.x + 1, c.y + 1, c.z), f.x);
  const float c01 = lerp(grid.at(c.x, c.y, c.z + 1), grid.at(c.x + 1, c.y, c.z + 1), f.x);
  const float c11 = lerp(grid.at(c.x, c.y + 1, c.z + 1), grid.at(c.x + 1, c.y + 1, c.z + 1), f.x);
  const float inside = lerp(lerp(c00, c10, f.y), lerp(c01, c11, f.y), f.z);
  return outside + inside;
}

}  // namespace dfm::sdf
