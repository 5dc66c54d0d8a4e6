// The field sampled through the generated shader matches the CPU evaluator (DESIGN.md
// "One source of truth"): >= 10,000 random points per scene, on every backend.
#include <cmath>
#include <cstdio>
#include <optional>
#include <set>
#include <random>

#include <gtest/gtest.h>

#include "render/status_test_util.h"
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
  size_t exact = 0, bounded = 0;  // points held to equality, points held to "not above"
};

Mismatch compare(Renderer& r, const scene::SceneGraph& g, unsigned seed,
                 std::optional<codegen::ParamAccess> access = std::nullopt, float tolerance = kTolerance,
                 codegen::SceneEvaluation evaluation = codegen::SceneEvaluation::kStraightLine,
                 std::optional<codegen::TableAccess> table = std::nullopt,
                 const std::vector<glm::vec3>& extra_points = {}) {
  const scene::FlatScene flat = scene::flatten_scene(g);
  codegen::GeneratorOptions options = r.generator_options();
  options.evaluation = evaluation;
  if (access) options.param_access = *access;
  if (table) options.table_access = *table;
  EXPECT_TRUE(testing::succeeded(r.set_scene(flat, options)));
  EXPECT_EQ(r.evaluation(), evaluation);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-0.5f * kSceneSize, 0.5f * kSceneSize);
  std::vector<glm::vec3> points(kPoints);
  for (auto& p : points) p = {u(rng), u(rng), u(rng)};
  points.insert(points.end(), extra_points.begin(), extra_points.end());
  const size_t n = points.size();
  std::vector<glm::vec2> gpu;
  EXPECT_TRUE(testing::succeeded(r.probe(points, &gpu)));
  std::vector<float> cpu(n);
  std::vector<uint32_t> ids(n);
  std::vector<int32_t> leaves(n);
  sdf::evaluate_distances(flat.program, points.data(), n, cpu.data(), ids.data(), 0, leaves.data());
  Mismatch m;
  if (gpu.size() != n) return {n, n, 1e9f};
  // Templates evaluate a culled field (codegen/scene_tables.h): equal to the full field
  // wherever that is below the candidate grid's bound, never above it. Same inputs, same
  // grid as the renderer's.
  const bool culled = r.evaluation() == codegen::SceneEvaluation::kTemplates;
  const codegen::CandidateGrid grid =
      culled ? codegen::build_candidate_grid(flat.program, scene::scene_lipschitz(flat)) : codegen::CandidateGrid{};
  for (size_t i = 0; i < n; ++i) {
    if (culled && !(cpu[i] < codegen::grid_bound_at(grid, points[i]) - tolerance)) {
      ++m.bounded;
      if (!(gpu[i].x <= cpu[i] + tolerance)) ++m.distance;  // never above the full field
      continue;
    }
    ++m.exact;
    const float diff = std::fabs(gpu[i].x - cpu[i]);
    m.worst = std::max(m.worst, diff);
    if (!(diff <= tolerance)) ++m.distance;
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
  // The distance grid, compared with its own tolerance in GridScenes below.
  scenes.push_back(testing::make_grid_scene().graph);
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
  for (codegen::ParamAccess a : {codegen::ParamAccess::kDirect, codegen::ParamAccess::kPrivateCopy,
                                 codegen::ParamAccess::kLiterals}) {
    const Mismatch m = compare(*r, testing::make_csg_scene(), 5, a);
    EXPECT_EQ(m.distance, 0u) << "mode " << int(a) << " worst difference " << m.worst;
    EXPECT_LE(m.ids, 2u) << "mode " << int(a);
  }
}

