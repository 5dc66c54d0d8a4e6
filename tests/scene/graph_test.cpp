// The scene graph's edits (§5.4): structure, names, ids, revisions, and every rule an
// edit can break. A rejected edit must return the right error code with a message that
// names the rule or parameter, and leave the scene byte for byte as it was
// (DESIGN.md "Scene semantics").
#include <cmath>
#include <random>
#include <utility>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "scene/graph.h"
#include "scene/serialization.h"

namespace dfm::scene {
namespace {

const float kNaN = std::nanf("");
const float kInf = INFINITY;

const char* code_name(ErrorCode c) {
  switch (c) {
    case ErrorCode::kInvalidArgument: return "kInvalidArgument";
    case ErrorCode::kNotFound: return "kNotFound";
    case ErrorCode::kFailedPrecondition: return "kFailedPrecondition";
  }
  return "?";
}

Status status_of(const Status& s) { return s; }
Status status_of(const Result<NodeId>& r) { return r.status(); }

// Runs `edit`, which must be rejected with `code` and a message containing `needle`, and
// checks that the scene is exactly what it was: same file text (nodes, values, names,
// name counters, next id), same revisions, invariants intact.
template <typename Edit>
::testing::AssertionResult rejected(SceneGraph& g, ErrorCode code,
                                    const std::vector<std::string>& needles, Edit&& edit) {
  const std::string before = save_scene_json(g);
  const uint64_t revision = g.revision();
  const uint64_t topology = g.topology_revision();
  const Status s = status_of(edit());
  if (s.ok()) return ::testing::AssertionFailure() << "the edit was accepted";
  if (s.code() != code)
    return ::testing::AssertionFailure() << "code " << code_name(s.code()) << ", expected "
                                         << code_name(code) << " (" << s.message() << ")";
  for (const std::string& needle : needles)
    if (s.message().find(needle) == std::string::npos)
      return ::testing::AssertionFailure() << "message \"" << s.message()
                                           << "\" does not name \"" << needle << "\"";
  if (save_scene_json(g) != before)
    return ::testing::AssertionFailure() << "the rejected edit (" << s.message()
                                         << ") changed the scene";
  if (g.revision() != revision || g.topology_revision() != topology)
    return ::testing::AssertionFailure() << "the rejected edit changed the revision";
  const Status inv = g.check_invariants();
  if (!inv.ok()) return ::testing::AssertionFailure() << "invariants broken: " << inv.message();
  return ::testing::AssertionSuccess();
}

template <typename Edit>
::testing::AssertionResult rejected(SceneGraph& g, ErrorCode code, const std::string& needle,
                                    Edit&& edit) {
  return rejected(g, code, std::vector<std::string>{needle}, std::forward<Edit>(edit));
}

AddNodeRequest request(NodeKind kind, NodeId parent = kNoNode, ParamList params = {},
                       std::vector<NodeId> adopt = {}) {
  AddNodeRequest r;
  r.kind = kind;
  r.parent = parent;
  r.params = std::move(params);
  r.adopt = std::move(adopt);
  return r;
}

NodeId must_add(SceneGraph& g, const AddNodeRequest& r) {
  Result<NodeId> id = g.add_node(r);
  EXPECT_TRUE(id.ok()) << (id.ok() ? "" : id.status().message());
  return id.ok() ? id.value() : kNoNode;
}

const std::vector<NodeId>& children(const SceneGraph& g, NodeId id) { return g.node(id).children; }

// ---------------------------------------------------------------------------------------
// Structure, names, ids, revisions.

TEST(SceneGraph, FreshSceneHoldsRootDistanceFieldAndLighting) {
  SceneGraph g;
  ASSERT_EQ(g.nodes().size(), 3u);
  const Node& root = g.node(kRootId);
  EXPECT_EQ(root.id, 1u);
  EXPECT_EQ(root.kind, NodeKind::kRoot);
  EXPECT_EQ(root.parent, kNoNode);
  EXPECT_EQ(root.children, (std::vector<NodeId>{2, 3}));
  const Node& field = g.node(2);
  EXPECT_EQ(field.kind, NodeKind::kDistanceField);
  EXPECT_EQ(field.name, "Distance Field");
  EXPECT_EQ(field.parent, 1u);
  EXPECT_TRUE(field.children.empty());
  const Node& lighting = g.node(3);
  EXPECT_EQ(lighting.kind, NodeKind::kLighting);
  EXPECT_EQ(lighting.name, "Lighting");
  EXPECT_EQ(lighting.parent, 1u);
  EXPECT_TRUE(lighting.children.empty());
  EXPECT_EQ(lighting.values, default_values(kind_spec(NodeKind::kLighting)));
  EXPECT_EQ(g.next_id(), kFirstUserId);
  EXPECT_TRUE(g.name_counters().empty());
  EXPECT_EQ(g.render_values().size(), render_setting_specs().size());
  for (size_t i = 0; i < render_setting_specs().size(); ++i)
    EXPECT_EQ(g.render_values()[i], render_setting_specs()[i].value[0]);
  EXPECT_EQ(g.find(kNoNode), nullptr);
  EXPECT_EQ(g.find(4), nullptr);
  EXPECT_TRUE(g.check_invariants().ok());
}

TEST(SceneGraph, AutomaticNamesCountPerKind) {
  SceneGraph g;
  const NodeId s1 = must_add(g, request(NodeKind::kSphere));
  const NodeId s2 = must_add(g, request(NodeKind::kSphere));
  const NodeId b1 = must_add(g, request(NodeKind::kBox));
  const NodeId s3 = must_add(g, request(NodeKind::kSphere));
  const NodeId t1 = must_add(g, request(NodeKind::kRigidTransform, kNoNode, {}, {b1}));
  const NodeId l1 = must_add(g, request(NodeKind::kPointLight));
  EXPECT_EQ(g.node(s1).name, "Sphere 1");
  EXPECT_EQ(g.node(s2).name, "Sphere 2");
  EXPECT_EQ(g.node(b1).name, "Box 1");  // a box after two spheres starts its own count
  EXPECT_EQ(g.node(s3).name, "Sphere 3");
  EXPECT_EQ(g.node(t1).name, "Transform 1");
  EXPECT_EQ(g.node(l1).name, "Point Light 1");
  // Deleting a sphere does not hand its number out again.
  ASSERT_TRUE(g.delete_node(s3, false).ok());
  EXPECT_EQ(g.node(must_add(g, request(NodeKind::kSphere))).name, "Sphere 4");
  AddNodeRequest named = request(NodeKind::kSphere);
  named.name = "Ball";
  EXPECT_EQ(g.node(must_add(g, named)).name, "Ball");
}

TEST(SceneGraph, IdsAreStableAndNeverReused) {
  SceneGraph g;
  const NodeId a = must_add(g, request(NodeKind::kSphere));
  const NodeId b = must_add(g, request(NodeKind::kBox));
  const NodeId c = must_add(g, request(NodeKind::kTorus));
  EXPECT_EQ(a, 4u);
  EXPECT_EQ(b, 5u);
  EXPECT_EQ(c, 6u);
  // Deleting the newest node must not give its id to the next one.
  ASSERT_TRUE(g.delete_node(c, false).ok());
  const NodeId d = must_add(g, request(NodeKind::kCone));
  EXPECT_EQ(d, 7u);
  EXPECT_EQ(g.find(c), nullptr);
  ASSERT_TRUE(g.delete_node(a, false).ok());
  const NodeId e = must_add(g, request(NodeKind::kSphere));
  EXPECT_EQ(e, 8u);
  // Moving, wrapping and renaming keep a node's id.
  const NodeId t = must_add(g, request(NodeKind::kRigidTransform, kNoNode, {}, {b}));
  ASSERT_TRUE(g.rename(b, "Kept").ok());
  ASSERT_TRUE(g.move_node(d, t, 0).ok());
  EXPECT_EQ(g.node(b).kind, NodeKind::kBox);
  EXPECT_EQ(g.node(b).name, "Kept");
  EXPECT_EQ(g.node(b).parent, t);
  EXPECT_EQ(g.node(d).kind, NodeKind::kCone);
  EXPECT_EQ(children(g, t), (std::vector<NodeId>{d, b}));
  EXPECT_EQ(g.next_id(), t + 1);
}

TEST(SceneGraph, RevisionGrowsByOnePerAcceptedEdit) {
  SceneGraph g;
  uint64_t r = g.revision();
  uint64_t t = g.topology_revision();
  auto step = [&](bool topology) {
    EXPECT_EQ(g.revision(), r + 1);
    EXPECT_EQ(g.topology_revision(), t + (topology ? 1 : 0));
    r = g.revision();
    t = g.topology_revision();
  };
  const NodeId s = must_add(g, request(NodeKind::kSphere));
  step(true);
  const NodeId b = must_add(g, request(NodeKind::kBox));
  step(true);
  ASSERT_TRUE(g.set_params(s, {{"radius", {2.0f}}, {"color", {0.1f, 0.2f, 0.3f}}}).ok());
  step(false);  // parameters never change the shader (flatten.h)
  ASSERT_TRUE(g.rename(s, "Big").ok());
  step(false);
  ASSERT_TRUE(g.set_render_settings({{"epsilon", {1e-4f}}}).ok());
  step(false);
  ASSERT_TRUE(g.set_params(kLightingId, {{"specular_exponent", {8.0f}}}).ok());
  step(false);
  ASSERT_TRUE(g.move_node(b, kDistanceFieldId, 0).ok());  // reorder only
  step(true);
  const NodeId u = must_add(g, request(NodeKind::kUnion, kNoNode, {}, {s, b}));
  step(true);
  ASSERT_TRUE(g.delete_node(u, true).ok());  // a subtree of three is still one edit
  step(true);
  EXPECT_EQ(g.nodes().size(), 3u);
}

TEST(SceneGraph, LightsDefaultUnderLighting) {
  SceneGraph g;
  const NodeId l = must_add(g, request(NodeKind::kPointLight));
  EXPECT_EQ(g.node(l).parent, kLightingId);
  EXPECT_EQ(children(g, kLightingId), (std::vector<NodeId>{l}));
  const NodeId s = must_add(g, request(NodeKind::kSphere));
  EXPECT_EQ(g.node(s).parent, kDistanceFieldId);
  const NodeId l2 = must_add(g, request(NodeKind::kPointLight, kLightingId));
  EXPECT_EQ(children(g, kLightingId), (std::vector<NodeId>{l, l2}));
  EXPECT_EQ(children(g, kDistanceFieldId), std::vector<NodeId>{s});
}

TEST(SceneGraph, AddTakesParametersAndDefaults) {
  SceneGraph g;
  const NodeId b = must_add(g, request(NodeKind::kBox, kNoNode,
                                       {{"size", {2.0f, 0.5f, 1.0f}}, {"exact", {0.0f}}}));
  EXPECT_EQ(g.param(b, "size"), (std::vector<float>{2.0f, 0.5f, 1.0f}));
  EXPECT_EQ(g.param(b, "exact"), (std::vector<float>{0.0f}));
  // Parameters not given keep their catalogue defaults.
  const KindSpec& box = kind_spec(NodeKind::kBox);
  const ParamSpec& color = box.params[size_t(find_param(box, "color"))];
  EXPECT_EQ(g.param(b, "color"), (std::vector<float>{color.value[0], color.value[1], color.value[2]}));
  EXPECT_TRUE(g.param(b, "radius").empty());
  EXPECT_TRUE(g.param(999, "size").empty());
}

TEST(SceneGraph, QuaternionsAreNormalizedOnSet) {
  SceneGraph g;
  const NodeId s = must_add(g, request(NodeKind::kSphere));
  const NodeId t = must_add(g, request(NodeKind::kRigidTransform, kNoNode,
                                       {{"rotation", {1.0f, 1.0f, 1.0f, 1.0f}}}, {s}));
  std::vector<float> q = g.param(t, "rotation");
  ASSERT_EQ(q.size(), 4u);
  for (float c : q) EXPECT_NEAR(c, 0.5f, 1e-6f);
  ASSERT_TRUE(g.set_params(t, {{"rotation", {0.0f, 0.0f, 1.0f, 1.0f}}}).ok());
  q = g.param(t, "rotation");
  const float h = std::sqrt(0.5f);
  EXPECT_NEAR(q[0], 0.0f, 1e-7f);
  EXPECT_NEAR(q[1], 0.0f, 1e-7f);
  EXPECT_NEAR(q[2], h, 1e-6f);
  EXPECT_NEAR(q[3], h, 1e-6f);
  // Setting the stored (unit) value again changes nothing, bit for bit: normalization
  // is idempotent, so files and repeated edits do not drift.
  const std::vector<float> stored = g.param(t, "rotation");
  ASSERT_TRUE(g.set_params(t, {{"rotation", stored}}).ok());
  EXPECT_EQ(g.param(t, "rotation"), stored);
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  for (int i = 0; i < 200; ++i) {
    ASSERT_TRUE(g.set_params(t, {{"rotation", {u(rng), u(rng), u(rng), u(rng)}}}).ok());
    const std::vector<float> once = g.param(t, "rotation");
    ASSERT_TRUE(g.set_params(t, {{"rotation", once}}).ok());
    ASSERT_EQ(g.param(t, "rotation"), once) << i;
  }
  // A tiny but non-zero quaternion is a direction and normalizes too.
  ASSERT_TRUE(g.set_params(t, {{"rotation", {0.0f, -0.001f, 0.0f, 0.0f}}}).ok());
  q = g.param(t, "rotation");
  EXPECT_NEAR(q[1], -1.0f, 1e-6f);
  EXPECT_NEAR(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3], 1.0f, 1e-6f);
  EXPECT_TRUE(g.check_invariants().ok());
}

// ---------------------------------------------------------------------------------------
// A populated scene for the rule tests:
//
//   Distance Field
//     s1 sphere, b1 box,
//     t  rigid_transform { s2 sphere, u union { s3 sphere, cy cylinder } },
//     d  difference { s4 sphere, s5 sphere },
//     p  plane,
//     t1 uniform_scale { to torus }            (a transform with exactly one child)
//   Lighting
//     l1 point_light, l2 point_light
class Populated : public ::testing::Test {
 protected:
  void SetUp() override {
    s1 = must_add(g, request(NodeKind::kSphere));
    b1 = must_add(g, request(NodeKind::kBox));
    s2 = must_add(g, request(NodeKind::kSphere));
    s3 = must_add(g, request(NodeKind::kSphere));
    cy = must_add(g, request(NodeKind::kCylinder));
    u = must_add(g, request(NodeKind::kUnion, kNoNode, {}, {s3, cy}));
    t = must_add(g, request(NodeKind::kRigidTransform, kNoNode, {}, {s2, u}));
    s4 = must_add(g, request(NodeKind::kSphere));
    s5 = must_add(g, request(NodeKind::kSphere));
    d = must_add(g, request(NodeKind::kDifference, kNoNode, {}, {s4, s5}));
    p = must_add(g, request(NodeKind::kPlane));
    to = must_add(g, request(NodeKind::kTorus));
    t1 = must_add(g, request(NodeKind::kUniformScale, kNoNode, {}, {to}));
    l1 = must_add(g, request(NodeKind::kPointLight));
    l2 = must_add(g, request(NodeKind::kPointLight));
    ASSERT_EQ(children(g, kDistanceFieldId), (std::vector<NodeId>{s1, b1, t, d, p, t1}));
    ASSERT_EQ(children(g, t), (std::vector<NodeId>{s2, u}));
    ASSERT_EQ(children(g, u), (std::vector<NodeId>{s3, cy}));
    ASSERT_TRUE(g.check_invariants().ok());
  }

