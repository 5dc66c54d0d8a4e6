// Scene files (serialization.h): a saved scene loads back bit for bit, and a damaged or
// foreign file is an error that names what is wrong and changes nothing (DESIGN.md
// "Contracts").
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <cstring>
#include <iterator>
#include <limits>
#include <memory>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "scene/image_test_util.h"
#include "scene/scene_test_util.h"
#include <nlohmann/json.hpp>

#include "scene/demo_scene.h"
#include "scene/flatten.h"
#include "scene/graph.h"
#include "scene/serialization.h"
#include "sdf/distance_grid.h"

namespace dfm::scene {
namespace {

using nlohmann::json;

using test_util::must_add;

bool same_bits(const std::vector<float>& a, const std::vector<float>& b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0);
}

// The assets some node of `g` names (what a file keeps: issue 14 leaves the rest out).
std::map<AssetId, Asset> named_assets(const SceneGraph& g) {
  std::map<AssetId, Asset> out;
  for (const auto& [nid, n] : g.nodes()) {
    if (n.kind != NodeKind::kDistanceGrid && n.kind != NodeKind::kMaterial) continue;
    const KindSpec& k = kind_spec(n.kind);
    const int i = find_param(k, n.kind == NodeKind::kDistanceGrid ? "grid" : "image");
    if (i < 0) continue;
    if (const Asset* a = g.find_asset(AssetId(n.values[value_offset(k, i)]))) out.emplace(a->id, *a);
  }
  return out;
}

// Everything the file stores, compared field by field and floats bit for bit.
void expect_same_scene(const SceneGraph& a, const SceneGraph& b) {
  EXPECT_EQ(a.next_id(), b.next_id());
  EXPECT_EQ(a.name_counters(), b.name_counters());
  EXPECT_TRUE(same_bits(a.render_values(), b.render_values()));
  ASSERT_EQ(a.nodes().size(), b.nodes().size());
  for (const auto& [id, n] : a.nodes()) {
    const Node* m = b.find(id);
    ASSERT_NE(m, nullptr) << "id " << id;
    EXPECT_EQ(m->id, id);
    EXPECT_EQ(m->kind, n.kind) << id;
    EXPECT_EQ(m->name, n.name) << id;
    EXPECT_EQ(m->parent, n.parent) << id;
    EXPECT_EQ(m->children, n.children) << id;
    EXPECT_TRUE(same_bits(m->values, n.values)) << describe_node(n);
  }
  EXPECT_EQ(a.next_asset_id(), b.next_asset_id());
  const std::map<AssetId, Asset> kept = named_assets(a);
  ASSERT_EQ(kept.size(), b.assets().size());
  for (const auto& [id, x] : kept) {
    const Asset* y = b.find_asset(id);
    ASSERT_NE(y, nullptr) << "asset " << id;
    EXPECT_EQ(y->name, x.name);
    EXPECT_EQ(y->kind, x.kind);
    if (x.kind == AssetKind::kImage) {
      ASSERT_TRUE(x.encoded && y->encoded && x.image && y->image);
      EXPECT_EQ(*y->encoded, *x.encoded) << "asset " << id;
      EXPECT_EQ(y->format, x.format);
      EXPECT_EQ(y->image->rgba, x.image->rgba) << "asset " << id;
      continue;
    }
    ASSERT_TRUE(x.grid && y->grid);
    EXPECT_EQ(y->grid->size, x.grid->size);
    EXPECT_TRUE(same_bits({x.grid->origin.x, x.grid->origin.y, x.grid->origin.z, x.grid->spacing},
                          {y->grid->origin.x, y->grid->origin.y, y->grid->origin.z, y->grid->spacing}));
    EXPECT_TRUE(same_bits(x.grid->values, y->grid->values)) << "asset " << id;
  }
}

// A grid of awkward samples: every exponent, both zeros, subnormals, the largest float.
std::shared_ptr<sdf::DistanceGrid> awkward_grid(uint32_t seed, glm::ivec3 size) {
  std::mt19937 rng(seed);
  auto g = std::make_shared<sdf::DistanceGrid>();
  g->size = size;
  g->origin = {-0.1f, 1e-30f, 123456.789f};
  g->spacing = 0.1f;
  std::uniform_int_distribution<uint32_t> bits;
  const size_t n = size_t(size.x) * size_t(size.y) * size_t(size.z);
  while (g->values.size() < n) {
    uint32_t u = bits(rng);
    float f;
    std::memcpy(&f, &u, 4);
    if (std::isfinite(f)) g->values.push_back(f);
  }
  const float special[] = {0.0f, -0.0f, std::numeric_limits<float>::denorm_min(), -1e-40f,
                           std::numeric_limits<float>::max(), -std::numeric_limits<float>::max(), 0.1f};
  for (size_t i = 0; i < std::size(special) && i < n; ++i) g->values[i] = special[i];
  return g;
}

float uniform(std::mt19937& rng, float lo, float hi) {
  return std::uniform_real_distribution<float>(lo, hi)(rng);
}
// Log-uniform in [lo, hi] (lo > 0): exercises every exponent, not just numbers near 1.
float log_uniform(std::mt19937& rng, float lo, float hi) {
  const float v = std::exp(uniform(rng, std::log(lo), std::log(hi)));
  return std::min(hi, std::max(lo, v));
}

// A scene with every kind: nested transforms and operators, non-trivial quaternions,
// floats that have no short binary form, names that need JSON escapes.
SceneGraph every_kind_scene(uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> normal;
  // A random rotation: a normalized Gaussian 4-vector (every component then lies in the
  // catalogue's [-1, 1]).
  auto quat = [&] {
    std::vector<float> q{normal(rng), normal(rng), normal(rng), normal(rng)};
    const float len = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    for (float& c : q) c = std::min(1.0f, std::max(-1.0f, c / len));
    return q;
  };
  auto color = [&] { return std::vector<float>{uniform(rng, 0, 1), uniform(rng, 0, 1), uniform(rng, 0, 1)}; };
  auto length = [&] { return log_uniform(rng, 1e-4f, 1e4f); };
  auto position = [&] {
    return std::vector<float>{uniform(rng, -1e6f, 1e6f), uniform(rng, -10, 10), -1e-30f};
  };
  using K = NodeKind;
  SceneGraph g;
  must_add(g, K::kPlane, {{"normal", {0.1f, 1.0f, -0.2f}}, {"offset", {-0.0f}}, {"color", color()}});
  const NodeId sphere = must_add(g, K::kSphere, {{"radius", {0.1f}}, {"color", {0.1f, 0.2f, 0.3f}}});
  const NodeId box = must_add(g, K::kBox, {{"size", {1e-4f, 0.3f, length()}}, {"exact", {0}}, {"color", color()}});
  const NodeId cone = must_add(g, K::kCone, {{"radius", {length()}}, {"height", {length()}}});
  const NodeId us = must_add(g, K::kUniformScale, {{"factor", {1e-4f}}}, {cone});
  const NodeId inner = must_add(g, K::kRigidTransform, {{"translation", position()}, {"rotation", quat()}}, {us, box});
  must_add(g, K::kRigidTransform, {{"translation", position()}, {"rotation", quat()}}, {sphere, inner});
  const NodeId cyl = must_add(g, K::kCylinder, {{"radius", {length()}}, {"height", {length()}}, {"color", color()}});
  const NodeId torus = must_add(g, K::kTorus, {{"outer_radius", {length()}}, {"inner_radius", {length()}}});
  const NodeId s2 = must_add(g, K::kSphere, {{"radius", {std::nextafter(1.0f, 2.0f)}}});
  const NodeId b2 = must_add(g, K::kBox, {{"size", {length(), length(), length()}}});
  const NodeId inter = must_add(g, K::kIntersection, {}, {torus, s2});
  const NodeId sc = must_add(g, K::kScale, {{"factors", {length(), length(), length()}}}, {b2});
  must_add(g, K::kDifference, {}, {cyl, inter, sc});
  const NodeId s3 = must_add(g, K::kSphere, {{"radius", {1e4f}}});
  const NodeId un = must_add(g, K::kUnion, {}, {s3});
  EXPECT_TRUE(g.rename(un, "quote \" back\\slash / tab-free \xc3\xa9\xe2\x82\xac").ok());
  // The vocabulary beyond the thesis's.
  const NodeId cap = must_add(g, K::kCapsule, {{"radius", {length()}}, {"height", {length()}}});
  const NodeId rbox = must_add(g, K::kRoundedBox, {{"size", {2, 3, 4}}, {"radius", {0.3f}}});
  const NodeId hex = must_add(g, K::kHexPrism, {{"radius", {length()}}, {"height", {length()}}});
  const NodeId ell = must_add(g, K::kEllipsoid, {{"radii", {length(), length(), length()}}});
  must_add(g, K::kShear, {{"factor", {-0.7f}}, {"axis", {2}}, {"by", {0}}}, {ell});
  const NodeId rep = must_add(g, K::kRepeat, {{"period", {0.0f, 1.5f, length()}}}, {cap});
  const NodeId fin = must_add(g, K::kRepeatFinite, {{"period", {1, 2, 3}}, {"count", {4, 1, 7}}}, {rbox});
  const NodeId mir = must_add(g, K::kMirror, {{"axes", {1, 0, 1}}}, {hex});
  const NodeId su = must_add(g, K::kSmoothUnion, {{"radius", {0.1f}}}, {rep, fin});
  const NodeId si = must_add(g, K::kSmoothIntersection, {{"radius", {length()}}}, {su, mir});
  const NodeId e1 = must_add(g, K::kSphere, {});
  const NodeId e2 = must_add(g, K::kSphere, {});
  const NodeId sd = must_add(g, K::kSmoothDifference, {}, {si, e1});
  const NodeId cu = must_add(g, K::kChamferUnion, {{"radius", {0.2f}}}, {sd, e2});
  const NodeId e3 = must_add(g, K::kCapsule, {});
  const NodeId ci = must_add(g, K::kChamferIntersection, {}, {cu, e3});
  const NodeId e4 = must_add(g, K::kBox, {});
  const NodeId cd = must_add(g, K::kChamferDifference, {}, {ci, e4});
  const NodeId di = must_add(g, K::kDilate, {{"radius", {-0.05f}}}, {cd});
  must_add(g, K::kShell, {{"thickness", {length()}}}, {di});
  // The rest of chapter 3 (issue 5).
  const NodeId hs = must_add(g, K::kHalfSpace, {{"axis", {2}}, {"offset", {-0.1f}}, {"flip", {1}}});
  const NodeId tw = must_add(g, K::kTwist, {{"rate", {uniform(rng, -50, 50)}}, {"radius", {length()}}}, {hs});
  const NodeId t2 = must_add(g, K::kCylinder, {});
  const NodeId hy = must_add(g, K::kHyperize, {{"exponent", {uniform(rng, 1, 32)}}, {"axis", {0}},
                                               {"center", position()}}, {t2});
  const NodeId bd = must_add(g, K::kBend, {{"rate", {-0.3f}}, {"radius", {length()}}}, {hy});
  const NodeId mo = must_add(g, K::kMorph, {{"weights", {0.1f, uniform(rng, 0, 1000), 0}}}, {tw, bd});
  const NodeId c2 = must_add(g, K::kCone, {});
  const NodeId bl = must_add(g, K::kBlend, {{"center", position()}, {"radius", {length()}}}, {mo, c2});
  must_add(g, K::kDisplace, {{"amplitude", {-0.03f}}, {"frequency", {length()}}, {"octaves", {7}}}, {bl});
  // Sampled fields (§3.9): two grid assets, one shown twice, one unused (files leave
  // it out), and a node naming none.
  const AssetId ga = test_util::must_add_grid(g, awkward_grid(seed, {3, 4, 5}), "Grid \"a\" \xc3\xa9");
  const AssetId gb = test_util::must_add_grid(g, awkward_grid(seed + 1, {2, 2, 7}));
  test_util::must_add_grid(g, awkward_grid(seed + 2, {2, 3, 2}), "Unused");
  const NodeId dg = must_add(g, K::kDistanceGrid, {{"grid", {float(ga)}}, {"color", color()}});
  must_add(g, K::kRigidTransform, {{"translation", position()}, {"rotation", quat()}}, {dg});
  must_add(g, K::kDistanceGrid, {{"grid", {float(ga)}}});
  must_add(g, K::kDistanceGrid, {{"grid", {float(gb)}}});
  must_add(g, K::kDistanceGrid);
  // Materials (§5.9): a solid texture and an image, used as a colour, a displacement map
  // and the environment.
  const NodeId marble = must_add(g, K::kMaterial, {{"type", {4}}, {"color", color()}, {"color2", color()},
                                                   {"frequency", {length() * 0.09f + 0.01f}}, {"turbulence", {3}}});
  const NodeId picture = must_add(g, K::kMaterial, {{"type", {1}}, {"image", {float(test_util::must_add_image(g, seed))}}});
  EXPECT_TRUE(g.set_params(sphere, {{"material", {float(marble)}}, {"mapping", {5}},
                                    {"texture_offset", {0.25f, -3, 1e-3f}}, {"texture_scale", {2, -1, 0.5f}}}).ok());
  EXPECT_TRUE(g.set_params(cyl, {{"material", {float(picture)}}, {"displacement", {float(picture)}},
                                 {"displacement_amount", {-0.01f}}}).ok());
  EXPECT_TRUE(g.set_params(kLightingId, {{"background_mode", {2}}, {"environment", {float(picture)}}}).ok());
  for (float shadow : {0.0f, 1.0f, 2.0f})
    must_add(g, K::kPointLight,
             {{"position", position()}, {"color", color()}, {"intensity", {uniform(rng, 0, 100)}},
              {"shadow", {shadow}}, {"penumbra", {uniform(rng, 1, 256)}}});
  EXPECT_TRUE(g.set_params(kLightingId, {{"ambient", color()}, {"specular_exponent", {uniform(rng, 1, 4096)}},
                                         {"background", color()}}).ok());
  EXPECT_TRUE(g.set_render_settings({{"epsilon", {1e-4f}}, {"step_factor", {0.9f}}, {"max_steps", {1000}},
                                     {"ao_step", {uniform(rng, 1e-4f, 10.0f)}}}).ok());
  EXPECT_TRUE(g.check_invariants().ok());
  return g;
}

TEST(SceneFile, DemoSceneSavesAndLoadsToTheSameText) {
  const SceneGraph demo = make_demo_scene();
  const std::string text = save_scene_json(demo);
  Result<SceneGraph> loaded = parse_scene_json(text);
  ASSERT_TRUE(loaded.ok()) << loaded.status().message();
  EXPECT_EQ(save_scene_json(loaded.value()), text);
  expect_same_scene(demo, loaded.value());
  EXPECT_TRUE(loaded.value().check_invariants().ok());
}

TEST(SceneFile, EveryKindSceneRoundTripsBitForBit) {
  for (uint32_t seed : {1u, 2u, 3u}) {
    SCOPED_TRACE(seed);
    const SceneGraph g = every_kind_scene(seed);
    // The scene really has every kind (so a kind the writer forgot is caught).
    for (const KindSpec& k : catalogue()) {
      bool found = false;
      for (const auto& [id, n] : g.nodes()) found |= n.kind == k.kind;
      EXPECT_TRUE(found) << k.name;
    }
    const std::string text = save_scene_json(g);
    Result<SceneGraph> loaded = parse_scene_json(text);
    ASSERT_TRUE(loaded.ok()) << loaded.status().message();
    expect_same_scene(g, loaded.value());
    EXPECT_EQ(save_scene_json(loaded.value()), text);
  }
}

TEST(SceneFile, RandomFloatsRoundTripBitForBit) {
  // Hundreds of random floats over every exponent in range, and the awkward ones: 0.1f,
  // 1e-4f (the smallest length), -0.0f, subnormals, the neighbours of 1.
  std::mt19937 rng(42);
  SceneGraph g;
  std::vector<std::vector<float>> offsets = {{0.1f}, {1e-4f}, {-0.0f}, {1e-40f},
                                             {std::numeric_limits<float>::denorm_min()},
                                             {std::nextafter(1.0f, 0.0f)}, {std::nextafter(1.0f, 2.0f)},
                                             {1e6f}, {-1e6f}, {123456.789f}, {0.3f}};
  for (int i = 0; i < 200; ++i) {
    const float mag = log_uniform(rng, 1e-30f, 1e6f);
    offsets.push_back({(rng() & 1) ? mag : -mag});
  }
  for (const std::vector<float>& o : offsets)
    must_add(g, NodeKind::kPlane, {{"offset", o}, {"normal", {uniform(rng, -1, 1), 1.0f, uniform(rng, -1, 1)}},
                                   {"color", {uniform(rng, 0, 1), 1e-7f, 0.999999f}}});
  for (int i = 0; i < 100; ++i) must_add(g, NodeKind::kSphere, {{"radius", {log_uniform(rng, 1e-4f, 1e4f)}}});
  Result<SceneGraph> loaded = parse_scene_json(save_scene_json(g));
  ASSERT_TRUE(loaded.ok()) << loaded.status().message();
  expect_same_scene(g, loaded.value());
}

TEST(SceneFile, QuaternionsRoundTripBitForBit) {
  // A stored rotation is unit length to float precision already; reading it back must
  // not normalize it again (that moves components by an ulp, and then save -> load ->
  // save is no longer the same text).
  std::mt19937 rng(9);
  std::normal_distribution<float> normal;
  SceneGraph g;
  for (int i = 0; i < 300; ++i) {
    const NodeId s = must_add(g, NodeKind::kSphere);
    std::vector<float> q{normal(rng), normal(rng), normal(rng), normal(rng)};
    const float len = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    for (float& c : q) c = std::min(1.0f, std::max(-1.0f, c / len * 0.9f));  // not unit yet
    must_add(g, NodeKind::kRigidTransform, {{"rotation", q}}, {s});
  }
  const std::string text = save_scene_json(g);
  Result<SceneGraph> loaded = parse_scene_json(text);
  ASSERT_TRUE(loaded.ok()) << loaded.status().message();
  expect_same_scene(g, loaded.value());
  EXPECT_EQ(save_scene_json(loaded.value()), text);
}

TEST(SceneFile, LoadKeepsIdsNextIdAndCountersAndGrowsTheRevision) {
  SceneGraph g = every_kind_scene(7);
  // Holes in the ids and counters ahead of the nodes that exist.
  for (int i = 0; i < 3; ++i) must_add(g, NodeKind::kTorus);
  const NodeId last = must_add(g, NodeKind::kTorus);
  ASSERT_TRUE(g.delete_node(last, false).ok());
  const std::string text = save_scene_json(g);

  SceneGraph target = make_demo_scene();
  const NodeId renamed = target.node(kDistanceFieldId).children.front();
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(target.rename(renamed, "Renamed " + std::to_string(i)).ok());
  const uint64_t revision = target.revision();
  const uint64_t topology = target.topology_revision();
  ASSERT_TRUE(load_scene_json(text, &target).ok());
  EXPECT_GT(target.revision(), revision);          // viewers must see a new frame
  EXPECT_GT(target.topology_revision(), topology);  // and a new shader
  EXPECT_EQ(target.next_id(), g.next_id());
  EXPECT_EQ(target.find(last), nullptr);
  EXPECT_EQ(target.name_counters().at("torus"), 5u);  // one in every_kind_scene, four here
  expect_same_scene(g, target);
  // The next node continues the loaded ids and names.
  const NodeId next = must_add(target, NodeKind::kTorus);
  EXPECT_EQ(next, g.next_id());
  EXPECT_EQ(target.node(next).name, "Torus 6");
  // Loading the same file into a fresh graph: its revision grows too.
  SceneGraph fresh;
  const uint64_t fresh_revision = fresh.revision();
  ASSERT_TRUE(load_scene_json(text, &fresh).ok());
  EXPECT_GT(fresh.revision(), fresh_revision);
}

TEST(SceneFile, MissingParametersTakeDefaultsAndQuaternionsNormalize) {
  const std::string text = R"({"format": "dfm-scene", "version": 1, "next_id": 7,
    "root": {"id": 1, "kind": "root", "name": "Scene", "children": [
      {"id": 2, "kind": "distance_field", "name": "Distance Field", "children": [
        {"id": 6, "kind": "rigid_transform", "name": "T", "params": {"rotation": [0, 0, 1, 1]},
         "children": [{"id": 4, "kind": "box", "name": "B", "params": {"exact": false}}]}]},
      {"id": 3, "kind": "lighting", "name": "Lighting", "children": [
        {"id": 5, "kind": "point_light", "name": "L", "params": {"shadow": 1}}]}]}})";
  Result<SceneGraph> r = parse_scene_json(text);
  ASSERT_TRUE(r.ok()) << r.status().message();
  const SceneGraph& g = r.value();
  EXPECT_EQ(g.param(4, "size"), (std::vector<float>{1, 1, 1}));
  EXPECT_EQ(g.param(4, "exact"), std::vector<float>{0});
  EXPECT_EQ(g.param(5, "shadow"), std::vector<float>{1});
  const std::vector<float> q = g.param(6, "rotation");
  EXPECT_NEAR(q[2], std::sqrt(0.5f), 1e-6f);
  EXPECT_NEAR(q[3], std::sqrt(0.5f), 1e-6f);
  EXPECT_TRUE(g.name_counters().empty());
  EXPECT_EQ(g.next_id(), 7u);
  for (size_t i = 0; i < render_setting_specs().size(); ++i)
    EXPECT_EQ(g.render_values()[i], render_setting_specs()[i].value[0]);
}