// Both ways of reading the buffers (texel fetches, image loads: codegen::TableAccess), in
// both programs, on a scene that reads every table. The renderer serves with image loads
// on software rasterizers that have them, so the default path is the one measured there.
TEST_P(GpuCpuAgreement, EveryTableAccessMode) {
  auto r = testing::make_renderer(GetParam());
  ASSERT_TRUE(r);
  const bool images = r->image_loads();
  EXPECT_EQ(r->generator_options().table_access, images && r->context_info().software
                                                     ? codegen::TableAccess::kImageLoad
                                                     : codegen::TableAccess::kTexelFetch);
  std::vector<codegen::TableAccess> modes = {codegen::TableAccess::kTexelFetch};
  if (images) modes.push_back(codegen::TableAccess::kImageLoad);
  // llvmpipe has GL 4.5: both modes run here.
  if (r->context_info().software) EXPECT_TRUE(images);
  const scene::SceneGraph g = testing::make_many_objects_scene(43, 60);
  for (codegen::TableAccess a : modes) {
    for (codegen::SceneEvaluation e : {codegen::SceneEvaluation::kStraightLine, codegen::SceneEvaluation::kTemplates}) {
      const Mismatch m = compare(*r, e == codegen::SceneEvaluation::kTemplates ? g : testing::make_csg_scene(), 6,
                                 std::nullopt, kTolerance, e, a);
      EXPECT_EQ(m.distance, 0u) << "access " << int(a) << " evaluation " << int(e) << " worst difference " << m.worst;
      EXPECT_LE(m.ids, 2u) << "access " << int(a) << " evaluation " << int(e);
      const std::string source = r->raymarch_fragment_source();
      const bool loads = source.find("imageLoad(") != std::string::npos;
      EXPECT_EQ(loads, a == codegen::TableAccess::kImageLoad) << "access " << int(a);
      EXPECT_EQ(source.find("texelFetch(dfm_") == std::string::npos, a == codegen::TableAccess::kImageLoad);
    }
  }
}

TEST_P(GpuCpuAgreement, ParameterUploadIsSeenWithoutRecompiling) {
  auto r = testing::make_renderer(GetParam());
  ASSERT_TRUE(r);
  scene::SceneGraph g = scene::make_demo_scene();
  scene::FlatScene flat = scene::flatten_scene(g);
  ASSERT_TRUE(testing::succeeded(r->set_scene(flat)));
  const uint64_t generation = r->program_generation();
  scene::NodeId sphere = 0;
  for (const auto& [id, n] : g.nodes())
    if (n.kind == scene::NodeKind::kSphere) sphere = id;
  ASSERT_TRUE(g.set_params(sphere, {{"radius", {1.25f}}}).ok());
  scene::pack_parameters(g, flat);
  ASSERT_TRUE(testing::succeeded(r->upload_parameters(flat)));
  EXPECT_EQ(r->program_generation(), generation);
  // The sphere's centre is at (-3, 0.75, 0): its distance is now -1.25.
  std::vector<glm::vec2> out;
  ASSERT_TRUE(testing::succeeded(r->probe({{-3.0f, 0.75f, 0.0f}}, &out)));
  ASSERT_EQ(out.size(), 1u);
  EXPECT_NEAR(out[0].x, -1.25f, 1e-5f);
}

