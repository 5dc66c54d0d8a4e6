// Undo and redo (scene/history.h): exact restoration, drags as one step, the redo
// branch discarded by a new edit, rejected edits never recorded, ids never reused.
#include <gtest/gtest.h>

#include "scene/demo_scene.h"
#include "scene/history.h"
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

}  // namespace
}  // namespace dfm::scene
