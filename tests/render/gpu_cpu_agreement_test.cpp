// The field sampled through the generated shader matches the CPU evaluator (DESIGN.md
// "One source of truth"): >= 10,000 random points per scene, on every backend.
#include <cmath>
#include <optional>
#include <set>
#include <random>

#include <gtest/gtest.h>

#include "render/test_scenes.h"
#include "scene/demo_scene.h"
#include "scene/flatten.h"
#include "sdf/evaluator.h"

namespace dfm::render {
namespace {

using testing::kBackends;

// The scenes span about 10 units; 1e-4 of that is the agreement the issue asks for.
// float32 on both sides, same formulas: differences come only from fused multiply-adds
// and the GPU's sqrt, a few ulps.
constexpr float kSceneSize = 10.0f;
constexpr float kTolerance = 1e-4f * kSceneSize;
constexpr size_t kPoints = 12000;

struct Mismatch {
  size_t distance = 0, ids = 0;
  float worst = 0;
};

Mismatch compare(Renderer& r, const scene::SceneGraph& g, unsigned seed,
                 std::optional<codegen::ParamAccess> access = std::nullopt) {
  const scene::FlatScene flat = scene::flatten_scene(g);
  std::string log;
  codegen::GeneratorOptions options = r.generator_options();
  if (access) options.param_access = *access;
  EXPECT_TRUE(r.set_scene(flat, options, &log)) << log;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-0.5f * kSceneSize, 0.5f * kSceneSize);
  std::vector<glm::vec3> points(kPoints);
  for (auto& p : points) p = {u(rng), u(rng), u(rng)};
  std::vector<glm::vec2> gpu;
  std::string error;
  EXPECT_TRUE(r.probe(points, &gpu, &error)) << error;
  std::vector<float> cpu(kPoints);
  std::vector<uint32_t> ids(kPoints);
  std::vector<int32_t> leaves(kPoints);
  sdf::evaluate_distances(flat.program, points.data(), kPoints, cpu.data(), ids.data(), 0, leaves.data());
  Mismatch m;
  if (gpu.size() != kPoints) return {kPoints, kPoints, 1e9f};
  for (size_t i = 0; i < kPoints; ++i) {
    const float diff = std::fabs(gpu[i].x - cpu[i]);
    m.worst = std::max(m.worst, diff);
    if (!(diff <= kTolerance)) ++m.distance;
    const float leaf = gpu[i].y;
    const uint32_t gpu_id = leaf < 0 ? 0u : flat.program.leaf_pick_ids.at(size_t(leaf));
    // The winning leaf (the colour) and the pick id must both agree. Where two leaves'
    // distances tie to within rounding either may win, so a couple of differences in
    // 12,000 random points are allowed; a bug in the leaf tables or the fold order shows
    // up as hundreds.
    if (gpu_id != ids[i] || int32_t(leaf) != leaves[i]) ++m.ids;
  }
  return m;
}

class GpuCpuAgreement : public ::testing::TestWithParam<BackendKind> {};

TEST_P(GpuCpuAgreement, DemoScene) {
  auto r = testing::make_renderer(GetParam());
  ASSERT_TRUE(r);
  const Mismatch m = compare(*r, scene::make_demo_scene(), 1);
  EXPECT_EQ(m.distance, 0u) << "worst difference " << m.worst;
  EXPECT_LE(m.ids, 2u);  // ties only
}

TEST_P(GpuCpuAgreement, CsgSceneWithEveryOperatorAndTransform) {
  auto r = testing::make_renderer(GetParam());
  ASSERT_TRUE(r);
  const Mismatch m = compare(*r, testing::make_csg_scene(), 2);
  EXPECT_EQ(m.distance, 0u) << "worst difference " << m.worst;
  EXPECT_LE(m.ids, 2u);
}

TEST_P(GpuCpuAgreement, RandomScenes) {
  auto r = testing::make_renderer(GetParam());
  ASSERT_TRUE(r);
  const unsigned seeds[] = {11u, 12u, 13u, 14u, 15u, 16u};
  // Together the scenes hold every kind of the distance field, so no node escapes the check.
  std::set<scene::NodeKind> kinds;
  std::vector<scene::SceneGraph> scenes;
  for (unsigned seed : seeds) scenes.push_back(testing::make_random_scene(seed, 14));
  scenes.push_back(testing::make_csg_scene());
  for (const scene::SceneGraph& g : scenes)
    for (const auto& [id, n] : g.nodes()) kinds.insert(n.kind);
  for (const scene::KindSpec& k : scene::catalogue()) {
    const bool field = k.category == scene::NodeCategory::kPrimitive ||
                       k.category == scene::NodeCategory::kTransform ||
                       k.category == scene::NodeCategory::kOperator;
    if (field) {
      EXPECT_TRUE(kinds.count(k.kind)) << k.name << " is in no agreement scene";
    }
  }
  for (unsigned seed : seeds) {
    const Mismatch m = compare(*r, testing::make_random_scene(seed, 14), seed);
    EXPECT_EQ(m.distance, 0u) << "seed " << seed << " worst difference " << m.worst;
    EXPECT_LE(m.ids, 2u) << "seed " << seed;
  }
}

TEST_P(GpuCpuAgreement, EveryParameterAccessMode) {
  auto r = testing::make_renderer(GetParam());
  ASSERT_TRUE(r);
  for (codegen::ParamAccess a : {codegen::ParamAccess::kUniformBlock, codegen::ParamAccess::kPrivateCopy,
                                 codegen::ParamAccess::kLiterals}) {
    const Mismatch m = compare(*r, testing::make_csg_scene(), 5, a);
    EXPECT_EQ(m.distance, 0u) << "mode " << int(a) << " worst difference " << m.worst;
    EXPECT_LE(m.ids, 2u) << "mode " << int(a);
  }
}

TEST_P(GpuCpuAgreement, ParameterUploadIsSeenWithoutRecompiling) {
  auto r = testing::make_renderer(GetParam());
  ASSERT_TRUE(r);
  scene::SceneGraph g = scene::make_demo_scene();
  scene::FlatScene flat = scene::flatten_scene(g);
  std::string log;
  ASSERT_TRUE(r->set_scene(flat, &log)) << log;
  const uint64_t generation = r->program_generation();
  scene::NodeId sphere = 0;
  for (const auto& [id, n] : g.nodes())
    if (n.kind == scene::NodeKind::kSphere) sphere = id;
  ASSERT_TRUE(g.set_params(sphere, {{"radius", {1.25f}}}).ok());
  scene::pack_parameters(g, flat);
  ASSERT_TRUE(r->upload_parameters(flat.program.params, &log)) << log;
  EXPECT_EQ(r->program_generation(), generation);
  // The sphere's centre is at (-3, 0.75, 0): its distance is now -1.25.
  std::vector<glm::vec2> out;
  ASSERT_TRUE(r->probe({{-3.0f, 0.75f, 0.0f}}, &out, &log)) << log;
  ASSERT_EQ(out.size(), 1u);
  EXPECT_NEAR(out[0].x, -1.25f, 1e-5f);
}

INSTANTIATE_TEST_SUITE_P(Backends, GpuCpuAgreement, ::testing::ValuesIn(kBackends),
                         testing::backend_test_name);

}  // namespace
}  // namespace dfm::render
