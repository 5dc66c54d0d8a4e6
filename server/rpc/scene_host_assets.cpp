// SceneHost, whole scenes and assets: loading a file, clearing, the replacement both go
// through, and the purge of assets no node names any more (scene_host.h).
#include <functional>
#include <set>
#include <utility>
#include <vector>

#include "rpc/scene_host.h"
#include "scene/serialization.h"

namespace dfm::rpc {

using scene::Result;
using scene::SceneGraph;
using scene::Status;
using Kind = SceneEvent::Kind;
using journal::Op;

// The asset a node names: a distance_grid's `grid` (its first value), a material's `image`.
scene::AssetId SceneHost::asset_reference(const scene::Node& n) {
  if (n.kind == scene::NodeKind::kDistanceGrid && !n.values.empty()) return scene::AssetId(n.values[0]);
  if (n.kind == scene::NodeKind::kMaterial) {
    const scene::KindSpec& k = scene::kind_spec(n.kind);
    const int i = scene::find_param(k, "image");
    if (i >= 0 && n.values.size() > scene::value_offset(k, i))
      return scene::AssetId(n.values[scene::value_offset(k, i)]);
  }
  return scene::kNoAsset;
}

// Inside an edit (so the history records what goes and undo brings it back): removes the
// assets among `candidates` that no node of `s` names any more. One pass over the nodes,
// and only when there is a candidate, so edits that touch no asset user pay nothing.
Status SceneHost::purge_unused_assets(SceneGraph& s, std::set<scene::AssetId> candidates) {
  for (auto it = candidates.begin(); it != candidates.end();)
    it = s.find_asset(*it) ? std::next(it) : candidates.erase(it);
  if (candidates.empty()) return {};
  for (const auto& [id, n] : s.nodes()) {
    candidates.erase(asset_reference(n));
    if (candidates.empty()) return {};
  }
  for (scene::AssetId id : candidates)
    if (Status st = s.remove_asset(id); !st.ok()) return st;
  return {};
}

namespace {

std::set<scene::AssetId> all_assets(const SceneGraph& s) {
  std::set<scene::AssetId> out;
  for (const auto& [id, a] : s.assets()) out.insert(id);
  return out;
}

}  // namespace

Result<uint64_t> SceneHost::load(const std::string& content, EditOrigin origin) {
  if (limits_.max_file_bytes && content.size() > limits_.max_file_bytes) {
    return Status::invalid("scene file of " + std::to_string(content.size()) +
                           " bytes is over the limit of " +
                           std::to_string(limits_.max_file_bytes));
  }
  // Parsing and validation happen outside the lock: a large file never stalls edits.
  Result<SceneGraph> parsed = scene::parse_scene_json(content);
  if (!parsed.ok()) return parsed.status();
  return replace(
      "Load scene", origin,
      [&](const SceneGraph&) -> Result<SceneGraph> { return std::move(parsed.value()); }, &content);
}

namespace {

// The scene without its objects (and, with `lights`, without its lights and materials):
// Lighting's environment goes first, so the material it shows can go with the rest.
Result<SceneGraph> cleared_scene(const SceneGraph& scene, bool lights) {
  SceneGraph g = scene;  // nodes copied, asset data shared
  std::vector<NodeId> parents{scene::kDistanceFieldId};
  if (lights) {
    parents.push_back(scene::kLightingId);
    const scene::KindSpec& k = scene::kind_spec(g.node(scene::kLightingId).kind);
    if (scene::find_param(k, "environment") >= 0 && !g.set_params(scene::kLightingId, {{"environment", {0.0f}}}).ok()) {
      Status st = g.set_params(scene::kLightingId, {{"environment", {0.0f}}, {"background_mode", {0.0f}}});
      if (!st.ok()) return st;
    }
  }
  for (NodeId parent : parents) {
    // A node another one names (a material in use) goes in a later pass, after its user.
    for (bool progress = true; progress && !g.node(parent).children.empty();) {
      progress = false;
      const std::vector<NodeId> children = g.node(parent).children;
      Status last;
      for (NodeId c : children) {
        Status st = g.delete_node(c, true);
        progress = progress || st.ok();
        if (!st.ok()) last = st;
      }
      if (!progress) return last;
    }
  }
  if (Status st = SceneHost::purge_unused_assets(g, all_assets(g)); !st.ok()) return st;
  return g;
}

}  // namespace

Result<uint64_t> SceneHost::clear(bool lights, EditOrigin origin) {
  // Under the lock (replace's `make`), so an edit arriving meanwhile is either cleared
  // too or comes after: never lost to a stale copy.
  return replace(
      "Clear scene", origin,
      [lights](const SceneGraph& current) { return cleared_scene(current, lights); }, nullptr);
}

Result<uint64_t> SceneHost::replace(
    const std::string& label, EditOrigin origin,
    const std::function<Result<SceneGraph>(const SceneGraph&)>& make, const std::string* content) {
  uint64_t revision = 0;
  uint64_t ticket = 0;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    Result<SceneGraph> made = make(scene_);
    if (!made.ok()) return made.status();
    SceneGraph& graph = made.value();
    if (Status st = check_limits_locked(graph); !st.ok()) return st;
    // Counted from this scene's revision, so the step is one revision whatever `graph`
    // went through (and the replay of its record, a load, gives the same number).
    set_revisions(graph, scene_.revision(), scene_.topology_revision());
    Status st = history_.apply(scene_, label, [&](SceneGraph& s) -> Status {
      s.replace_with(std::move(graph));
      return {};
    });
    (void)st;
    revision = scene_.revision();
    SceneEvent e;
    e.kind = Kind::kSceneReplaced;
    e.revision = revision;
    e.scene = snapshot_locked();
    e.label = label;
    e.origin_viewer = origin.viewer;
    push_event_locked(std::move(e));
    if (journaling()) {
      // Replayed as a load of the same scene (a clear comes back labelled "Load scene").
      journal::Writer w;
      w.bytes(content ? *content : scene::save_scene_json(scene_));
      ticket = journal_locked(Op::kLoad, w.str());
    } else {
      journal_locked(Op::kLoad, {});
    }
  }
  commit(ticket);
  notify();
  return revision;
}

}  // namespace dfm::rpc
