// Undo and redo over one linear history, shared by every client of a scene: undo takes
// back the most recent accepted edit, whoever made it, and a new edit after an undo
// discards the redo steps. A group (a manipulator drag: begin, many parameter edits, end)
// is one step.
//
// A step holds what its edits changed, not the scene (SceneGraph::record_changes): the
// nodes and assets touched as they were before (asset data shared, never copied), the
// name counters and render settings when they changed. So an edit costs memory and time
// in proportion to what it touched, and an undo restores exactly what was there (ids,
// names, counters, assets); ids handed out stay used (SceneGraph::revert). A long child
// list (the "Distance Field" of a big scene) is kept as the part an edit changed, the
// rest read back from the scene when the step is taken.
//
// The history is bounded by steps and by bytes (estimated heap held, asset data
// included), oldest dropped first; the newest step is always kept, so the latest edit can
// be undone even when it alone is over the byte bound.
//
// Contract: between steps the scene changes only through apply(), undo() and redo() of
// this history (SceneHost holds both under one lock). An edit made around it leaves the
// steps describing another scene: the history notices (by the revision) and drops them;
// undo and redo then report FAILED_PRECONDITION.
#pragma once

#include <cstddef>
#include <deque>
#include <map>
#include <string>
#include <utility>

#include "scene/graph.h"

namespace dfm::scene {

class SceneHistory {
 public:
  static constexpr size_t kDefaultMaxSteps = 256;
  static constexpr size_t kDefaultMaxBytes = size_t(64) << 20;

  explicit SceneHistory(size_t max_steps = kDefaultMaxSteps, size_t max_bytes = kDefaultMaxBytes)
      : max_steps_(max_steps ? max_steps : 1), max_bytes_(max_bytes) {}

  // Runs `edit(scene)` (returning Status or Result<T>) while recording what it changes.
  // When it is accepted, the record becomes a step named `label` (inside a group: part of
  // the group's step) and the redo steps are cleared. When it is rejected, everything it
  // changed before failing is rolled back (an edit made of several graph edits fails as a
  // whole) and nothing is recorded. Does not nest.
  template <typename Edit>
  auto apply(SceneGraph& scene, std::string label, Edit&& edit) {
    SceneDelta change;
    auto result = [&] {
      Recording recording(scene, &change);
      return edit(scene);
    }();
    if (!result.ok()) {
      scene.rollback(std::move(change));
      return result;
    }
    record(scene, std::move(change), std::move(label));
    return result;
  }

  // Groups: edits between begin_group and end_group are one step named `label`. Groups
  // do not nest; begin_group while one is open ends it first.
  void begin_group(std::string label);
  void end_group();
  bool group_open() const { return group_open_; }

  // Restores the scene before the most recent step (FAILED_PRECONDITION when there is
  // none). Ends an open group first.
  Status undo(SceneGraph& scene);
  Status redo(SceneGraph& scene);

  size_t undo_steps() const { return undo_.size(); }
  size_t redo_steps() const { return redo_.size(); }
  // Label of the step undo / redo would take back / replay; empty when none.
  std::string undo_label() const { return undo_.empty() ? std::string() : undo_.back().label; }
  std::string redo_label() const { return redo_.empty() ? std::string() : redo_.back().label; }
  // Heap bytes the undo and redo steps hold (an estimate; what max_bytes bounds).
  size_t bytes() const { return bytes_; }
  size_t max_bytes() const { return max_bytes_; }
  size_t max_steps() const { return max_steps_; }

 private:
  // A node image whose child list is stored in part: the first `head` and last `tail`
  // children are those the node has in the state the step is taken from.
  struct Splice {
    uint32_t head = 0;
    uint32_t tail = 0;
  };
  struct Step {
    std::string label;
    SceneDelta before;                 // the state on the other side of this step
    std::map<NodeId, Splice> spliced;  // images in before.nodes with partial children
    size_t bytes = 0;
  };
  // Stops the recording however the edit leaves (an exception included).
  struct Recording {
    Recording(SceneGraph& scene, SceneDelta* delta) : scene_(scene) { scene_.record_changes(delta); }
    ~Recording() { scene_.record_changes(nullptr); }
    Recording(const Recording&) = delete;
    Recording& operator=(const Recording&) = delete;
    SceneGraph& scene_;
  };

  void record(const SceneGraph& scene, SceneDelta change, std::string label);
  // Moves the newest step of `from` onto `to`, restoring its scene (undo or redo).
  Status travel(std::deque<Step>& from, std::deque<Step>& to, SceneGraph& scene, const char* nothing);
  // True when a scene at `revision` is the one the steps lead back from (or there are
  // none); otherwise drops them all.
  bool in_step(uint64_t revision);
  void clear();
  void trim();
  static void splice(Step& step, const SceneGraph& scene, NodeId id);
  static void unsplice(Step& step, const SceneGraph& scene);
  static size_t step_bytes(const Step& step);

  size_t max_steps_;
  size_t max_bytes_;
  std::deque<Step> undo_;
  std::deque<Step> redo_;
  size_t bytes_ = 0;
  uint64_t revision_ = 0;  // the scene's revision after the newest step (or travel)
  bool group_open_ = false;
  bool group_recorded_ = false;
  std::string group_label_;
};

}  // namespace dfm::scene
