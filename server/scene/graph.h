// The scene graph of §5.4: a tree whose root has exactly two children, "Distance Field"
// (primitives, transforms, operators) and "Lighting" (lights). Every edit is validated
// against the node catalogue and the scene rules; a rejected edit returns an Error that
// names the rule and leaves the graph exactly as it was.
//
// Beside the tree the graph holds the scene's assets (assets.h): immutable shared data such
// as sampled distance grids, which distance_grid nodes name by id through their `grid`
// parameter, and images, which material nodes name through `image`. A node may only name
// an existing asset of the right kind (or 0), and an asset cannot be removed while a node
// names it; an image goes when the last material naming it is deleted.
//
// Materials (§5.9) are nodes under "Lighting" beside the lights. A primitive names one by
// id in `material` (0: its own colour) and may name an image material in `displacement`;
// Lighting names one in `environment`. Every such reference must name a material node (an
// image material for displacement and environment), so a material in use cannot be
// deleted: the error names its user.
//
// Edits cost what they change, not the size of the scene: each one changes the nodes it
// touches in place and checks the rules those nodes take part in (a rule broken half way
// puts them back); the cost of an edit under a parent of k children includes O(k) copies
// and scans of that child list, never the rest of the scene. Three rare edits search the
// scene for users (O(n)): deleting a material, taking a material's image away, and
// remove_asset. Only a loaded file (from_parts, check_invariants) is checked as a whole,
// in O(n log n). A graph can record what its edits change (record_changes): the undo
// history (history.h) keeps those records, not copies of the scene.
#pragma once

#include <algorithm>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "scene/assets.h"
#include "scene/catalogue.h"
#include "scene/status.h"

namespace dfm::scene {

using NodeId = uint32_t;  // stable for a node's lifetime and across save/load; 0 = none

constexpr NodeId kNoNode = 0;
constexpr NodeId kRootId = 1;
constexpr NodeId kDistanceFieldId = 2;
constexpr NodeId kLightingId = 3;
constexpr NodeId kFirstUserId = 4;

constexpr size_t kMaxNameLength = 128;  // bytes
constexpr size_t kMaxTreeDepth = 128;   // levels below the root; deeper edits are rejected

struct Node {
  NodeId id = kNoNode;
  NodeKind kind = NodeKind::kRoot;
  std::string name;
  NodeId parent = kNoNode;
  std::vector<NodeId> children;  // order matters (difference: first minus the rest)
  std::vector<float> values;     // every parameter of the kind, flattened (catalogue.h)
};

bool operator==(const Node& a, const Node& b);  // every field
inline bool operator!=(const Node& a, const Node& b) { return !(a == b); }
// Heap bytes a node held in a map takes (an estimate: the map's node, the name when it is
// not stored inline, children and values).
size_t node_bytes(const Node& node);

// What a run of edits changed, as the state before it (SceneHistory's undo steps; the
// rollback of a compound edit). For every node and asset touched, what it was (nullopt: it
// did not exist); the name counters and render settings only when they changed; the id
// and revision counters as they were. Proportional to the change, never to the scene: an
// asset's data is shared (shared_ptr), never copied.
struct SceneDelta {
  std::map<NodeId, std::optional<Node>> nodes;
  std::map<AssetId, std::optional<Asset>> assets;
  std::optional<std::map<std::string, uint32_t>> counters;
  std::optional<std::vector<float>> render_values;
  NodeId next_id = kFirstUserId;
  AssetId next_asset_id = 1;
  uint64_t revision = 0;
  uint64_t topology_revision = 0;

  bool empty() const {
    return nodes.empty() && assets.empty() && !counters && !render_values;
  }
  // Heap bytes held (an estimate), asset data included: a delta may be all that keeps an
  // asset alive (a deleted image, an undone import).
  size_t bytes() const;
  // Adds what `later` (the record of edits made after this one's) holds for things this
  // delta has not touched: the first image of each thing wins, so the result is the state
  // before both. `later`'s counters of ids and revisions are dropped.
  void merge_later(SceneDelta later);
};

// One parameter in an edit: its catalogue name and its components.
struct ParamValue {
  std::string name;
  std::vector<float> value;
};
using ParamList = std::vector<ParamValue>;

struct AddNodeRequest {
  NodeKind kind = NodeKind::kSphere;
  // kNoNode: where the first adopted node is; without `adopt`, "Distance Field" (or
  // "Lighting" for a light).
  NodeId parent = kNoNode;
  int index = -1;           // position among the parent's children; -1 = last
  std::string name;         // empty: "<Display> <n>" from the kind's counter
  ParamList params;         // overrides of the defaults
  // Existing nodes that become the new node's children, in this order (wrapping
  // objects in a transform or an operator). The new node takes the place of the first
  // of them when `parent` is its parent and `index` is -1.
  std::vector<NodeId> adopt;
};

class SceneGraph {
 public:
  SceneGraph();  // root, "Distance Field" and "Lighting", nothing else
  // Copies hold the same nodes and share the assets' data; they never record (below).
  SceneGraph(const SceneGraph& other) = default;
  SceneGraph(SceneGraph&& other) noexcept = default;
  // Assigning to a graph that records is recorded as a replacement of everything that
  // differs (as replace_with is), so an undo step stays exact however an edit is written.
  SceneGraph& operator=(const SceneGraph& other);
  SceneGraph& operator=(SceneGraph&& other);