// ---------------------------------------------------------------------------------------
// Damaged files.

class DamagedFile : public ::testing::Test {
 protected:
  void SetUp() override {
    target = make_demo_scene();
    ASSERT_TRUE(target.set_params(5, {{"radius", {0.1f}}}).ok());
    before = save_scene_json(target);
    file = json::parse(before);
  }

  // Loading `text` into the target must fail with a message containing `needle` and
  // leave the target byte for byte as it was.
  ::testing::AssertionResult fails(const std::string& text, const std::string& needle) {
    const uint64_t revision = target.revision();
    const uint64_t topology = target.topology_revision();
    const Status s = load_scene_json(text, &target);
    if (s.ok()) return ::testing::AssertionFailure() << "the file was accepted";
    if (s.message().find(needle) == std::string::npos)
      return ::testing::AssertionFailure() << "message \"" << s.message() << "\" does not name \""
                                           << needle << "\"";
    if (save_scene_json(target) != before || target.revision() != revision ||
        target.topology_revision() != topology)
      return ::testing::AssertionFailure() << "the failed load changed the scene";
    // parse_scene_json must agree: no scene comes out of the same text.
    if (parse_scene_json(text).ok()) return ::testing::AssertionFailure() << "parse accepted it";
    return ::testing::AssertionSuccess();
  }
  ::testing::AssertionResult fails_json(const json& j, const std::string& needle) {
    return fails(j.dump(2), needle);
  }

