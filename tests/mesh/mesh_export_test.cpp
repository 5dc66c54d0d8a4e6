// Mesh export (mesh/mesh_export.h) against analytic shapes: the sphere's mesh is measured
// against the sphere both ways (Hausdorff), disjoint objects all come out, dual
// contouring keeps a box's edges sharp, and a cancelled job stops at its next check.
#include "mesh/mesh_export.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <future>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "mesh/mesh_import.h"
#include "mesh/mesh_query.h"
#include "mesh_test_util.h"
#include "sdf/distance_grid.h"

namespace dfm::mesh {
namespace {

using test_util::add_sphere;
using test_util::box_program;
using test_util::random_points;
using test_util::sphere_points;
using test_util::sphere_program;

ExportResult must_export(const sdf::Program& program, const ExportOptions& o) {
  Result<ExportResult> r = export_mesh(program, o);
  EXPECT_TRUE(r.ok()) << (r.ok() ? "" : r.status().message());
  return r.ok() ? std::move(r.value()) : ExportResult{};
}

// Component labels of a mesh's vertices (through shared faces) and their count.
std::vector<int> vertex_components(const TriangleMesh& m, int& count) {
  std::vector<int> parent(m.vertices.size());
  for (size_t i = 0; i < parent.size(); ++i) parent[i] = int(i);
  auto find = [&](int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (const glm::uvec3& f : m.faces) {
    parent[find(int(f.x))] = find(int(f.y));
    parent[find(int(f.y))] = find(int(f.z));
  }
  std::vector<int> label(m.vertices.size(), -1), root_label(m.vertices.size(), -1);
  count = 0;
  for (size_t i = 0; i < parent.size(); ++i) {
    const int r = find(int(i));
    if (root_label[r] < 0) root_label[r] = count++;
    label[i] = root_label[r];
  }
  return label;
}

TEST(MeshExport, SphereDelaunayIsCloseToTheSphereBothWays) {
  const sdf::Program sphere = sphere_program(1.0f);
  ExportOptions o;
  o.box_min = glm::vec3(-1.2f);
  o.box_max = glm::vec3(1.2f);
  const ExportResult r = must_export(sphere, o);
  const TriangleMesh& m = r.mesh;
  ASSERT_GT(m.faces.size(), 100u);
  EXPECT_TRUE(r.report.closed);
  EXPECT_TRUE(r.report.manifold);
  EXPECT_TRUE(r.report.oriented);
  EXPECT_FALSE(r.report.self_intersecting);
  EXPECT_EQ(r.report.components, 1u);
  EXPECT_EQ(r.report.vertices, m.vertices.size());
  EXPECT_EQ(r.report.faces, m.faces.size());
  // Outward orientation: positive volume close to 4/3 pi (inscribed, so a bit less).
  EXPECT_GT(r.report.volume, 0.97 * 4.0 / 3.0 * M_PI);
  EXPECT_LT(r.report.volume, 4.0 / 3.0 * M_PI);
  // Vertices are bisected onto the surface to 1e-6 of the box diagonal.
  EXPECT_LT(r.report.max_vertex_error, 1e-4);

  // Hausdorff distance to the analytic sphere <= 0.5% of the radius: mesh -> sphere at
  // every vertex and face centroid (the farthest points of a facet inscribed in a sphere
  // are near its circumcentre, and the centroid of a well-shaped facet is close to it),
  // and sphere -> mesh at random points of the sphere.
  double mesh_to_sphere = 0.0;
  for (const glm::vec3& v : m.vertices) mesh_to_sphere = std::max(mesh_to_sphere, std::fabs(glm::length(glm::dvec3(v)) - 1.0));
  for (const glm::uvec3& f : m.faces) {
    const glm::dvec3 c = (glm::dvec3(m.vertices[f.x]) + glm::dvec3(m.vertices[f.y]) + glm::dvec3(m.vertices[f.z])) / 3.0;
    mesh_to_sphere = std::max(mesh_to_sphere, std::fabs(glm::length(c) - 1.0));
  }
  EXPECT_LE(mesh_to_sphere, 0.005);
  EXPECT_NEAR(r.report.max_face_center_error, mesh_to_sphere, 1e-4);  // the report agrees
  Result<MeshQuery> q = MeshQuery::build(m);
  ASSERT_TRUE(q.ok()) << q.status().message();
  double sphere_to_mesh = 0.0;
  MeshQuery::Hint hint;
  for (const glm::vec3& p : sphere_points(4000, 1.0f, 17)) {
    sphere_to_mesh = std::max(sphere_to_mesh, q.value().distance(glm::dvec3(p), &hint));
  }
  EXPECT_LE(sphere_to_mesh, 0.005);

  // Back in as a grid whose spacing is the resolution's voxel: within one voxel of the
  // sphere's distance everywhere in the grid's box.
  ImportOptions io;
  io.resolution = 64;
  const Result<sdf::DistanceGrid> grid = grid_from_mesh(m, io);
  ASSERT_TRUE(grid.ok()) << grid.status().message();
  const sdf::DistanceGrid& g = grid.value();
  const float voxel = g.spacing;
  EXPECT_NEAR(voxel, 2.0f * 1.2f / 63.0f, 0.01f * voxel);  // longest side 2 (+10% each side)
  for (const glm::vec3& p : random_points(3000, g.box_min(), g.box_max(), 23)) {
    ASSERT_NEAR(sdf::sample_grid(g, p), glm::length(p) - 1.0f, voxel) << p.x << " " << p.y << " " << p.z;
  }
}

TEST(MeshExport, DisjointObjectsAllComeOut) {
  // Fig. 5.25. Two spheres, and a third one far off in a corner that is smaller than the
  // seed grid's cell (0.0625) and than a facet (0.14): random rays from the centre would
  // miss it, and no sample of the grid is inside it.
  scene::SceneGraph g;
  add_sphere(g, 0.5f, {-1.0f, 0.0f, 0.0f});
  add_sphere(g, 0.5f, {1.0f, 0.0f, 0.0f});
  const glm::vec3 tiny_centre(1.71f, 1.73f, 1.69f);
  const float tiny_radius = 0.02f;
  add_sphere(g, tiny_radius, tiny_centre);
  const sdf::Program program = scene::flatten_scene(g).program;
  ExportOptions o;
  o.box_min = glm::vec3(-2.0f);
  o.box_max = glm::vec3(2.0f);
  const ExportResult r = must_export(program, o);
  EXPECT_EQ(r.report.components, 3u);
  EXPECT_TRUE(r.report.closed);
  EXPECT_TRUE(r.report.manifold);
  int count = 0;
  const std::vector<int> label = vertex_components(r.mesh, count);
  ASSERT_EQ(count, 3);
  // Each component lies on one of the spheres.
  std::vector<int> seen(3, 0);
  for (size_t i = 0; i < r.mesh.vertices.size(); ++i) {
    const glm::vec3 v = r.mesh.vertices[i];
    const int which = std::fabs(glm::length(v - tiny_centre) - tiny_radius) < 1e-3f ? 2 : (v.x < 0.0f ? 0 : 1);
    seen[which] |= 1 << label[i];
  }
  for (int s = 0; s < 3; ++s) EXPECT_EQ(__builtin_popcount(unsigned(seen[s])), 1) << "sphere " << s;
  EXPECT_NE(seen[0], seen[1]);
  EXPECT_NE(seen[1], seen[2]);
  EXPECT_NE(seen[0], seen[2]);
}

TEST(MeshExport, PreviewKeepsTheBoxSharp) {
  // Fig. 5.26's weakness of Delaunay refinement: dual contouring puts vertices on the
  // box's edges and corners. Unit box, grid of 128 samples over [-1, 1] (faces at 0.5
  // fall between samples).
  const sdf::Program box = box_program(glm::vec3(1.0f));
  ExportOptions o;
  o.mode = ExportMode::kPreview;
  o.preview_resolution = 128;
  o.box_min = glm::vec3(-1.0f);
  o.box_max = glm::vec3(1.0f);
  const ExportResult r = must_export(box, o);
  EXPECT_TRUE(r.report.closed);
  EXPECT_TRUE(r.report.manifold);
  EXPECT_TRUE(r.report.oriented);
  EXPECT_FALSE(r.report.self_intersecting);
  EXPECT_EQ(r.report.components, 1u);
  EXPECT_NEAR(r.report.volume, 1.0, 1e-4);  // sharp: marching cubes would chamfer ~1%
  const float cell = 2.0f / 127.0f;
  const float tol = 0.01f * cell;
  // Every vertex on the box's surface...
  EXPECT_LT(r.report.max_vertex_error, tol);
  // ...and the mesh covers every edge and corner to within 1% of a cell.
  Result<MeshQuery> q = MeshQuery::build(r.mesh);
  ASSERT_TRUE(q.ok());
  double worst = 0.0;
  int on_corners = 0;
  for (int c = 0; c < 8; ++c) {
    const glm::vec3 corner(c & 1 ? 0.5f : -0.5f, c & 2 ? 0.5f : -0.5f, c & 4 ? 0.5f : -0.5f);
    for (const glm::vec3& v : r.mesh.vertices) {
      if (glm::length(v - corner) < tol) { ++on_corners; break; }
    }
    for (int axis = 0; axis < 3; ++axis) {
      if (corner[axis] > 0.0f) continue;  // each edge once, from its lower corner
      for (int k = 0; k <= 100; ++k) {
        glm::vec3 p = corner;
        p[axis] = -0.5f + float(k) / 100.0f;
        worst = std::max(worst, q.value().distance(glm::dvec3(p)));
      }
    }
  }
  EXPECT_EQ(on_corners, 8);
  EXPECT_LT(worst, tol);
}

// A box turned 30 degrees about (1, 1, 0) and moved: edges and corners no longer align
// with the grid, and near the corners cells hold two separate pieces of surface, which a
// single vertex per cell would pinch (closed, manifold and oriented all failed before
// vertices were made per patch).
sdf::Program turned_box(float degrees) {
  scene::SceneGraph g;
  const scene::NodeId b = test_util::must_add(g, scene::NodeKind::kBox, {{"size", {1, 1, 1}}, {"exact", {1}}});
  const float half = degrees * float(M_PI) / 360.0f, s = std::sin(half) / std::sqrt(2.0f);
  test_util::must_add(g, scene::NodeKind::kRigidTransform,
                      {{"rotation", {s, s, 0.0f, std::cos(half)}}, {"translation", {0.05f, 0.03f, -0.02f}}}, {b});
  return scene::flatten_scene(g).program;
}

TEST(MeshExport, PreviewOfATurnedBoxIsClosedAndManifold) {
  for (float degrees : {30.0f, 45.0f}) {
    SCOPED_TRACE(degrees);
    ExportOptions o;
    o.mode = ExportMode::kPreview;
    o.preview_resolution = 64;
    o.box_min = glm::vec3(-1.0f);
    o.box_max = glm::vec3(1.0f);
    const ExportResult r = must_export(turned_box(degrees), o);
    EXPECT_TRUE(r.report.closed);
    EXPECT_TRUE(r.report.manifold);
    EXPECT_TRUE(r.report.oriented);
    EXPECT_FALSE(r.report.self_intersecting);
    EXPECT_EQ(r.report.components, 1u);
    EXPECT_NEAR(r.report.volume, 1.0, 1e-3);
    // Cells the box's edge passes near but not through cannot hold a vertex on it; the
    // worst seen is 0.27 of a cell at 45 degrees.
    EXPECT_LT(r.report.max_vertex_error, 0.35 * 2.0 / 63.0);
  }
}

TEST(MeshExport, PreviewOfASphere) {
  ExportOptions o;
  o.mode = ExportMode::kPreview;
  o.preview_resolution = 64;
  o.box_min = glm::vec3(-1.25f);
  o.box_max = glm::vec3(1.25f);
  const ExportResult r = must_export(sphere_program(1.0f), o);
  EXPECT_TRUE(r.report.closed);
  EXPECT_TRUE(r.report.manifold);
  EXPECT_TRUE(r.report.oriented);
  EXPECT_EQ(r.report.components, 1u);
  const double cell = 2.5 / 63.0;
  EXPECT_LT(r.report.max_vertex_error, 0.05 * cell);
  EXPECT_LT(r.report.max_face_center_error, 0.05 * cell);
  EXPECT_NEAR(r.report.volume, 4.0 / 3.0 * M_PI, 0.01 * 4.0 / 3.0 * M_PI);
}

TEST(MeshExport, TheBoxCutsObjectsClosed) {
  // Half of a sphere inside the box: the cut is closed by the box's face.
  ExportOptions o;
  o.mode = ExportMode::kPreview;
  o.preview_resolution = 96;
  o.box_min = glm::vec3(0.0f, -1.5f, -1.5f);
  o.box_max = glm::vec3(1.5f, 1.5f, 1.5f);
  const ExportResult r = must_export(sphere_program(1.0f), o);
  EXPECT_TRUE(r.report.closed);
  EXPECT_TRUE(r.report.oriented);
  EXPECT_NEAR(r.report.volume, 2.0 / 3.0 * M_PI, 0.01 * 2.0 / 3.0 * M_PI);
  for (const glm::vec3& v : r.mesh.vertices) EXPECT_GE(v.x, -1e-6f);
}

TEST(MeshExport, ProgressStagesInOrder) {
  std::vector<std::string> stages;
  float last = -1.0f;
  bool monotone = true;
  ExportOptions o;
  o.box_min = glm::vec3(-1.2f);
  o.box_max = glm::vec3(1.2f);
  o.facet_size = 0.2;
  const Result<ExportResult> r = export_mesh(sphere_program(), o, [&](float f, const std::string& stage) {
    if (f < last) monotone = false;
    last = f;
    if (stages.empty() || stages.back() != stage) stages.push_back(stage);
  });
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_TRUE(monotone);
  EXPECT_FLOAT_EQ(last, 1.0f);
  EXPECT_EQ(stages, (std::vector<std::string>{"sampling", "meshing", "checking"}));
}

TEST(MeshExport, CancellationFromAnotherThreadStopsAtTheNextCheck) {
  // A job that would run for minutes (facet size 0.002 on a unit sphere). Its first
  // progress report inside the long stage (Mesh_3's refinement, or dual contouring's
  // sampling) hands over to another thread, which sets the cancel flag while the job
  // waits; then the job must stop at its next poll: its progress grows no further and
  // it never reaches the checking stage. Events only, so a fast machine cannot finish first.
  for (ExportMode mode : {ExportMode::kDelaunay, ExportMode::kPreview}) {
    SCOPED_TRACE(mode == ExportMode::kDelaunay ? "Delaunay" : "preview");
    ExportOptions o;
    o.mode = mode;
    o.box_min = glm::vec3(-1.2f);
    o.box_max = glm::vec3(1.2f);
    o.facet_size = 0.002;
    o.facet_distance = 1e-5;
    o.preview_resolution = 384;
    std::atomic<bool> cancel{false};
    std::promise<void> requested, flag_set;
    std::future<void> flag_set_done = flag_set.get_future();
    std::thread canceller([&, wanted = requested.get_future()]() mutable {
      wanted.wait();
      cancel.store(true);
      flag_set.set_value();
    });
    bool asked = false;
    float at_cancel = 0.0f, furthest_after = 0.0f;
    std::string stage_after;
    const Result<ExportResult> r = export_mesh(sphere_program(), o, [&](float f, const std::string& stage) {
      if (asked) {
        furthest_after = std::max(furthest_after, f);
        if (stage != "meshing" && stage != "sampling") stage_after = stage;
        return;
      }
      const bool long_stage = mode == ExportMode::kDelaunay ? stage == "meshing" && f > 0.1f
                                                            : stage == "sampling" && f > 0.0f;
      if (long_stage) {
        asked = true;
        at_cancel = furthest_after = f;
        requested.set_value();
        flag_set_done.wait();  // the other thread has stored the flag
      }
    }, &cancel);
    if (!asked) requested.set_value();  // lets the canceller end
    canceller.join();
    ASSERT_TRUE(asked) << "the job never reported progress inside its long stage";
    ASSERT_FALSE(r.ok()) << "the job ran to its end despite the cancel flag";
    EXPECT_EQ(r.status().message(), "export cancelled");
    EXPECT_EQ(r.status().code(), scene::ErrorCode::kFailedPrecondition);
    // Progress is reported right after each poll of the flag, so none may grow past the
    // fraction where the flag was set, and no later stage may start.
    EXPECT_EQ(furthest_after, at_cancel) << "the job went on after the flag was set";
    EXPECT_EQ(stage_after, "");
  }
}

TEST(MeshExport, BadOptionsAreNamed) {
  const sdf::Program sphere = sphere_program();
  auto message = [&](ExportOptions o) {
    Result<ExportResult> r = export_mesh(sphere, o);
    return r.ok() ? std::string("accepted") : r.status().message();
  };
  ExportOptions o;
  o.facet_angle = 45.0;
  EXPECT_NE(message(o).find("facet_angle"), std::string::npos);
  o = ExportOptions{};
  o.box_max.y = -2.0f;
  EXPECT_NE(message(o).find("box_min must be below box_max"), std::string::npos);
  o = ExportOptions{};
  o.box_min.x = std::nanf("");
  EXPECT_NE(message(o).find("finite"), std::string::npos);
  o = ExportOptions{};
  o.facet_size = -1.0;
  EXPECT_NE(message(o).find("facet_size"), std::string::npos);
  o = ExportOptions{};
  o.mode = ExportMode::kPreview;
  o.preview_resolution = 4;
  EXPECT_NE(message(o).find("preview_resolution"), std::string::npos);
  // A sphere entirely outside the box: nothing to mesh.
  o = ExportOptions{};
  o.box_min = glm::vec3(5.0f);
  o.box_max = glm::vec3(6.0f);
  EXPECT_NE(message(o).find("no surface"), std::string::npos);
  o.mode = ExportMode::kPreview;
  EXPECT_NE(message(o).find("no surface"), std::string::npos);
  // A malformed program.
  sdf::Program broken = sphere;
  broken.code.pop_back();
  EXPECT_NE(export_mesh(broken, ExportOptions{}).status().message().find("malformed"), std::string::npos);
}

TEST(MeshExport, QualityReportSeesDefects) {
  // The report on a hand-made mesh: a cube with one face missing is open, a duplicated
  // face makes edges non-manifold, a flipped face breaks orientation.
  const sdf::Program box = box_program(glm::vec3(1.0f));
  TriangleMesh cube = test_util::cube_mesh();
  for (glm::vec3& v : cube.vertices) v -= glm::vec3(0.5f);
  ExportReport ok = quality_report(cube, box);
  EXPECT_TRUE(ok.closed && ok.manifold && ok.oriented && !ok.self_intersecting);
  EXPECT_NEAR(ok.volume, 1.0, 1e-6);
  EXPECT_LT(ok.max_vertex_error, 1e-6);
  EXPECT_NEAR(ok.max_face_center_error, 0.0, 1e-6);

  TriangleMesh open = cube;
  open.faces.pop_back();
  const ExportReport o = quality_report(open, box);
  EXPECT_FALSE(o.closed);
  EXPECT_TRUE(o.manifold);

  TriangleMesh doubled = cube;
  doubled.faces.push_back(doubled.faces[0]);
  EXPECT_FALSE(quality_report(doubled, box).manifold);

  TriangleMesh flipped = cube;
  std::swap(flipped.faces[3].y, flipped.faces[3].z);
  const ExportReport f = quality_report(flipped, box);
  EXPECT_TRUE(f.closed);
  EXPECT_FALSE(f.oriented);

  // Two cubes touching at one corner: a non-manifold vertex.
  TriangleMesh pinched = cube;
  const unsigned base = unsigned(pinched.vertices.size());
  for (int i = 1; i < 8; ++i) pinched.vertices.push_back(cube.vertices[size_t(i)] + glm::vec3(1.0f));
  for (const glm::uvec3& face : cube.faces) {
    glm::uvec3 g;
    for (int k = 0; k < 3; ++k) g[k] = face[k] == 0 ? 7u : base + face[k] - 1;  // share cube's corner 7
    pinched.faces.push_back(g);
  }
  const ExportReport p = topology_report(pinched);
  EXPECT_TRUE(p.closed);
  EXPECT_FALSE(p.manifold);
  EXPECT_EQ(p.components, 1u);

  // Two crossing triangles intersect.
  TriangleMesh cross;
  cross.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0.2f, 0.2f, -1}, {0.2f, 0.2f, 1}, {1, 1, 0}};
  cross.faces = {{0, 1, 2}, {3, 4, 5}};
  EXPECT_TRUE(quality_report(cross, box).self_intersecting);
  EXPECT_FALSE(quality_report(cube, box).self_intersecting);

  // The field errors are measured against the field.
  TriangleMesh big = cube;
  for (glm::vec3& v : big.vertices) v *= 2.0f;
  EXPECT_NEAR(quality_report(big, box).max_vertex_error, std::sqrt(3.0) * 0.5, 1e-5);
}

}  // namespace
}  // namespace dfm::mesh
