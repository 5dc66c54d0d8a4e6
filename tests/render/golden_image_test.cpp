// Golden image of the built-in demo scene (CONVENTIONS.md §12).
//
// Tolerance: the golden was rendered by Mesa's llvmpipe, which is deterministic for a
// given Mesa/LLVM build, so here the comparison is near-exact. A GPU, or another
// llvmpipe version, may differ by rounding in transcendental functions (pow, sqrt,
// smoothstep) and by fused multiply-adds; those move soft-shadow and AO gradients by a
// level or two and can flip single pixels on silhouettes where the tracer's epsilon
// decides hit or miss. So: the mean absolute difference per channel must stay below 1.5
// levels (a wrong light, colour or shadow shifts it by tens), and at most 0.5% of pixels
// may differ by more than 32 levels in any channel (a moved or missing object covers
// several percent of the frame). On failure the actual image and a diff image are
// written to build/test_output/.
//
// To re-bless after an intentional change: DFM_UPDATE_GOLDEN=1 ./golden_image_test,
// then look at the image before committing it.
#include <cmath>
#include <cstdlib>

#include <gtest/gtest.h>

#include "render/status_test_util.h"
#include "render/image_io.h"
#include "render/renderer.h"
#include "render/test_scenes.h"
#include "scene/demo_scene.h"
#include "scene/flatten.h"

namespace dfm::render {
namespace {

constexpr int kW = 320, kH = 240;
const std::string kGolden = std::string(DFM_TEST_DATA_DIR) + "/golden/demo_320x240.png";

Image to_rgb(const Frame& f) {
  Image img{f.width, f.height, 3, {}};
  img.pixels.reserve(size_t(f.width) * size_t(f.height) * 3);
  for (size_t i = 0; i < f.rgba.size(); i += 4)
    img.pixels.insert(img.pixels.end(), {f.rgba[i], f.rgba[i + 1], f.rgba[i + 2]});
  return img;
}

class GoldenImage : public ::testing::TestWithParam<BackendKind> {};

TEST_P(GoldenImage, DemoScene) {
  scene::Result<std::unique_ptr<Renderer>> created = Renderer::create(GetParam());
  ASSERT_TRUE(testing::succeeded(created));
  const std::unique_ptr<Renderer>& r = created.value();
  const scene::SceneGraph g = scene::make_demo_scene();
  ASSERT_TRUE(testing::succeeded(r->set_scene(scene::flatten_scene(g))));
  Frame frame;
  ASSERT_TRUE(testing::succeeded(r->render(scene::demo_camera(), g.render_settings(), kW, kH, &frame)));
  const Image actual = to_rgb(frame);
  if (std::getenv("DFM_UPDATE_GOLDEN")) {
    ASSERT_TRUE(testing::succeeded(write_png(kGolden, actual)));
    GTEST_SKIP() << "golden image rewritten: " << kGolden;
  }
  scene::Result<Image> read = read_image_rgb(kGolden);
  ASSERT_TRUE(testing::succeeded(read));
  const Image& golden = read.value();
  ASSERT_EQ(golden.width, kW);
  ASSERT_EQ(golden.height, kH);
  double sum = 0;
  size_t bad = 0;
  Image diff{kW, kH, 3, std::vector<uint8_t>(actual.pixels.size())};
  for (size_t i = 0; i < actual.pixels.size(); i += 3) {
    int worst = 0;
    for (size_t c = 0; c < 3; ++c) {
      const int d = std::abs(int(actual.pixels[i + c]) - int(golden.pixels[i + c]));
      sum += d;
      worst = std::max(worst, d);
      diff.pixels[i + c] = uint8_t(std::min(255, d * 8));
    }
    if (worst > 32) ++bad;
  }
  const double mean = sum / double(actual.pixels.size());
  const double bad_fraction = double(bad) / double(kW * kH);
  const bool pass = mean < 1.5 && bad_fraction <= 0.005;
  if (!pass) {
    const std::string base = std::string(DFM_TEST_OUTPUT_DIR) + "/demo_" + backend_kind_name(GetParam());
    (void)write_png(base + "_actual.png", actual);  // for looking at; the test fails anyway
    (void)write_png(base + "_diff.png", diff);
  }
  EXPECT_LT(mean, 1.5) << "mean absolute difference; see " << DFM_TEST_OUTPUT_DIR;
  EXPECT_LE(bad_fraction, 0.005) << bad << " pixels differ by more than 32 levels";
}

INSTANTIATE_TEST_SUITE_P(Backends, GoldenImage, ::testing::ValuesIn(testing::kBackends),
                         testing::backend_test_name);

}  // namespace
}  // namespace dfm::render
