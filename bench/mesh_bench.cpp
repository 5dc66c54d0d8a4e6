// Mesh layer figures (issue "Meshes"): the thesis's box (Fig. 5.26, a 1 x 1 x 1 exact box)
// exported by Delaunay refinement at facet sizes 0.1 and 0.01 and by dual contouring at
// 128, a unit sphere for comparison, and the Stanford bunny imported at 64^3, 128^3 and
// 256^3. Prints numbers; asserts nothing.
//
//   build/bench/mesh_bench [--skip-fine] [--import-only] [--bunny PATH]
// Peak RSS is the process's high-water mark (VmHWM) after each step, so it only grows;
// --import-only leaves out the exports, so it shows what the imports alone need.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>
#include <thread>

#include "mesh/mesh_export.h"
#include "mesh/mesh_import.h"
#include "mesh/mesh_io.h"
#include "scene/flatten.h"
#include "scene/graph.h"

namespace {

using namespace dfm;

// A /proc/self/status field in MiB ("VmHWM", "VmRSS").
double proc_mib(const char* field) {
  std::ifstream in("/proc/self/status");
  std::string line;
  const size_t n = std::strlen(field);
  while (std::getline(in, line)) {
    if (line.compare(0, n, field) == 0 && line.size() > n && line[n] == ':') {
      return std::stod(line.substr(n + 1)) / 1024.0;  // kB
    }
  }
  return 0.0;
}

sdf::Program program_of(scene::NodeKind kind, const scene::ParamList& params) {
  scene::SceneGraph g;
  scene::AddNodeRequest r;
  r.kind = kind;
  r.params = params;
  if (!g.add_node(r).ok()) {
    std::fprintf(stderr, "mesh_bench: cannot build the scene\n");
    std::exit(1);
  }
  return scene::flatten_scene(g).program;
}

void print_export(const char* what, const sdf::Program& program, const mesh::ExportOptions& o) {
  const mesh::Result<mesh::ExportResult> r = mesh::export_mesh(program, o);
  if (!r.ok()) {
    std::printf("%-34s failed: %s\n", what, r.status().message().c_str());
    return;
  }
  const mesh::ExportReport& q = r.value().report;
  std::printf("%-34s %8zu vertices %8zu faces %7.2f s  closed %d manifold %d self-int %d  "
              "max |f| vertex %.1e face centre %.1e  volume %.5f\n",
              what, q.vertices, q.faces, q.seconds, q.closed, q.manifold, q.self_intersecting,
              q.max_vertex_error, q.max_face_center_error, q.volume);
}

void run_exports(bool fine);
void import_bunny(const std::string& bunny_path);

}  // namespace

int main(int argc, char** argv) {
  bool fine = true, exports = true;
  std::string bunny_path = std::string(DFM_MESH_DATA_DIR) + "/stanford-bunny.obj";
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--skip-fine") fine = false;
    else if (a == "--import-only") exports = false;
    else if (a == "--bunny" && i + 1 < argc) bunny_path = argv[++i];
    else {
      std::fprintf(stderr, "usage: mesh_bench [--skip-fine] [--import-only] [--bunny PATH]\n");
      return 2;
    }
  }
  std::printf("mesh_bench: %u hardware threads\n\n", std::thread::hardware_concurrency());

  if (exports) run_exports(fine);
  import_bunny(bunny_path);
  return 0;
}