  // -- edits: each returns an error naming the broken rule and then changes nothing --
  Result<NodeId> add_node(const AddNodeRequest& request);
  // Deletes a leaf; a node with children only when `subtree` is set (then all of them).
  Status delete_node(NodeId id, bool subtree);
  // Sets some parameters; all of them or none are applied.
  Status set_params(NodeId id, const ParamList& params);
  Status rename(NodeId id, std::string_view name);
  // Re-parents and/or reorders: `index` is the position in the new parent's children
  // after the move, -1 = last.
  Status move_node(NodeId id, NodeId new_parent, int index);
  // Sets some ray-marching settings (render_setting_specs()); all or none.
  Status set_render_settings(const ParamList& settings);
  // Adds an asset (its `id` is ignored) and returns the id it gets: the next unused one,
  // never one handed out before in this scene's life. Validated by validate_asset and the
  // scene-wide kMaxAssetBytes; an empty name becomes "Grid <id>". The revision grows; the
  // topology revision does not (no node uses the asset yet).
  Result<AssetId> add_asset(Asset asset);
  // Removes an asset no node names (FAILED_PRECONDITION naming the node otherwise). The
  // revision grows. Its data lives on in the undo step that records the removal.
  Status remove_asset(AssetId id);
  // Replaces the whole scene by `other` (a loaded file, an undo step); the revision keeps
  // growing, and so does the topology revision unless `other` has the same tree shape and
  // kinds (same_topology), so that undoing a parameter edit never recompiles. The asset id
  // counter keeps the larger of the two, so asset ids stay unique over undo and loads.
  void replace_with(SceneGraph other);
  // Never hands out ids below `next` again (undo keeps ids unique over the scene's life).
  void reserve_ids_below(NodeId next) { next_id_ = std::max(next_id_, next); }
  // True when both graphs have the same ids, kinds, parents and child order, and every
  // distance_grid node names the same asset holding the very same grid (pointer identity)
  // in both: which grids a program samples, and where in the GPU atlas, is topology
  // (flatten.h), while assets no node names are not.
  bool same_topology(const SceneGraph& other) const;

  // -- change tracking (history.h) --
  // While `delta` is set, every change an edit makes is first noted in *delta (the first
  // image of each node and asset wins, so a run of edits accumulates); recording starts
  // by copying the id and revision counters into it. A rejected edit notes nothing. A
  // replacement (replace_with, assignment) notes only the nodes and assets that differ.
  // nullptr stops; copies of the graph never record.
  void record_changes(SceneDelta* delta);
  bool recording() const { return recorder_.delta != nullptr; }
  // Puts back every node, asset, name counter and setting `before` holds and returns what
  // it replaced (the same things as they are now: the way forward again). Counts as one
  // edit: the revision grows by one, and the topology revision when the tree's shape
  // (same_topology's sense) differs; next_id and next_asset_id never go back, so ids stay
  // unique over undo. Not recorded. `before` must be the record of the edits that led to
  // this very state (SceneHistory's contract); it is not validated again.
  SceneDelta revert(SceneDelta before);
  // Restores the state of `before` exactly, counters and revisions included: a compound
  // edit that failed part way (SceneHistory::apply) leaves no trace.
  void rollback(SceneDelta before);
  // Heap bytes of the nodes and asset records (an estimate; the assets' shared data is
  // not counted): what a copy of the graph costs. O(n).
  size_t structure_bytes() const;