  // Adds kind with `params`, wrapping a fresh sphere when the kind needs a child.
  Result<NodeId> add_with(NodeKind kind, ParamList params) {
    AddNodeRequest r = request(kind, kNoNode, std::move(params));
    if (kind_spec(kind).min_children > 0) r.adopt = {s1};
    return g.add_node(r);
  }
  NodeId node_of(NodeKind kind) {
    switch (kind) {
      case NodeKind::kSphere: return s1;
      case NodeKind::kBox: return b1;
      case NodeKind::kCylinder: return cy;
      case NodeKind::kTorus: return to;
      case NodeKind::kPlane: return p;
      case NodeKind::kRigidTransform: return t;
      case NodeKind::kUniformScale: return t1;
      case NodeKind::kPointLight: return l1;
      case NodeKind::kLighting: return kLightingId;
      default: {
        // A new node of this kind, wrapping a fresh sphere if it needs a child.
        AddNodeRequest r = request(kind);
        if (kind_spec(kind).min_children > 0) r.adopt = {must_add(g, request(NodeKind::kSphere))};
        return must_add(g, r);
      }
    }
  }

  SceneGraph g;
  NodeId s1{}, b1{}, s2{}, s3{}, cy{}, u{}, t{}, s4{}, s5{}, d{}, p{}, to{}, t1{}, l1{}, l2{};
};

struct BadValue {
  NodeKind kind;
  ParamList params;
  const char* needle;          // what the message must name
  const char* also = nullptr;  // and, where given, this too
  std::vector<std::string> needles() const {
    return also ? std::vector<std::string>{needle, also} : std::vector<std::string>{needle};
  }
};

// Every kind of malformed value, on parameters of every type.
std::vector<BadValue> bad_values() {
  using K = NodeKind;
  return {
      {K::kSphere, {{"radius", {kNaN}}}, "radius is NaN"},
      {K::kSphere, {{"radius", {kInf}}}, "radius is infinite"},
      {K::kSphere, {{"radius", {-kInf}}}, "radius is infinite"},
      {K::kSphere, {{"radius", {-1.0f}}}, "radius must be in [", ", 10000], got -1"},
      {K::kSphere, {{"radius", {2e4f}}}, "radius must be in [", "got 20000"},
      {K::kSphere, {{"radius", {0.0f}}}, "radius must be in"},
      {K::kSphere, {{"radius", {1e5f}}}, "radius must be in"},
      {K::kSphere, {{"radius", {}}}, "radius must have 1 component"},
      {K::kSphere, {{"radius", {1.0f, 2.0f}}}, "radius must have 1 component"},
      {K::kSphere, {{"color", {1.0f, 0.0f}}}, "color must have 3 components"},
      {K::kSphere, {{"color", {1.0f, 0.0f, 0.0f, 0.0f}}}, "color must have 3 components"},
      {K::kSphere, {{"color", {0.5f, kNaN, 0.5f}}}, "color is NaN"},
      {K::kSphere, {{"color", {1.5f, 0.0f, 0.0f}}}, "color must be in [0, 1]"},
      {K::kSphere, {{"diameter", {1.0f}}}, "no parameter 'diameter'"},
      {K::kSphere, {{"radius", {1.0f}}, {"radius", {2.0f}}}, "'radius' given twice"},
      // One good parameter and one bad: none of them may be applied.
      {K::kSphere, {{"radius", {2.0f}}, {"color", {0.0f, 0.0f, -0.5f}}}, "color must be in"},
      {K::kBox, {{"size", {1.0f, -1.0f, 1.0f}}}, "size must be in"},
      {K::kBox, {{"size", {1.0f, 1.0f, kInf}}}, "size is infinite"},
      {K::kBox, {{"exact", {0.5f}}}, "exact must be 0 or 1, got 0.5"},
      {K::kBox, {{"exact", {2.0f}}}, "exact must be in"},
      {K::kCylinder, {{"height", {-kInf}}}, "height is infinite"},
      {K::kTorus, {{"inner_radius", {kNaN}}}, "inner_radius is NaN"},
      {K::kPlane, {{"normal", {0.0f, 0.0f, 0.0f}}}, "normal must not be zero"},
      {K::kPlane, {{"normal", {0.0f, 2.0f, 0.0f}}}, "normal must be in [-1, 1]"},
      {K::kPlane, {{"offset", {2e6f}}}, "offset must be in"},
      {K::kRigidTransform, {{"rotation", {0.0f, 0.0f, 0.0f, 0.0f}}}, "rotation must not be a zero quaternion"},
      {K::kRigidTransform, {{"rotation", {0.0f, 0.0f, 1.0f}}}, "rotation must have 4 components"},
      {K::kRigidTransform, {{"translation", {0.0f, kNaN, 0.0f}}}, "translation is NaN"},
      {K::kRigidTransform, {{"scale", {2.0f}}}, "no parameter 'scale'"},
      {K::kUniformScale, {{"factor", {0.0f}}}, "factor must be in"},
      {K::kScale, {{"factors", {1.0f, 0.0f, 1.0f}}}, "factors must be in"},
      {K::kUnion, {{"radius", {1.0f}}}, "no parameter 'radius'"},
      {K::kPointLight, {{"shadow", {1.5f}}}, "shadow must be an integer, got 1.5"},
      {K::kPointLight, {{"shadow", {3.0f}}}, "shadow must be in [0, 2]"},
      {K::kPointLight, {{"intensity", {-0.1f}}}, "intensity must be in"},
      {K::kPointLight, {{"position", {0.0f, -kInf, 0.0f}}}, "position is infinite"},
  };
}

TEST_F(Populated, AddRejectsEveryBadValue) {
  for (const BadValue& b : bad_values()) {
    SCOPED_TRACE(std::string(kind_spec(b.kind).name) + ": " + b.needle);
    EXPECT_TRUE(rejected(g, ErrorCode::kInvalidArgument, b.needles(),
                         [&] { return add_with(b.kind, b.params); }));
  }
}

TEST_F(Populated, SetParamsRejectsEveryBadValue) {
  for (const BadValue& b : bad_values()) {
    SCOPED_TRACE(std::string(kind_spec(b.kind).name) + ": " + b.needle);
    const NodeId id = node_of(b.kind);
    EXPECT_TRUE(rejected(g, ErrorCode::kInvalidArgument, b.needles(),
                         [&] { return g.set_params(id, b.params); }));
  }
  EXPECT_TRUE(rejected(g, ErrorCode::kInvalidArgument, "specular_exponent must be in",
                       [&] { return g.set_params(kLightingId, {{"specular_exponent", {0.0f}}}); }));
  EXPECT_TRUE(rejected(g, ErrorCode::kInvalidArgument, "ambient is NaN",
                       [&] { return g.set_params(kLightingId, {{"ambient", {kNaN, 0, 0}}}); }));
  EXPECT_TRUE(rejected(g, ErrorCode::kInvalidArgument, "no parameter 'radius'",
                       [&] { return g.set_params(kRootId, {{"radius", {1.0f}}}); }));
  EXPECT_TRUE(rejected(g, ErrorCode::kInvalidArgument, "no parameters given",
                       [&] { return g.set_params(s1, {}); }));
  EXPECT_TRUE(rejected(g, ErrorCode::kNotFound, "node id 999 does not exist",
                       [&] { return g.set_params(999, {{"radius", {1.0f}}}); }));
  EXPECT_TRUE(rejected(g, ErrorCode::kNotFound, "does not exist",
                       [&] { return g.set_params(kNoNode, {{"radius", {1.0f}}}); }));
}

TEST_F(Populated, SetParamsAppliesAllOrNothing) {
  ASSERT_TRUE(g.set_params(s1, {{"radius", {2.5f}}, {"color", {0.1f, 0.2f, 0.3f}}}).ok());
  EXPECT_EQ(g.param(s1, "radius"), std::vector<float>{2.5f});
  EXPECT_EQ(g.param(s1, "color"), (std::vector<float>{0.1f, 0.2f, 0.3f}));
  // The range is inclusive at both ends.
  ASSERT_TRUE(g.set_params(s1, {{"radius", {1e-4f}}}).ok());
  ASSERT_TRUE(g.set_params(s1, {{"radius", {1e4f}}}).ok());
  ASSERT_TRUE(g.set_params(l1, {{"shadow", {0.0f}}}).ok());
  ASSERT_TRUE(g.set_params(b1, {{"exact", {0.0f}}}).ok());
  EXPECT_EQ(g.param(b1, "exact"), std::vector<float>{0.0f});
  EXPECT_TRUE(g.check_invariants().ok());
}

TEST_F(Populated, AddRejectsBadPlacement) {
  using K = NodeKind;
  using E = ErrorCode;
  EXPECT_TRUE(rejected(g, E::kNotFound, "parent id 999 does not exist",
                       [&] { return g.add_node(request(K::kSphere, 999)); }));
  EXPECT_TRUE(rejected(g, E::kFailedPrecondition, "primitives are leaves",
                       [&] { return g.add_node(request(K::kSphere, s1)); }));
  EXPECT_TRUE(rejected(g, E::kFailedPrecondition, "primitives are leaves",
                       [&] { return g.add_node(request(K::kUnion, p, {}, {s5})); }));
  EXPECT_TRUE(rejected(g, E::kFailedPrecondition, "lights are leaves",
                       [&] { return g.add_node(request(K::kPointLight, l1)); }));
  EXPECT_TRUE(rejected(g, E::kFailedPrecondition, "lights may only be children of \"Lighting\"",
                       [&] { return g.add_node(request(K::kPointLight, kDistanceFieldId)); }));
  EXPECT_TRUE(rejected(g, E::kFailedPrecondition, "lights may only be children of \"Lighting\"",
                       [&] { return g.add_node(request(K::kPointLight, u)); }));
  EXPECT_TRUE(rejected(g, E::kFailedPrecondition, "only lights and materials may be children of \"Lighting\"",
                       [&] { return g.add_node(request(K::kSphere, kLightingId)); }));
  EXPECT_TRUE(rejected(g, E::kFailedPrecondition, "only lights and materials may be children of \"Lighting\"",
                       [&] { return g.add_node(request(K::kRigidTransform, kLightingId, {}, {l1})); }));
  EXPECT_TRUE(rejected(g, E::kFailedPrecondition, "the root holds only",
                       [&] { return g.add_node(request(K::kSphere, kRootId)); }));
  for (K fixed : {K::kRoot, K::kDistanceField, K::kLighting})
    EXPECT_TRUE(rejected(g, E::kInvalidArgument, "cannot be added",
                         [&] { return g.add_node(request(fixed)); }));
  EXPECT_TRUE(rejected(g, E::kInvalidArgument, "unknown node kind 999",
                       [&] { return g.add_node(request(NodeKind(999))); }));
}

TEST_F(Populated, OperatorsAndTransformsNeedTheirChildren) {
  using K = NodeKind;
  using E = ErrorCode;
  // Without `adopt` a new transform or operator would be born breaking its own rule.
  EXPECT_TRUE(rejected(g, E::kFailedPrecondition, "needs at least 1 child",
                       [&] { return g.add_node(request(K::kRigidTransform)); }));
  EXPECT_TRUE(rejected(g, E::kFailedPrecondition, "needs at least 1 child",
                       [&] { return g.add_node(request(K::kUniformScale)); }));
  EXPECT_TRUE(rejected(g, E::kFailedPrecondition, "needs at least 1 child",
                       [&] { return g.add_node(request(K::kScale)); }));
  EXPECT_TRUE(rejected(g, E::kFailedPrecondition, "needs at least 1 child",
                       [&] { return g.add_node(request(K::kUnion)); }));
  EXPECT_TRUE(rejected(g, E::kFailedPrecondition, "needs at least 2 children",
                       [&] { return g.add_node(request(K::kDifference)); }));
  EXPECT_TRUE(rejected(g, E::kFailedPrecondition, "needs at least 2 children",
                       [&] { return g.add_node(request(K::kDifference, kNoNode, {}, {s1})); }));
  EXPECT_TRUE(rejected(g, E::kFailedPrecondition, "needs at least 2 children",
                       [&] { return g.add_node(request(K::kIntersection, kNoNode, {}, {s1})); }));
  // A transform under a difference, wrapping nothing: the difference still has 2, but the
  // transform would have none.
  EXPECT_TRUE(rejected(g, E::kFailedPrecondition, "needs at least 1 child",
                       [&] { return g.add_node(request(K::kRigidTransform, d)); }));
  // Wrapping takes children away from their old parent, which must keep its own rule.
  EXPECT_TRUE(rejected(g, E::kFailedPrecondition, "needs at least 2 children",
                       [&] { return g.add_node(request(K::kRigidTransform, kDistanceFieldId, {}, {s4})); }));
  EXPECT_TRUE(rejected(g, E::kFailedPrecondition, "needs at least 1 child",
                       [&] { return g.add_node(request(K::kUnion, kDistanceFieldId, {}, {s2, u})); }));
  EXPECT_TRUE(rejected(g, E::kFailedPrecondition, "needs at least 1 child",
                       [&] { return g.add_node(request(K::kUnion, kDistanceFieldId, {}, {to})); }));
  // The same wraps that keep every rule are accepted.
  EXPECT_TRUE(g.add_node(request(K::kIntersection, kNoNode, {}, {s1, b1})).ok());
  EXPECT_TRUE(g.add_node(request(K::kRigidTransform, d, {}, {s5})).ok());
  EXPECT_TRUE(g.check_invariants().ok());
}

TEST_F(Populated, AdoptRejectsBadChildren) {
  using K = NodeKind;
  using E = ErrorCode;
  EXPECT_TRUE(rejected(g, E::kNotFound, "node id 999 to wrap does not exist",
                       [&] { return g.add_node(request(K::kUnion, kDistanceFieldId, {}, {s1, 999})); }));
  for (NodeId fixed : {kRootId, kDistanceFieldId, kLightingId})
    EXPECT_TRUE(rejected(g, E::kFailedPrecondition, "cannot be wrapped",
                         [&] { return g.add_node(request(K::kUnion, kDistanceFieldId, {}, {fixed})); }));
  EXPECT_TRUE(rejected(g, E::kInvalidArgument, "is listed twice",
                       [&] { return g.add_node(request(K::kUnion, kDistanceFieldId, {}, {s1, s1})); }));
  EXPECT_TRUE(rejected(g, E::kFailedPrecondition, "lights may only be children of \"Lighting\"",
                       [&] { return g.add_node(request(K::kUnion, kDistanceFieldId, {}, {l1})); }));
  // The new node's parent inside the subtree being wrapped: a cycle.
  EXPECT_TRUE(rejected(g, E::kFailedPrecondition, "cycle",
                       [&] { return g.add_node(request(K::kUnion, u, {}, {t})); }));
  EXPECT_TRUE(rejected(g, E::kFailedPrecondition, "cycle",
                       [&] { return g.add_node(request(K::kUnion, t, {}, {t})); }));
}

TEST_F(Populated, AddRejectsBadIndexAndName) {
  using K = NodeKind;
  using E = ErrorCode;
  const int n = int(children(g, kDistanceFieldId).size());
  auto at = [&](int index) {
    AddNodeRequest r = request(K::kSphere);
    r.index = index;
    return r;
  };
  EXPECT_TRUE(rejected(g, E::kInvalidArgument, "index 7 is out of range [0, 6]",
                       [&] { return g.add_node(at(n + 1)); }));
  EXPECT_TRUE(rejected(g, E::kInvalidArgument, "index -2 is out of range",
                       [&] { return g.add_node(at(-2)); }));
  auto named = [&](std::string name) {
    AddNodeRequest r = request(K::kSphere);
    r.name = std::move(name);
    return r;
  };
  EXPECT_TRUE(rejected(g, E::kInvalidArgument, "longer than 128 bytes",
                       [&] { return g.add_node(named(std::string(129, 'x'))); }));
  for (const char* bad : {"a\nb", "tab\there", "del\x7f", "\x01", "bell\a"})
    EXPECT_TRUE(rejected(g, E::kInvalidArgument, "control character",
                         [&] { return g.add_node(named(bad)); }));
  // The limits themselves are accepted: an index equal to the count appends, 128 bytes fit.
  const NodeId last = must_add(g, at(n));
  EXPECT_EQ(children(g, kDistanceFieldId).back(), last);
  const NodeId first = must_add(g, at(0));
  EXPECT_EQ(children(g, kDistanceFieldId).front(), first);
  EXPECT_EQ(g.node(must_add(g, named(std::string(128, 'x')))).name.size(), 128u);
  EXPECT_EQ(g.node(must_add(g, named("Kugel \xc3\xbc"))).name, "Kugel \xc3\xbc");  // UTF-8
}

TEST_F(Populated, DeleteRejectsUnknownFixedAndRuleBreaking) {
  using E = ErrorCode;
  EXPECT_TRUE(rejected(g, E::kNotFound, "node id 999 does not exist",
                       [&] { return g.delete_node(999, false); }));
  EXPECT_TRUE(rejected(g, E::kNotFound, "does not exist", [&] { return g.delete_node(kNoNode, true); }));
  for (NodeId fixed : {kRootId, kDistanceFieldId, kLightingId})
    for (bool subtree : {false, true})
      EXPECT_TRUE(rejected(g, E::kFailedPrecondition, "cannot be deleted",
                           [&] { return g.delete_node(fixed, subtree); }));
  EXPECT_TRUE(rejected(g, E::kFailedPrecondition, "has 2 children: delete the whole subtree",
                       [&] { return g.delete_node(t, false); }));
  EXPECT_TRUE(rejected(g, E::kFailedPrecondition, "subtree", [&] { return g.delete_node(u, false); }));
  // A difference keeps its two operands; a transform its one child.
  EXPECT_TRUE(rejected(g, E::kFailedPrecondition, "needs at least 2 children",
                       [&] { return g.delete_node(s4, false); }));
  EXPECT_TRUE(rejected(g, E::kFailedPrecondition, "needs at least 1 child",
                       [&] { return g.delete_node(to, false); }));
}

TEST_F(Populated, DeleteSubtreeRemovesEverythingBelow) {
  const size_t before = g.nodes().size();
  ASSERT_TRUE(g.delete_node(t, true).ok());
  for (NodeId gone : {t, s2, u, s3, cy}) EXPECT_EQ(g.find(gone), nullptr) << gone;
  EXPECT_EQ(g.nodes().size(), before - 5);
  EXPECT_EQ(children(g, kDistanceFieldId), (std::vector<NodeId>{s1, b1, d, p, t1}));
  EXPECT_TRUE(g.check_invariants().ok());
  // Leaves and lights go without the flag; a whole difference with it.
  ASSERT_TRUE(g.delete_node(s1, false).ok());
  ASSERT_TRUE(g.delete_node(l1, false).ok());
  ASSERT_TRUE(g.delete_node(d, true).ok());
  EXPECT_EQ(children(g, kDistanceFieldId), (std::vector<NodeId>{b1, p, t1}));
  EXPECT_EQ(children(g, kLightingId), (std::vector<NodeId>{l2}));
  EXPECT_EQ(g.find(s4), nullptr);
  EXPECT_EQ(g.find(s5), nullptr);
  EXPECT_TRUE(g.check_invariants().ok());
  // A difference with three operands may lose one.
  const NodeId a = must_add(g, request(NodeKind::kSphere));
  const NodeId b = must_add(g, request(NodeKind::kSphere));
  const NodeId c = must_add(g, request(NodeKind::kSphere));
  const NodeId d3 = must_add(g, request(NodeKind::kDifference, kNoNode, {}, {a, b, c}));
  ASSERT_TRUE(g.delete_node(b, false).ok());
  EXPECT_EQ(children(g, d3), (std::vector<NodeId>{a, c}));
}

TEST_F(Populated, RenameRejectsBadNames) {
  using E = ErrorCode;
  EXPECT_TRUE(rejected(g, E::kNotFound, "node id 999 does not exist", [&] { return g.rename(999, "x"); }));
  EXPECT_TRUE(rejected(g, E::kInvalidArgument, "must not be empty", [&] { return g.rename(s1, ""); }));
  EXPECT_TRUE(rejected(g, E::kInvalidArgument, "longer than 128 bytes",
                       [&] { return g.rename(s1, std::string(129, 'a')); }));
  for (const char* bad : {"a\nb", "x\ty", "\x7f", "\x1f", "cr\r"})
    EXPECT_TRUE(rejected(g, E::kInvalidArgument, "control character", [&] { return g.rename(s1, bad); }));
  EXPECT_TRUE(rejected(g, E::kInvalidArgument, "control character",
                       [&] { return g.rename(s1, std::string("nul\0byte", 8)); }));
  ASSERT_TRUE(g.rename(s1, std::string(128, 'a')).ok());
  EXPECT_EQ(g.node(s1).name, std::string(128, 'a'));
  ASSERT_TRUE(g.rename(l1, "Sonne \xe2\x98\x80").ok());
  EXPECT_EQ(g.node(l1).name, "Sonne \xe2\x98\x80");
}

TEST_F(Populated, MoveRejectsBadTargets) {
  using E = ErrorCode;
  EXPECT_TRUE(rejected(g, E::kNotFound, "node id 999 does not exist",
                       [&] { return g.move_node(999, kDistanceFieldId, -1); }));
  EXPECT_TRUE(rejected(g, E::kNotFound, "parent id 999 does not exist",
                       [&] { return g.move_node(s1, 999, -1); }));
  EXPECT_TRUE(rejected(g, E::kNotFound, "parent id 0 does not exist",
                       [&] { return g.move_node(s1, kNoNode, -1); }));
  for (NodeId fixed : {kRootId, kDistanceFieldId, kLightingId})
    EXPECT_TRUE(rejected(g, E::kFailedPrecondition, "cannot be moved",
                         [&] { return g.move_node(fixed, kDistanceFieldId, -1); }));
  EXPECT_TRUE(rejected(g, E::kFailedPrecondition, "primitives are leaves",
                       [&] { return g.move_node(b1, s1, -1); }));
  EXPECT_TRUE(rejected(g, E::kFailedPrecondition, "primitives are leaves",
                       [&] { return g.move_node(u, p, -1); }));
  EXPECT_TRUE(rejected(g, E::kFailedPrecondition, "lights are leaves",
                       [&] { return g.move_node(l2, l1, -1); }));
  EXPECT_TRUE(rejected(g, E::kFailedPrecondition, "lights may only be children of \"Lighting\"",
                       [&] { return g.move_node(l1, kDistanceFieldId, -1); }));
  EXPECT_TRUE(rejected(g, E::kFailedPrecondition, "lights may only be children of \"Lighting\"",
                       [&] { return g.move_node(l1, u, 0); }));
  EXPECT_TRUE(rejected(g, E::kFailedPrecondition, "only lights and materials may be children of \"Lighting\"",
                       [&] { return g.move_node(s1, kLightingId, -1); }));
  EXPECT_TRUE(rejected(g, E::kFailedPrecondition, "only lights and materials may be children of \"Lighting\"",
                       [&] { return g.move_node(t, kLightingId, -1); }));
  EXPECT_TRUE(rejected(g, E::kFailedPrecondition, "the root holds only",
                       [&] { return g.move_node(s1, kRootId, -1); }));
  // Cycles: under its own descendant, or under itself.
  EXPECT_TRUE(rejected(g, E::kFailedPrecondition, "cycle", [&] { return g.move_node(t, u, -1); }));
  EXPECT_TRUE(rejected(g, E::kFailedPrecondition, "cycle", [&] { return g.move_node(t, t, -1); }));
  EXPECT_TRUE(rejected(g, E::kFailedPrecondition, "cycle", [&] { return g.move_node(u, u, 0); }));
  // Operators and transforms keep their children.
  EXPECT_TRUE(rejected(g, E::kFailedPrecondition, "needs at least 2 children",
                       [&] { return g.move_node(s4, kDistanceFieldId, -1); }));
  EXPECT_TRUE(rejected(g, E::kFailedPrecondition, "needs at least 2 children",
                       [&] { return g.move_node(s5, u, -1); }));
  EXPECT_TRUE(rejected(g, E::kFailedPrecondition, "needs at least 1 child",
                       [&] { return g.move_node(to, kDistanceFieldId, 0); }));
  // Indices: positions after the move, so moving within a parent of 6 allows [0, 5].
  EXPECT_TRUE(rejected(g, E::kInvalidArgument, "index 6 is out of range [0, 5]",
                       [&] { return g.move_node(s1, kDistanceFieldId, 6); }));
  EXPECT_TRUE(rejected(g, E::kInvalidArgument, "index 3 is out of range [0, 2]",
                       [&] { return g.move_node(s1, t, 3); }));
  EXPECT_TRUE(rejected(g, E::kInvalidArgument, "index -2 is out of range",
                       [&] { return g.move_node(s1, t, -2); }));
}

TEST_F(Populated, MoveReordersWithinAParent) {
  // Index semantics: the position the node has after the move.
  ASSERT_TRUE(g.move_node(s1, kDistanceFieldId, 2).ok());
  EXPECT_EQ(children(g, kDistanceFieldId), (std::vector<NodeId>{b1, t, s1, d, p, t1}));
  ASSERT_TRUE(g.move_node(s1, kDistanceFieldId, 0).ok());
  EXPECT_EQ(children(g, kDistanceFieldId), (std::vector<NodeId>{s1, b1, t, d, p, t1}));
  ASSERT_TRUE(g.move_node(t1, kDistanceFieldId, 1).ok());
  EXPECT_EQ(children(g, kDistanceFieldId), (std::vector<NodeId>{s1, t1, b1, t, d, p}));
  ASSERT_TRUE(g.move_node(s1, kDistanceFieldId, 5).ok());  // the last position
  EXPECT_EQ(children(g, kDistanceFieldId), (std::vector<NodeId>{t1, b1, t, d, p, s1}));
  ASSERT_TRUE(g.move_node(t1, kDistanceFieldId, -1).ok());
  EXPECT_EQ(children(g, kDistanceFieldId), (std::vector<NodeId>{b1, t, d, p, s1, t1}));
  // The difference's operand order is its meaning (first minus the rest).
  ASSERT_TRUE(g.move_node(s5, d, 0).ok());
  EXPECT_EQ(children(g, d), (std::vector<NodeId>{s5, s4}));
  ASSERT_TRUE(g.move_node(l2, kLightingId, 0).ok());
  EXPECT_EQ(children(g, kLightingId), (std::vector<NodeId>{l2, l1}));
  EXPECT_TRUE(g.check_invariants().ok());
}

TEST_F(Populated, MoveReparents) {
  ASSERT_TRUE(g.move_node(s1, u, 1).ok());
  EXPECT_EQ(children(g, u), (std::vector<NodeId>{s3, s1, cy}));
  EXPECT_EQ(g.node(s1).parent, u);
  // A whole subtree moves with its root, deeper into another branch.
  ASSERT_TRUE(g.move_node(t1, d, -1).ok());
  EXPECT_EQ(children(g, d), (std::vector<NodeId>{s4, s5, t1}));
  EXPECT_EQ(g.node(to).parent, t1);
  ASSERT_TRUE(g.move_node(d, u, 0).ok());
  EXPECT_TRUE(g.is_ancestor(t, to));
  EXPECT_TRUE(g.is_ancestor(kRootId, to));
  EXPECT_FALSE(g.is_ancestor(to, t));
  // Out of a three-operand difference is fine.
  ASSERT_TRUE(g.move_node(t1, kDistanceFieldId, 0).ok());
  EXPECT_EQ(children(g, kDistanceFieldId).front(), t1);
  EXPECT_TRUE(g.check_invariants().ok());
}

TEST_F(Populated, RenderSettingsRejectBadInput) {
  using E = ErrorCode;
  EXPECT_TRUE(rejected(g, E::kInvalidArgument, "no render setting 'fov'",
                       [&] { return g.set_render_settings({{"fov", {45.0f}}}); }));
  EXPECT_TRUE(rejected(g, E::kInvalidArgument, "'epsilon' given twice", [&] {
    return g.set_render_settings({{"epsilon", {1e-3f}}, {"epsilon", {1e-4f}}});
  }));
  EXPECT_TRUE(rejected(g, E::kInvalidArgument, "epsilon is NaN",
                       [&] { return g.set_render_settings({{"epsilon", {kNaN}}}); }));
  EXPECT_TRUE(rejected(g, E::kInvalidArgument, "max_distance is infinite",
                       [&] { return g.set_render_settings({{"max_distance", {kInf}}}); }));
  EXPECT_TRUE(rejected(g, E::kInvalidArgument, "max_steps must be an integer",
                       [&] { return g.set_render_settings({{"max_steps", {10.5f}}}); }));
  EXPECT_TRUE(rejected(g, E::kInvalidArgument, "max_steps must be in",
                       [&] { return g.set_render_settings({{"max_steps", {0.0f}}}); }));
  EXPECT_TRUE(rejected(g, E::kInvalidArgument, "ao_k1 must have 1 component",
                       [&] { return g.set_render_settings({{"ao_k1", {1.0f, 2.0f}}}); }));
  EXPECT_TRUE(rejected(g, E::kInvalidArgument, "step_factor must be in", [&] {
    return g.set_render_settings({{"epsilon", {1e-4f}}, {"step_factor", {1.5f}}});
  }));
  EXPECT_TRUE(rejected(g, E::kInvalidArgument, "no settings", [&] { return g.set_render_settings({}); }));
  ASSERT_TRUE(g.set_render_settings({{"epsilon", {1e-4f}}, {"ao_samples", {0.0f}}}).ok());
  EXPECT_EQ(g.render_settings().epsilon, 1e-4f);
  EXPECT_EQ(g.render_settings().ao_samples, 0);
}

// ---------------------------------------------------------------------------------------
// Wrapping (adopt).

TEST(SceneGraphAdopt, NewNodeTakesThePlaceOfTheFirstAdopted) {
  SceneGraph g;
  const NodeId a = must_add(g, request(NodeKind::kSphere));
  const NodeId x = must_add(g, request(NodeKind::kBox));
  const NodeId b = must_add(g, request(NodeKind::kSphere));
  const NodeId dd = must_add(g, request(NodeKind::kDifference, kNoNode, {}, {a, b}));
  EXPECT_EQ(children(g, kDistanceFieldId), (std::vector<NodeId>{dd, x}));
  EXPECT_EQ(children(g, dd), (std::vector<NodeId>{a, b}));  // order of adoption: a minus b
  EXPECT_EQ(g.node(a).parent, dd);
  EXPECT_EQ(g.node(b).parent, dd);
  EXPECT_EQ(g.node(dd).parent, kDistanceFieldId);
  EXPECT_TRUE(g.check_invariants().ok());
}

// Without a parent, a wrapper goes where its first adopted node is, even deep down: a
// transform around the first operand of a difference keeps the difference whole.
TEST(SceneGraphAdopt, WithoutParentTheWrapperStaysWhereTheNodeWas) {
  SceneGraph g;
  const NodeId a = must_add(g, request(NodeKind::kSphere));
  const NodeId b = must_add(g, request(NodeKind::kBox));
  const NodeId dd = must_add(g, request(NodeKind::kDifference, kNoNode, {}, {a, b}));
  const NodeId t = must_add(g, request(NodeKind::kRigidTransform, kNoNode, {}, {a}));
  EXPECT_EQ(children(g, dd), (std::vector<NodeId>{t, b}));
  EXPECT_EQ(children(g, t), (std::vector<NodeId>{a}));
  EXPECT_EQ(children(g, kDistanceFieldId), (std::vector<NodeId>{dd}));
  EXPECT_TRUE(g.check_invariants().ok());
}

TEST(SceneGraphAdopt, OrderOfAdoptionNotOfSiblings) {
  SceneGraph g;
  const NodeId a = must_add(g, request(NodeKind::kSphere));
  const NodeId x = must_add(g, request(NodeKind::kBox));
  const NodeId b = must_add(g, request(NodeKind::kSphere));
  // b minus a: b comes first, so the difference takes b's place (after x).
  const NodeId dd = must_add(g, request(NodeKind::kDifference, kNoNode, {}, {b, a}));
  EXPECT_EQ(children(g, dd), (std::vector<NodeId>{b, a}));
  EXPECT_EQ(children(g, kDistanceFieldId), (std::vector<NodeId>{x, dd}));
}

TEST(SceneGraphAdopt, PlaceAccountsForEarlierSiblingsBeingAdopted) {
  // [a, b, c, e], wrap (c, a): c sat between b and e, so the new node must too, even though
  // a, adopted after c, stood before it.
  SceneGraph g;
  const NodeId a = must_add(g, request(NodeKind::kSphere));
  const NodeId b = must_add(g, request(NodeKind::kBox));
  const NodeId c = must_add(g, request(NodeKind::kSphere));
  const NodeId e = must_add(g, request(NodeKind::kTorus));
  const NodeId w = must_add(g, request(NodeKind::kUnion, kNoNode, {}, {c, a}));
  EXPECT_EQ(children(g, kDistanceFieldId), (std::vector<NodeId>{b, w, e}));
  EXPECT_EQ(children(g, w), (std::vector<NodeId>{c, a}));
}

TEST(SceneGraphAdopt, WrappingASubtreeKeepsItWhole) {
  SceneGraph g;
  const NodeId s = must_add(g, request(NodeKind::kSphere));
  const NodeId x = must_add(g, request(NodeKind::kBox));
  const NodeId c = must_add(g, request(NodeKind::kCylinder));
  const NodeId tr = must_add(g, request(NodeKind::kRigidTransform, kNoNode, {}, {s, x}));
  const NodeId sc = must_add(g, request(NodeKind::kScale, kNoNode, {{"factors", {1, 2, 3}}}, {tr}));
  EXPECT_EQ(children(g, kDistanceFieldId), (std::vector<NodeId>{sc, c}));
  EXPECT_EQ(children(g, sc), std::vector<NodeId>{tr});
  EXPECT_EQ(children(g, tr), (std::vector<NodeId>{s, x}));
  EXPECT_EQ(g.param(sc, "factors"), (std::vector<float>{1, 2, 3}));
}

TEST(SceneGraphAdopt, FromAnotherParentOrWithAnExplicitIndex) {
  SceneGraph g;
  const NodeId a = must_add(g, request(NodeKind::kSphere));
  const NodeId b = must_add(g, request(NodeKind::kSphere));
  const NodeId c = must_add(g, request(NodeKind::kSphere));
  const NodeId un = must_add(g, request(NodeKind::kUnion, kNoNode, {}, {a, b, c}));
  const NodeId x = must_add(g, request(NodeKind::kBox));
  // Adopted from the union into a node under the distance field: appended there.
  const NodeId i = must_add(g, request(NodeKind::kIntersection, kDistanceFieldId, {}, {c, a}));
  EXPECT_EQ(children(g, un), std::vector<NodeId>{b});
  EXPECT_EQ(children(g, kDistanceFieldId), (std::vector<NodeId>{un, x, i}));
  // An explicit index is the position after the adopted children have left.
  AddNodeRequest r = request(NodeKind::kRigidTransform, kNoNode, {}, {x});
  r.index = 0;
  const NodeId tr = must_add(g, r);
  EXPECT_EQ(children(g, kDistanceFieldId), (std::vector<NodeId>{tr, un, i}));
  // Into a node under another parent.
  const NodeId sc = must_add(g, request(NodeKind::kUniformScale, i, {}, {un}));
  EXPECT_EQ(children(g, i), (std::vector<NodeId>{c, a, sc}));
  EXPECT_EQ(children(g, kDistanceFieldId), (std::vector<NodeId>{tr, i}));
  EXPECT_TRUE(g.check_invariants().ok());
}


// ---------------------------------------------------------------------------------------
// Edits at scale: each checks what it touches, so these are the paths to get right.

TEST(SceneGraphScale, WideParentsEditInPlace) {
  SceneGraph g;
  std::vector<NodeId> ids;
  for (int i = 0; i < 5000; ++i) ids.push_back(must_add(g, request(NodeKind::kSphere)));
  using E = ErrorCode;
  AddNodeRequest far = request(NodeKind::kSphere);
  far.index = 5001;
  EXPECT_TRUE(rejected(g, E::kInvalidArgument, "index 5001 is out of range [0, 5000]", [&] { return g.add_node(far); }));
  EXPECT_TRUE(rejected(g, E::kFailedPrecondition, "needs at least 1 child",
                       [&] { return g.add_node(request(NodeKind::kRigidTransform)); }));
  EXPECT_TRUE(rejected(g, E::kFailedPrecondition, "primitives are leaves", [&] { return g.move_node(ids[4], ids[3], 0); }));
  AddNodeRequest first = request(NodeKind::kBox);
  first.index = 0;
  const NodeId box = must_add(g, first);
  ASSERT_TRUE(g.delete_node(ids[2500], false).ok());
  ASSERT_TRUE(g.move_node(ids.back(), kDistanceFieldId, 1).ok());
  const NodeId t = must_add(g, request(NodeKind::kRigidTransform, kNoNode, {}, {ids[10], ids[11]}));
  std::vector<NodeId> expected{box, ids.back()};
  for (size_t i = 0; i + 1 < ids.size(); ++i) {
    if (i == 2500 || i == 11) continue;
    expected.push_back(i == 10 ? t : ids[i]);
  }
  EXPECT_EQ(children(g, kDistanceFieldId), expected);
  EXPECT_EQ(children(g, t), (std::vector<NodeId>{ids[10], ids[11]}));
  EXPECT_TRUE(g.check_invariants().ok());
}

TEST(SceneGraphScale, MovesDeeperRespectTheDepthLimit) {
  // A chain of unions whose innermost child sits exactly at the deepest level allowed.
  SceneGraph g;
  const NodeId leaf = must_add(g, request(NodeKind::kSphere));
  NodeId inner = leaf;
  for (size_t i = 0; i + 2 < kMaxTreeDepth; ++i) inner = must_add(g, request(NodeKind::kUnion, kNoNode, {}, {inner}));
  const NodeId innermost = g.node(leaf).parent;
  const NodeId t = must_add(g, request(NodeKind::kRigidTransform, kNoNode, {}, {must_add(g, request(NodeKind::kBox))}));
  const NodeId loose = must_add(g, request(NodeKind::kSphere));
  // A transform and its child one level too deep: refused; a leaf fits.
  EXPECT_TRUE(rejected(g, ErrorCode::kFailedPrecondition, std::vector<std::string>{"cannot move", "levels deep"},
                       [&] { return g.move_node(t, innermost, -1); }));
  ASSERT_TRUE(g.move_node(loose, innermost, -1).ok());
  // One level up the chain the transform fits too.
  ASSERT_TRUE(g.move_node(t, g.node(innermost).parent, -1).ok());
  // Moving up is never refused for depth.
  ASSERT_TRUE(g.move_node(t, kDistanceFieldId, -1).ok());
  EXPECT_TRUE(g.check_invariants().ok());
}

TEST(SceneGraphChanges, RecordedChangesRevertExactly) {
  SceneGraph g;
  const NodeId a = must_add(g, request(NodeKind::kSphere));
  const NodeId b = must_add(g, request(NodeKind::kBox));
  const std::string before = save_scene_json(g);
  SceneDelta d;
  g.record_changes(&d);
  ASSERT_TRUE(g.set_params(a, {{"radius", {2.0f}}}).ok());
  const NodeId u = must_add(g, request(NodeKind::kUnion, kNoNode, {}, {a, b}));
  ASSERT_TRUE(g.set_render_settings({{"max_steps", {64}}}).ok());
  ASSERT_TRUE(g.rename(u, "Both").ok());
  // Rejected edits note nothing.
  const size_t noted = d.nodes.size();
  EXPECT_FALSE(g.add_node(request(NodeKind::kRigidTransform)).ok());  // found after the change
  EXPECT_FALSE(g.move_node(a, kDistanceFieldId, 99).ok());               // likewise
  EXPECT_FALSE(g.move_node(u, a, -1).ok());
  EXPECT_EQ(d.nodes.size(), noted);
  g.record_changes(nullptr);
  EXPECT_FALSE(g.recording());
  // The first image of each node wins: `a` as it was before its radius changed.
  ASSERT_TRUE(d.nodes.at(a).has_value());
  EXPECT_EQ(d.nodes.at(a)->values[0], 1.0f);
  EXPECT_FALSE(d.nodes.at(u).has_value());  // it did not exist
  ASSERT_TRUE(d.counters.has_value());
  ASSERT_TRUE(d.render_values.has_value());
  const std::string after = save_scene_json(g);
  const uint64_t revision = g.revision(), topology = g.topology_revision();
  const NodeId next = g.next_id();
  SceneDelta forward = g.revert(std::move(d));
  EXPECT_EQ(g.revision(), revision + 1);
  EXPECT_EQ(g.topology_revision(), topology + 1);  // the union went
  EXPECT_EQ(g.next_id(), next);                    // ids stay used
  EXPECT_TRUE(g.check_invariants().ok());
  Result<SceneGraph> was = parse_scene_json(before);
  ASSERT_TRUE(was.ok());
  EXPECT_EQ(g.nodes(), was.value().nodes());
  EXPECT_EQ(g.name_counters(), was.value().name_counters());
  EXPECT_EQ(g.render_values(), was.value().render_values());
  g.revert(std::move(forward));
  EXPECT_EQ(save_scene_json(g), after);
  // rollback is exact, revisions and counters included.
  SceneDelta e;
  g.record_changes(&e);
  must_add(g, request(NodeKind::kTorus));
  ASSERT_TRUE(g.delete_node(u, true).ok());
  g.record_changes(nullptr);
  g.rollback(std::move(e));
  EXPECT_EQ(save_scene_json(g), after);
  EXPECT_EQ(g.revision(), revision + 2);
  EXPECT_EQ(g.next_id(), next);
  // Copies never record.
  SceneDelta f;
  g.record_changes(&f);
  SceneGraph copy = g;
  EXPECT_FALSE(copy.recording());
  must_add(copy, request(NodeKind::kCone));
  g.record_changes(nullptr);
  EXPECT_TRUE(f.empty());
}

}  // namespace
}  // namespace dfm::scene
