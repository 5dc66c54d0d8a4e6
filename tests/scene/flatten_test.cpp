// Scenes built through the graph, flattened (flatten.h) and evaluated on the CPU
// (sdf/evaluator.h), against values worked out by hand from the thesis (§3.3-§3.6).
// Deliberately first, before sdf/glsl.h configures GLM: a translation unit that sees
// glm without that configuration once disagreed with the evaluator about how a
// glm::vec3 is passed (evaluate_distance of (6, 1, 0) read (6, 0, 0)). The build now
// defines the configuration for everything that links dfm_sdf.
#include <glm/glm.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <optional>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "scene/scene_test_util.h"

#include "scene/demo_scene.h"
#include "scene/flatten.h"
#include "scene/graph.h"
#include "sdf/evaluator.h"
#include "sdf/glsl.h"

namespace dfm::scene {
namespace {

using glm::vec3;
using sdf::evaluate_distance;

const float kHalf = std::sqrt(0.5f);  // sin 45° = cos 45°

using test_util::must_add;

float dist(const SceneGraph& g, vec3 p) { return evaluate_distance(flatten_scene(g).program, p).distance; }

std::vector<vec3> random_points(size_t n, float extent, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-extent, extent);
  std::vector<vec3> points(n);
  for (vec3& p : points) p = vec3(u(rng), u(rng), u(rng));
  return points;
}

TEST(Flatten, SphereThesisExampleSection33) {
  // §3.3: r = 1.5; P = (6, 1, 0): sqrt(37) - 1.5 = 4.5828; R = (-0.5, -0.5, 0):
  // sqrt(0.5) - 1.5 = -0.7929.
  SceneGraph g;
  must_add(g, NodeKind::kSphere, {{"radius", {1.5f}}});
  const FlatScene flat = flatten_scene(g);
  EXPECT_NEAR(evaluate_distance(flat.program, vec3(6, 1, 0)).distance, 4.5828f, 1e-4f);
  EXPECT_NEAR(evaluate_distance(flat.program, vec3(-0.5f, -0.5f, 0)).distance, -0.7929f, 1e-4f);
  EXPECT_NEAR(evaluate_distance(flat.program, vec3(0, 0, 1.5f)).distance, 0.0f, 1e-6f);
}

TEST(Flatten, PrimitiveParametersReachTheirSlots) {
  // Values chosen so that swapping two parameters of a kind changes the answer.
  SceneGraph cyl;
  must_add(cyl, NodeKind::kCylinder, {{"radius", {1.0f}}, {"height", {4.0f}}});
  EXPECT_NEAR(dist(cyl, vec3(0, 3, 0)), 1.0f, 1e-6f);  // max(0 - 1, 3 - 2); swapped: 2.5
  EXPECT_NEAR(dist(cyl, vec3(3, 0, 0)), 2.0f, 1e-6f);
  SceneGraph torus;
  must_add(torus, NodeKind::kTorus, {{"outer_radius", {2.0f}}, {"inner_radius", {0.5f}}});
  EXPECT_NEAR(dist(torus, vec3(0, 0, 0)), 1.5f, 1e-6f);  // swapped: -1.5
  EXPECT_NEAR(dist(torus, vec3(0, 1, -2)), 0.5f, 1e-6f);
  SceneGraph cone;
  must_add(cone, NodeKind::kCone, {{"radius", {1.0f}}, {"height", {2.0f}}});
  EXPECT_NEAR(dist(cone, vec3(0, 3, 0)), 1.0f, 1e-6f);   // above the cap at y = 2; swapped: 2
  EXPECT_NEAR(dist(cone, vec3(0, -1, 0)), 1.0f, 1e-6f);  // below the apex
  SceneGraph box;
  must_add(box, NodeKind::kBox, {{"size", {2.0f, 1.0f, 4.0f}}});
  EXPECT_NEAR(dist(box, vec3(3, 0, 0)), 2.0f, 1e-6f);
  EXPECT_NEAR(dist(box, vec3(0, 2, 0)), 1.5f, 1e-6f);
  EXPECT_NEAR(dist(box, vec3(0, 0, 5)), 3.0f, 1e-6f);
  EXPECT_NEAR(dist(box, vec3(2, 1.5f, 0)), std::sqrt(2.0f), 1e-6f);  // edge: exact box
  SceneGraph plane;
  // The normal is stored as given and normalized when packed: (0, 0.5, 0) acts as +y.
  must_add(plane, NodeKind::kPlane, {{"normal", {0.0f, 0.5f, 0.0f}}, {"offset", {1.0f}}});
  EXPECT_NEAR(dist(plane, vec3(7, 3, -2)), 2.0f, 1e-6f);
  EXPECT_NEAR(dist(plane, vec3(0, -1, 0)), -2.0f, 1e-6f);
}

TEST(Flatten, RigidTranslation) {
  SceneGraph g;
  const NodeId s = must_add(g, NodeKind::kSphere, {{"radius", {1.0f}}});
  must_add(g, NodeKind::kRigidTransform, {{"translation", {2.0f, 0.0f, -1.0f}}}, {s});
  EXPECT_NEAR(dist(g, vec3(2, 0, -1)), -1.0f, 1e-6f);
  EXPECT_NEAR(dist(g, vec3(5, 0, -1)), 2.0f, 1e-6f);
  EXPECT_NEAR(dist(g, vec3(2, 3, -1)), 2.0f, 1e-6f);
  EXPECT_NEAR(dist(g, vec3(0, 0, 0)), std::sqrt(5.0f) - 1.0f, 1e-6f);
}

TEST(Flatten, RigidRotationOfANonCubicBox) {
  // Box of full size (4, 1, 2): half extents (2, 0.5, 1). Turned 90° about +z, its long
  // axis x goes to y: half extents (0.5, 2, 1).
  SceneGraph g;
  const NodeId b = must_add(g, NodeKind::kBox, {{"size", {4.0f, 1.0f, 2.0f}}});
  must_add(g, NodeKind::kRigidTransform, {{"rotation", {0.0f, 0.0f, kHalf, kHalf}}}, {b});
  const FlatScene flat = flatten_scene(g);
  auto d = [&](vec3 p) { return evaluate_distance(flat.program, p).distance; };
  EXPECT_NEAR(d(vec3(0, 5, 0)), 3.0f, 1e-5f);    // unrotated: 4.5
  EXPECT_NEAR(d(vec3(5, 0, 0)), 4.5f, 1e-5f);    // unrotated: 3
  EXPECT_NEAR(d(vec3(0, 0, 3)), 2.0f, 1e-5f);    // z is the axis, unchanged
  EXPECT_NEAR(d(vec3(0, 1.9f, 0)), -0.1f, 1e-5f);  // inside near the new top
  EXPECT_NEAR(d(vec3(1.5f, 3.0f, 0)), std::sqrt(2.0f), 1e-5f);  // edge (0.5, 2) + (1, 1)
}

TEST(Flatten, RigidRotatesAboutTheObjectsCentreThenTranslates) {
  // §3.5.1: the object turns about its own centre and then moves to t, so a rotation
  // never swings it around the world origin.
  SceneGraph g;
  const NodeId b = must_add(g, NodeKind::kBox, {{"size", {4.0f, 1.0f, 2.0f}}});
  must_add(g, NodeKind::kRigidTransform,
           {{"translation", {10.0f, 0.0f, 0.0f}}, {"rotation", {0.0f, 0.0f, kHalf, kHalf}}}, {b});
  const FlatScene flat = flatten_scene(g);
  auto d = [&](vec3 p) { return evaluate_distance(flat.program, p).distance; };
  EXPECT_NEAR(d(vec3(10, 0, 0)), -0.5f, 1e-5f);  // the centre is at t; nearest face x
  EXPECT_NEAR(d(vec3(10, 5, 0)), 3.0f, 1e-5f);
  EXPECT_NEAR(d(vec3(15, 0, 0)), 4.5f, 1e-5f);
  EXPECT_GT(d(vec3(0, 10, 0)), 7.0f);  // where R t would have put it
  // The direction of rotation (right-handed, +90° about z takes +x to +y): a sphere
  // placed at x = 3 inside the turn ends up at y = +3, not -3.
  SceneGraph h;
  const NodeId s = must_add(h, NodeKind::kSphere, {{"radius", {0.5f}}});
  const NodeId inner = must_add(h, NodeKind::kRigidTransform, {{"translation", {3.0f, 0.0f, 0.0f}}}, {s});
  must_add(h, NodeKind::kRigidTransform, {{"rotation", {0.0f, 0.0f, kHalf, kHalf}}}, {inner});
  EXPECT_NEAR(dist(h, vec3(0, 3, 0)), -0.5f, 1e-5f);
  EXPECT_NEAR(dist(h, vec3(0, -3, 0)), 5.5f, 1e-5f);
  EXPECT_NEAR(dist(h, vec3(3, 0, 0)), std::sqrt(18.0f) - 0.5f, 1e-5f);
}

TEST(Flatten, UniformScaleEquation311) {
  // eq. 3.11: a unit sphere scaled by 2 is a sphere of radius 2, and the corrected
  // distance is exact: Q = (3, 0, 0) is 1 away.
  SceneGraph g;
  const NodeId s = must_add(g, NodeKind::kSphere, {{"radius", {1.0f}}});
  must_add(g, NodeKind::kUniformScale, {{"factor", {2.0f}}}, {s});
  EXPECT_NEAR(dist(g, vec3(3, 0, 0)), 1.0f, 1e-6f);
  EXPECT_NEAR(dist(g, vec3(0, 0, 0)), -2.0f, 1e-6f);
  EXPECT_NEAR(dist(g, vec3(0, 2, 0)), 0.0f, 1e-6f);
  EXPECT_NEAR(dist(g, vec3(0, 0, -10)), 8.0f, 1e-5f);
  // Shrinking works the same way.
  ASSERT_TRUE(g.set_params(g.node(s).parent, {{"factor", {0.25f}}}).ok());
  EXPECT_NEAR(dist(g, vec3(1, 0, 0)), 0.75f, 1e-6f);
}

TEST(Flatten, NonUniformScaleIsABound) {
  // eq. 3.13: the unit exact box scaled by (2, 0.5, 1) is the box of size (2, 0.5, 1);
  // its distance multiplied by min(s) = 0.5 never overstates the true distance (outside
  // it is never above, inside never below), and it really is smaller somewhere.
  SceneGraph g;
  const NodeId b = must_add(g, NodeKind::kBox, {{"size", {1.0f, 1.0f, 1.0f}}, {"exact", {1.0f}}});
  must_add(g, NodeKind::kScale, {{"factors", {2.0f, 0.5f, 1.0f}}}, {b});
  const FlatScene flat = flatten_scene(g);
  const vec3 size(2.0f, 0.5f, 1.0f);
  int strictly_less = 0;
  for (const vec3& p : random_points(20000, 3.0f, 11)) {
    const float bound = evaluate_distance(flat.program, p).distance;
    const float exact = sdf::glsl::sd_box_exact(p, size);
    ASSERT_LE(std::fabs(bound), std::fabs(exact) + 1e-5f) << p.x << "," << p.y << "," << p.z;
    if (std::fabs(exact) > 1e-4f) {
      ASSERT_EQ(bound > 0, exact > 0) << p.x << "," << p.y << "," << p.z;  // same side
      // Not vacuous: at least min(s)/max(s) of the true distance.
      ASSERT_GE(std::fabs(bound), 0.25f * std::fabs(exact) - 1e-5f);
    }
    if (std::fabs(bound) < std::fabs(exact) - 1e-3f) ++strictly_less;
  }
  EXPECT_GT(strictly_less, 1000);
  // On the x axis, outside: true 2 - 1 = 1, bound 0.5 * (1 - 0.5) = 0.25.
  EXPECT_NEAR(evaluate_distance(flat.program, vec3(2, 0, 0)).distance, 0.25f, 1e-6f);
  // On the y axis the shortest factor is the right one: true 1 - 0.25 = 0.75.
  EXPECT_NEAR(evaluate_distance(flat.program, vec3(0, 1, 0)).distance, 0.75f, 1e-6f);
}

// A sphere r = 1 at the origin and, translated to (0.7, 0, 0), a box (1.5, 0.5, 3), and a
// cylinder (r 0.3, h 5), under one operator.
struct OperatorScene {
  SceneGraph g;
  NodeId sphere{}, box{}, cyl{}, op{};
  OperatorScene(NodeKind kind, bool three) {
    sphere = must_add(g, NodeKind::kSphere, {{"radius", {1.0f}}});
    const NodeId b = must_add(g, NodeKind::kBox, {{"size", {1.5f, 0.5f, 3.0f}}});
    box = b;
    const NodeId t = must_add(g, NodeKind::kRigidTransform, {{"translation", {0.7f, 0.0f, 0.0f}}}, {b});
    std::vector<NodeId> operands{sphere, t};
    if (three) operands.push_back(cyl = must_add(g, NodeKind::kCylinder, {{"radius", {0.3f}}, {"height", {5.0f}}}));
    op = must_add(g, kind, {}, operands);
  }
  static float a(vec3 p) { return sdf::glsl::sd_sphere(p, 1.0f); }
  static float b(vec3 p) { return sdf::glsl::sd_box_exact(p - vec3(0.7f, 0, 0), vec3(1.5f, 0.5f, 3.0f)); }
  static float c(vec3 p) { return sdf::glsl::sd_cylinder(p, 0.3f, 5.0f); }
};

TEST(Flatten, ShearKeepsTheSurfaceAndNeverOverestimates) {
  // eq. 3.14: a unit cube sheared by lambda = 1.5, x moving with y.
  SceneGraph g;
  const NodeId box = must_add(g, NodeKind::kBox, {{"size", {1, 1, 1}}});
  must_add(g, NodeKind::kShear, {{"factor", {1.5f}}, {"axis", {0}}, {"by", {1}}}, {box});
  const FlatScene flat = flatten_scene(g);
  auto d = [&](vec3 p) { return evaluate_distance(flat.program, p).distance; };
  // The surface is the sheared box's: S applied to points on the cube's faces.
  std::mt19937 rng(4);
  std::uniform_real_distribution<float> u(-0.5f, 0.5f);
  for (int i = 0; i < 500; ++i) {
    vec3 q(u(rng), u(rng), u(rng));
    q[i % 3] = (i % 2) ? 0.5f : -0.5f;
    const vec3 p(q.x + 1.5f * q.y, q.y, q.z);
    ASSERT_NEAR(d(p), 0.0f, 1e-5f);
  }
  // 1-Lipschitz, so never above the true distance; and the factor is tight: some pairs
  // come close to the limit (a too small sigma would be safe but slow).
  std::uniform_real_distribution<float> w(-3, 3);
  float worst = 0;
  for (int i = 0; i < 20000; ++i) {
    const vec3 a(w(rng), w(rng), w(rng));
    const vec3 b = a + 0.01f * vec3(w(rng), w(rng), w(rng));
    const float ratio = std::fabs(d(a) - d(b)) / glm::length(a - b);
    ASSERT_LE(ratio, 1.0f + 1e-3f);
    worst = std::max(worst, ratio);
  }
  EXPECT_GT(worst, 0.95f);
  // by == axis is refused.
  const auto same = g.add_node({NodeKind::kShear, kNoNode, -1, "", {{"axis", {1}}, {"by", {1}}}, {box}});
  ASSERT_FALSE(same.ok());
  EXPECT_NE(same.status().message().find("by must differ from axis"), std::string::npos);
}

TEST(Flatten, UnionIsTheMinimum) {
  OperatorScene s(NodeKind::kUnion, true);
  const FlatScene flat = flatten_scene(s.g);
  for (const vec3& p : random_points(3000, 3.0f, 1)) {
    const sdf::Sample r = evaluate_distance(flat.program, p);
    const float a = OperatorScene::a(p), b = OperatorScene::b(p), c = OperatorScene::c(p);
    ASSERT_NEAR(r.distance, std::min(a, std::min(b, c)), 1e-6f);
    // A union is a group that selects as one (§5.8): every hit names the union.
    ASSERT_EQ(r.id, s.op);
  }
}

TEST(Flatten, IntersectionIsTheMaximum) {
  OperatorScene s(NodeKind::kIntersection, false);
  const FlatScene flat = flatten_scene(s.g);
  for (const vec3& p : random_points(3000, 3.0f, 2)) {
    const sdf::Sample r = evaluate_distance(flat.program, p);
    ASSERT_NEAR(r.distance, std::max(OperatorScene::a(p), OperatorScene::b(p)), 1e-6f);
    ASSERT_EQ(r.id, s.op);  // the intersection is the object a click selects
  }
}

TEST(Flatten, DifferenceIsFirstMinusTheRest) {
  // eq. 3.17: a - b = max(a, -b); with three operands a - b - c = max(a, -b, -c).
  OperatorScene two(NodeKind::kDifference, false);
  const FlatScene flat2 = flatten_scene(two.g);
  OperatorScene three(NodeKind::kDifference, true);
  const FlatScene flat3 = flatten_scene(three.g);
  int cut_by_box = 0;
  for (const vec3& p : random_points(3000, 1.5f, 3)) {  // close in: the cut is small
    const float a = OperatorScene::a(p), b = OperatorScene::b(p), c = OperatorScene::c(p);
    const sdf::Sample r2 = evaluate_distance(flat2.program, p);
    ASSERT_NEAR(r2.distance, std::max(a, -b), 1e-6f);
    ASSERT_EQ(r2.id, two.op);  // both operands report the difference (pick_target)
    const sdf::Sample r3 = evaluate_distance(flat3.program, p);
    ASSERT_NEAR(r3.distance, std::max(a, std::max(-b, -c)), 1e-6f);
    ASSERT_EQ(r3.id, three.op);
    cut_by_box += -b > a;
  }
  EXPECT_GT(cut_by_box, 100);  // the box's cut face is really sampled
  // Operand order is meaning: the box minus the sphere is another shape.
  ASSERT_TRUE(two.g.move_node(two.sphere, two.op, -1).ok());
  const FlatScene swapped = flatten_scene(two.g);
  for (const vec3& p : random_points(500, 3.0f, 4))
    ASSERT_NEAR(evaluate_distance(swapped.program, p).distance,
                std::max(OperatorScene::b(p), -OperatorScene::a(p)), 1e-6f);
}

TEST(Flatten, PickIds) {
  SceneGraph g;
  const NodeId plain = must_add(g, NodeKind::kSphere, {{"radius", {0.5f}}});
  const NodeId placed = must_add(g, NodeKind::kRigidTransform, {{"translation", {10, 0, 0}}}, {plain});
  // At x = 20: a difference whose second operand sits under a transform, the whole
  // difference inside a union, inside an intersection with a big sphere.
  const NodeId a = must_add(g, NodeKind::kSphere, {{"radius", {1.0f}}});
  const NodeId b = must_add(g, NodeKind::kBox, {{"size", {0.5f, 0.5f, 0.5f}}});
  const NodeId tb = must_add(g, NodeKind::kRigidTransform, {{"translation", {0.9f, 0, 0}}}, {b});
  const NodeId diff = must_add(g, NodeKind::kDifference, {}, {a, tb});
  const NodeId un = must_add(g, NodeKind::kUnion, {}, {diff});
  const NodeId big = must_add(g, NodeKind::kSphere, {{"radius", {5.0f}}});
  const NodeId inter = must_add(g, NodeKind::kIntersection, {}, {un, big});
  const NodeId at20 = must_add(g, NodeKind::kRigidTransform, {{"translation", {20, 0, 0}}}, {inter});
  (void)placed;
  (void)at20;
  EXPECT_EQ(pick_target(g, plain), plain);
  EXPECT_EQ(pick_target(g, a), inter);  // the outermost Boolean
  EXPECT_EQ(pick_target(g, b), inter);
  EXPECT_EQ(pick_target(g, big), inter);
  const FlatScene flat = flatten_scene(g);
  EXPECT_EQ(evaluate_distance(flat.program, vec3(10, 0, 0)).id, plain);
  EXPECT_EQ(evaluate_distance(flat.program, vec3(10, 0.6f, 0)).id, plain);
  EXPECT_EQ(evaluate_distance(flat.program, vec3(19, 0, 0)).id, inter);
  EXPECT_EQ(evaluate_distance(flat.program, vec3(20.8f, 0, 0)).id, inter);  // in the cut
  // Without the intersection the union (a group) is the object. (The intersection keeps
  // two operands throughout: a third comes in before the union leaves.)
  must_add(g, NodeKind::kTorus, {}, {}, inter);
  ASSERT_TRUE(g.move_node(un, at20, -1).ok());
  ASSERT_TRUE(g.delete_node(inter, true).ok());
  EXPECT_EQ(pick_target(g, a), un);
  EXPECT_EQ(pick_target(g, b), un);
  EXPECT_EQ(evaluate_distance(flatten_scene(g).program, vec3(19.5f, 0, 0)).id, un);
  // And without the union, the difference (the union gets a stand-in child first: it
  // keeps the one child it needs until it goes).
  must_add(g, NodeKind::kSphere, {}, {}, un);
  ASSERT_TRUE(g.move_node(diff, at20, -1).ok());
  ASSERT_TRUE(g.delete_node(un, true).ok());
  EXPECT_EQ(pick_target(g, a), diff);
  EXPECT_EQ(pick_target(g, b), diff);
  EXPECT_EQ(evaluate_distance(flatten_scene(g).program, vec3(19.5f, 0, 0)).id, diff);
}

TEST(Flatten, EmptyScenes) {
  SceneGraph g;
  sdf::Sample s = evaluate_distance(flatten_scene(g).program, vec3(1, 2, 3));
  EXPECT_EQ(s.distance, sdf::kEmptyDistance);
  EXPECT_EQ(s.id, 0u);  // background
  // Lights alone are no geometry.
  must_add(g, NodeKind::kPointLight);
  const FlatScene flat = flatten_scene(g);
  s = evaluate_distance(flat.program, vec3(0, 0, 0));
  EXPECT_EQ(s.distance, sdf::kEmptyDistance);
  EXPECT_EQ(s.id, 0u);
  EXPECT_TRUE(flat.leaves.empty());
  EXPECT_EQ(flat.lights, g.node(kLightingId).children);
}

TEST(Flatten, BatchEvaluationMatchesPointByPoint) {
  SceneGraph g = make_demo_scene();
  // Add a difference so ids other than the leaves' own appear.
  const NodeId a = must_add(g, NodeKind::kBox, {{"size", {2, 2, 2}}});
  const NodeId b = must_add(g, NodeKind::kSphere, {{"radius", {1.2f}}});
  must_add(g, NodeKind::kDifference, {}, {a, b});
  const FlatScene flat = flatten_scene(g);
  const std::vector<vec3> all = random_points(10007, 6.0f, 5);
  std::vector<float> expected_d(all.size());
  std::vector<uint32_t> expected_id(all.size());
  for (size_t i = 0; i < all.size(); ++i) {
    const sdf::Sample s = evaluate_distance(flat.program, all[i]);
    expected_d[i] = s.distance;
    expected_id[i] = s.id;
  }
  // Counts around the block size (64) and one that does not divide into blocks or threads.
  for (size_t count : {size_t(1), size_t(63), size_t(64), size_t(65), size_t(10007)}) {
    for (unsigned threads : {1u, 2u, 0u}) {
      SCOPED_TRACE(testing::Message() << count << " points, " << threads << " threads");
      std::vector<float> d(count, -123.0f);
      std::vector<uint32_t> ids(count, 0xdeadbeef);
      sdf::evaluate_distances(flat.program, all.data(), count, d.data(), ids.data(), threads);
      for (size_t i = 0; i < count; ++i) {
        ASSERT_EQ(d[i], expected_d[i]) << "point " << i;  // exactly: same code, same order
        ASSERT_EQ(ids[i], expected_id[i]) << "point " << i;
      }
      std::vector<float> d_only(count, -123.0f);
      sdf::evaluate_distances(flat.program, all.data(), count, d_only.data(), nullptr, threads);
      ASSERT_EQ(d_only, d);
    }
  }
  // The sample really covers several objects and the background-free demo.
  std::vector<uint32_t> distinct = expected_id;
  std::sort(distinct.begin(), distinct.end());
  distinct.erase(std::unique(distinct.begin(), distinct.end()), distinct.end());
  EXPECT_GE(distinct.size(), 5u);
}

bool same_code(const sdf::Program& a, const sdf::Program& b) {
  if (a.code.size() != b.code.size()) return false;
  for (size_t i = 0; i < a.code.size(); ++i)
    if (a.code[i].op != b.code[i].op || a.code[i].slot != b.code[i].slot || a.code[i].arg != b.code[i].arg)
      return false;
  return a.leaf_pick_ids == b.leaf_pick_ids && a.max_point_depth == b.max_point_depth &&
         a.max_hit_depth == b.max_hit_depth;
}

TEST(Flatten, ParameterEditsRepackWithoutChangingTheCode) {
  // A unit sphere at the origin and a unit cube at (0, 20, 0), far enough apart that
  // each point below is nearest one of them.
  SceneGraph g;
  must_add(g, NodeKind::kPointLight);
  const NodeId s = must_add(g, NodeKind::kSphere, {{"radius", {1.0f}}});
  const NodeId b = must_add(g, NodeKind::kBox, {{"size", {1.0f, 1.0f, 1.0f}}});
  const NodeId t = must_add(g, NodeKind::kRigidTransform, {{"translation", {0, 20, 0}}}, {b});
  FlatScene flat = flatten_scene(g);
  const FlatScene original = flat;
  EXPECT_NEAR(evaluate_distance(flat.program, vec3(0, 0, 3)).distance, 2.0f, 1e-6f);
  const vec3 corner(0.5f + 1.0f, 20.5f + 1.0f, 0.5f + 1.0f);  // (1, 1, 1) off the box's corner
  EXPECT_NEAR(evaluate_distance(flat.program, corner).distance, std::sqrt(3.0f), 1e-5f);

  ASSERT_TRUE(g.set_params(s, {{"radius", {2.0f}}}).ok());
  ASSERT_TRUE(g.set_params(b, {{"exact", {0.0f}}}).ok());  // eq. 3.4 instead of eq. 3.3
  ASSERT_TRUE(g.set_params(kLightingId, {{"specular_exponent", {7.0f}}}).ok());
  ASSERT_EQ(g.topology_revision(), flat.topology_revision);
  pack_parameters(g, flat);
  EXPECT_TRUE(same_code(flat.program, original.program));  // the shader stays the same
  EXPECT_EQ(flat.program.params.size(), original.program.params.size());
  EXPECT_NE(flat.program.params, original.program.params);
  // Repacking equals flattening afresh.
  const FlatScene fresh = flatten_scene(g);
  EXPECT_TRUE(same_code(fresh.program, flat.program));
  EXPECT_EQ(fresh.program.params, flat.program.params);
  // And the distances follow the new values.
  EXPECT_NEAR(evaluate_distance(flat.program, vec3(0, 0, 3)).distance, 1.0f, 1e-6f);
  EXPECT_NEAR(evaluate_distance(flat.program, corner).distance, 1.0f, 1e-5f);  // max of slabs
  EXPECT_EQ(flat.program.params[kLightingSlot].w, 7.0f);
  // A rotation is a parameter edit too.
  ASSERT_TRUE(g.set_params(t, {{"translation", {0, 0, 20}}, {"rotation", {0, kHalf, 0, kHalf}}}).ok());
  pack_parameters(g, flat);
  EXPECT_TRUE(same_code(flat.program, original.program));
  EXPECT_NEAR(evaluate_distance(flat.program, vec3(0, 0, 20)).distance, -0.5f, 1e-5f);
  // A topology edit does change the code.
  ASSERT_TRUE(g.delete_node(s, false).ok());
  EXPECT_NE(g.topology_revision(), flat.topology_revision);
  EXPECT_FALSE(same_code(flatten_scene(g).program, original.program));
}

TEST(Flatten, LightingAndLeafSlots) {
  // The layout the shader reads (flatten.h).
  SceneGraph g;
  ASSERT_TRUE(g.set_params(kLightingId, {{"ambient", {0.1f, 0.2f, 0.3f}}, {"specular_exponent", {40}},
                                         {"background", {0.4f, 0.5f, 0.6f}}}).ok());
  const NodeId l1 = must_add(g, NodeKind::kPointLight,
                             {{"position", {1, 2, 3}}, {"intensity", {4}}, {"color", {0.7f, 0.8f, 0.9f}},
                              {"shadow", {1}}, {"penumbra", {33}}});
  const NodeId l2 = must_add(g, NodeKind::kPointLight, {{"position", {-1, -2, -3}}, {"shadow", {0}}});
  const NodeId s = must_add(g, NodeKind::kSphere, {{"color", {0.25f, 0.5f, 0.75f}}});
  const NodeId c = must_add(g, NodeKind::kCone, {{"color", {1.0f, 0.0f, 0.5f}}});
  const FlatScene flat = flatten_scene(g);
  const auto& P = flat.program.params;
  EXPECT_EQ(P[0], glm::vec4(0.1f, 0.2f, 0.3f, 40.0f));
  EXPECT_EQ(P[1], glm::vec4(0.4f, 0.5f, 0.6f, 2.0f));  // background, light count
  EXPECT_EQ(flat.lights, (std::vector<NodeId>{l1, l2}));
  EXPECT_EQ(P[kFirstLightSlot + 0], glm::vec4(1, 2, 3, 4));
  EXPECT_EQ(P[kFirstLightSlot + 1], glm::vec4(0.7f, 0.8f, 0.9f, 1.0f));
  EXPECT_EQ(P[kFirstLightSlot + 2].x, 33.0f);
  EXPECT_EQ(P[kFirstLightSlot + kSlotsPerLight + 0], glm::vec4(-1, -2, -3, 1));  // default intensity
  EXPECT_EQ(P[kFirstLightSlot + kSlotsPerLight + 1].w, 0.0f);
  ASSERT_EQ(flat.leaves.size(), 2u);
  EXPECT_EQ(flat.leaves[0].node, s);
  EXPECT_EQ(flat.leaves[1].node, c);
  EXPECT_EQ(glm::vec3(P.at(flat.leaves[0].color_slot)), glm::vec3(0.25f, 0.5f, 0.75f));
  EXPECT_EQ(glm::vec3(P.at(flat.leaves[1].color_slot)), glm::vec3(1.0f, 0.0f, 0.5f));
  EXPECT_EQ(flat.program.leaf_pick_ids, (std::vector<uint32_t>{s, c}));
  // Geometry slots come after the lights and do not overlap.
  uint32_t next = kFirstLightSlot + 2 * kSlotsPerLight;
  for (const NodeSlots& ns : flat.slots) {
    EXPECT_EQ(ns.first, next) << ns.node;
    next += ns.count;
  }
  EXPECT_LE(next, P.size());
}

TEST(Flatten, StackDepthsOfDeepNesting) {
  // Ten rigid transforms around one sphere, each moving it by +1 in x: the point stack
  // holds the input and ten transformed copies, the hit stack one hit.
  SceneGraph g;
  const NodeId s = must_add(g, NodeKind::kSphere, {{"radius", {0.5f}}});
  NodeId inner = s;
  for (int i = 0; i < 10; ++i) inner = must_add(g, NodeKind::kRigidTransform, {{"translation", {1, 0, 0}}}, {inner});
  FlatScene flat = flatten_scene(g);
  EXPECT_EQ(flat.program.max_point_depth, 11u);
  EXPECT_EQ(flat.program.max_hit_depth, 1u);
  EXPECT_NEAR(evaluate_distance(flat.program, vec3(10, 0, 0)).distance, -0.5f, 1e-5f);
  EXPECT_NEAR(evaluate_distance(flat.program, vec3(0, 0, 0)).distance, 9.5f, 1e-5f);

  // A right-leaning chain of k = 12 unions, U(s, U(s, ... U(s, s))): post order pushes
  // all k + 1 leaves before the first fold.
  SceneGraph u;
  NodeId tail = must_add(u, NodeKind::kSphere, {{"radius", {0.1f}}});
  const int k = 12;
  for (int i = 0; i < k; ++i) {
    const NodeId leaf = must_add(u, NodeKind::kSphere, {{"radius", {0.1f * float(i + 2)}}});
    tail = must_add(u, NodeKind::kUnion, {}, {leaf, tail});
  }
  flat = flatten_scene(u);
  EXPECT_EQ(flat.program.max_hit_depth, uint32_t(k + 1));
  EXPECT_EQ(flat.program.max_point_depth, 1u);
  EXPECT_NEAR(evaluate_distance(flat.program, vec3(5, 0, 0)).distance, 5.0f - 0.1f * float(k + 1), 1e-5f);

  // Transforms each holding a sphere and the next transform: k deep in both stacks.
  SceneGraph m;
  NodeId deepest = must_add(m, NodeKind::kSphere);
  deepest = must_add(m, NodeKind::kUniformScale, {}, {deepest});
  for (int i = 1; i < k; ++i) {
    const NodeId leaf = must_add(m, NodeKind::kSphere);
    deepest = must_add(m, i % 2 ? NodeKind::kRigidTransform : NodeKind::kScale, {}, {leaf, deepest});
  }
  flat = flatten_scene(m);
  EXPECT_EQ(flat.program.max_point_depth, uint32_t(k + 1));
  EXPECT_EQ(flat.program.max_hit_depth, uint32_t(k));
  // And the depths are what the evaluator needs: it runs without overflow.
  EXPECT_NEAR(evaluate_distance(flat.program, vec3(3, 0, 0)).distance, 2.0f, 1e-5f);
}

// ---- issue 5: the rest of chapter 3 and the step-size safety of §4.2.2 ----

namespace lipschitz {

float factor(const SceneGraph& g) { return scene_lipschitz(flatten_scene(g)); }

// The largest |d(a) - d(b)| / |a - b| over `pairs` close pairs with a in the box
// [lo, hi]: a lower estimate of the field's Lipschitz constant there.
float measured(const SceneGraph& g, vec3 lo, vec3 hi, int pairs, uint32_t seed) {
  const FlatScene flat = flatten_scene(g);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0, 1), e(-1, 1);
  std::vector<vec3> points;
  for (int i = 0; i < pairs; ++i) {
    const vec3 a = lo + (hi - lo) * vec3(u(rng), u(rng), u(rng));
    points.push_back(a);
    points.push_back(a + 2e-3f * vec3(e(rng), e(rng), e(rng)));
  }
  std::vector<float> d(points.size());
  sdf::evaluate_distances(flat.program, points.data(), points.size(), d.data(), nullptr);
  float worst = 0;
  for (size_t i = 0; i < points.size(); i += 2)
    worst = std::max(worst, std::fabs(d[i] - d[i + 1]) / glm::length(points[i] - points[i + 1]));
  return worst;
}

}  // namespace lipschitz

