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


SceneHost::SceneHost(SceneGraph initial, SceneLimits limits)
    : scene_(std::move(initial)), history_(limits.history_steps, limits.history_bytes), limits_(limits) {}

void SceneHost::add_listener(std::weak_ptr<SceneListener> listener) {
  std::lock_guard<std::mutex> lock(listeners_mutex_);
  listeners_.push_back(std::move(listener));
}

void SceneHost::notify() {
  std::vector<std::shared_ptr<SceneListener>> alive;
  {
    std::lock_guard<std::mutex> lock(listeners_mutex_);
    for (auto it = listeners_.begin(); it != listeners_.end();) {
      if (auto l = it->lock()) {
        alive.push_back(std::move(l));
        ++it;
      } else {
        it = listeners_.erase(it);
      }
    }
  }
  for (auto& l : alive) l->scene_changed();
}

size_t SceneHost::event_bytes_locked(const SceneEvent& e) const {
  size_t bytes = sizeof(LoggedEvent) + e.label.capacity() + e.message.capacity() +
                 e.removed.capacity() * sizeof(NodeId);
  for (const scene::Node& n : e.nodes) bytes += scene::node_bytes(n);
  if (e.scene) {
    // Events of one revision share its snapshot; each counts it (an upper bound).
    if (e.scene == snapshot_) {
      if (!snapshot_bytes_) snapshot_bytes_ = snapshot_->structure_bytes();
      bytes += snapshot_bytes_;
    } else {
      bytes += e.scene->structure_bytes();
    }
  }
  return bytes;
}

void SceneHost::push_event_locked(SceneEvent event) {
  event.sequence = next_sequence_++;
  const size_t bytes = event_bytes_locked(event);
  events_.push_back({std::move(event), bytes});
  events_bytes_ += bytes;
  // The newest event always stays, so subscribers in step never miss one.
  while (events_.size() > 1 && (events_.size() > limits_.event_log_length ||
                                events_bytes_ > limits_.event_log_bytes)) {
    events_bytes_ -= events_.front().bytes;
    events_.pop_front();
  }
}

std::shared_ptr<const SceneGraph> SceneHost::snapshot_locked() const {
  if (!snapshot_ || snapshot_->revision() != scene_.revision()) {
    snapshot_ = std::make_shared<const SceneGraph>(scene_);
    snapshot_bytes_ = 0;
  }
  return snapshot_;
}

Status SceneHost::check_limits_locked(const SceneGraph& trial) const {
  if (trial.nodes().size() > limits_.max_nodes) {
    return Status::precondition("a scene holds at most " + std::to_string(limits_.max_nodes) +
                                " nodes");
  }
  // No node packs more than kMaxSlotsPerNode slots, so below that many per allowed slot
  // the flattening (O(n), on every edit) is not needed to know the scene fits.
  constexpr size_t kMaxSlotsPerNode = 16;
  const size_t bound = trial.nodes().size() * kMaxSlotsPerNode + 64;
  if (limits_.max_param_slots && bound > limits_.max_param_slots) {
    const scene::FlatScene flat = scene::flatten_scene(trial);
    if (flat.program.params.size() > limits_.max_param_slots) {
      return Status::precondition("the scene would need " +
                                  std::to_string(flat.program.params.size()) +
                                  " parameter slots; this renderer holds " +
                                  std::to_string(limits_.max_param_slots));
    }
  }
  return {};
}

