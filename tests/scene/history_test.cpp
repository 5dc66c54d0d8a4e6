// Undo and redo (scene/history.h): exact restoration, drags as one step, the redo
// branch discarded by a new edit, rejected edits never recorded, ids never reused; steps
// that hold what changed (bytes in proportion to the edit, not the scene), bounded by
// bytes with the oldest dropped first; compound edits rolled back as a whole.
#include <memory>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "scene/demo_scene.h"
#include "scene/history.h"
#include "scene/image_asset.h"
#include "scene/scene_test_util.h"
#include "scene/serialization.h"

namespace dfm::scene {
namespace {

AddNodeRequest sphere(float radius) {
  AddNodeRequest r;
  r.kind = NodeKind::kSphere;
  r.params = {{"radius", {radius}}};
  return r;
}

TEST(SceneHistory, UndoAndRedoRestoreExactly) {
  SceneGraph g = make_demo_scene();
  SceneHistory h;
  auto added = h.apply(g, "Add Sphere", [&](SceneGraph& s) { return s.add_node(sphere(0.5f)); });
  ASSERT_TRUE(added.ok());
  const NodeId id = added.value();
  const std::string s1 = save_scene_json(g);
  ASSERT_TRUE(h.apply(g, "Set radius", [&](SceneGraph& s) { return s.set_params(id, {{"radius", {2.0f}}}); }).ok());
  const std::string s2 = save_scene_json(g);
  EXPECT_EQ(h.undo_steps(), 2u);
  EXPECT_EQ(h.undo_label(), "Set radius");

  ASSERT_TRUE(h.undo(g).ok());
  EXPECT_EQ(g.param(id, "radius"), std::vector<float>{0.5f});
  ASSERT_TRUE(h.undo(g).ok());
  EXPECT_EQ(g.find(id), nullptr);
  EXPECT_EQ(h.redo_label(), "Add Sphere");
  ASSERT_TRUE(h.redo(g).ok());
  ASSERT_TRUE(h.redo(g).ok());
  EXPECT_EQ(save_scene_json(g), s2);
  ASSERT_TRUE(h.undo(g).ok());
  EXPECT_EQ(save_scene_json(g), s1);
  ASSERT_TRUE(h.undo(g).ok());
  // Everything as before the first edit, except that ids handed out stay used.
  EXPECT_GE(g.next_id(), id + 1);
  const Status none = h.undo(g);
  EXPECT_FALSE(none.ok());
  EXPECT_EQ(none.code(), ErrorCode::kFailedPrecondition);
  EXPECT_NE(none.message().find("nothing to undo"), std::string::npos);
}

TEST(SceneHistory, UndoNeverReusesAnId) {
  SceneGraph g;
  SceneHistory h;
  const NodeId first = h.apply(g, "add", [](SceneGraph& s) { return s.add_node(sphere(1)); }).value();
  ASSERT_TRUE(h.undo(g).ok());
  const NodeId second = h.apply(g, "add", [](SceneGraph& s) { return s.add_node(sphere(1)); }).value();
  EXPECT_NE(first, second);
  EXPECT_TRUE(g.check_invariants().ok());
}

TEST(SceneHistory, RevisionGrowsAndParameterUndoKeepsTheTopology) {
  SceneGraph g = make_demo_scene();
  SceneHistory h;
  const NodeId s = g.node(kDistanceFieldId).children.back();
  const uint64_t topology = g.topology_revision();
  ASSERT_TRUE(h.apply(g, "move", [&](SceneGraph& x) { return x.set_params(s, {{"translation", {1, 2, 3}}}); }).ok());
  const uint64_t rev = g.revision();
  ASSERT_TRUE(h.undo(g).ok());
  EXPECT_GT(g.revision(), rev);                 // clients see a change
  EXPECT_EQ(g.topology_revision(), topology);   // and the shader does not recompile
  ASSERT_TRUE(h.apply(g, "add", [](SceneGraph& x) { return x.add_node(sphere(1)); }).ok());
  const uint64_t after_add = g.topology_revision();
  ASSERT_TRUE(h.undo(g).ok());
  EXPECT_GT(g.topology_revision(), after_add);  // undoing an add is a topology change
}

TEST(SceneHistory, ADragIsOneStep) {
  SceneGraph g = make_demo_scene();
  SceneHistory h;
  const NodeId t = g.node(kDistanceFieldId).children.back();
  const std::vector<float> start = g.param(t, "translation");
  const size_t steps = h.undo_steps();
  h.begin_group("Drag Transform");
  for (int i = 0; i < 200; ++i) {
    const float x = 0.01f * float(i);
    ASSERT_TRUE(h.apply(g, "ignored", [&](SceneGraph& s) { return s.set_params(t, {{"translation", {x, 0, 0}}}); }).ok());
  }
  h.end_group();
  EXPECT_EQ(h.undo_steps(), steps + 1);
  EXPECT_EQ(h.undo_label(), "Drag Transform");
  ASSERT_TRUE(h.undo(g).ok());
  EXPECT_EQ(g.param(t, "translation"), start);
  ASSERT_TRUE(h.redo(g).ok());
  EXPECT_FLOAT_EQ(g.param(t, "translation")[0], 1.99f);
}

TEST(SceneHistory, RejectedEditsAreNotRecordedAndANewEditDropsRedo) {
  SceneGraph g;
  SceneHistory h;
  auto bad = h.apply(g, "bad", [](SceneGraph& s) { return s.add_node(sphere(-1)); });
  EXPECT_FALSE(bad.ok());
  EXPECT_EQ(h.undo_steps(), 0u);
  ASSERT_TRUE(h.apply(g, "a", [](SceneGraph& s) { return s.add_node(sphere(1)); }).ok());
  ASSERT_TRUE(h.apply(g, "b", [](SceneGraph& s) { return s.add_node(sphere(2)); }).ok());
  ASSERT_TRUE(h.undo(g).ok());
  EXPECT_EQ(h.redo_steps(), 1u);
  ASSERT_TRUE(h.apply(g, "c", [](SceneGraph& s) { return s.add_node(sphere(3)); }).ok());
  EXPECT_EQ(h.redo_steps(), 0u);
  EXPECT_FALSE(h.redo(g).ok());
  // A rejected edit inside a group does not use up the group's snapshot.
  h.begin_group("drag");
  EXPECT_FALSE(h.apply(g, "x", [](SceneGraph& s) { return s.set_params(999, {{"radius", {1}}}); }).ok());
  const NodeId last = g.node(kDistanceFieldId).children.back();
  ASSERT_TRUE(h.apply(g, "x", [&](SceneGraph& s) { return s.set_params(last, {{"radius", {5}}}); }).ok());
  h.end_group();
  ASSERT_TRUE(h.undo(g).ok());
  EXPECT_EQ(g.param(last, "radius"), std::vector<float>{3.0f});
}

TEST(SceneHistory, KeepsAtMostMaxSteps) {
  SceneGraph g;
  SceneHistory h(3);
  for (int i = 0; i < 5; ++i)
    ASSERT_TRUE(h.apply(g, "add", [](SceneGraph& s) { return s.add_node(sphere(1)); }).ok());
  EXPECT_EQ(h.undo_steps(), 3u);
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(h.undo(g).ok());
  EXPECT_EQ(g.node(kDistanceFieldId).children.size(), 2u);  // the two oldest stay
  EXPECT_FALSE(h.undo(g).ok());
}

// The scene file without the id counters, which never go back on undo (ids handed out
// stay used): everything else must be restored exactly.
std::string without_id_counters(const std::string& file) {
  std::istringstream in(file);
  std::string out, line;
  while (std::getline(in, line))
    if (line.find("\"next_id\"") == std::string::npos && line.find("\"next_asset_id\"") == std::string::npos)
      out += line + "\n";
  return out;
}

std::shared_ptr<sdf::DistanceGrid> small_grid(float value) {
  auto g = std::make_shared<sdf::DistanceGrid>();
  g->size = glm::ivec3(4);
  g->origin = glm::vec3(-1.0f);
  g->spacing = 2.0f / 3.0f;
  g->values.assign(64, value);
  return g;
}

// A 2x2 RGB PNG (red, green / red, green), small enough to spell out.
const char kTinyPng[] =
    "\x89\x50\x4e\x47\x0d\x0a\x1a\x0a\x00\x00\x00\x0d\x49\x48\x44\x52\x00\x00\x00\x02\x00\x00\x00"
    "\x02\x08\x02\x00\x00\x00\xfd\xd4\x9a\x73\x00\x00\x00\x11\x49\x44\x41\x54\x78\x9c\x63\xf8\xcf"
    "\xc0\xc0\xf0\x1f\x8c\x80\x18\x00\x1d\xf0\x03\xfd\xd3\xd0\x7d\x26\x00\x00\x00\x00\x49\x45\x4e"
    "\x44\xae\x42\x60\x82";

AddNodeRequest of_kind(NodeKind kind, NodeId parent = kNoNode, std::vector<NodeId> adopt = {}, int index = -1) {
  AddNodeRequest r;
  r.kind = kind;
  r.parent = parent;
  r.adopt = std::move(adopt);
  r.index = index;
  return r;
}

TEST(SceneHistory, MixedEditsUndoAndRedoToTheSameFiles) {
  SceneGraph g = make_demo_scene();
  // A wide parent: steps under it keep only the part of its child list that changed.
  for (int i = 0; i < 40; ++i) ASSERT_TRUE(g.add_node(of_kind(i % 2 ? NodeKind::kBox : NodeKind::kSphere)).ok());
  SceneHistory h;
  std::vector<std::string> files{save_scene_json(g)};
  std::vector<uint64_t> topologies{g.topology_revision()};
  auto step = [&](const std::string& label, auto&& edit) {
    auto r = h.apply(g, label, edit);
    ASSERT_TRUE(r.ok()) << label << ": " << r.status().message();
    ASSERT_TRUE(g.check_invariants().ok()) << label;
    files.push_back(save_scene_json(g));
    topologies.push_back(g.topology_revision());
  };
  auto as_result = [](Status s) -> Result<NodeId> {
    if (!s.ok()) return s;
    return kNoNode;
  };
  // The 40 objects just added (the demo's own come first).
  const std::vector<NodeId> field(g.node(kDistanceFieldId).children.end() - 40, g.node(kDistanceFieldId).children.end());
  NodeId added = kNoNode, wrapper = kNoNode, group = kNoNode, grid_node = kNoNode, material = kNoNode;
  AssetId grid = kNoAsset;

  step("add", [&](SceneGraph& s) -> Result<NodeId> {
    auto r = s.add_node(of_kind(NodeKind::kSphere, kDistanceFieldId, {}, 5));
    if (r.ok()) added = r.value();
    return r;
  });
  step("wrap", [&](SceneGraph& s) -> Result<NodeId> {
    auto r = s.add_node(of_kind(NodeKind::kRigidTransform, kNoNode, {added}));
    if (r.ok()) wrapper = r.value();
    return r;
  });
  step("translate", [&](SceneGraph& s) { return as_result(s.set_params(wrapper, {{"translation", {1, 2, 3}}})); });
  step("rename", [&](SceneGraph& s) { return as_result(s.rename(added, "Kugel")); });
  step("union", [&](SceneGraph& s) -> Result<NodeId> {
    auto r = s.add_node(of_kind(NodeKind::kUnion, kNoNode, {field[10], field[20]}));
    if (r.ok()) group = r.value();
    return r;
  });
  step("reparent", [&](SceneGraph& s) { return as_result(s.move_node(field[30], group, 0)); });
  step("reorder", [&](SceneGraph& s) { return as_result(s.move_node(field[39], kDistanceFieldId, 0)); });
  step("settings", [&](SceneGraph& s) { return as_result(s.set_render_settings({{"max_steps", {99}}})); });
  // A drag that inserts a transform above an object, then moves it: one step.
  h.begin_group("Drag");
  step("insert", [&](SceneGraph& s) { return s.add_node(of_kind(NodeKind::kRigidTransform, kNoNode, {field[2]})); });
  const NodeId dragged = g.node(field[2]).parent;
  for (int i = 0; i < 20; ++i) {
    const float x = 0.1f * float(i);
    step("move", [&](SceneGraph& s) { return as_result(s.set_params(dragged, {{"translation", {x, 0, 0}}})); });
  }
  h.end_group();
  files.erase(files.end() - 20, files.end());  // the group is one step: its end state only
  topologies.erase(topologies.end() - 20, topologies.end());
  files.back() = save_scene_json(g);
  topologies.back() = g.topology_revision();
  step("delete subtree", [&](SceneGraph& s) { return as_result(s.delete_node(group, true)); });
  step("import", [&](SceneGraph& s) -> Result<NodeId> {
    Asset a;
    a.name = "Block";
    a.grid = small_grid(0.25f);
    Result<AssetId> id = s.add_asset(a);
    if (!id.ok()) return id.status();
    grid = id.value();
    AddNodeRequest r = of_kind(NodeKind::kDistanceGrid);
    r.params = {{"grid", {float(grid)}}};
    auto n = s.add_node(r);
    if (n.ok()) grid_node = n.value();
    return n;
  });
  step("image", [&](SceneGraph& s) -> Result<NodeId> {
    Result<Asset> a = decode_image_asset(std::string(kTinyPng, sizeof kTinyPng - 1), "Tiles");
    if (!a.ok()) return a.status();
    Result<AssetId> id = s.add_asset(a.value());
    if (!id.ok()) return id.status();
    AddNodeRequest r = of_kind(NodeKind::kMaterial);
    r.params = {{"type", {float(int(MaterialType::kImage))}}, {"image", {float(id.value())}}};
    auto n = s.add_node(r);
    if (n.ok()) material = n.value();
    return n;
  });
  step("assign", [&](SceneGraph& s) { return as_result(s.set_params(field[3], {{"material", {float(material)}}})); });
  step("unassign", [&](SceneGraph& s) { return as_result(s.set_params(field[3], {{"material", {0}}})); });
  step("drop material", [&](SceneGraph& s) { return as_result(s.delete_node(material, false)); });  // and its image
  ASSERT_EQ(g.image_count(), 0u);
  step("drop grid node", [&](SceneGraph& s) { return as_result(s.delete_node(grid_node, false)); });
  step("remove grid", [&](SceneGraph& s) { return as_result(s.remove_asset(grid)); });
  // A load: the file of an earlier state replaces everything.
  const std::string earlier = files[3];
  step("load", [&](SceneGraph& s) { return as_result(load_scene_json(earlier, &s)); });
  step("add after load", [&](SceneGraph& s) { return s.add_node(of_kind(NodeKind::kTorus)); });
  ASSERT_EQ(h.undo_steps(), files.size() - 1);

  // Back to the start, one step at a time: every file as it was, ids and names included.
  uint64_t revision = g.revision();
  for (size_t i = files.size() - 1; i-- > 0;) {
    const uint64_t topology = g.topology_revision();
    ASSERT_TRUE(h.undo(g).ok()) << "undo to state " << i;
    EXPECT_EQ(without_id_counters(save_scene_json(g)), without_id_counters(files[i])) << "state " << i;
    ASSERT_TRUE(g.check_invariants().ok()) << "state " << i;
    EXPECT_GT(g.revision(), revision);
    revision = g.revision();
    // A recompile exactly when the shape differs.
    EXPECT_EQ(g.topology_revision() != topology, topologies[i] != topologies[i + 1]) << "state " << i;
  }
  EXPECT_FALSE(h.undo(g).ok());
  // And forward again to the end.
  for (size_t i = 1; i < files.size(); ++i) {
    ASSERT_TRUE(h.redo(g).ok()) << "redo to state " << i;
    EXPECT_EQ(without_id_counters(save_scene_json(g)), without_id_counters(files[i])) << "state " << i;
    ASSERT_TRUE(g.check_invariants().ok()) << "state " << i;
  }
  EXPECT_FALSE(h.redo(g).ok());
  // Ids handed out are never handed out again: the next one is past every one seen.
  Result<SceneGraph> last = parse_scene_json(files.back());
  ASSERT_TRUE(last.ok());
  EXPECT_GE(g.next_id(), last.value().next_id());
  EXPECT_GE(g.next_id(), wrapper + 1);
}

// Random edits, groups, undos and redos against a model: the list of files along the
// current branch. Every undo and redo must land on the file the model holds.
TEST(SceneHistory, RandomEditsUndoAndRedoAgainstAModel) {
  std::mt19937 rng(1717);
  auto chance = [&](double p) { return std::bernoulli_distribution(p)(rng); };
  auto pick = [&](const std::vector<NodeId>& v) { return v[std::uniform_int_distribution<size_t>(0, v.size() - 1)(rng)]; };
  SceneGraph g;
  for (int i = 0; i < 30; ++i) ASSERT_TRUE(g.add_node(sphere(1.0f)).ok());  // a wide parent: splices
  SceneHistory h(100000, size_t(1) << 30);  // nothing dropped: the model keeps every step
  std::vector<std::string> files{without_id_counters(save_scene_json(g))};
  size_t at = 0;  // files[at] is the scene now
  bool in_group = false;
  bool group_recorded = false;  // the open group has its step
  auto leaves = [&] {
    std::vector<NodeId> v;
    for (const auto& [id, n] : g.nodes())
      if (kind_spec(n.kind).category == NodeCategory::kPrimitive) v.push_back(id);
    return v;
  };
  for (int op = 0; op < 600; ++op) {
    if (!in_group && chance(0.05)) {
      h.begin_group("group");
      in_group = true;
      group_recorded = false;
    } else if (in_group && chance(0.2)) {
      h.end_group();
      in_group = false;
    }
    const double r = std::uniform_real_distribution<double>(0, 1)(rng);
    if (!in_group && r < 0.15 && at > 0) {
      ASSERT_TRUE(h.undo(g).ok());
      --at;
    } else if (!in_group && r < 0.25 && at + 1 < files.size()) {
      ASSERT_TRUE(h.redo(g).ok());
      ++at;
    } else {
      const std::vector<NodeId> prims = leaves();
      const NodeId a = pick(prims);
      Status s;
      const double e = std::uniform_real_distribution<double>(0, 1)(rng);
      if ((e < 0.25 && g.nodes().size() < 80) || prims.size() < 4) {
        AddNodeRequest req = sphere(0.5f);
        req.index = std::uniform_int_distribution<int>(-1, int(g.node(kDistanceFieldId).children.size()))(rng);
        s = h.apply(g, "add", [&](SceneGraph& x) { return x.add_node(req); }).status();
      } else if (e < 0.4) {
        AddNodeRequest wrap = of_kind(chance(0.5) ? NodeKind::kRigidTransform : NodeKind::kUnion, kNoNode, {a});
        s = h.apply(g, "wrap", [&](SceneGraph& x) { return x.add_node(wrap); }).status();
      } else if (e < 0.55) {
        const NodeId top = g.node(a).parent == kDistanceFieldId ? a : g.node(a).parent;
        s = h.apply(g, "delete", [&](SceneGraph& x) { return x.delete_node(top, true); });
      } else if (e < 0.7) {
        const NodeId b = pick(prims);
        const NodeId to = chance(0.5) ? kDistanceFieldId : g.node(b).parent;
        const int index = std::uniform_int_distribution<int>(-1, 3)(rng);
        s = h.apply(g, "move", [&](SceneGraph& x) { return x.move_node(a, to, index); });
      } else if (e < 0.9) {
        const float radius = std::uniform_real_distribution<float>(0.1f, 3.0f)(rng);
        s = h.apply(g, "radius", [&](SceneGraph& x) {
          return x.set_params(a, {{g.node(a).kind == NodeKind::kSphere ? "radius" : "color", g.node(a).kind == NodeKind::kSphere ? std::vector<float>{radius} : std::vector<float>{0.5f, 0.5f, radius / 3}}});
        });
      } else {
        s = h.apply(g, "rename", [&](SceneGraph& x) { return x.rename(a, "N" + std::to_string(op)); });
      }
      if (s.ok()) {  // else a rule said no (a move that breaks one): nothing recorded
        files.resize(at + 1);  // a new edit drops the redo steps
        if (in_group && group_recorded) {
          files[at] = without_id_counters(save_scene_json(g));  // the group's step grows
        } else {
          files.push_back(without_id_counters(save_scene_json(g)));
          ++at;
          group_recorded = in_group;
        }
      }
    }
    ASSERT_EQ(without_id_counters(save_scene_json(g)), files[at]) << "after operation " << op;
    ASSERT_EQ(h.undo_steps(), at) << "after operation " << op;
  }
  ASSERT_TRUE(g.check_invariants().ok());
}

TEST(SceneHistory, StepsCostTheEditNotTheScene) {
  // 10,000 objects under "Distance Field": a copy of the scene is megabytes, the
  // parent's child list alone 40 KB.
  SceneGraph g;
  for (int i = 0; i < 10000; ++i) ASSERT_TRUE(g.add_node(sphere(1.0f)).ok());
  const std::string original = save_scene_json(g);
  ASSERT_GT(g.structure_bytes(), size_t(2) << 20);
  SceneHistory h;
  const NodeId added = h.apply(g, "add", [](SceneGraph& s) { return s.add_node(sphere(2.0f)); }).value();
  EXPECT_LT(h.bytes(), 2048u) << "an add keeps the new node and the changed part of its parent's list";
  const NodeId middle = g.node(kDistanceFieldId).children[5000];
  ASSERT_TRUE(h.apply(g, "delete", [&](SceneGraph& s) { return s.delete_node(middle, false); }).ok());
  h.begin_group("Drag");
  for (int i = 0; i < 100; ++i)
    ASSERT_TRUE(h.apply(g, "x", [&](SceneGraph& s) { return s.set_params(added, {{"radius", {1.0f + 0.01f * float(i)}}}); }).ok());
  h.end_group();
  EXPECT_EQ(h.undo_steps(), 3u);
  EXPECT_LT(h.bytes(), 4096u);
  // Exact all the same.
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(h.undo(g).ok());
  EXPECT_EQ(without_id_counters(save_scene_json(g)), without_id_counters(original));
  EXPECT_LT(h.bytes(), 4096u) << "redo steps are as small";
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(h.redo(g).ok());
  EXPECT_EQ(g.find(middle), nullptr);
  EXPECT_EQ(g.param(added, "radius"), std::vector<float>{1.99f});
  EXPECT_EQ(g.node(kDistanceFieldId).children.size(), 10000u);
  EXPECT_TRUE(g.check_invariants().ok());
}

TEST(SceneHistory, TheByteBoundDropsTheOldestSteps) {
  SceneGraph g;
  const size_t bound = 8 * 1024;
  SceneHistory h(1000, bound);
  std::vector<NodeId> ids;
  for (int i = 0; i < 200; ++i)
    ids.push_back(h.apply(g, "add", [](SceneGraph& s) { return s.add_node(sphere(1)); }).value());
  EXPECT_LE(h.bytes(), bound);
  EXPECT_GT(h.undo_steps(), 2u);
  EXPECT_LT(h.undo_steps(), 200u);
  // What is left undoes the newest edits; the oldest stay done. (Redo steps count too,
  // so undoing may drop a few more of the oldest.)
  size_t undone = 0;
  while (h.undo(g).ok()) ++undone;
  EXPECT_GT(undone, 2u);
  EXPECT_EQ(g.node(kDistanceFieldId).children, std::vector<NodeId>(ids.begin(), ids.end() - long(undone)));
  EXPECT_LE(h.bytes(), bound);
  EXPECT_EQ(h.redo_steps(), undone);
  // The newest step stays even when it alone is over the bound.
  SceneHistory tiny(10, 1);
  ASSERT_TRUE(tiny.apply(g, "a", [](SceneGraph& s) { return s.add_node(sphere(1)); }).ok());
  EXPECT_EQ(tiny.undo_steps(), 1u);
  ASSERT_TRUE(tiny.apply(g, "b", [](SceneGraph& s) { return s.add_node(sphere(2)); }).ok());
  EXPECT_EQ(tiny.undo_steps(), 1u);
  EXPECT_EQ(tiny.undo_label(), "b");
  EXPECT_GT(tiny.bytes(), 1u);
  ASSERT_TRUE(tiny.undo(g).ok());
  EXPECT_EQ(tiny.redo_steps(), 1u);
  EXPECT_FALSE(tiny.undo(g).ok());
}

TEST(SceneHistory, ACompoundEditThatFailsChangesNothing) {
  SceneGraph g = make_demo_scene();
  SceneHistory h;
  ASSERT_TRUE(h.apply(g, "add", [](SceneGraph& s) { return s.add_node(sphere(1)); }).ok());
  const std::string before = save_scene_json(g);
  const uint64_t revision = g.revision(), topology = g.topology_revision();
  const NodeId next_id = g.next_id();
  const AssetId next_asset_id = g.next_asset_id();
  // Two accepted graph edits, then a limit of the caller (SceneHost's node count) says no.
  auto r = h.apply(g, "two", [&](SceneGraph& s) -> Result<NodeId> {
    Asset a;
    a.grid = small_grid(0.5f);
    Result<AssetId> id = s.add_asset(a);
    if (!id.ok()) return id.status();
    Result<NodeId> n = s.add_node(sphere(2));
    if (!n.ok()) return n;
    return Status::precondition("over the caller's limit");
  });
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(save_scene_json(g), before);
  EXPECT_EQ(g.revision(), revision);
  EXPECT_EQ(g.topology_revision(), topology);
  EXPECT_EQ(g.next_id(), next_id);
  EXPECT_EQ(g.next_asset_id(), next_asset_id);
  EXPECT_TRUE(g.assets().empty());
  EXPECT_EQ(h.undo_steps(), 1u);
  EXPECT_EQ(h.undo_label(), "add");
}

TEST(SceneHistory, AssignmentAndReplacementAreRecordedByWhatDiffers) {
  SceneGraph g;
  for (int i = 0; i < 2000; ++i) ASSERT_TRUE(g.add_node(sphere(1.0f)).ok());
  const std::string original = save_scene_json(g);
  const NodeId edited = g.node(kDistanceFieldId).children[7];
  SceneGraph other = g;
  ASSERT_TRUE(other.set_params(edited, {{"radius", {3.0f}}}).ok());
  SceneHistory h;
  // A load of a file that differs in one node costs that node.
  const std::string file = save_scene_json(other);
  ASSERT_TRUE(h.apply(g, "load", [&](SceneGraph& s) { return load_scene_json(file, &s); }).ok());
  EXPECT_EQ(g.param(edited, "radius"), std::vector<float>{3.0f});
  EXPECT_LT(h.bytes(), 2048u);
  ASSERT_TRUE(h.undo(g).ok());
  EXPECT_EQ(without_id_counters(save_scene_json(g)), without_id_counters(original));
  // A plain assignment inside an edit is recorded the same way.
  ASSERT_TRUE(other.delete_node(edited, false).ok());
  ASSERT_TRUE(h.apply(g, "assign", [&](SceneGraph& s) {
    s = other;
    return Status();
  }).ok());
  EXPECT_EQ(g.find(edited), nullptr);
  ASSERT_TRUE(h.undo(g).ok());
  EXPECT_EQ(without_id_counters(save_scene_json(g)), without_id_counters(original));
  EXPECT_TRUE(g.check_invariants().ok());
}

TEST(SceneHistory, AnEditAroundTheHistoryDropsItsSteps) {
  SceneGraph g;
  SceneHistory h;
  ASSERT_TRUE(h.apply(g, "add", [](SceneGraph& s) { return s.add_node(sphere(1)); }).ok());
  const NodeId outside = g.add_node(sphere(2)).value();  // not through the history
  const std::string now = save_scene_json(g);
  const Status s = h.undo(g);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.code(), ErrorCode::kFailedPrecondition);
  EXPECT_NE(s.message().find("outside the undo history"), std::string::npos) << s.message();
  EXPECT_EQ(save_scene_json(g), now);
  EXPECT_EQ(h.undo_steps(), 0u);
  EXPECT_NE(g.find(outside), nullptr);
  // The history goes on from here.
  ASSERT_TRUE(h.apply(g, "add", [](SceneGraph& x) { return x.add_node(sphere(3)); }).ok());
  ASSERT_TRUE(h.undo(g).ok());
  EXPECT_EQ(save_scene_json(g).size(), now.size());
  EXPECT_TRUE(g.check_invariants().ok());
}

}  // namespace
}  // namespace dfm::scene
