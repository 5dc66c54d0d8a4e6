// The distance-grid atlas (render/grid_textures.h) in a real renderer: uploaded once per
// set of grids (never for parameter edits or unrelated topology edits), its memory
// reported, an atlas beyond GL_MAX_3D_TEXTURE_SIZE refused like a compile error with the
// previous program still serving, and a rendered grid scene whose depth agrees with the
// CPU's sphere tracing. The rendered image is written to build/test_output/ to be looked at.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "render/status_test_util.h"
#include "render/image_io.h"
#include "codegen/shader_generator.h"
#include "render/test_scenes.h"
#include "scene/camera.h"
#include "scene/catalogue.h"
#include "scene/flatten.h"
#include "sdf/evaluator.h"

namespace dfm::render {
namespace {

using glm::vec3;
using scene::NodeKind;

class GridAtlas : public ::testing::TestWithParam<BackendKind> {};

vec3 g_light(const scene::SceneGraph& g, scene::NodeId light) {
  const std::vector<float> p = g.param(light, "position");
  return vec3(p.at(0), p.at(1), p.at(2));
}

float probe_one(Renderer& r, vec3 p) {
  std::vector<glm::vec2> out;
  EXPECT_TRUE(testing::succeeded(r.probe({p}, &out)));
  return out.empty() ? NAN : out[0].x;
}

TEST_P(GridAtlas, UploadsOnlyWhenTheSetOfGridsChanges) {
  auto r = testing::make_renderer(GetParam());
  ASSERT_TRUE(r);
  testing::GridScene s = testing::make_grid_scene();
  scene::SceneGraph& g = s.graph;
  scene::FlatScene flat = scene::flatten_scene(g);
  EXPECT_EQ(r->grid_memory_bytes(), 0u);
  ASSERT_TRUE(testing::succeeded(r->set_scene(flat)));
  EXPECT_EQ(r->grid_uploads(), 1u);
  EXPECT_EQ(r->grid_memory_bytes(), flat.program.grid_atlas.texel_count() * sizeof(float));
  // Both grids, padded: at least their samples, at most a few times that.
  const size_t samples = s.sphere_grid->values.size() + s.box_grid->values.size();
  EXPECT_GE(r->grid_memory_bytes(), samples * sizeof(float));
  EXPECT_LE(r->grid_memory_bytes(), 4 * samples * sizeof(float));
  // A parameter edit (a grid node's colour, its transform): numbers only.
  ASSERT_TRUE(g.set_params(s.box_node, {{"color", {0.1f, 0.9f, 0.1f}}}).ok());
  scene::pack_parameters(g, flat);
  ASSERT_TRUE(testing::succeeded(r->upload_parameters(flat)));
  EXPECT_EQ(r->grid_uploads(), 1u);
  // A topology edit that leaves the grids alone (a new sphere, a third node showing the
  // sphere grid): a new program, the same atlas.
  const uint64_t generation = r->program_generation();
  testing::add(g, NodeKind::kSphere, {{"radius", {0.2f}}});
  testing::add(g, NodeKind::kDistanceGrid, {{"grid", g.param(s.sphere_node, "grid")}});
  flat = scene::flatten_scene(g);
  ASSERT_TRUE(testing::succeeded(r->set_scene(flat)));
  EXPECT_GT(r->program_generation(), generation);
  EXPECT_EQ(r->grid_uploads(), 1u);
  // The box node showing the sphere grid instead: one grid left, a new (smaller) atlas.
  const vec3 box_centre(0.7f, 1.0f, 0.1f);  // above the box's centre: outside the box, inside the sphere
  const float box_value = probe_one(*r, box_centre);
  EXPECT_NEAR(box_value, sdf::evaluate_distance(flat.program, box_centre).distance, 1e-3f);
  const size_t both = r->grid_memory_bytes();
  ASSERT_TRUE(g.set_params(s.box_node, {{"grid", g.param(s.sphere_node, "grid")}}).ok());
  flat = scene::flatten_scene(g);
  ASSERT_EQ(flat.program.grids.size(), 1u);
  ASSERT_TRUE(testing::succeeded(r->set_scene(flat)));
  EXPECT_EQ(r->grid_uploads(), 2u);
  EXPECT_LT(r->grid_memory_bytes(), both);
  // And the field follows: the box node's place now holds the sampled sphere (r = 0.9,
  // scaled by 1.25), as the CPU evaluates it, and the value there changed.
  const float sphere_value = probe_one(*r, box_centre);
  EXPECT_NEAR(sphere_value, sdf::evaluate_distance(flat.program, box_centre).distance, 1e-3f);
  EXPECT_GT(std::fabs(sphere_value - box_value), 0.3f);
  // A scene without grids frees the atlas.
  ASSERT_TRUE(testing::succeeded(r->set_scene(scene::flatten_scene(testing::make_csg_scene()))));
  EXPECT_EQ(r->grid_memory_bytes(), 0u);
  EXPECT_EQ(r->grid_uploads(), 2u);
}

TEST_P(GridAtlas, BeyondTheGlLimitFailsLikeACompileErrorAndKeepsThePreviousScene) {
  auto r = testing::make_renderer(GetParam());
  ASSERT_TRUE(r);
  const testing::GridScene s = testing::make_grid_scene();
  const scene::FlatScene flat = scene::flatten_scene(s.graph);
  ASSERT_TRUE(testing::succeeded(r->set_scene(flat)));
  const vec3 p(-1.3f, 0.2f, -0.3f);  // inside the sampled sphere, away from the hole
  const float before = probe_one(*r, p);
  EXPECT_NEAR(before, std::sqrt(0.55f * 0.55f + 0.3f * 0.3f) - 0.9f, 2e-3f);  // trilinear error
  const uint64_t generation = r->program_generation();
  const size_t bytes = r->grid_memory_bytes();
  // A layout wider than any GL allows (GL_MAX_3D_TEXTURE_SIZE is 2048 on llvmpipe, 16384
  // on current GPUs); no scene the graph accepts is that wide, so it is forged here.
  scene::FlatScene wide = flat;
  wide.program.grid_atlas.size.x = 1 << 20;
  const scene::Status refused = r->set_scene(wide);
  ASSERT_FALSE(refused.ok());
  const std::string& log = refused.message();
  EXPECT_NE(log.find("GL_MAX_3D_TEXTURE_SIZE"), std::string::npos) << log;
  EXPECT_NE(log.find("2 distance grids"), std::string::npos) << log;
  EXPECT_EQ(r->program_generation(), generation);
  EXPECT_EQ(r->grid_memory_bytes(), bytes);
  EXPECT_EQ(probe_one(*r, p), before);  // the previous program and atlas still serve
  Frame frame;
  EXPECT_TRUE(testing::succeeded(r->render(scene::Camera{}, s.graph.render_settings(), 32, 24, &frame)));
}

// The scene's ground plane, one of its root's operands, and the rest of the scene without
// it (shaders/raymarch.frag, "Planes along the ray").
struct Ground {
  scene::FlatScene rest;
  vec3 normal{0, 1, 0};
  float offset = 0.0f;
};

// `graph` without its one plane, and that plane.
Ground split_ground(const scene::SceneGraph& graph) {
  scene::SceneGraph rest = graph;
  Ground ground;
  for (const auto& [id, node] : graph.nodes()) {
    if (node.kind != NodeKind::kPlane) continue;
    const scene::KindSpec& spec = scene::kind_spec(NodeKind::kPlane);
    const float* normal = &node.values[scene::value_offset(spec, scene::find_param(spec, "normal"))];
    ground.normal = glm::normalize(vec3(normal[0], normal[1], normal[2]));
    ground.offset = node.values[scene::value_offset(spec, scene::find_param(spec, "offset"))];
    EXPECT_TRUE(rest.delete_node(id, true).ok());
  }
  ground.rest = scene::flatten_scene(rest);
  return ground;
}

// The CPU's sphere tracing of one frame, as shaders/raymarch.frag traces it (same start on
// the near plane, same Lipschitz-divided steps, each the smaller of the rest's bound and
// the distance along the ray to the ground, same hit test), all rays in lockstep so the
// evaluator runs in batches. t < 0: a miss.
std::vector<float> cpu_trace(const scene::FlatScene& flat, const Ground& ground, const scene::Camera& cam,
                             const scene::RenderSettings& s, int w, int h) {
  const vec3 forward = scene::camera_basis(cam).forward;
  const float inv_l = flat.program.params[scene::kMarchSlot].y;
  std::vector<scene::Ray> rays;
  std::vector<float> t(size_t(w) * size_t(h));
  std::vector<size_t> active;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      rays.push_back(scene::pixel_ray(cam, float(x), float(y), w, h));
      t[rays.size() - 1] = cam.near_plane / glm::dot(rays.back().direction, forward);
      active.push_back(rays.size() - 1);
    }
  std::vector<float> result(t.size(), -1.0f);
  std::vector<vec3> points;
  std::vector<float> d, rest;
  for (int step = 0; step < s.max_steps && !active.empty(); ++step) {
    points.resize(active.size());
    for (size_t i = 0; i < active.size(); ++i) points[i] = rays[active[i]].origin + rays[active[i]].direction * t[active[i]];
    d.resize(points.size());
    rest.resize(points.size());
    sdf::evaluate_distances(flat.program, points.data(), points.size(), d.data(), nullptr);
    sdf::evaluate_distances(ground.rest.program, points.data(), points.size(), rest.data(), nullptr);
    std::vector<size_t> next;
    for (size_t i = 0; i < active.size(); ++i) {
      const size_t k = active[i];
      if (d[i] < s.epsilon) {
        result[k] = t[k];
        continue;
      }
      const float f = glm::dot(points[i], ground.normal) - ground.offset;
      const float c = glm::dot(rays[k].direction, ground.normal);
      const float to_ground = c < 0.0f ? f / -c : 1e30f;
      t[k] += std::min(rest[i] * inv_l, to_ground) * s.step_factor;
      if (t[k] <= s.max_distance) next.push_back(k);
    }
    active.swap(next);
  }
  return result;
}

TEST_P(GridAtlas, RenderedDepthAgreesWithTheCpuAndTheImageIsWritten) {
  auto r = testing::make_renderer(GetParam());
  ASSERT_TRUE(r);
  const testing::GridScene s = testing::make_grid_scene();
  const scene::FlatScene flat = scene::flatten_scene(s.graph);
  ASSERT_TRUE(testing::succeeded(r->set_scene(flat)));
  scene::Camera cam;
  cam.eye = {0.6f, 2.4f, 4.6f};
  cam.target = {0.0f, 0.3f, 0.0f};
  cam.fov_y_degrees = 40.0f;
  const scene::RenderSettings settings = s.graph.render_settings();
  constexpr int kW = 320, kH = 240;
  Frame frame;
  ASSERT_TRUE(testing::succeeded(r->render(cam, settings, kW, kH, &frame)));
  Image img{kW, kH, 3, {}};
  for (size_t i = 0; i < frame.rgba.size(); i += 4)
    img.pixels.insert(img.pixels.end(), {frame.rgba[i], frame.rgba[i + 1], frame.rgba[i + 2]});
  const std::string path = std::string(DFM_TEST_OUTPUT_DIR) + "/grid_scene_" + backend_kind_name(GetParam()) + ".png";
  ASSERT_TRUE(testing::succeeded(write_png(path, img)));
  std::printf("[ info ] wrote %s\n", path.c_str());

  const std::vector<float> cpu = cpu_trace(flat, split_ground(s.graph), cam, settings, kW, kH);
  const vec3 forward = scene::camera_basis(cam).forward;
  size_t both = 0, agree = 0, mask_differs = 0;
  std::vector<vec3> hits;
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      const size_t i = size_t(y) * kW + size_t(x);
      const bool gpu_hit = frame.depth[i] < 1.0f, cpu_hit = cpu[i] >= 0.0f;
      if (gpu_hit != cpu_hit) {
        ++mask_differs;
        continue;
      }
      if (!gpu_hit) continue;
      const scene::Ray ray = scene::pixel_ray(cam, float(x), float(y), kW, kH);
      const float t_gpu = scene::depth_from_window(cam, frame.depth[i]) / glm::dot(ray.direction, forward);
      ++both;
      // Within a few epsilon along the ray; grazing rays may stop a step apart.
      if (std::fabs(t_gpu - cpu[i]) <= 5.0f * settings.epsilon) ++agree;
      hits.push_back(ray.origin + ray.direction * t_gpu);
    }
  EXPECT_GT(both, size_t(kW * kH) / 2);  // the scene fills the frame: ground and objects
  EXPECT_LE(mask_differs, size_t(kW * kH) / 500) << "pixels hit on one side only (silhouettes)";
  EXPECT_GE(double(agree), 0.995 * double(both)) << agree << " of " << both << " depths agree";
  // Every object of the scene shows: the leaves hit on the GPU's surface points, by the
  // CPU's account, include both grids and the analytic sphere's cut (and the ground).
  std::vector<float> d(hits.size());
  std::vector<int32_t> leaves(hits.size());
  sdf::evaluate_distances(flat.program, hits.data(), hits.size(), d.data(), nullptr, 0, leaves.data());
  std::vector<size_t> per_leaf(flat.leaves.size(), 0);
  for (int32_t l : leaves)
    if (l >= 0) ++per_leaf[size_t(l)];
  ASSERT_EQ(flat.leaves.size(), 4u);  // plane, two grids, the sphere
  for (size_t l = 0; l < per_leaf.size(); ++l)
    EXPECT_GT(per_leaf[l], 200u) << "leaf " << l << " (node " << flat.leaves[l].node << ") barely shows";
  float worst = 0;
  for (float v : d) worst = std::max(worst, std::fabs(v));
  EXPECT_LT(worst, 2.0f * settings.epsilon + 3.0f / 256.0f * testing::kGridSceneSpacing);
}

