// Renderer: picking from the id target (§5.6), depth per eq. 5.1 (§5.5), programs that
// fail to compile keep the previous one serving, parameter edits never recompile.
#include <algorithm>
#include <cmath>
#include <regex>
#include <set>

#include <gtest/gtest.h>

#include "scene/serialization.h"
#include "codegen/shader_generator.h"
#include "render/status_test_util.h"
#include "render/test_scenes.h"
#include "scene/flatten.h"

namespace dfm::render {
namespace {

using scene::Camera;
using scene::NodeKind;

constexpr int kW = 96, kH = 72;

struct SphereScene {
  scene::SceneGraph graph;
  scene::NodeId sphere = 0;
  glm::vec3 center{0.8f, 0.3f, -1.0f};
  float radius = 1.1f;
};

SphereScene sphere_scene() {
  SphereScene s;
  s.sphere = testing::add(s.graph, NodeKind::kSphere, {{"radius", {s.radius}}});
  testing::rigid(s.graph, s.center, {0, 0, 0, 1}, s.sphere);
  return s;
}

// The primary ray through the centre of pixel (x, y), as raymarch.frag builds it.
void pixel_ray(const Camera& c, int x, int y, glm::vec3* origin, glm::vec3* dir) {
  const scene::CameraBasis b = scene::camera_basis(c);
  const float nx = 2.0f * (float(x) + 0.5f) / float(kW) - 1.0f;
  const float ny = 2.0f * (float(kH - 1 - y) + 0.5f) / float(kH) - 1.0f;
  const float aspect = float(kW) / float(kH);
  if (c.projection == scene::Projection::kOrthographic) {
    const float h = 0.5f * c.ortho_height;
    *origin = c.eye + b.right * (nx * aspect * h) + b.up * (ny * h);
    *dir = b.forward;
  } else {
    const float t = std::tan(glm::radians(c.fov_y_degrees) * 0.5f);
    *origin = c.eye;
    *dir = glm::normalize(b.forward + b.right * (nx * aspect * t) + b.up * (ny * t));
  }
}

// Analytic ray-sphere intersection; -1 on a miss.
float hit_sphere(glm::vec3 o, glm::vec3 d, glm::vec3 c, float r) {
  const glm::vec3 oc = o - c;
  const float b = glm::dot(oc, d), disc = b * b - (glm::dot(oc, oc) - r * r);
  return disc < 0 ? -1.0f : -b - std::sqrt(disc);
}

class RendererTest : public ::testing::TestWithParam<BackendKind> {
 protected:
  void SetUp() override {
    renderer_ = testing::make_renderer(GetParam());
    ASSERT_TRUE(renderer_);
  }
  Frame render(const scene::SceneGraph& g, const Camera& c) {
    EXPECT_TRUE(testing::succeeded(renderer_->set_scene(scene::flatten_scene(g))));
    Frame f;
    EXPECT_TRUE(testing::succeeded(renderer_->render(c, g.render_settings(), kW, kH, &f)));
    return f;
  }
  std::unique_ptr<Renderer> renderer_;
};

Camera front_camera() {
  Camera c;
  c.eye = {0, 0.5f, 6};
  c.target = {0, 0.2f, 0};
  return c;
}

// Issue 17: a scene of 10,000 nodes saves to a scene file, loads back equal, and renders
// (with templates) every object where it stands: the pixel over each of a sample of them
// shows its id.
TEST_P(RendererTest, ATenThousandNodeSceneSavesLoadsAndRenders) {
  scene::SceneGraph g;
  testing::add(g, NodeKind::kPlane, {{"normal", {0, 1, 0}}, {"offset", {0}}});
  constexpr int kSide = 71;  // 5,041 objects, each a primitive under a rigid transform
  std::vector<std::pair<scene::NodeId, glm::vec3>> objects;
  for (int i = 0; i < kSide * kSide; ++i) {
    const glm::vec3 at(-7.0f + 0.2f * float(i % kSide), 0.07f, -7.0f + 0.2f * float(i / kSide));
    const scene::NodeId shape = i % 2 ? testing::add(g, NodeKind::kBox, {{"size", {0.12f, 0.12f, 0.12f}}})
                                      : testing::add(g, NodeKind::kSphere, {{"radius", {0.07f}}});
    testing::rigid(g, at, {0, 0, 0, 1}, shape);
    objects.push_back({shape, at});
  }
  ASSERT_GE(g.nodes().size(), 10000u);
  const std::string text = scene::save_scene_json(g);
  scene::Result<scene::SceneGraph> loaded = scene::parse_scene_json(text);
  ASSERT_TRUE(loaded.ok()) << loaded.status().message();
  EXPECT_TRUE(loaded.value().nodes() == g.nodes());
  ASSERT_TRUE(testing::succeeded(renderer_->set_scene(scene::flatten_scene(loaded.value()))));
  EXPECT_EQ(renderer_->evaluation(), codegen::SceneEvaluation::kTemplates);
  Camera c;
  c.eye = {0.0f, 9.0f, 7.0f};
  c.target = {0.0f, 0.0f, -1.0f};
  c.fov_y_degrees = 75.0f;
  constexpr int w = 640, h = 480;
  Frame f;
  ASSERT_TRUE(testing::succeeded(renderer_->render(c, loaded.value().render_settings(), w, h, &f)));
  int seen = 0, right = 0;
  for (size_t i = 0; i < objects.size(); i += 37) {
    const glm::ivec2 px = testing::project(c, w, h, objects[i].second + glm::vec3(0.0f, 0.05f, 0.0f));
    if (px.x < 0 || px.y < 0 || px.x >= w || px.y >= h) continue;
    ++seen;
    right += f.id_at(px.x, px.y) == objects[i].first;
  }
  std::printf("[ info ] %zu nodes, %.1f MB file: %d of %d sampled objects show at their pixel\n", g.nodes().size(),
              double(text.size()) / 1e6, right, seen);
  EXPECT_GT(seen, 100);
  EXPECT_GE(right, seen * 95 / 100);
}

TEST_P(RendererTest, ReportsTheRendererString) {
  const ContextInfo& info = renderer_->context_info();
  EXPECT_FALSE(info.gl_renderer.empty());
  EXPECT_EQ(info.software, is_software_renderer(info.gl_renderer));
}

TEST_P(RendererTest, IdTargetHoldsTheSphereInsideAndBackgroundOutside) {
  const SphereScene s = sphere_scene();
  const Camera c = front_camera();
  const Frame f = render(s.graph, c);
  ASSERT_EQ(f.width, kW);
  int inside = 0, outside = 0;
  for (int y = 0; y < kH; ++y) {
    for (int x = 0; x < kW; ++x) {
      glm::vec3 o, d;
      pixel_ray(c, x, y, &o, &d);
      // Skip the rim, where the tracer's epsilon decides.
      const float t_in = hit_sphere(o, d, s.center, s.radius * 0.97f);
      const float t_out = hit_sphere(o, d, s.center, s.radius * 1.03f);
      if (t_in > 0) {
        EXPECT_EQ(f.id_at(x, y), s.sphere) << x << "," << y;
        ++inside;
      } else if (t_out < 0) {
        EXPECT_EQ(f.id_at(x, y), 0u) << x << "," << y;
        EXPECT_EQ(f.depth_at(x, y), 1.0f);
        ++outside;
      }
    }
  }
  EXPECT_GT(inside, 300);
  EXPECT_GT(outside, 2000);
}

TEST_P(RendererTest, DepthTargetMatchesEquation51AtTheAnalyticHit) {
  const SphereScene s = sphere_scene();
  for (bool ortho : {false, true}) {
    Camera c = front_camera();
    if (ortho) {
      c.projection = scene::Projection::kOrthographic;
      c.ortho_height = 4.0f;
    }
    const Frame f = render(s.graph, c);
    const float eps = s.graph.render_settings().epsilon;
    int checked = 0;
    for (int y = 0; y < kH; y += 3) {
      for (int x = 0; x < kW; x += 3) {
        glm::vec3 o, d;
        pixel_ray(c, x, y, &o, &d);
        if (hit_sphere(o, d, s.center, s.radius * 0.9f) < 0) continue;  // away from the rim
        const float t = hit_sphere(o, d, s.center, s.radius);
        // The tracer stops within epsilon outside the surface; allow up to 3 epsilon
        // of ray length before the analytic hit, and none behind it.
        auto depth_at_t = [&](float tt) { return scene::window_depth(c, scene::camera_space_depth(c, o + d * tt)); };
        const float lo = depth_at_t(t - 3.0f * eps / std::fabs(glm::dot(d, glm::normalize(o + d * t - s.center)))), hi = depth_at_t(t + 1e-4f);
        EXPECT_GE(f.depth_at(x, y), lo - 1e-6f) << x << "," << y << (ortho ? " ortho" : "");
        EXPECT_LE(f.depth_at(x, y), hi + 1e-6f) << x << "," << y << (ortho ? " ortho" : "");
        ++checked;
      }
    }
    EXPECT_GT(checked, 30);
  }
}

TEST_P(RendererTest, ClickOnADifferenceSelectsTheDifference) {
  scene::SceneGraph g;
  const auto box = testing::add(g, NodeKind::kBox, {{"size", {3, 2, 1}}});  // seen off-centre
  const auto hole = testing::add(g, NodeKind::kSphere, {{"radius", {0.7f}}});
  const auto diff = testing::add(g, NodeKind::kDifference, {}, {box, hole});
  const Frame f = render(g, front_camera());
  // Centre of the view sees through the hole's cut face; off-centre the box's front.
  std::set<uint32_t> seen;
  for (uint32_t id : f.ids) seen.insert(id);
  EXPECT_EQ(seen, (std::set<uint32_t>{0u, diff}));  // never the box's or the hole's own id
  EXPECT_EQ(seen.count(box), 0u);
}

TEST_P(RendererTest, ParameterEditsDoNotRecompileAndChangeTheImage) {
  SphereScene s = sphere_scene();
  scene::FlatScene flat = scene::flatten_scene(s.graph);
  ASSERT_TRUE(testing::succeeded(renderer_->set_scene(flat)));
  const uint64_t generation = renderer_->program_generation();
  Frame before, after;
  ASSERT_TRUE(testing::succeeded(
      renderer_->render(front_camera(), s.graph.render_settings(), kW, kH, &before)));
  ASSERT_TRUE(s.graph.set_params(s.sphere, {{"radius", {0.4f}}, {"color", {0.1f, 0.9f, 0.1f}}}).ok());
  scene::pack_parameters(s.graph, flat);
  ASSERT_TRUE(testing::succeeded(renderer_->upload_parameters(flat)));
  ASSERT_TRUE(testing::succeeded(
      renderer_->render(front_camera(), s.graph.render_settings(), kW, kH, &after)));
  EXPECT_EQ(renderer_->program_generation(), generation);
  const auto count = [&](const Frame& f) { return std::count(f.ids.begin(), f.ids.end(), s.sphere); };
  EXPECT_LT(count(after) * 4, count(before));  // radius 1.1 -> 0.4: a fraction of the area
  // A topology edit recompiles.
  testing::add(s.graph, NodeKind::kTorus, {});
  ASSERT_TRUE(testing::succeeded(renderer_->set_scene(scene::flatten_scene(s.graph))));
  EXPECT_EQ(renderer_->program_generation(), generation + 1);
}

TEST_P(RendererTest, ABrokenShaderKeepsThePreviousProgramServing) {
  const SphereScene s = sphere_scene();
  const Frame good = render(s.graph, front_camera());
  const uint64_t generation = renderer_->program_generation();
  const auto shader = codegen::generate_shader(scene::flatten_scene(s.graph), codegen::ShaderVariant::kRaymarch,
                                               renderer_->generator_options());
  std::string broken = shader.fragment_source;
  broken.insert(broken.find("void main() {") + 13, "\n  this is not glsl;\n");
  const scene::Status refused =
      renderer_->set_programs({shader.vertex_source, broken, "", shader.param_slots});
  ASSERT_FALSE(refused.ok());
  const std::string& log = refused.message();  // the compiler's log in full
  EXPECT_NE(log.find("fragment shader"), std::string::npos) << log;
  // The driver's log carries a source position: Mesa "0:123(3): error", NVIDIA "0(123) : error".
  EXPECT_TRUE(std::regex_search(log, std::regex("[0-9]+[:(][0-9]+"))) << log;
  EXPECT_EQ(renderer_->program_generation(), generation);
  Frame again;
  ASSERT_TRUE(testing::succeeded(
      renderer_->render(front_camera(), s.graph.render_settings(), kW, kH, &again)));
  EXPECT_EQ(again.ids, good.ids);
  EXPECT_EQ(again.rgba, good.rgba);
}

TEST_P(RendererTest, RejectsBadFrameSizes) {
  const SphereScene s = sphere_scene();
  render(s.graph, front_camera());
  Frame f;
  scene::Status refused = renderer_->render(front_camera(), s.graph.render_settings(), 0, 10, &f);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.message().find("frame size"), std::string::npos);
  EXPECT_FALSE(renderer_->render(front_camera(), s.graph.render_settings(), 10, 100000, &f).ok());
}

INSTANTIATE_TEST_SUITE_P(Backends, RendererTest, ::testing::ValuesIn(testing::kBackends),
                         testing::backend_test_name);

}  // namespace
}  // namespace dfm::render
