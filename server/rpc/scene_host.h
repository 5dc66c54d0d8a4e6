// The one authoritative scene of a server, shared by every client: the scene graph, its
// undo history (scene/history.h) and the log of scene events that keeps every client's
// tree live. Thread-safe: every method takes the host's mutex for the duration of one
// edit or copy and never calls out while holding it; listeners are told about changes
// after the mutex is released. No gRPC here: the service (modeler_service.cpp) converts.
#pragma once

#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <vector>

#include "scene/flatten.h"
#include "scene/graph.h"
#include "scene/history.h"
#include "rpc/journal.h"

namespace dfm::rpc {

using scene::NodeId;

// Who made an edit: the viewer it comes from (0 = none) and whether it is part of an
// interactive drag (that viewer then receives reduced frames until input stops).
struct EditOrigin {
  uint32_t viewer = 0;
  bool interactive = false;
};

struct SceneEvent {
  enum class Kind {
    kSnapshot,
    kNodeAdded,
    kNodeDeleted,
    kParamsChanged,
    kNodeRenamed,
    kNodeMoved,
    kRenderSettingsChanged,
    kSceneReplaced,
    kCompileFailed,
    kShaderChanged,
  };
  Kind kind = Kind::kSnapshot;
  uint64_t sequence = 0;   // position in the event log, from 1
  uint64_t revision = 0;   // scene revision the event produced (or refers to)
  std::vector<scene::Node> nodes;  // copies as they were right after the edit
  std::vector<NodeId> removed;
  std::shared_ptr<const scene::SceneGraph> scene;  // snapshot / replaced / settings
  std::string label;
  uint32_t origin_viewer = 0;
  std::string message;
};

// Told, after the fact and without any host lock held, that something changed.
class SceneListener {
 public:
  virtual ~SceneListener() = default;
  virtual void scene_changed() = 0;
};

struct SceneLimits {
  // Memory is the real limit (GetServerInfo reports it); this one keeps a runaway script
  // from taking all of it. 100,000 nodes take about XX MB (README, bench/scale_bench).
  size_t max_nodes = 1u << 20;
  uint32_t max_param_slots = 0;  // 0: unlimited (set from the GL context's buffer-texture size)
  // Scene files (load): 0, the default, leaves memory as the only limit (the service
  // refuses a streamed file the server has no memory for, modeler_service_scene.cpp).
  size_t max_file_bytes = 0;
  // The event log keeps at most this many events and about this many bytes (an event
  // that carries the whole scene counts the scene's structure), oldest dropped first; a
  // subscriber that falls behind it starts over from a snapshot.
  size_t event_log_length = 1024;
  size_t event_log_bytes = size_t(16) << 20;
  // The undo history (history.h): steps and bytes.
  size_t history_steps = scene::SceneHistory::kDefaultMaxSteps;
  size_t history_bytes = scene::SceneHistory::kDefaultMaxBytes;
};

// The scene as the renderer needs it, for one revision.
struct FlatSnapshot {
  uint64_t revision = 0;
  uint64_t topology_revision = 0;
  std::shared_ptr<const scene::FlatScene> flat;
  std::shared_ptr<const scene::SceneGraph> scene;  // the graph of the same revision
  scene::RenderSettings settings{};
};

struct AddResult {
  NodeId id = scene::kNoNode;
  uint64_t revision = 0;
  scene::Node node;
};

struct UndoResult {
  uint64_t revision = 0;
  std::string label;
};

class SceneHost {
 public:
  explicit SceneHost(scene::SceneGraph initial, SceneLimits limits = {});

  // -- edits: each returns the new revision, or an error and changes nothing --
  scene::Result<AddResult> add_node(const scene::AddNodeRequest& request, EditOrigin origin);
  // Adds a grid asset and a distance_grid node naming it (`request` gives the parent and
  // name; its kind and grid parameter are set here), as one undo step.
  scene::Result<AddResult> add_grid(scene::Asset asset, scene::AddNodeRequest request,
                                    EditOrigin origin);
  // Adds an image asset and a material node naming it (type image unless `request` sets
  // one; named after the asset unless named), as one undoable step.
  scene::Result<AddResult> add_image(scene::Asset asset, scene::AddNodeRequest request,
                                     EditOrigin origin);
  scene::Result<uint64_t> delete_node(NodeId id, bool subtree, EditOrigin origin);
  scene::Result<uint64_t> set_params(NodeId id, const scene::ParamList& params, EditOrigin origin);
  scene::Result<uint64_t> rename(NodeId id, const std::string& name, EditOrigin origin);
  scene::Result<uint64_t> move_node(NodeId id, NodeId new_parent, int index, EditOrigin origin);
  scene::Result<uint64_t> set_render_settings(const scene::ParamList& settings, EditOrigin origin);
  scene::Result<UndoResult> undo(EditOrigin origin);
  scene::Result<UndoResult> redo(EditOrigin origin);
  // Groups (history.h): the group belongs to origin.viewer and ends when it closes.
  uint64_t begin_group(const std::string& label, EditOrigin origin);
  uint64_t end_group(EditOrigin origin);
  // Replaces the scene by a scene file's content (an undoable step). Assets the file
  // holds but no node names are not loaded (scene/serialization.h).
  scene::Result<uint64_t> load(const std::string& content, EditOrigin origin);
  // Deletes every object under Distance Field and, with `lights`, everything under
  // Lighting (its environment reset to none first), as one undoable step "Clear scene";
  // the assets nothing names then leave the scene (their undo step keeps them).
  scene::Result<uint64_t> clear(bool lights, EditOrigin origin);

