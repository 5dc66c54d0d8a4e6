// Culling (issue 17) figures: flatten_scene, pack_parameters and build_culling times for
// N objects (spheres and boxes alternating, each under its own rigid_transform, on a
// grid 2 apart), and CPU points per second culled against unculled. Prints numbers;
// asserts nothing.
//
//   culling_bench [N ...]      (default: 1000 10000 100000)
//
// The scenes are read from generated scene files (parse_scene_json), grouped under plain
// unions of 1,000 objects (split into objects all the same), because building them
// through one add_node per node costs O(n) per edit in today's graph.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "codegen/scene_tables.h"
#include "scene/flatten.h"
#include "scene/graph.h"
#include "scene/serialization.h"
#include "sdf/culling.h"
#include "sdf/evaluator.h"

namespace {

using dfm::scene::NodeId;
using dfm::scene::NodeKind;
using dfm::scene::SceneGraph;
using json = nlohmann::json;

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

int grid_side(int count) { return std::max(1, int(std::ceil(std::cbrt(double(count))))); }

SceneGraph make_scene(int count) {
  // A template from the graph itself, so the file is what save_scene_json writes.
  SceneGraph t;
  auto add = [&](NodeKind kind, std::vector<NodeId> adopt) {
    dfm::scene::AddNodeRequest r;
    r.kind = kind;
    r.adopt = std::move(adopt);
    return t.add_node(r).value();
  };
  const NodeId s = add(NodeKind::kSphere, {});
  const NodeId b = add(NodeKind::kBox, {});
  add(NodeKind::kUnion, {add(NodeKind::kRigidTransform, {s}), add(NodeKind::kRigidTransform, {b})});
  json j = json::parse(dfm::scene::save_scene_json(t));
  json* field = nullptr;
  for (json& c : j["root"]["children"])
    if (c["kind"] == "distance_field") field = &c;
  const json group_template = (*field)["children"][0];
  const json sphere_template = group_template["children"][0];
  const json box_template = group_template["children"][1];
  uint32_t next = 100;
  json groups = json::array();
  const int side = grid_side(count);
  for (int first = 0; first < count; first += 1000) {
    json group = group_template;
    group["id"] = next++;
    group["name"] = "Group " + std::to_string(first / 1000);
    group["children"] = json::array();
    for (int i = first; i < std::min(count, first + 1000); ++i) {
      json object = i % 2 ? box_template : sphere_template;
      object["id"] = next++;
      object["name"] = "Place " + std::to_string(i);
      object["params"]["translation"] = {2.0f * float(i % side), 2.0f * float((i / side) % side),
                                         2.0f * float(i / (side * side))};
      json& leaf = object["children"][0];
      leaf["id"] = next++;
      leaf["name"] = "Leaf " + std::to_string(i);
      if (i % 2) leaf["params"]["size"] = {0.6f, 0.6f, 0.6f};
      else leaf["params"]["radius"] = 0.35f;
      group["children"].push_back(std::move(object));
    }
    groups.push_back(std::move(group));
  }
  (*field)["children"] = std::move(groups);
  j["next_id"] = next;
  dfm::scene::Result<SceneGraph> g = dfm::scene::parse_scene_json(j.dump());
  if (!g.ok()) {
    std::fprintf(stderr, "culling_bench: generated scene rejected: %s\n", g.status().message().c_str());
    std::exit(1);
  }
  return std::move(g.value());
}

// Points per second of evaluate_distances on `path`, single-threaded, at `points`.
double points_per_second(const dfm::sdf::Program& program, const std::vector<glm::vec3>& points,
                         dfm::sdf::EvalPath path, unsigned threads = 1) {
  std::vector<float> d(points.size());
  std::vector<uint32_t> ids(points.size());
  double best = 0.0;
  for (int rep = 0; rep < 3; ++rep) {
    const auto t0 = std::chrono::steady_clock::now();
    dfm::sdf::evaluate_distances(program, points.data(), points.size(), d.data(), ids.data(), threads, nullptr, path);
    best = std::max(best, double(points.size()) / seconds_since(t0));
  }
  return best;
}

std::vector<glm::vec3> random_points(int count, size_t n, uint32_t seed) {
  const float extent = 2.0f * float(grid_side(count));
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1.0f, extent + 1.0f);
  std::vector<glm::vec3> points(n);
  for (glm::vec3& p : points) p = glm::vec3(u(rng), u(rng), u(rng));
  return points;
}

