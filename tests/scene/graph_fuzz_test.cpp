// Randomized edits of the scene graph (graph.h), valid and invalid, with a fixed seed.
// After every edit: the invariants hold; a rejected edit changed nothing, not even the
// revision; an accepted one bumped the revision by exactly one (and the topology
// revision exactly when the tree's shape changed). Edits that must fail by an obvious
// rule (unknown ids, NaN, cycles, children under leaves, lights outside "Lighting") are
// checked to fail.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "scene/flatten.h"
#include "scene/graph.h"
#include "scene/serialization.h"
#include "sdf/evaluator.h"

namespace dfm::scene {
namespace {

constexpr int kEdits = 6000;
constexpr size_t kSoftNodeLimit = 45;  // above it deletions become likelier (keeps saves fast)

class Fuzzer {
 public:
  explicit Fuzzer(uint32_t seed) : rng_(seed) {}

  void run(int edits);

  int accepted = 0;
  int rejected = 0;
  int accepted_by_kind[6] = {};
  int rejected_by_kind[6] = {};

 private:
  enum EditKind { kAdd, kDelete, kSetParams, kRename, kMove, kRender };

  // -- random choices --
  bool chance(double p) { return std::bernoulli_distribution(p)(rng_); }
  int uniform_int(int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(rng_); }
  float uniform(float lo, float hi) { return std::uniform_real_distribution<float>(lo, hi)(rng_); }
  template <typename T>
  const T& pick(const std::vector<T>& v) { return v[size_t(uniform_int(0, int(v.size()) - 1))]; }

  std::vector<NodeId> ids() const {
    std::vector<NodeId> v;
    for (const auto& [id, n] : g_.nodes()) v.push_back(id);
    return v;
  }
  // Ids that name nothing: 0, the next id, far beyond it, the largest.
  NodeId unknown_id() {
    switch (uniform_int(0, 3)) {
      case 0: return kNoNode;
      case 1: return g_.next_id();
      case 2: return g_.next_id() + NodeId(uniform_int(1, 1000));
      default: return std::numeric_limits<NodeId>::max();
    }
  }
  NodeId random_id() { return chance(0.1) ? unknown_id() : pick(ids()); }
  // Nodes that may hold distance-field children.
  std::vector<NodeId> containers() const {
    std::vector<NodeId> v;
    for (const auto& [id, n] : g_.nodes()) {
      const NodeCategory c = kind_spec(n.kind).category;
      if (c == NodeCategory::kDistanceField || c == NodeCategory::kTransform ||
          c == NodeCategory::kOperator)
        v.push_back(id);
    }
    return v;
  }
  NodeId random_parent() {
    const double r = uniform(0, 1);
    if (r < 0.35) return kNoNode;  // the default parent
    if (r < 0.75) return pick(containers());
    if (r < 0.95) return pick(ids());
    return unknown_id();
  }
  int random_index(NodeId parent) {
    if (chance(0.75)) return -1;
    const Node* p = g_.find(parent);
    const int size = p ? int(p->children.size()) : 3;
    return uniform_int(-2, size + 1);
  }

  // A value for `spec`: in range most of the time, else broken in one of many ways.
  // `*bad` is set when the value is certainly invalid.
  std::vector<float> random_value(const ParamSpec& spec, bool* bad) {
    const int n = component_count(spec.type);
    std::vector<float> v(static_cast<size_t>(n));
    for (float& c : v) {
      switch (spec.type) {
        case ParamType::kInt: c = float(uniform_int(int(spec.min), int(spec.max))); break;
        case ParamType::kBool: c = chance(0.5) ? 1.0f : 0.0f; break;
        default: c = uniform(spec.min, spec.max); break;
      }
    }
    if (chance(0.85)) return v;
    *bad = true;
    float& c = v[size_t(uniform_int(0, n - 1))];
    switch (uniform_int(0, 7)) {
      case 0: c = std::numeric_limits<float>::quiet_NaN(); break;
      case 1: c = std::numeric_limits<float>::infinity(); break;
      case 2: c = -std::numeric_limits<float>::infinity(); break;
      case 3: c = spec.min - 1.0f - std::fabs(spec.min); break;
      case 4: c = spec.max * 2.0f + 1.0f; break;
      case 5: v.push_back(0.5f); break;  // one component too many
      case 6:
        if (spec.type == ParamType::kInt || spec.type == ParamType::kBool) {
          c = 0.5f;  // in range, but neither an integer nor 0/1
        } else if (spec.type == ParamType::kQuat || std::string(spec.name) == "normal") {
          for (float& x : v) x = 0.0f;  // zero quaternion, zero plane normal
        } else {
          v.pop_back();  // one component too few (or none)
        }
        break;
      default:
        v.clear();
        break;
    }
    return v;
  }

