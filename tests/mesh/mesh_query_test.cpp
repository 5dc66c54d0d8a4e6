// Mesh queries (mesh/mesh_query.h): exact distances against hand-worked values, winding
// numbers against their closed-form values, and the fast (hierarchical) winding number
// against the exact sum.
#include "mesh/mesh_query.h"

#include <cmath>
#include <vector>

#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <gtest/gtest.h>

#include "mesh_test_util.h"

namespace dfm::mesh {
namespace {

using test_util::cube_mesh;
using test_util::icosphere;
using test_util::random_points;

MeshQuery build(const TriangleMesh& m) {
  Result<MeshQuery> q = MeshQuery::build(m);
  EXPECT_TRUE(q.ok()) << (q.ok() ? "" : q.status().message());
  return std::move(q.value());
}

TEST(MeshQuery, DistanceToTheUnitCube) {
  const MeshQuery q = build(cube_mesh());
  EXPECT_EQ(q.face_count(), 12u);
  EXPECT_NEAR(q.area(), 6.0, 1e-6);
  EXPECT_NEAR(q.distance({2.0, 0.5, 0.5}), 1.0, 1e-6);               // off a face
  EXPECT_NEAR(q.distance({2.0, 2.0, 0.5}), std::sqrt(2.0), 1e-6);    // off an edge
  EXPECT_NEAR(q.distance({-1.0, -1.0, -1.0}), std::sqrt(3.0), 1e-6);  // off a corner
  EXPECT_NEAR(q.distance({0.5, 0.5, 0.4}), 0.4, 1e-6);               // inside: nearest face
  const glm::dvec3 c = q.closest_point({0.25, 3.0, 0.75});
  EXPECT_NEAR(c.x, 0.25, 1e-6);
  EXPECT_NEAR(c.y, 1.0, 1e-6);
  EXPECT_NEAR(c.z, 0.75, 1e-6);
}

TEST(MeshQuery, HintsNeverChangeTheAnswer) {
  // A hint only seeds the search; a stale or far-away one must still give the exact
  // nearest point.
  const MeshQuery q = build(icosphere(3));
  MeshQuery::Hint hint;
  for (const glm::vec3& p : random_points(2000, glm::vec3(-2.0f), glm::vec3(2.0f), 3)) {
    const double plain = q.distance(glm::dvec3(p));
    EXPECT_NEAR(q.distance(glm::dvec3(p), &hint), plain, 1e-6);
    EXPECT_GE(hint.face, 0);
  }
  MeshQuery::Hint far{0};
  EXPECT_NEAR(q.distance({0.0, 0.0, -3.0}, &far), q.distance({0.0, 0.0, -3.0}), 1e-6);
}

// The distance to the mesh by CGAL's AABB tree: the reference.
class CgalDistance {
 public:
  explicit CgalDistance(const TriangleMesh& m) {
    for (const glm::uvec3& f : m.faces) {
      const glm::vec3 a = m.vertices[f.x], b = m.vertices[f.y], c = m.vertices[f.z];
      const K::Triangle_3 t(K::Point_3(a.x, a.y, a.z), K::Point_3(b.x, b.y, b.z), K::Point_3(c.x, c.y, c.z));
      if (!t.is_degenerate()) triangles_.push_back(t);
    }
    tree_.insert(triangles_.cbegin(), triangles_.cend());
    tree_.build();
    tree_.accelerate_distance_queries();
  }
  double operator()(glm::dvec3 p) const {
    return std::sqrt(CGAL::to_double(tree_.squared_distance(K::Point_3(p.x, p.y, p.z))));
  }