TEST(Flatten, LipschitzOfExactAndOneLipschitzScenesIsOne) {
  EXPECT_EQ(lipschitz::factor(make_demo_scene()), 1.0f);
  SceneGraph g;
  const NodeId a = must_add(g, NodeKind::kSphere);
  const NodeId b = must_add(g, NodeKind::kBox);
  const NodeId sh = must_add(g, NodeKind::kShear, {{"factor", {3.0f}}}, {b});  // corrected by sigma
  must_add(g, NodeKind::kSmoothUnion, {}, {a, sh});
  EXPECT_EQ(lipschitz::factor(g), 1.0f);
  // The chamfer's bevel plane is steeper than either operand.
  const NodeId c = must_add(g, NodeKind::kSphere);
  const NodeId d = must_add(g, NodeKind::kTorus);
  must_add(g, NodeKind::kChamferUnion, {}, {c, d});
  EXPECT_FLOAT_EQ(lipschitz::factor(g), std::sqrt(2.0f));
  // ... and it really is: two concentric spheres' gradients agree everywhere.
  SceneGraph h;
  const NodeId s1 = must_add(h, NodeKind::kSphere, {{"radius", {1.0f}}});
  const NodeId s2 = must_add(h, NodeKind::kSphere, {{"radius", {1.2f}}});
  must_add(h, NodeKind::kChamferUnion, {{"radius", {0.5f}}}, {s1, s2});
  EXPECT_GT(lipschitz::measured(h, vec3(-2), vec3(2), 20000, 7), 1.35f);
  EXPECT_LE(lipschitz::measured(h, vec3(-2), vec3(2), 20000, 7), std::sqrt(2.0f) * 1.001f);
}

