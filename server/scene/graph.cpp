#include "scene/graph.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <set>

namespace dfm::scene {
namespace {

// Locale-independent shortest round-trip formatting for messages.
std::string fmt(float v) {
  char buf[32];
  auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

bool holds_children(NodeCategory c) {
  return c == NodeCategory::kRoot || c == NodeCategory::kDistanceField ||
         c == NodeCategory::kLighting || c == NodeCategory::kTransform ||
         c == NodeCategory::kOperator;
}

bool is_fixed(NodeId id) { return id == kRootId || id == kDistanceFieldId || id == kLightingId; }

// The asset a distance_grid node names (its `grid` parameter, an integer in a float, the
// first value of the kind); kNoAsset for every other node.
AssetId grid_reference(const Node& n) {
  if (n.kind != NodeKind::kDistanceGrid || n.values.empty()) return kNoAsset;
  return AssetId(n.values[0]);
}

// The image asset a material names (its `image`), kNoAsset for every other node.
AssetId image_reference(const Node& n) {
  if (n.kind != NodeKind::kMaterial || n.values.empty()) return kNoAsset;
  return AssetId(n.values[size_t(value_offset(kind_spec(n.kind), find_param(kind_spec(n.kind), "image")))]);
}

// A node's references to material nodes: {parameter, id}; (primitive `material` and
// `displacement`, Lighting's `environment`).
std::vector<std::pair<const char*, NodeId>> material_references(const Node& n) {
  std::vector<std::pair<const char*, NodeId>> out;
  const KindSpec& k = kind_spec(n.kind);
  const char* names[] = {"material", "displacement", "environment"};
  for (const char* name : names) {
    const int i = find_param(k, name);
    if (i < 0 || n.values.size() <= value_offset(k, i)) continue;
    const NodeId id = NodeId(n.values[value_offset(k, i)]);
    if (id != kNoNode) out.push_back({name, id});
  }
  return out;
}

// The placement rule: may a node of category `child` sit under one of `parent`?
// Returns the broken rule, or nullptr.
const char* placement_error(NodeCategory parent, NodeCategory child) {
  const bool child_is_field = child == NodeCategory::kPrimitive ||
                              child == NodeCategory::kTransform ||
                              child == NodeCategory::kOperator;
  switch (parent) {
    case NodeCategory::kPrimitive:
      return "primitives are leaves and cannot hold children";
    case NodeCategory::kLight:
      return "lights are leaves and cannot hold children";
    case NodeCategory::kMaterial:
      return "materials are leaves and cannot hold children";
    case NodeCategory::kRoot:
      return (child == NodeCategory::kDistanceField || child == NodeCategory::kLighting)
                 ? nullptr
                 : "the root holds only \"Distance Field\" and \"Lighting\"";
    case NodeCategory::kLighting:
      return child == NodeCategory::kLight || child == NodeCategory::kMaterial
                 ? nullptr
                 : "only lights and materials may be children of \"Lighting\"";
    case NodeCategory::kDistanceField:
    case NodeCategory::kTransform:
    case NodeCategory::kOperator:
      if (child == NodeCategory::kLight) return "lights may only be children of \"Lighting\"";
      if (child == NodeCategory::kMaterial) return "materials may only be children of \"Lighting\"";
      return child_is_field ? nullptr : "this node cannot be placed in the distance field";
  }
  return "unknown category";
}

}  // namespace

std::string describe_node(const Node& node) {
  const KindSpec* k = find_kind(node.kind);
  return std::string(k ? k->name : "?") + " '" + node.name + "' (id " + std::to_string(node.id) +
         ")";
}

Status validate_param(const ParamSpec& spec, std::vector<float>& value) {
  const int n = component_count(spec.type);
  if (int(value.size()) != n)
    return Status::invalid(std::string(spec.name) + " must have " + std::to_string(n) +
                           " component" + (n == 1 ? "" : "s") + " (" +
                           param_type_name(spec.type) + "), got " +
                           std::to_string(value.size()));
  for (float v : value) {
    if (std::isnan(v)) return Status::invalid(std::string(spec.name) + " is NaN");
    if (std::isinf(v)) return Status::invalid(std::string(spec.name) + " is infinite");
    if (v < spec.min || v > spec.max)
      return Status::invalid(std::string(spec.name) + " must be in [" + fmt(spec.min) + ", " +
                             fmt(spec.max) + "], got " + fmt(v));
  }
  if (spec.type == ParamType::kBool && value[0] != 0.0f && value[0] != 1.0f)
    return Status::invalid(std::string(spec.name) + " must be 0 or 1, got " + fmt(value[0]));
  if (spec.type == ParamType::kInt && value[0] != std::floor(value[0]))
    return Status::invalid(std::string(spec.name) + " must be an integer, got " + fmt(value[0]));
  if (spec.type == ParamType::kQuat) {
    const double len = std::sqrt(double(value[0]) * value[0] + double(value[1]) * value[1] +
                                 double(value[2]) * value[2] + double(value[3]) * value[3]);
    if (len < 1e-6) return Status::invalid(std::string(spec.name) + " must not be a zero quaternion");
    // A quaternion normalized once is unit to float precision (|len - 1| ~ 1e-7); dividing
    // it again would move components by an ulp, so stored values would drift with every
    // load or repeated edit. Normalization is idempotent this way.
    if (std::fabs(len - 1.0) > 1e-6)
      for (float& v : value) v = float(v / len);
  }
  return {};
}

Status validate_node_values(const KindSpec& kind, const std::vector<float>& values) {
  size_t expected = 0;
  for (const ParamSpec& p : kind.params) expected += size_t(component_count(p.type));
  if (values.size() != expected)
    return Status::invalid(std::string(kind.name) + " needs " + std::to_string(expected) +
                           " parameter values, got " + std::to_string(values.size()));
  std::vector<float> v;  // one buffer for every parameter: a loaded file checks 100,000s
  for (size_t i = 0, off = 0; i < kind.params.size(); ++i) {
    const int n = component_count(kind.params[i].type);
    v.assign(values.begin() + long(off), values.begin() + long(off) + n);
    Status s = validate_param(kind.params[i], v);
    if (!s.ok()) return s;
    // Stored quaternions are unit already; a stored value that normalization would
    // change noticeably was not written by the edits.
    for (int c = 0; c < n; ++c)
      if (std::fabs(v[size_t(c)] - values[off + size_t(c)]) > 1e-4f)
        return Status::invalid(std::string(kind.params[i].name) + " must be a unit quaternion");
    off += size_t(n);
  }
  if (kind.kind == NodeKind::kPlane) {
    const float x = values[0], y = values[1], z = values[2];
    if (x * x + y * y + z * z < 1e-12f) return Status::invalid("normal must not be zero");
  }
  if (kind.kind == NodeKind::kRoundedBox) {
    const float smallest = std::min(values[0], std::min(values[1], values[2]));
    if (values[3] > 0.5f * smallest)
      return Status::invalid("radius must be at most half the smallest extent (" + fmt(0.5f * smallest) +
                             "), got " + fmt(values[3]));
  }
  if (kind.kind == NodeKind::kRepeatFinite)
    for (int c = 0; c < 3; ++c)
      if (values[size_t(3 + c)] != std::floor(values[size_t(3 + c)]))
        return Status::invalid("count must hold integers, got " + fmt(values[size_t(3 + c)]));
  if (kind.kind == NodeKind::kShear && values[1] == values[2])
    return Status::invalid("by must differ from axis (both are " + fmt(values[1]) + ")");
  if (kind.kind == NodeKind::kMirror)
    for (int c = 0; c < 3; ++c)
      if (values[size_t(c)] != 0.0f && values[size_t(c)] != 1.0f)
        return Status::invalid("axes must hold 0 or 1, got " + fmt(values[size_t(c)]));
  return {};
}

SceneGraph::SceneGraph() {
  nodes_[kRootId] = Node{kRootId, NodeKind::kRoot, "Scene", kNoNode,
                         {kDistanceFieldId, kLightingId}, {}};
  nodes_[kDistanceFieldId] =
      Node{kDistanceFieldId, NodeKind::kDistanceField, "Distance Field", kRootId, {}, {}};
  nodes_[kLightingId] = Node{kLightingId, NodeKind::kLighting, "Lighting", kRootId, {},
                             default_values(kind_spec(NodeKind::kLighting))};
  for (const ParamSpec& p : render_setting_specs()) render_values_.push_back(p.value[0]);
}

// -- change tracking --------------------------------------------------------------------

bool operator==(const Node& a, const Node& b) {
  return a.id == b.id && a.kind == b.kind && a.name == b.name && a.parent == b.parent &&
         a.children == b.children && a.values == b.values;
}

namespace {

// What a std::map node and a heap block cost beyond their payload (libstdc++: three
// pointers and a colour for the tree, about 16 bytes of allocator overhead per block).
constexpr size_t kMapNodeOverhead = 48;
constexpr size_t kHeapBlockOverhead = 16;

size_t string_heap_bytes(const std::string& s) {
  return s.capacity() > 15 ? s.capacity() + 1 + kHeapBlockOverhead : 0;  // 15: inline (SSO)
}
template <typename T>
size_t vector_heap_bytes(const std::vector<T>& v) {
  return v.capacity() ? v.capacity() * sizeof(T) + kHeapBlockOverhead : 0;
}

size_t asset_record_bytes(const Asset& a) {
  return sizeof(Asset) + kMapNodeOverhead + string_heap_bytes(a.name) + string_heap_bytes(a.format);
}

bool same_asset(const Asset& a, const Asset& b) {
  return a.id == b.id && a.name == b.name && a.kind == b.kind && a.grid == b.grid &&
         a.encoded == b.encoded && a.format == b.format && a.width == b.width &&
         a.height == b.height && a.image == b.image;
}

}  // namespace

size_t node_bytes(const Node& n) {
  return sizeof(Node) + kMapNodeOverhead + string_heap_bytes(n.name) + vector_heap_bytes(n.children) +
         vector_heap_bytes(n.values);
}

size_t SceneDelta::bytes() const {
  size_t b = sizeof(SceneDelta);
  for (const auto& [id, n] : nodes) b += n ? node_bytes(*n) : sizeof(Node) + kMapNodeOverhead;
  for (const auto& [id, a] : assets)
    b += a ? asset_record_bytes(*a) + a->byte_size() : sizeof(Asset) + kMapNodeOverhead;
  if (counters)
    for (const auto& [name, count] : *counters) b += kMapNodeOverhead + 40 + string_heap_bytes(name);
  if (render_values) b += vector_heap_bytes(*render_values);
  return b;
}

void SceneDelta::merge_later(SceneDelta later) {
  for (auto& [id, n] : later.nodes) nodes.try_emplace(id, std::move(n));
  for (auto& [id, a] : later.assets) assets.try_emplace(id, std::move(a));
  if (!counters && later.counters) counters = std::move(later.counters);
  if (!render_values && later.render_values) render_values = std::move(later.render_values);
}

// One edit's record of what it touches. Images are taken before the first change of each
// thing, so that a rule found broken after the change (the checks look at the changed
// nodes in place) puts everything back, counters and revisions included: an edit that
// leaves through an error return without commit() is rolled back by the destructor. An
// accepted edit hands its record to the graph's recorder (record_changes).
class SceneGraph::Change {
 public:
  explicit Change(SceneGraph& g) : g_(g) {
    before_.next_id = g.next_id_;
    before_.next_asset_id = g.next_asset_id_;
    before_.revision = g.revision_;
    before_.topology_revision = g.topology_revision_;
  }
  Change(const Change&) = delete;
  Change& operator=(const Change&) = delete;
  ~Change() {
    if (!done_) g_.rollback(std::move(before_));
  }

