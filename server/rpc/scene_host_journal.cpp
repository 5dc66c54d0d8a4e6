// SceneHost and its journal (rpc/journal.h): what an accepted edit records, group
// commit, snapshots for compaction and the state a recovery restores.
#include "rpc/scene_host.h"

#include <algorithm>
#include <utility>

#include "scene/serialization.h"

namespace dfm::rpc {

using scene::Result;
using scene::SceneGraph;
using scene::Status;
using Kind = SceneEvent::Kind;
using journal::Op;

uint64_t SceneHost::journal_locked(Op op, std::string_view fields) {
  // The step tracking mirrors SceneHistory::record: an accepted edit makes a new step
  // unless it continues the open group's, and clears the redo steps.
  switch (op) {
    case Op::kBeginGroup:
      group_step_pending_ = true;
      break;
    case Op::kEndGroup:
      group_step_pending_ = false;
      break;
    case Op::kUndo:
    case Op::kRedo:
      break;  // travel() moved the flag
    case Op::kState:
      // Replay sets this scene with a fresh history: no step before it is rebuilt.
      std::fill(undo_replayable_.begin(), undo_replayable_.end(), false);
      std::fill(redo_replayable_.begin(), redo_replayable_.end(), false);
      break;
    default:
      if (!history_.group_open() || group_step_pending_) undo_replayable_.push_back(true);
      if (history_.group_open()) group_step_pending_ = false;
      redo_replayable_.clear();
      break;
  }
  while (undo_replayable_.size() > history_.undo_steps()) undo_replayable_.pop_front();
  while (redo_replayable_.size() > history_.redo_steps()) redo_replayable_.pop_front();
  if (!journal_) return 0;
  return journal_->append(op, scene_.revision(), fields);
}

void SceneHost::commit(uint64_t ticket) {
  if (ticket && journal_) journal_->wait(ticket);
}

void SceneHost::attach_journal(journal::StateDir* journal) {
  std::lock_guard<std::mutex> lock(mutex_);
  journal_ = journal;
  undo_replayable_.assign(history_.undo_steps(), true);
  redo_replayable_.assign(history_.redo_steps(), true);
}

bool SceneHost::cut_snapshot(journal::Cut* out) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!journal_ || history_.group_open()) return false;
  std::fill(undo_replayable_.begin(), undo_replayable_.end(), false);
  std::fill(redo_replayable_.begin(), redo_replayable_.end(), false);
  out->position = journal_->rotate_locked();
  out->scene = snapshot_locked();
  return true;
}

void SceneHost::set_revisions(SceneGraph& graph, uint64_t revision, uint64_t topology_revision) {
  // An empty delta restores the counters alone (SceneGraph::rollback).
  scene::SceneDelta counters;
  counters.next_id = graph.next_id();
  counters.next_asset_id = graph.next_asset_id();
  counters.revision = revision;
  counters.topology_revision = topology_revision;
  graph.rollback(std::move(counters));
}

Status SceneHost::restore_state(const std::string& content, uint64_t revision,
                                uint64_t topology_revision) {
  Result<SceneGraph> parsed = scene::parse_scene_json(content);
  if (!parsed.ok()) return parsed.status();
  set_revisions(parsed.value(), revision, topology_revision);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    scene_ = std::move(parsed.value());
    history_ = scene::SceneHistory(limits_.history_steps, limits_.history_bytes);
    undo_replayable_.clear();
    redo_replayable_.clear();
    group_step_pending_ = false;
    group_owner_ = 0;
    SceneEvent e;
    e.kind = Kind::kSceneReplaced;
    e.revision = scene_.revision();
    e.scene = snapshot_locked();
    e.label = "Restore";
    push_event_locked(std::move(e));
  }
  notify();
  return {};
}

}  // namespace dfm::rpc