TEST(Flatten, LipschitzIsTheProductAlongPathsAndTheLargestOverThem) {
  SceneGraph g;
  const NodeId ball = must_add(g, NodeKind::kSphere, {{"radius", {0.3f}}});
  const NodeId bend = must_add(g, NodeKind::kBend, {{"rate", {-1.0f}}, {"radius", {2.0f}}}, {ball});  // 3
  const NodeId twist = must_add(g, NodeKind::kTwist, {{"rate", {2.0f}}, {"radius", {0.5f}}}, {bend});  // 2
  const NodeId placed = must_add(g, NodeKind::kRigidTransform, {{"translation", {4, 0, 0}}}, {twist});
  const NodeId other = must_add(g, NodeKind::kSphere);
  const NodeId hyper = must_add(g, NodeKind::kHyperize, {}, {other});
  must_add(g, NodeKind::kUnion, {}, {placed, hyper});
  FlatScene flat = flatten_scene(g);
  EXPECT_FLOAT_EQ(scene_lipschitz(flat), 6.0f);  // 2 * 3 beats the hyperize's 1.1
  EXPECT_FLOAT_EQ(flat.program.params[kMarchSlot].y, 1.0f / 6.0f);
  // A parameter edit repacks the factor into its slot; the code stays (no recompile).
  const FlatScene original = flat;
  ASSERT_TRUE(g.set_params(twist, {{"rate", {-4.0f}}}).ok());  // 1 + 4 * 0.5 = 3
  pack_parameters(g, flat);
  EXPECT_TRUE(same_code(flat.program, original.program));
  EXPECT_FLOAT_EQ(scene_lipschitz(flat), 9.0f);
  ASSERT_TRUE(g.set_params(twist, {{"rate", {0.0f}}}).ok());
  ASSERT_TRUE(g.set_params(bend, {{"rate", {0.0f}}}).ok());
  ASSERT_TRUE(g.set_params(hyper, {{"exponent", {8.0f}}}).ok());
  pack_parameters(g, flat);
  EXPECT_FLOAT_EQ(scene_lipschitz(flat), hyperize_lipschitz(8.0f));
  // Hyperize's factor: 1 at n = 2 (up to the margin), about 1.1015 at n = 4 (the largest
  // singular value of [[g, g'], [0, g]] for the L4 circle, worked out numerically once),
  // growing with n toward the square's and largest for the diamond-like n = 1.
  EXPECT_NEAR(hyperize_lipschitz(2.0f), 1.0f, 0.006f);
  EXPECT_NEAR(hyperize_lipschitz(4.0f), 1.1015f * 1.005f, 1e-3f);
  EXPECT_GT(hyperize_lipschitz(32.0f), hyperize_lipschitz(8.0f));
  EXPECT_NEAR(hyperize_lipschitz(1.0f), 1.633f * 1.005f, 2e-3f);
}