  // The first node of `kind`, depth first.
  static json* find_node(json& n, const std::string& kind) {
    if (n.value("kind", "") == kind) return &n;
    if (n.contains("children"))
      for (json& c : n["children"])
        if (json* f = find_node(c, kind)) return f;
    return nullptr;
  }
  json& node(const std::string& kind) {
    json* n = find_node(file["root"], kind);
    EXPECT_NE(n, nullptr) << kind;
    return *n;
  }

  SceneGraph target;
  std::string before;
  json file;
};

TEST_F(DamagedFile, TheUndamagedFileLoads) {
  // The control for every test below: the mutations, not the base file, cause the errors.
  SceneGraph copy;
  ASSERT_TRUE(load_scene_json(file.dump(2), &copy).ok());
  EXPECT_EQ(save_scene_json(copy), before);
}

TEST_F(DamagedFile, EmptyGarbageAndTruncated) {
  EXPECT_TRUE(fails("", "damaged or truncated"));
  EXPECT_TRUE(fails("   \n", "damaged or truncated"));
  EXPECT_TRUE(fails("not json at all", "damaged or truncated"));
  EXPECT_TRUE(fails("{\"format\": \"dfm-scene\",}", "damaged or truncated"));
  EXPECT_TRUE(fails(before + "}", "damaged or truncated"));
  // JSON has no NaN or infinity literals.
  std::string nan_file = before;
  nan_file.replace(nan_file.find("\"radius\": 0.1"), 13, "\"radius\": NaN");
  EXPECT_TRUE(fails(nan_file, "damaged or truncated"));
  // Every strict prefix that cuts the final brace is damaged.
  const size_t end = before.rfind('}');
  int cuts = 0;
  for (size_t n = 0; n <= end; n += 7, ++cuts) {
    SCOPED_TRACE(n);
    ASSERT_TRUE(fails(before.substr(0, n), "damaged or truncated"));
  }
  EXPECT_GT(cuts, 500);
  EXPECT_TRUE(fails(before.substr(0, end), "damaged or truncated"));
}

