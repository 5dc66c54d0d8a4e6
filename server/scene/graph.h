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
#pragma once

#include <algorithm>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <string_view>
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
  // revision grows. Its data lives on in undo snapshots that still hold it.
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
  Status check_structure(const std::map<NodeId, Node>& nodes) const;
  // A distance_grid node names grid 0 or an existing grid asset of this graph.
  Status check_asset_reference(const Node& node) const;
  Status check_assets() const;
  std::string describe(NodeId id) const;
  void commit(std::map<NodeId, Node> nodes, bool topology);

  std::map<NodeId, Node> nodes_;
  std::map<std::string, uint32_t> counters_;  // per-kind name counters, by kind name
  std::vector<float> render_values_;
  std::map<AssetId, Asset> assets_;
  NodeId next_id_ = kFirstUserId;
  AssetId next_asset_id_ = 1;
  uint64_t revision_ = 0;
  uint64_t topology_revision_ = 0;
};

// Validates one parameter value for `spec` and normalizes it (quaternions to unit
// length). Errors name the parameter: "radius must be in [0.0001, 10000], got -1".
Status validate_param(const ParamSpec& spec, std::vector<float>& value);
// Rules across parameters of one node (plane normal not zero).
Status validate_node_values(const KindSpec& kind, const std::vector<float>& values);

std::string describe_node(const Node& node);  // "sphere 'Sphere 1' (id 7)"

}  // namespace dfm::scene