TEST(Flatten, CatalogueFactorsAreTheFlattenedFactorsAtTheDefaults) {
  // The catalogue's `lipschitz` (sent to clients) is what flatten computes for default
  // parameters over exact children, so the two cannot drift apart.
  for (NodeKind kind : {NodeKind::kTwist, NodeKind::kBend, NodeKind::kHyperize, NodeKind::kDisplace,
                        NodeKind::kMorph, NodeKind::kBlend, NodeKind::kChamferDifference,
                        NodeKind::kHalfSpace, NodeKind::kShear, NodeKind::kDistanceGrid}) {
    SceneGraph g;
    const KindSpec& k = kind_spec(kind);
    if (k.category == NodeCategory::kPrimitive) {
      must_add(g, kind);
    } else {
      std::vector<NodeId> children;
      for (int i = 0; i < std::max(1, k.min_children); ++i) children.push_back(must_add(g, NodeKind::kSphere));
      must_add(g, kind, {}, children);
    }
    EXPECT_NEAR(lipschitz::factor(g), k.lipschitz, 1e-5f) << k.name;
    EXPECT_GE(k.lipschitz, 1.0f) << k.name;
  }
  EXPECT_NEAR(kind_spec(NodeKind::kTwist).lipschitz, 1.5f, 1e-6f);       // 1 + 0.5 * 1
  EXPECT_NEAR(kind_spec(NodeKind::kBlend).lipschitz, 1.0f + 16.0f / 9.0f, 1e-6f);  // no gap
  EXPECT_NEAR(kind_spec(NodeKind::kDisplace).lipschitz, 1.0f + 0.1f * 22.170250f, 1e-4f);
}

