// The quality report of a mesh (mesh_export.h). Topology is counted here directly from
// the index triples, which says exactly what is wrong with a soup; only the
// self-intersection test is CGAL's (PMP::does_self_intersect, exact predicates).
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <numeric>
#include <unordered_map>
#include <vector>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/orient_polygon_soup.h>
#include <CGAL/Polygon_mesh_processing/polygon_soup_to_polygon_mesh.h>
#include <CGAL/Polygon_mesh_processing/self_intersections.h>
#include <CGAL/Surface_mesh.h>

#include "mesh/clipped_field.h"
#include "mesh/mesh_export.h"

namespace dfm::mesh {
namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
namespace PMP = CGAL::Polygon_mesh_processing;

class UnionFind {
 public:
  explicit UnionFind(size_t n) : parent_(n) { std::iota(parent_.begin(), parent_.end(), size_t(0)); }
  size_t find(size_t x) {
    while (parent_[x] != x) x = parent_[x] = parent_[parent_[x]];
    return x;
  }
  void unite(size_t a, size_t b) { parent_[find(a)] = find(b); }

 private:
  std::vector<size_t> parent_;
};

bool valid_indices(const TriangleMesh& mesh) {
  const size_t n = mesh.vertices.size();
  return std::all_of(mesh.faces.begin(), mesh.faces.end(),
                     [n](const glm::uvec3& f) { return f.x < n && f.y < n && f.z < n; });
}

bool self_intersects(const TriangleMesh& mesh) {
  std::vector<K::Point_3> points;
  points.reserve(mesh.vertices.size());
  for (const glm::vec3& v : mesh.vertices) points.emplace_back(v.x, v.y, v.z);
  std::vector<std::array<size_t, 3>> faces;
  faces.reserve(mesh.faces.size());
  for (const glm::uvec3& f : mesh.faces) faces.push_back({f.x, f.y, f.z});
  try {
    // A halfedge mesh cannot hold a non-manifold soup; orient_polygon_soup splits the
    // offending vertices and edges. Their copies then touch each other, which the test
    // rightly counts: a pinched surface is not embedded.
    if (!PMP::is_polygon_soup_a_polygon_mesh(faces)) PMP::orient_polygon_soup(points, faces);
    CGAL::Surface_mesh<K::Point_3> sm;
    PMP::polygon_soup_to_polygon_mesh(points, faces, sm);
    return PMP::does_self_intersect(sm);
  } catch (const std::exception&) {
    return true;  // CGAL refused the soup: certainly not a clean embedded surface
  }
}

void field_errors(const TriangleMesh& mesh, const ClippedField& field, ExportReport& r) {
  if (!program_is_valid(field.program())) {
    r.max_vertex_error = r.max_face_center_error = std::nan("");
    return;
  }
  std::vector<glm::vec3> at = mesh.vertices;
  std::vector<float> d = field.evaluate(at);
  r.max_vertex_error = 0.0;
  for (float v : d) r.max_vertex_error = std::max(r.max_vertex_error, double(std::fabs(v)));
  at.clear();
  at.reserve(mesh.faces.size());
  for (const glm::uvec3& f : mesh.faces) {
    at.push_back((mesh.vertices[f.x] + mesh.vertices[f.y] + mesh.vertices[f.z]) / 3.0f);
  }
  d = field.evaluate(at);
  r.max_face_center_error = 0.0;
  for (float v : d) r.max_face_center_error = std::max(r.max_face_center_error, double(std::fabs(v)));
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

ExportReport topology_report(const TriangleMesh& mesh) {
  ExportReport r;
  r.vertices = mesh.vertices.size();
  r.faces = mesh.faces.size();
  if (mesh.faces.empty() || !valid_indices(mesh)) return r;  // nothing can be claimed

  // Edges: how many faces use each, and in which direction.
  struct EdgeUse {
    uint32_t forward = 0;  // faces using it as (min -> max)
    uint32_t backward = 0;
  };
  std::unordered_map<uint64_t, EdgeUse> edges;
  edges.reserve(mesh.faces.size() * 2);
  auto key = [](uint32_t a, uint32_t b) { return uint64_t(std::min(a, b)) << 32 | std::max(a, b); };
  for (const glm::uvec3& f : mesh.faces) {
    for (int k = 0; k < 3; ++k) {
      const uint32_t a = f[k], b = f[(k + 1) % 3];
      EdgeUse& e = edges[key(a, b)];
      (a < b ? e.forward : e.backward) += 1;
    }
  }
  bool closed = true, edges_manifold = true, oriented = true;
  for (const auto& [k, e] : edges) {
    const uint32_t uses = e.forward + e.backward;
    if (uses != 2) closed = false;
    if (uses > 2) edges_manifold = false;
    if (e.forward > 1 || e.backward > 1) oriented = false;
  }

  // Vertices: the faces around each must form one fan (joined through edges at it).
  const size_t n = mesh.vertices.size();
  std::vector<uint32_t> start(n + 1, 0);
  for (const glm::uvec3& f : mesh.faces) for (int k = 0; k < 3; ++k) ++start[f[k] + 1];
  for (size_t i = 0; i < n; ++i) start[i + 1] += start[i];
  std::vector<uint32_t> incident(start.back());
  std::vector<uint32_t> fill(start.begin(), start.end() - 1);
  for (uint32_t fi = 0; fi < mesh.faces.size(); ++fi) {
    for (int k = 0; k < 3; ++k) incident[fill[mesh.faces[fi][k]]++] = fi;
  }
  bool vertices_manifold = true;
  std::unordered_map<uint32_t, size_t> first_face_at;  // other end of an edge -> local face
  for (uint32_t v = 0; v < n && vertices_manifold; ++v) {
    const uint32_t count = start[v + 1] - start[v];
    if (count <= 1) continue;
    UnionFind fan(count);
    first_face_at.clear();
    for (uint32_t j = 0; j < count; ++j) {
      const glm::uvec3& f = mesh.faces[incident[start[v] + j]];
      for (int k = 0; k < 3; ++k) {
        if (f[k] == v) continue;
        auto [it, inserted] = first_face_at.emplace(f[k], j);
        if (!inserted) fan.unite(j, it->second);
      }
    }
    const size_t root = fan.find(0);
    for (uint32_t j = 1; j < count; ++j) {
      if (fan.find(j) != root) { vertices_manifold = false; break; }
    }
  }

  // Components through shared vertices, counted over vertices that faces use.
  UnionFind parts(n);
  for (const glm::uvec3& f : mesh.faces) {
    parts.unite(f.x, f.y);
    parts.unite(f.y, f.z);
  }
  size_t components = 0;
  for (uint32_t v = 0; v < n; ++v) {
    if (start[v + 1] > start[v] && parts.find(v) == v) ++components;
  }

  // Divergence theorem: sum of signed tetrahedra against the origin.
  double volume = 0.0;
  for (const glm::uvec3& f : mesh.faces) {
    const glm::dvec3 a(mesh.vertices[f.x]), b(mesh.vertices[f.y]), c(mesh.vertices[f.z]);
    volume += glm::dot(a, glm::cross(b, c)) / 6.0;
  }

  r.components = components;
  r.closed = closed;
  r.manifold = edges_manifold && vertices_manifold;
  r.oriented = oriented;
  r.volume = volume;
  return r;
}

ExportReport quality_report(const TriangleMesh& mesh, const sdf::Program& program) {
  const auto t0 = std::chrono::steady_clock::now();
  ExportReport r = topology_report(mesh);
  if (!mesh.faces.empty() && valid_indices(mesh)) {
    r.self_intersecting = self_intersects(mesh);
    field_errors(mesh, ClippedField(program, glm::vec3(0.0f), glm::vec3(0.0f), false), r);
  }
  r.seconds = seconds_since(t0);
  return r;
}

ExportReport quality_report(const TriangleMesh& mesh, const sdf::Program& program,
                            glm::vec3 box_min, glm::vec3 box_max) {
  const auto t0 = std::chrono::steady_clock::now();
  ExportReport r = topology_report(mesh);
  if (!mesh.faces.empty() && valid_indices(mesh)) {
    r.self_intersecting = self_intersects(mesh);
    field_errors(mesh, ClippedField(program, box_min, box_max, true), r);
  }
  r.seconds = seconds_since(t0);
  return r;
}

}  // namespace dfm::mesh
