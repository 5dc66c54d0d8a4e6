// Tiles (ViewOptions::region, render/renderer.h): a still drawn tile by tile, with other
// frames drawn between the tiles as the server's render thread does, equals the untiled
// frame bit for bit: colour, ids and depth, with and without supersampling, perspective
// and orthographic, tiles that do not divide the frame. The demo scene (soft shadows, AO,
// a ground plane to the horizon) exercises every pass of the ray marcher.
#include <algorithm>
#include <vector>

#include <gtest/gtest.h>

#include "render/status_test_util.h"
#include "render/test_scenes.h"
#include "scene/demo_scene.h"
#include "scene/flatten.h"

namespace dfm::render {
namespace {

struct Case {
  int width, height, tile_w, tile_h, supersample;
  bool orthographic;
  // A tile of a larger frame first: the tiles' targets are then bigger than this frame.
  bool grown_targets = false;
};

class TiledRenderTest : public ::testing::TestWithParam<BackendKind> {
 protected:
  void SetUp() override {
    renderer_ = testing::make_renderer(GetParam());
    ASSERT_TRUE(renderer_);
    graph_ = scene::make_demo_scene();
    ASSERT_TRUE(testing::succeeded(renderer_->set_scene(scene::flatten_scene(graph_))));
  }

  scene::Camera camera(bool orthographic) const {
    scene::Camera c = scene::demo_camera();
    if (orthographic) {
      c.projection = scene::Projection::kOrthographic;
      c.ortho_height = 6.0f;
    }
    return c;
  }

  // The frame put together from tiles of tile_w x tile_h, row by row; after every tile a
  // small frame of another size is drawn, as a viewer's frame between two tiles would be.
  Frame tiled(const Case& k) {
    Frame whole;
    whole.width = k.width;
    whole.height = k.height;
    const size_t n = size_t(k.width) * size_t(k.height);
    whole.rgba.assign(n * 4, 0);
    whole.ids.assign(n, 0xDEADBEEF);
    whole.depth.assign(n, -1.0f);
    ViewOptions view;
    view.supersample = k.supersample;
    Frame tile, between;
    if (k.grown_targets) {
      ViewOptions big = view;
      big.region = {0, 0, 8, 8};
      EXPECT_TRUE(testing::succeeded(renderer_->render(camera(false), graph_.render_settings(),
                                                       k.width + 211, k.height + 97, &tile,
                                                       nullptr, big)));
    }
    for (int y = 0; y < k.height; y += k.tile_h) {
      for (int x = 0; x < k.width; x += k.tile_w) {
        view.region = {x, y, std::min(k.tile_w, k.width - x), std::min(k.tile_h, k.height - y)};
        EXPECT_TRUE(testing::succeeded(renderer_->render(camera(k.orthographic),
                                                         graph_.render_settings(), k.width,
                                                         k.height, &tile, nullptr, view)));
        EXPECT_EQ(tile.width, view.region.width);
        EXPECT_EQ(tile.height, view.region.height);
        for (int r = 0; r < tile.height; ++r) {
          const size_t src = size_t(r) * size_t(tile.width);
          const size_t dst = size_t(y + r) * size_t(k.width) + size_t(x);
          std::copy_n(tile.rgba.begin() + long(src * 4), size_t(tile.width) * 4,
                      whole.rgba.begin() + long(dst * 4));
          std::copy_n(tile.ids.begin() + long(src), size_t(tile.width), whole.ids.begin() + long(dst));
          std::copy_n(tile.depth.begin() + long(src), size_t(tile.width),
                      whole.depth.begin() + long(dst));
        }
        EXPECT_TRUE(testing::succeeded(renderer_->render(camera(false), graph_.render_settings(),
                                                         37, 23, &between)));
      }
    }
    return whole;
  }

  void expect_equal_to_untiled(const Case& k) {
    ViewOptions view;
    view.supersample = k.supersample;
    Frame untiled;
    ASSERT_TRUE(testing::succeeded(renderer_->render(camera(k.orthographic),
                                                     graph_.render_settings(), k.width, k.height,
                                                     &untiled, nullptr, view)));
    const Frame t = tiled(k);
    // Not a vacuous comparison: the image shows more than one object.
    ASSERT_TRUE(std::any_of(untiled.ids.begin(), untiled.ids.end(),
                            [&](uint32_t i) { return i != untiled.ids[0]; }));
    size_t colour_diff = 0, id_diff = 0, depth_diff = 0;
    for (size_t i = 0; i < untiled.ids.size(); ++i) {
      for (int c = 0; c < 4; ++c) colour_diff += untiled.rgba[i * 4 + size_t(c)] != t.rgba[i * 4 + size_t(c)];
      id_diff += untiled.ids[i] != t.ids[i];
      depth_diff += untiled.depth[i] != t.depth[i];
    }
    // Exactly equal: each pixel is computed with the same gl_FragCoord and uniforms.
    EXPECT_EQ(colour_diff, 0u);
    EXPECT_EQ(id_diff, 0u);
    EXPECT_EQ(depth_diff, 0u);
  }

  std::unique_ptr<Renderer> renderer_;
  scene::SceneGraph graph_;
};

TEST_P(TiledRenderTest, TilesEqualTheUntiledFrame) {
  expect_equal_to_untiled({160, 120, 64, 48, 1, false});
}

TEST_P(TiledRenderTest, TilesThatDoNotDivideTheFrame) {
  expect_equal_to_untiled({150, 101, 47, 33, 1, false});
}

TEST_P(TiledRenderTest, SupersampledTiles) {
  expect_equal_to_untiled({130, 90, 40, 31, 2, false});
}

TEST_P(TiledRenderTest, TilesInTargetsGrownByALargerStill) {
  expect_equal_to_untiled({150, 101, 64, 40, 1, false, true});
  expect_equal_to_untiled({130, 90, 40, 31, 2, false, true});
}

TEST_P(TiledRenderTest, OrthographicTiles) {
  expect_equal_to_untiled({120, 96, 50, 50, 1, true});
}

TEST_P(TiledRenderTest, ATileOutsideTheFrameOrWithOverlaysIsRefused) {
  Frame f;
  ViewOptions view;
  view.region = {100, 0, 64, 64};
  const scene::Status outside =
      renderer_->render(camera(false), graph_.render_settings(), 128, 64, &f, nullptr, view);
  EXPECT_FALSE(outside.ok());
  EXPECT_NE(outside.message().find("not inside"), std::string::npos) << outside.message();
  view.region = {0, 0, 32, 32};
  view.outline = 1;
  EXPECT_FALSE(
      renderer_->render(camera(false), graph_.render_settings(), 128, 64, &f, nullptr, view).ok());
}

INSTANTIATE_TEST_SUITE_P(Backends, TiledRenderTest, ::testing::ValuesIn(testing::kBackends),
                         testing::backend_test_name);

}  // namespace
}  // namespace dfm::render