TEST(Flatten, TwistAndBendStayWithinTheirFactorInsideTheirRadius) {
  // A box 1.6 x 2 x 0.5 inside radius 1 of the twist axis (half diagonal 0.84), rate 2.
  SceneGraph g;
  const NodeId box = must_add(g, NodeKind::kBox, {{"size", {1.6f, 2.0f, 0.5f}}});
  must_add(g, NodeKind::kTwist, {{"rate", {2.0f}}, {"radius", {1.0f}}}, {box});
  const float l = lipschitz::factor(g);
  EXPECT_FLOAT_EQ(l, 3.0f);
  // Steeper than 1 (a bound is needed) and never steeper than the factor. Pairs are
  // drawn where |x|, |z| <= 0.7, within the radius.
  const float seen = lipschitz::measured(g, vec3(-0.7f, -1.5f, -0.7f), vec3(0.7f, 1.5f, 0.7f), 30000, 3);
  EXPECT_GT(seen, 1.2f);
  EXPECT_LE(seen, l);
  // Eq. 3.20 through the flattener: a quarter turn at y = pi/4 (rate 2) puts the box's
  // 1.6-wide side along z.
  const FlatScene flat = flatten_scene(g);
  EXPECT_NEAR(evaluate_distance(flat.program, vec3(0, 0.78539816f, 0.8f)).distance, 0.0f, 1e-5f);
  EXPECT_NEAR(evaluate_distance(flat.program, vec3(0.8f, 0.78539816f, 0)).distance, 0.55f, 1e-5f);
  // The bend, likewise about z for a bar along x.
  SceneGraph b;
  const NodeId bar = must_add(b, NodeKind::kBox, {{"size", {3.0f, 0.3f, 0.3f}}});
  must_add(b, NodeKind::kBend, {{"rate", {0.6f}}, {"radius", {1.6f}}}, {bar});
  const float lb = lipschitz::factor(b);
  EXPECT_FLOAT_EQ(lb, 1.96f);
  const float seen_b = lipschitz::measured(b, vec3(-1.1f, -0.8f, -0.3f), vec3(1.1f, 0.8f, 0.3f), 30000, 4);
  EXPECT_GT(seen_b, 1.05f);
  EXPECT_LE(seen_b, lb);
  // x = 0 is unbent: the bar's top face at y = 0.15.
  EXPECT_NEAR(evaluate_distance(flatten_scene(b).program, vec3(0, 1.15f, 0)).distance, 1.0f, 1e-5f);
}

TEST(Flatten, HyperizeSquaresATorusAndKeepsItsFactor) {
  SceneGraph g;
  const NodeId torus = must_add(g, NodeKind::kTorus, {{"outer_radius", {1.0f}}, {"inner_radius", {0.2f}}});
  const NodeId h = must_add(g, NodeKind::kHyperize, {{"exponent", {4.0f}}}, {torus});
  const FlatScene flat = flatten_scene(g);
  auto d = [&](vec3 p) { return evaluate_distance(flat.program, p).distance; };
  // On the axes the ring is where it was; on the diagonal it reaches out to the L4 circle.
  EXPECT_NEAR(d(vec3(1.2f, 0, 0)), 0.0f, 1e-6f);
  EXPECT_NEAR(d(vec3(0, 0, -0.8f)), 0.0f, 1e-6f);
  const float c = std::pow(2.0f, -0.25f);
  EXPECT_NEAR(d(vec3(c, 0, c)), -0.2f, 1e-5f);
  EXPECT_LT(d(vec3(0.86f, 0, 0.86f)), 0.0f);  // outside the plain torus, inside this one
  EXPECT_GT(sdf::glsl::sd_torus(vec3(0.86f, 0, 0.86f), 1.0f, 0.2f), 0.0f);
  EXPECT_LE(lipschitz::measured(g, vec3(-2), vec3(2), 30000, 5), scene_lipschitz(flat));
  // The domain map itself stretches by up to the factor, and close to it somewhere.
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-2, 2), e(-1, 1);
  float stretch = 0;
  for (int i = 0; i < 50000; ++i) {
    const vec3 p(u(rng), u(rng), u(rng));
    const vec3 q = p + 1e-3f * vec3(e(rng), e(rng), e(rng));
    const vec3 o(0.0f);
    stretch = std::max(stretch, glm::length(sdf::glsl::tr_hyperize(p, o, 1.0f, 4.0f) -
                                            sdf::glsl::tr_hyperize(q, o, 1.0f, 4.0f)) /
                                    glm::length(p - q));
  }
  EXPECT_LE(stretch, scene_lipschitz(flat));
  EXPECT_GT(stretch, 1.08f);
  // Centre and axis move the squaring: about x through (0, 5, 0), the y-z plane.
  ASSERT_TRUE(g.set_params(h, {{"axis", {0}}, {"center", {0, 5, 0}}}).ok());
  const FlatScene moved = flatten_scene(g);
  // The torus's ring (x-z plane, radius 1 about the origin) is far from (0, 5, 0): the
  // point (1, 0, 0) is on the y-z-plane line through the centre, unchanged.
  EXPECT_NEAR(evaluate_distance(moved.program, vec3(1.2f, 0, 0)).distance,
              sdf::glsl::sd_torus(sdf::glsl::tr_hyperize(vec3(1.2f, 0, 0), vec3(0, 5, 0), 0.0f, 4.0f), 1.0f, 0.2f),
              1e-6f);
}

TEST(Flatten, MorphNormalizesItsWeightsOverThePresentChildren) {
  // eq. 3.18 between concentric spheres of radius 1 and 2: at the centre alpha (-1) +
  // (1 - alpha) (-2).
  SceneGraph g;
  const NodeId a = must_add(g, NodeKind::kSphere, {{"radius", {1.0f}}});
  const NodeId b = must_add(g, NodeKind::kBox, {{"size", {4, 4, 4}}});
  const NodeId m = must_add(g, NodeKind::kMorph, {{"weights", {1, 3, 50}}}, {a, b});  // third ignored
  FlatScene flat = flatten_scene(g);
  const NodeSlots& slots = *std::find_if(flat.slots.begin(), flat.slots.end(),
                                         [&](const NodeSlots& s) { return s.node == m; });
  EXPECT_EQ(flat.program.params[slots.first], glm::vec4(0.25f, 0.75f, 0.0f, 1.0f));
  EXPECT_NEAR(evaluate_distance(flat.program, vec3(0)).distance, 0.25f * -1.0f + 0.75f * -2.0f, 1e-6f);
  // Along x at 3: sphere 2, box 1.
  EXPECT_NEAR(evaluate_distance(flat.program, vec3(3, 0, 0)).distance, 0.25f * 2.0f + 0.75f * 1.0f, 1e-6f);
  // The colour is the heavier child's, the pick the morph's (a CSG result).
  int32_t leaf = -1;
  float dist_out = 0;
  uint32_t id = 0;
  const vec3 origin(0);
  sdf::evaluate_distances(flat.program, &origin, 1, &dist_out, &id, 1, &leaf);
  EXPECT_EQ(flat.leaves.at(size_t(leaf)).node, b);
  EXPECT_EQ(id, m);
  // All weights zero: the plain mean. A third child takes the third weight.
  ASSERT_TRUE(g.set_params(m, {{"weights", {0, 0, 0}}}).ok());
  pack_parameters(g, flat);
  EXPECT_NEAR(evaluate_distance(flat.program, vec3(0)).distance, -1.5f, 1e-6f);
  must_add(g, NodeKind::kSphere, {{"radius", {4.0f}}}, {}, m);
  ASSERT_TRUE(g.set_params(m, {{"weights", {1, 1, 2}}}).ok());
  EXPECT_NEAR(dist(g, vec3(0)), 0.25f * -1.0f + 0.25f * -2.0f + 0.5f * -4.0f, 1e-6f);
  // A fourth child is refused: one weight per child.
  const auto fourth = g.add_node({NodeKind::kSphere, m, -1, "", {}, {}});
  EXPECT_FALSE(fourth.ok());
}