// Two sampled fields (a sphere and a box evaluated on grids), moved, rotated, scaled,
// smooth-unioned and cut by an analytic sphere. The GPU interpolates with the texture
// unit, whose weights are fixed point: 8 bits below the texel on common hardware, so each
// of the three weights may be off by up to 1/256 (rounding: 1/512), and each moves the
// value by at most the difference of neighbouring samples, at most one spacing. Hence 3 /
// 256 of the largest world spacing (the scaled box's), plus the analytic tolerance; the
// agreement is far closer where the texture unit filters in float (llvmpipe).
TEST_P(GpuCpuAgreement, GridScenesWithinTheTrilinearTolerance) {
  auto r = testing::make_renderer(GetParam());
  ASSERT_TRUE(r);
  constexpr float kGridTolerance = 3.0f / 256.0f * testing::kGridSceneSpacing + kTolerance;
  const testing::GridScene grids = testing::make_grid_scene();
  ASSERT_EQ(scene::flatten_scene(grids.graph).program.grids.size(), 2u);
  for (codegen::ParamAccess a : {codegen::ParamAccess::kDirect, codegen::ParamAccess::kPrivateCopy,
                                 codegen::ParamAccess::kLiterals}) {
    const Mismatch m = compare(*r, grids.graph, 21, a, kGridTolerance);
    EXPECT_EQ(m.distance, 0u) << "mode " << int(a) << " worst difference " << m.worst;
    // Grid leaves tie with their neighbours within the grid tolerance, not just rounding:
    // a few more ties than the analytic scenes', still far below what a wrong table gives.
    EXPECT_LE(m.ids, 8u) << "mode " << int(a);
    std::printf("[ info ] %s, mode %d: worst GPU/CPU difference %.3g (tolerance %.3g)\n",
                backend_kind_name(GetParam()), int(a), double(m.worst), double(kGridTolerance));
  }
  // Points inside the grids' boxes, where interpolation happens (the random points
  // above mostly fall outside them).
  std::mt19937 rng(4);
  std::uniform_real_distribution<float> u(-1.9f, 1.9f);
  const scene::FlatScene flat = scene::flatten_scene(grids.graph);
  ASSERT_TRUE(testing::succeeded(r->set_scene(flat)));
  std::vector<glm::vec3> points(kPoints);
  for (auto& p : points) p = {u(rng), 0.2f + 0.6f * u(rng), u(rng)};
  std::vector<glm::vec2> gpu;
  ASSERT_TRUE(testing::succeeded(r->probe(points, &gpu)));
  std::vector<float> cpu(kPoints);
  sdf::evaluate_distances(flat.program, points.data(), kPoints, cpu.data(), nullptr);
  float worst = 0;
  size_t bad = 0;
  for (size_t i = 0; i < kPoints; ++i) {
    const float diff = std::fabs(gpu.at(i).x - cpu[i]);
    worst = std::max(worst, diff);
    bad += !(diff <= kGridTolerance);
  }
  EXPECT_EQ(bad, 0u) << "worst difference " << worst;
  EXPECT_GT(worst, 0.0f);  // the GPU really sampled the atlas, not the CPU's numbers
  std::printf("[ info ] inside the boxes: worst difference %.3g\n", double(worst));
}

// The templated scene function (codegen/scene_tables.h, shaders/sdf/scene_grid.glsl) on
// every scene above: the same field and the same winning leaf as the CPU's whole-program
// evaluation, so its object split, candidate grid and tie rule change nothing.
TEST_P(GpuCpuAgreement, TemplatesAgreeOnEveryScene) {
  auto r = testing::make_renderer(GetParam());
  ASSERT_TRUE(r);
  constexpr auto kTemplates = codegen::SceneEvaluation::kTemplates;
  std::vector<std::pair<std::string, scene::SceneGraph>> scenes = {
      {"demo", scene::make_demo_scene()}, {"csg", testing::make_csg_scene()}};
  for (unsigned seed : {11u, 12u, 13u, 14u, 15u, 16u})
    scenes.push_back({"random " + std::to_string(seed), testing::make_random_scene(seed, 14)});
  for (const auto& [name, g] : scenes) {
    const Mismatch m = compare(*r, g, 31, std::nullopt, kTolerance, kTemplates);
    EXPECT_EQ(m.distance, 0u) << name << ": worst difference " << m.worst;
    EXPECT_LE(m.ids, 2u) << name;
  }
  constexpr float kGridTolerance = 3.0f / 256.0f * testing::kGridSceneSpacing + kTolerance;
  const Mismatch m = compare(*r, testing::make_grid_scene().graph, 32, std::nullopt, kGridTolerance, kTemplates);
  EXPECT_EQ(m.distance, 0u) << "grids: worst difference " << m.worst;
  EXPECT_LE(m.ids, 8u);
}