TEST_P(GridAtlas, SoftShadowsDarkenNoClearlyLitSurface) {
  // Where the CPU sees a grid surface facing the light with a wide clearance toward it, the
  // soft shadow must leave the pixel as it is without shadows. (With a Lipschitz factor of
  // 1 the field outside a grid's box grew faster than the shadow steps, which the
  // closest-approach estimate of raymarch.frag read as grazing an occluder: false shadows
  // over much of the sampled box's lit faces.)
  auto r = testing::make_renderer(GetParam());
  ASSERT_TRUE(r);
  testing::GridScene s = testing::make_grid_scene();
  scene::FlatScene flat = scene::flatten_scene(s.graph);
  ASSERT_TRUE(testing::succeeded(r->set_scene(flat)));
  scene::Camera cam;
  cam.eye = {0.6f, 2.4f, 4.6f};
  cam.target = {0.3f, 0.3f, 0.0f};
  cam.fov_y_degrees = 30.0f;
  const scene::RenderSettings settings = s.graph.render_settings();
  constexpr int kW = 200, kH = 150;
  Frame shadowed, plain;
  ASSERT_TRUE(testing::succeeded(r->render(cam, settings, kW, kH, &shadowed)));
  scene::NodeId light = 0;
  for (const auto& [id, n] : s.graph.nodes())
    if (n.kind == NodeKind::kPointLight) light = id;
  ASSERT_TRUE(s.graph.set_params(light, {{"shadow", {0}}}).ok());
  scene::pack_parameters(s.graph, flat);
  ASSERT_TRUE(testing::succeeded(r->upload_parameters(flat)));
  ASSERT_TRUE(testing::succeeded(r->render(cam, settings, kW, kH, &plain)));
  const vec3 light_pos(g_light(s.graph, light));
  const vec3 forward = scene::camera_basis(cam).forward;
  auto field = [&](vec3 p) { return sdf::evaluate_distance(flat.program, p).distance; };
  size_t lit = 0, darkened = 0;
  for (int y = 0; y < kH; y += 2)
    for (int x = 0; x < kW; x += 2) {
      const size_t i = size_t(y) * kW + size_t(x);
      if (shadowed.depth[i] >= 1.0f) continue;
      const scene::Ray ray = scene::pixel_ray(cam, float(x), float(y), kW, kH);
      const vec3 p = ray.origin + ray.direction * (scene::depth_from_window(cam, shadowed.depth[i]) /
                                                   glm::dot(ray.direction, forward));
      int32_t leaf = -1;
      float d0 = 0;
      sdf::evaluate_distances(flat.program, &p, 1, &d0, nullptr, 1, &leaf);
      if (leaf < 0 || (flat.leaves[size_t(leaf)].node != s.box_node && flat.leaves[size_t(leaf)].node != s.sphere_node))
        continue;
      const float e = 1e-3f;
      const vec3 n = glm::normalize(vec3(field(p + vec3(e, 0, 0)) - field(p - vec3(e, 0, 0)),
                                         field(p + vec3(0, e, 0)) - field(p - vec3(0, e, 0)),
                                         field(p + vec3(0, 0, e)) - field(p - vec3(0, 0, e))));
      const vec3 l = glm::normalize(light_pos - p);
      if (glm::dot(n, l) < 0.3f) continue;
      // Clearance: the smallest field / distance along the way to the light, marched with
      // safe steps (the field divided by its factor).
      float clearance = 1e9f;
      for (float t = 0.05f; t < glm::length(light_pos - p);) {
        const float d = field(p + l * t);
        clearance = std::min(clearance, d / t);
        if (d < 1e-3f) break;
        t += d / scene::scene_lipschitz(flat);
      }
      if (clearance < 0.2f) continue;  // 16 * 0.2 > 1: fully lit by §4.6.2's estimate
      ++lit;
      int worst = 0;
      for (size_t c = 0; c < 3; ++c) worst = std::max(worst, std::abs(int(shadowed.rgba[i * 4 + c]) - int(plain.rgba[i * 4 + c])));
      if (worst > 6) ++darkened;
    }
  EXPECT_GT(lit, 800u);
  EXPECT_LE(darkened, lit / 100) << darkened << " of " << lit << " clearly lit pixels are shadowed";
}

