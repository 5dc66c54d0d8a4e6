// Mesh import (mesh/mesh_import.h): the grid's layout, distances against an analytic
// sphere, and signs on open meshes (the bunny's holes, the teapot) against the exact
// generalized winding number — which the importer only evaluates near the surface.
#include "mesh/mesh_import.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <map>
#include <random>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "mesh/mesh_export.h"
#include "mesh/mesh_query.h"
#include "mesh_test_util.h"

namespace dfm::mesh {
namespace {

using test_util::icosphere;
using test_util::random_points;

sdf::DistanceGrid must_import(const TriangleMesh& m, int resolution, float margin = 0.1f) {
  ImportOptions o;
  o.resolution = resolution;
  o.margin_fraction = margin;
  Result<sdf::DistanceGrid> g = grid_from_mesh(m, o);
  EXPECT_TRUE(g.ok()) << (g.ok() ? "" : g.status().message());
  return g.ok() ? std::move(g.value()) : sdf::DistanceGrid{};
}

TriangleMesh must_read(const std::string& path) {
  Result<TriangleMesh> m = read_mesh_file(path);
  EXPECT_TRUE(m.ok()) << (m.ok() ? "" : m.status().message());
  return m.ok() ? std::move(m.value()) : TriangleMesh{};
}

TEST(MeshImport, GridLayout) {
  // A 2 x 1 x 0.5 box of triangles: longest side 2, margin 0.1 * 2 on each side.
  TriangleMesh box = test_util::cube_mesh();
  for (glm::vec3& v : box.vertices) v = v * glm::vec3(2.0f, 1.0f, 0.5f) + glm::vec3(3.0f, 0.0f, -1.0f);
  const sdf::DistanceGrid g = must_import(box, 25);
  ASSERT_TRUE(g.valid());
  EXPECT_FLOAT_EQ(g.spacing, 2.4f / 24.0f);
  EXPECT_EQ(g.size.x, 25);
  EXPECT_EQ(g.size.y, int(std::ceil(1.4f / g.spacing - 1e-4f)) + 1);
  EXPECT_EQ(g.size.z, int(std::ceil(0.9f / g.spacing - 1e-4f)) + 1);
  EXPECT_NEAR(g.origin.x, 2.8f, 1e-6f);
  EXPECT_NEAR(g.origin.y, -0.2f, 1e-6f);
  EXPECT_NEAR(g.origin.z, -1.2f, 1e-6f);
  // Inside negative, outside positive, exact distances at samples.
  for (int z = 0; z < g.size.z; ++z)
    for (int y = 0; y < g.size.y; ++y)
      for (int x = 0; x < g.size.x; ++x) {
        const glm::vec3 p = g.origin + glm::vec3(x, y, z) * g.spacing;
        const glm::vec3 q = glm::abs(p - glm::vec3(4.0f, 0.5f, -0.75f)) - glm::vec3(1.0f, 0.5f, 0.25f);
        const float exact = glm::length(glm::max(q, glm::vec3(0.0f))) + std::min(std::max(q.x, std::max(q.y, q.z)), 0.0f);
        ASSERT_NEAR(g.at(x, y, z), exact, 2e-6f) << x << " " << y << " " << z;
      }
}

TEST(MeshImport, SphereWithinAVoxel) {
  // A sphere is the distance query's worst case (every face nearly equally far from the
  // points inside), so keep it small: 1280 faces, within 0.002 of the sphere.
  const TriangleMesh sphere = icosphere(3);
  const sdf::DistanceGrid g = must_import(sphere, 64);
  for (const glm::vec3& p : random_points(5000, g.box_min(), g.box_max(), 31)) {
    ASSERT_NEAR(sdf::sample_grid(g, p), glm::length(p) - 1.0f, g.spacing);
  }
  EXPECT_LT(g.values[g.index(g.size.x / 2, g.size.y / 2, g.size.z / 2)], -0.95f);
  // Thread count changes nothing.
  ImportOptions one;
  one.resolution = 64;
  one.threads = 1;
  const Result<sdf::DistanceGrid> serial = grid_from_mesh(sphere, one);
  ASSERT_TRUE(serial.ok());
  EXPECT_EQ(serial.value().values, g.values);
}

// The signs of `g` against the exact winding number at `n` random samples, where the
// winding number is clearly decided (|w - 1/2| > 0.1); returns the number checked.
size_t check_signs_against_exact(const sdf::DistanceGrid& g, const MeshQuery& q, size_t n, uint32_t seed) {
  std::mt19937 rng(seed);
  size_t checked = 0, wrong = 0;
  for (size_t i = 0; i < n; ++i) {
    const int x = int(rng() % uint32_t(g.size.x)), y = int(rng() % uint32_t(g.size.y)), z = int(rng() % uint32_t(g.size.z));
    const glm::dvec3 p = glm::dvec3(g.origin) + glm::dvec3(x, y, z) * double(g.spacing);
    const double w = std::fabs(q.exact_winding_number(p));
    if (std::fabs(w - 0.5) < 0.1 || g.at(x, y, z) == 0.0f) continue;
    ++checked;
    if ((g.at(x, y, z) < 0.0f) != (w > 0.5)) {
      ++wrong;
      ADD_FAILURE() << "sample " << x << " " << y << " " << z << ": w = " << w << ", grid " << g.at(x, y, z);
      if (wrong > 10) return checked;
    }
  }
  return checked;
}

// Samples near the surface are where the importer evaluates winding numbers one by one
// (and where a wrong shortcut would show): check those too.
size_t check_band_against_exact(const sdf::DistanceGrid& g, const MeshQuery& q, size_t n, uint32_t seed) {
  std::mt19937 rng(seed);
  size_t checked = 0;
  for (size_t tries = 0; tries < 200 * n && checked < n; ++tries) {
    const int x = int(rng() % uint32_t(g.size.x)), y = int(rng() % uint32_t(g.size.y)), z = int(rng() % uint32_t(g.size.z));
    if (std::fabs(g.at(x, y, z)) > 3.0f * g.spacing) continue;
    const glm::dvec3 p = glm::dvec3(g.origin) + glm::dvec3(x, y, z) * double(g.spacing);
    const double w = std::fabs(q.exact_winding_number(p));
    if (std::fabs(w - 0.5) < 0.1 || g.at(x, y, z) == 0.0f) continue;
    ++checked;
    EXPECT_EQ(g.at(x, y, z) < 0.0f, w > 0.5) << "sample " << x << " " << y << " " << z << ": w = " << w;
  }
  return checked;
}

TEST(MeshImport, BunnyWithItsOpenBottom) {
  const std::string path = test_util::data_mesh("stanford-bunny.obj");
  if (!test_util::have_file(path)) GTEST_SKIP() << "no " << path;
  const TriangleMesh bunny = must_read(path);
  ASSERT_FALSE(bunny.faces.empty());
  const ExportReport topo = topology_report(bunny);
  EXPECT_FALSE(topo.closed);  // the holes in its bottom
  const sdf::DistanceGrid g = must_import(bunny, 128);
  ASSERT_TRUE(g.valid());
  // Bounding box about [-0.095, 0.033, -0.062]..[0.061, 0.187, 0.059] (data/README.md).
  EXPECT_EQ(std::max({g.size.x, g.size.y, g.size.z}), 128);
  EXPECT_NEAR(g.origin.y, 0.033f - 0.1f * 0.156f, 0.002f);

  // Well inside: the deepest points of the body (0.039 and 0.035 from the surface).
  EXPECT_NEAR(sdf::sample_grid(g, {-0.0013f, 0.0793f, 0.0105f}), -0.0394f, g.spacing);
  EXPECT_NEAR(sdf::sample_grid(g, {-0.02f, 0.09f, 0.01f}), -0.0345f, g.spacing);
  // Well outside: above, beside, and just below the open bottom (under its holes).
  EXPECT_GT(sdf::sample_grid(g, {-0.02f, 0.2f, 0.0f}), 0.0f);
  EXPECT_GT(sdf::sample_grid(g, {0.09f, 0.1f, 0.0f}), 0.0f);

  // The holes: boundary edges (used by one face). Just below each hole is outside; just
  // above it, inside the body — where ray parity through the hole gets it wrong.
  std::map<std::pair<unsigned, unsigned>, int> uses;
  for (const glm::uvec3& f : bunny.faces)
    for (int k = 0; k < 3; ++k) uses[{std::min(f[k], f[(k + 1) % 3]), std::max(f[k], f[(k + 1) % 3])}]++;
  glm::dvec3 hole(0.0);
  size_t border = 0;
  for (const auto& [e, n] : uses) {
    if (n != 1) continue;
    hole += 0.5 * (glm::dvec3(bunny.vertices[e.first]) + glm::dvec3(bunny.vertices[e.second]));
    ++border;
  }
  ASSERT_GT(border, 100u);  // 223 per data/README.md
  hole /= double(border);
  EXPECT_LT(hole.y, 0.06);  // the holes are in the bottom
  Result<MeshQuery> q = MeshQuery::build(bunny);
  ASSERT_TRUE(q.ok());
  const glm::vec3 below(float(hole.x), g.origin.y + 2.0f * g.spacing, float(hole.z));
  EXPECT_GT(sdf::sample_grid(g, below), 0.0f);
  EXPECT_LT(q.value().exact_winding_number(glm::dvec3(below)), 0.3);

  // Samples agree with the exact winding number wherever it is decided.
  EXPECT_GT(check_signs_against_exact(g, q.value(), 3000, 1), 2500u);
  EXPECT_EQ(check_band_against_exact(g, q.value(), 1000, 2), 1000u);

  // The negative samples fill the bunny's volume (its holes are small, so the signed
  // volume of the open mesh is close to the enclosed one).
  size_t inside = 0;
  for (float v : g.values) inside += v < 0.0f;
  const double voxel = double(g.spacing) * g.spacing * g.spacing;
  EXPECT_NEAR(double(inside) * voxel, std::fabs(topo.volume), 0.03 * std::fabs(topo.volume));
}

TEST(MeshImport, TeapotIsSensible) {
  const std::string path = test_util::data_mesh("teapot.obj");
  if (!test_util::have_file(path)) GTEST_SKIP() << "no " << path;
  const TriangleMesh teapot = must_read(path);
  ASSERT_FALSE(teapot.faces.empty());
  EXPECT_FALSE(topology_report(teapot).closed);
  const sdf::DistanceGrid g = must_import(teapot, 96);
  ASSERT_TRUE(g.valid());
  Result<MeshQuery> q = MeshQuery::build(teapot);
  ASSERT_TRUE(q.ok());
  EXPECT_GT(check_signs_against_exact(g, q.value(), 5000, 3), 4000u);
  EXPECT_EQ(check_band_against_exact(g, q.value(), 2000, 4), 2000u);
  // The middle of the pot's body is inside, the corners of the padded box outside.
  glm::vec3 lo(1e9f), hi(-1e9f);
  for (const glm::vec3& v : teapot.vertices) { lo = glm::min(lo, v); hi = glm::max(hi, v); }
  const glm::vec3 centre(0.0f, lo.y + 0.4f * (hi.y - lo.y), 0.0f);
  EXPECT_GT(std::fabs(q.value().exact_winding_number(glm::dvec3(centre))), 0.9);
  EXPECT_LT(sdf::sample_grid(g, centre), 0.0f);
  EXPECT_GT(g.at(0, 0, 0), 0.0f);
  EXPECT_GT(g.at(g.size.x - 1, g.size.y - 1, g.size.z - 1), 0.0f);
}

TEST(MeshImport, BadInputIsRefused) {
  const TriangleMesh cube = test_util::cube_mesh();
  ImportOptions o;
  o.resolution = 4;
  EXPECT_NE(grid_from_mesh(cube, o).status().message().find("resolution"), std::string::npos);
  o.resolution = 513;
  EXPECT_FALSE(grid_from_mesh(cube, o).ok());
  o = ImportOptions{};
  o.margin_fraction = -0.5f;
  EXPECT_NE(grid_from_mesh(cube, o).status().message().find("margin"), std::string::npos);
  o.margin_fraction = std::nanf("");
  EXPECT_FALSE(grid_from_mesh(cube, o).ok());
  TriangleMesh flat;
  flat.vertices = {{0, 0, 0}, {1, 1, 1}, {2, 2, 2}};
  flat.faces = {{0, 1, 2}};
  const auto degenerate = grid_from_mesh(flat, ImportOptions{});
  ASSERT_FALSE(degenerate.ok());
  EXPECT_NE(degenerate.status().message().find("zero area"), std::string::npos) << degenerate.status().message();
  EXPECT_FALSE(grid_from_mesh(TriangleMesh{}, ImportOptions{}).ok());
  TriangleMesh bad = cube;
  bad.faces[5].z = 99;
  EXPECT_NE(grid_from_mesh(bad, ImportOptions{}).status().message().find("refers to vertex 99"), std::string::npos);
}

TEST(MeshImport, CancellationAndProgress) {
  // Cancelled from the progress callback at its first report (the job would take a
  // minute): the workers poll the flag per row and per sign block, so at most the slab
  // each of the two was finishing completes after it (2 of 48 slabs), and the job says so.
  const TriangleMesh sphere = icosphere(5);
  ImportOptions o;
  o.resolution = 384;  // 48 slabs of 8 z-slices
  o.threads = 2;
  std::atomic<bool> cancel{false};
  float at_cancel = -1.0f, furthest = 0.0f;
  const Result<sdf::DistanceGrid> r = grid_from_mesh(sphere, o, [&](float f, const std::string&) {
    furthest = std::max(furthest, f);
    if (at_cancel < 0.0f && f < 1.0f) {
      at_cancel = f;
      cancel.store(true);
    }
  }, &cancel);
  if (at_cancel < 0.0f) {
    // The job ended before its first report, 20 ms in (a machine far faster than this
    // one): then it must have finished with a correct grid.
    ASSERT_TRUE(r.ok()) << r.status().message();
    EXPECT_LT(sdf::sample_grid(r.value(), glm::vec3(0.0f)), 0.0f);
  } else {
    ASSERT_FALSE(r.ok()) << "the import finished despite the cancel flag";
    EXPECT_EQ(r.status().message(), "import cancelled");
    EXPECT_LE(furthest, at_cancel + 2.5f / 48.0f) << "the workers went on after the flag was set";
  }

  float last = -1.0f;
  bool monotone = true;
  o.resolution = 32;
  ASSERT_TRUE(grid_from_mesh(sphere, o, [&](float f, const std::string& stage) {
                EXPECT_EQ(stage, "importing");
                monotone = monotone && f >= last;
                last = f;
              }).ok());
  EXPECT_TRUE(monotone);
  EXPECT_FLOAT_EQ(last, 1.0f);
}

}  // namespace
}  // namespace dfm::mesh