// Issue 17: agreement on a scene of more than 1,000 nodes, where each point evaluates only
// its cell's candidates, and on random points of a box around it.
TEST_P(GpuCpuAgreement, TemplatesAgreeOnAThousandNodeScene) {
  auto r = testing::make_renderer(GetParam());
  ASSERT_TRUE(r);
  const scene::SceneGraph g = testing::make_many_objects_scene(41, 360);
  ASSERT_GE(g.nodes().size(), 1000u);
  const scene::FlatScene flat = scene::flatten_scene(g);
  ASSERT_GE(flat.program.objects.size(), 300u);
  ASSERT_FALSE(flat.program.bvh.empty());
  EXPECT_EQ(codegen::choose_evaluation(flat), codegen::SceneEvaluation::kTemplates);
  // Eight shapes, each alone and under a shared group transform, and the ground: 17 at
  // most, however many objects.
  EXPECT_LE(codegen::find_templates(flat).templates.size(), 17u);
  const Mismatch m = compare(*r, g, 42, std::nullopt, kTolerance, codegen::SceneEvaluation::kTemplates);
  EXPECT_EQ(m.distance, 0u) << "worst difference " << m.worst;
  EXPECT_LE(m.ids, 2u);
  EXPECT_GT(m.exact, kPoints / 4) << "too few points where the culled field is promised exact";
}

// Objects far apart from the rest (codegen exterior_objects) are left out of the grid's
// box and evaluated by every point outside it: the GPU's field beside them is still the
// CPU's, and so it is in the scene.
TEST_P(GpuCpuAgreement, TemplatesAgreeBesideObjectsFarApart) {
  auto r = testing::make_renderer(GetParam());
  ASSERT_TRUE(r);
  scene::SceneGraph g = testing::make_many_objects_scene(41, 360);
  const glm::vec3 far_above(0.3f, 40.0f * kSceneSize, 0.2f);
  testing::rigid(g, far_above, {0, 0, 0, 1}, testing::add(g, scene::NodeKind::kSphere, {{"radius", {0.4f}}}));
  const scene::FlatScene flat = scene::flatten_scene(g);
  EXPECT_EQ(codegen::build_candidate_grid(flat.program, scene::scene_lipschitz(flat)).exterior, 1u);
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> around(-1.5f, 1.5f);
  std::vector<glm::vec3> beside(4000);
  for (auto& p : beside) p = far_above + glm::vec3(around(rng), around(rng), around(rng));
  const Mismatch m = compare(*r, g, 43, std::nullopt, kTolerance, codegen::SceneEvaluation::kTemplates, std::nullopt,
                             beside);
  EXPECT_EQ(m.distance, 0u) << "worst difference " << m.worst;
  EXPECT_LE(m.ids, 2u);
  EXPECT_GT(m.exact, kPoints / 4 + beside.size()) << "the field beside the sphere is promised exact";
}

// Adding and deleting objects of shapes already present is an upload: the program that
// serves stays (program_generation unchanged) and the GPU sees the new objects at once.
TEST_P(GpuCpuAgreement, TemplateTopologyEditsDoNotCompile) {
  auto r = testing::make_renderer(GetParam());
  ASSERT_TRUE(r);
  scene::SceneGraph g = testing::make_many_objects_scene(43, 200);
  ASSERT_TRUE(testing::succeeded(r->set_scene(scene::flatten_scene(g))));
  ASSERT_EQ(r->evaluation(), codegen::SceneEvaluation::kTemplates);
  const uint64_t generation = r->program_generation();
  const glm::vec3 far_away(40.0f, 0.0f, 40.0f);
  std::vector<scene::NodeId> added;
  for (int i = 0; i < 5; ++i) {
    auto sphere = g.add_node({scene::NodeKind::kSphere, scene::kNoNode, -1, "", {{"radius", {0.5f + 0.1f * float(i)}}}, {}});
    ASSERT_TRUE(sphere.ok());
    auto moved = g.add_node({scene::NodeKind::kRigidTransform, scene::kNoNode, -1, "",
                             {{"translation", {far_away.x, 0.0f, far_away.z + 3.0f * float(i)}}}, {sphere.value()}});
    ASSERT_TRUE(moved.ok()) << moved.status().message();
    added.push_back(moved.value());
    const scene::FlatScene flat = scene::flatten_scene(g);
    ASSERT_TRUE(testing::succeeded(r->set_scene(flat)));
    std::vector<glm::vec2> out;
    ASSERT_TRUE(testing::succeeded(r->probe({far_away + glm::vec3(0.0f, 0.0f, 3.0f * float(i))}, &out)));
    ASSERT_EQ(out.size(), 1u);
    EXPECT_NEAR(out[0].x, -(0.5f + 0.1f * float(i)), 1e-5f);
  }
  for (scene::NodeId id : added) ASSERT_TRUE(g.delete_node(id, true).ok());
  ASSERT_TRUE(testing::succeeded(r->set_scene(scene::flatten_scene(g))));
  std::vector<glm::vec2> out;
  ASSERT_TRUE(testing::succeeded(r->probe({far_away}, &out)));
  EXPECT_NEAR(out.at(0).x, 0.5f, 1e-5f);  // the spheres are gone: the ground, 0.5 below
  EXPECT_EQ(r->program_generation(), generation);
}