namespace {

void run_exports(bool fine) {
  const sdf::Program box = program_of(scene::NodeKind::kBox, {{"size", {1, 1, 1}}, {"exact", {1}}});
  const sdf::Program sphere = program_of(scene::NodeKind::kSphere, {{"radius", {1}}});
  mesh::ExportOptions o;
  o.box_min = glm::vec3(-0.75f);
  o.box_max = glm::vec3(0.75f);
  std::printf("export, box 1x1x1 (exact) in [-0.75, 0.75]^3, facet angle 30, facet distance auto "
              "(diag/1000 = %.4f)\n", glm::length(o.box_max - o.box_min) / 1000.0f);
  o.facet_size = 0.1;
  print_export("  Delaunay, facet size 0.1", box, o);
  if (fine) {
    o.facet_size = 0.01;
    print_export("  Delaunay, facet size 0.01", box, o);
  }
  o.facet_size = 0.1;
  o.facet_distance = 0.01;
  print_export("  Delaunay, size 0.1, distance 0.01", box, o);
  o.facet_distance = 0.0;
  // The diagonal rays that seed Mesh_3 from the box's centre land exactly on its corners,
  // which flatters the axis-aligned box; the same box turned and moved has no such luck.
  {
    scene::SceneGraph g;
    scene::AddNodeRequest r;
    r.kind = scene::NodeKind::kBox;
    r.params = {{"size", {1, 1, 1}}, {"exact", {1}}};
    const scene::NodeId b = g.add_node(r).value();
    scene::AddNodeRequest t;
    t.kind = scene::NodeKind::kRigidTransform;
    // 30 degrees about (1, 1, 0)/sqrt(2), then a small offset.
    const float s30 = std::sin(0.2617994f) / std::sqrt(2.0f), c30 = std::cos(0.2617994f);
    t.params = {{"rotation", {s30, s30, 0.0f, c30}}, {"translation", {0.05f, 0.03f, -0.02f}}};
    t.adopt = {b};
    if (!g.add_node(t).ok()) std::exit(1);
    const sdf::Program turned = scene::flatten_scene(g).program;
    mesh::ExportOptions tr = o;
    tr.box_min = glm::vec3(-1.0f);
    tr.box_max = glm::vec3(1.0f);
    tr.facet_size = 0.1;
    print_export("  turned box, Delaunay, size 0.1", turned, tr);
    tr.facet_size = 0.01;
    if (fine) print_export("  turned box, Delaunay, size 0.01", turned, tr);
    tr.mode = mesh::ExportMode::kPreview;
    tr.preview_resolution = 128;
    print_export("  turned box, dual contouring, 128", turned, tr);
  }
  o.mode = mesh::ExportMode::kPreview;
  o.preview_resolution = 128;
  print_export("  dual contouring, 128", box, o);
  o.preview_resolution = 256;
  print_export("  dual contouring, 256", box, o);

  std::printf("\nexport, sphere r = 1 in [-1.2, 1.2]^3 (default criteria)\n");
  mesh::ExportOptions s;
  s.box_min = glm::vec3(-1.2f);
  s.box_max = glm::vec3(1.2f);
  print_export("  Delaunay, defaults", sphere, s);
  s.mode = mesh::ExportMode::kPreview;
  print_export("  dual contouring, 128", sphere, s);

}

void import_bunny(const std::string& bunny_path) {
  std::printf("\nimport, %s\n", bunny_path.c_str());
  const mesh::Result<mesh::TriangleMesh> bunny = mesh::read_mesh_file(bunny_path);
  if (!bunny.ok()) {
    std::printf("  skipped: %s\n", bunny.status().message().c_str());
    return;
  }
  std::printf("  %zu vertices, %zu faces; peak RSS after reading %.0f MiB\n", bunny.value().vertices.size(),
              bunny.value().faces.size(), proc_mib("VmHWM"));
  for (int res : {64, 128, 256}) {
    mesh::ImportOptions io;
    io.resolution = res;
    const auto t0 = std::chrono::steady_clock::now();
    const mesh::Result<sdf::DistanceGrid> g = mesh::grid_from_mesh(bunny.value(), io);
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!g.ok()) {
      std::printf("  %d: failed: %s\n", res, g.status().message().c_str());
      continue;
    }
    const sdf::DistanceGrid& grid = g.value();
    std::printf("  resolution %3d: grid %dx%dx%d, %7.1f MiB, %6.2f s (%.2f us/sample), peak RSS %.0f MiB\n", res,
                grid.size.x, grid.size.y, grid.size.z, grid.byte_size() / 1048576.0, secs,
                secs * 1e6 / double(grid.values.size()), proc_mib("VmHWM"));
  }
}

}  // namespace