TEST(Flatten, BlendFactorReadsTheChildrenAtItsCentreInItsOwnFrame) {
  // eq. 3.19: a unit sphere (A) and a box of half size 0.5 (B) blended about c, k = 2,
  // the whole blend moved to x = 10 (the centre is in the blend's frame).
  SceneGraph g;
  const NodeId a = must_add(g, NodeKind::kSphere, {{"radius", {1.0f}}});
  const NodeId b = must_add(g, NodeKind::kBox, {{"size", {1, 1, 1}}});
  const NodeId bl = must_add(g, NodeKind::kBlend, {{"center", {0, 0, 0}}, {"radius", {2.0f}}}, {a, b});
  must_add(g, NodeKind::kRigidTransform, {{"translation", {10, 0, 0}}}, {bl});
  FlatScene flat = flatten_scene(g);
  // At the centre B alone: -0.5; k away, A alone.
  EXPECT_NEAR(evaluate_distance(flat.program, vec3(10, 0, 0)).distance, -0.5f, 1e-6f);
  EXPECT_NEAR(evaluate_distance(flat.program, vec3(10, 3, 0)).distance, 2.0f, 1e-6f);
  // gap = |(-1) - (-0.5)| = 0.5: 1 + 16/9 + 1.5 * 0.5 / 2.
  EXPECT_NEAR(scene_lipschitz(flat), 1.0f + 16.0f / 9.0f + 0.375f, 1e-5f);
  // Moving the centre is a parameter edit that changes the gap: at (2, 2, 0) the sphere
  // is 2 sqrt 2 - 1 away, the box sqrt(1.5^2 + 1.5^2).
  ASSERT_TRUE(g.set_params(bl, {{"center", {2, 2, 0}}}).ok());
  pack_parameters(g, flat);
  const float gap = std::fabs((2.0f * std::sqrt(2.0f) - 1.0f) - std::sqrt(4.5f));
  EXPECT_NEAR(scene_lipschitz(flat), 1.0f + 16.0f / 9.0f + 1.5f * gap / 2.0f, 1e-5f);
  // The factor holds: measured slopes stay below it (k = 0.5 makes the blend steep).
  ASSERT_TRUE(g.set_params(bl, {{"center", {0.8f, 0, 0}}, {"radius", {0.5f}}}).ok());
  const float l = lipschitz::factor(g);
  const float seen = lipschitz::measured(g, vec3(9, -1, -1), vec3(11.5f, 1, 1), 40000, 6);
  EXPECT_GT(seen, 1.1f);
  EXPECT_LE(seen, l);
}

TEST(Flatten, DisplaceAddsAmplitudeTimesTheFbmGradientBound) {
  SceneGraph g;
  const NodeId s = must_add(g, NodeKind::kSphere, {{"radius", {1.0f}}});
  const NodeId d = must_add(g, NodeKind::kDisplace,
                            {{"amplitude", {-0.2f}}, {"frequency", {3.0f}}, {"octaves", {2}}}, {s});
  // G = 3 sqrt 3 * 3 * 2 / 1.5; the factor 1 + |amplitude| G.
  const float g2 = 3.0f * std::sqrt(3.0f) * 3.0f * 2.0f / 1.5f;
  EXPECT_NEAR(fbm_gradient_bound(3.0f, 2), g2, 1e-4f);
  EXPECT_NEAR(lipschitz::factor(g), 1.0f + 0.2f * g2, 1e-4f);
  // At the origin fBm is (-1 + 0.5 * lattice(0,0,0, octave 1)) / 1.5 (see the sdf tests).
  const float fbm0 = (-1.0f + 0.5f * -0.009672999f) / 1.5f;
  EXPECT_NEAR(dist(g, vec3(0)), -1.0f - 0.2f * fbm0, 1e-6f);
  const float seen = lipschitz::measured(g, vec3(-1.5f), vec3(1.5f), 30000, 8);
  EXPECT_GT(seen, 1.5f);
  EXPECT_LE(seen, lipschitz::factor(g));
  // Displacement is an effect: the pick passes through it to the sphere.
  EXPECT_EQ(pick_target(g, s), s);
  (void)d;
}

TEST(Flatten, HalfSpacePacksAxisOffsetAndSide) {
  SceneGraph g;
  const NodeId h = must_add(g, NodeKind::kHalfSpace, {{"axis", {0}}, {"offset", {2.0f}}});
  EXPECT_NEAR(dist(g, vec3(5, 1, 1)), 3.0f, 1e-6f);
  EXPECT_NEAR(dist(g, vec3(-1, 7, 7)), -3.0f, 1e-6f);
  ASSERT_TRUE(g.set_params(h, {{"axis", {2}}, {"flip", {1}}}).ok());
  EXPECT_NEAR(dist(g, vec3(5, 1, 1)), 1.0f, 1e-6f);  // solid where z >= 2
  EXPECT_NEAR(dist(g, vec3(0, 0, 2.5f)), -0.5f, 1e-6f);
}

// ---------------------------------------------------------------------------------------
// Distance grids (§3.9): the kGrid leaf, its slots, the grid list and the atlas layout.

std::shared_ptr<sdf::DistanceGrid> constant_grid(glm::ivec3 size, float value, vec3 origin = vec3(0),
                                                 float spacing = 0.5f) {
  auto g = std::make_shared<sdf::DistanceGrid>();
  g->size = size;
  g->origin = origin;
  g->spacing = spacing;
  g->values.assign(size_t(size.x) * size_t(size.y) * size_t(size.z), value);
  return g;
}

NodeId add_grid_node(SceneGraph& g, AssetId asset) {
  return must_add(g, NodeKind::kDistanceGrid, {{"grid", {float(asset)}}});
}

TEST(Flatten, GridNodesPackTheirGridAndShareOneCopyOfEach) {
  SceneGraph g;
  const auto ga = constant_grid({4, 5, 6}, 0.25f, vec3(1, 2, 3), 0.5f);
  const auto gb = constant_grid({3, 3, 3}, -0.5f, vec3(-1), 1.0f);
  const AssetId a = test_util::must_add_grid(g, ga);
  const AssetId b = test_util::must_add_grid(g, gb);
  // Nodes in the order b, a, a (again), none: the grid list follows asset ids, each once.
  const NodeId nb = add_grid_node(g, b);
  const NodeId na = add_grid_node(g, a);
  const NodeId na2 = add_grid_node(g, a);
  must_add(g, NodeKind::kRigidTransform, {{"translation", {10, 0, 0}}}, {na2});
  const NodeId none = must_add(g, NodeKind::kDistanceGrid);
  const FlatScene flat = flatten_scene(g);
  ASSERT_EQ(flat.program.grids.size(), 2u);
  EXPECT_EQ(flat.program.grids[0].get(), ga.get());
  EXPECT_EQ(flat.program.grids[1].get(), gb.get());
  ASSERT_EQ(flat.program.grid_atlas.offsets.size(), 2u);
  // Three leaves: grid 0 is the empty field, with no leaf and no slots.
  ASSERT_EQ(flat.leaves.size(), 3u);
  int grids = 0, empties = 0;
  for (const sdf::Instruction& ins : flat.program.code) {
    grids += ins.op == sdf::OpCode::kGrid;
    empties += ins.op == sdf::OpCode::kEmpty;
  }
  EXPECT_EQ(grids, 3);
  EXPECT_EQ(empties, 1);
  for (const NodeSlots& ns : flat.slots) EXPECT_NE(ns.node, none);
  // The slots of flatten.h: (origin, spacing), (size, index), atlas offset, then the
  // appearance slots.
  const auto slots_of = [&](NodeId n) {
    for (const NodeSlots& ns : flat.slots)
      if (ns.node == n) return ns;
    ADD_FAILURE() << "no slots for " << n;
    return NodeSlots{};
  };
  const auto& P = flat.program.params;
  const NodeSlots sa = slots_of(na), sb = slots_of(nb);
  EXPECT_EQ(sa.count, 3u + kAppearanceSlots);
  EXPECT_EQ(P[sa.first], glm::vec4(1, 2, 3, 0.5f));
  EXPECT_EQ(P[sa.first + 1], glm::vec4(4, 5, 6, 0));
  EXPECT_EQ(P[sa.first + 2], glm::vec4(glm::vec3(flat.program.grid_atlas.offsets[0]), 0));
  EXPECT_EQ(glm::vec3(P[sa.first + 3]), glm::vec3(0.75f, 0.7f, 0.6f));  // the default colour
  EXPECT_EQ(P[sb.first + 1], glm::vec4(3, 3, 3, 1));
  EXPECT_EQ(P[sb.first + 2], glm::vec4(glm::vec3(flat.program.grid_atlas.offsets[1]), 0));
  for (const LeafInfo& leaf : flat.leaves) EXPECT_EQ(leaf.color_slot, slots_of(leaf.node).first + 3);
  // The evaluator: the union of the three (b's -0.5 inside its box wins there), the
  // copy moved by 10 in x, and the empty field hiding nothing.
  EXPECT_FLOAT_EQ(dist(g, vec3(0)), -0.5f);
  EXPECT_FLOAT_EQ(dist(g, vec3(12, 3, 4)), 0.25f);
  EXPECT_FLOAT_EQ(dist(g, vec3(2, 3, 4)), 0.25f);
  EXPECT_EQ(evaluate_distance(flat.program, vec3(12, 3, 4)).id, na2);
}

