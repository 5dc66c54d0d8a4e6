// Culling (sdf/culling.h, issue 17): the bounds keep their promise for every kind (the
// object's field is at least kappa times the distance to its box outside the box), the
// BVH is well formed, and the culled CPU evaluation equals the unculled one exactly on
// random scenes of every kind, smooth operators reaching across bound edges included.
// Scenes are built through the scene graph, so the parameters are packed as in use.
#include <glm/glm.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <set>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "scene/flatten.h"
#include "scene/graph.h"
#include "scene/image_test_util.h"
#include "scene/scene_test_util.h"
#include "scene/serialization.h"
#include "sdf/culling.h"
#include "sdf/evaluator.h"
#include "sdf/glsl.h"

namespace dfm::sdf {
namespace {

using glm::vec3;
using scene::AssetId;
using scene::FlatScene;
using scene::NodeId;
using scene::NodeKind;
using scene::ParamList;
using scene::SceneGraph;
using scene::test_util::must_add;

// Object `index` of `program` as a program of its own (its stretch of object_code).
Program object_program(const Program& program, size_t index) {
  Program sub;
  const SceneObject& o = program.objects.at(index);
  sub.code.assign(program.object_code.begin() + long(o.begin), program.object_code.begin() + long(o.end));
  sub.params = program.params;
  sub.grids = program.grids;
  sub.images = program.images;
  sub.leaf_pick_ids = program.leaf_pick_ids;
  EXPECT_TRUE(compute_stack_depths(sub));
  return sub;
}

bool is_empty_box(const ObjectBounds& b) { return !glm::all(glm::lessThanEqual(b.lo, b.hi)); }

// Checks every object's promise at `samples` random points around its box (within three
// times its size, and some far away).
void check_promises(const Program& program, uint32_t seed, int samples = 400) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  for (size_t i = 0; i < program.objects.size(); ++i) {
    const ObjectBounds& b = program.object_bounds.at(i);
    if (!b.bounded) continue;
    const Program sub = object_program(program, i);
    if (is_empty_box(b)) {
      // The empty field, exactly, everywhere.
      for (int k = 0; k < 20; ++k) {
        const vec3 p(10.0f * u(rng), 10.0f * u(rng), 10.0f * u(rng));
        const Sample s = evaluate_distance(sub, p, EvalPath::kWhole);
        ASSERT_EQ(s.distance, kEmptyDistance) << "object " << i;
        ASSERT_EQ(s.id, 0u);
      }
      continue;
    }
    ASSERT_GT(b.kappa, 0.0f);
    ASSERT_LE(b.kappa, 1.0f);
    const vec3 centre = 0.5f * (b.lo + b.hi);
    const vec3 half = 0.5f * (b.hi - b.lo) + vec3(1e-3f);
    std::vector<vec3> points;
    for (int k = 0; k < samples; ++k) {
      vec3 p;
      do {
        const float reach = k % 10 == 0 ? 30.0f : (k % 3 == 0 ? 1.1f : 3.0f);
        p = centre + reach * half * vec3(u(rng), u(rng), u(rng));
      } while (box_distance(p, b.lo, b.hi) <= 0.0f);
      points.push_back(p);
    }
    std::vector<float> d(points.size());
    evaluate_distances(sub, points.data(), points.size(), d.data(), nullptr, 1, nullptr, EvalPath::kWhole);
    for (size_t k = 0; k < points.size(); ++k) {
      const float bound = b.kappa * box_distance(points[k], b.lo, b.hi);
      ASSERT_GE(d[k], bound * (1.0f - 1e-5f))
          << "object " << i << " at " << points[k].x << ", " << points[k].y << ", " << points[k].z
          << " box " << b.lo.x << " " << b.lo.y << " " << b.lo.z << " .. " << b.hi.x << " " << b.hi.y
          << " " << b.hi.z << " kappa " << b.kappa;
    }
  }
}

// The BVH's structure: every bounded, non-empty object once, the rest in
// unbounded_objects (ascending) or empty; node boxes contain what is below them and
// kappa is the smallest below; leaves hold at most kBvhLeafSize objects.
void check_bvh(const Program& program) {
  const size_t n = program.objects.size();
  ASSERT_EQ(program.object_bounds.size(), n);
  std::vector<int> seen(n, 0);
  for (uint32_t o : program.bvh_objects) ++seen.at(o);
  for (size_t i = 0; i < n; ++i) {
    const ObjectBounds& b = program.object_bounds[i];
    const bool in_bvh = b.bounded && !is_empty_box(b);
    ASSERT_EQ(seen[i], in_bvh ? 1 : 0) << "object " << i;
  }
  ASSERT_TRUE(std::is_sorted(program.unbounded_objects.begin(), program.unbounded_objects.end()));
  for (uint32_t o : program.unbounded_objects) ASSERT_FALSE(program.object_bounds.at(o).bounded);
  size_t unbounded = 0;
  for (const ObjectBounds& b : program.object_bounds) unbounded += !b.bounded;
  ASSERT_EQ(program.unbounded_objects.size(), unbounded);
  if (program.bvh_objects.empty()) {
    ASSERT_TRUE(program.bvh.empty());
    return;
  }
  ASSERT_FALSE(program.bvh.empty());
  // Walk from the root: every node reached once, every object slot covered once.
  std::vector<int> reached(program.bvh.size(), 0);
  std::vector<int> slots(program.bvh_objects.size(), 0);
  std::vector<uint32_t> todo{0};
  auto contains = [](const BvhNode& outer, vec3 lo, vec3 hi) {
    return glm::all(glm::lessThanEqual(outer.lo, lo)) && glm::all(glm::lessThanEqual(hi, outer.hi));
  };
  while (!todo.empty()) {
    const uint32_t i = todo.back();
    todo.pop_back();
    ASSERT_LT(i, program.bvh.size());
    ++reached[i];
    const BvhNode& node = program.bvh[i];
    if (node.count > 0) {
      ASSERT_LE(node.count, kBvhLeafSize);
      for (uint32_t k = node.first; k < node.first + node.count; ++k) {
        ++slots.at(k);
        const ObjectBounds& b = program.object_bounds[program.bvh_objects[k]];
        ASSERT_TRUE(contains(node, b.lo, b.hi));
        ASSERT_LE(node.kappa, b.kappa);
      }
    } else {
      ASSERT_LT(node.first + 1, program.bvh.size());
      for (uint32_t c = node.first; c <= node.first + 1; ++c) {
        ASSERT_TRUE(contains(node, program.bvh[c].lo, program.bvh[c].hi));
        ASSERT_LE(node.kappa, program.bvh[c].kappa);
        todo.push_back(c);
      }
    }
  }
  for (int r : reached) ASSERT_EQ(r, 1);
  for (int s : slots) ASSERT_EQ(s, 1);
}

// Culled against unculled at `points`: the same distances bit for bit as program.code,
// and the same distances, pick ids and leaves as the plain fold over the objects.
void expect_culled_equals_unculled(const Program& program, const std::vector<vec3>& points) {
  const size_t n = points.size();
  std::vector<float> whole(n), objects(n), culled(n);
  std::vector<uint32_t> ids_objects(n), ids_culled(n);
  std::vector<int32_t> leaves_objects(n), leaves_culled(n);
  evaluate_distances(program, points.data(), n, whole.data(), nullptr, 0, nullptr, EvalPath::kWhole);
  evaluate_distances(program, points.data(), n, objects.data(), ids_objects.data(), 0, leaves_objects.data(),
                     EvalPath::kObjects);
  evaluate_distances(program, points.data(), n, culled.data(), ids_culled.data(), 0, leaves_culled.data(),
                     EvalPath::kCulled);
  size_t mismatches = 0;
  for (size_t i = 0; i < n && mismatches < 5; ++i) {
    const bool ok = whole[i] == objects[i] && objects[i] == culled[i] && ids_objects[i] == ids_culled[i] &&
                    leaves_objects[i] == leaves_culled[i];
    if (!ok) {
      ++mismatches;
      ADD_FAILURE() << "point " << i << " (" << points[i].x << ", " << points[i].y << ", " << points[i].z
                    << "): whole " << whole[i] << " objects " << objects[i] << " culled " << culled[i]
                    << " leaves " << leaves_objects[i] << " / " << leaves_culled[i];
    }
  }
}

// ---- per kind ----

class Rng {
 public:
  explicit Rng(uint32_t seed) : rng_(seed) {}
  float uniform(float lo, float hi) { return std::uniform_real_distribution<float>(lo, hi)(rng_); }
  int integer(int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(rng_); }
  bool chance(double p) { return std::bernoulli_distribution(p)(rng_); }
  vec3 vec(float lo, float hi) { return vec3(uniform(lo, hi), uniform(lo, hi), uniform(lo, hi)); }
  std::vector<float> list(vec3 v) { return {v.x, v.y, v.z}; }
  std::vector<float> quat() {
    glm::vec4 q(uniform(-1, 1), uniform(-1, 1), uniform(-1, 1), uniform(-1, 1));
    if (glm::length(q) < 0.1f) q = glm::vec4(0, 0, 0, 1);
    q = glm::normalize(q);
    return {q.x, q.y, q.z, q.w};
  }