// A bare primitive shares the template of the same primitive under a rigid_transform (an
// identity transform places it: codegen::find_templates): adding a bare sphere to a scene
// whose spheres all stand under their own transforms, as a script's scene.sphere() does,
// is an upload, not a compile, and the GPU sees it where the CPU does.
TEST_P(GpuCpuAgreement, ABarePrimitiveAddedToPlacedOnesDoesNotCompile) {
  auto r = testing::make_renderer(GetParam());
  ASSERT_TRUE(r);
  scene::SceneGraph g;
  testing::add(g, scene::NodeKind::kPlane, {{"normal", {0, 1, 0}}, {"offset", {0.5f}}});
  for (int i = 0; i < 150; ++i) {
    const scene::NodeId s = testing::add(g, scene::NodeKind::kSphere, {{"radius", {0.3f}}});
    testing::rigid(g, {1.0f * float(i % 15) - 7.0f, 0.0f, 1.0f * float(i / 15) - 20.0f}, {0, 0, 0, 1}, s);
  }
  codegen::GeneratorOptions options = r->generator_options();
  options.evaluation = codegen::SceneEvaluation::kTemplates;
  const scene::FlatScene placed = scene::flatten_scene(g);
  ASSERT_TRUE(testing::succeeded(r->set_scene(placed, options)));
  const uint64_t generation = r->program_generation();
  const size_t templates = codegen::find_templates(placed).templates.size();
  const scene::NodeId bare = testing::add(g, scene::NodeKind::kSphere, {{"radius", {0.7f}}});
  const scene::FlatScene flat = scene::flatten_scene(g);
  EXPECT_EQ(codegen::find_templates(flat).templates.size(), templates);
  ASSERT_TRUE(testing::succeeded(r->set_scene(flat, options)));
  EXPECT_EQ(r->program_generation(), generation) << "adding a bare sphere compiled";
  // At the origin, inside the bare sphere only; and at points around it, as the CPU says.
  std::vector<glm::vec3> points = {glm::vec3(0.0f), {0.5f, 0.2f, -0.3f}, {0.9f, 0.0f, 0.0f}, {0.0f, -0.45f, 0.0f}};
  std::vector<glm::vec2> gpu;
  ASSERT_TRUE(testing::succeeded(r->probe(points, &gpu)));
  std::vector<float> cpu(points.size());
  std::vector<uint32_t> ids(points.size());
  sdf::evaluate_distances(flat.program, points.data(), points.size(), cpu.data(), ids.data());
  ASSERT_EQ(gpu.size(), points.size());
  EXPECT_NEAR(gpu[0].x, -0.7f, 1e-5f);
  EXPECT_EQ(ids[0], bare);
  for (size_t i = 0; i < points.size(); ++i) EXPECT_NEAR(gpu[i].x, cpu[i], kTolerance) << "point " << i;
}

INSTANTIATE_TEST_SUITE_P(Backends, GpuCpuAgreement, ::testing::ValuesIn(kBackends),
                         testing::backend_test_name);

}  // namespace
}  // namespace dfm::render