  // Up to three distinct parameters of `k`; now and then an unknown or a repeated one.
  ParamList random_params(const KindSpec& k, bool* bad) {
    ParamList list;
    std::vector<size_t> order(k.params.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::shuffle(order.begin(), order.end(), rng_);
    const size_t count = std::min(order.size(), size_t(chance(0.1) ? 0 : uniform_int(1, 3)));
    for (size_t i = 0; i < count; ++i) {
      const ParamSpec& spec = k.params[order[i]];
      list.push_back({spec.name, random_value(spec, bad)});
    }
    if (chance(0.05)) {
      list.push_back({"no_such_param", {1.0f}});
      *bad = true;
    }
    if (!list.empty() && chance(0.04)) {
      list.push_back(list.front());  // given twice
      *bad = true;
    }
    return list;
  }

  std::string random_name(bool* bad) {
    const double r = uniform(0, 1);
    if (r < 0.08) {
      *bad = true;
      return "";
    }
    if (r < 0.14) {
      *bad = true;
      return std::string(size_t(uniform_int(129, 300)), 'n');
    }
    std::string s;
    const int len = uniform_int(1, 24);
    for (int i = 0; i < len; ++i) s.push_back(char(uniform_int(0x20, 0x7e)));
    if (r < 0.22) {
      *bad = true;
      s[size_t(uniform_int(0, len - 1))] = chance(0.5) ? char(uniform_int(0, 0x1f)) : char(0x7f);
    }
    return s;
  }

  // -- edits: each returns its status and sets `must_fail` for certainly invalid input --
  Status add(bool* must_fail, bool* topology);
  Status remove(bool* must_fail, bool* topology);
  Status set_params(bool* must_fail, bool* topology);
  Status rename(bool* must_fail, bool* topology);
  Status move(bool* must_fail, bool* topology);
  Status render(bool* must_fail, bool* topology);

  void check_round_trip(int edit);

  std::mt19937 rng_;
  SceneGraph g_;
  std::optional<std::string> saved_;  // save_scene_json(g_) while it is known
};

Status Fuzzer::add(bool* must_fail, bool* topology) {
  *topology = true;
  AddNodeRequest r;
  const auto& cat = catalogue();
  if (chance(0.03)) {
    r.kind = chance(0.5) ? NodeKind(999) : pick(std::vector<NodeKind>{NodeKind::kRoot, NodeKind::kDistanceField,
                                                                       NodeKind::kLighting});
    *must_fail = true;
  } else {
    r.kind = cat[size_t(uniform_int(3, int(cat.size()) - 1))].kind;  // past the fixed kinds
  }
  const KindSpec* k = find_kind(r.kind);
  r.parent = random_parent();
  r.index = random_index(r.parent == kNoNode ? kDistanceFieldId : r.parent);
  if (chance(0.2)) {
    bool bad_name = false;
    r.name = random_name(&bad_name);
    *must_fail |= bad_name && !r.name.empty();  // an empty name asks for "<Kind> <n>"
  }
  if (k) r.params = random_params(*k, must_fail);
  if (k && k->min_children > 0) {
    // Wrap: mostly children of the new node's parent (the usual, valid case), sometimes
    // random nodes from anywhere (old parents left short, fixed nodes, lights, cycles).
    const NodeId parent = r.parent == kNoNode ? kDistanceFieldId : r.parent;
    const Node* p = g_.find(parent);
    const int count = chance(0.1) ? 0 : uniform_int(1, 3);
    for (int i = 0; i < count; ++i) {
      if (p && !p->children.empty() && chance(0.85))
        r.adopt.push_back(pick(p->children));
      else
        r.adopt.push_back(random_id());
    }
  }
  const Node* parent = g_.find(r.parent == kNoNode ? (k && k->category == NodeCategory::kLight ? kLightingId
                                                                                               : kDistanceFieldId)
                                                   : r.parent);
  if (!parent) *must_fail = true;
  if (parent && k) {
    const NodeCategory pc = kind_spec(parent->kind).category;
    if (pc == NodeCategory::kPrimitive || pc == NodeCategory::kLight) *must_fail = true;
    if ((k->category == NodeCategory::kLight) != (pc == NodeCategory::kLighting)) *must_fail = true;
  }
  for (NodeId c : r.adopt) {
    if (!g_.find(c) || c == kRootId || c == kDistanceFieldId || c == kLightingId) *must_fail = true;
    if (parent && g_.is_ancestor(c, parent->id)) *must_fail = true;  // a cycle
  }
  if (k && int(r.adopt.size()) < k->min_children) *must_fail = true;
  const NodeId expected_id = g_.next_id();
  Result<NodeId> id = g_.add_node(r);
  if (id.ok()) {
    EXPECT_EQ(id.value(), expected_id);
    EXPECT_EQ(g_.next_id(), expected_id + 1);
    const Node* n = g_.find(id.value());
    EXPECT_TRUE(n && n->kind == r.kind && n->children == r.adopt);
  }
  return id.status();
}

Status Fuzzer::remove(bool* must_fail, bool* topology) {
  *topology = true;
  const NodeId id = random_id();
  const bool subtree = chance(0.35);
  const Node* n = g_.find(id);
  if (!n || id == kRootId || id == kDistanceFieldId || id == kLightingId) *must_fail = true;
  if (n && !n->children.empty() && !subtree) *must_fail = true;
  Status s = g_.delete_node(id, subtree);
  if (s.ok()) {
    EXPECT_EQ(g_.find(id), nullptr);
  }
  return s;
}

Status Fuzzer::set_params(bool* must_fail, bool* topology) {
  *topology = false;
  const NodeId id = random_id();
  const Node* n = g_.find(id);
  if (!n) *must_fail = true;
  const KindSpec& k = n ? kind_spec(n->kind) : pick(catalogue());
  ParamList params = random_params(k, must_fail);
  if (params.empty()) *must_fail = true;
  Status s = g_.set_params(id, params);
  if (s.ok()) {
    for (const ParamValue& pv : params) {
      if (k.params[size_t(find_param(k, pv.name))].type == ParamType::kQuat) continue;  // normalized
      EXPECT_EQ(g_.param(id, pv.name), pv.value) << pv.name;
    }
  }
  return s;
}

Status Fuzzer::rename(bool* must_fail, bool* topology) {
  *topology = false;
  const NodeId id = random_id();
  if (!g_.find(id)) *must_fail = true;
  const std::string name = random_name(must_fail);
  Status s = g_.rename(id, name);
  if (s.ok()) {
    EXPECT_EQ(g_.node(id).name, name);
  }
  return s;
}

Status Fuzzer::move(bool* must_fail, bool* topology) {
  *topology = true;
  const NodeId id = random_id();
  NodeId parent = random_parent();
  if (parent == kNoNode && chance(0.8)) parent = kDistanceFieldId;  // 0 is no parent here
  const int index = random_index(parent);
  const Node* n = g_.find(id);
  const Node* p = g_.find(parent);
  if (!n || !p || id == kRootId || id == kDistanceFieldId || id == kLightingId) *must_fail = true;
  if (n && p) {
    if (g_.is_ancestor(id, parent)) *must_fail = true;  // a cycle
    const NodeCategory pc = kind_spec(p->kind).category;
    const NodeCategory nc = kind_spec(n->kind).category;
    if (pc == NodeCategory::kPrimitive || pc == NodeCategory::kLight || pc == NodeCategory::kRoot)
      *must_fail = true;
    if ((nc == NodeCategory::kLight) != (pc == NodeCategory::kLighting)) *must_fail = true;
  }
  Status s = g_.move_node(id, parent, index);
  if (s.ok()) {
    EXPECT_EQ(g_.node(id).parent, parent);
    const std::vector<NodeId>& siblings = g_.node(parent).children;
    if (index >= 0) {
      EXPECT_EQ(siblings.at(size_t(index)), id);  // the position after the move
    } else {
      EXPECT_EQ(siblings.back(), id);
    }
  }
  return s;
}

Status Fuzzer::render(bool* must_fail, bool* topology) {
  *topology = false;
  ParamList settings;
  const auto& specs = render_setting_specs();
  const int count = uniform_int(0, 2);
  if (count == 0) *must_fail = true;
  for (int i = 0; i < count; ++i) {
    if (chance(0.05)) {
      settings.push_back({"fov", {45.0f}});
      *must_fail = true;
      continue;
    }
    const ParamSpec& spec = pick(specs);
    for (const ParamValue& pv : settings)
      if (pv.name == spec.name) *must_fail = true;
    settings.push_back({spec.name, random_value(spec, must_fail)});
  }
  return g_.set_render_settings(settings);
}

void Fuzzer::check_round_trip(int edit) {
  SCOPED_TRACE(testing::Message() << "round trip after edit " << edit);
  const std::string text = save_scene_json(g_);
  Result<SceneGraph> loaded = parse_scene_json(text);
  ASSERT_TRUE(loaded.ok()) << loaded.status().message();
  ASSERT_EQ(save_scene_json(loaded.value()), text);
  // The scene is always something the flattener and evaluator can run.
  const FlatScene flat = flatten_scene(g_);
  const float d = sdf::evaluate_distance(flat.program, glm::vec3(0.5f, 1.0f, -2.0f)).distance;
  ASSERT_FALSE(std::isnan(d));
}

void Fuzzer::run(int edits) {
  for (int e = 0; e < edits; ++e) {
    SCOPED_TRACE(testing::Message() << "edit " << e);
    const SceneGraph before = g_;
    const uint64_t revision = g_.revision();
    const uint64_t topology_revision = g_.topology_revision();
    // Which edit: adds dominate while the scene is small, deletions once it is large.
    const bool large = g_.nodes().size() > kSoftNodeLimit;
    const double r = uniform(0, 1);
    EditKind kind = r < (large ? 0.15 : 0.32)  ? kAdd
                    : r < (large ? 0.45 : 0.42) ? kDelete
                    : r < 0.65                  ? kSetParams
                    : r < 0.73                  ? kRename
                    : r < 0.96                  ? kMove
                                                : kRender;
    bool must_fail = false, topology = false;
    Status s;
    switch (kind) {
      case kAdd: s = add(&must_fail, &topology); break;
      case kDelete: s = remove(&must_fail, &topology); break;
      case kSetParams: s = set_params(&must_fail, &topology); break;
      case kRename: s = rename(&must_fail, &topology); break;
      case kMove: s = move(&must_fail, &topology); break;
      case kRender: s = render(&must_fail, &topology); break;
    }
    const Status inv = g_.check_invariants();
    ASSERT_TRUE(inv.ok()) << "edit kind " << kind << ": " << inv.message();
    if (s.ok()) {
      ++accepted;
      ++accepted_by_kind[kind];
      ASSERT_FALSE(must_fail) << "edit kind " << kind << " broke a rule and was accepted";
      ASSERT_EQ(g_.revision(), revision + 1) << "edit kind " << kind;
      ASSERT_EQ(g_.topology_revision(), topology_revision + (topology ? 1 : 0)) << "edit kind " << kind;
      saved_.reset();
    } else {
      ++rejected;
      ++rejected_by_kind[kind];
      ASSERT_FALSE(s.message().empty());
      ASSERT_EQ(g_.revision(), revision) << s.message();
      ASSERT_EQ(g_.topology_revision(), topology_revision) << s.message();
      if (!saved_) saved_ = save_scene_json(before);
      ASSERT_EQ(save_scene_json(g_), *saved_) << "rejected edit changed the scene: " << s.message();
    }
    if (e % 500 == 499) {
      check_round_trip(e);
      if (testing::Test::HasFatalFailure()) return;
    }
  }
}

TEST(SceneGraphFuzz, RandomEditsKeepEveryInvariant) {
  Fuzzer f(20240607);
  f.run(kEdits);
  ASSERT_FALSE(testing::Test::HasFatalFailure());
  EXPECT_EQ(f.accepted + f.rejected, kEdits);
  EXPECT_GT(f.accepted, 1000);
  EXPECT_GT(f.rejected, 1000);
  // Every kind of edit was exercised both ways.
  const char* names[6] = {"add", "delete", "set_params", "rename", "move", "render"};
  for (int k = 0; k < 6; ++k) {
    EXPECT_GT(f.accepted_by_kind[k], 20) << names[k];
    EXPECT_GT(f.rejected_by_kind[k], 20) << names[k];
  }
}

}  // namespace
}  // namespace dfm::scene