// A grid's shading shows no cells (issue 15): the finite differences of trilinear
// interpolation over a spacing much smaller than the grid's show every cell as a flat facet,
// with a crease at each cell boundary, the striations seen on imported meshes. The normal
// spans two grid spacings on grid leaves (raymarch.frag estimate_normal), in both kinds of
// program. Checked against the analytic sphere the grid samples, at the same place: the
// grid's shading must be as smooth as the sphere's, and close to it; also under a uniform
// scale of 10, whose grid cells are ten times as large in the world (the normal spans
// a tenth of a cell there unless the scale is counted: 101 creases).
TEST_P(GridAtlas, AGridsShadingShowsNoCellFacets) {
  auto r = testing::make_renderer(GetParam());
  ASSERT_TRUE(r);
  const testing::GridScene sampled = testing::make_grid_scene();
  constexpr int kW = 320, kH = 240;
  // Pixels with all neighbours within 2 on the object, and the count among them whose
  // green channel's Laplacian is above 12.
  struct Smoothness {
    int interior = 0, creases = 0;
    Frame frame;
  };
  auto render_one = [&](bool grid, codegen::SceneEvaluation evaluation, float scale) {
    scene::SceneGraph g;
    scene::Camera cam;
    cam.eye = glm::vec3(0.4f, 0.9f, 2.6f) * scale;
    cam.target = {0.0f, 0.0f, 0.0f};
    cam.fov_y_degrees = 45.0f;
    scene::NodeId leaf;
    if (grid) {
      const scene::AssetId a = scene::test_util::must_add_grid(g, sampled.sphere_grid, "Sampled sphere");
      leaf = testing::add(g, NodeKind::kDistanceGrid, {{"grid", {float(a)}}, {"color", {0.8f, 0.8f, 0.8f}}});
    } else {
      leaf = testing::add(g, NodeKind::kSphere, {{"radius", {0.9f}}, {"color", {0.8f, 0.8f, 0.8f}}});
    }
    if (scale != 1.0f) testing::add(g, NodeKind::kUniformScale, {{"factor", {scale}}}, {leaf});
    testing::add(g, NodeKind::kPointLight, {{"position", {2 * scale, 4 * scale, 3 * scale}}, {"shadow", {0}}});
    codegen::GeneratorOptions options = r->generator_options();
    options.evaluation = evaluation;
    EXPECT_TRUE(testing::succeeded(r->set_scene(scene::flatten_scene(g), options)));
    EXPECT_EQ(r->evaluation(), evaluation);
    Smoothness s;
    EXPECT_TRUE(testing::succeeded(r->render(cam, g.render_settings(), kW, kH, &s.frame)));
    const auto green = [&](int x, int y) { return int(s.frame.rgba[(size_t(y) * kW + size_t(x)) * 4 + 1]); };
    for (int y = 2; y < kH - 2; ++y)
      for (int x = 2; x < kW - 2; ++x) {
        bool inside = true;
        for (int dy = -2; dy <= 2 && inside; ++dy)
          for (int dx = -2; dx <= 2 && inside; ++dx) inside = s.frame.id_at(x + dx, y + dy) == leaf;
        if (!inside) continue;
        ++s.interior;
        const int laplacian = std::abs(4 * green(x, y) - green(x - 1, y) - green(x + 1, y) -
                                       green(x, y - 1) - green(x, y + 1));
        s.creases += laplacian > 12;
      }
    return s;
  };
  for (const float scale : {1.0f, 10.0f})
  for (const auto evaluation : {codegen::SceneEvaluation::kStraightLine, codegen::SceneEvaluation::kTemplates}) {
    const Smoothness analytic = render_one(false, evaluation, scale);
    const Smoothness grid = render_one(true, evaluation, scale);
    const std::string name = std::string(evaluation == codegen::SceneEvaluation::kTemplates ? "templates" : "straight") +
                             (scale != 1.0f ? "_scaled" : "");
    Image img{kW, kH, 3, {}};
    for (size_t i = 0; i < grid.frame.rgba.size(); i += 4)
      img.pixels.insert(img.pixels.end(), {grid.frame.rgba[i], grid.frame.rgba[i + 1], grid.frame.rgba[i + 2]});
    const std::string path = std::string(DFM_TEST_OUTPUT_DIR) + "/grid_shading_" + name + "_" +
                             backend_kind_name(GetParam()) + ".png";
    ASSERT_TRUE(testing::succeeded(write_png(path, img)));
    // Where both show the sphere, the grid's colour stays near the analytic sphere's.
    size_t both = 0, far = 0;
    for (size_t i = 0; i < grid.frame.ids.size(); ++i) {
      if (!grid.frame.ids[i] || !analytic.frame.ids[i]) continue;
      ++both;
      far += std::abs(int(grid.frame.rgba[4 * i + 1]) - int(analytic.frame.rgba[4 * i + 1])) > 10;
    }
    std::printf("[ info ] %s: %d interior pixels, creases: grid %d, analytic %d; %zu of %zu differ by > 10\n",
                name.c_str(), grid.interior, grid.creases, analytic.creases, far, both);
    EXPECT_GT(grid.interior, kW * kH / 4);
    EXPECT_LE(grid.creases, analytic.creases + grid.interior / 1000) << name;
    EXPECT_LE(far, both / 100) << name;
  }
}

INSTANTIATE_TEST_SUITE_P(Backends, GridAtlas, ::testing::ValuesIn(testing::kBackends), testing::backend_test_name);

}  // namespace
}  // namespace dfm::render