TEST_F(DamagedFile, NotASceneFile) {
  EXPECT_TRUE(fails("[1, 2, 3]", "'format' must be \"dfm-scene\""));
  EXPECT_TRUE(fails("{}", "'format' must be \"dfm-scene\""));
  EXPECT_TRUE(fails("42", "'format'"));
  EXPECT_TRUE(fails_json(json::array({file}), "'format'"));
  file["format"] = "dfm-scene-2";
  EXPECT_TRUE(fails_json(file, "'format' must be \"dfm-scene\""));
  file["format"] = 1;
  EXPECT_TRUE(fails_json(file, "'format'"));
}

TEST_F(DamagedFile, WrongVersion) {
  file["version"] = 3;
  EXPECT_TRUE(fails_json(file, "unsupported scene file version 3 (this build reads versions 1 to 2)"));
  file["version"] = 0;
  EXPECT_TRUE(fails_json(file, "unsupported scene file version 0"));
  file["version"] = -1;
  EXPECT_TRUE(fails_json(file, "version -1"));
  file["version"] = "1";
  EXPECT_TRUE(fails_json(file, "integer 'version'"));
  file["version"] = 1.5;
  EXPECT_TRUE(fails_json(file, "integer 'version'"));
  file.erase("version");
  EXPECT_TRUE(fails_json(file, "integer 'version'"));
}