 private:
  std::mt19937 rng_;
};

// The primitives with random parameters in their catalogue ranges.
const NodeKind kPrimitives[] = {NodeKind::kSphere,    NodeKind::kBox,        NodeKind::kCylinder,
                                NodeKind::kCone,      NodeKind::kTorus,      NodeKind::kCapsule,
                                NodeKind::kRoundedBox, NodeKind::kHexPrism,  NodeKind::kEllipsoid,
                                NodeKind::kPlane,     NodeKind::kHalfSpace,  NodeKind::kDistanceGrid};

struct SceneMaker {
  SceneGraph& g;
  Rng& r;
  AssetId grid = scene::kNoAsset;  // a sampled sphere
  NodeId image_material = scene::kNoNode;

  // A grid asset, and (`image`) an image material for displacement maps, which without
  // one are not made.
  void add_assets(bool image = true) {
    SceneGraph analytic;
    must_add(analytic, NodeKind::kSphere, {{"radius", {0.7f}}});
    grid = scene::test_util::must_add_grid(g, scene::test_util::sample_scene(analytic, vec3(-1.0f), 0.2f, glm::ivec3(11)));
    if (!image) return;
    const AssetId id = scene::test_util::must_add_image(g, 7);
    image_material = must_add(g, NodeKind::kMaterial, {{"type", {1}}, {"image", {float(id)}}});
  }

