// Scenes and helpers shared by the GL tests.
#pragma once

#include <cmath>
#include <memory>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "render/renderer.h"
#include "scene/camera.h"
#include "scene/graph.h"
#include "scene/scene_test_util.h"

namespace dfm::render::testing {

// The backends every GL test runs on. Both must work here (llvmpipe through EGL's
// device platform and through OSMesa); failing to create one is a test failure.
inline const BackendKind kBackends[] = {BackendKind::kEglDevice, BackendKind::kOsMesa};

inline std::string backend_test_name(const ::testing::TestParamInfo<BackendKind>& info) {
  std::string n = backend_kind_name(info.param);
  for (char& c : n)
    if (c == '-') c = '_';
  return n;
}

inline std::unique_ptr<Renderer> make_renderer(BackendKind kind) {
  scene::Result<std::unique_ptr<Renderer>> r = Renderer::create(kind);
  EXPECT_TRUE(r.ok()) << (r.ok() ? "" : r.status().message());
  return r.ok() ? std::move(r.value()) : nullptr;
}

inline scene::NodeId add(scene::SceneGraph& g, scene::NodeKind kind, scene::ParamList params,
                         std::vector<scene::NodeId> adopt = {}, scene::NodeId parent = scene::kNoNode) {
  return scene::test_util::must_add(g, kind, std::move(params), std::move(adopt), parent);
}

// The pixel (x, y from the top) of a w x h image where camera `c` sees world point `p`.
inline glm::ivec2 project(const scene::Camera& c, int w, int h, glm::vec3 p) {
  const glm::vec4 clip =
      scene::projection_matrix(c, float(w) / float(h)) * scene::view_matrix(c) * glm::vec4(p, 1.0f);
  const glm::vec2 ndc = glm::vec2(clip) / clip.w;
  return {int((ndc.x * 0.5f + 0.5f) * float(w)), int((0.5f - ndc.y * 0.5f) * float(h))};
}

inline scene::NodeId rigid(scene::SceneGraph& g, glm::vec3 t, glm::vec4 q, scene::NodeId child) {
  const glm::vec4 n = glm::normalize(q);
  return add(g, scene::NodeKind::kRigidTransform,
             {{"translation", {t.x, t.y, t.z}}, {"rotation", {n.x, n.y, n.z, n.w}}}, {child});
}

// Every operator, nested transforms, both scales, both box forms.
inline scene::SceneGraph make_csg_scene() {
  using scene::NodeKind;
  scene::SceneGraph g;
  add(g, NodeKind::kPlane, {{"normal", {0.1f, 1, 0.05f}}, {"offset", {-1.5f}}});
  const auto box = add(g, NodeKind::kBox, {{"size", {1.5f, 1.2f, 0.9f}}, {"exact", {0}}});
  const auto hole = add(g, NodeKind::kSphere, {{"radius", {0.8f}}});
  const auto diff = add(g, NodeKind::kDifference, {}, {box, hole});
  rigid(g, {-1.5f, 0.3f, 0.2f}, {0.2f, 0.4f, 0.1f, 0.9f}, diff);
  const auto cyl = add(g, NodeKind::kCylinder, {{"radius", {0.6f}}, {"height", {2.0f}}});
  const auto cube = add(g, NodeKind::kBox, {{"size", {1, 1, 1}}});
  const auto turned = rigid(g, {0, 0.2f, 0}, {0.0f, 0.38f, 0.0f, 0.92f}, cube);
  const auto inter = add(g, NodeKind::kIntersection, {}, {cyl, turned});
  const auto scaled = add(g, NodeKind::kUniformScale, {{"factor", {1.7f}}}, {inter});
  rigid(g, {1.2f, 0.0f, -1.0f}, {0, 0, 0, 1}, scaled);
  const auto cone = add(g, NodeKind::kCone, {{"radius", {0.5f}}, {"height", {1.0f}}});
  const auto torus = add(g, NodeKind::kTorus, {{"outer_radius", {0.6f}}, {"inner_radius", {0.15f}}});
  const auto u = add(g, NodeKind::kUnion, {}, {cone, torus});
  const auto squash = add(g, NodeKind::kScale, {{"factors", {2.0f, 0.5f, 1.0f}}}, {u});
  rigid(g, {0.5f, 1.4f, 1.5f}, {0.5f, 0.1f, 0.3f, 0.8f}, squash);
  add(g, NodeKind::kPointLight, {{"position", {3, 5, 4}}});
  return g;
}

// A seeded random scene: primitives of every kind under random transforms, effects and
// operators.
inline scene::SceneGraph make_random_scene(unsigned seed, int objects) {
  using scene::NodeKind;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> pos(-3, 3), size(0.2f, 1.5f), unit(-1, 1);
  scene::SceneGraph g;
  const NodeKind prims[] = {NodeKind::kSphere, NodeKind::kBox, NodeKind::kCylinder, NodeKind::kCone,
                            NodeKind::kTorus, NodeKind::kCapsule, NodeKind::kRoundedBox,
                            NodeKind::kHexPrism, NodeKind::kEllipsoid, NodeKind::kHalfSpace};
  std::vector<scene::NodeId> roots;
  for (int i = 0; i < objects; ++i) {
    const NodeKind k = prims[rng() % 10];
    scene::ParamList p;
    if (k == NodeKind::kSphere) p = {{"radius", {size(rng)}}};
    if (k == NodeKind::kBox) p = {{"size", {size(rng), size(rng), size(rng)}}, {"exact", {float(rng() % 2)}}};
    if (k == NodeKind::kCylinder || k == NodeKind::kCone || k == NodeKind::kCapsule || k == NodeKind::kHexPrism)
      p = {{"radius", {size(rng)}}, {"height", {size(rng)}}};
    if (k == NodeKind::kTorus) p = {{"outer_radius", {size(rng)}}, {"inner_radius", {0.5f * size(rng)}}};
    if (k == NodeKind::kRoundedBox) p = {{"size", {size(rng), size(rng), size(rng)}}, {"radius", {0.09f}}};
    if (k == NodeKind::kEllipsoid) p = {{"radii", {size(rng), size(rng), size(rng)}}};
    if (k == NodeKind::kHalfSpace)
      p = {{"axis", {float(rng() % 3)}}, {"offset", {0.5f * unit(rng)}}, {"flip", {float(rng() % 2)}}};
    scene::NodeId n = add(g, k, p);
    // A half-space is infinite: cut it down to a sphere's worth so it hides nothing else.
    if (k == NodeKind::kHalfSpace)
      n = add(g, NodeKind::kIntersection, {}, {n, add(g, NodeKind::kSphere, {{"radius", {size(rng)}}})});
    if (rng() % 3 == 0) n = add(g, NodeKind::kScale, {{"factors", {size(rng), size(rng), size(rng)}}}, {n});
    if (rng() % 4 == 0) n = add(g, NodeKind::kUniformScale, {{"factor", {size(rng)}}}, {n});
    if (rng() % 5 == 0) n = add(g, NodeKind::kMirror, {{"axes", {float(rng() % 2), 0, 1}}}, {n});
    if (rng() % 4 == 0) {
      const float axis = float(rng() % 3);
      n = add(g, NodeKind::kShear, {{"factor", {2.0f * unit(rng)}}, {"axis", {axis}}, {"by", {float((int(axis) + 1 + rng() % 2) % 3)}}}, {n});
    }
    if (rng() % 6 == 0)
      n = add(g, NodeKind::kRepeatFinite, {{"period", {3, 3, 3}}, {"count", {float(1 + rng() % 3), 1, 2}}}, {n});
    if (rng() % 7 == 0) n = add(g, NodeKind::kRepeat, {{"period", {0, 0, 4 + size(rng)}}}, {n});
    // Issue 5's domain maps and the displacement.
    if (rng() % 5 == 0) n = add(g, NodeKind::kTwist, {{"rate", {1.5f * unit(rng)}}, {"radius", {2.0f}}}, {n});
    if (rng() % 6 == 0) n = add(g, NodeKind::kBend, {{"rate", {unit(rng)}}, {"radius", {2.0f}}}, {n});
    if (rng() % 6 == 0)
      n = add(g, NodeKind::kHyperize,
              {{"exponent", {1.0f + 7.0f * std::fabs(unit(rng))}}, {"axis", {float(rng() % 3)}},
               {"center", {0.3f * unit(rng), 0.3f * unit(rng), 0.3f * unit(rng)}}}, {n});
    if (rng() % 6 == 0)
      n = add(g, NodeKind::kDisplace,
              {{"amplitude", {0.2f * unit(rng)}}, {"frequency", {size(rng) * 2.0f}}, {"octaves", {float(1 + rng() % 5)}}},
              {n});
    if (rng() % 5 == 0) n = add(g, NodeKind::kDilate, {{"radius", {0.2f * unit(rng)}}}, {n});
    if (rng() % 6 == 0) n = add(g, NodeKind::kShell, {{"thickness", {0.1f}}}, {n});
    n = rigid(g, {pos(rng), pos(rng), pos(rng)}, {unit(rng), unit(rng), unit(rng), unit(rng) + 1.5f}, n);
    roots.push_back(n);
    if (roots.size() >= 2 && rng() % 2 == 0) {
      const NodeKind ops[] = {NodeKind::kUnion, NodeKind::kIntersection, NodeKind::kDifference,
                              NodeKind::kSmoothUnion, NodeKind::kSmoothIntersection,
                              NodeKind::kSmoothDifference, NodeKind::kChamferUnion,
                              NodeKind::kChamferIntersection, NodeKind::kChamferDifference,
                              NodeKind::kMorph, NodeKind::kBlend};
      const NodeKind op = ops[rng() % 11];
      scene::ParamList params;
      if (op == NodeKind::kMorph) {
        params = {{"weights", {std::fabs(unit(rng)), std::fabs(unit(rng)), std::fabs(unit(rng))}}};
      } else if (op == NodeKind::kBlend) {
        params = {{"center", {pos(rng), pos(rng), pos(rng)}}, {"radius", {2.0f * size(rng)}}};
      } else if (scene::find_param(scene::kind_spec(op), "radius") >= 0) {
        params = {{"radius", {0.5f * size(rng)}}};
      }
      // The morph takes a third operand when there is one (one weight per child).
      const size_t take = (op == NodeKind::kMorph && roots.size() >= 3 && rng() % 2 == 0) ? 3 : 2;
      std::vector<scene::NodeId> operands(roots.end() - long(take), roots.end());
      roots.resize(roots.size() - take);
      roots.push_back(add(g, op, params, operands));
    }
  }
  return g;
}

// Many objects of a few shapes (issue 17): `objects` objects spread over a 16-unit
// square, each a primitive, a small CSG group (smooth union, chamfered difference, a
// blend) or an effect (dilate, shell, twist, displace) under its own rigid_transform,
// some of them in groups under one shared transform. The smooth operators' blend regions
// reach beyond their operands' boxes, and neighbours overlap, so candidate lists and
// bounds are exercised where it matters. A ground plane (unbounded) under all of it.
inline scene::SceneGraph make_many_objects_scene(unsigned seed, int objects) {
  using scene::NodeKind;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> pos(-8, 8), size(0.15f, 0.6f), unit(-1, 1);
  scene::SceneGraph g;
  add(g, NodeKind::kPlane, {{"normal", {0, 1, 0}}, {"offset", {-0.5f}}});
  scene::NodeId last = 0;
  // The last object and `n` under one union (a group).
  auto previous_and = [&last](scene::SceneGraph& graph, scene::NodeId n) {
    return add(graph, NodeKind::kUnion, {}, {last, n});
  };
  for (int i = 0; i < objects; ++i) {
    const float r = size(rng);
    scene::NodeId n = 0;
    switch (i % 8) {
      case 0: n = add(g, NodeKind::kSphere, {{"radius", {r}}}); break;
      case 1: n = add(g, NodeKind::kBox, {{"size", {2 * r, r, 1.5f * r}}, {"exact", {float(rng() % 2)}}}); break;
      case 2: n = add(g, NodeKind::kTorus, {{"outer_radius", {r}}, {"inner_radius", {0.3f * r}}}); break;
      case 3:
        n = add(g, NodeKind::kSmoothUnion, {{"radius", {0.8f * r}}},
                {add(g, NodeKind::kSphere, {{"radius", {r}}}),
                 rigid(g, {r, 0.5f * r, 0}, {0, 0, 0, 1}, add(g, NodeKind::kCapsule, {{"radius", {0.4f * r}}, {"height", {r}}}))});
        break;
      case 4:
        n = add(g, NodeKind::kChamferDifference, {{"radius", {0.2f * r}}},
                {add(g, NodeKind::kRoundedBox, {{"size", {2 * r, 2 * r, 2 * r}}, {"radius", {0.1f * r}}}),
                 add(g, NodeKind::kCylinder, {{"radius", {0.5f * r}}, {"height", {3 * r}}})});
        break;
      case 5:
        n = add(g, NodeKind::kDilate, {{"radius", {0.1f * r}}},
                {add(g, NodeKind::kEllipsoid, {{"radii", {r, 0.5f * r, 0.8f * r}}})});
        break;
      case 6:
        n = add(g, NodeKind::kTwist, {{"rate", {2.0f}}, {"radius", {r}}},
                {add(g, NodeKind::kHexPrism, {{"radius", {0.5f * r}}, {"height", {2 * r}}})});
        break;
      default:
        n = add(g, NodeKind::kDisplace, {{"amplitude", {0.05f}}, {"frequency", {3}}, {"octaves", {2}}},
                {add(g, NodeKind::kCone, {{"radius", {r}}, {"height", {1.5f * r}}})});
        break;
    }
    n = rigid(g, {pos(rng), r * (1.0f + unit(rng)) - 0.3f, pos(rng)}, {unit(rng), unit(rng), unit(rng), 1.5f}, n);
    // Every tenth object joins its predecessor under one shared transform, which the
    // flattener distributes onto both (sdf::SceneObject).
    if (i % 10 == 9) rigid(g, {0.3f * unit(rng), 0.0f, 0.3f * unit(rng)}, {0, 0.2f * unit(rng), 0, 1}, previous_and(g, n));
    last = n;
  }
  return g;
}

// Two sampled fields (§3.9), each made by evaluating an analytic scene on a grid as the
// mesh importer would: a sphere and a box, under transforms (one rotated and uniformly
// scaled) and combined by a smooth union, minus an analytic sphere, on a ground plane.
// The grids' world spacing is at most kGridSceneSpacing.
constexpr float kGridSceneSpacing = 0.05f * 1.25f;  // 0.05 samples, scaled by 1.25

struct GridScene {
  scene::SceneGraph graph;
  std::shared_ptr<const sdf::DistanceGrid> sphere_grid, box_grid;
  scene::NodeId sphere_node = 0, box_node = 0;
};

inline GridScene make_grid_scene() {
  using scene::NodeKind;
  GridScene out;
  {
    scene::SceneGraph analytic;
    add(analytic, NodeKind::kSphere, {{"radius", {0.9f}}});
    out.sphere_grid = scene::test_util::sample_scene(analytic, glm::vec3(-1.2f), 0.05f, glm::ivec3(49));
  }
  {
    scene::SceneGraph analytic;
    add(analytic, NodeKind::kBox, {{"size", {1.4f, 1.0f, 1.2f}}});
    out.box_grid = scene::test_util::sample_scene(analytic, glm::vec3(-1.0f, -0.8f, -0.9f), 0.05f,
                                                  glm::ivec3(41, 33, 37));
  }
  scene::SceneGraph& g = out.graph;
  const scene::AssetId sa = scene::test_util::must_add_grid(g, out.sphere_grid, "Sampled sphere");
  const scene::AssetId ba = scene::test_util::must_add_grid(g, out.box_grid, "Sampled box");
  add(g, NodeKind::kPlane, {{"normal", {0, 1, 0}}, {"offset", {-0.8f}}});
  out.sphere_node = add(g, NodeKind::kDistanceGrid, {{"grid", {float(sa)}}, {"color", {0.85f, 0.3f, 0.25f}}});
  out.box_node = add(g, NodeKind::kDistanceGrid, {{"grid", {float(ba)}}, {"color", {0.25f, 0.5f, 0.85f}}});
  const auto sphere = rigid(g, {-0.75f, 0.2f, 0.0f}, {0, 0, 0, 1}, out.sphere_node);
  const auto scaled = add(g, NodeKind::kUniformScale, {{"factor", {1.25f}}}, {out.box_node});
  const auto box = rigid(g, {0.7f, 0.1f, 0.1f}, {0.1f, 0.35f, 0.05f, 0.93f}, scaled);
  const auto blend = add(g, NodeKind::kSmoothUnion, {{"radius", {0.3f}}}, {sphere, box});
  const auto ball = add(g, NodeKind::kSphere, {{"radius", {0.55f}}, {"color", {0.9f, 0.8f, 0.3f}}});
  const auto hole = rigid(g, {-0.2f, 0.75f, 0.6f}, {0, 0, 0, 1}, ball);
  add(g, NodeKind::kDifference, {}, {blend, hole});
  add(g, NodeKind::kPointLight, {{"position", {3, 5, 4}}});
  return out;
}

}  // namespace dfm::render::testing