TEST_F(DamagedFile, BadTopLevelFields) {
  json j = file;
  j.erase("root");
  EXPECT_TRUE(fails_json(j, "no 'root'"));
  j = file;
  j["root"] = json::array();
  EXPECT_TRUE(fails_json(j, "a node must be an object"));
  j = file;
  j.erase("next_id");
  EXPECT_TRUE(fails_json(j, "'next_id'"));
  j = file;
  j["next_id"] = -5;
  EXPECT_TRUE(fails_json(j, "'next_id'"));
  j = file;
  j["next_id"] = 5000000000ull;
  EXPECT_TRUE(fails_json(j, "'next_id'"));
  j = file;
  j["render"]["fov"] = 45;
  EXPECT_TRUE(fails_json(j, "render: unknown setting 'fov'"));
  j = file;
  j["render"]["max_steps"] = 1.5;
  EXPECT_TRUE(fails_json(j, "max_steps must be an integer"));
  j = file;
  j["render"]["epsilon"] = "small";
  EXPECT_TRUE(fails_json(j, "epsilon must be of type float"));
  j = file;
  j["render"] = 3;
  EXPECT_TRUE(fails_json(j, "'render' must be an object"));
  j = file;
  j["name_counters"]["blob"] = 1;
  EXPECT_TRUE(fails_json(j, "name_counters: unknown kind 'blob'"));
  j = file;
  j["name_counters"]["sphere"] = -1;
  EXPECT_TRUE(fails_json(j, "name_counters: 'sphere'"));
}

TEST_F(DamagedFile, BadNodeFields) {
  json j = file;
  find_node(j["root"], "sphere")->at("kind") = "blob";
  EXPECT_TRUE(fails_json(j, "unknown kind 'blob'"));
  j = file;
  find_node(j["root"], "sphere")->erase("kind");
  EXPECT_TRUE(fails_json(j, "'kind' must be a string"));
  j = file;
  (*find_node(j["root"], "sphere"))["params"]["diameter"] = 1.0;
  EXPECT_TRUE(fails_json(j, "sphere has no parameter 'diameter'"));
  j = file;
  (*find_node(j["root"], "sphere"))["params"]["radius"] = "big";
  EXPECT_TRUE(fails_json(j, "radius must be of type float"));
  j = file;
  (*find_node(j["root"], "sphere"))["params"]["color"] = 0.5;
  EXPECT_TRUE(fails_json(j, "color must be an array of 3 numbers"));
  j = file;
  (*find_node(j["root"], "sphere"))["params"]["color"] = json::array({1, 0});
  EXPECT_TRUE(fails_json(j, "color must be an array of 3 numbers"));
  j = file;
  (*find_node(j["root"], "sphere"))["params"]["color"] = json::array({1, "0", 0});
  EXPECT_TRUE(fails_json(j, "color must hold numbers"));
  j = file;
  (*find_node(j["root"], "box"))["params"]["exact"] = "yes";
  EXPECT_TRUE(fails_json(j, "exact must be of type bool"));
  j = file;
  (*find_node(j["root"], "box"))["params"]["exact"] = 0.5;
  EXPECT_TRUE(fails_json(j, "exact must be 0 or 1"));
  j = file;
  (*find_node(j["root"], "point_light"))["params"]["shadow"] = true;
  EXPECT_TRUE(fails_json(j, "shadow must be of type int"));
  j = file;
  (*find_node(j["root"], "point_light"))["params"]["shadow"] = 1.5;
  EXPECT_TRUE(fails_json(j, "shadow must be an integer"));
  j = file;
  (*find_node(j["root"], "sphere"))["params"]["radius"] = -1;
  EXPECT_TRUE(fails_json(j, "radius must be in"));
  j = file;
  (*find_node(j["root"], "rigid_transform"))["params"]["rotation"] = json::array({0, 0, 0, 0});
  EXPECT_TRUE(fails_json(j, "rotation must not be a zero quaternion"));
  j = file;
  (*find_node(j["root"], "plane"))["params"]["normal"] = json::array({0, 0, 0});
  EXPECT_TRUE(fails_json(j, "normal must not be zero"));
  j = file;
  (*find_node(j["root"], "sphere"))["params"] = json::array();
  EXPECT_TRUE(fails_json(j, "'params' must be an object"));
  j = file;
  (*find_node(j["root"], "sphere"))["colour"] = json::array({1, 0, 0});
  EXPECT_TRUE(fails_json(j, "unknown field 'colour'"));
  j = file;
  (*find_node(j["root"], "sphere"))["name"] = 5;
  EXPECT_TRUE(fails_json(j, "'name' must be a string"));
  j = file;
  (*find_node(j["root"], "sphere"))["name"] = "";
  EXPECT_TRUE(fails_json(j, "names are 1 to 128 bytes"));
  j = file;
  (*find_node(j["root"], "sphere"))["name"] = std::string(129, 'n');
  EXPECT_TRUE(fails_json(j, "names are 1 to 128 bytes"));
  // The edits refuse control characters in names; so must files.
  j = file;
  (*find_node(j["root"], "sphere"))["name"] = "two\nlines";
  EXPECT_TRUE(fails_json(j, "control character"));
  j = file;
  (*find_node(j["root"], "rigid_transform"))["children"] = json::object();
  EXPECT_TRUE(fails_json(j, "'children' must be an array"));
}

TEST_F(DamagedFile, FloatsBeyondFloatRange) {
  // 1e39 is a finite JSON number but overflows float: infinite, hence rejected.
  (*find_node(file["root"], "sphere"))["params"]["radius"] = 1e39;
  EXPECT_TRUE(fails_json(file, "radius is infinite"));
  (*find_node(file["root"], "sphere"))["params"]["radius"] = 0.5;
  (*find_node(file["root"], "rigid_transform"))["params"]["translation"] = json::array({0, -1e300, 0});
  EXPECT_TRUE(fails_json(file, "translation is infinite"));
  // A text literal beyond double range is a JSON error, not a silent infinity.
  std::string text = before;
  text.replace(text.find("\"radius\": 0.1"), 13, "\"radius\": 1e999");
  EXPECT_FALSE(load_scene_json(text, &target).ok());
  EXPECT_EQ(save_scene_json(target), before);
}