 private:
  using K = CGAL::Exact_predicates_inexact_constructions_kernel;
  using Primitive = CGAL::AABB_triangle_primitive<K, std::vector<K::Triangle_3>::const_iterator>;
  std::vector<K::Triangle_3> triangles_;
  CGAL::AABB_tree<CGAL::AABB_traits<K, Primitive>> tree_;
};

void expect_distances_match_cgal(const TriangleMesh& m, size_t n, uint32_t seed) {
  const MeshQuery q = build(m);
  const CgalDistance reference(m);
  glm::vec3 lo(1e30f), hi(-1e30f);
  for (const glm::vec3& v : m.vertices) { lo = glm::min(lo, v); hi = glm::max(hi, v); }
  const glm::vec3 pad = 0.3f * (hi - lo);
  MeshQuery::Hint hint;
  for (const glm::vec3& p : random_points(n, lo - pad, hi + pad, seed)) {
    const double expected = reference(glm::dvec3(p));
    // Single precision, like the mesh's coordinates.
    ASSERT_NEAR(q.distance(glm::dvec3(p)), expected, 1e-6 * (1.0 + expected)) << p.x << " " << p.y << " " << p.z;
    ASSERT_NEAR(q.distance(glm::dvec3(p), &hint), expected, 1e-6 * (1.0 + expected));
  }
  // Points on the surface itself: distance zero.
  for (size_t f = 0; f < m.faces.size(); f += 97) {
    const glm::dvec3 c = (glm::dvec3(m.vertices[m.faces[f].x]) + glm::dvec3(m.vertices[m.faces[f].y]) +
                          glm::dvec3(m.vertices[m.faces[f].z])) / 3.0;
    ASSERT_NEAR(q.distance(c), 0.0, 1e-6);
  }
}

TEST(MeshQuery, DistancesMatchCgalsAabbTree) {
  expect_distances_match_cgal(icosphere(4), 3000, 41);
  const std::string path = test_util::data_mesh("stanford-bunny.obj");
  if (!test_util::have_file(path)) GTEST_SKIP() << "no " << path;
  const Result<TriangleMesh> bunny = read_mesh_file(path);
  ASSERT_TRUE(bunny.ok()) << bunny.status().message();
  expect_distances_match_cgal(bunny.value(), 3000, 43);
}

TEST(MeshQuery, WindingNumberOfAClosedMesh) {
  const MeshQuery q = build(cube_mesh());
  EXPECT_NEAR(q.exact_winding_number({0.5, 0.5, 0.5}), 1.0, 1e-12);
  EXPECT_NEAR(q.exact_winding_number({0.01, 0.9, 0.2}), 1.0, 1e-12);
  EXPECT_NEAR(q.exact_winding_number({1.5, 0.5, 0.5}), 0.0, 1e-12);
  EXPECT_NEAR(q.exact_winding_number({-3.0, 7.0, 2.0}), 0.0, 1e-12);
  // Reversed orientation: -1 inside (and |w| > 1/2 still means inside).
  TriangleMesh flipped = cube_mesh();
  for (glm::uvec3& f : flipped.faces) std::swap(f.y, f.z);
  EXPECT_NEAR(build(flipped).exact_winding_number({0.5, 0.5, 0.5}), -1.0, 1e-12);
}

TEST(MeshQuery, WindingNumberOfAnOpenHemisphereIsHalfAtItsCentre) {
  // The upper half of a sphere subtends 2 pi at the centre: w = 1/2 exactly in the
  // limit of fine tessellation; above it tends to 1, far below to 0.
  TriangleMesh sphere = icosphere(5);
  TriangleMesh cap;
  cap.vertices = sphere.vertices;
  for (const glm::uvec3& f : sphere.faces) {
    const glm::vec3 c = (sphere.vertices[f.x] + sphere.vertices[f.y] + sphere.vertices[f.z]) / 3.0f;
    if (c.y > 0.0f) cap.faces.push_back(f);
  }
  const MeshQuery q = build(cap);
  EXPECT_NEAR(q.exact_winding_number({0.0, 0.0, 0.0}), 0.5, 5e-3);
  // Elsewhere on the axis, w = 1/2 +- half the base disk's solid angle over 4 pi
  // (closing the cap with the disk gives 1 inside, 0 outside):
  // at height y, w = 1/2 + y / (2 sqrt(1 + y^2)).
  for (double y : {0.9, 0.3, -0.5, -20.0}) {
    EXPECT_NEAR(q.exact_winding_number({0.0, y, 0.0}), 0.5 + y / (2.0 * std::sqrt(1.0 + y * y)), 5e-3) << y;
  }
  // The centre is the fast approximation's worst case (every face equally far).
  EXPECT_NEAR(q.winding_number({0.0, 0.0, 0.0}), q.exact_winding_number({0.0, 0.0, 0.0}),
              MeshQuery::kWindingError);
}

TEST(MeshQuery, FastWindingNumberMatchesTheExactSum) {
  const MeshQuery q = build(icosphere(4));  // 5120 faces: a deep hierarchy
  double worst = 0.0, sum = 0.0;
  for (const glm::vec3& p : random_points(3000, glm::vec3(-3.0f), glm::vec3(3.0f), 5)) {
    const double exact = q.exact_winding_number(glm::dvec3(p));
    const double fast = q.winding_number(glm::dvec3(p));
    worst = std::max(worst, std::fabs(fast - exact));
    sum += std::fabs(fast - exact);
    if (std::fabs(glm::length(p) - 1.0f) > 0.01f) {  // the polyhedron is not quite the sphere
      ASSERT_NEAR(exact, glm::length(p) < 1.0f ? 1.0 : 0.0, 1e-9) << p.x << " " << p.y << " " << p.z;
    }
  }
  EXPECT_LT(worst, MeshQuery::kWindingError);
  EXPECT_LT(sum / 3000.0, 3e-3);
  // A larger beta is more accurate (more exact work), a smaller one less: the error
  // must follow, or the far-field expansion is wrong.
  double worst2 = 0.0, worst4 = 0.0;
  for (const glm::vec3& p : random_points(3000, glm::vec3(-3.0f), glm::vec3(3.0f), 5)) {
    const double exact = q.exact_winding_number(glm::dvec3(p));
    worst2 = std::max(worst2, std::fabs(q.winding_number(glm::dvec3(p), 2.0) - exact));
    worst4 = std::max(worst4, std::fabs(q.winding_number(glm::dvec3(p), 4.0) - exact));
  }
  EXPECT_LT(worst4, worst);
  EXPECT_LT(worst, worst2);
  EXPECT_GT(worst2, 0.0);
}

TEST(MeshQuery, FastWindingNumberOnTheBunny) {
  const std::string path = test_util::data_mesh("stanford-bunny.obj");
  if (!test_util::have_file(path)) GTEST_SKIP() << "no " << path;
  const Result<TriangleMesh> bunny = read_mesh_file(path);
  ASSERT_TRUE(bunny.ok()) << bunny.status().message();
  const MeshQuery q = build(bunny.value());
  double worst = 0.0;
  for (const glm::vec3& p : random_points(200, glm::vec3(-0.11f, 0.02f, -0.08f), glm::vec3(0.08f, 0.2f, 0.08f), 9)) {
    worst = std::max(worst, std::fabs(q.winding_number(glm::dvec3(p)) - q.exact_winding_number(glm::dvec3(p))));
  }
  EXPECT_LT(worst, MeshQuery::kWindingError);
}

TEST(MeshQuery, DegenerateMeshesAreRefused) {
  TriangleMesh flat;
  flat.vertices = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}};
  flat.faces = {{0, 1, 2}};
  const Result<MeshQuery> q = MeshQuery::build(flat);
  ASSERT_FALSE(q.ok());
  EXPECT_NE(q.status().message().find("zero area"), std::string::npos) << q.status().message();
  EXPECT_FALSE(MeshQuery::build(TriangleMesh{}).ok());
  // A zero-area face among good ones is left out, not fatal.
  TriangleMesh cube = cube_mesh();
  cube.vertices.push_back({5, 5, 5});
  cube.faces.emplace_back(0u, 0u, 8u);  // repeats vertex 0: zero area
  const Result<MeshQuery> ok = MeshQuery::build(cube);
  ASSERT_TRUE(ok.ok());
  EXPECT_EQ(ok.value().face_count(), 12u);
}

}  // namespace
}  // namespace dfm::mesh