Result<AddResult> SceneHost::add_node(const scene::AddNodeRequest& request, EditOrigin origin) {
  AddResult out;
  std::string fields;
  if (journaling()) {
    journal::Writer w;
    w.add_request(request);
    fields = w.take();
  }
  uint64_t ticket = 0;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const scene::KindSpec* spec = scene::find_kind(request.kind);
    const std::string label = std::string("Add ") + (spec ? spec->display_name : "node");
    // Edits in place: a limit found broken after the edit rolls it back (history.h), so
    // an add costs what it changes, not a copy of the scene.
    Result<NodeId> added = history_.apply(scene_, label, [&](SceneGraph& s) -> Result<NodeId> {
      Result<NodeId> r = s.add_node(request);
      if (!r.ok()) return r;
      if (Status st = check_limits_locked(s); !st.ok()) return st;
      return r;
    });
    if (!added.ok()) return added.status();
    out.id = added.value();
    out.revision = scene_.revision();
    out.node = scene_.node(out.id);
    SceneEvent e;
    e.kind = Kind::kNodeAdded;
    e.revision = out.revision;
    e.nodes = {out.node, scene_.node(out.node.parent)};
    for (NodeId c : out.node.children) e.nodes.push_back(scene_.node(c));
    e.label = "Add " + out.node.name;
    e.origin_viewer = origin.viewer;
    push_event_locked(std::move(e));
    ticket = journal_locked(Op::kAddNode, fields);
  }
  commit(ticket);
  notify();
  return out;
}

Result<AddResult> SceneHost::add_grid(scene::Asset asset, scene::AddNodeRequest request,
                                      EditOrigin origin) {
  std::string fields;
  if (journaling()) {
    journal::Writer w;
    w.asset(asset);
    w.add_request(request);
    fields = w.take();
  }
  request.kind = scene::NodeKind::kDistanceGrid;
  const std::string label = "Import " + asset.name;
  return add_with_asset(std::move(asset), std::move(request), "grid", label, origin, Op::kAddGrid,
                        std::move(fields));
}

Result<AddResult> SceneHost::add_image(scene::Asset asset, scene::AddNodeRequest request,
                                       EditOrigin origin) {
  std::string fields;
  if (journaling()) {
    journal::Writer w;
    w.asset(asset);
    w.add_request(request);
    fields = w.take();
  }
  request.kind = scene::NodeKind::kMaterial;
  const std::string label = "Add image " + asset.name;
  for (const scene::ParamValue& p : request.params)
    if (p.name == "image") return scene::Status::invalid("AddImage sets the material's 'image' itself");
  bool typed = false;
  for (const scene::ParamValue& p : request.params) typed = typed || p.name == "type";
  if (!typed) request.params.push_back({"type", {float(int(scene::MaterialType::kImage))}});
  if (request.name.empty()) request.name = asset.name;
  return add_with_asset(std::move(asset), std::move(request), "image", label, origin, Op::kAddImage,
                        std::move(fields));
}

Result<AddResult> SceneHost::add_with_asset(scene::Asset asset, scene::AddNodeRequest request,
                                            const char* param, const std::string& label,
                                            EditOrigin origin, Op op, std::string fields) {
  AddResult out;
  uint64_t ticket = 0;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    // The asset and the node as one step: either failing rolls both back (history.h).
    Result<NodeId> added = history_.apply(scene_, label, [&](SceneGraph& s) -> Result<NodeId> {
      Result<scene::AssetId> id = s.add_asset(asset);
      if (!id.ok()) return id.status();
      request.params.push_back({param, {float(id.value())}});
      Result<NodeId> r = s.add_node(request);
      if (!r.ok()) return r;
      if (Status st = check_limits_locked(s); !st.ok()) return st;
      return r;
    });
    if (!added.ok()) return added.status();
    out.id = added.value();
    out.revision = scene_.revision();
    out.node = scene_.node(out.id);
    // Clients learn of the new asset through the whole scene.
    SceneEvent e;
    e.kind = Kind::kSceneReplaced;
    e.revision = out.revision;
    e.scene = snapshot_locked();
    e.label = label;
    e.origin_viewer = origin.viewer;
    push_event_locked(std::move(e));
    ticket = journal_locked(op, fields);
  }
  commit(ticket);
  notify();
  return out;
}