  NodeId primitive(NodeKind k, float scale = 1.0f) {
    auto len = [&](float lo, float hi) { return scale * r.uniform(lo, hi); };
    ParamList p;
    switch (k) {
      case NodeKind::kSphere: p = {{"radius", {len(0.1f, 1.5f)}}}; break;
      case NodeKind::kBox:
        p = {{"size", {len(0.1f, 2), len(0.1f, 2), len(0.1f, 2)}}, {"exact", {float(r.integer(0, 1))}}};
        break;
      case NodeKind::kCylinder: case NodeKind::kCapsule: case NodeKind::kHexPrism:
        p = {{"radius", {len(0.1f, 1.2f)}}, {"height", {len(0.1f, 2.5f)}}};
        break;
      case NodeKind::kCone:
        // Tall and flat cones both: theta from near 0 to near 90 degrees.
        p = {{"radius", {len(0.05f, 2.0f)}}, {"height", {len(0.05f, 2.0f)}}};
        break;
      case NodeKind::kTorus:
        p = {{"outer_radius", {len(0.1f, 1.5f)}}, {"inner_radius", {len(0.05f, 1.0f)}}};
        break;
      case NodeKind::kRoundedBox: {
        const vec3 s(len(0.2f, 2), len(0.2f, 2), len(0.2f, 2));
        // The catalogue keeps the radius within half the smallest extent.
        const float radius = 0.5f * std::min(s.x, std::min(s.y, s.z)) * r.uniform(0, 1);
        p = {{"size", r.list(s)}, {"radius", {radius}}};
        break;
      }
      case NodeKind::kEllipsoid: p = {{"radii", {len(0.1f, 2), len(0.1f, 2), len(0.1f, 2)}}}; break;
      case NodeKind::kPlane: p = {{"normal", r.list(r.vec(-1, 1) + vec3(0, 0.01f, 0))}, {"offset", {r.uniform(-2, 2)}}}; break;
      case NodeKind::kHalfSpace:
        p = {{"axis", {float(r.integer(0, 2))}}, {"offset", {r.uniform(-1, 1)}}, {"flip", {float(r.integer(0, 1))}}};
        break;
      case NodeKind::kDistanceGrid:
        p = {{"grid", {float(r.chance(0.75) ? grid : scene::kNoAsset)}}};  // some name nothing: empty
        break;
      default: ADD_FAILURE() << "not a primitive"; break;
    }
    if (image_material != scene::kNoNode && k != NodeKind::kDistanceGrid && k != NodeKind::kPlane &&
        k != NodeKind::kHalfSpace && r.chance(0.15)) {
      p.push_back({"displacement", {float(image_material)}});
      p.push_back({"displacement_amount", {r.uniform(-0.3f, 0.3f)}});
    }
    return must_add(g, k, p);
  }

  NodeId random_primitive(bool allow_unbounded) {
    for (;;) {
      const NodeKind k = kPrimitives[r.integer(0, 11)];
      if (!allow_unbounded && (k == NodeKind::kPlane || k == NodeKind::kHalfSpace)) continue;
      return primitive(k);
    }
  }

  NodeId transform(NodeKind k, std::vector<NodeId> children) {
    ParamList p;
    switch (k) {
      case NodeKind::kRigidTransform: p = {{"translation", r.list(r.vec(-3, 3))}, {"rotation", r.quat()}}; break;
      case NodeKind::kUniformScale: p = {{"factor", {r.uniform(0.3f, 3.0f)}}}; break;
      case NodeKind::kScale: p = {{"factors", r.list(r.vec(0.3f, 3.0f))}}; break;
      case NodeKind::kRepeat:
        // Some with every period 0 (the identity), most repeating along one axis.
        p = {{"period", r.chance(0.2) ? std::vector<float>{0, 0, 0} : std::vector<float>{0, 0, r.uniform(3, 6)}}};
        break;
      case NodeKind::kRepeatFinite:
        p = {{"period", r.list(r.vec(1.0f, 4.0f))},
             {"count", {float(r.integer(1, 4)), float(r.integer(1, 3)), float(r.integer(1, 3))}}};
        break;
      case NodeKind::kMirror: p = {{"axes", {float(r.integer(0, 1)), float(r.integer(0, 1)), float(r.integer(0, 1))}}}; break;
      case NodeKind::kShear: {
        const int axis = r.integer(0, 2);
        p = {{"factor", {r.uniform(-2.0f, 2.0f)}}, {"axis", {float(axis)}}, {"by", {float((axis + r.integer(1, 2)) % 3)}}};
        break;
      }
      case NodeKind::kTwist: case NodeKind::kBend:
        p = {{"rate", {r.uniform(-2.0f, 2.0f)}}, {"radius", {2.0f}}};
        break;
      case NodeKind::kHyperize:
        p = {{"exponent", {r.uniform(1.0f, 32.0f)}}, {"axis", {float(r.integer(0, 2))}},
             {"center", r.list(r.vec(-0.5f, 0.5f))}};
        break;
      default: ADD_FAILURE() << "not a transform"; break;
    }
    return must_add(g, k, p, std::move(children));
  }

