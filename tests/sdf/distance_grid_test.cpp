// sdf::sample_grid (§3.9) against values worked out by hand and against the analytic
// sphere the grid was sampled from: trilinear inside the box, distance to the box plus
// the boundary value outside, continuous across the box's faces.
#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "sdf/distance_grid.h"

namespace dfm::sdf {
namespace {

using glm::vec3;

// A sphere of radius `r` about the origin, sampled from -extent to +extent on each axis.
DistanceGrid sphere_grid(float r, float extent, float spacing) {
  DistanceGrid g;
  const int n = int(std::lround(2.0f * extent / spacing)) + 1;
  g.size = glm::ivec3(n);
  g.origin = vec3(-extent);
  g.spacing = spacing;
  for (int z = 0; z < n; ++z)
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x) g.values.push_back(glm::length(g.origin + vec3(x, y, z) * spacing) - r);
  return g;
}

// One cell, the unit cube at `origin`, with the corner values given x fastest.
DistanceGrid cell(vec3 origin, std::vector<float> corners) {
  DistanceGrid g;
  g.size = glm::ivec3(2);
  g.origin = origin;
  g.spacing = 1.0f;
  g.values = std::move(corners);
  return g;
}

TEST(DistanceGrid, IndexBoxAndBytes) {
  DistanceGrid g;
  g.size = {3, 4, 5};
  g.origin = {1, 2, 3};
  g.spacing = 0.5f;
  g.values.assign(60, 0.0f);
  EXPECT_TRUE(g.valid());
  EXPECT_EQ(g.index(2, 0, 0), 2u);
  EXPECT_EQ(g.index(0, 1, 0), 3u);   // x fastest
  EXPECT_EQ(g.index(0, 0, 1), 12u);  // then y, then z
  EXPECT_EQ(g.box_max(), vec3(2.0f, 3.5f, 5.0f));
  EXPECT_EQ(g.byte_size(), 240u);
  g.values.pop_back();
  EXPECT_FALSE(g.valid());
}

TEST(DistanceGrid, TrilinearInsideOneCellByHand) {
  // Corners 0..7 (x fastest): value = x + 2 y + 4 z at the corners, a linear function,
  // which trilinear interpolation reproduces exactly.
  const DistanceGrid g = cell(vec3(10, 0, 0), {0, 1, 2, 3, 4, 5, 6, 7});
  EXPECT_FLOAT_EQ(sample_grid(g, vec3(10, 0, 0)), 0.0f);
  EXPECT_FLOAT_EQ(sample_grid(g, vec3(11, 1, 1)), 7.0f);
  EXPECT_FLOAT_EQ(sample_grid(g, vec3(10.5f, 0.5f, 0.5f)), 3.5f);  // the mean of the corners
  EXPECT_FLOAT_EQ(sample_grid(g, vec3(10.25f, 0.75f, 0.5f)), 0.25f + 1.5f + 2.0f);
  // Not linear: one corner raised. At the centre each corner weighs 1/8.
  const DistanceGrid bump = cell(vec3(0), {0, 0, 0, 0, 0, 0, 0, 8});
  EXPECT_FLOAT_EQ(sample_grid(bump, vec3(0.5f)), 1.0f);
  EXPECT_FLOAT_EQ(sample_grid(bump, vec3(1.0f, 1.0f, 0.5f)), 4.0f);  // on the edge: linear
}

TEST(DistanceGrid, OutsideIsTheDistanceToTheBoxPlusTheBoundaryValue) {
  const DistanceGrid g = cell(vec3(0), {0.25f, 0.25f, 0.25f, 0.25f, 0.25f, 0.25f, 0.25f, 0.25f});
  // (3, 0.5, 0.5): nearest box point (1, 0.5, 0.5), 2 away.
  EXPECT_FLOAT_EQ(sample_grid(g, vec3(3, 0.5f, 0.5f)), 2.25f);
  // Beyond a corner: (2, 2, 2) -> (1, 1, 1), sqrt(3) away.
  EXPECT_FLOAT_EQ(sample_grid(g, vec3(2, 2, 2)), std::sqrt(3.0f) + 0.25f);
  // Below an edge: (-1, -1, 0.5) -> (0, 0, 0.5), sqrt(2) away.
  EXPECT_FLOAT_EQ(sample_grid(g, vec3(-1, -1, 0.5f)), std::sqrt(2.0f) + 0.25f);
  // The boundary value is the trilinear one at the nearest point, not a corner's.
  const DistanceGrid ramp = cell(vec3(0), {0, 1, 0, 1, 0, 1, 0, 1});  // value = x
  EXPECT_FLOAT_EQ(sample_grid(ramp, vec3(0.3f, 5.0f, 0.5f)), 4.0f + 0.3f);
}

TEST(DistanceGrid, SampledSphereInsideTheBoxWithinTrilinearError) {
  // r = 1 sampled every 0.1 over [-1.5, 1.5]^3. Trilinear error is at most h^2/8 times
  // the second derivative along each axis; |p| - r curves by 1/|p|, so at |p| >= 0.5 the
  // error is below 3 * 0.01 / 8 * 2 = 0.0075. At the samples it is the sample, exactly.
  const DistanceGrid g = sphere_grid(1.0f, 1.5f, 0.1f);
  ASSERT_TRUE(g.valid());
  ASSERT_EQ(g.size, glm::ivec3(31));
  for (int x = 0; x < 31; x += 3)
    for (int y = 0; y < 31; y += 5)
      for (int z = 0; z < 31; z += 7)
        ASSERT_NEAR(sample_grid(g, g.origin + vec3(x, y, z) * g.spacing), g.at(x, y, z), 1e-6f);
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-1.5f, 1.5f);
  float worst = 0;
  int checked = 0;
  for (int i = 0; i < 20000; ++i) {
    const vec3 p(u(rng), u(rng), u(rng));
    if (glm::length(p) < 0.5f) continue;
    worst = std::max(worst, std::fabs(sample_grid(g, p) - (glm::length(p) - 1.0f)));
    ++checked;
  }
  EXPECT_GT(checked, 15000);
  EXPECT_LT(worst, 0.0075f);
  EXPECT_GT(worst, 1e-4f);  // it does interpolate: a nearest-sample lookup errs by ~0.05
  // Near the surface (where rendering happens) much better than the bound.
  EXPECT_NEAR(sample_grid(g, vec3(0.0f, 0.0f, 1.0f)), 0.0f, 1e-6f);  // a sample
  EXPECT_NEAR(sample_grid(g, vec3(0.707f, 0.707f, 0.0f)), std::sqrt(2 * 0.707f * 0.707f) - 1.0f, 3e-3f);
}