TEST_F(DamagedFile, BadIds) {
  json j = file;
  (*find_node(j["root"], "box"))["id"] = find_node(j["root"], "sphere")->at("id");
  EXPECT_TRUE(fails_json(j, "duplicate id"));
  j = file;
  (*find_node(j["root"], "sphere"))["id"] = 3;  // Lighting's
  EXPECT_TRUE(fails_json(j, "duplicate id"));
  j = file;
  (*find_node(j["root"], "sphere"))["id"] = j["next_id"];
  EXPECT_TRUE(fails_json(j, "was never allocated"));
  j = file;
  j["next_id"] = 5;
  EXPECT_TRUE(fails_json(j, "was never allocated"));
  j = file;
  (*find_node(j["root"], "sphere"))["id"] = 0;
  EXPECT_TRUE(fails_json(j, "id out of range"));
  j = file;
  (*find_node(j["root"], "sphere"))["id"] = -4;
  EXPECT_TRUE(fails_json(j, "'id' must be a positive integer"));
  j = file;
  (*find_node(j["root"], "sphere"))["id"] = "5";
  EXPECT_TRUE(fails_json(j, "'id' must be a positive integer"));
  j = file;
  (*find_node(j["root"], "sphere"))["id"] = 4294967295ull;
  EXPECT_TRUE(fails_json(j, "id out of range"));
  j = file;
  j["root"]["children"][0]["id"] = 99;  // the fixed nodes keep their ids
  j["next_id"] = 100;
  EXPECT_TRUE(fails_json(j, "\"Distance Field\" (id 2)"));
}

TEST_F(DamagedFile, BrokenSceneRules) {
  // A sphere with a child.
  json j = file;
  j["next_id"] = 100;
  (*find_node(j["root"], "sphere"))["children"] =
      json::array({{{"id", 50}, {"kind", "box"}, {"name", "Inside"}}});
  EXPECT_TRUE(fails_json(j, "primitives are leaves"));
  // A light in the distance field.
  j = file;
  j["root"]["children"][0]["children"].push_back(j["root"]["children"][1]["children"][0]);
  j["root"]["children"][1]["children"].erase(0);
  EXPECT_TRUE(fails_json(j, "lights may only be children of \"Lighting\""));
  // A primitive under Lighting.
  j = file;
  j["root"]["children"][1]["children"].push_back(j["root"]["children"][0]["children"][0]);
  j["root"]["children"][0]["children"].erase(0);
  EXPECT_TRUE(fails_json(j, "only lights and materials may be children of \"Lighting\""));
  // No Lighting.
  j = file;
  j["root"]["children"].erase(1);
  EXPECT_TRUE(fails_json(j, "\"Lighting\""));
  // Lighting before the distance field.
  j = file;
  std::swap(j["root"]["children"][0], j["root"]["children"][1]);
  EXPECT_TRUE(fails_json(j, "exactly \"Distance Field\" and \"Lighting\""));
  // A second distance field.
  j = file;
  j["root"]["children"][0]["children"].push_back(
      {{"id", 9999}, {"kind", "distance_field"}, {"name", "Another"}});
  j["next_id"] = 10000;
  EXPECT_TRUE(fails_json(j, "distance_field 'Another' (id 9999)"));
  // The root of the wrong kind.
  j = file;
  j["root"]["kind"] = "union";
  EXPECT_TRUE(fails_json(j, "must have its root"));
  // A transform without its child, a difference with one operand.
  j = file;
  find_node(j["root"], "rigid_transform")->erase("children");
  EXPECT_TRUE(fails_json(j, "needs at least 1 child"));
  j = file;
  json& t = *find_node(j["root"], "rigid_transform");
  t["kind"] = "difference";
  t.erase("params");
  EXPECT_TRUE(fails_json(j, "needs at least 2 children"));
}

TEST_F(DamagedFile, NestedTooDeeply) {
  // The edits refuse trees deeper than kMaxTreeDepth...
  SceneGraph deep;
  NodeId inner = must_add(deep, NodeKind::kSphere);
  for (size_t i = 0; i + 2 < kMaxTreeDepth; ++i) inner = must_add(deep, NodeKind::kUnion, {}, {inner});
  const std::string before = save_scene_json(deep);
  const auto too_deep = deep.add_node({NodeKind::kUnion, kNoNode, -1, "", {}, {inner}});
  ASSERT_FALSE(too_deep.ok());
  EXPECT_NE(too_deep.status().message().find("levels deep"), std::string::npos) << too_deep.status().message();
  EXPECT_EQ(save_scene_json(deep), before);
  // ...the deepest tree they allow loads again...
  SceneGraph reloaded;
  ASSERT_TRUE(load_scene_json(before, &reloaded).ok());
  EXPECT_EQ(save_scene_json(reloaded), before);
  // ...and a file nested far deeper is refused without unbounded recursion.
  json node = {{"id", 4}, {"kind", "sphere"}, {"name", "S"}};
  for (int i = 0; i < 400; ++i)
    node = {{"id", 5 + i}, {"kind", "union"}, {"name", "U"}, {"children", json::array({node})}};
  json file = json::parse(save_scene_json(SceneGraph()));
  file["root"]["children"][0]["children"] = json::array({node});
  file["next_id"] = 1000;
  EXPECT_TRUE(fails(file.dump(), "levels deep"));
  // A moderately deep tree is fine.
  SceneGraph ok;
  inner = must_add(ok, NodeKind::kSphere);
  for (int i = 0; i < 100; ++i) inner = must_add(ok, NodeKind::kRigidTransform, {}, {inner});
  SceneGraph copy;
  ASSERT_TRUE(load_scene_json(save_scene_json(ok), &copy).ok());
  EXPECT_EQ(save_scene_json(copy), save_scene_json(ok));
}

// -- files at scale: validation is O(n log n), so these take well under a second ---------

// 100,000 nodes: the fixed three, 49,998 spheres and boxes each under its own transform,
// and one more sphere. Built through from_parts (itself validated), not edit by edit.
SceneGraph hundred_thousand_nodes() {
  std::map<NodeId, Node> nodes = SceneGraph().nodes();
  NodeId next = kFirstUserId;
  auto add = [&](NodeKind kind, NodeId parent, std::string name) {
    Node n;
    n.id = next++;
    n.kind = kind;
    n.name = std::move(name);
    n.parent = parent;
    n.values = default_values(kind_spec(kind));
    nodes[parent].children.push_back(n.id);
    nodes[n.id] = n;
    return n.id;
  };
  for (int i = 0; i < 49998; ++i) {
    const NodeId t = add(NodeKind::kRigidTransform, kDistanceFieldId, "Transform " + std::to_string(i + 1));
    add(i % 2 ? NodeKind::kBox : NodeKind::kSphere, t, "Object " + std::to_string(i + 1));
    nodes[t].values[0] = float(i % 250) * 3.0f;  // translation.x: not all alike
  }
  add(NodeKind::kSphere, kDistanceFieldId, "Last");
  std::vector<float> render;
  for (const ParamSpec& p : render_setting_specs()) render.push_back(p.value[0]);
  Result<SceneGraph> g = SceneGraph::from_parts(std::move(nodes), next, {}, render);
  EXPECT_TRUE(g.ok()) << g.status().message();
  return g.ok() ? std::move(g.value()) : SceneGraph();
}