TEST(Flatten, AGridNodeNamingNothingIsTheEmptyField) {
  SceneGraph g;
  must_add(g, NodeKind::kDistanceGrid);
  const FlatScene flat = flatten_scene(g);
  EXPECT_TRUE(flat.program.grids.empty());
  EXPECT_EQ(flat.program.grid_atlas.size, glm::ivec3(0));
  const sdf::Sample s = evaluate_distance(flat.program, vec3(0));
  EXPECT_EQ(s.distance, sdf::kEmptyDistance);
  EXPECT_EQ(s.id, 0u);
}

TEST(Flatten, GridParameterEditsRepackAndRegridsReflatten) {
  SceneGraph g;
  const AssetId a = test_util::must_add_grid(g, constant_grid({4, 4, 4}, 1.0f));
  const AssetId b = test_util::must_add_grid(g, constant_grid({5, 4, 4}, 2.0f));
  const NodeId n = add_grid_node(g, a);
  FlatScene flat = flatten_scene(g);
  const FlatScene original = flat;
  ASSERT_TRUE(g.set_params(n, {{"color", {0, 0, 1}}}).ok());
  pack_parameters(g, flat);  // same topology: the code, grids and atlas stay
  EXPECT_TRUE(same_code(flat.program, original.program));
  EXPECT_EQ(flat.program.grids, original.program.grids);
  EXPECT_EQ(flat.program.grid_atlas.offsets, original.program.grid_atlas.offsets);
  EXPECT_EQ(glm::vec3(flat.program.params[flat.leaves[0].color_slot]), glm::vec3(0, 0, 1));
  // Naming b is a topology change: flattened afresh, the program holds b instead.
  ASSERT_TRUE(g.set_params(n, {{"grid", {float(b)}}}).ok());
  EXPECT_NE(g.topology_revision(), flat.topology_revision);
  const FlatScene regrid = flatten_scene(g);
  ASSERT_EQ(regrid.program.grids.size(), 1u);
  EXPECT_EQ(regrid.program.grids[0], g.find_asset(b)->grid);
  EXPECT_FLOAT_EQ(evaluate_distance(regrid.program, vec3(0.5f)).distance, 2.0f);
}

TEST(Flatten, ABlendOverAGridProbesItsChildWithTheGrids) {
  // The blend's Lipschitz factor evaluates its children at the centre (probe_child): the
  // sub-program must carry the grids, or the probe would read none.
  SceneGraph g;
  const AssetId a = test_util::must_add_grid(g, constant_grid({4, 4, 4}, 0.5f, vec3(-1), 2.0f / 3.0f));
  const NodeId grid = add_grid_node(g, a);
  const NodeId sphere = must_add(g, NodeKind::kSphere, {{"radius", {0.5f}}});
  must_add(g, NodeKind::kBlend, {{"center", {0, 0, 0}}, {"radius", {1.0f}}}, {grid, sphere});
  // |0.5 - (-0.5)| = 1 at the centre, the grid's factor sqrt(2), the sphere's 1:
  // max(sqrt 2, 1) + 8/9 (sqrt 2 + 1) + 1.5 / 1.
  const float r2 = std::sqrt(2.0f);
  EXPECT_NEAR(lipschitz::factor(g), r2 + 8.0f / 9.0f * (r2 + 1.0f) + 1.5f, 1e-5f);
}

TEST(Flatten, GridsMarchWithTheFactorOfTheirOutsidePart) {
  // sqrt(2) (catalogue.cpp): |p - q| + field(q) outside the box, measured in the sdf tests.
  SceneGraph g;
  must_add(g, NodeKind::kSphere);
  EXPECT_FLOAT_EQ(lipschitz::factor(g), 1.0f);
  const AssetId a = test_util::must_add_grid(g, constant_grid({4, 4, 4}, 0.5f));
  const NodeId n = add_grid_node(g, a);
  EXPECT_NEAR(lipschitz::factor(g), std::sqrt(2.0f), 1e-6f);
  // Under a uniform scale it is still sqrt(2): the scale's factor is 1 (eq. 3.11).
  must_add(g, NodeKind::kUniformScale, {{"factor", {3.0f}}}, {n});
  EXPECT_NEAR(lipschitz::factor(g), std::sqrt(2.0f), 1e-6f);
}

TEST(Flatten, StackDepthsRejectAGridIndexTheProgramLacks) {
  SceneGraph g;
  const AssetId a = test_util::must_add_grid(g, constant_grid({4, 4, 4}, 0.5f));
  add_grid_node(g, a);
  FlatScene flat = flatten_scene(g);
  EXPECT_TRUE(sdf::compute_stack_depths(flat.program));
  sdf::Program broken = flat.program;
  broken.grids.clear();
  EXPECT_FALSE(sdf::compute_stack_depths(broken));
  broken = flat.program;
  for (const sdf::Instruction& ins : broken.code)
    if (ins.op == sdf::OpCode::kGrid) broken.params[ins.slot + 1].w = 1.5f;
  EXPECT_FALSE(sdf::compute_stack_depths(broken));
}

// No two padded blocks overlap, each lies inside the atlas, offsets point past the padding.
void expect_valid_atlas(const std::vector<glm::ivec3>& sizes, const sdf::GridAtlas& atlas) {
  ASSERT_EQ(atlas.offsets.size(), sizes.size());
  const int pad = sdf::kGridAtlasPadding;
  for (size_t i = 0; i < sizes.size(); ++i) {
    const glm::ivec3 lo = atlas.offsets[i] - pad, hi = atlas.offsets[i] + sizes[i] + pad;
    EXPECT_TRUE(glm::all(glm::greaterThanEqual(lo, glm::ivec3(0)))) << i;
    EXPECT_TRUE(glm::all(glm::lessThanEqual(hi, atlas.size))) << i;
    for (size_t j = 0; j < i; ++j) {
      const glm::ivec3 lo2 = atlas.offsets[j] - pad, hi2 = atlas.offsets[j] + sizes[j] + pad;
      const bool apart = glm::any(glm::lessThanEqual(hi, lo2)) || glm::any(glm::lessThanEqual(hi2, lo));
      EXPECT_TRUE(apart) << "blocks " << i << " and " << j << " overlap";
    }
  }
}

TEST(Flatten, GridAtlasPacksWithPaddingAndSmallSides) {
  EXPECT_TRUE(pack_grid_atlas({}).offsets.empty());
  // One grid: its block, one texel of padding on each side.
  const sdf::GridAtlas one = pack_grid_atlas({{10, 20, 30}});
  EXPECT_EQ(one.size, glm::ivec3(12, 22, 32));
  EXPECT_EQ(one.offsets[0], glm::ivec3(1));
  // Eight 100^3 grids: 2 x 2 x 2 blocks of 102, not a row of 816.
  const std::vector<glm::ivec3> eight(8, glm::ivec3(100));
  const sdf::GridAtlas cube = pack_grid_atlas(eight);
  expect_valid_atlas(eight, cube);
  EXPECT_EQ(std::max(cube.size.x, std::max(cube.size.y, cube.size.z)), 204);
  EXPECT_EQ(cube.texel_count(), size_t(204) * 204 * 204);
  // Many grids of mixed sizes: valid, deterministic, and far smaller than their sum.
  std::mt19937 rng(17);
  std::uniform_int_distribution<int> side(2, 200);
  std::vector<glm::ivec3> sizes;
  size_t volume = 0;
  int sum_x = 0;
  for (int i = 0; i < 60; ++i) {
    sizes.push_back({side(rng), side(rng), side(rng)});
    volume += size_t(sizes.back().x + 2) * size_t(sizes.back().y + 2) * size_t(sizes.back().z + 2);
    sum_x += sizes.back().x + 2;
  }
  const sdf::GridAtlas mixed = pack_grid_atlas(sizes);
  expect_valid_atlas(sizes, mixed);
  EXPECT_EQ(pack_grid_atlas(sizes).offsets, mixed.offsets);
  EXPECT_LT(std::max(mixed.size.x, std::max(mixed.size.y, mixed.size.z)), 1000);  // fits 2048-texel GLs
  EXPECT_LT(mixed.size.x, sum_x);
  EXPECT_LT(mixed.texel_count(), 4 * volume);  // shelf waste stays moderate
  // The largest grids a scene accepts still fit alone.
  const sdf::GridAtlas largest = pack_grid_atlas({{1024, 256, 512}});
  EXPECT_EQ(largest.size, glm::ivec3(1026, 258, 514));
}


// ---- Objects (issue 17): the split of the distance field into culling units ----