// `n` points on the plane z = the scene's middle, row by row.
std::vector<glm::vec3> slice_points(int count, size_t n) {
  const float extent = 2.0f * float(grid_side(count));
  const int side = int(std::sqrt(double(n)));
  std::vector<glm::vec3> points;
  points.reserve(size_t(side) * size_t(side));
  for (int y = 0; y < side; ++y)
    for (int x = 0; x < side; ++x)
      points.push_back(glm::vec3(-1.0f + (extent + 2.0f) * float(x) / float(side),
                                 -1.0f + (extent + 2.0f) * float(y) / float(side), 0.5f * extent + 0.3f));
  return points;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<int> counts;
  for (int i = 1; i < argc; ++i) counts.push_back(std::atoi(argv[i]));
  if (counts.empty()) counts = {1000, 10000, 100000};
  std::printf("points/s on one thread: whole and culled at random points in the scene's box; slice:\n"
              "culled on a plane through the scene in row order (coherent, as slices and meshing ask);\n"
              "threads: culled random points on all hardware threads (%u)\n",
              std::max(1u, std::thread::hardware_concurrency()));
  std::printf("%9s %12s %12s %12s %12s %12s %14s %14s %14s %14s\n", "objects", "flatten ms", "pack ms",
              "culling ms", "gpu grid ms", "bvh nodes", "whole", "culled", "slice", "threads");
  for (int n : counts) {
    const SceneGraph g = make_scene(n);
    auto t0 = std::chrono::steady_clock::now();
    dfm::scene::FlatScene flat = dfm::scene::flatten_scene(g);
    const double flatten = seconds_since(t0);
    double pack = 1e30, culling = 1e30, grid = 1e30;
    for (int rep = 0; rep < 3; ++rep) {
      t0 = std::chrono::steady_clock::now();
      dfm::scene::pack_parameters(g, flat);
      pack = std::min(pack, seconds_since(t0));
      t0 = std::chrono::steady_clock::now();
      dfm::sdf::build_culling(flat.program);
      culling = std::min(culling, seconds_since(t0));
      // The templates program's candidate grid (codegen/scene_tables.h), rebuilt at every
      // parameter upload: the per-edit cost of large scenes on the GPU path.
      t0 = std::chrono::steady_clock::now();
      const dfm::codegen::CandidateGrid cg =
          dfm::codegen::build_candidate_grid(flat.program, dfm::scene::scene_lipschitz(flat));
      grid = std::min(grid, seconds_since(t0));
      if (cg.cells.empty()) std::printf("(empty grid)\n");
    }
    // The whole program costs O(n) per point: fewer points for large n.
    const size_t whole_points = std::max<size_t>(200, size_t(2e7 / double(n)));
    const std::vector<glm::vec3> points = random_points(n, std::min<size_t>(whole_points, 200000), 1);
    const std::vector<glm::vec3> many = random_points(n, 200000, 2);
    const double whole = points_per_second(flat.program, points, dfm::sdf::EvalPath::kWhole);
    const double culled = points_per_second(flat.program, many, dfm::sdf::EvalPath::kCulled);
    const double sliced = points_per_second(flat.program, slice_points(n, 200000), dfm::sdf::EvalPath::kCulled);
    const double threaded = points_per_second(flat.program, many, dfm::sdf::EvalPath::kCulled, 0);
    std::printf("%9d %12.2f %12.2f %12.2f %12.2f %12zu %14.0f %14.0f %14.0f %14.0f\n", n, 1e3 * flatten,
                1e3 * pack, 1e3 * culling, 1e3 * grid, flat.program.bvh.size(), whole, culled, sliced, threaded);
    std::fflush(stdout);
  }
  // Where culling starts to pay (EvalPath::kAuto's kMinCulledObjects): small scenes.
  std::printf("\nsmall scenes, single thread, points/s\n%9s %14s %14s\n", "objects", "whole", "culled");
  for (int n : {1, 2, 4, 8, 16, 32, 64}) {
    const SceneGraph g = make_scene(n);
    const dfm::scene::FlatScene flat = dfm::scene::flatten_scene(g);
    const std::vector<glm::vec3> points = random_points(n, 200000, 3);
    std::printf("%9d %14.0f %14.0f\n", n, points_per_second(flat.program, points, dfm::sdf::EvalPath::kWhole),
                points_per_second(flat.program, points, dfm::sdf::EvalPath::kCulled));
  }
  return 0;
}