namespace {
// Id 0 is kNoNode, which edit() reads as "a scene-wide edit": an edit of one node named 0
// (a request that left the id out) is refused before it gets there.
Status no_node_zero() { return Status::not_found("no node with id 0 (the request names no node)"); }
}  // namespace

// One edit through the history, written once for every edit that is not an add: under the
// lock, `change` runs on the scene (it may first read what the event needs from the scene
// before the edit), and when the history accepts it, `describe` fills the event from the
// scene after it; listeners are told outside the lock. `id` names the edited node
// (kNoNode: none, the step is then labelled `verb` alone, else "<verb> <node's name>").
template <typename Change, typename Describe>
Result<uint64_t> SceneHost::edit(NodeId id, const char* verb, Kind kind, EditOrigin origin,
                                 Op op, std::string fields, Change&& change, Describe&& describe) {
  uint64_t revision = 0;
  uint64_t ticket = 0;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    std::string label = verb;
    if (id != scene::kNoNode) {
      const scene::Node* node = scene_.find(id);
      if (!node) return Status::not_found("no node with id " + std::to_string(id));
      label += " " + node->name;
    }
    if (Status st = history_.apply(scene_, label, change); !st.ok()) return st;
    revision = scene_.revision();
    SceneEvent e;
    e.kind = kind;
    e.revision = revision;
    e.label = std::move(label);
    e.origin_viewer = origin.viewer;
    describe(e);
    push_event_locked(std::move(e));
    ticket = journal_locked(op, fields);
  }
  commit(ticket);
  notify();
  return revision;
}

Result<uint64_t> SceneHost::delete_node(NodeId id, bool subtree, EditOrigin origin) {
  if (id == scene::kNoNode) return no_node_zero();
  std::vector<NodeId> removed;
  NodeId parent = scene::kNoNode;
  journal::Writer w;
  if (journaling()) {
    w.u32(id);
    w.u8(subtree ? 1 : 0);
  }
  return edit(
      id, "Delete", Kind::kNodeDeleted, origin, Op::kDelete, w.take(),
      [&](SceneGraph& s) {
        // Id 0 (kNoNode) passes edit()'s check: delete_node's NOT_FOUND, not an abort here.
        if (!s.find(id)) return s.delete_node(id, subtree);
        parent = s.node(id).parent;
        std::set<scene::AssetId> named;  // assets the deleted nodes name
        for (std::vector<NodeId> stack{id}; !stack.empty();) {
          const NodeId n = stack.back();
          stack.pop_back();
          removed.push_back(n);
          if (const scene::AssetId a = SceneHost::asset_reference(s.node(n)); a != scene::kNoAsset) named.insert(a);
          for (NodeId c : s.node(n).children) stack.push_back(c);
        }
        if (Status st = s.delete_node(id, subtree); !st.ok()) return st;
        // A grid whose last user goes leaves the scene with it (undo brings both back).
        return SceneHost::purge_unused_assets(s, std::move(named));
      },
      [&](SceneEvent& e) {
        e.removed = std::move(removed);
        if (const scene::Node* p = scene_.find(parent)) e.nodes.push_back(*p);
      });
}

Result<uint64_t> SceneHost::set_params(NodeId id, const scene::ParamList& params,
                                       EditOrigin origin) {
  if (id == scene::kNoNode) return no_node_zero();
  journal::Writer w;
  if (journaling()) {
    w.u32(id);
    w.params(params);
  }
  return edit(
      id, "Edit", Kind::kParamsChanged, origin, Op::kSetParams, w.take(),
      [&](SceneGraph& s) {
        const scene::AssetId was = SceneHost::asset_reference(s.node(id));
        if (Status st = s.set_params(id, params); !st.ok()) return st;
        if (was == scene::kNoAsset || SceneHost::asset_reference(s.node(id)) == was) return Status{};
        return SceneHost::purge_unused_assets(s, {was});  // the node names another asset now
      },
      [&](SceneEvent& e) { e.nodes = {scene_.node(id)}; });
}