TEST(SceneFileScale, AHundredThousandNodesLoadAndValidate) {
  const SceneGraph original = hundred_thousand_nodes();
  ASSERT_EQ(original.next_id(), 100001u);
  const std::string text = save_scene_json(original);
  const auto start = std::chrono::steady_clock::now();
  Result<SceneGraph> loaded = parse_scene_json(text);
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  ASSERT_TRUE(loaded.ok()) << loaded.status().message();
  EXPECT_EQ(loaded.value().nodes().size(), 100000u);
  EXPECT_EQ(loaded.value().node(kDistanceFieldId).children.size(), 49999u);
  EXPECT_TRUE(loaded.value().nodes() == original.nodes());
  const auto v0 = std::chrono::steady_clock::now();
  EXPECT_TRUE(loaded.value().check_invariants().ok());
  const double validate_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - v0).count();
  // Printed, not asserted (no timing assertions in tests; bench/scene_memory_bench).
  std::printf("100,000-node file (%.1f MB): parse and validate %.0f ms, validation alone %.0f ms\n",
              double(text.size()) / (1 << 20), ms, validate_ms);
}

// `text` with its one occurrence of `from` replaced by `to`.
std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  EXPECT_EQ(text.find(from, at + 1), std::string::npos) << from << " is not unique";
  return at == std::string::npos ? text : text.replace(at, from.size(), to);
}

TEST(SceneFileScale, AMalformedHundredThousandNodeFileIsRefusedAndChangesNothing) {
  const std::string good = save_scene_json(hundred_thousand_nodes());
  SceneGraph target = make_demo_scene();
  const std::string before = save_scene_json(target);
  const uint64_t revision = target.revision(), topology = target.topology_revision();
  auto refused = [&](const std::string& text, const std::vector<std::string>& needles) {
    const auto start = std::chrono::steady_clock::now();
    const Status s = load_scene_json(text, &target);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    std::printf("refused in %.0f ms: %s\n", ms, s.ok() ? "(accepted)" : s.message().c_str());
    ASSERT_FALSE(s.ok());
    EXPECT_EQ(s.code(), ErrorCode::kInvalidArgument);
    for (const std::string& n : needles) EXPECT_NE(s.message().find(n), std::string::npos) << s.message();
    EXPECT_TRUE(save_scene_json(target) == before);  // not EXPECT_EQ: no 60 MB in the log
    EXPECT_EQ(target.revision(), revision);
    EXPECT_EQ(target.topology_revision(), topology);
  };
  // Rules the scene validation finds, near the end of the file and in its header.
  refused(replaced(good, "\"name\": \"Object 49998\"", "\"name\": \"Object\\t49998\""),
          {"invalid scene", "(id 99999)", "control character"});
  refused(replaced(good, "\"next_id\": 100001,", "\"next_id\": 50000,"), {"invalid scene", "was never allocated"});
  // The reader's: an id given twice.
  refused(replaced(good, "\"id\": 23,", "\"id\": 25,"), {"node id 25: duplicate id"});
}

TEST(SceneFile, ParseNeverTouchesAnExistingScene) {
  SceneGraph g = make_demo_scene();
  const std::string text = save_scene_json(g);
  const uint64_t revision = g.revision();
  Result<SceneGraph> other = parse_scene_json(save_scene_json(every_kind_scene(5)));
  ASSERT_TRUE(other.ok());
  EXPECT_EQ(save_scene_json(g), text);
  EXPECT_EQ(g.revision(), revision);
}

// ---------------------------------------------------------------------------------------
// Assets (format version 2).

std::shared_ptr<sdf::DistanceGrid> cell_grid(std::vector<float> values) {
  auto g = std::make_shared<sdf::DistanceGrid>();
  g->size = glm::ivec3(2);
  g->origin = {0.5f, -1.0f, 2.0f};
  g->spacing = 0.25f;
  g->values = std::move(values);
  return g;
}

TEST(SceneFile, GridDataIsLittleEndianFloat32InBase64) {
  SceneGraph g;
  const AssetId a = test_util::must_add_grid(g, cell_grid({0.5f, -0.25f, 1, 2, 3, 4, 5, 6}), "Cell");
  must_add(g, NodeKind::kDistanceGrid, {{"grid", {float(a)}}});
  const json j = json::parse(save_scene_json(g));
  EXPECT_EQ(j["version"], 2);
  EXPECT_EQ(j["next_asset_id"], 2);
  ASSERT_EQ(j["assets"].size(), 1u);
  const json& asset = j["assets"][0];
  EXPECT_EQ(asset["id"], 1);
  EXPECT_EQ(asset["name"], "Cell");
  EXPECT_EQ(asset["kind"], "grid");
  EXPECT_EQ(asset["size"], json::array({2, 2, 2}));
  EXPECT_EQ(asset["origin"], json::array({0.5, -1.0, 2.0}));
  EXPECT_EQ(asset["spacing"], 0.25);
  // 0.5f = 00 00 00 3f, -0.25f = 00 00 80 be, ... (worked out with Python's struct '<8f').
  EXPECT_EQ(asset["data"], "AAAAPwAAgL4AAIA/AAAAQAAAQEAAAIBAAACgQAAAwEA=");
  EXPECT_EQ(find_param(kind_spec(NodeKind::kDistanceGrid), "grid"), 0);
}

TEST(SceneFile, GridsRoundTripByteIdentical) {
  SceneGraph g = every_kind_scene(11);
  // A removed asset's id stays used across save and load.
  const AssetId gone = test_util::must_add_grid(g, awkward_grid(5, {2, 2, 2}));
  ASSERT_TRUE(g.remove_asset(gone).ok());
  const std::string text = save_scene_json(g);
  Result<SceneGraph> loaded = parse_scene_json(text);
  ASSERT_TRUE(loaded.ok()) << loaded.status().message();
  expect_same_scene(g, loaded.value());
  EXPECT_EQ(save_scene_json(loaded.value()), text);
  EXPECT_EQ(loaded.value().next_asset_id(), gone + 1);
  EXPECT_TRUE(loaded.value().check_invariants().ok());
  // The loaded grid holds its own copy, equal bit for bit, and evaluates the same.
  const FlatScene a = flatten_scene(g), b = flatten_scene(loaded.value());
  ASSERT_EQ(a.program.grids.size(), 2u);
  ASSERT_EQ(b.program.grids.size(), 2u);
  EXPECT_NE(a.program.grids[0].get(), b.program.grids[0].get());
  EXPECT_TRUE(same_bits(a.program.grids[0]->values, b.program.grids[0]->values));
}

