#include "scene/history.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>

namespace dfm::scene {
namespace {

// Child lists shorter than this are kept whole: splicing them saves less than it costs.
constexpr size_t kMinSplicedChildren = 16;

// The list `middle` stands for, given the list the node has in the state the splice was
// made against.
std::vector<NodeId> unspliced(const std::vector<NodeId>& middle, uint32_t head, uint32_t tail,
                              const std::vector<NodeId>& now) {
  if (size_t(head) + tail > now.size()) {
    // Only a scene changed around the history gets here, and in_step refuses those.
    std::fprintf(stderr, "dfm::scene::SceneHistory: a spliced child list does not fit its node\n");
    std::abort();
  }
  std::vector<NodeId> out;
  out.reserve(size_t(head) + middle.size() + tail);
  out.insert(out.end(), now.begin(), now.begin() + head);
  out.insert(out.end(), middle.begin(), middle.end());
  out.insert(out.end(), now.end() - tail, now.end());
  return out;
}

}  // namespace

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

void SceneHistory::clear() {
  undo_.clear();
  redo_.clear();
  bytes_ = 0;
}

bool SceneHistory::in_step(uint64_t revision) {
  if ((undo_.empty() && redo_.empty()) || revision == revision_) return true;
  clear();
  return false;
}

// Keeps of the image's child list only what differs from the node's list in `scene` now
// (an add or delete under a parent of 10,000 children keeps one id, not 10,000).
void SceneHistory::splice(Step& step, const SceneGraph& scene, NodeId id) {
  const auto it = step.before.nodes.find(id);
  if (it == step.before.nodes.end() || !it->second || step.spliced.count(id)) return;
  std::vector<NodeId>& was = it->second->children;
  const Node* now = scene.find(id);
  if (was.size() < kMinSplicedChildren || !now) return;
  const std::vector<NodeId>& cur = now->children;
  const size_t common = std::min(was.size(), cur.size());
  size_t head = 0;
  while (head < common && was[head] == cur[head]) ++head;
  size_t tail = 0;
  while (tail < common - head && was[was.size() - 1 - tail] == cur[cur.size() - 1 - tail]) ++tail;
  if (head + tail == 0) return;
  was = std::vector<NodeId>(was.begin() + long(head), was.end() - long(tail));
  step.spliced[id] = {uint32_t(head), uint32_t(tail)};
}

void SceneHistory::unsplice(Step& step, const SceneGraph& scene) {
  for (const auto& [id, s] : step.spliced) {
    std::vector<NodeId>& children = step.before.nodes.at(id)->children;
    const Node* now = scene.find(id);
    children = unspliced(children, s.head, s.tail, now ? now->children : std::vector<NodeId>{});
  }
  step.spliced.clear();
}

size_t SceneHistory::step_bytes(const Step& step) {
  return sizeof(Step) + (step.label.capacity() > 15 ? step.label.capacity() + 1 : 0) + step.before.bytes() +
         step.spliced.size() * (48 + sizeof(NodeId) + sizeof(Splice));
}

void SceneHistory::record(const SceneGraph& scene, SceneDelta change, std::string label) {
  const bool continues = in_step(change.revision);
  for (const Step& s : redo_) bytes_ -= s.bytes;
  redo_.clear();
  if (group_open_ && group_recorded_ && continues && !undo_.empty()) {
    // One more edit of the open group: its record joins the group's step. The step's
    // spliced lists are relative to the state before this edit, which `change` holds
    // whole for every node this edit touched: those are made whole before it moves on.
    Step& top = undo_.back();
    bytes_ -= top.bytes;
    std::vector<NodeId> touched;
    for (const auto& [id, image] : change.nodes) {
      touched.push_back(id);
      const auto s = top.spliced.find(id);
      if (s == top.spliced.end() || !image) continue;
      std::vector<NodeId>& children = top.before.nodes.at(id)->children;
      children = unspliced(children, s->second.head, s->second.tail, image->children);
      top.spliced.erase(s);
    }
    top.before.merge_later(std::move(change));
    for (NodeId id : touched) splice(top, scene, id);
    top.bytes = step_bytes(top);
    bytes_ += top.bytes;
  } else {
    Step step;
    step.label = group_open_ ? group_label_ : std::move(label);
    step.before = std::move(change);
    std::vector<NodeId> ids;
    for (const auto& [id, image] : step.before.nodes) ids.push_back(id);
    for (NodeId id : ids) splice(step, scene, id);
    step.bytes = step_bytes(step);
    bytes_ += step.bytes;
    undo_.push_back(std::move(step));
    if (group_open_) group_recorded_ = true;
  }
  revision_ = scene.revision();
  trim();
}

void SceneHistory::trim() {
  auto drop_oldest = [&](std::deque<Step>& steps) {
    bytes_ -= steps.front().bytes;
    steps.pop_front();
  };
  while (undo_.size() > max_steps_) drop_oldest(undo_);
  // The newest step stays whatever its size. The oldest undo steps go first; with none
  // left, the redo step farthest from now.
  while (bytes_ > max_bytes_ && undo_.size() + redo_.size() > 1) drop_oldest(undo_.empty() ? redo_ : undo_);
}

Status SceneHistory::travel(std::deque<Step>& from, std::deque<Step>& to, SceneGraph& scene,
                            const char* nothing) {
  end_group();
  if (from.empty()) return Status::precondition(nothing);
  if (!in_step(scene.revision()))
    return Status::precondition("the scene was changed outside the undo history; its steps were dropped");
  Step step = std::move(from.back());
  from.pop_back();
  bytes_ -= step.bytes;
  unsplice(step, scene);
  Step back;
  back.label = std::move(step.label);
  back.before = scene.revert(std::move(step.before));
  std::vector<NodeId> ids;
  for (const auto& [id, image] : back.before.nodes) ids.push_back(id);
  for (NodeId id : ids) splice(back, scene, id);
  back.bytes = step_bytes(back);
  bytes_ += back.bytes;
  to.push_back(std::move(back));
  revision_ = scene.revision();
  trim();
  return {};
}

Status SceneHistory::undo(SceneGraph& scene) { return travel(undo_, redo_, scene, "nothing to undo"); }

Status SceneHistory::redo(SceneGraph& scene) { return travel(redo_, undo_, scene, "nothing to redo"); }

}  // namespace dfm::scene
