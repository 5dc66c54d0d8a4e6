// Distance analysis (§5.10): slice sampling and the transfer functions.
#include "scene/distance_slice.h"

#include <gtest/gtest.h>

namespace dfm::scene {
namespace {

TEST(DistanceSliceTest, SamplesSitAtCellCentresTopRowFirst) {
  SliceSpec s;
  s.origin = {1, 2, 3};
  s.u = {2, 0, 0};
  s.v = {0, 0, -1};
  s.width = 4;
  s.height = 2;
  const std::vector<glm::vec3> p = slice_points(s);
  ASSERT_EQ(p.size(), 8u);
  EXPECT_EQ(p[0], glm::vec3(1 - 1.5f, 2, 3 - 0.5f));  // top-left: -u·3/4, +v·1/2
  EXPECT_EQ(p[3], glm::vec3(1 + 1.5f, 2, 3 - 0.5f));
  EXPECT_EQ(p[4], glm::vec3(1 - 1.5f, 2, 3 + 0.5f));  // second row: -v·1/2
}

TEST(DistanceSliceTest, TransferFunctions) {
  SliceSpec s;
  s.transfer = SliceTransfer::kInsideOutside;
  const glm::u8vec3 out = slice_color(s, 0.1f), in = slice_color(s, -0.1f), far = slice_color(s, 5.0f);
  EXPECT_GT(out.r, out.b);  // outside red
  EXPECT_GT(in.b, in.r);    // inside blue
  EXPECT_EQ(far, glm::u8vec3(255, 255, 255));  // faded out beyond the range
  s.transfer = SliceTransfer::kStepped;
  EXPECT_EQ(slice_color(s, 0.30f), slice_color(s, 0.45f));  // one band of 0.25
  EXPECT_NE(slice_color(s, 0.30f), slice_color(s, 0.55f));
  s.transfer = SliceTransfer::kIsocontours;
  EXPECT_EQ(slice_color(s, 0.0f), glm::u8vec3(0, 0, 0));  // the surface
  const glm::u8vec3 line = slice_color(s, 0.5f), between = slice_color(s, 0.62f);
  EXPECT_LT(line.r, between.r);  // a contour at a multiple of the spacing
  EXPECT_EQ(between.r, between.g);
  EXPECT_EQ(slice_image(s, {0.0f, 0.62f}).size(), 6u);
}

}  // namespace
}  // namespace dfm::scene