// Each object of `program` run alone, folded by op_union in object order: what the culled
// evaluator computes when it prunes nothing.
sdf::Sample fold_objects(const sdf::Program& program, vec3 p) {
  glm::vec2 best(sdf::kEmptyDistance, -1.0f);
  bool first = true;
  for (const sdf::SceneObject& o : program.objects) {
    sdf::Program sub;
    sub.code.assign(program.object_code.begin() + long(o.begin), program.object_code.begin() + long(o.end));
    sub.params = program.params;
    sub.grids = program.grids;
    sub.images = program.images;
    sub.leaf_pick_ids = program.leaf_pick_ids;
    EXPECT_TRUE(sdf::compute_stack_depths(sub));
    int32_t leaf = -1;
    float d = 0.0f;
    sdf::evaluate_distances(sub, &p, 1, &d, nullptr, 1, &leaf);
    const glm::vec2 hit(d, float(leaf));
    best = first ? hit : sdf::glsl::op_union(best, hit);
    first = false;
  }
  const int leaf = int(best.y);
  return {best.x, leaf >= 0 ? program.leaf_pick_ids[size_t(leaf)] : 0u};
}

std::vector<sdf::OpCode> object_ops(const sdf::Program& program, size_t i) {
  std::vector<sdf::OpCode> ops;
  for (uint32_t k = program.objects.at(i).begin; k < program.objects[i].end; ++k)
    ops.push_back(program.object_code[k].op);
  return ops;
}

TEST(FlattenObjects, UnionsAndTransformsAreSplitOtherNodesAreWhole) {
  using sdf::OpCode;
  SceneGraph g;
  const NodeId a = must_add(g, NodeKind::kSphere, {{"radius", {0.5f}}});
  const NodeId b = must_add(g, NodeKind::kBox, {{"size", {1.0f, 2.0f, 1.0f}}});
  const NodeId c = must_add(g, NodeKind::kSphere, {{"radius", {0.3f}}});
  const NodeId d = must_add(g, NodeKind::kTorus);
  const NodeId scale = must_add(g, NodeKind::kUniformScale, {{"factor", {2.0f}}}, {c, d});
  const NodeId rigid = must_add(g, NodeKind::kRigidTransform, {{"translation", {3.0f, 0.0f, 0.0f}}}, {b, scale});
  must_add(g, NodeKind::kUnion, {}, {a, rigid});
  const NodeId e = must_add(g, NodeKind::kCapsule);
  const NodeId f = must_add(g, NodeKind::kCylinder);
  const NodeId smooth = must_add(g, NodeKind::kSmoothUnion, {{"radius", {0.5f}}}, {e, f});
  must_add(g, NodeKind::kRigidTransform, {{"translation", {0.0f, 0.0f, -4.0f}}}, {smooth});
  const FlatScene flat = flatten_scene(g);
  const sdf::Program& program = flat.program;
  ASSERT_EQ(program.objects.size(), 5u);
  EXPECT_EQ(object_ops(program, 0), (std::vector<OpCode>{OpCode::kSphere}));
  EXPECT_EQ(object_ops(program, 1), (std::vector<OpCode>{OpCode::kPushRigid, OpCode::kBox, OpCode::kPopPoint}));
  const std::vector<OpCode> scaled_sphere{OpCode::kPushRigid, OpCode::kPushScale, OpCode::kSphere,
                                          OpCode::kPopScale, OpCode::kPopPoint};
  const std::vector<OpCode> scaled_torus{OpCode::kPushRigid, OpCode::kPushScale, OpCode::kTorus,
                                         OpCode::kPopScale, OpCode::kPopPoint};
  EXPECT_EQ(object_ops(program, 2), scaled_sphere);
  EXPECT_EQ(object_ops(program, 3), scaled_torus);
  EXPECT_EQ(object_ops(program, 4), (std::vector<OpCode>{OpCode::kPushRigid, OpCode::kCapsule, OpCode::kCylinder,
                                                         OpCode::kSmoothUnion, OpCode::kPopPoint}));
  // Same slots and leaves as the whole program: the leaves are in program order.
  const auto& oc = program.object_code;
  EXPECT_EQ(oc[program.objects[2].begin].slot, oc[program.objects[1].begin].slot);  // the same rigid
  EXPECT_EQ(oc[program.objects[0].begin].arg, 0u);
  EXPECT_EQ(oc[program.objects[3].begin + 2].arg, 3u);
  EXPECT_EQ(flat.leaves[3].node, d);
  EXPECT_EQ(program.max_object_point_depth, 3u);
  EXPECT_EQ(program.max_object_hit_depth, 2u);
  for (const vec3& p : random_points(2000, 6.0f, 5)) {
    const sdf::Sample whole = evaluate_distance(program, p);
    const sdf::Sample split = fold_objects(program, p);
    ASSERT_EQ(whole.distance, split.distance) << p.x << " " << p.y << " " << p.z;
    ASSERT_EQ(whole.id, split.id);
  }
}

TEST(FlattenObjects, EmptyFieldHasNoObjectsAndAnEmptyGridIsOne) {
  SceneGraph g;
  EXPECT_TRUE(flatten_scene(g).program.objects.empty());
  must_add(g, NodeKind::kDistanceGrid);  // grid 0: the empty field
  const FlatScene flat = flatten_scene(g);
  ASSERT_EQ(flat.program.objects.size(), 1u);
  EXPECT_EQ(object_ops(flat.program, 0), (std::vector<sdf::OpCode>{sdf::OpCode::kEmpty}));
}

TEST(FlattenObjects, ObjectsEqualTheWholeProgramOnTheDemoScene) {
  const SceneGraph g = make_demo_scene();
  const FlatScene flat = flatten_scene(g);
  EXPECT_GT(flat.program.objects.size(), 1u);
  for (const vec3& p : random_points(2000, 8.0f, 6)) {
    const sdf::Sample whole = evaluate_distance(flat.program, p);
    const sdf::Sample split = fold_objects(flat.program, p);
    ASSERT_EQ(whole.distance, split.distance);
  }
}

}  // namespace
}  // namespace dfm::scene

namespace dfm::scene {
namespace {

// A value of `spec`'s component other than `current`, in range; for integers the n-th
// other whole number (n = 0, 1, ...), so a kind that refuses one (a shear's `by` equal to
// its `axis`) can be given the next.
std::optional<float> other_value(const ParamSpec& spec, float current, int n) {
  if (spec.type == ParamType::kBool) return n == 0 ? std::optional<float>(current != 0.0f ? 0.0f : 1.0f) : std::nullopt;
  if (spec.type == ParamType::kInt) {
    int seen = 0;
    for (float v = spec.min; v <= spec.max; v += 1.0f)
      if (v != current && seen++ == n) return v;
    return std::nullopt;
  }
  // Far enough from `current` to matter, inside the range (wide ranges: nearby): up,
  // then down (a rounded box's radius may not grow past half its size).
  const float hi = std::min(spec.max, current + 1.0f), lo = std::max(spec.min, current - 1.0f);
  // Last, whole steps (a finite repetition's counts are whole numbers).
  const float candidates[] = {0.5f * (current + hi), 0.5f * (current + lo), current + 1.0f, current - 1.0f};
  int seen = 0;
  for (float v : candidates)
    if (v != current && v >= spec.min && v <= spec.max && seen++ == n) return v;
  return std::nullopt;
}

// Issue 17 item 6: flattening follows each kind's catalogue row (Lowering): every own
// parameter of every kind in the field reaches the node's own slots (a field forgotten
// in the row, or a pack function that ignores one, fails here).
using glm::vec4;
using test_util::must_add;

TEST(Flatten, EveryOwnParameterOfEveryKindReachesItsSlots) {
  const size_t appearance = appearance_params().size();
  for (const KindSpec& s : catalogue()) {
    // Grids pack their asset's samples (GridNodesPackTheirGridAndShareOneCopyOfEach);
    // kinds without slots (plain Booleans) have nothing to pack.
    if (!s.lowering.in_field || sdf::op_row(s.lowering.op).form == sdf::OpForm::kGrid || s.lowering.slots == 0)
      continue;
    SCOPED_TRACE(s.name);
    SceneGraph g;
    std::vector<NodeId> children;
    for (int i = 0; i < s.min_children; ++i) children.push_back(must_add(g, NodeKind::kSphere, {{"radius", {0.5f + 0.25f * float(i)}}}));
    const NodeId id = must_add(g, s.kind, {}, children);
    ASSERT_NE(id, kNoNode);
    auto own_slots = [&](const FlatScene& flat) {
      for (const NodeSlots& ns : flat.slots)
        if (ns.node == id)
          return std::vector<vec4>(flat.program.params.begin() + ns.first,
                                   flat.program.params.begin() + ns.first + s.lowering.slots);
      ADD_FAILURE() << "the node has no slots";
      return std::vector<vec4>{};
    };
    const std::vector<vec4> before = own_slots(flatten_scene(g));
    ASSERT_EQ(before.size(), s.lowering.slots);
    const size_t own = s.params.size() - (s.category == NodeCategory::kPrimitive ? appearance : 0);
    for (size_t i = 0; i < own; ++i) {
      // A primitive's colour goes to its first appearance slot, with the appearance.
      if (s.category == NodeCategory::kPrimitive && std::strcmp(s.params[i].name, "color") == 0) continue;
      const ParamSpec& spec = s.params[i];
      SCOPED_TRACE(spec.name);
      SceneGraph edited = g;
      const std::vector<float> current = g.param(id, spec.name);
      bool accepted = false;
      for (int n = 0; !accepted; ++n) {
        const std::optional<float> v = other_value(spec, current[0], n);
        if (!v) break;
        std::vector<float> value = current;
        value[0] = *v;
        accepted = edited.set_params(id, {{spec.name, value}}).ok();
      }
      ASSERT_TRUE(accepted) << "no other value of the parameter is accepted";
      EXPECT_NE(own_slots(flatten_scene(edited)), before) << "the parameter changes none of the node's slots";
    }
  }
}

}  // namespace
}  // namespace dfm::scene