  // The node, to be changed; it must exist.
  Node& node(NodeId id) {
    const auto it = g_.nodes_.find(id);
    if (it == g_.nodes_.end()) {
      std::fprintf(stderr, "dfm::scene::SceneGraph::Change::node(): no node with id %u\n", id);
      std::abort();
    }
    auto [image, first] = before_.nodes.try_emplace(id);
    if (first) image->second = it->second;
    return it->second;
  }
  void add(Node n) {
    before_.nodes.try_emplace(n.id);  // nullopt: it was not there
    const NodeId id = n.id;
    g_.nodes_[id] = std::move(n);
  }
  void erase(NodeId id) {
    const auto it = g_.nodes_.find(id);
    if (it == g_.nodes_.end()) return;
    auto [image, first] = before_.nodes.try_emplace(id);
    if (first) image->second = std::move(it->second);
    g_.nodes_.erase(it);
  }
  // Before an asset is added or removed.
  void asset(AssetId id) {
    auto [image, first] = before_.assets.try_emplace(id);
    if (!first) return;
    if (const Asset* a = g_.find_asset(id)) image->second = *a;
  }
  void counters() {
    if (!before_.counters) before_.counters = g_.counters_;
  }
  void render_values() {
    if (!before_.render_values) before_.render_values = g_.render_values_;
  }
  // The ids of the nodes touched so far, in id order.
  std::vector<NodeId> touched() const {
    std::vector<NodeId> ids;
    ids.reserve(before_.nodes.size());
    for (const auto& [id, image] : before_.nodes) ids.push_back(id);
    return ids;
  }
  const std::optional<Node>* image(NodeId id) const {
    const auto it = before_.nodes.find(id);
    return it == before_.nodes.end() ? nullptr : &it->second;
  }

