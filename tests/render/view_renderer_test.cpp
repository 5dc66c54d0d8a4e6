// The frame a viewer sees, drawn by render::ViewRenderer without a server: the selection
// outline drawn on the GPU is exactly the edge of the selected object in the id target,
// layout cells are the frames of their cameras with lines between them, overlays add to
// the colour only where they are drawn, a hit names the surface point under the pixel,
// and a bad request is refused. Frames are written as PNGs under the test output folder.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>

#include <gtest/gtest.h>

#include "render/status_test_util.h"
#include "render/image_io.h"
#include "render/test_scenes.h"
#include "render/view_renderer.h"
#include "scene/flatten.h"
#include "sdf/evaluator.h"

namespace dfm::render {
namespace {

using scene::Camera;
using scene::NodeKind;

constexpr int kW = 200, kH = 150;

struct Scene {
  std::shared_ptr<scene::SceneGraph> graph = std::make_shared<scene::SceneGraph>();
  scene::NodeId left = 0, right = 0;
};

// Two spheres side by side over a ground plane; the right one touches the left from
// behind, so part of its outline runs along another object, not the background.
Scene two_spheres() {
  Scene s;
  scene::SceneGraph& g = *s.graph;
  testing::add(g, NodeKind::kPlane, {{"normal", {0, 1, 0}}, {"offset", {0}}});
  s.left = testing::add(g, NodeKind::kSphere, {{"radius", {1.0f}}, {"color", {0.9f, 0.2f, 0.1f}}});
  testing::rigid(g, {-0.7f, 1.0f, 0.0f}, {0, 0, 0, 1}, s.left);
  s.right = testing::add(g, NodeKind::kSphere, {{"radius", {1.0f}}, {"color", {0.1f, 0.3f, 0.9f}}});
  testing::rigid(g, {1.0f, 1.0f, -0.8f}, {0, 0, 0, 1}, s.right);
  testing::add(g, NodeKind::kPointLight, {{"position", {3, 6, 4}}});
  return s;
}

Camera front_camera() {
  Camera c;
  c.eye = {0, 1.8f, 6};
  c.target = {0, 0.9f, 0};
  return c;
}

ViewCell whole(const Camera& camera, int w = kW, int h = kH) {
  ViewCell c;
  c.width = w;
  c.height = h;
  c.camera = camera;
  return c;
}

// §5.6 on the CPU, as the server drew it before the outline moved to the GPU: a pixel is
// on the outline when a non-handle neighbour (3x3) differs in being the selected object.
std::vector<uint8_t> outline_of(const ViewImage& v, uint32_t selected) {
  std::vector<uint8_t> edge(size_t(v.width) * size_t(v.height), 0);
  for (int y = 0; y < v.height; ++y) {
    for (int x = 0; x < v.width; ++x) {
      const uint32_t id = v.ids[size_t(y) * size_t(v.width) + size_t(x)];
      if (scene::is_handle_id(id)) continue;
      bool border = false;
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          const int nx = x + dx, ny = y + dy;
          if (nx < 0 || ny < 0 || nx >= v.width || ny >= v.height) continue;
          const uint32_t other = v.ids[size_t(ny) * size_t(v.width) + size_t(nx)];
          if (scene::is_handle_id(other)) continue;
          border = border || ((other == selected) != (id == selected));
        }
      }
      edge[size_t(y) * size_t(v.width) + size_t(x)] = border;
    }
  }
  return edge;
}

// The whole kW x kH image seen by front_camera(), nothing over it.
ViewRequest front_request() {
  ViewRequest r;
  r.width = kW;
  r.height = kH;
  r.cells = {whole(front_camera())};
  return r;
}

bool is_outline_yellow(const uint8_t* p) { return p[0] == 255 && p[1] == 221 && p[2] == 0; }

void write(const ViewImage& v, const std::string& name, BackendKind backend) {
  Image img{v.width, v.height, 3, {}};
  for (size_t i = 0; i < v.rgba.size(); i += 4)
    img.pixels.insert(img.pixels.end(), {v.rgba[i], v.rgba[i + 1], v.rgba[i + 2]});
  const std::string path = std::string(DFM_TEST_OUTPUT_DIR) + "/view_renderer_" + name + "_" +
                           backend_kind_name(backend) + ".png";
  EXPECT_TRUE(testing::succeeded(write_png(path, img)));
  std::printf("[ info ] wrote %s\n", path.c_str());
}

class ViewRendererTest : public ::testing::TestWithParam<BackendKind> {
 protected:
  void SetUp() override {
    renderer_ = testing::make_renderer(GetParam());
    ASSERT_TRUE(renderer_);
    view_ = std::make_unique<ViewRenderer>(*renderer_);
  }
  void load(const Scene& s) {
    auto flat = std::make_shared<scene::FlatScene>(scene::flatten_scene(*s.graph));
    ASSERT_TRUE(testing::succeeded(renderer_->set_scene(*flat)));
    view_->set_scene(s.graph, flat, s.graph->render_settings(), 1);
    flat_ = flat;
  }
  ViewImage render(const ViewRequest& r) {
    ViewImage v;
    EXPECT_TRUE(testing::succeeded(view_->render(r, &v)));
    return v;
  }
  std::unique_ptr<Renderer> renderer_;
  std::unique_ptr<ViewRenderer> view_;
  std::shared_ptr<const scene::FlatScene> flat_;
};