  // -- queries --
  std::string save(uint64_t* revision) const;
  std::shared_ptr<const scene::SceneGraph> snapshot() const;
  FlatSnapshot flat_snapshot() const;
  uint64_t revision() const;
  std::string undo_label() const;
  std::string redo_label() const;
  // Memory the undo history and the event log hold (estimates; GetServerInfo).
  size_t history_bytes() const;
  size_t event_log_bytes() const;

  // -- events --
  // Appends events with sequence > `after` to *out (at most `max`). False when `after`
  // has already left the log: the caller must start over from a snapshot.
  bool events_after(uint64_t after, size_t max, std::vector<SceneEvent>* out) const;
  // A snapshot event whose sequence is the latest in the log.
  SceneEvent snapshot_event() const;
  // The render thread reports a shader that did not link (COMPILE_FAILED event).
  void report_compile_failure(uint64_t revision, const std::string& log);
  // A custom shader started or stopped serving (render engine): a SHADER_CHANGED event.
  void report_shader_changed(uint64_t revision, const std::string& message);

  // The viewer closed: its open group ends.
  void viewer_closed(uint32_t viewer);

  void set_max_param_slots(uint32_t slots);
  const SceneLimits& limits() const { return limits_; }

  // The asset a node names: a distance_grid's `grid`, a material's `image` (or none).
  static scene::AssetId asset_reference(const scene::Node& node);
  // Inside an edit (so the history records what goes and undo brings it back): removes
  // the assets among `candidates` that no node names any more. One pass over the nodes,
  // and only when there is a candidate (scene_host_assets.cpp).
  static scene::Status purge_unused_assets(scene::SceneGraph& scene,
                                           std::set<scene::AssetId> candidates);

  // Listeners are held weakly: one that is gone is dropped.
  void add_listener(std::weak_ptr<SceneListener> listener);

  // -- durability (journal.h) --
  // From now on every accepted edit is journaled in `journal` and acknowledged only once
  // it is on disk. Called once, after recovery's replay and before the server serves
  // (not thread-safe against edits). The steps the history holds now are those replay
  // rebuilt, so a later restart rebuilds them too.
  void attach_journal(journal::StateDir* journal);
  // A snapshot's cut, taken under the lock (the journal's compaction thread): false while
  // a group is open (its step would straddle the cut). The history's steps become ones
  // replay cannot rebuild.
  bool cut_snapshot(journal::Cut* out);
  // Replay of a kState record: the scene becomes `content` with these revisions, outside
  // the history, which starts afresh.
  scene::Status restore_state(const std::string& content, uint64_t revision,
                              uint64_t topology_revision);
  // `graph` with its revision counters set (a snapshot's scene, read back).
  static void set_revisions(scene::SceneGraph& graph, uint64_t revision,
                            uint64_t topology_revision);

 private:
  // The one path of delete, set_params, rename, move and render settings (scene_host.cpp).
  template <typename Change, typename Describe>
  scene::Result<uint64_t> edit(NodeId id, const char* verb, SceneEvent::Kind kind,
                               EditOrigin origin, journal::Op op, std::string fields,
                               Change&& change, Describe&& describe);
  scene::Result<AddResult> add_with_asset(scene::Asset asset, scene::AddNodeRequest request,
                                          const char* param, const std::string& label,
                                          EditOrigin origin, journal::Op op, std::string fields);
  // Under the lock, after an accepted edit: keeps the step tracking below in step with the
  // history and appends the record (kState for an undo / redo of a step replay cannot
  // rebuild). Returns the ticket to wait for (0: no journal).
  uint64_t journal_locked(journal::Op op, std::string_view fields);
  // Outside the lock: waits until the ticket's record is durable.
  void commit(uint64_t ticket);
  bool journaling() const { return journal_ != nullptr; }
  scene::Result<UndoResult> travel(bool back, EditOrigin origin);  // undo or redo
  // The one path of load and clear: under the lock, `make(current scene)` gives the scene
  // that replaces it as one step `label`. The journal records it as a load of `content`
  // (null: the new scene saved as a file).
  scene::Result<uint64_t> replace(
      const std::string& label, EditOrigin origin,
      const std::function<scene::Result<scene::SceneGraph>(const scene::SceneGraph&)>& make,
      const std::string* content);
  void push_event_locked(SceneEvent event);
  size_t event_bytes_locked(const SceneEvent& event) const;
  std::shared_ptr<const scene::SceneGraph> snapshot_locked() const;
  void notify();
  scene::Status check_limits_locked(const scene::SceneGraph& trial) const;

  mutable std::mutex mutex_;
  scene::SceneGraph scene_;
  scene::SceneHistory history_;
  uint32_t group_owner_ = 0;
  journal::StateDir* journal_ = nullptr;
  // For each undo and redo step (oldest first, as the history holds them): whether replay
  // from the newest snapshot rebuilds it. Kept the sizes of the history's stacks (trimming
  // drops the oldest, as the history does).
  std::deque<bool> undo_replayable_;
  std::deque<bool> redo_replayable_;
  // A group was begun and its first edit (which makes its step) has not come yet.
  bool group_step_pending_ = false;
  SceneLimits limits_;
  struct LoggedEvent {
    SceneEvent event;
    size_t bytes = 0;
  };
  std::deque<LoggedEvent> events_;
  size_t events_bytes_ = 0;
  uint64_t next_sequence_ = 1;
  mutable std::shared_ptr<const scene::SceneGraph> snapshot_;
  // structure_bytes() of snapshot_, once asked for (0: not yet).
  mutable size_t snapshot_bytes_ = 0;
  mutable std::shared_ptr<const scene::FlatScene> flat_;  // of flat_topology_
  mutable uint64_t flat_revision_ = ~uint64_t(0);

  std::mutex listeners_mutex_;
  std::vector<std::weak_ptr<SceneListener>> listeners_;
};

}  // namespace dfm::rpc