  // Accepted: one more revision (and topology revision), and the record to the recorder.
  void commit(bool topology) {
    done_ = true;
    ++g_.revision_;
    if (topology) ++g_.topology_revision_;
    if (g_.recorder_.delta) g_.recorder_.delta->merge_later(std::move(before_));
  }

 private:
  SceneGraph& g_;
  SceneDelta before_;
  bool done_ = false;
};

void SceneGraph::record_changes(SceneDelta* delta) {
  recorder_.delta = delta;
  if (!delta) return;
  delta->next_id = next_id_;
  delta->next_asset_id = next_asset_id_;
  delta->revision = revision_;
  delta->topology_revision = topology_revision_;
}

SceneDelta SceneGraph::swap_in(SceneDelta before) {
  SceneDelta now;
  for (auto& [id, image] : before.nodes) {
    const auto it = nodes_.find(id);
    std::optional<Node>& was = now.nodes[id];
    if (it != nodes_.end()) {
      was = std::move(it->second);
      if (image) it->second = std::move(*image);
      else nodes_.erase(it);
    } else if (image) {
      nodes_.emplace(id, std::move(*image));
    }
  }
  for (auto& [id, image] : before.assets) {
    const auto it = assets_.find(id);
    std::optional<Asset>& was = now.assets[id];
    if (it != assets_.end()) {
      was = std::move(it->second);
      if (image) it->second = std::move(*image);
      else assets_.erase(it);
    } else if (image) {
      assets_.emplace(id, std::move(*image));
    }
  }
  if (before.counters) {
    now.counters = std::move(counters_);
    counters_ = std::move(*before.counters);
  }
  if (before.render_values) {
    now.render_values = std::move(render_values_);
    render_values_ = std::move(*before.render_values);
  }
  return now;
}

void SceneGraph::rollback(SceneDelta before) {
  const NodeId next_id = before.next_id;
  const AssetId next_asset_id = before.next_asset_id;
  const uint64_t revision = before.revision, topology = before.topology_revision;
  swap_in(std::move(before));
  next_id_ = next_id;
  next_asset_id_ = next_asset_id;
  revision_ = revision;
  topology_revision_ = topology;
}

namespace {

// The parts of a node a program depends on (same_topology): kind, place, children, which
// grid and image it names (by identity: `grid`, `image` are what those names resolve to
// in the node's own scene) and its displacement map, which is code.
bool same_shape(const Node& a, const sdf::DistanceGrid* grid_a, const sdf::TextureImage* image_a,
                const Node& b, const sdf::DistanceGrid* grid_b, const sdf::TextureImage* image_b) {
  if (a.id != b.id || a.kind != b.kind || a.parent != b.parent || a.children != b.children) return false;
  if (grid_reference(a) != grid_reference(b) || grid_a != grid_b ||
      image_reference(a) != image_reference(b) || image_a != image_b)
    return false;
  const KindSpec& k = kind_spec(a.kind);
  const int d = find_param(k, "displacement");
  return d < 0 || a.values[value_offset(k, d)] == b.values[value_offset(k, d)];
}

}  // namespace

SceneDelta SceneGraph::revert(SceneDelta before) {
  // The shape changes when a node touched appears, disappears or changes its shape, or
  // when an asset touched keeps its id but holds other data (a loaded file). Every other
  // node is the same in both states, so this is same_topology's answer in O(change).
  auto asset_before = [&](AssetId id) -> const Asset* {
    const auto it = before.assets.find(id);
    if (it != before.assets.end()) return it->second ? &*it->second : nullptr;
    return find_asset(id);
  };
  bool topology = false;
  for (const auto& [id, image] : before.nodes) {
    const Node* now = find(id);
    if (!now || !image) {
      topology = topology || now || image;
      continue;
    }
    const Asset* grid_now = find_asset(grid_reference(*now));
    const Asset* image_now = find_asset(image_reference(*now));
    const Asset* grid_was = asset_before(grid_reference(*image));
    const Asset* image_was = asset_before(image_reference(*image));
    if (!same_shape(*now, grid_now ? grid_now->grid.get() : nullptr, image_now ? image_now->image.get() : nullptr,
                    *image, grid_was ? grid_was->grid.get() : nullptr, image_was ? image_was->image.get() : nullptr))
      topology = true;
  }
  for (const auto& [id, image] : before.assets) {
    const Asset* now = find_asset(id);
    if (now && image && (now->grid != image->grid || now->image != image->image)) topology = true;
  }
  const NodeId next_id = std::max(next_id_, before.next_id);
  const AssetId next_asset_id = std::max(next_asset_id_, before.next_asset_id);
  SceneDelta now = swap_in(std::move(before));
  now.next_id = next_id_;
  now.next_asset_id = next_asset_id_;
  now.revision = revision_;
  now.topology_revision = topology_revision_;
  next_id_ = next_id;
  next_asset_id_ = next_asset_id;
  ++revision_;
  if (topology) ++topology_revision_;
  return now;
}

void SceneGraph::note_replacement(const SceneGraph& next) {
  SceneDelta& d = *recorder_.delta;
  // Both maps are sorted by id: one merge walk over the two.
  auto a = nodes_.begin();
  auto b = next.nodes_.begin();
  while (a != nodes_.end() || b != next.nodes_.end()) {
    if (b == next.nodes_.end() || (a != nodes_.end() && a->first < b->first)) {
      d.nodes.try_emplace(a->first, a->second);
      ++a;
    } else if (a == nodes_.end() || b->first < a->first) {
      d.nodes.try_emplace(b->first);
      ++b;
    } else {
      if (a->second != b->second) d.nodes.try_emplace(a->first, a->second);
      ++a;
      ++b;
    }
  }
  for (const auto& [id, asset] : assets_) {
    const Asset* other = next.find_asset(id);
    if (!other || !same_asset(asset, *other)) d.assets.try_emplace(id, asset);
  }
  for (const auto& [id, asset] : next.assets_)
    if (!find_asset(id)) d.assets.try_emplace(id);
  if (counters_ != next.counters_ && !d.counters) d.counters = counters_;
  if (render_values_ != next.render_values_ && !d.render_values) d.render_values = render_values_;
}

SceneGraph& SceneGraph::operator=(const SceneGraph& other) {
  if (this != &other) *this = SceneGraph(other);
  return *this;
}

SceneGraph& SceneGraph::operator=(SceneGraph&& other) {
  if (this == &other) return *this;
  if (recorder_.delta) note_replacement(other);
  // Every data member (the recorder stays).
  nodes_ = std::move(other.nodes_);
  counters_ = std::move(other.counters_);
  render_values_ = std::move(other.render_values_);
  assets_ = std::move(other.assets_);
  next_id_ = other.next_id_;
  next_asset_id_ = other.next_asset_id_;
  revision_ = other.revision_;
  topology_revision_ = other.topology_revision_;
  return *this;
}

size_t SceneGraph::structure_bytes() const {
  size_t b = sizeof(SceneGraph) + vector_heap_bytes(render_values_);
  for (const auto& [id, n] : nodes_) b += node_bytes(n);
  for (const auto& [id, a] : assets_) b += asset_record_bytes(a);
  for (const auto& [name, count] : counters_) b += kMapNodeOverhead + 40 + string_heap_bytes(name);
  return b;
}

// -- edits and queries --------------------------------------------------------------------

Status SceneGraph::set_render_settings(const ParamList& settings) {
  if (settings.empty()) return Status::invalid("no settings given");
  const auto& specs = render_setting_specs();
  std::vector<float> values = render_values_;
  std::set<std::string> seen;
  for (const ParamValue& pv : settings) {
    auto it = std::find_if(specs.begin(), specs.end(),
                           [&](const ParamSpec& s) { return pv.name == s.name; });
    if (it == specs.end()) return Status::invalid("no render setting '" + pv.name + "'");
    if (!seen.insert(pv.name).second) return Status::invalid("setting '" + pv.name + "' given twice");
    std::vector<float> v = pv.value;
    Status s = validate_param(*it, v);
    if (!s.ok()) return s;
    values[size_t(it - specs.begin())] = v[0];
  }
  Change change(*this);
  change.render_values();
  render_values_ = std::move(values);
  change.commit(false);
  return {};
}

const Node* SceneGraph::find(NodeId id) const {
  auto it = nodes_.find(id);
  return it == nodes_.end() ? nullptr : &it->second;
}

const Node& SceneGraph::node(NodeId id) const {
  const Node* n = find(id);
  if (!n) {
    std::fprintf(stderr, "dfm::scene::SceneGraph::node(): no node with id %u\n", id);
    std::abort();
  }
  return *n;
}

std::vector<float> SceneGraph::param(NodeId id, std::string_view name) const {
  const Node* n = find(id);
  if (!n) return {};
  const KindSpec& k = kind_spec(n->kind);
  const int i = find_param(k, name);
  if (i < 0) return {};
  const size_t off = value_offset(k, i);
  return std::vector<float>(n->values.begin() + long(off),
                            n->values.begin() + long(off) + component_count(k.params[size_t(i)].type));
}

bool SceneGraph::is_ancestor(NodeId ancestor, NodeId id) const {
  for (const Node* n = find(id); n; n = find(n->parent))
    if (n->id == ancestor) return true;
  return false;
}

size_t SceneGraph::depth_of(NodeId id) const {
  size_t depth = 0;
  for (const Node* n = find(id); n && n->parent != kNoNode; n = find(n->parent)) ++depth;
  return depth;
}

size_t SceneGraph::height_below(NodeId id) const {
  size_t height = 0;
  std::vector<std::pair<NodeId, size_t>> stack{{id, 0}};
  while (!stack.empty()) {
    const auto [cur, h] = stack.back();
    stack.pop_back();
    height = std::max(height, h);
    if (const Node* n = find(cur))
      for (NodeId c : n->children) stack.push_back({c, h + 1});
  }
  return height;
}

std::string SceneGraph::describe(NodeId id) const {
  const Node* n = find(id);
  return n ? describe_node(*n) : "id " + std::to_string(id);
}

// -- validation ---------------------------------------------------------------------------

Status SceneGraph::check_material_references(const Node& n) const {
  for (const auto& [param, ref] : material_references(n)) {
    const Node* m = find(ref);
    if (!m || m->kind != NodeKind::kMaterial)
      return Status::precondition(describe_node(n) + ": " + param + " " + std::to_string(ref) +
                                  " names no material" + (m ? " (" + describe_node(*m) + ")" : ""));
    if (std::string_view(param) != "material" && image_reference(*m) == kNoAsset)
      return Status::precondition(describe_node(n) + ": " + param + " must name a material with an image; " +
                                  describe_node(*m) + " has none");
  }
  return {};
}

Status SceneGraph::check_own(const Node& n) const {
  const NodeId id = n.id;
  if (id >= next_id_ && !is_fixed(id))
    return Status::precondition("id " + std::to_string(id) + " was never allocated");
  const KindSpec* k = find_kind(n.kind);
  if (!k) return Status::invalid("unknown node kind " + std::to_string(uint32_t(n.kind)));
  if (is_fixed(id) != (k->category == NodeCategory::kRoot || k->category == NodeCategory::kDistanceField ||
                       k->category == NodeCategory::kLighting))
    return Status::precondition("there is exactly one root, \"Distance Field\" and \"Lighting\"");
  if (n.name.empty() || n.name.size() > kMaxNameLength)
    return Status::invalid(describe_node(n) + ": names are 1 to " + std::to_string(kMaxNameLength) + " bytes");
  // The rule rename() and add_node() apply, so a loaded file cannot bring in a name the
  // edits would refuse.
  for (unsigned char ch : n.name)
    if (ch < 0x20 || ch == 0x7f) return Status::invalid(describe_node(n) + ": name contains a control character");
  Status vs = validate_node_values(*k, n.values);
  if (!vs.ok()) return Status(Error{vs.code(), describe_node(n) + ": " + vs.message()});
  // After the values: only a validated `grid` (an integer in range) is read as an id.
  Status rs = check_asset_reference(n);
  if (!rs.ok()) return rs;
  return check_material_references(n);
}

Status SceneGraph::check_child_count(const Node& n) const {
  const KindSpec& k = kind_spec(n.kind);
  const int count = int(n.children.size());
  if (!holds_children(k.category) && count > 0)
    return Status::precondition(describe_node(n) + ": " + placement_error(k.category, NodeCategory::kPrimitive));
  if (count < k.min_children)
    return Status::precondition(describe_node(n) + " needs at least " + std::to_string(k.min_children) + " child" +
                                (k.min_children == 1 ? "" : "ren"));
  if (k.max_children >= 0 && count > k.max_children)
    return Status::precondition(describe_node(n) + " holds at most " + std::to_string(k.max_children) +
                                " children");
  return {};
}

Status SceneGraph::check_children(const Node& n, const ListedCounts* listed) const {
  const NodeCategory category = kind_spec(n.kind).category;
  // A child listed twice by its own parent: counted once for the whole graph, or here
  // (an edit's node: its list is what the edit made).
  std::set<NodeId> seen;
  for (NodeId c : n.children) {
    const Node* child = find(c);
    if (!child) return Status::not_found(describe_node(n) + " lists missing child id " + std::to_string(c));
    const bool twice = listed ? child->parent == n.id && listed->at(c) > 1 : !seen.insert(c).second;
    if (twice) return Status::precondition(describe_node(n) + " lists a child twice");
    if (child->parent != n.id) return Status::precondition(describe_node(*child) + " has the wrong parent");
    if (const char* e = placement_error(category, kind_spec(child->kind).category))
      return Status::precondition(describe_node(*child) + " under " + describe_node(n) + ": " + e);
  }
  return {};
}

Status SceneGraph::check_listed(const Node& n, const ListedCounts* listed) const {
  if (n.id == kRootId) return {};
  const Node* p = find(n.parent);
  if (!p) return Status::precondition(describe_node(n) + " has no parent");
  const size_t count = listed ? listed->at(n.id) : size_t(std::count(p->children.begin(), p->children.end(), n.id));
  if (count != 1) return Status::precondition(describe_node(n) + " is not listed by its parent");
  return {};
}

Status SceneGraph::check_structure() const {
  const Node* root = find(kRootId);
  const Node* field = find(kDistanceFieldId);
  const Node* lighting = find(kLightingId);
  if (!root || root->kind != NodeKind::kRoot || root->parent != kNoNode)
    return Status::precondition("the scene must have its root (id 1)");
  if (!field || field->kind != NodeKind::kDistanceField || field->parent != kRootId)
    return Status::precondition("the root must hold \"Distance Field\" (id 2)");
  if (!lighting || lighting->kind != NodeKind::kLighting || lighting->parent != kRootId)
    return Status::precondition("the root must hold \"Lighting\" (id 3)");
  if (root->children != std::vector<NodeId>{kDistanceFieldId, kLightingId})
    return Status::precondition("the root holds exactly \"Distance Field\" and \"Lighting\"");
  // How often each node is listed by the node it names as parent, counted once: asking
  // each node's parent's list instead is quadratic in the number of siblings.
  ListedCounts listed;
  listed.reserve(nodes_.size());
  for (const auto& [id, n] : nodes_) listed.emplace(id, 0);
  for (const auto& [id, n] : nodes_)
    for (NodeId c : n.children) {
      const auto it = nodes_.find(c);
      if (it != nodes_.end() && it->second.parent == id) ++listed[c];
    }
  for (const auto& [id, n] : nodes_) {
    if (id == kNoNode || n.id != id) return Status::precondition("node ids must be non-zero and match");
    Status s = check_own(n);
    if (s.ok()) s = check_child_count(n);
    if (s.ok()) s = check_children(n, &listed);
    if (s.ok()) s = check_listed(n, &listed);
    if (!s.ok()) return s;
  }
  // Every node reachable from the root exactly once: no cycles, no orphans.
  size_t reached = 0;
  std::vector<std::pair<NodeId, size_t>> stack{{kRootId, 0}};
  std::unordered_map<NodeId, bool> visited;
  visited.reserve(nodes_.size());
  while (!stack.empty()) {
    const auto [id, depth] = stack.back();
    stack.pop_back();
    if (!visited.emplace(id, true).second) return Status::precondition("the scene graph has a cycle");
    if (depth > kMaxTreeDepth)
      return Status::precondition("the tree would be nested more than " + std::to_string(kMaxTreeDepth) +
                                  " levels deep");
    ++reached;
    for (NodeId c : node(id).children) stack.push_back({c, depth + 1});
  }
  if (reached != nodes_.size()) return Status::precondition("the scene graph has unreachable nodes (a cycle)");
  return {};
}

Status SceneGraph::check_asset_reference(const Node& n) const {
  if (const AssetId image = image_reference(n); image != kNoAsset) {
    const Asset* a = find_asset(image);
    if (!a) return Status::not_found(describe_node(n) + ": image " + std::to_string(image) + " names no asset");
    if (a->kind != AssetKind::kImage)
      return Status::precondition(describe_node(n) + ": " + describe_asset(*a) + " is not an image");
    return {};
  }
  const AssetId ref = grid_reference(n);
  if (ref == kNoAsset) return {};
  const Asset* a = find_asset(ref);
  if (!a) return Status::not_found(describe_node(n) + ": grid " + std::to_string(ref) + " names no asset");
  if (a->kind != AssetKind::kGrid)
    return Status::precondition(describe_node(n) + ": " + describe_asset(*a) + " is not a grid");
  return {};
}
Status SceneGraph::check_assets() const {
  if (next_asset_id_ < 1 || next_asset_id_ > kMaxAssetId + 1)
    return Status::invalid("the next asset id must be in [1, " + std::to_string(kMaxAssetId + 1) + "]");
  size_t bytes = 0;
  for (const auto& [id, a] : assets_) {
    if (id == kNoAsset || a.id != id) return Status::precondition("asset ids must be non-zero and match");
    if (id >= next_asset_id_)
      return Status::precondition("asset id " + std::to_string(id) + " was never allocated");
    Status s = validate_asset(a);
    if (!s.ok()) return s;
    bytes += a.byte_size();
  }
  if (image_count() > kMaxImages)
    return Status::invalid("a scene holds at most " + std::to_string(kMaxImages) + " images");
  if (bytes > kMaxAssetBytes)
    return Status::invalid("the scene's assets hold " + std::to_string(bytes) + " bytes; at most " +
                           std::to_string(kMaxAssetBytes) + " are allowed");
  return {};
}

Status SceneGraph::check_invariants() const {
  for (const auto& [name, count] : counters_)
    if (!find_kind(name)) return Status::invalid("name counter for unknown kind " + name);
  // Assets first: check_structure checks the nodes' references against them.
  Status s = check_assets();
  if (!s.ok()) return s;
  return check_structure();
}

const Asset* SceneGraph::find_asset(AssetId id) const {
  auto it = assets_.find(id);
  return it == assets_.end() ? nullptr : &it->second;
}

size_t SceneGraph::asset_bytes() const {
  size_t bytes = 0;
  for (const auto& [id, a] : assets_) bytes += a.byte_size();
  return bytes;
}

std::shared_ptr<const sdf::DistanceGrid> SceneGraph::node_grid(NodeId id) const {
  const Node* n = find(id);
  const Asset* a = n ? find_asset(grid_reference(*n)) : nullptr;
  return a ? a->grid : nullptr;
}

size_t SceneGraph::image_count() const {
  size_t n = 0;
  for (const auto& [id, a] : assets_) n += a.kind == AssetKind::kImage;
  return n;
}

std::shared_ptr<const sdf::TextureImage> SceneGraph::material_image(NodeId id) const {
  const Node* n = find(id);
  const Asset* a = n ? find_asset(image_reference(*n)) : nullptr;
  return a ? a->image : nullptr;
}

Result<AssetId> SceneGraph::add_asset(Asset asset) {
  if (next_asset_id_ > kMaxAssetId) return Status::precondition("the scene has run out of asset ids");
  asset.id = next_asset_id_;
  if (asset.name.empty())
    asset.name = (asset.kind == AssetKind::kImage ? "Image " : "Grid ") + std::to_string(asset.id);
  Status s = validate_asset(asset);
  if (!s.ok()) return s;
  if (asset.kind == AssetKind::kImage && image_count() >= kMaxImages)
    return Status::invalid("cannot add " + describe_asset(asset) + ": a scene holds at most " +
                           std::to_string(kMaxImages) + " images");
  const size_t bytes = asset_bytes();
  if (bytes + asset.byte_size() > kMaxAssetBytes)
    return Status::invalid("cannot add " + describe_asset(asset) + " (" + std::to_string(asset.byte_size()) +
                           " bytes): the scene's assets would exceed " + std::to_string(kMaxAssetBytes) +
                           " bytes (" + std::to_string(bytes) + " in use)");
  const AssetId id = asset.id;
  Change change(*this);
  change.asset(id);
  assets_.emplace(id, std::move(asset));
  ++next_asset_id_;
  change.commit(false);  // no node names it yet: not a topology change
  return id;
}

Status SceneGraph::remove_asset(AssetId id) {
  const Asset* a = find_asset(id);
  if (!a) return Status::not_found("asset id " + std::to_string(id) + " does not exist");
  // O(n), but removing an asset is rare and explicit; no edit of nodes pays for it.
  for (const auto& [nid, n] : nodes_)
    if (grid_reference(n) == id || image_reference(n) == id)
      return Status::precondition("cannot remove " + describe_asset(*a) + ": " + describe_node(n) +
                                  " uses it");
  Change change(*this);
  change.asset(id);
  assets_.erase(id);
  change.commit(false);
  return {};
}


Result<NodeId> SceneGraph::add_node(const AddNodeRequest& req) {
  const KindSpec* k = find_kind(req.kind);
  if (!k) return Status::invalid("unknown node kind " + std::to_string(uint32_t(req.kind)));
  if (k->category == NodeCategory::kRoot || k->category == NodeCategory::kDistanceField ||
      k->category == NodeCategory::kLighting)
    return Status::invalid(std::string("a scene has exactly one ") + k->display_name +
                           "; it cannot be added");
  if (next_id_ == UINT32_MAX) return Status::precondition("the scene has run out of node ids");
  // No parent given: a wrapper goes where the first node it adopts is; anything else
  // under "Distance Field" (a light under "Lighting").
  const Node* first_adopted = req.adopt.empty() ? nullptr : find(req.adopt.front());
  const NodeId parent_id =
      req.parent != kNoNode ? req.parent
      : first_adopted       ? first_adopted->parent
                            : (k->category == NodeCategory::kLight || k->category == NodeCategory::kMaterial
                                   ? kLightingId
                                   : kDistanceFieldId);
  const Node* parent = find(parent_id);
  if (!parent) return Status::not_found("parent id " + std::to_string(parent_id) + " does not exist");
  if (const char* e = placement_error(kind_spec(parent->kind).category, k->category))
    return Status::precondition(std::string("cannot add ") + k->name + " under " +
                                describe_node(*parent) + ": " + e);
  if (!req.name.empty() && req.name.size() > kMaxNameLength)
    return Status::invalid("name is longer than " + std::to_string(kMaxNameLength) + " bytes");
  for (unsigned char ch : req.name)
    if (ch < 0x20 || ch == 0x7f) return Status::invalid("name contains a control character");

  Node node;
  node.id = next_id_;
  node.kind = req.kind;
  node.parent = parent_id;
  node.values = default_values(*k);
  std::set<std::string> seen_params;
  for (const ParamValue& pv : req.params) {
    const int i = find_param(*k, pv.name);
    if (i < 0) return Status::invalid(std::string(k->name) + " has no parameter '" + pv.name + "'");
    if (!seen_params.insert(pv.name).second)
      return Status::invalid("parameter '" + pv.name + "' given twice");
    std::vector<float> v = pv.value;
    Status s = validate_param(k->params[size_t(i)], v);
    if (!s.ok()) return s;
    std::copy(v.begin(), v.end(), node.values.begin() + long(value_offset(*k, i)));
  }
  Status vs = validate_node_values(*k, node.values);
  if (!vs.ok()) return vs;
  // The nodes to adopt, against the graph as it is.
  std::set<NodeId> adopted;
  for (NodeId c : req.adopt) {
    const Node* child = find(c);
    if (!child) return Status::not_found("node id " + std::to_string(c) + " to wrap does not exist");
    if (is_fixed(c)) return Status::precondition(describe(c) + " cannot be wrapped");
    if (!adopted.insert(c).second) return Status::invalid(describe(c) + " is listed twice");
    if (is_ancestor(c, parent_id))
      return Status::precondition("cannot wrap " + describe(c) + " inside its own subtree (a cycle)");
    if (const char* e = placement_error(k->category, kind_spec(child->kind).category))
      return Status::precondition("cannot wrap " + describe(c) + " in " + k->name + ": " + e);
  }

  // From here on the graph changes; an error return puts it back (Change).
  Change change(*this);
  // Adopted children leave their parents first.
  int index = req.index;
  for (NodeId c : req.adopt) {
    const NodeId old_parent = this->node(c).parent;
    auto& siblings = change.node(old_parent).children;
    // From the back: what is wrapped is most often what was just added, last.
    const auto pos = std::find(siblings.rbegin(), siblings.rend(), c).base() - 1;
    if (old_parent == parent_id && req.index < 0) {
      if (c == req.adopt.front())
        index = int(pos - siblings.begin());
      else if (index >= 0 && int(pos - siblings.begin()) < index)
        --index;  // an earlier sibling leaves: the first adopted's place moves up by one
    }
    siblings.erase(pos);
    node.children.push_back(c);
    change.node(c).parent = node.id;
  }
  auto& siblings = change.node(parent_id).children;
  if (req.index < 0 && index >= 0) index = std::min(index, int(siblings.size()));
  if (index < -1 || index > int(siblings.size()))
    return Status::invalid("index " + std::to_string(req.index) + " is out of range [0, " +
                           std::to_string(siblings.size()) + "] or -1");
  siblings.insert(index < 0 ? siblings.end() : siblings.begin() + index, node.id);
  // find, not operator[]: a rejected add must not leave a zero counter behind.
  const auto counter = counters_.find(k->name);
  const uint32_t count = (counter == counters_.end() ? 0u : counter->second) + 1;
  node.name = req.name.empty() ? std::string(k->display_name) + " " + std::to_string(count) : req.name;
  const NodeId id = node.id;
  change.add(std::move(node));
  ++next_id_;  // before the checks, which accept allocated ids only
  // The rules the touched nodes take part in, in id order: the new node's in full; the
  // others gained or lost children (their own fields did not change).
  for (NodeId t : change.touched()) {
    const Node& n = this->node(t);
    Status s = t == id ? check_own(n) : Status();
    if (s.ok()) s = check_child_count(n);
    if (s.ok() && t == id) s = check_children(n, nullptr);
    if (s.ok() && t == id) s = check_listed(n, nullptr);
    if (!s.ok()) return s;
  }
  // Adopted subtrees go one level deeper.
  if (!req.adopt.empty() && depth_of(id) + height_below(id) > kMaxTreeDepth)
    return Status::precondition("the tree would be nested more than " + std::to_string(kMaxTreeDepth) +
                                " levels deep");
  change.counters();
  counters_[k->name] = count;
  change.commit(true);
  return id;
}

Status SceneGraph::delete_node(NodeId id, bool subtree) {
  const Node* n = find(id);
  if (!n) return Status::not_found("node id " + std::to_string(id) + " does not exist");
  if (is_fixed(id)) return Status::precondition(describe(id) + " is part of every scene and cannot be deleted");
  if (!n->children.empty() && !subtree)
    return Status::precondition(describe(id) + " has " + std::to_string(n->children.size()) +
                                " children: delete the whole subtree or move them first");
  std::vector<NodeId> removed;
  bool material_goes = false;
  for (std::vector<NodeId> stack{id}; !stack.empty();) {
    const NodeId cur = stack.back();
    stack.pop_back();
    removed.push_back(cur);
    const Node& r = node(cur);
    material_goes = material_goes || r.kind == NodeKind::kMaterial;
    for (NodeId c : r.children) stack.push_back(c);
  }
  // A material in use: name its user. Only materials are named by other nodes, so only
  // when one goes are the users searched for (O(n), for a rare edit).
  if (material_goes) {
    const std::set<NodeId> gone(removed.begin(), removed.end());
    for (const auto& [uid, user] : nodes_) {
      if (gone.count(uid)) continue;
      for (const auto& [param, ref] : material_references(user))
        if (gone.count(ref))
          return Status::precondition("cannot delete " + describe(ref) + ": " + describe_node(user) +
                                      " uses it as its " + param);
    }
  }
  const std::string what = describe(id);
  const NodeId parent = n->parent;
  Change change(*this);
  auto& siblings = change.node(parent).children;
  siblings.erase(std::find(siblings.begin(), siblings.end(), id));
  for (NodeId r : removed) change.erase(r);
  // The parent lost a child: its children rule (a difference keeps two operands).
  Status s = check_child_count(node(parent));
  if (!s.ok()) return Status(Error{s.code(), "cannot delete " + what + ": " + s.message()});
  // Images belong to their materials: one no material names any more goes with them
  // (undo brings both back; grids stay until removed, as before). Materials live under
  // "Lighting" only, so its children are all there is to ask.
  if (image_count() > 0) {
    std::set<AssetId> named;
    for (NodeId c : node(kLightingId).children) named.insert(image_reference(node(c)));
    for (auto it = assets_.begin(); it != assets_.end();) {
      if (it->second.kind == AssetKind::kImage && !named.count(it->first)) {
        change.asset(it->first);
        it = assets_.erase(it);
      } else {
        ++it;
      }
    }
  }
  change.commit(true);
  return {};
}

Status SceneGraph::set_params(NodeId id, const ParamList& params) {
  const Node* n = find(id);
  if (!n) return Status::not_found("node id " + std::to_string(id) + " does not exist");
  const KindSpec& k = kind_spec(n->kind);
  if (params.empty()) return Status::invalid("no parameters given");
  std::vector<float> values = n->values;
  std::set<std::string> seen;
  for (const ParamValue& pv : params) {
    const int i = find_param(k, pv.name);
    if (i < 0) return Status::invalid(describe(id) + " has no parameter '" + pv.name + "'");
    if (!seen.insert(pv.name).second) return Status::invalid("parameter '" + pv.name + "' given twice");
    std::vector<float> v = pv.value;
    Status s = validate_param(k.params[size_t(i)], v);
    if (!s.ok()) return s;
    std::copy(v.begin(), v.end(), values.begin() + long(value_offset(k, i)));
  }
  Status vs = validate_node_values(k, values);
  if (!vs.ok()) return vs;
  Change change(*this);
  Node& edited = change.node(id);
  edited.values = std::move(values);
  const Node& was = **change.image(id);
  Status rs = check_asset_reference(edited);
  if (rs.ok()) rs = check_material_references(edited);
  if (!rs.ok()) return rs;
  // A material losing its image breaks the displacement maps and environments that name
  // it: only then are they searched for (O(n)).
  if (edited.kind == NodeKind::kMaterial && image_reference(was) != kNoAsset &&
      image_reference(edited) == kNoAsset)
    for (const auto& [uid, user] : nodes_)
      for (const auto& [param, ref] : material_references(user))
        if (ref == id) {
          Status us = check_material_references(user);
          if (!us.ok()) return us;
        }
  // Naming another grid or image changes what the program samples and the GPU's textures,
  // and a displacement map adds code (flatten.h): topology changes, though the values are
  // parameters. Every other edit here is numbers.
  const int d = find_param(k, "displacement");
  const bool redisplace = d >= 0 && edited.values[value_offset(k, d)] != was.values[value_offset(k, d)];
  const bool retopo = grid_reference(edited) != grid_reference(was) ||
                      image_reference(edited) != image_reference(was) || redisplace;
  change.commit(retopo);
  return {};
}

Status SceneGraph::rename(NodeId id, std::string_view name) {
  if (!find(id)) return Status::not_found("node id " + std::to_string(id) + " does not exist");
  if (is_fixed(id)) return Status::precondition(describe(id) + " is part of every scene and keeps its name");
  if (name.empty()) return Status::invalid("a name must not be empty");
  if (name.size() > kMaxNameLength)
    return Status::invalid("name is longer than " + std::to_string(kMaxNameLength) + " bytes");
  for (unsigned char ch : name)
    if (ch < 0x20 || ch == 0x7f) return Status::invalid("name contains a control character");
  Change change(*this);
  change.node(id).name = std::string(name);
  change.commit(false);
  return {};
}

Status SceneGraph::move_node(NodeId id, NodeId new_parent, int index) {
  const Node* n = find(id);
  if (!n) return Status::not_found("node id " + std::to_string(id) + " does not exist");
  const Node* p = find(new_parent);
  if (!p) return Status::not_found("parent id " + std::to_string(new_parent) + " does not exist");
  if (is_fixed(id)) return Status::precondition(describe(id) + " cannot be moved");
  if (is_ancestor(id, new_parent))
    return Status::precondition("cannot move " + describe(id) + " under " + describe(new_parent) +
                                ": a node cannot become its own descendant (a cycle)");
  if (const char* e = placement_error(kind_spec(p->kind).category, kind_spec(n->kind).category))
    return Status::precondition("cannot move " + describe(id) + " under " + describe(new_parent) + ": " + e);
  const NodeId old_parent = n->parent;
  Change change(*this);
  auto& old_siblings = change.node(old_parent).children;
  old_siblings.erase(std::find(old_siblings.begin(), old_siblings.end(), id));
  auto& siblings = change.node(new_parent).children;
  if (index < -1 || index > int(siblings.size()))
    return Status::invalid("index " + std::to_string(index) + " is out of range [0, " +
                           std::to_string(siblings.size()) + "] or -1");
  siblings.insert(index < 0 ? siblings.end() : siblings.begin() + index, id);
  change.node(id).parent = new_parent;
  // The old parent lost a child, the new one gained one (in id order, as a whole check).
  for (NodeId t : change.touched()) {
    Status s = check_child_count(node(t));
    if (!s.ok()) return Status(Error{s.code(), "cannot move " + describe(id) + ": " + s.message()});
  }
  // Neither parent lies in the moved subtree (no cycle), so their depths are as before:
  // the subtree goes deeper only under a deeper parent.
  const size_t depth = depth_of(new_parent);
  if (depth > depth_of(old_parent) && depth + 1 + height_below(id) > kMaxTreeDepth)
    return Status(Error{ErrorCode::kFailedPrecondition,
                        "cannot move " + describe(id) + ": the tree would be nested more than " +
                            std::to_string(kMaxTreeDepth) + " levels deep"});
  change.commit(true);
  return {};
}

bool SceneGraph::same_topology(const SceneGraph& other) const {
  if (nodes_.size() != other.nodes_.size()) return false;
  for (auto a = nodes_.begin(), b = other.nodes_.begin(); a != nodes_.end(); ++a, ++b) {
    // The same id may hold other samples in a loaded file: compare the data by identity
    // (within one scene's life an id always holds the same immutable grid).
    if (a->first != b->first ||
        !same_shape(a->second, node_grid(a->first).get(), material_image(a->first).get(), b->second,
                    other.node_grid(b->first).get(), other.material_image(b->first).get()))
      return false;
  }
  return true;
}

void SceneGraph::replace_with(SceneGraph other) {
  const uint64_t revision = std::max(revision_, other.revision_) + 1;
  const bool same = same_topology(other);
  const uint64_t topology = same ? topology_revision_
                                 : std::max(topology_revision_, other.topology_revision_) + 1;
  // Unlike node ids (whose reservation SceneHistory makes), asset ids are kept unique here
  // for every replacement: a client holding an asset id from before an undo or a load can
  // never address other data by it.
  const AssetId next_asset = std::max(next_asset_id_, other.next_asset_id_);
  *this = std::move(other);  // recorded, when recording, as the nodes and assets that differ
  revision_ = revision;
  topology_revision_ = topology;
  next_asset_id_ = next_asset;
}
Result<SceneGraph> SceneGraph::from_parts(std::map<NodeId, Node> nodes, NodeId next_id,
                                          std::map<std::string, uint32_t> counters,
                                          std::vector<float> render_values,
                                          std::map<AssetId, Asset> assets, AssetId next_asset_id) {
  SceneGraph g;
  const auto& specs = render_setting_specs();
  if (render_values.size() != specs.size())
    return Status::invalid("expected " + std::to_string(specs.size()) + " render settings");
  for (size_t i = 0; i < specs.size(); ++i) {
    std::vector<float> v{render_values[i]};
    Status s = validate_param(specs[i], v);
    if (!s.ok()) return s;
  }
  g.render_values_ = std::move(render_values);
  g.nodes_ = std::move(nodes);
  g.next_id_ = std::max(next_id, kFirstUserId);
  g.counters_ = std::move(counters);
  AssetId least = 1;
  for (const auto& [id, a] : assets) least = std::max<AssetId>(least, id == UINT32_MAX ? id : id + 1);
  g.next_asset_id_ = std::max(next_asset_id, least);
  g.assets_ = std::move(assets);
  Status s = g.check_invariants();
  if (!s.ok()) return s;
  return g;
}

}  // namespace dfm::scene