TEST_P(ViewRendererTest, OutlineIsExactlyTheSelectedObjectsEdgeInTheIdTarget) {
  const Scene s = two_spheres();
  load(s);
  ViewRequest r = front_request();
  const ViewImage plain = render(r);
  r.selected = s.right;
  const ViewImage outlined = render(r);
  write(outlined, "outline", GetParam());
  ASSERT_EQ(plain.ids, outlined.ids) << "the outline changes colour only";
  const std::vector<uint8_t> edge = outline_of(outlined, s.right);
  size_t edge_pixels = 0, along_other_object = 0;
  for (size_t i = 0; i < edge.size(); ++i) {
    const uint8_t* p = &outlined.rgba[i * 4];
    const uint8_t* q = &plain.rgba[i * 4];
    if (edge[i]) {
      ++edge_pixels;
      EXPECT_TRUE(is_outline_yellow(p)) << "pixel " << i << " is on the edge but not yellow";
      if (outlined.ids[i] == s.left) ++along_other_object;
    } else {
      ASSERT_TRUE(std::equal(p, p + 4, q)) << "pixel " << i << " is off the edge but changed";
    }
  }
  // A sphere of this size on screen has an outline of some hundreds of pixels, part of it
  // where the right sphere meets the left one.
  EXPECT_GT(edge_pixels, 200u);
  EXPECT_GT(along_other_object, 10u);
}

TEST_P(ViewRendererTest, ManipulatorHandlesGetNoOutlineAndAreInTheIdTarget) {
  const Scene s = two_spheres();
  load(s);
  ViewRequest r = front_request();
  r.selected = s.left;
  r.overlays.manipulator = scene::ManipulatorMode::kTranslate;
  const ViewImage v = render(r);
  write(v, "manipulator", GetParam());
  size_t handles = 0;
  for (uint32_t id : v.ids) handles += scene::is_handle_id(id);
  EXPECT_GT(handles, 50u) << "the translate arrows are pickable";
  const std::vector<uint8_t> edge = outline_of(v, s.left);
  for (size_t i = 0; i < edge.size(); ++i) {
    if (scene::is_handle_id(v.ids[i])) {
      EXPECT_FALSE(edge[i]);
    }
    if (edge[i]) {
      EXPECT_TRUE(is_outline_yellow(&v.rgba[i * 4])) << "pixel " << i;
    }
  }
}

TEST_P(ViewRendererTest, QuadCellsAreTheirCamerasFramesWithLinesBetween) {
  const Scene s = two_spheres();
  load(s);
  Camera top = front_camera();
  top.eye = {0, 8, 0.01f};
  top.target = {0, 0, 0};
  Camera side = front_camera();
  side.eye = {6, 1.5f, 0};
  const int hw = kW / 2, hh = kH / 2;
  ViewRequest quad;
  quad.width = kW;
  quad.height = kH;
  quad.cells = {whole(front_camera(), hw, hh), whole(top, kW - hw, hh), whole(side, hw, kH - hh),
                whole(front_camera(), kW - hw, kH - hh)};
  quad.cells[1].x = hw;
  quad.cells[2].y = hh;
  quad.cells[3].x = hw;
  quad.cells[3].y = hh;
  quad.cells[3].mode = ViewMode::kShadowsAndAo;
  const ViewImage v = render(quad);
  write(v, "quad", GetParam());
  ASSERT_EQ(v.cells.size(), 4u);
  for (size_t k = 0; k < 4; ++k) {
    ViewRequest one;
    one.width = quad.cells[k].width;
    one.height = quad.cells[k].height;
    one.cells = {quad.cells[k]};
    one.cells[0].x = one.cells[0].y = 0;
    const ViewImage alone = render(one);
    const ViewCell& c = quad.cells[k];
    size_t differ = 0;
    for (int y = 0; y < c.height; ++y) {
      for (int x = 0; x < c.width; ++x) {
        const size_t src = size_t(y) * size_t(c.width) + size_t(x);
        const size_t dst = size_t(c.y + y) * size_t(kW) + size_t(c.x + x);
        ASSERT_EQ(v.ids[dst], alone.ids[src]) << "cell " << k << " at " << x << "," << y;
        const bool on_line = (c.x > 0 && x == 0) || (c.y > 0 && y == 0);
        if (on_line) {
          EXPECT_EQ(v.rgba[dst * 4], 40) << "the line between cells";
        } else {
          differ += !std::equal(&v.rgba[dst * 4], &v.rgba[dst * 4 + 4], &alone.rgba[src * 4]);
        }
      }
    }
    EXPECT_EQ(differ, 0u) << "cell " << k << " is not its camera's frame";
  }
}

