// Memory and time of scene edits and scene files at scale (issue 17 item 5), in process:
//   1. a scene of N objects (N = 10,000 by default; spheres and boxes alternating, each
//      under its own rigid_transform on a grid), built edit by edit;
//   2. 1,000 structural edits in a row through SceneHistory (adds of an object under a new
//      transform, deletes of an object's subtree, alternating), then 1,000 parameter edits
//      (translations), with RSS (VmRSS of /proc/self/status) before and after, the
//      history's bytes and the time per edit;
//   3. a scene file of 100,000 nodes: its size, the time to parse and validate it, and to
//      validate the parsed graph alone (check_invariants).
// Usage: scene_memory_bench [objects] [edits]
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "scene/graph.h"
#include "scene/history.h"
#include "scene/serialization.h"

namespace {

using namespace dfm::scene;
using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

// A field of /proc/self/status in MB (Linux): VmRSS, the resident set now; VmHWM, its peak.
double status_mb(const char* field) {
  std::ifstream in("/proc/self/status");
  std::string line;
  const size_t n = std::char_traits<char>::length(field);
  while (std::getline(in, line))
    if (line.compare(0, n, field) == 0) return std::strtod(line.c_str() + n, nullptr) / 1024.0;
  return -1;
}
double rss_mb() { return status_mb("VmRSS:"); }

void must(const Status& s, const char* what) {
  if (!s.ok()) {
    std::fprintf(stderr, "scene_memory_bench: %s: %s\n", what, s.message().c_str());
    std::exit(1);
  }
}

// Adds object `i` (a sphere or a box) under its own rigid_transform; returns the transform.
NodeId add_object(SceneGraph& g, int i, int side) {
  AddNodeRequest prim;
  prim.kind = i % 2 ? NodeKind::kBox : NodeKind::kSphere;
  Result<NodeId> p = g.add_node(prim);
  must(p.status(), "add primitive");
  AddNodeRequest t;
  t.kind = NodeKind::kRigidTransform;
  t.adopt = {p.value()};
  t.params = {{"translation", {float(i % side) * 3.0f, 0.0f, float(i / side) * 3.0f}}};
  Result<NodeId> id = g.add_node(t);
  must(id.status(), "add transform");
  return id.value();
}

}  // namespace

int main(int argc, char** argv) {
  const int objects = argc > 1 ? std::atoi(argv[1]) : 10000;
  const int edits = argc > 2 ? std::atoi(argv[2]) : 1000;
  const int side = 100;
  std::printf("scene_memory_bench: %d objects, %d structural and %d parameter edits\n", objects, edits, edits);
  std::printf("RSS at start: %.1f MB\n", rss_mb());

  SceneGraph g;
  auto t0 = Clock::now();
  std::vector<NodeId> transforms;
  for (int i = 0; i < objects; ++i) transforms.push_back(add_object(g, i, side));
  const double build_ms = ms_since(t0);
  std::printf("built %zu nodes in %.0f ms (%.3f ms per object, 2 edits each)\n", g.nodes().size(), build_ms,
              build_ms / objects);
  const double rss_scene = rss_mb();
  std::printf("RSS with the scene: %.1f MB (scene structure %.1f MB)\n", rss_scene,
              double(g.structure_bytes()) / (1 << 20));

  SceneHistory history;
  std::mt19937 rng(17);
  // Structural edits: add an object (two graph edits, one step, as a client would wrap a
  // new primitive) or delete one object's subtree, alternating.
  t0 = Clock::now();
  int next_object = objects;
  for (int e = 0; e < edits; ++e) {
    if (e % 2 == 0) {
      Result<NodeId> r = history.apply(g, "Add object", [&](SceneGraph& s) -> Result<NodeId> {
        return add_object(s, next_object, side);
      });
      must(r.status(), "add object");
      transforms.push_back(r.value());
      ++next_object;
    } else {
      const size_t k = std::uniform_int_distribution<size_t>(0, transforms.size() - 1)(rng);
      const NodeId victim = transforms[k];
      must(history.apply(g, "Delete object", [&](SceneGraph& s) { return s.delete_node(victim, true); }),
           "delete object");
      transforms[k] = transforms.back();
      transforms.pop_back();
    }
  }
  const double structural_ms = ms_since(t0);
  const double rss_structural = rss_mb();
  std::printf("%d structural edits: %.3f ms per edit; RSS %.1f MB (%+.1f MB); history %zu steps, %.1f KB\n", edits,
              structural_ms / edits, rss_structural, rss_structural - rss_scene, history.undo_steps(),
              double(history.bytes()) / 1024);

  t0 = Clock::now();
  for (int e = 0; e < edits; ++e) {
    const NodeId t = transforms[std::uniform_int_distribution<size_t>(0, transforms.size() - 1)(rng)];
    const float y = float(e % 7) * 0.1f;
    must(history.apply(g, "Move", [&](SceneGraph& s) { return s.set_params(t, {{"translation", {0.0f, y, 0.0f}}}); }),
         "set translation");
  }
  const double param_ms = ms_since(t0);
  const double rss_params = rss_mb();
  std::printf("%d parameter edits: %.3f ms per edit; RSS %.1f MB (%+.1f MB); history %zu steps, %.1f KB\n", edits,
              param_ms / edits, rss_params, rss_params - rss_structural, history.undo_steps(),
              double(history.bytes()) / 1024);

  t0 = Clock::now();
  int undone = 0;
  while (history.undo(g).ok()) ++undone;
  const double undo_ms = ms_since(t0);
  std::printf("undo of %d steps: %.4f ms per step; history %.1f KB; RSS %.1f MB\n", undone,
              undone ? undo_ms / undone : 0.0, double(history.bytes()) / 1024, rss_mb());
  must(g.check_invariants(), "invariants after undo");

  std::printf("peak RSS so far: %.1f MB\n", status_mb("VmHWM:"));

  // A file of 100,000 nodes: 49,998 objects under their transforms, plus the fixed three
  // and one more sphere.
  {
    SceneGraph big;
    for (int i = 0; i < 49998; ++i) add_object(big, i, 250);
    AddNodeRequest extra;
    extra.kind = NodeKind::kSphere;
    must(big.add_node(extra).status(), "add sphere");
    t0 = Clock::now();
    const std::string file = save_scene_json(big);
    std::printf("saved the 100,000-node scene in %.0f ms\n", ms_since(t0));
    t0 = Clock::now();
    Result<SceneGraph> loaded = parse_scene_json(file);
    const double load_ms = ms_since(t0);
    must(loaded.status(), "load the 100,000-node file");
    t0 = Clock::now();
    must(loaded.value().check_invariants(), "validate");
    const double validate_ms = ms_since(t0);
    std::printf("file of %zu nodes (%.1f MB): parse and validate %.0f ms, of which validation alone %.0f ms\n",
                loaded.value().nodes().size(), double(file.size()) / (1 << 20), load_ms, validate_ms);
  }
  std::printf("RSS at the end: %.1f MB (peak %.1f MB, with the 100,000-node scene, its file and its copy)\n", rss_mb(),
              status_mb("VmHWM:"));
  return 0;
}
