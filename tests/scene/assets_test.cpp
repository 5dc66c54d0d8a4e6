// Scene assets (scene/assets.h, graph.h): validation of grids, ids that are never reused,
// distance_grid nodes that may only name existing grids, removal refused while a node
// uses an asset, the topology rules, and undo/redo through the history keeping the very
// same grid data. A rejected edit must leave the scene byte for byte as it was.
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <type_traits>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "scene/flatten.h"
#include "scene/history.h"
#include "scene/scene_test_util.h"
#include "scene/serialization.h"

namespace dfm::scene {
namespace {

using test_util::must_add;
using test_util::must_add_grid;
using test_util::sample_scene;

std::shared_ptr<sdf::DistanceGrid> small_grid(float value = 0.5f, glm::ivec3 size = glm::ivec3(4)) {
  auto g = std::make_shared<sdf::DistanceGrid>();
  g->size = size;
  g->origin = glm::vec3(-1.0f);
  g->spacing = 2.0f / float(size.x - 1);
  g->values.assign(size_t(size.x) * size_t(size.y) * size_t(size.z), value);
  return g;
}

Asset grid_asset(std::shared_ptr<const sdf::DistanceGrid> grid, std::string name = "G") {
  Asset a;
  a.name = std::move(name);
  a.grid = std::move(grid);
  return a;
}

template <typename R>
Status status_of(const R& r) {
  if constexpr (std::is_same_v<R, Status>) return r;
  else return r.status();
}

// `edit` must be rejected with `code` and a message naming `needle`, leaving the file
// text, both revisions, the next ids and the invariants as they were.
template <typename Edit>
::testing::AssertionResult rejected(SceneGraph& g, ErrorCode code, const std::string& needle, Edit&& edit) {
  const std::string before = save_scene_json(g);
  const uint64_t revision = g.revision(), topology = g.topology_revision();
  const NodeId next = g.next_id();
  const AssetId next_asset = g.next_asset_id();
  const Status s = status_of(edit());
  if (s.ok()) return ::testing::AssertionFailure() << "the edit was accepted";
  if (s.code() != code) return ::testing::AssertionFailure() << "wrong code: " << s.message();
  if (s.message().find(needle) == std::string::npos)
    return ::testing::AssertionFailure() << "\"" << s.message() << "\" does not name \"" << needle << "\"";
  if (save_scene_json(g) != before || g.revision() != revision || g.topology_revision() != topology ||
      g.next_id() != next || g.next_asset_id() != next_asset)
    return ::testing::AssertionFailure() << "the rejected edit changed the scene: " << s.message();
  const Status inv = g.check_invariants();
  if (!inv.ok()) return ::testing::AssertionFailure() << "invariants broken: " << inv.message();
  return ::testing::AssertionSuccess();
}

AddNodeRequest grid_node(float grid) {
  AddNodeRequest r;
  r.kind = NodeKind::kDistanceGrid;
  r.params = {{"grid", {grid}}};
  return r;
}

TEST(Assets, ValidateRejectsEveryMalformedGrid) {
  EXPECT_TRUE(validate_asset(grid_asset(small_grid())).ok());
  struct Case {
    const char* needle;
    std::function<void(sdf::DistanceGrid&)> damage;
  };
  const std::vector<Case> cases = {
      {"at least 2 samples per axis", [](sdf::DistanceGrid& g) { g.size.y = 1; g.values.resize(16); }},
      {"needs 64 samples, got 63", [](sdf::DistanceGrid& g) { g.values.pop_back(); }},
      {"sample 5 is NaN", [](sdf::DistanceGrid& g) { g.values[5] = std::nanf(""); }},
      {"sample 63 is infinite", [](sdf::DistanceGrid& g) { g.values[63] = -INFINITY; }},
      {"spacing must be in", [](sdf::DistanceGrid& g) { g.spacing = 0.0f; }},
      {"spacing must be in", [](sdf::DistanceGrid& g) { g.spacing = -1.0f; }},
      {"spacing must be in", [](sdf::DistanceGrid& g) { g.spacing = std::nanf(""); }},
      {"box must lie within", [](sdf::DistanceGrid& g) { g.origin.z = 2e6f; }},
      {"box must lie within", [](sdf::DistanceGrid& g) { g.origin.x = std::nanf(""); }},
      // Sizes are checked before the samples, so a huge claim costs no memory.
      {"at most 1024 samples per axis", [](sdf::DistanceGrid& g) { g.size.x = 1025; }},
      {"512^3", [](sdf::DistanceGrid& g) { g.size = glm::ivec3(1024, 1024, 129); }},
  };
  for (const Case& c : cases) {
    auto grid = small_grid();
    c.damage(*grid);
    const Status s = validate_asset(grid_asset(grid, "Bad"));
    ASSERT_FALSE(s.ok()) << c.needle;
    EXPECT_EQ(s.code(), ErrorCode::kInvalidArgument);
    EXPECT_NE(s.message().find(c.needle), std::string::npos) << s.message();
    EXPECT_NE(s.message().find("'Bad'"), std::string::npos) << s.message();  // names the asset
  }
  EXPECT_FALSE(validate_asset(grid_asset(nullptr)).ok());
  EXPECT_NE(validate_asset(grid_asset(small_grid(), "")).message().find("names are 1 to 128"), std::string::npos);
  EXPECT_NE(validate_asset(grid_asset(small_grid(), "a\tb")).message().find("control character"), std::string::npos);
  EXPECT_NE(validate_asset(grid_asset(small_grid(), std::string(129, 'n'))).message().find("names are"),
            std::string::npos);
}

TEST(Assets, AddGivesFreshIdsThatAreNeverReused) {
  SceneGraph g;
  const uint64_t revision = g.revision(), topology = g.topology_revision();
  const AssetId a = must_add_grid(g, small_grid(), "Bunny");
  EXPECT_EQ(a, 1u);
  EXPECT_EQ(g.revision(), revision + 1);
  EXPECT_EQ(g.topology_revision(), topology);  // no node uses it: nothing to recompile
  Asset with_id = grid_asset(small_grid());
  with_id.id = 77;  // ignored
  Result<AssetId> b = g.add_asset(with_id);
  ASSERT_TRUE(b.ok());
  EXPECT_EQ(b.value(), 2u);
  EXPECT_EQ(g.find_asset(a)->name, "Bunny");
  EXPECT_EQ(g.find_asset(b.value())->name, "G");
  const AssetId c = must_add_grid(g, small_grid());
  EXPECT_EQ(g.find_asset(c)->name, "Grid 3");  // an empty name gets a default
  ASSERT_TRUE(g.remove_asset(c).ok());
  EXPECT_EQ(g.find_asset(c), nullptr);
  EXPECT_EQ(must_add_grid(g, small_grid()), 4u);  // 3 is never handed out again
  EXPECT_EQ(g.asset_bytes(), 3 * 64 * sizeof(float));
  EXPECT_TRUE(g.check_invariants().ok());
  // Rejected adds change nothing, not even the id counter.
  auto nan = small_grid();
  nan->values[0] = std::nanf("");
  EXPECT_TRUE(rejected(g, ErrorCode::kInvalidArgument, "sample 0 is NaN", [&] { return g.add_asset(grid_asset(nan)); }));
  EXPECT_TRUE(rejected(g, ErrorCode::kInvalidArgument, "holds no grid", [&] { return g.add_asset(grid_asset(nullptr)); }));
  EXPECT_TRUE(rejected(g, ErrorCode::kNotFound, "asset id 3 does not exist", [&] { return g.remove_asset(3); }));
  EXPECT_TRUE(rejected(g, ErrorCode::kNotFound, "asset id 0", [&] { return g.remove_asset(0); }));
}

TEST(Assets, TheScenesTotalIsLimited) {
  // One 512^3 grid is 512 MiB; the same data may be added twice (1 GiB, the limit) but
  // not a third time. Shared pointers: the test holds one copy of the samples.
  auto big = std::make_shared<sdf::DistanceGrid>();
  big->size = glm::ivec3(512);
  big->spacing = 0.01f;
  big->values.assign(kMaxGridSamples, 1.0f);
  SceneGraph g;
  must_add_grid(g, big);
  must_add_grid(g, big);
  EXPECT_EQ(g.asset_bytes(), kMaxAssetBytes);
  // Not through rejected(): saving 1 GiB of base64 twice would take minutes.
  const uint64_t revision = g.revision();
  const Result<AssetId> third = g.add_asset(grid_asset(small_grid()));
  ASSERT_FALSE(third.ok());
  EXPECT_NE(third.status().message().find("would exceed 1073741824 bytes"), std::string::npos)
      << third.status().message();
  EXPECT_EQ(g.assets().size(), 2u);
  EXPECT_EQ(g.next_asset_id(), 3u);
  EXPECT_EQ(g.revision(), revision);
}

TEST(Assets, DistanceGridNodesNameExistingGridsOrNothing) {
  SceneGraph g;
  const AssetId a = must_add_grid(g, small_grid(0.5f), "A");
  const AssetId b = must_add_grid(g, small_grid(-0.25f), "B");
  // grid 0 (the default) is allowed: the empty field.
  const NodeId none = must_add(g, NodeKind::kDistanceGrid);
  EXPECT_EQ(g.param(none, "grid"), std::vector<float>{0.0f});
  EXPECT_EQ(g.node_grid(none), nullptr);
  EXPECT_TRUE(rejected(g, ErrorCode::kNotFound, "grid 9 names no asset", [&] { return g.add_node(grid_node(9)); }));
  EXPECT_TRUE(rejected(g, ErrorCode::kInvalidArgument, "grid must be an integer", [&] { return g.add_node(grid_node(1.5f)); }));
  EXPECT_TRUE(rejected(g, ErrorCode::kInvalidArgument, "grid must be in", [&] { return g.add_node(grid_node(-1)); }));
  const NodeId n = g.add_node(grid_node(float(a))).value();
  EXPECT_EQ(g.node_grid(n), g.find_asset(a)->grid);
  EXPECT_TRUE(rejected(g, ErrorCode::kNotFound, "grid 3 names no asset",
                       [&] { return g.set_params(n, {{"grid", {3.0f}}}); }));
  // All or nothing: a good colour with a bad grid applies neither.
  EXPECT_TRUE(rejected(g, ErrorCode::kNotFound, "names no asset",
                       [&] { return g.set_params(n, {{"color", {0, 0, 1}}, {"grid", {5.0f}}}); }));
  // Naming another grid is a topology change (the program samples other data); a
  // colour is a parameter edit.
  uint64_t topology = g.topology_revision();
  ASSERT_TRUE(g.set_params(n, {{"color", {0.1f, 0.2f, 0.3f}}}).ok());
  EXPECT_EQ(g.topology_revision(), topology);
  ASSERT_TRUE(g.set_params(n, {{"grid", {float(a)}}}).ok());  // the same grid again
  EXPECT_EQ(g.topology_revision(), topology);
  ASSERT_TRUE(g.set_params(n, {{"grid", {float(b)}}}).ok());
  EXPECT_EQ(g.topology_revision(), topology + 1);
  EXPECT_EQ(g.node_grid(n), g.find_asset(b)->grid);
  ASSERT_TRUE(g.set_params(none, {{"grid", {float(a)}}}).ok());
  EXPECT_EQ(g.topology_revision(), topology + 2);
  EXPECT_TRUE(g.check_invariants().ok());
}

TEST(Assets, RemovalIsRefusedWhileANodeUsesTheAsset) {
  SceneGraph g;
  const AssetId a = must_add_grid(g, small_grid(), "Bunny");
  const NodeId n = g.add_node(grid_node(float(a))).value();
  const NodeId t = must_add(g, NodeKind::kRigidTransform, {}, {n});
  EXPECT_TRUE(rejected(g, ErrorCode::kFailedPrecondition, "grid asset 1 'Bunny': distance_grid 'Distance Grid 1'",
                       [&] { return g.remove_asset(a); }));
  ASSERT_TRUE(g.delete_node(t, true).ok());
  const uint64_t revision = g.revision(), topology = g.topology_revision();
  ASSERT_TRUE(g.remove_asset(a).ok());
  EXPECT_EQ(g.revision(), revision + 1);
  EXPECT_EQ(g.topology_revision(), topology);
  EXPECT_TRUE(g.assets().empty());
}

TEST(Assets, FromPartsChecksReferencesAndIds) {
  SceneGraph g;
  const AssetId a = must_add_grid(g, small_grid());
  const NodeId n = g.add_node(grid_node(float(a))).value();
  std::map<AssetId, Asset> assets = g.assets();
  auto rebuild = [&](std::map<AssetId, Asset> parts, AssetId next_asset) {
    return SceneGraph::from_parts(g.nodes(), g.next_id(), g.name_counters(), g.render_values(), std::move(parts),
                                  next_asset);
  };
  ASSERT_TRUE(rebuild(assets, g.next_asset_id()).ok());
  // A dangling reference.
  Result<SceneGraph> dangling = rebuild({}, 1);
  ASSERT_FALSE(dangling.ok());
  EXPECT_NE(dangling.status().message().find("grid 1 names no asset"), std::string::npos);
  // A key that disagrees with the asset's id.
  std::map<AssetId, Asset> wrong = assets;
  wrong[a].id = 2;
  EXPECT_FALSE(rebuild(wrong, 5).ok());
  // next_asset_id below the ids in use is raised, never trusted.
  Result<SceneGraph> low = rebuild(assets, 1);
  ASSERT_TRUE(low.ok());
  EXPECT_EQ(low.value().next_asset_id(), 2u);
  // A malformed grid is caught by check_invariants.
  std::map<AssetId, Asset> bad = assets;
  auto nan = small_grid();
  nan->values[1] = std::nanf("");
  bad[a].grid = nan;
  EXPECT_FALSE(rebuild(bad, 2).ok());
  (void)n;
}

TEST(Assets, SameTopologyComparesTheGridsNodesUse) {
  SceneGraph g;
  const AssetId a = must_add_grid(g, small_grid(0.5f));
  const NodeId n = g.add_node(grid_node(float(a))).value();
  SceneGraph copy = g;
  EXPECT_TRUE(g.same_topology(copy));  // copies share the grid: the same pointer
  ASSERT_TRUE(copy.set_params(n, {{"color", {1, 1, 1}}}).ok());
  EXPECT_TRUE(g.same_topology(copy));
  must_add_grid(copy, small_grid());  // an asset nobody uses changes no program
  EXPECT_TRUE(g.same_topology(copy));
  // The same id holding other samples (a loaded file): not the same program.
  Result<SceneGraph> loaded = parse_scene_json(save_scene_json(g));
  ASSERT_TRUE(loaded.ok()) << loaded.status().message();
  EXPECT_FALSE(g.same_topology(loaded.value()));
  SceneGraph target = g;
  const uint64_t topology = target.topology_revision();
  target.replace_with(loaded.value());
  EXPECT_GT(target.topology_revision(), topology);
  EXPECT_EQ(target.node_grid(n)->values, g.node_grid(n)->values) << "same samples, by value";
}

TEST(Assets, UndoAndRedoKeepTheGrids) {
  SceneGraph g = SceneGraph();
  SceneHistory h;
  const auto grid = small_grid(0.25f);
  const AssetId a = h.apply(g, "Import", [&](SceneGraph& s) { return s.add_asset(grid_asset(grid, "Bunny")); }).value();
  const NodeId n = h.apply(g, "Add", [&](SceneGraph& s) { return s.add_node(grid_node(float(a))); }).value();
  ASSERT_TRUE(h.apply(g, "Colour", [&](SceneGraph& s) { return s.set_params(n, {{"color", {0, 1, 0}}}); }).ok());
  const std::string full = save_scene_json(g);

  // Undoing the colour keeps the topology (no recompile, no atlas upload) and the grid.
  uint64_t topology = g.topology_revision();
  ASSERT_TRUE(h.undo(g).ok());
  EXPECT_EQ(g.topology_revision(), topology);
  EXPECT_EQ(g.node_grid(n).get(), grid.get());
  // Undoing the node, then the import: no asset; redo brings the very same data back.
  ASSERT_TRUE(h.undo(g).ok());
  EXPECT_EQ(g.find(n), nullptr);
  ASSERT_NE(g.find_asset(a), nullptr);
  ASSERT_TRUE(h.undo(g).ok());
  EXPECT_EQ(g.find_asset(a), nullptr);
  EXPECT_TRUE(g.check_invariants().ok());
  ASSERT_TRUE(h.redo(g).ok());
  ASSERT_TRUE(h.redo(g).ok());
  ASSERT_TRUE(h.redo(g).ok());
  EXPECT_EQ(save_scene_json(g), full);
  EXPECT_EQ(g.find_asset(a)->grid.get(), grid.get());  // shared, never copied
  EXPECT_EQ(g.node_grid(n).get(), grid.get());
  // The history keeps changes, not scenes: while the scene holds the grid it holds none
  // (here and in the scene: two owners); once the import is undone, the redo step holds
  // the one pointer, never a copy of the samples.
  EXPECT_EQ(grid.use_count(), 2);
  // An asset id handed out before an undo is never handed out again.
  ASSERT_TRUE(h.undo(g).ok());
  ASSERT_TRUE(h.undo(g).ok());
  ASSERT_TRUE(h.undo(g).ok());
  EXPECT_EQ(grid.use_count(), 2);
  const AssetId again = h.apply(g, "Import", [&](SceneGraph& s) { return s.add_asset(grid_asset(small_grid())); }).value();
  EXPECT_NE(again, a);
  EXPECT_TRUE(g.check_invariants().ok());
}

TEST(Assets, FlattenedGridNodeEvaluatesTheGrid) {
  // A sphere of radius 0.8 sampled every 0.1, shown through a distance_grid node moved by
  // (3, 0, 0): the CPU evaluator reads the grid through sample_grid in the node's frame.
  SceneGraph analytic;
  must_add(analytic, NodeKind::kSphere, {{"radius", {0.8f}}});
  const auto grid = sample_scene(analytic, glm::vec3(-1.2f), 0.1f, glm::ivec3(25));
  SceneGraph g;
  const AssetId a = must_add_grid(g, grid);
  const NodeId n = g.add_node(grid_node(float(a))).value();
  must_add(g, NodeKind::kRigidTransform, {{"translation", {3, 0, 0}}}, {n});
  const FlatScene flat = flatten_scene(g);
  ASSERT_EQ(flat.program.grids.size(), 1u);
  EXPECT_EQ(flat.program.grids[0].get(), grid.get());
  const glm::vec3 p(3.5f, 0.2f, -0.1f);
  EXPECT_FLOAT_EQ(sdf::evaluate_distance(flat.program, p).distance, sdf::sample_grid(*grid, p - glm::vec3(3, 0, 0)));
  EXPECT_NEAR(sdf::evaluate_distance(flat.program, glm::vec3(3.8f, 0, 0)).distance, 0.0f, 1e-5f);
  EXPECT_EQ(sdf::evaluate_distance(flat.program, p).id, n);  // the leaf picks the node
}

}  // namespace
}  // namespace dfm::scene
