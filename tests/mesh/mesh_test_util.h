// Helpers shared by the mesh layer's tests: scenes built through the graph's edits, and
// meshes made procedurally so the tests need no data files unless they say so.
#pragma once

#include <cmath>
#include <fstream>
#include <map>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "mesh/mesh_io.h"
#include "scene/flatten.h"
#include "scene/graph.h"
#include "scene/scene_test_util.h"

namespace dfm::mesh::test_util {

using scene::NodeId;
using scene::NodeKind;
using scene::SceneGraph;
using scene::test_util::must_add;

// A sphere of `radius` at `centre` added to `g`.
inline void add_sphere(SceneGraph& g, float radius, glm::vec3 centre = glm::vec3(0.0f)) {
  const NodeId s = must_add(g, NodeKind::kSphere, {{"radius", {radius}}});
  if (centre != glm::vec3(0.0f)) {
    must_add(g, NodeKind::kRigidTransform, {{"translation", {centre.x, centre.y, centre.z}}}, {s});
  }
}

inline sdf::Program sphere_program(float radius = 1.0f) {
  SceneGraph g;
  add_sphere(g, radius);
  return scene::flatten_scene(g).program;
}

// The exact box of full extents `size` (eq. 3.3) centred at the origin.
inline sdf::Program box_program(glm::vec3 size) {
  SceneGraph g;
  must_add(g, NodeKind::kBox, {{"size", {size.x, size.y, size.z}}, {"exact", {1.0f}}});
  return scene::flatten_scene(g).program;
}

// The unit cube [0,1]^3 as 8 vertices and 12 outward triangles.
inline TriangleMesh cube_mesh() {
  TriangleMesh m;
  for (int i = 0; i < 8; ++i) m.vertices.emplace_back(float(i & 1), float((i >> 1) & 1), float((i >> 2) & 1));
  const unsigned quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& q : quads) {
    m.faces.emplace_back(q[0], q[1], q[2]);
    m.faces.emplace_back(q[0], q[2], q[3]);
  }
  return m;
}

// An icosahedron subdivided `levels` times and pushed onto the sphere of `radius`
// (20 * 4^levels outward triangles).
inline TriangleMesh icosphere(int levels, float radius = 1.0f) {
  const float t = (1.0f + std::sqrt(5.0f)) / 2.0f;
  TriangleMesh m;
  m.vertices = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
                {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  m.faces = {{0, 11, 5}, {0, 5, 1}, {0, 1, 7}, {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
             {11, 10, 2}, {10, 7, 6}, {7, 1, 8}, {3, 9, 4}, {3, 4, 2}, {3, 2, 6}, {3, 6, 8},
             {3, 8, 9}, {4, 9, 5}, {2, 4, 11}, {6, 2, 10}, {8, 6, 7}, {9, 8, 1}};
  for (int l = 0; l < levels; ++l) {
    std::map<std::pair<unsigned, unsigned>, unsigned> mid;
    auto midpoint = [&](unsigned a, unsigned b) {
      const auto key = std::make_pair(std::min(a, b), std::max(a, b));
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      m.vertices.push_back(0.5f * (m.vertices[a] + m.vertices[b]));
      return mid[key] = unsigned(m.vertices.size() - 1);
    };
    std::vector<glm::uvec3> next;
    for (const glm::uvec3& f : m.faces) {
      const unsigned a = midpoint(f.x, f.y), b = midpoint(f.y, f.z), c = midpoint(f.z, f.x);
      next.insert(next.end(), {{f.x, a, c}, {f.y, b, a}, {f.z, c, b}, {a, b, c}});
    }
    m.faces = std::move(next);
  }
  for (glm::vec3& v : m.vertices) v = radius * glm::normalize(v);
  return m;
}

inline std::vector<glm::vec3> random_points(size_t n, glm::vec3 lo, glm::vec3 hi, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  std::vector<glm::vec3> points(n);
  for (glm::vec3& p : points) p = lo + (hi - lo) * glm::vec3(u(rng), u(rng), u(rng));
  return points;
}

// Uniform random points on the sphere of `radius`.
inline std::vector<glm::vec3> sphere_points(size_t n, float radius, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> g(0.0f, 1.0f);
  std::vector<glm::vec3> points(n);
  for (glm::vec3& p : points) {
    glm::vec3 v(g(rng), g(rng), g(rng));
    while (glm::length(v) < 1e-3f) v = glm::vec3(g(rng), g(rng), g(rng));
    p = radius * glm::normalize(v);
  }
  return points;
}

inline std::string data_mesh(const std::string& name) { return std::string(DFM_MESH_DATA_DIR) + "/" + name; }

inline bool have_file(const std::string& path) { return std::ifstream(path).good(); }

}  // namespace dfm::mesh::test_util