Result<uint64_t> SceneHost::rename(NodeId id, const std::string& name, EditOrigin origin) {
  if (id == scene::kNoNode) return no_node_zero();
  journal::Writer w;
  if (journaling()) {
    w.u32(id);
    w.bytes(name);
  }
  return edit(
      id, "Rename", Kind::kNodeRenamed, origin, Op::kRename, w.take(),
      [&](SceneGraph& s) { return s.rename(id, name); },
      [&](SceneEvent& e) { e.nodes = {scene_.node(id)}; });
}

Result<uint64_t> SceneHost::move_node(NodeId id, NodeId new_parent, int index, EditOrigin origin) {
  if (id == scene::kNoNode) return no_node_zero();
  NodeId old_parent = scene::kNoNode;
  journal::Writer w;
  if (journaling()) {
    w.u32(id);
    w.u32(new_parent);
    w.i32(index);
  }
  return edit(
      id, "Move", Kind::kNodeMoved, origin, Op::kMove, w.take(),
      [&](SceneGraph& s) {
        // find, not node(): an unknown id is move_node's NOT_FOUND, not an abort here.
        if (const scene::Node* n = s.find(id)) old_parent = n->parent;
        return s.move_node(id, new_parent, index);
      },
      [&](SceneEvent& e) {
        e.nodes = {scene_.node(id), scene_.node(old_parent)};
        if (new_parent != old_parent) e.nodes.push_back(scene_.node(scene_.node(id).parent));
      });
}

Result<uint64_t> SceneHost::set_render_settings(const scene::ParamList& settings,
                                                EditOrigin origin) {
  journal::Writer w;
  if (journaling()) w.params(settings);
  return edit(
      scene::kNoNode, "Ray marching settings", Kind::kRenderSettingsChanged, origin,
      Op::kRenderSettings, w.take(),
      [&](SceneGraph& s) { return s.set_render_settings(settings); },
      [&](SceneEvent& e) { e.scene = snapshot_locked(); });
}

Result<UndoResult> SceneHost::undo(EditOrigin origin) { return travel(true, origin); }

Result<UndoResult> SceneHost::redo(EditOrigin origin) { return travel(false, origin); }

Result<UndoResult> SceneHost::travel(bool back, EditOrigin origin) {
  UndoResult out;
  uint64_t ticket = 0;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    out.label = back ? history_.undo_label() : history_.redo_label();
    std::deque<bool>& from = back ? undo_replayable_ : redo_replayable_;
    std::deque<bool>& to = back ? redo_replayable_ : undo_replayable_;
    const bool replayable = !from.empty() && from.back();
    if (Status st = back ? history_.undo(scene_) : history_.redo(scene_); !st.ok()) return st;
    group_owner_ = 0;
    group_step_pending_ = false;
    if (!from.empty()) {
      from.pop_back();
      to.push_back(replayable);
    }
    if (journaling()) {
      if (replayable) {
        ticket = journal_locked(back ? Op::kUndo : Op::kRedo, {});
      } else {
        // Replay would not hold this step: journal the scene it led to.
        journal::Writer w;
        w.bytes(scene::save_scene_json(scene_));
        w.u64(scene_.topology_revision());
        ticket = journal_locked(Op::kState, w.str());
      }
    }
    out.revision = scene_.revision();
    SceneEvent e;
    e.kind = Kind::kSceneReplaced;
    e.revision = out.revision;
    e.scene = snapshot_locked();
    e.label = (back ? "Undo " : "Redo ") + out.label;
    e.origin_viewer = origin.viewer;
    push_event_locked(std::move(e));
  }
  commit(ticket);
  notify();
  return out;
}