  // -- queries --
  const Node* find(NodeId id) const;
  const Node& node(NodeId id) const;  // asserts that the node exists
  const std::map<NodeId, Node>& nodes() const { return nodes_; }
  // Grows by one with every accepted edit.
  uint64_t revision() const { return revision_; }
  // Grows with every edit that changes the tree's shape or kinds (add, delete, move,
  // replace), and with a set_params that changes which grid a distance_grid node names:
  // the shader and the grid atlas depend on this only, never on parameter values.
  uint64_t topology_revision() const { return topology_revision_; }
  NodeId next_id() const { return next_id_; }
  const std::map<std::string, uint32_t>& name_counters() const { return counters_; }
  // The value of one parameter of a node (catalogue order), or empty.
  std::vector<float> param(NodeId id, std::string_view name) const;
  const std::vector<float>& render_values() const { return render_values_; }
  RenderSettings render_settings() const { return unpack_render_settings(render_values_); }
  // True when `ancestor` is `id` or lies on its path to the root.
  bool is_ancestor(NodeId ancestor, NodeId id) const;
  // Assets, by id.
  const std::map<AssetId, Asset>& assets() const { return assets_; }
  const Asset* find_asset(AssetId id) const;
  AssetId next_asset_id() const { return next_asset_id_; }
  // Bytes of sample data held by all assets (what kMaxAssetBytes limits).
  size_t asset_bytes() const;
  // The grid a distance_grid node shows: null for grid 0 (or any other node).
  std::shared_ptr<const sdf::DistanceGrid> node_grid(NodeId id) const;
  // The texture of a material node's image: null for image 0 (or any other node).
  std::shared_ptr<const sdf::TextureImage> material_image(NodeId id) const;
  size_t image_count() const;  // image assets (at most kMaxImages)

  // Checks every invariant of the scene (structure, children rules, values). Always
  // ok() for a graph built through the edits above; for tests and for loaded files.
  Status check_invariants() const;

  // -- restoring saved scenes (serialization.cpp); validated by check_invariants --
  // `next_asset_id` below 1 + the largest asset id is raised to it.
  static Result<SceneGraph> from_parts(std::map<NodeId, Node> nodes, NodeId next_id,
                                       std::map<std::string, uint32_t> counters,
                                       std::vector<float> render_values,
                                       std::map<AssetId, Asset> assets = {},
                                       AssetId next_asset_id = 1);

 private:
  class Change;  // one edit's record of what it touched (graph.cpp)
  // Where record_changes sends its notes; copying a graph never copies it, assigning
  // never overwrites it.
  struct Recorder {
    SceneDelta* delta = nullptr;
    Recorder() = default;
    Recorder(const Recorder&) noexcept {}
    Recorder& operator=(const Recorder&) noexcept { return *this; }
  };
  // Times a node is listed by its own parent, for every node (check_structure).
  using ListedCounts = std::unordered_map<NodeId, uint32_t>;

  // The whole graph; O(n log n). Used for loaded files and check_invariants.
  Status check_structure() const;
  // The rules of one node, in the order check_structure applies them: its own fields,
  // values and references; how many children it has; each child (exists, listed once,
  // points back, may sit here); listed exactly once by its parent. `listed` null: counted
  // in the parent's list (an edit's few nodes).
  Status check_own(const Node& n) const;
  Status check_child_count(const Node& n) const;
  Status check_children(const Node& n, const ListedCounts* listed) const;
  Status check_listed(const Node& n, const ListedCounts* listed) const;
  Status check_material_references(const Node& n) const;
  // A distance_grid node names grid 0 or an existing grid asset of this graph.
  Status check_asset_reference(const Node& node) const;
  Status check_assets() const;
  // Levels between the root and `id` (the root: 0), and below `id` (a leaf: 0).
  size_t depth_of(NodeId id) const;
  size_t height_below(NodeId id) const;
  std::string describe(NodeId id) const;
  // Notes in the recorder what replacing this graph's content by `next`'s changes.
  void note_replacement(const SceneGraph& next);
  // Puts the images of `before` in place and returns those they replace.
  SceneDelta swap_in(SceneDelta before);

  std::map<NodeId, Node> nodes_;
  std::map<std::string, uint32_t> counters_;  // per-kind name counters, by kind name
  std::vector<float> render_values_;
  std::map<AssetId, Asset> assets_;
  NodeId next_id_ = kFirstUserId;
  AssetId next_asset_id_ = 1;
  uint64_t revision_ = 0;
  uint64_t topology_revision_ = 0;
  // Not data: the assignment operators copy every member above and keep this one.
  Recorder recorder_;
};

// Validates one parameter value for `spec` and normalizes it (quaternions to unit
// length). Errors name the parameter: "radius must be in [0.0001, 10000], got -1".
Status validate_param(const ParamSpec& spec, std::vector<float>& value);
// Rules across parameters of one node (plane normal not zero).
Status validate_node_values(const KindSpec& kind, const std::vector<float>& values);

std::string describe_node(const Node& node);  // "sphere 'Sphere 1' (id 7)"

}  // namespace dfm::scene