  NodeId effect(NodeKind k, std::vector<NodeId> children) {
    ParamList p;
    switch (k) {
      case NodeKind::kDilate: p = {{"radius", {r.uniform(-0.3f, 0.5f)}}}; break;
      case NodeKind::kShell: p = {{"thickness", {r.uniform(0.01f, 0.5f)}}}; break;
      case NodeKind::kDisplace:
        p = {{"amplitude", {r.uniform(-0.4f, 0.4f)}}, {"frequency", {r.uniform(0.5f, 4.0f)}},
             {"octaves", {float(r.integer(1, 5))}}};
        break;
      default: ADD_FAILURE() << "not an effect"; break;
    }
    return must_add(g, k, p, std::move(children));
  }

  // A Boolean; smooth and chamfer radii large enough that blends reach across the
  // operands' boxes.
  NodeId boolean(NodeKind k, std::vector<NodeId> children) {
    ParamList p;
    if (k == NodeKind::kMorph) {
      p = {{"weights", {r.uniform(0, 2), r.chance(0.2) ? 0.0f : r.uniform(0, 2), r.uniform(0, 2)}}};
    } else if (k == NodeKind::kBlend) {
      p = {{"center", r.list(r.vec(-1, 1))}, {"radius", {r.uniform(0.2f, 2.0f)}}};
    } else if (scene::find_param(scene::kind_spec(k), "radius") >= 0) {
      p = {{"radius", {r.uniform(0.05f, 2.0f)}}};
    }
    return must_add(g, k, p, std::move(children));
  }
};

const NodeKind kTransforms[] = {NodeKind::kRigidTransform, NodeKind::kUniformScale, NodeKind::kScale,
                                NodeKind::kRepeat,         NodeKind::kRepeatFinite, NodeKind::kMirror,
                                NodeKind::kShear,          NodeKind::kTwist,        NodeKind::kBend,
                                NodeKind::kHyperize};
const NodeKind kEffects[] = {NodeKind::kDilate, NodeKind::kShell, NodeKind::kDisplace};
const NodeKind kBooleans[] = {NodeKind::kUnion, NodeKind::kIntersection, NodeKind::kDifference,
                              NodeKind::kSmoothUnion, NodeKind::kSmoothIntersection,
                              NodeKind::kSmoothDifference, NodeKind::kChamferUnion,
                              NodeKind::kChamferIntersection, NodeKind::kChamferDifference,
                              NodeKind::kMorph, NodeKind::kBlend};

TEST(Culling, EveryPrimitiveKeepsItsPromise) {
  for (NodeKind k : kPrimitives) {
    for (uint32_t trial = 0; trial < 20; ++trial) {
      SceneGraph g;
      Rng r(1000 * uint32_t(k) + trial);
      SceneMaker m{g, r};
      m.add_assets(trial % 5 == 0);
      m.primitive(k);
      const FlatScene flat = scene::flatten_scene(g);
      ASSERT_EQ(flat.program.objects.size(), 1u);
      const ObjectBounds& b = flat.program.object_bounds[0];
      const bool unbounded = k == NodeKind::kPlane || k == NodeKind::kHalfSpace;
      EXPECT_EQ(b.bounded, !unbounded) << scene::kind_spec(k).name;
      check_promises(flat.program, trial);
      if (HasFatalFailure()) {
        ADD_FAILURE() << scene::kind_spec(k).name << " trial " << trial;
        return;
      }
    }
  }
}

TEST(Culling, EveryTransformEffectAndBooleanKeepsItsPromise) {
  uint32_t seed = 1;
  for (int trial = 0; trial < 8; ++trial) {
    for (NodeKind t : kTransforms) {
      SceneGraph g;
      Rng r(seed++);
      SceneMaker m{g, r};
      m.add_assets(trial % 4 == 0);
      // Off-centre children, so maps about the origin (mirror, twist, bend, hyperize)
      // move them.
      const NodeId a = m.transform(NodeKind::kRigidTransform, {m.random_primitive(false)});
      const NodeId b = m.random_primitive(false);
      m.transform(t, {a, b});
      check_promises(scene::flatten_scene(g).program, seed);
      if (HasFatalFailure()) return (void)(ADD_FAILURE() << scene::kind_spec(t).name);
    }
    for (NodeKind e : kEffects) {
      SceneGraph g;
      Rng r(seed++);
      SceneMaker m{g, r};
      m.add_assets(trial % 4 == 1);
      m.effect(e, {m.transform(NodeKind::kRigidTransform, {m.random_primitive(false)}), m.random_primitive(false)});
      check_promises(scene::flatten_scene(g).program, seed);
      if (HasFatalFailure()) return (void)(ADD_FAILURE() << scene::kind_spec(e).name);
    }
    for (NodeKind op : kBooleans) {
      SceneGraph g;
      Rng r(seed++);
      SceneMaker m{g, r};
      m.add_assets(trial % 4 == 2);
      std::vector<NodeId> operands;
      const int count = op == NodeKind::kBlend ? 2 : (op == NodeKind::kMorph ? r.integer(2, 3) : r.integer(2, 4));
      for (int i = 0; i < count; ++i)
        operands.push_back(m.transform(NodeKind::kRigidTransform, {m.random_primitive(r.chance(0.2))}));
      // A plain union is split into objects: nest it so it is one.
      const NodeId folded = m.boolean(op, operands);
      if (op == NodeKind::kUnion) m.effect(NodeKind::kDilate, {folded});
      const FlatScene flat = scene::flatten_scene(g);
      ASSERT_EQ(flat.program.objects.size(), 1u);
      check_promises(flat.program, seed);
      if (HasFatalFailure()) return (void)(ADD_FAILURE() << scene::kind_spec(op).name);
    }
  }
}

// The kappas derived in culling.cpp are not only safe but tight where the derivation
// says so: the cone's worst direction, the exact kinds along an axis.
TEST(Culling, BoundsAreTightWhereTheDerivationIsExact) {
  for (const float h : {0.3f, 1.0f, 2.5f}) {
    const float radius = 1.0f;
    SceneGraph g;
    must_add(g, NodeKind::kCone, {{"radius", {radius}}, {"height", {h}}});
    const FlatScene flat = scene::flatten_scene(g);
    const ObjectBounds& b = flat.program.object_bounds[0];
    const float theta = std::atan(radius / h);
    EXPECT_NEAR(b.kappa, std::cos(0.78539816f + 0.5f * theta), 1e-4f);
    // Beyond the rim, in the direction where the cap and side terms are equal: the field
    // is kappa times the distance to the rim, which is the box's corner edge.
    const float phi = 0.78539816f - 0.5f * theta;
    const vec3 p(radius + 0.5f * std::cos(phi), h + 0.5f * std::sin(phi), 0.0f);
    const float field = evaluate_distance(flat.program, p, EvalPath::kWhole).distance;
    const float bound = b.kappa * box_distance(p, b.lo, b.hi);
    EXPECT_GE(field, bound);
    EXPECT_LT(field, bound * 1.001f) << "h " << h;
  }
  // Exact kinds: field equals the bound along an axis.
  SceneGraph g;
  must_add(g, NodeKind::kHexPrism, {{"radius", {1.0f}}, {"height", {1.0f}}});
  const FlatScene flat = scene::flatten_scene(g);
  const ObjectBounds& b = flat.program.object_bounds[0];
  EXPECT_NEAR(b.hi.z, 1.0f, 1e-3f);  // the apothem
  EXPECT_NEAR(b.hi.x, 2.0f / std::sqrt(3.0f), 1e-3f);  // the circumradius
  EXPECT_NEAR(b.kappa, 1.0f, 1e-4f);
  for (const vec3 p : {vec3(3, 0, 0), vec3(0, 0, 3), vec3(0, 2, 0)}) {
    const float field = evaluate_distance(flat.program, p, EvalPath::kWhole).distance;
    EXPECT_NEAR(field, b.kappa * box_distance(p, b.lo, b.hi), 1e-3f);
  }
  // A sphere's box is its own, padded by no more than rounding needs.
  SceneGraph s;
  must_add(s, NodeKind::kSphere, {{"radius", {2.0f}}});
  const ObjectBounds sb = scene::flatten_scene(s).program.object_bounds[0];
  EXPECT_NEAR(sb.hi.x, 2.0f, 1e-3f);
  EXPECT_NEAR(sb.lo.y, -2.0f, 1e-3f);
}

TEST(Culling, UnboundedAndEmptyObjects) {
  SceneGraph g;
  Rng r(3);
  SceneMaker m{g, r};
  m.add_assets();
  must_add(g, NodeKind::kPlane);                                                     // 0: unbounded
  must_add(g, NodeKind::kDistanceGrid);                                              // 1: empty
  must_add(g, NodeKind::kRepeat, {{"period", {0, 2, 0}}}, {must_add(g, NodeKind::kSphere)});  // 2: unbounded
  must_add(g, NodeKind::kIntersection, {}, {must_add(g, NodeKind::kSphere), must_add(g, NodeKind::kDistanceGrid)});  // 3: empty
  must_add(g, NodeKind::kDifference, {}, {must_add(g, NodeKind::kDistanceGrid), must_add(g, NodeKind::kSphere)});    // 4: empty
  must_add(g, NodeKind::kBend, {{"rate", {1.0f}}}, {must_add(g, NodeKind::kDistanceGrid)});  // 5: empty, bent
  const FlatScene flat = scene::flatten_scene(g);
  const Program& p = flat.program;
  ASSERT_EQ(p.objects.size(), 6u);
  EXPECT_EQ(p.unbounded_objects, (std::vector<uint32_t>{0, 2}));
  for (uint32_t i : {1u, 3u, 4u, 5u}) {
    EXPECT_TRUE(p.object_bounds[i].bounded) << i;
    EXPECT_TRUE(is_empty_box(p.object_bounds[i])) << i;
  }
  EXPECT_TRUE(p.bvh.empty());
  check_bvh(p);
  check_promises(p, 4);
  // Only empty objects: the culled evaluation falls back to the plain fold, kEmptyDistance.
  SceneGraph e;
  must_add(e, NodeKind::kDistanceGrid);
  must_add(e, NodeKind::kDistanceGrid);
  const FlatScene flat_e = scene::flatten_scene(e);
  EXPECT_EQ(evaluate_distance(flat_e.program, vec3(1, 2, 3), EvalPath::kCulled).distance, kEmptyDistance);
  expect_culled_equals_unculled(flat_e.program, {vec3(0), vec3(100, 0, 0)});
}

// ---- random scenes of every kind ----

// About `nodes` nodes: objects of every primitive under chains of every transform and
// effect, grouped by every Boolean (smooth radii up to 2, wider than many operands) and
// nested plain unions, spread over `extent`.
SceneGraph random_scene(uint32_t seed, size_t nodes, float extent) {
  SceneGraph g;
  Rng r(seed);
  SceneMaker m{g, r};
  m.add_assets();
  auto decorated = [&](bool allow_unbounded) {
    NodeId n = m.random_primitive(allow_unbounded);
    const int chain = r.integer(0, 3);
    for (int i = 0; i < chain; ++i) {
      if (r.chance(0.7)) {
        NodeKind t = kTransforms[r.integer(0, 9)];
        if (t == NodeKind::kRepeat && !allow_unbounded) t = NodeKind::kMirror;
        n = m.transform(t, {n});
      } else {
        n = m.effect(kEffects[r.integer(0, 2)], {n});
      }
    }
    return n;
  };
  auto placed = [&](NodeId n) {
    return must_add(g, NodeKind::kRigidTransform,
                    {{"translation", r.list(r.vec(-extent, extent))}, {"rotation", r.quat()}}, {n});
  };
  std::vector<NodeId> pending;
  while (g.nodes().size() < nodes) {
    const double roll = r.uniform(0, 1);
    if (roll < 0.02) {
      must_add(g, NodeKind::kPlane, {{"normal", {0, 1, 0}}, {"offset", {-extent - 2.0f}}});
    } else if (roll < 0.45) {
      placed(decorated(r.chance(0.05)));
    } else if (roll < 0.85) {
      // A Boolean of nearby operands, with radii that cross their bounds.
      const NodeKind op = kBooleans[r.integer(0, 10)];
      const int count = op == NodeKind::kBlend ? 2 : (op == NodeKind::kMorph ? r.integer(2, 3) : r.integer(2, 4));
      std::vector<NodeId> operands;
      for (int i = 0; i < count; ++i) operands.push_back(m.transform(NodeKind::kRigidTransform, {decorated(r.chance(0.05))}));
      NodeId n = m.boolean(op, operands);
      if (r.chance(0.3)) n = m.effect(kEffects[r.integer(0, 2)], {n});
      placed(n);
    } else {
      // Nested plain unions and transforms (split into objects).
      std::vector<NodeId> kids;
      const int count = r.integer(1, 4);
      for (int i = 0; i < count; ++i) kids.push_back(m.transform(NodeKind::kRigidTransform, {decorated(false)}));
      NodeId n = must_add(g, NodeKind::kUnion, {}, kids);
      if (r.chance(0.5)) n = m.transform(kTransforms[r.integer(0, 2)], {n});
      placed(n);
    }
  }
  return g;
}

// Points for the comparison: uniform over the scene, and clustered around object boxes
// at a few scales, so that many lie near surfaces and on blend regions.
std::vector<vec3> comparison_points(const Program& program, size_t count, float extent, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  std::vector<vec3> points;
  points.reserve(count);
  std::vector<size_t> boxed;
  for (size_t i = 0; i < program.object_bounds.size(); ++i)
    if (program.object_bounds[i].bounded && !is_empty_box(program.object_bounds[i])) boxed.push_back(i);
  while (points.size() < count) {
    if (points.size() % 3 == 0 || boxed.empty()) {
      points.push_back((extent + 4.0f) * vec3(u(rng), u(rng), u(rng)));
      continue;
    }
    const ObjectBounds& b = program.object_bounds[boxed[size_t(rng() % boxed.size())]];
    const vec3 c = 0.5f * (b.lo + b.hi), h = 0.5f * (b.hi - b.lo);
    const float reach = (points.size() % 3 == 1) ? 0.6f : 1.5f;
    points.push_back(c + reach * h * vec3(u(rng), u(rng), u(rng)));
  }
  return points;
}

TEST(Culling, CulledEqualsUnculledOnRandomScenesOfEveryKind) {
  for (uint32_t seed : {11u, 12u}) {
    const float extent = 12.0f;
    const SceneGraph g = random_scene(seed, 1000, extent);
    // Every kind of the distance field is there, and displacement maps and empty grids.
    std::set<NodeKind> kinds;
    bool displaced = false, empty_grid = false;
    for (const auto& [id, n] : g.nodes()) {
      kinds.insert(n.kind);
      const std::vector<float> d = g.param(id, "displacement");
      displaced = displaced || (!d.empty() && d[0] != 0.0f);
      empty_grid = empty_grid || (n.kind == NodeKind::kDistanceGrid && !g.node_grid(id));
    }
    for (NodeKind k : kPrimitives) EXPECT_TRUE(kinds.count(k)) << scene::kind_spec(k).name;
    for (NodeKind k : kEffects) EXPECT_TRUE(kinds.count(k)) << scene::kind_spec(k).name;
    for (NodeKind k : kTransforms) EXPECT_TRUE(kinds.count(k)) << scene::kind_spec(k).name;
    for (NodeKind k : kBooleans) EXPECT_TRUE(kinds.count(k)) << scene::kind_spec(k).name;
    EXPECT_TRUE(displaced);
    EXPECT_TRUE(empty_grid);
    const FlatScene flat = scene::flatten_scene(g);
    const Program& program = flat.program;
    ASSERT_GT(program.objects.size(), 100u);
    EXPECT_GT(program.bvh_objects.size(), program.objects.size() / 2);
    check_bvh(program);
    if (HasFatalFailure()) return;
    check_promises(program, seed, 100);
    if (HasFatalFailure()) return;
    expect_culled_equals_unculled(program, comparison_points(program, 100000, extent, seed));
    if (HasFailure()) return;
  }
}

TEST(Culling, ParameterEditsRebuildTheBounds) {
  SceneGraph g;
  std::vector<NodeId> transforms;
  for (int i = 0; i < 20; ++i) {
    const NodeId s = must_add(g, NodeKind::kSphere, {{"radius", {0.5f}}});
    transforms.push_back(must_add(g, NodeKind::kRigidTransform, {{"translation", {2.0f * float(i), 0, 0}}}, {s}));
  }
  FlatScene flat = scene::flatten_scene(g);
  EXPECT_NEAR(flat.program.object_bounds[3].lo.x, 5.5f, 1e-3f);
  ASSERT_TRUE(g.set_params(transforms[3], {{"translation", {0, 10, 0}}}).ok());
  scene::pack_parameters(g, flat);
  EXPECT_NEAR(flat.program.object_bounds[3].lo.y, 9.5f, 1e-3f);
  check_bvh(flat.program);
  // The moved sphere is found at its new place, not its old.
  EXPECT_NEAR(evaluate_distance(flat.program, vec3(0, 10, 0), EvalPath::kCulled).distance, -0.5f, 1e-6f);
  EXPECT_NEAR(evaluate_distance(flat.program, vec3(6, 0, 0), EvalPath::kCulled).distance, 1.5f, 1e-6f);
  expect_culled_equals_unculled(flat.program, comparison_points(flat.program, 5000, 40.0f, 9));
}

TEST(Culling, TiesKeepTheLowerObject) {
  SceneGraph g;
  // Twenty identical spheres at the same place, each under its own transform: every
  // point ties; the first object's leaf wins, as in the unculled fold.
  for (int i = 0; i < 20; ++i)
    must_add(g, NodeKind::kRigidTransform, {{"translation", {1, 2, 3}}}, {must_add(g, NodeKind::kSphere)});
  const FlatScene flat = scene::flatten_scene(g);
  for (const vec3 p : {vec3(0), vec3(1, 2, 3), vec3(-5, 4, 9)}) {
    int32_t leaf = -2;
    float d = 0;
    evaluate_distances(flat.program, &p, 1, &d, nullptr, 1, &leaf, EvalPath::kCulled);
    EXPECT_EQ(leaf, 0);
    EXPECT_EQ(d, evaluate_distance(flat.program, p, EvalPath::kWhole).distance);
  }
  expect_culled_equals_unculled(flat.program, comparison_points(flat.program, 2000, 5.0f, 2));
}

// Spheres and boxes alternating, each under its own rigid transform, on a grid 2 apart:
// the scale benchmark's scene, built as the flattener would (program.code a union of the
// objects' code), since building 20,000 nodes through the graph's edits is slow today.
Program grid_program(int count) {
  Program p;
  p.params.assign(4, glm::vec4(0.0f));  // where lighting would be
  const int side = int(std::ceil(std::cbrt(double(count))));
  for (int i = 0; i < count; ++i) {
    const vec3 t = 2.0f * vec3(float(i % side), float((i / side) % side), float(i / (side * side)));
    const uint32_t slot = uint32_t(p.params.size());
    // A translation by t (tr_rigid's slots): the identity rotation, then t.
    p.params.push_back(glm::vec4(0, 0, 0, 1));
    p.params.push_back(glm::vec4(t, 0));
    const bool box = i % 2 == 1;
    p.params.push_back(box ? glm::vec4(0.6f, 0.6f, 0.6f, 1.0f) : glm::vec4(0.35f, 0, 0, 0));
    const uint32_t begin = uint32_t(p.object_code.size());
    p.object_code.push_back({OpCode::kPushRigid, slot, 0});
    p.object_code.push_back({box ? OpCode::kBox : OpCode::kSphere, slot + 2, uint32_t(i)});
    p.object_code.push_back({OpCode::kPopPoint, 0, 0});
    p.objects.push_back({begin, uint32_t(p.object_code.size())});
    p.leaf_pick_ids.push_back(uint32_t(100 + i));
  }
  p.code = p.object_code;
  p.code.push_back({OpCode::kUnion, 0, uint32_t(count)});
  EXPECT_TRUE(compute_stack_depths(p));
  EXPECT_TRUE(compute_object_stack_depths(p));
  build_culling(p);
  return p;
}

TEST(Culling, TenThousandObjects) {
  const Program program = grid_program(10000);
  ASSERT_EQ(program.objects.size(), 10000u);
  EXPECT_TRUE(program.unbounded_objects.empty());
  EXPECT_EQ(program.bvh_objects.size(), 10000u);
  check_bvh(program);
  if (HasFatalFailure()) return;
  // Auto picks the culled path here; it equals the whole program everywhere.
  std::vector<vec3> points = comparison_points(program, 10000, 22.0f, 5);
  for (vec3& p : points) p += vec3(21.0f);
  std::vector<float> automatic(points.size()), whole(points.size());
  std::vector<uint32_t> ids(points.size());
  evaluate_distances(program, points.data(), points.size(), automatic.data(), ids.data());
  evaluate_distances(program, points.data(), points.size(), whole.data(), nullptr, 0, nullptr, EvalPath::kWhole);
  for (size_t i = 0; i < points.size(); ++i) ASSERT_EQ(automatic[i], whole[i]) << i;
  // Near the first sphere: its id.
  EXPECT_EQ(evaluate_distance(program, vec3(0.1f, 0, 0)).id, 100u);
  expect_culled_equals_unculled(program, points);
}

// The same scene through the scene graph and the flattener: a generated scene file
// (parse_scene_json), the objects grouped under plain unions of 1,000.
SceneGraph grid_scene(int count) {
  using json = nlohmann::json;
  SceneGraph t;
  const NodeId a = must_add(t, NodeKind::kRigidTransform, {}, {must_add(t, NodeKind::kSphere, {{"radius", {0.35f}}})});
  const NodeId b = must_add(t, NodeKind::kRigidTransform, {}, {must_add(t, NodeKind::kBox, {{"size", {0.6f, 0.6f, 0.6f}}})});
  must_add(t, NodeKind::kUnion, {}, {a, b});
  json j = json::parse(scene::save_scene_json(t));
  json* field = nullptr;
  for (json& c : j["root"]["children"])
    if (c["kind"] == "distance_field") field = &c;
  const json group_template = (*field)["children"][0];
  uint32_t next = 100;
  json groups = json::array();
  const int side = int(std::ceil(std::cbrt(double(count))));
  for (int first = 0; first < count; first += 1000) {
    json group = group_template;
    group["id"] = next++;
    group["name"] = "Group " + std::to_string(first);
    group["children"] = json::array();
    for (int i = first; i < std::min(count, first + 1000); ++i) {
      json object = group_template["children"][i % 2];
      object["id"] = next++;
      object["name"] = "Place " + std::to_string(i);
      object["params"]["translation"] = {2.0f * float(i % side), 2.0f * float((i / side) % side),
                                         2.0f * float(i / (side * side))};
      object["children"][0]["id"] = next++;
      object["children"][0]["name"] = "Leaf " + std::to_string(i);
      group["children"].push_back(std::move(object));
    }
    groups.push_back(std::move(group));
  }
  (*field)["children"] = std::move(groups);
  j["next_id"] = next;
  scene::Result<SceneGraph> g = scene::parse_scene_json(j.dump());
  EXPECT_TRUE(g.ok()) << (g.ok() ? "" : g.status().message());
  return g.ok() ? std::move(g.value()) : SceneGraph();
}

TEST(Culling, TenThousandObjectsFlattened) {
  const SceneGraph g = grid_scene(10000);
  const FlatScene flat = scene::flatten_scene(g);
  const Program& program = flat.program;
  ASSERT_EQ(program.objects.size(), 10000u);
  EXPECT_TRUE(program.unbounded_objects.empty());
  EXPECT_EQ(program.bvh_objects.size(), 10000u);
  check_bvh(program);
  if (HasFatalFailure()) return;
  // The flattened objects' bounds match the hand-built program's, object by object.
  const Program hand = grid_program(10000);
  for (size_t i = 0; i < program.objects.size(); ++i) {
    ASSERT_EQ(program.object_bounds[i].lo, hand.object_bounds[i].lo) << i;
    ASSERT_EQ(program.object_bounds[i].hi, hand.object_bounds[i].hi) << i;
  }
  std::vector<vec3> points = comparison_points(program, 5000, 22.0f, 8);
  for (vec3& p : points) p += vec3(21.0f);
  expect_culled_equals_unculled(program, points);
}

}  // namespace
}  // namespace dfm::sdf
