// SceneHost: the shared scene, its history and its event log, without a server process.
#include "rpc/scene_host.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "scene/demo_scene.h"
#include "scene/serialization.h"

namespace dfm::rpc {
namespace {

using scene::AddNodeRequest;
using scene::NodeKind;

AddNodeRequest sphere(float radius) {
  AddNodeRequest r;
  r.kind = NodeKind::kSphere;
  r.params = {{"radius", {radius}}};
  return r;
}

std::string without_next_id(std::string s) {
  const size_t at = s.find("\"next_id\"");
  return at == std::string::npos ? s : s.erase(at, s.find('\n', at) - at);
}

struct CountingListener : SceneListener {
  int calls = 0;
  void scene_changed() override { ++calls; }
};

TEST(SceneHostTest, EditsProduceOneEventEachInRevisionOrder) {
  SceneHost host{scene::SceneGraph()};
  auto listener = std::make_shared<CountingListener>();
  host.add_listener(listener);
  const SceneEvent snap = host.snapshot_event();
  auto added = host.add_node(sphere(1.0f), {7, false});
  ASSERT_TRUE(added.ok());
  ASSERT_TRUE(host.set_params(added.value().id, {{"radius", {2.0f}}}, {}).ok());
  ASSERT_TRUE(host.rename(added.value().id, "Ball", {}).ok());
  ASSERT_TRUE(host.delete_node(added.value().id, false, {}).ok());
  EXPECT_EQ(listener->calls, 4);

  std::vector<SceneEvent> events;
  ASSERT_TRUE(host.events_after(snap.sequence, 100, &events));
  ASSERT_EQ(events.size(), 4u);
  EXPECT_EQ(events[0].kind, SceneEvent::Kind::kNodeAdded);
  EXPECT_EQ(events[0].origin_viewer, 7u);
  EXPECT_EQ(events[0].nodes[0].id, added.value().id);
  EXPECT_EQ(events[0].nodes[1].id, scene::kDistanceFieldId);  // the parent, with its new child
  EXPECT_EQ(events[1].kind, SceneEvent::Kind::kParamsChanged);
  EXPECT_FLOAT_EQ(events[1].nodes[0].values[0], 2.0f);  // the value after the edit
  EXPECT_EQ(events[2].nodes[0].name, "Ball");
  EXPECT_EQ(events[3].kind, SceneEvent::Kind::kNodeDeleted);
  EXPECT_EQ(events[3].removed, std::vector<NodeId>{added.value().id});
  for (size_t i = 1; i < events.size(); ++i) EXPECT_EQ(events[i].revision, events[i - 1].revision + 1);
}

// Delete, set_params, rename, move and render settings share one path (SceneHost::edit):
// each labels its undo step and its event alike, names its origin, carries the nodes a
// client needs to update its tree, and one that fails anywhere leaves no step and no event.
TEST(SceneHostTest, EveryEditLabelsItsStepAndEventAndCarriesWhatChanged) {
  SceneHost host{scene::SceneGraph()};
  const NodeId a = host.add_node(sphere(1.0f), {}).value().id;
  AddNodeRequest wrap;
  wrap.kind = NodeKind::kUnion;
  wrap.adopt = {a};
  const NodeId group = host.add_node(wrap, {}).value().id;
  const NodeId b = host.add_node(sphere(2.0f), {}).value().id;
  const std::string b_name = host.snapshot()->node(b).name;  // a default name
  const std::string group_name = host.snapshot()->node(group).name;
  uint64_t seq = host.snapshot_event().sequence;
  auto next_event = [&] {
    std::vector<SceneEvent> events;
    EXPECT_TRUE(host.events_after(seq, 10, &events));
    EXPECT_EQ(events.size(), 1u);
    seq = host.snapshot_event().sequence;
    return events.empty() ? SceneEvent() : events[0];
  };

  ASSERT_TRUE(host.rename(b, "Ball", {5, false}).ok());
  SceneEvent e = next_event();
  EXPECT_EQ(e.kind, SceneEvent::Kind::kNodeRenamed);
  EXPECT_EQ(e.label, "Rename " + b_name);  // the name the user knew
  EXPECT_EQ(host.undo_label(), "Rename " + b_name);
  EXPECT_EQ(e.origin_viewer, 5u);
  ASSERT_EQ(e.nodes.size(), 1u);
  EXPECT_EQ(e.nodes[0].name, "Ball");
  EXPECT_EQ(e.revision, host.revision());

  ASSERT_TRUE(host.set_params(b, {{"radius", {3.0f}}}, {}).ok());
  e = next_event();
  EXPECT_EQ(e.label, "Edit Ball");
  EXPECT_EQ(host.undo_label(), "Edit Ball");
  ASSERT_EQ(e.nodes.size(), 1u);
  EXPECT_FLOAT_EQ(e.nodes[0].values[0], 3.0f);

  ASSERT_TRUE(host.move_node(b, group, 0, {}).ok());
  e = next_event();
  EXPECT_EQ(e.kind, SceneEvent::Kind::kNodeMoved);
  EXPECT_EQ(e.label, "Move Ball");
  ASSERT_EQ(e.nodes.size(), 3u);  // the node, its old parent and its new one, after the move
  EXPECT_EQ(e.nodes[0].parent, group);
  EXPECT_EQ(e.nodes[1].id, scene::kDistanceFieldId);
  EXPECT_EQ(e.nodes[1].children, std::vector<NodeId>{group});
  EXPECT_EQ(e.nodes[2].id, group);
  EXPECT_EQ(e.nodes[2].children, (std::vector<NodeId>{b, a}));

  ASSERT_TRUE(host.set_render_settings({{"max_steps", {64.0f}}}, {2, false}).ok());
  e = next_event();
  EXPECT_EQ(e.kind, SceneEvent::Kind::kRenderSettingsChanged);
  EXPECT_EQ(e.label, "Ray marching settings");
  EXPECT_EQ(e.origin_viewer, 2u);
  ASSERT_TRUE(e.scene);
  EXPECT_EQ(e.scene->revision(), host.revision());

  ASSERT_TRUE(host.delete_node(group, true, {}).ok());
  e = next_event();
  EXPECT_EQ(e.kind, SceneEvent::Kind::kNodeDeleted);
  EXPECT_EQ(e.label, "Delete " + group_name);
  std::vector<NodeId> removed = e.removed;
  std::sort(removed.begin(), removed.end());
  EXPECT_EQ(removed, (std::vector<NodeId>{a, group, b}));
  ASSERT_EQ(e.nodes.size(), 1u);  // the parent without its child
  EXPECT_EQ(e.nodes[0].id, scene::kDistanceFieldId);
  EXPECT_TRUE(e.nodes[0].children.empty());

  // Refused by the graph (not by the lookup): no step, no event, same revision.
  const uint64_t revision = host.revision();
  EXPECT_FALSE(host.delete_node(scene::kDistanceFieldId, true, {}).ok());
  EXPECT_FALSE(host.rename(scene::kLightingId, "", {}).ok());
  EXPECT_FALSE(host.move_node(scene::kLightingId, scene::kDistanceFieldId, 0, {}).ok());
  EXPECT_FALSE(host.set_render_settings({{"no_such_setting", {1.0f}}}, {}).ok());
  EXPECT_EQ(host.delete_node(12345, false, {}).status().code(), scene::ErrorCode::kNotFound);
  EXPECT_EQ(host.revision(), revision);
  EXPECT_EQ(host.snapshot_event().sequence, seq);
  EXPECT_EQ(host.undo_label(), "Delete " + group_name);
}

TEST(SceneHostTest, RejectedEditChangesNothingAndEmitsNothing) {
  SceneHost host{scene::make_demo_scene()};
  const std::string before = host.save(nullptr);
  const uint64_t rev = host.revision();
  const uint64_t seq = host.snapshot_event().sequence;
  EXPECT_FALSE(host.add_node(sphere(-1.0f), {}).ok());
  EXPECT_EQ(host.set_params(999, {{"radius", {1.0f}}}, {}).status().code(), scene::ErrorCode::kNotFound);
  EXPECT_FALSE(host.load("{ not json", {}).ok());
  EXPECT_FALSE(host.undo({}).ok());  // nothing to undo yet
  EXPECT_EQ(host.save(nullptr), before);
  EXPECT_EQ(host.revision(), rev);
  EXPECT_EQ(host.snapshot_event().sequence, seq);
}

TEST(SceneHostTest, NodeLimitIsEnforced) {
  SceneLimits limits;
  limits.max_nodes = 5;  // root, Distance Field, Lighting + 2
  SceneHost host{scene::SceneGraph(), limits};
  ASSERT_TRUE(host.add_node(sphere(1.0f), {}).ok());
  ASSERT_TRUE(host.add_node(sphere(1.0f), {}).ok());
  auto third = host.add_node(sphere(1.0f), {});
  ASSERT_FALSE(third.ok());
  EXPECT_NE(third.status().message().find("at most 5 nodes"), std::string::npos);
  EXPECT_EQ(host.snapshot()->nodes().size(), 5u);
}

TEST(SceneHostTest, ParameterSlotLimitIsEnforced) {
  SceneHost host{scene::SceneGraph()};
  const uint32_t slots = uint32_t(host.flat_snapshot().flat->program.params.size());
  host.set_max_param_slots(slots + 1);  // room for a sphere's slots? no: a sphere needs 2
  EXPECT_EQ(host.add_node(sphere(1.0f), {}).status().code(), scene::ErrorCode::kFailedPrecondition);
  host.set_max_param_slots(slots + 64);
  EXPECT_TRUE(host.add_node(sphere(1.0f), {}).ok());
}

TEST(SceneHostTest, UndoRedoReplaceTheSceneAndReport) {
  SceneHost host{scene::SceneGraph()};
  const std::string empty = host.save(nullptr);
  ASSERT_TRUE(host.add_node(sphere(1.0f), {}).ok());
  const std::string one = host.save(nullptr);
  auto undone = host.undo({3, false});
  ASSERT_TRUE(undone.ok());
  EXPECT_EQ(undone.value().label, "Add Sphere");
  // Equal but for next_id: undo never hands the undone node's id out again.
  EXPECT_EQ(without_next_id(host.save(nullptr)), without_next_id(empty));
  EXPECT_NE(host.save(nullptr), empty);
  std::vector<SceneEvent> events;
  ASSERT_TRUE(host.events_after(host.snapshot_event().sequence - 1, 10, &events));
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(events[0].kind, SceneEvent::Kind::kSceneReplaced);
  EXPECT_EQ(events[0].label, "Undo Add Sphere");
  ASSERT_TRUE(host.redo({}).ok());
  EXPECT_EQ(host.save(nullptr), one);
}

TEST(SceneHostTest, GroupEndsWhenItsViewerCloses) {
  SceneHost host{scene::SceneGraph()};
  auto added = host.add_node(sphere(1.0f), {});
  ASSERT_TRUE(added.ok());
  const NodeId id = added.value().id;
  host.begin_group("Drag", {9, true});
  for (int i = 0; i < 20; ++i) ASSERT_TRUE(host.set_params(id, {{"radius", {1.0f + 0.1f * float(i)}}}, {9, true}).ok());
  host.viewer_closed(9);  // the dragging client went away mid-drag
  ASSERT_TRUE(host.set_params(id, {{"radius", {5.0f}}}, {}).ok());  // a separate step
  ASSERT_TRUE(host.undo({}).ok());
  EXPECT_FLOAT_EQ(host.snapshot()->param(id, "radius")[0], 1.0f + 0.1f * 19.0f);
  auto drag = host.undo({});
  ASSERT_TRUE(drag.ok());
  EXPECT_EQ(drag.value().label, "Drag");
  EXPECT_FLOAT_EQ(host.snapshot()->param(id, "radius")[0], 1.0f);
}

TEST(SceneHostTest, SubscriberThatFellBehindStartsOverFromASnapshot) {
  SceneLimits limits;
  limits.event_log_length = 4;
  SceneHost host{scene::SceneGraph(), limits};
  const uint64_t seq = host.snapshot_event().sequence;
  for (int i = 0; i < 6; ++i) ASSERT_TRUE(host.add_node(sphere(1.0f), {}).ok());
  std::vector<SceneEvent> events;
  EXPECT_FALSE(host.events_after(seq, 10, &events));  // the first two left the log
  EXPECT_TRUE(events.empty());
  const SceneEvent snap = host.snapshot_event();
  EXPECT_EQ(snap.scene->nodes().size(), 3u + 6u);
  EXPECT_TRUE(host.events_after(snap.sequence, 10, &events));
  EXPECT_TRUE(events.empty());
}

TEST(SceneHostTest, EventLogAndHistoryAreBoundedByBytes) {
  // 3,000 objects: every add event carries the parent with its 3,000 children (12 KB),
  // every undo event the whole scene (hundreds of KB).
  scene::SceneGraph big;
  for (int i = 0; i < 3000; ++i) ASSERT_TRUE(big.add_node(sphere(1.0f)).ok());
  SceneLimits limits;
  limits.max_nodes = 100000;
  limits.event_log_bytes = 200 * 1024;
  SceneHost host{std::move(big), limits};
  const uint64_t start = host.snapshot_event().sequence;
  for (int i = 0; i < 100; ++i) ASSERT_TRUE(host.add_node(sphere(2.0f), {}).ok());
  EXPECT_LE(host.event_log_bytes(), limits.event_log_bytes);
  std::vector<SceneEvent> events;
  EXPECT_FALSE(host.events_after(start, 1000, &events));  // the oldest left: start over
  const uint64_t last = host.snapshot_event().sequence;
  events.clear();
  ASSERT_TRUE(host.events_after(last - 3, 10, &events));  // the newest are there
  EXPECT_EQ(events.size(), 3u);
  // Undo events hold whole scenes: the log keeps fewer of them, always the newest.
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(host.undo({}).ok());
  EXPECT_GT(host.event_log_bytes(), 0u);
  events.clear();
  ASSERT_TRUE(host.events_after(host.snapshot_event().sequence - 1, 10, &events));
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(events[0].kind, SceneEvent::Kind::kSceneReplaced);
  EXPECT_EQ(events[0].scene->nodes().size(), 3u + 3000u + 95u);
  // The history holds the 100 adds as changes: a few KB, not 100 scenes.
  EXPECT_GT(host.history_bytes(), 0u);
  EXPECT_LT(host.history_bytes(), 100u * 1024);
}

TEST(SceneHostTest, AnAddOverALimitChangesNothing) {
  // The add runs in place and is rolled back when the limit says no (no copy of the scene).
  SceneLimits limits;
  limits.max_nodes = 4;
  SceneHost host{scene::SceneGraph(), limits};
  ASSERT_TRUE(host.add_node(sphere(1.0f), {}).ok());
  std::string before;
  const uint64_t revision = host.revision();
  before = host.save(nullptr);
  const std::string undo = host.undo_label();
  EXPECT_FALSE(host.add_node(sphere(1.0f), {}).ok());
  AddNodeRequest wrap;
  wrap.kind = NodeKind::kRigidTransform;
  wrap.adopt = {host.snapshot()->node(scene::kDistanceFieldId).children[0]};
  EXPECT_FALSE(host.add_node(wrap, {}).ok());
  EXPECT_EQ(host.save(nullptr), before);
  EXPECT_EQ(host.revision(), revision);
  EXPECT_EQ(host.undo_label(), undo);
  ASSERT_TRUE(host.undo({}).ok());
  EXPECT_EQ(host.snapshot()->nodes().size(), 3u);
}

TEST(SceneHostTest, FlatSnapshotRepacksParametersWithoutReflattening) {
  SceneHost host{scene::make_demo_scene()};
  const FlatSnapshot a = host.flat_snapshot();
  const NodeId sphere_id = host.snapshot()->node(scene::kDistanceFieldId).children.front();
  const auto radius = host.snapshot()->param(sphere_id, "radius");
  if (!radius.empty()) {
    ASSERT_TRUE(host.set_params(sphere_id, {{"radius", {radius[0] * 0.5f}}}, {}).ok());
  } else {
    ASSERT_TRUE(host.rename(sphere_id, "x", {}).ok());
  }
  const FlatSnapshot b = host.flat_snapshot();
  EXPECT_EQ(a.topology_revision, b.topology_revision);
  EXPECT_EQ(a.flat->program.code.size(), b.flat->program.code.size());
  EXPECT_GT(b.revision, a.revision);
}

scene::Asset small_grid() {
  auto g = std::make_shared<sdf::DistanceGrid>();
  g->size = {2, 2, 2};
  g->spacing = 1.0f;
  g->values = {-1, 1, 1, 1, 1, 1, 1, 1};
  scene::Asset a;
  a.name = "Cell";
  a.kind = scene::AssetKind::kGrid;
  a.grid = g;
  return a;
}

// Issue 14: a grid whose last user goes leaves the scene in the same step, so undo brings
// both back; files never hold it.
TEST(SceneHostTest, AGridLeavesWithItsLastUserAndUndoBringsItBack) {
  SceneHost host{scene::SceneGraph()};
  AddNodeRequest add;
  auto first = host.add_grid(small_grid(), add, {});
  ASSERT_TRUE(first.ok()) << first.status().message();
  const auto asset = scene::AssetId(first.value().node.values[0]);
  AddNodeRequest twin;
  twin.kind = NodeKind::kDistanceGrid;
  twin.params = {{"grid", {float(asset)}}};
  auto second = host.add_node(twin, {});
  ASSERT_TRUE(second.ok());
  ASSERT_TRUE(host.delete_node(first.value().id, false, {}).ok());
  EXPECT_NE(host.snapshot()->find_asset(asset), nullptr);  // still used by the twin
  ASSERT_TRUE(host.set_params(second.value().id, {{"grid", {0.0f}}}, {}).ok());
  EXPECT_EQ(host.snapshot()->find_asset(asset), nullptr);  // its last user let go
  EXPECT_EQ(host.save(nullptr).find("\"Cell\""), std::string::npos);
  ASSERT_TRUE(host.undo({}).ok());
  EXPECT_NE(host.snapshot()->find_asset(asset), nullptr);
  ASSERT_TRUE(host.set_params(second.value().id, {{"grid", {0.0f}}}, {}).ok());
  ASSERT_TRUE(host.undo({}).ok());
  ASSERT_TRUE(host.delete_node(second.value().id, false, {}).ok());
  EXPECT_TRUE(host.snapshot()->assets().empty());
  ASSERT_TRUE(host.undo({}).ok());
  EXPECT_EQ(host.snapshot()->assets().size(), 1u);
}

TEST(SceneHostTest, ClearIsOneStepOfOneRevision) {
  SceneHost host{scene::make_demo_scene()};
  ASSERT_TRUE(host.add_grid(small_grid(), AddNodeRequest{}, {}).ok());
  const std::string before = host.save(nullptr);
  const uint64_t revision = host.revision();
  auto cleared = host.clear(false, {});
  ASSERT_TRUE(cleared.ok()) << cleared.status().message();
  EXPECT_EQ(cleared.value(), revision + 1);
  auto snap = host.snapshot();
  EXPECT_TRUE(snap->node(scene::kDistanceFieldId).children.empty());
  EXPECT_FALSE(snap->node(scene::kLightingId).children.empty());  // lights stay
  EXPECT_TRUE(snap->assets().empty());
  EXPECT_EQ(host.undo_label(), "Clear scene");
  ASSERT_TRUE(host.clear(true, {}).ok());
  EXPECT_TRUE(host.snapshot()->node(scene::kLightingId).children.empty());
  ASSERT_TRUE(host.undo({}).ok());
  ASSERT_TRUE(host.undo({}).ok());
  EXPECT_EQ(without_next_id(host.save(nullptr)), without_next_id(before));
}

}  // namespace
}  // namespace dfm::rpc