TEST(SceneFile, VersionOneFilesStillLoadButHoldNoAssets) {
  const std::string v1 = R"({"format": "dfm-scene", "version": 1, "next_id": 5,
    "root": {"id": 1, "kind": "root", "name": "Scene", "children": [
      {"id": 2, "kind": "distance_field", "name": "Distance Field", "children": [
        {"id": 4, "kind": "sphere", "name": "S"}]},
      {"id": 3, "kind": "lighting", "name": "Lighting"}]}})";
  Result<SceneGraph> r = parse_scene_json(v1);
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_TRUE(r.value().assets().empty());
  EXPECT_EQ(r.value().next_asset_id(), 1u);
  EXPECT_EQ(json::parse(save_scene_json(r.value()))["version"], kSceneFormatVersion);  // written as 2
  json with_assets = json::parse(v1);
  with_assets["assets"] = json::array();
  Result<SceneGraph> refused = parse_scene_json(with_assets.dump());
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.status().message().find("unknown field 'assets'"), std::string::npos);
  with_assets["version"] = 2;
  EXPECT_TRUE(parse_scene_json(with_assets.dump()).ok());
}

TEST_F(DamagedFile, BadAssets) {
  // The target now holds a grid shown by a node, so a damaged file must leave that too.
  const AssetId a = test_util::must_add_grid(target, cell_grid({1, 1, 1, 1, 1, 1, 1, 1}), "Cell");
  must_add(target, NodeKind::kDistanceGrid, {{"grid", {float(a)}}});
  before = save_scene_json(target);
  file = json::parse(before);
  ASSERT_EQ(file["assets"][0]["data"], "AACAPwAAgD8AAIA/AACAPwAAgD8AAIA/AACAPwAAgD8=");
  json j = file;
  auto data = [&](const std::string& d) {
    j = file;
    j["assets"][0]["data"] = d;
    return j;
  };
  // Damaged or short base64.
  EXPECT_TRUE(fails_json(data("AACAPwAAgD8AAIA/AACAPwAAgD8AAIA/AACAPwAAgD"), "not a multiple of 4"));
  EXPECT_TRUE(fails_json(data("AACAPwAAgD8AAIA/AACAPwAAgD8AAIA/AACAPw=="), "data holds 28 bytes; the size needs 32"));
  EXPECT_TRUE(fails_json(data(""), "data holds 0 bytes"));
  EXPECT_TRUE(fails_json(data("AACAPwAAgD8AAIA/AACAPwAAgD8AAIA/AACAP!AAgD8="), "bad character at offset 37"));
  EXPECT_TRUE(fails_json(data("AACAPwAAgD8AAIA/AACAPwAA\nD8AAIA/AACAPwAAgD8="), "bad character at offset 24"));
  EXPECT_TRUE(fails_json(data("AACAPwAA=D8AAIA/AACAPwAAgD8AAIA/AACAPwAAgD8="), "bad character at offset 8"));
  EXPECT_TRUE(fails_json(data("AACAPwAAgD8AAIA/AACAPwAAgD8AAIA/AACAPwAAgD9="), "non-zero bits"));
  // NaN and infinite samples (1.0 x 7, then 0x7fc00000 and 0x7f800000).
  EXPECT_TRUE(fails_json(data("AACAPwAAgD8AAIA/AACAPwAAgD8AAIA/AACAPwAAwH8="), "sample 7 is NaN"));
  EXPECT_TRUE(fails_json(data("AACAPwAAgD8AAIA/AACAPwAAgD8AAIA/AACAPwAAgH8="), "sample 7 is infinite"));
  // The size and the data disagree; sizes out of range (checked before decoding).
  j = file;
  j["assets"][0]["size"] = json::array({2, 2, 3});
  EXPECT_TRUE(fails_json(j, "the size needs 48"));
  j["assets"][0]["size"] = json::array({2, 2, 1});
  EXPECT_TRUE(fails_json(j, "'size' must hold integers in [2, 1024]"));
  j["assets"][0]["size"] = json::array({2, 2, 5000});
  EXPECT_TRUE(fails_json(j, "'size' must hold integers"));
  j["assets"][0]["size"] = json::array({1024, 1024, 1024});
  EXPECT_TRUE(fails_json(j, "at most 134217728 samples"));
  j["assets"][0]["size"] = json::array({2, 2});
  EXPECT_TRUE(fails_json(j, "'size' must be an array of 3 integers"));
  // Other fields.
  j = file;
  j["assets"][0]["spacing"] = 0;
  EXPECT_TRUE(fails_json(j, "spacing must be in"));
  j = file;
  j["assets"][0]["origin"] = json::array({0, "1", 0});
  EXPECT_TRUE(fails_json(j, "'origin' must hold numbers"));
  j = file;
  j["assets"][0]["kind"] = "image";  // grid data is no PNG or JPEG file
  EXPECT_TRUE(fails_json(j, "not a PNG or JPEG image"));
  j["assets"][0]["kind"] = "texture";
  EXPECT_TRUE(fails_json(j, "unknown asset kind 'texture'"));
  j = file;
  j["assets"][0]["texels"] = 1;
  EXPECT_TRUE(fails_json(j, "unknown field 'texels'"));
  j = file;
  j["assets"][0].erase("data");
  EXPECT_TRUE(fails_json(j, "'data' must be a string"));
  j = file;
  j["assets"][0]["name"] = "";
  EXPECT_TRUE(fails_json(j, "names are 1 to 128 bytes"));
  j = file;
  j["assets"] = json::object();
  EXPECT_TRUE(fails_json(j, "'assets' must be an array"));
  // Ids: duplicates, never allocated, out of range.
  j = file;
  j["assets"].push_back(j["assets"][0]);
  EXPECT_TRUE(fails_json(j, "asset id 1: duplicate id"));
  j = file;
  j["assets"][0]["id"] = 0;
  EXPECT_TRUE(fails_json(j, "'id' must be an integer in [1, 16777216]"));
  j = file;
  j["next_asset_id"] = 0;
  EXPECT_TRUE(fails_json(j, "'next_asset_id'"));
  // A node naming an asset the file lacks, or a removed one.
  j = file;
  (*find_node(j["root"], "distance_grid"))["params"]["grid"] = 2;
  EXPECT_TRUE(fails_json(j, "grid 2 names no asset"));
  j = file;
  j["assets"] = json::array();
  EXPECT_TRUE(fails_json(j, "grid 1 names no asset"));
}

}  // namespace
}  // namespace dfm::scene
