// The example scenes in examples/ load, evaluate as their geometry says, and render:
// the Menger sponge of Fig. 3.24a (a cube minus four levels of infinitely repeated bars),
// the infinite grid of spheres of Fig. 3.24b, and the effects of §3.7 (Figs. 3.22, 3.23).
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include <gtest/gtest.h>

#include "render/status_test_util.h"
#include "render/renderer.h"
#include "scene/flatten.h"
#include "scene/serialization.h"
#include "sdf/evaluator.h"

namespace dfm::render {
namespace {

scene::SceneGraph load(const std::string& name) {
  std::ifstream f(std::string(DFM_EXAMPLES_DIR) + "/" + name);
  std::stringstream text;
  text << f.rdbuf();
  scene::SceneGraph g;
  const scene::Status s = scene::load_scene_json(text.str(), &g);
  EXPECT_TRUE(s.ok()) << name << ": " << (s.ok() ? "" : s.message());
  return g;
}

float distance(const scene::SceneGraph& g, glm::vec3 p) {
  return sdf::evaluate_distance(scene::flatten_scene(g).program, p).distance;
}

TEST(ExampleScenes, MengerSpongeHasItsHolesAtEveryLevel) {
  const scene::SceneGraph g = load("menger_sponge.json");
  // The sponge is a cube of side 3 centred at (0, 1.5, 0), turned 30 degrees about y. In
  // its own frame, with u = (x + 1.5) / 3 in [0, 1] per axis, a point is removed when at
  // some level k two of its three base-3 digits k are 1; four levels are modelled.
  auto world = [](glm::vec3 local) {
    const float c = 0.8660254f, s = 0.5f;  // the placement's rotation: 30 degrees about y
    return glm::vec3(c * local.x + s * local.z, local.y + 1.5f, -s * local.x + c * local.z);
  };
  auto x_of = [](double u) { return float(3.0 * u - 1.5); };
  const float solid = x_of(0.25);  // 0.020202... in base 3: never a digit 1
  EXPECT_LT(distance(g, world({solid, solid, solid})), 0.0f);
  EXPECT_GT(distance(g, world({0.0f, 0.0f, solid})), 0.0f);  // level 0: digits 0.1, 0.1
  for (int level = 1; level <= 3; ++level) {
    // u = 0.00..01 (digit `level` is 1), centred in that cell: a tunnel at this level only.
    const double u = 1.5 / std::pow(3.0, level + 1);
    EXPECT_GT(distance(g, world({x_of(u), x_of(u), solid})), 0.0f) << "level " << level;
  }
  // Level 4 is not modelled: its tunnel is still solid.
  const double u4 = 1.5 / std::pow(3.0, 5);
  EXPECT_LT(distance(g, world({x_of(u4), x_of(u4), solid})), 0.0f);
}

TEST(ExampleScenes, SphereGridRepeatsForever) {
  const scene::SceneGraph g = load("sphere_grid.json");
  for (glm::vec3 c : {glm::vec3(0), glm::vec3(2.5f, 0, 0), glm::vec3(-250, 500, 1000)}) {
    EXPECT_NEAR(distance(g, c), -0.6f, 1e-3f);                     // every lattice point a centre
    EXPECT_NEAR(distance(g, c + glm::vec3(1.25f, 0, 0)), 0.65f, 1e-3f);  // half-way between
  }
}

TEST(ExampleScenes, EffectsSceneShowsEveryEffect) {
  const scene::SceneGraph g = load("effects.json");
  std::set<scene::NodeKind> kinds;
  for (const auto& [id, n] : g.nodes()) kinds.insert(n.kind);
  for (scene::NodeKind k : {scene::NodeKind::kTwist, scene::NodeKind::kBend, scene::NodeKind::kDisplace,
                            scene::NodeKind::kBlend, scene::NodeKind::kMorph, scene::NodeKind::kHyperize})
    EXPECT_TRUE(kinds.count(k)) << scene::kind_spec(k).name;
  // The twisted bar (0.9 x 2.4 x 0.9, rate 1.2, at (-3, 1.2, 0)): at its centre height
  // it is unturned, 0.45 from the axis along x; a quarter turn higher (y = pi / 2.4) its
  // faces face the diagonals, so the corner direction along x reaches 0.45 sqrt 2.
  EXPECT_NEAR(distance(g, {-3.0f + 0.45f, 1.2f, 0}), 0.0f, 1e-5f);
  EXPECT_NEAR(distance(g, {-3.0f + 0.45f * std::sqrt(2.0f), 1.2f + 3.14159265f / 4.8f, 0}), 0.0f, 1e-5f);
  // The hyperized torus (n = 6, ring 0.6) reaches its squared corner on the diagonal.
  const float corner = 0.6f * std::pow(2.0f, -1.0f / 6.0f);
  EXPECT_NEAR(distance(g, {0.9f + corner, 0.15f, 2.4f + corner}), -0.15f, 1e-4f);
  // The whole field is bounded by factors: the fBm displacement is the steepest.
  EXPECT_GT(scene::scene_lipschitz(scene::flatten_scene(g)), 3.0f);
}

TEST(ExampleScenes, AllRender) {
  scene::Result<std::unique_ptr<Renderer>> created = Renderer::create(BackendKind::kAuto);
  ASSERT_TRUE(testing::succeeded(created));
  const std::unique_ptr<Renderer>& r = created.value();
  for (const char* name : {"menger_sponge.json", "sphere_grid.json", "effects.json"}) {
    const scene::SceneGraph g = load(name);
    ASSERT_TRUE(testing::succeeded(r->set_scene(scene::flatten_scene(g))));
    scene::Camera c;
    c.eye = {4.5f, 4.2f, 6.0f};
    c.target = {0, 1.3f, 0};
    c.fov_y_degrees = 40;
    Frame f;
    ASSERT_TRUE(testing::succeeded(r->render(c, g.render_settings(), 80, 60, &f)));
    size_t hit = 0;
    for (uint32_t id : f.ids) hit += id != 0;
    EXPECT_GT(hit, f.ids.size() / 5) << name;
  }
}

}  // namespace
}  // namespace dfm::render
