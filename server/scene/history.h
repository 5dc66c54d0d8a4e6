// Undo and redo over one linear history of whole-scene snapshots, shared by every client
// of a scene: undo takes back the most recent accepted edit, whoever made it, and a new
// edit after an undo discards the redo steps. A group (a manipulator drag: begin, many
// parameter edits, end) is one step. Snapshots are whole graphs, so an undo restores
// exactly what was there, ids and name counters included; the number of steps kept is
// capped, oldest dropped first.
#pragma once

#include <deque>
#include <string>
#include <utility>

#include "scene/graph.h"

namespace dfm::scene {

class SceneHistory {
 public:
  explicit SceneHistory(size_t max_steps = 256) : max_steps_(max_steps ? max_steps : 1) {}

  // Runs `edit(scene)` (returning Status or Result<T>); when it is accepted, records the
  // scene as it was before under `label` and clears the redo steps. Inside a group only the
  // group's first accepted edit records a snapshot. A rejected edit records nothing.
  template <typename Edit>
  auto apply(SceneGraph& scene, std::string label, Edit&& edit) {
    const bool snapshot_needed = !group_open_ || !group_recorded_;
    SceneGraph before = snapshot_needed ? scene : SceneGraph();
    auto result = edit(scene);
    if (result.ok()) {
      if (snapshot_needed) push(std::move(before), group_open_ ? group_label_ : std::move(label));
      if (group_open_) group_recorded_ = true;
      redo_.clear();
    }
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

 private:
  struct Step {
    SceneGraph scene;   // the scene on the other side of this step
    std::string label;  // what the step did, e.g. "Add Sphere 1"
  };
  void push(SceneGraph before, std::string label);
  static void restore(SceneGraph& scene, SceneGraph snapshot);
  // Moves the newest step of `from` onto `to`, restoring its scene (undo or redo).
  Status travel(std::deque<Step>& from, std::deque<Step>& to, SceneGraph& scene, const char* nothing);

  size_t max_steps_;
  std::deque<Step> undo_;
  std::deque<Step> redo_;
  bool group_open_ = false;
  bool group_recorded_ = false;
  std::string group_label_;
};

}  // namespace dfm::scene
