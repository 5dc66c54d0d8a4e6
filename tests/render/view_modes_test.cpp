// Per-viewer view modes (§5.3.2) and supersampling (§5.5): the work image of Fig. 4.14
// read back to step counts through its documented map (render/work_image.h), the
// shadows-and-AO view of Fig. 5.6e, and 2x2 supersampling that averages colour while ids
// stay exact. Each mode is also written as a PNG under the test output directory.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>
#include <vector>

#include <gtest/gtest.h>

#include "codegen/shader_generator.h"
#include "render/status_test_util.h"
#include "render/image_io.h"
#include "render/test_scenes.h"
#include "render/work_image.h"
#include "scene/demo_scene.h"
#include "scene/flatten.h"

namespace dfm::render {
namespace {

using scene::Camera;
using scene::NodeKind;

constexpr int kW = 160, kH = 120;

struct Scene {
  scene::SceneGraph graph;
  scene::NodeId sphere = 0, plane = 0, light = 0;
  glm::vec3 center{0.0f, 1.0f, 0.0f};
  float radius = 1.0f;
};

// A unit sphere resting on the ground plane y = 0 (so the crease around the contact is a
// concave corner), lit from above.
Scene sphere_on_plane() {
  Scene s;
  s.plane = testing::add(s.graph, NodeKind::kPlane, {{"normal", {0, 1, 0}}, {"offset", {0}}});
  s.sphere = testing::add(s.graph, NodeKind::kSphere,
                          {{"radius", {s.radius}}, {"color", {0.9f, 0.2f, 0.1f}}});
  testing::rigid(s.graph, s.center, {0, 0, 0, 1}, s.sphere);
  s.light = testing::add(s.graph, NodeKind::kPointLight, {{"position", {3, 6, 4}}});
  return s;
}

// A sphere alone against the background.
Scene lone_sphere() {
  Scene s;
  s.center = {0.3f, 0.2f, -0.5f};
  s.radius = 1.2f;
  s.sphere = testing::add(s.graph, NodeKind::kSphere, {{"radius", {s.radius}}});
  testing::rigid(s.graph, s.center, {0, 0, 0, 1}, s.sphere);
  return s;
}

Camera front_camera() {
  Camera c;
  c.eye = {0, 1.5f, 5};
  c.target = {0, 0.7f, 0};
  return c;
}

// The primary ray through the centre of pixel (x, y) of a w x h image (raymarch.frag).
void pixel_ray(const Camera& c, int w, int h, int x, int y, glm::vec3* o, glm::vec3* d) {
  const scene::CameraBasis b = scene::camera_basis(c);
  const float nx = 2.0f * (float(x) + 0.5f) / float(w) - 1.0f;
  const float ny = 2.0f * (float(h - 1 - y) + 0.5f) / float(h) - 1.0f;
  const float t = std::tan(glm::radians(c.fov_y_degrees) * 0.5f);
  *o = c.eye;
  *d = glm::normalize(b.forward + b.right * (nx * float(w) / float(h) * t) + b.up * (ny * t));
}

using testing::project;

const uint8_t* pixel(const Frame& f, int x, int y) {
  return &f.rgba[(size_t(y) * size_t(f.width) + size_t(x)) * 4];
}

void write(const Frame& f, const std::string& name, BackendKind backend) {
  Image img{f.width, f.height, 3, {}};
  for (size_t i = 0; i < f.rgba.size(); i += 4)
    img.pixels.insert(img.pixels.end(), {f.rgba[i], f.rgba[i + 1], f.rgba[i + 2]});
  const std::string path = std::string(DFM_TEST_OUTPUT_DIR) + "/view_mode_" + name + "_" +
                           backend_kind_name(backend) + ".png";
  EXPECT_TRUE(testing::succeeded(write_png(path, img)));
  std::printf("[ info ] wrote %s\n", path.c_str());
}

class ViewModesTest : public ::testing::TestWithParam<BackendKind> {
 protected:
  void SetUp() override {
    renderer_ = testing::make_renderer(GetParam());
    ASSERT_TRUE(renderer_);
  }
  void load(const scene::SceneGraph& g) {
    ASSERT_TRUE(testing::succeeded(renderer_->set_scene(scene::flatten_scene(g))));
  }
  Frame render(const scene::SceneGraph& g, const Camera& c, ViewOptions view, int w = kW,
               int h = kH) {
    Frame f;
    EXPECT_TRUE(testing::succeeded(renderer_->render(c, g.render_settings(), w, h, &f, nullptr, view)));
    return f;
  }
  std::unique_ptr<Renderer> renderer_;
};

TEST_P(ViewModesTest, WorkImageShowsMoreStepsAtTheSilhouetteThanHeadOn) {
  const Scene s = lone_sphere();
  load(s.graph);
  const Camera c = front_camera();
  const int max_steps = s.graph.render_settings().max_steps;
  const Frame shaded = render(s.graph, c, {});
  const Frame work = render(s.graph, c, {ViewMode::kWorkImage, 1});
  write(work, "work_image", GetParam());
  EXPECT_EQ(work.ids, shaded.ids);  // picking is the same in every mode
  EXPECT_EQ(work.depth, shaded.depth);
  double head_on = 0, grazing = 0;
  int head_on_n = 0, grazing_n = 0, off_map = 0;
  for (int y = 0; y < kH; ++y) {
    for (int x = 0; x < kW; ++x) {
      const uint8_t* p = pixel(work, x, y);
      const WorkImageSample w = work_image_fraction(p[0], p[1], p[2]);
      if (w.error > 1.5f) ++off_map;
      const double steps = double(w.fraction) * max_steps;
      glm::vec3 o, d;
      pixel_ray(c, kW, kH, x, y, &o, &d);
      // Closest approach of the ray to the centre, relative to the radius.
      const glm::vec3 oc = s.center - o;
      const float miss = glm::length(oc - d * glm::dot(oc, d)) / s.radius;
      if (miss < 0.3f) {  // the face seen head-on: normal within ~17 degrees of the ray
        head_on += steps;
        ++head_on_n;
      } else if (miss > 0.97f && miss < 1.03f) {  // rays that graze the silhouette
        grazing += steps;
        ++grazing_n;
      }
    }
  }
  EXPECT_EQ(off_map, 0) << "pixels whose colour is not on the work image's map";
  ASSERT_GT(head_on_n, 50);
  ASSERT_GT(grazing_n, 50);
  head_on /= head_on_n;
  grazing /= grazing_n;
  std::printf("[ info ] mean steps: head-on %.1f, grazing %.1f (max %d)\n", head_on, grazing,
              max_steps);
  EXPECT_GE(head_on, 1.0);  // every ray takes a step: black would mean a broken map
  EXPECT_GT(grazing, 3.0 * head_on);
  EXPECT_GT(grazing, head_on + 10.0);
}

TEST_P(ViewModesTest, SwitchingModesNeverRecompilesAndShadedStaysTheSame) {
  const Scene s = sphere_on_plane();
  load(s.graph);
  const uint64_t generation = renderer_->program_generation();
  const Camera c = front_camera();
  const Frame first = render(s.graph, c, {});
  const Frame work = render(s.graph, c, {ViewMode::kWorkImage, 1});
  const Frame ao = render(s.graph, c, {ViewMode::kShadowsAndAo, 1});
  const Frame again = render(s.graph, c, {ViewMode::kShaded, 1});
  EXPECT_EQ(renderer_->program_generation(), generation);
  EXPECT_NE(work.rgba, first.rgba);
  EXPECT_NE(ao.rgba, first.rgba);
  EXPECT_EQ(again.rgba, first.rgba);
  write(first, "shaded", GetParam());
  write(work, "work_image_scene", GetParam());
}

TEST_P(ViewModesTest, ShadowsAndAoViewIsGreyAndDarkInTheConcaveCorner) {
  Scene s = sphere_on_plane();
  load(s.graph);
  const Camera c = front_camera();
  const Frame with_shadows = render(s.graph, c, {ViewMode::kShadowsAndAo, 1});
  write(with_shadows, "shadows_ao", GetParam());
  for (size_t i = 0; i < with_shadows.rgba.size(); i += 4) {
    ASSERT_EQ(with_shadows.rgba[i], with_shadows.rgba[i + 1]) << "pixel " << i / 4;
    ASSERT_EQ(with_shadows.rgba[i], with_shadows.rgba[i + 2]) << "pixel " << i / 4;
  }
  // The sphere's shadow (light at (3, 6, 4)) falls on the plane behind-left of it.
  // Without shadows only AO darkens: the crease where the sphere meets the plane against
  // open ground and the sphere's open top.
  ASSERT_TRUE(s.graph.set_params(s.light, {{"shadow", {0}}}).ok());
  load(s.graph);
  const Frame ao = render(s.graph, c, {ViewMode::kShadowsAndAo, 1});
  write(ao, "ao_only", GetParam());
  const glm::ivec2 corner = project(c, kW, kH, {0.0f, 0.0f, 0.5f});
  const glm::ivec2 ground = project(c, kW, kH, {2.2f, 0.0f, 1.5f});
  const glm::ivec2 top = project(c, kW, kH, {0.0f, 1.9f, 0.45f});
  ASSERT_EQ(ao.id_at(corner.x, corner.y), s.plane);
  ASSERT_EQ(ao.id_at(ground.x, ground.y), s.plane);
  ASSERT_EQ(ao.id_at(top.x, top.y), s.sphere);
  const int corner_grey = pixel(ao, corner.x, corner.y)[0];
  const int ground_grey = pixel(ao, ground.x, ground.y)[0];
  const int top_grey = pixel(ao, top.x, top.y)[0];
  std::printf("[ info ] grey: corner %d, open ground %d, sphere top %d\n", corner_grey,
              ground_grey, top_grey);
  EXPECT_LT(corner_grey + 40, ground_grey);
  EXPECT_LT(corner_grey + 40, top_grey);
  EXPECT_GT(ground_grey, 200);  // open, facing the light: near white
  // The shaded image of the same scene is coloured (the sphere is red): mode 2 drops it.
  const Frame shaded = render(s.graph, c, {});
  const uint8_t* red = pixel(shaded, top.x, top.y);
  EXPECT_GT(int(red[0]), int(red[1]) + 40);
}

TEST_P(ViewModesTest, SupersamplingAveragesColourAndKeepsIdsExact) {
  const Scene s = sphere_on_plane();
  load(s.graph);
  const Camera c = front_camera();
  const Frame plain = render(s.graph, c, {});
  const Frame ss = render(s.graph, c, {ViewMode::kShaded, 2});
  const Frame big = render(s.graph, c, {}, 2 * kW, 2 * kH);  // the samples themselves
  write(plain, "aa_off", GetParam());
  write(ss, "aa_2x2", GetParam());
  ASSERT_EQ(ss.width, kW);
  ASSERT_EQ(ss.height, kH);
  const std::set<uint32_t> allowed{0u, s.sphere, s.plane};
  int edges = 0, intermediate = 0, bad_mean = 0, bad_id = 0;
  for (int y = 0; y < kH; ++y) {
    for (int x = 0; x < kW; ++x) {
      const uint32_t id = ss.id_at(x, y);
      EXPECT_TRUE(allowed.count(id)) << "id " << id << " at " << x << "," << y;
      std::set<uint32_t> sample_ids;
      bool id_is_a_sample = false;
      int mean[3] = {0, 0, 0};
      for (int dy = 0; dy < 2; ++dy) {
        for (int dx = 0; dx < 2; ++dx) {
          const uint32_t sid = big.id_at(2 * x + dx, 2 * y + dy);
          sample_ids.insert(sid);
          id_is_a_sample |= sid == id;
          for (int k = 0; k < 3; ++k) mean[k] += pixel(big, 2 * x + dx, 2 * y + dy)[k];
        }
      }
      if (!id_is_a_sample) ++bad_id;
      for (int k = 0; k < 3; ++k) {
        if (std::abs(mean[k] - 4 * int(pixel(ss, x, y)[k])) > 6) ++bad_mean;  // rounding
      }
      if (sample_ids.size() > 1) {
        ++edges;
        // Intermediate: unlike every sample by more than a trace of noise.
        bool unlike_all = true;
        for (int dy = 0; dy < 2; ++dy)
          for (int dx = 0; dx < 2; ++dx) {
            const uint8_t* q = pixel(big, 2 * x + dx, 2 * y + dy);
            const uint8_t* p = pixel(ss, x, y);
            int diff = 0;
            for (int k = 0; k < 3; ++k) diff += std::abs(int(q[k]) - int(p[k]));
            unlike_all &= diff > 12;
          }
        intermediate += unlike_all;
      }
    }
  }
  EXPECT_EQ(bad_id, 0) << "ids not taken from one of their pixel's samples";
  EXPECT_EQ(bad_mean, 0) << "colours that are not the mean of their 2x2 samples";
  EXPECT_GT(edges, 100);
  EXPECT_GT(intermediate, edges / 4) << "of " << edges << " edge pixels";
  // The plain frame has no such pixels at the sphere's edge against the background: each
  // pixel is one sample.
  EXPECT_NE(plain.rgba, ss.rgba);
}

// Soft shadows sampled only where sphere tracing steps miss the smallest k * d / t between
// samples by an amount that changes from pixel to pixel: a fan of streaks on the demo's
// ground beside its box (the penumbra of the cylinder's rim) and streaks along the shadow
// on the box's face (raymarch.frag shadow_factor). A penumbra is smooth: on the ground and
// the box, away from any other object's edge, the shadows-and-AO view's Laplacian stays
// small. Before the fix 190 pixels here were above 16; with it 25 (a step cap of 0.002
// gives none, at hundreds of steps per ray).
TEST_P(ViewModesTest, ASoftShadowPenumbraHasNoStreaks) {
  const scene::SceneGraph g = scene::make_demo_scene();
  load(g);
  Camera c;
  c.eye = {-0.3f, 1.2f, 1.5f};
  c.target = {-1.6f, 0.1f, -1.4f};
  c.fov_y_degrees = 40.0f;
  constexpr int w = 640, h = 480;
  const Frame f = render(g, c, {ViewMode::kShadowsAndAo, 1}, w, h);
  write(f, "penumbra", GetParam());
  scene::NodeId ground = scene::kNoNode, box = scene::kNoNode;
  for (const auto& [id, node] : g.nodes()) {
    if (node.name == "Ground") ground = id;
    if (node.name == "Box") box = id;
  }
  ASSERT_NE(ground, scene::kNoNode);
  ASSERT_NE(box, scene::kNoNode);
  int smooth = 0, streaks = 0, worst = 0;
  for (int y = 2; y < h - 2; ++y) {
    for (int x = 2; x < w - 2; ++x) {
      const uint32_t id = f.id_at(x, y);
      if (id != ground && id != box) continue;
      bool alone = true;  // no other object within 2 pixels
      for (int dy = -2; dy <= 2 && alone; ++dy)
        for (int dx = -2; dx <= 2 && alone; ++dx) alone = f.id_at(x + dx, y + dy) == id;
      if (!alone) continue;
      ++smooth;
      const int laplacian = std::abs(4 * int(pixel(f, x, y)[0]) - int(pixel(f, x - 1, y)[0]) -
                                     int(pixel(f, x + 1, y)[0]) - int(pixel(f, x, y - 1)[0]) -
                                     int(pixel(f, x, y + 1)[0]));
      worst = std::max(worst, laplacian);
      streaks += laplacian > 16;
    }
  }
  std::printf("[ info ] %d smooth pixels, %d above a Laplacian of 16, largest %d\n", smooth,
              streaks, worst);
  EXPECT_GT(smooth, w * h / 3);
  EXPECT_LE(streaks, 40);
}

// Single dark pixels on shaded spheres (issue 15): a pixel darker than all eight of its
// neighbours on a smooth surface is a failed ray or a bad shadow or AO estimate, not
// shading. Checked on the sphere on the plane with its light straight above (a shadow ray
// leaves the top along the normal, so its distances double step by step), in front of it,
// and low beside it, in both the shaded and the shadows-and-AO views.
TEST_P(ViewModesTest, NoIsolatedDarkPixelsOnAShadedSphere) {
  Scene s = sphere_on_plane();
  constexpr int w = 320, h = 240;
  Camera c;
  c.eye = {0.0f, 3.2f, 3.4f};
  c.target = {0.0f, 0.9f, 0.0f};
  c.fov_y_degrees = 40.0f;
  const std::vector<std::vector<float>> lights = {{0, 6, 0}, {0, 2, 6}, {5, 1.2f, 0}};
  for (const auto& light : lights) {
    ASSERT_TRUE(s.graph.set_params(s.light, {{"position", light}, {"shadow", {2}}}).ok());
    load(s.graph);
    for (ViewMode mode : {ViewMode::kShaded, ViewMode::kShadowsAndAo}) {
      const Frame f = render(s.graph, c, {mode, 1}, w, h);
      int interior = 0, specks = 0;
      for (int y = 2; y < h - 2; ++y) {
        for (int x = 2; x < w - 2; ++x) {
          if (f.id_at(x, y) != s.sphere) continue;
          bool alone = true;
          for (int dy = -2; dy <= 2 && alone; ++dy)
            for (int dx = -2; dx <= 2 && alone; ++dx) alone = f.id_at(x + dx, y + dy) == s.sphere;
          if (!alone) continue;
          ++interior;
          int darkest_margin = 255;  // how much darker than its lightest-dark neighbour
          for (int dy = -1; dy <= 1; ++dy)
            for (int dx = -1; dx <= 1; ++dx)
              if (dx != 0 || dy != 0)
                darkest_margin = std::min(darkest_margin, int(pixel(f, x + dx, y + dy)[1]) -
                                                              int(pixel(f, x, y)[1]));
          if (darkest_margin > 20) {
            ++specks;
            ADD_FAILURE() << "dark pixel at " << x << "," << y << " (light at " << light[0] << ","
                          << light[1] << "," << light[2] << ", mode " << int(mode) << ")";
          }
        }
      }
      EXPECT_GT(interior, 5000);
      EXPECT_EQ(specks, 0);
    }
  }
}

// A primary ray that passes within epsilon of an edge it only grazes stopped there and was
// shaded with the edge's blended normal: grey specks along the seam where a cup's drink
// meets its rim (issue 15; raymarch.frag march()). A cup (a cylinder minus a narrower one)
// holding a drink (an ellipsoid blended in), seen over the rim: no pixel on the cup or the
// drink is darker than all eight neighbours by more than 25 levels while they agree among
// themselves (within 20). Before the fix 8 such pixels, all on the seam.
TEST_P(ViewModesTest, NoSpecksWhereADrinkMeetsItsCupsRim) {
  scene::SceneGraph g;  // lit as the demo is
  testing::add(g, NodeKind::kPointLight, {{"position", {4, 7, 5}}, {"intensity", {0.95f}}, {"shadow", {2}},
                                          {"penumbra", {14}}});
  testing::add(g, NodeKind::kPointLight, {{"position", {-6, 4, 3}}, {"intensity", {0.3f}}, {"shadow", {2}},
                                          {"penumbra", {6}}});
  testing::add(g, NodeKind::kPlane, {{"normal", {0, 1, 0}}, {"offset", {0}}});
  const scene::ParamList cup_colour = {{"color", {0.9f, 0.9f, 0.92f}}};
  scene::ParamList outer_params = cup_colour, inner_params = cup_colour;
  outer_params.push_back({"radius", {0.8f}});
  outer_params.push_back({"height", {1.6f}});
  inner_params.push_back({"radius", {0.7f}});
  inner_params.push_back({"height", {1.6f}});
  const scene::NodeId outer = testing::add(g, NodeKind::kCylinder, outer_params);
  const scene::NodeId inner = testing::add(g, NodeKind::kCylinder, inner_params);
  const scene::NodeId cup = testing::add(g, NodeKind::kDifference, {},
                                         {testing::rigid(g, {0, 0.8f, 0}, {0, 0, 0, 1}, outer),
                                          testing::rigid(g, {0, 1.0f, 0}, {0, 0, 0, 1}, inner)});
  const scene::NodeId drink = testing::add(g, NodeKind::kEllipsoid, {{"radii", {0.72f, 0.12f, 0.72f}},
                                                                      {"color", {0.95f, 0.85f, 0.6f}}});
  testing::add(g, NodeKind::kSmoothUnion, {{"radius", {0.05f}}},
               {cup, testing::rigid(g, {0, 1.45f, 0}, {0, 0, 0, 1}, drink)});
  load(g);
  Camera c;
  c.eye = {1.6f, 2.6f, 2.4f};
  c.target = {0.0f, 1.3f, 0.0f};
  c.fov_y_degrees = 40.0f;
  constexpr int w = 640, h = 480;
  const Frame f = render(g, c, {}, w, h);
  write(f, "cup", GetParam());
  const auto grey = [&](int x, int y) {
    const uint8_t* q = pixel(f, x, y);
    return (int(q[0]) + int(q[1]) + int(q[2])) / 3;
  };
  int covered = 0, specks = 0;
  for (int y = 1; y < h - 1; ++y) {
    for (int x = 1; x < w - 1; ++x) {
      bool on_cup = true;  // the pixel and its neighbours: the cup and its drink (one group)
      for (int dy = -1; dy <= 1 && on_cup; ++dy)
        for (int dx = -1; dx <= 1 && on_cup; ++dx) on_cup = f.id_at(x + dx, y + dy) == f.id_at(x, y);
      if (!on_cup || f.id_at(x, y) == 0) continue;
      ++covered;
      int lo = 255, hi = 0;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx)
          if (dx != 0 || dy != 0) {
            lo = std::min(lo, grey(x + dx, y + dy));
            hi = std::max(hi, grey(x + dx, y + dy));
          }
      if (lo - grey(x, y) > 25 && hi - lo < 20) {
        ++specks;
        ADD_FAILURE() << "speck at " << x << "," << y;
      }
    }
  }
  EXPECT_GT(covered, w * h / 2);
  EXPECT_EQ(specks, 0);
}

// Shadow rays stop beyond every object (raymarch.frag's shadow_factor, dfm_shadow_floor):
// both programs stop a shadow ray once the objects' hull is behind it and no later sample
// could block it or darken its penumbra. So the shadows-and-AO view must be what the same
// program draws with the floor taken out of its source (every shadow ray marched to its
// end), here with low lights whose shadow rays from the ground outside the hull run into
// it (a floor that ignored the ray's direction would drop those shadows) and a light high
// above whose rays leave the hull at once.
TEST_P(ViewModesTest, ShadowRaysStoppedBeyondTheObjectsCastTheSameShadows) {
  scene::SceneGraph g;
  testing::add(g, NodeKind::kPlane, {{"normal", {0, 1, 0}}, {"offset", {0}}});
  for (int i = 0; i < 6; ++i) {
    const auto box = testing::add(g, NodeKind::kBox, {{"size", {0.4f, 0.6f + 0.5f * float(i % 3), 0.4f}}});
    testing::rigid(g, {-2.5f + float(i), 0.3f + 0.25f * float(i % 3), 0.4f * float(i % 2)}, {0, 0.2f, 0, 0.98f}, box);
    const auto ball = testing::add(g, NodeKind::kSphere, {{"radius", {0.3f}}});
    testing::rigid(g, {-2.0f + float(i), 0.3f, -1.0f}, {0, 0, 0, 1}, ball);
  }
  testing::add(g, NodeKind::kPointLight, {{"position", {-9, 1.5f, 2}}, {"shadow", {2}}, {"penumbra", {10}}});
  testing::add(g, NodeKind::kPointLight, {{"position", {3, 2, -9}}, {"shadow", {2}}, {"penumbra", {4}}});
  testing::add(g, NodeKind::kPointLight, {{"position", {0.5f, 9, 0.5f}}, {"shadow", {1}}});
  const scene::FlatScene flat = scene::flatten_scene(g);
  Camera c;
  c.eye = {1.5f, 4.0f, 6.5f};
  c.target = {0.5f, 0.0f, -0.5f};
  c.fov_y_degrees = 55.0f;
  constexpr int w = 320, h = 240;
  for (codegen::SceneEvaluation e : {codegen::SceneEvaluation::kStraightLine, codegen::SceneEvaluation::kTemplates}) {
    const char* name = e == codegen::SceneEvaluation::kTemplates ? "templates" : "straight-line";
    SCOPED_TRACE(name);
    codegen::GeneratorOptions options = renderer_->generator_options();
    options.evaluation = e;
    ASSERT_TRUE(testing::succeeded(renderer_->set_scene(flat, options)));
    ASSERT_EQ(renderer_->evaluation(), e);
    const Frame stopped = render(g, c, {ViewMode::kShadowsAndAo, 1}, w, h);
    std::string source = renderer_->raymarch_fragment_source();
    const std::string head = "float dfm_shadow_floor(vec3 q, vec3 dir, float t, float end) {";
    const size_t at = source.find(head);
    ASSERT_NE(at, std::string::npos);
    source.replace(at, source.find("\n}\n", at) + 3 - at, head + " return 0.0; }\n");
    ASSERT_TRUE(testing::succeeded(renderer_->set_raymarch_fragment(source)));
    const Frame marched = render(g, c, {ViewMode::kShadowsAndAo, 1}, w, h);
    write(stopped, std::string("shadows_stopped_") + (e == codegen::SceneEvaluation::kTemplates ? "templates" : "straight"),
          GetParam());
    int shadowed = 0, differ = 0, worst = 0;
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        const int a = pixel(marched, x, y)[0], b = pixel(stopped, x, y)[0];
        shadowed += marched.id_at(x, y) != 0 && a < 180;
        worst = std::max(worst, std::abs(a - b));
        differ += std::abs(a - b) > 1;
      }
    std::printf("[ info ] %s: %d shadowed pixels; %d differ by more than a level, by %d at most\n", name, shadowed,
                differ, worst);
    EXPECT_GT(shadowed, w * h / 30);  // the lights cast long shadows into view
    EXPECT_LE(differ, w * h / 1000);
    EXPECT_LE(worst, 4);
  }
}

INSTANTIATE_TEST_SUITE_P(Backends, ViewModesTest, ::testing::ValuesIn(testing::kBackends),
                         testing::backend_test_name);

}  // namespace
}  // namespace dfm::render