uint64_t SceneHost::begin_group(const std::string& label, EditOrigin origin) {
  uint64_t revision = 0, ticket = 0;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    history_.begin_group(label.empty() ? std::string("Drag") : label);
    group_owner_ = origin.viewer;
    revision = scene_.revision();
    journal::Writer w;
    if (journaling()) w.bytes(label);
    ticket = journal_locked(Op::kBeginGroup, w.str());
  }
  commit(ticket);
  return revision;
}

uint64_t SceneHost::end_group(EditOrigin origin) {
  (void)origin;
  uint64_t revision = 0, ticket = 0;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    history_.end_group();
    group_owner_ = 0;
    revision = scene_.revision();
    ticket = journal_locked(Op::kEndGroup, {});
  }
  commit(ticket);
  return revision;
}

void SceneHost::viewer_closed(uint32_t viewer) {
  uint64_t ticket = 0;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (viewer != 0 && group_owner_ == viewer && history_.group_open()) {
      history_.end_group();
      group_owner_ = 0;
      ticket = journal_locked(Op::kEndGroup, {});
    }
  }
  commit(ticket);
}

std::string SceneHost::save(uint64_t* revision) const {
  std::shared_ptr<const SceneGraph> snap = snapshot();
  if (revision) *revision = snap->revision();
  return scene::save_scene_json(*snap);  // serialized outside the lock
}

std::shared_ptr<const SceneGraph> SceneHost::snapshot() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return snapshot_locked();
}

FlatSnapshot SceneHost::flat_snapshot() const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!flat_ || flat_revision_ != scene_.revision()) {
    if (flat_ && flat_->topology_revision == scene_.topology_revision()) {
      // Same shader: repack the numbers only (§5.4.2).
      auto flat = std::make_shared<scene::FlatScene>(*flat_);
      scene::pack_parameters(scene_, *flat);
      flat_ = std::move(flat);
    } else {
      flat_ = std::make_shared<const scene::FlatScene>(scene::flatten_scene(scene_));
    }
    flat_revision_ = scene_.revision();
  }
  FlatSnapshot out;
  out.revision = scene_.revision();
  out.topology_revision = scene_.topology_revision();
  out.flat = flat_;
  out.scene = snapshot_locked();
  out.settings = scene_.render_settings();
  return out;
}

uint64_t SceneHost::revision() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return scene_.revision();
}

std::string SceneHost::undo_label() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return history_.undo_label();
}

std::string SceneHost::redo_label() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return history_.redo_label();
}

size_t SceneHost::history_bytes() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return history_.bytes();
}

size_t SceneHost::event_log_bytes() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return events_bytes_;
}

bool SceneHost::events_after(uint64_t after, size_t max, std::vector<SceneEvent>* out) const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (after + 1 >= next_sequence_) return true;  // nothing new
  if (events_.empty() || events_.front().event.sequence > after + 1) return false;
  for (size_t i = size_t(after + 1 - events_.front().event.sequence); i < events_.size() && max;
       ++i, --max) {
    out->push_back(events_[i].event);
  }
  return true;
}

SceneEvent SceneHost::snapshot_event() const {
  std::lock_guard<std::mutex> lock(mutex_);
  SceneEvent e;
  e.kind = Kind::kSnapshot;
  e.sequence = next_sequence_ - 1;
  e.revision = scene_.revision();
  e.scene = snapshot_locked();
  return e;
}

void SceneHost::report_compile_failure(uint64_t revision, const std::string& log) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    SceneEvent e;
    e.kind = Kind::kCompileFailed;
    e.revision = revision;
    e.message = log;
    push_event_locked(std::move(e));
  }
  notify();
}

void SceneHost::report_shader_changed(uint64_t revision, const std::string& message) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    SceneEvent e;
    e.kind = Kind::kShaderChanged;
    e.revision = revision;
    e.message = message;
    push_event_locked(std::move(e));
  }
  notify();
}

void SceneHost::set_max_param_slots(uint32_t slots) {
  std::lock_guard<std::mutex> lock(mutex_);
  limits_.max_param_slots = slots;
}

}  // namespace dfm::rpc