TEST(DistanceGrid, SampledSphereOutsideTheBoxIsTheBoxDistancePlusTheBoundary) {
  // The box ends at 1.5, half a unit beyond the sphere.
  const DistanceGrid g = sphere_grid(1.0f, 1.5f, 0.1f);
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-6.0f, 6.0f);
  int outside = 0;
  for (int i = 0; i < 5000; ++i) {
    const vec3 p(u(rng), u(rng), u(rng));
    const vec3 q = glm::clamp(p, g.box_min(), g.box_max());
    if (q == p) continue;
    ++outside;
    const float d = sample_grid(g, p);
    ASSERT_NEAR(d, glm::length(p - q) + sample_grid(g, q), 1e-5f) << p.x << " " << p.y << " " << p.z;
    // A bound: never (beyond interpolation error at q) below the sphere's distance, since
    // |p - q| + d(q) >= d(p) for any distance d; and positive, since q is outside r = 1.
    ASSERT_GE(d, glm::length(p) - 1.0f - 2e-3f);
    ASSERT_GT(d, 0.0f);
  }
  EXPECT_GT(outside, 4000);
  // On an axis the box adds nothing: (4, 0, 0) -> (1.5, 0, 0), where the field is 0.5.
  EXPECT_NEAR(sample_grid(g, vec3(4, 0, 0)), 3.0f, 1e-5f);
}

TEST(DistanceGrid, ContinuousAcrossTheBoxFaces) {
  const DistanceGrid g = sphere_grid(1.0f, 1.5f, 0.1f);
  std::mt19937 rng(9);
  std::uniform_real_distribution<float> u(-1.5f, 1.5f);
  const float delta = 1e-3f;
  for (int i = 0; i < 3000; ++i) {
    vec3 on(u(rng), u(rng), u(rng));
    const int axis = i % 3;
    const float side = (i / 3) % 2 ? 1.5f : -1.5f;
    on[axis] = side;
    vec3 in = on, out = on;
    in[axis] -= std::copysign(delta, side);
    out[axis] += std::copysign(delta, side);
    const float a = sample_grid(g, in), b = sample_grid(g, on), c = sample_grid(g, out);
    // Steps of delta across the face change the field by at most about delta (1-Lipschitz
    // samples): no jump where the trilinear part hands over to the box distance.
    ASSERT_LE(std::fabs(a - b), 1.01f * delta + 1e-6f);
    ASSERT_LE(std::fabs(c - b), 1.0f * delta + 1e-6f);
    ASSERT_NEAR(c, b + delta, 1e-6f);  // outside, straight out of the face: box distance
  }
}

TEST(DistanceGrid, LipschitzInsideAndOutsideTheBox) {
  // Inside: samples of a distance field differ by at most their spacing, so the per-axis
  // slopes of the interpolant are at most 1; away from the centre's kink the gradient is
  // the sphere's, of length 1.
  const DistanceGrid g = sphere_grid(1.0f, 1.5f, 0.1f);
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(-3.0f, 3.0f), step(-0.05f, 0.05f);
  float inside = 0, outside = 0;
  auto in_box = [&](vec3 p) { return glm::clamp(p, g.box_min(), g.box_max()) == p; };
  for (int i = 0; i < 40000; ++i) {
    const vec3 a(u(rng), u(rng), u(rng));
    const vec3 b = a + vec3(step(rng), step(rng), step(rng));
    if (glm::length(a) < 0.5f || glm::length(b) < 0.5f || glm::length(a - b) < 1e-3f) continue;
    const float slope = std::fabs(sample_grid(g, a) - sample_grid(g, b)) / glm::length(a - b);
    (in_box(a) && in_box(b) ? inside : outside) = std::max(in_box(a) && in_box(b) ? inside : outside, slope);
  }
  EXPECT_LE(inside, 1.02f);
  EXPECT_GT(inside, 0.9f);
  // Outside, §3.9's |p - q| + field(q) grows by 1 away from a face and by the boundary
  // field's slope along it, at right angles: up to sqrt(2) where the sphere's gradient
  // lies in the face. So it may exceed the distance by up to that factor there, which is
  // why distance_grid's Lipschitz factor is sqrt(2) (scene/catalogue.cpp).
  EXPECT_GT(outside, 1.1f);
  EXPECT_LE(outside, std::sqrt(2.0f) + 0.01f);
}

}  // namespace
}  // namespace dfm::sdf
