#include "scene/history.h"

namespace dfm::scene {

void SceneHistory::push(SceneGraph before, std::string label) {
  undo_.push_back({std::move(before), std::move(label)});
  while (undo_.size() > max_steps_) undo_.pop_front();
}

void SceneHistory::begin_group(std::string label) {
  end_group();
  group_open_ = true;
  group_recorded_ = false;
  group_label_ = std::move(label);
}

void SceneHistory::end_group() {
  group_open_ = false;
  group_recorded_ = false;
  group_label_.clear();
}

// Ids stay unique over the scene's whole life: an id handed out before an undo is never
// handed out again, so a client holding a stale id can never address a different node.
void SceneHistory::restore(SceneGraph& scene, SceneGraph snapshot) {
  const NodeId next = scene.next_id();
  scene.replace_with(std::move(snapshot));
  scene.reserve_ids_below(next);
}

Status SceneHistory::travel(std::deque<Step>& from, std::deque<Step>& to, SceneGraph& scene,
                            const char* nothing) {
  end_group();
  if (from.empty()) return Status::precondition(nothing);
  Step step = std::move(from.back());
  from.pop_back();
  to.push_back({scene, step.label});
  restore(scene, std::move(step.scene));
  return {};
}

Status SceneHistory::undo(SceneGraph& scene) { return travel(undo_, redo_, scene, "nothing to undo"); }

Status SceneHistory::redo(SceneGraph& scene) { return travel(redo_, undo_, scene, "nothing to redo"); }

}  // namespace dfm::scene