TEST_P(ViewRendererTest, GridAndAxesOnlyAddPixelsAndHitsLieOnTheSurface) {
  const Scene s = two_spheres();
  load(s);
  ViewRequest r = front_request();
  const ViewImage plain = render(r);
  r.overlays.grid = true;
  r.overlays.axes = true;
  const ViewImage decorated = render(r);
  EXPECT_EQ(plain.depth, decorated.depth) << "overlays never write depth";
  size_t changed = 0;
  for (size_t i = 0; i < plain.rgba.size(); i += 4) {
    changed += !std::equal(&plain.rgba[i], &plain.rgba[i + 4], &decorated.rgba[i]);
  }
  EXPECT_GT(changed, 100u);
  EXPECT_LT(changed, plain.rgba.size() / 4 / 2) << "the overlays cover a part of the frame";

  int hits = 0;
  for (int y = 5; y < kH; y += 10) {
    for (int x = 5; x < kW; x += 10) {
      scene::Result<ViewHit> h = hit_at(plain, x, y);
      ASSERT_TRUE(h.ok());
      if (h.value().node == 0) continue;
      ++hits;
      const float d = sdf::evaluate_distance(flat_->program, h.value().position).distance;
      EXPECT_LT(std::abs(d), 0.02f) << "hit at pixel " << x << "," << y;
    }
  }
  EXPECT_GT(hits, 50);
  EXPECT_FALSE(hit_at(plain, kW, 0).ok());
  EXPECT_FALSE(hit_at(plain, 0, -1).ok());
}

// A ground-grid line seen at a low angle stays one line: the ray-marched ground stops up
// to epsilon / sin(angle) short of the plane, and a line that lost the depth test to it
// broke into dashes (issue 15). The z axis's line runs from the bottom of the image to
// the horizon down the middle column of a camera just above the ground looking along -z.
TEST_P(ViewRendererTest, AGroundGridLineAtAGrazingAngleIsUnbroken) {
  Scene s;
  testing::add(*s.graph, NodeKind::kPlane, {{"normal", {0, 1, 0}}, {"offset", {0}}});
  testing::add(*s.graph, NodeKind::kPointLight, {{"position", {3, 6, 4}}});
  ASSERT_TRUE(s.graph->set_render_settings({{"epsilon", {0.002f}}}).ok());
  load(s);
  Camera c;
  c.eye = {0, 0.35f, 6};
  c.target = {0, 0.2f, -10};
  c.fov_y_degrees = 50;
  ViewRequest r;
  r.width = kW;
  r.height = kH;
  r.cells = {whole(c)};
  const ViewImage plain = render(r);
  r.overlays.grid = true;
  const ViewImage grid = render(r);
  write(grid, "grazing_grid", GetParam());
  // The line's column: the pixels the grid darkened in the bottom row (rows from the top).
  const int bottom = kH - 1;
  auto at = [](const ViewImage& v, int x, int y) { return &v.rgba[(size_t(y) * size_t(v.width) + size_t(x)) * 4]; };
  auto darker = [&](int x, int y) { return int(at(plain, x, y)[1]) - int(at(grid, x, y)[1]) >= 8; };
  int column = -1;
  for (int x = kW / 2 - 3; x <= kW / 2 + 3 && column < 0; ++x)
    if (darker(x, bottom)) column = x;
  ASSERT_GE(column, 0) << "no line at the bottom of the middle column";
  // Every row shows the line, up to where the ground is 16 units away (the grid ends at 20).
  int rows = 0, broken = 0;
  for (int y = bottom; y >= 0; --y) {
    const scene::Result<ViewHit> h = hit_at(plain, column, y);
    ASSERT_TRUE(h.ok());
    if (h.value().node == 0 || h.value().position.z < 6.0f - 16.0f) break;
    ++rows;
    broken += !(darker(column - 1, y) || darker(column, y) || darker(column + 1, y));
  }
  EXPECT_GT(rows, kH / 4);
  EXPECT_EQ(broken, 0) << "of " << rows << " ground rows";
}

TEST_P(ViewRendererTest, BadRequestsAreRefused) {
  const Scene s = two_spheres();
  load(s);
  ViewRequest r;
  r.width = kW;
  r.height = kH;
  ViewImage v;
  scene::Status refused = view_->render(r, &v);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.message().find("at least one cell"), std::string::npos) << refused.message();
  r.cells = {whole(front_camera(), kW + 1, kH)};
  refused = view_->render(r, &v);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.message().find("not inside"), std::string::npos) << refused.message();
  r.cells = {whole(front_camera())};
  r.width = 0;
  EXPECT_FALSE(view_->render(r, &v).ok());
  r.width = kW;
  EXPECT_TRUE(testing::succeeded(view_->render(r, &v)));
}

INSTANTIATE_TEST_SUITE_P(Backends, ViewRendererTest, ::testing::ValuesIn(testing::kBackends),
                         testing::backend_test_name);

}  // namespace
}  // namespace dfm::render
