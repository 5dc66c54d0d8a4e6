// The shared distance library, compiled as C++, against hand-worked values (§3.3-§3.6).
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "sdf/glsl.h"

namespace dfm::sdf::glsl {
namespace {

TEST(Sphere, ThesisExampleSection33) {
  // §3.3: r = 1.5, P = (6, 1, 0) gives sqrt(37) - 1.5 ~ 4.58; R = (-0.5, -0.5, 0) gives
  // sqrt(0.5) - 1.5 ~ -0.79.
  EXPECT_NEAR(sd_sphere(vec3(6, 1, 0), 1.5f), 4.5828f, 1e-4f);
  EXPECT_NEAR(sd_sphere(vec3(-0.5f, -0.5f, 0), 1.5f), -0.7929f, 1e-4f);
  EXPECT_NEAR(sd_sphere(vec3(0, 1.5f, 0), 1.5f), 0.0f, 1e-6f);
}

TEST(Plane, SignedDistanceToHesseNormalForm) {
  EXPECT_FLOAT_EQ(sd_plane(vec3(3, 4, 5), vec3(0, 1, 0), 1.0f), 3.0f);
  EXPECT_FLOAT_EQ(sd_plane(vec3(3, -4, 5), vec3(0, 1, 0), 1.0f), -5.0f);
  const vec3 n = glm::normalize(vec3(1, 1, 0));
  EXPECT_NEAR(sd_plane(vec3(1, 1, 7), n, 0.0f), std::sqrt(2.0f), 1e-6f);
}

TEST(BoxExact, FacesEdgesVertexAndInside) {
  const vec3 size(2, 2, 2);  // half extents 1
  EXPECT_FLOAT_EQ(sd_box_exact(vec3(3, 0, 0), size), 2.0f);                       // "right"
  EXPECT_NEAR(sd_box_exact(vec3(2, 2, 0), size), std::sqrt(2.0f), 1e-6f);         // edge E
  EXPECT_NEAR(sd_box_exact(vec3(-2, 2, -2), size), std::sqrt(3.0f), 1e-6f);       // vertex V
  EXPECT_FLOAT_EQ(sd_box_exact(vec3(0.5f, 0, 0), size), -0.5f);                   // inside
  EXPECT_FLOAT_EQ(sd_box_exact(vec3(0, 0, 0), size), -1.0f);
  EXPECT_FLOAT_EQ(sd_box_exact(vec3(0.2f, 0.9f, -0.1f), size), -0.1f);            // nearest the top
  EXPECT_FLOAT_EQ(sd_box_exact(vec3(0, 0, 5), vec3(1, 2, 4)), 3.0f);              // depth 4
}

TEST(BoxApprox, BoundedBetweenExactOverSqrt3AndExact) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-4, 4);
  const vec3 size(1.0f, 2.0f, 0.5f);
  int strictly_less = 0;
  for (int i = 0; i < 20000; ++i) {
    const vec3 p(u(rng), u(rng), u(rng));
    const float exact = sd_box_exact(p, size);
    const float approx = sd_box_approx(p, size);
    ASSERT_LE(approx, exact + 1e-5f) << p.x << "," << p.y << "," << p.z;
    if (exact > 0) {
      ASSERT_GE(approx, exact / std::sqrt(3.0f) - 1e-5f);
    } else {
      ASSERT_NEAR(approx, exact, 1e-5f);  // inside, both are the nearest face's distance
    }
    if (approx < exact - 1e-3f) ++strictly_less;
  }
  EXPECT_GT(strictly_less, 1000);  // the approximation really differs near edges and corners
  EXPECT_FLOAT_EQ(sd_box(vec3(2, 2, 2), vec3(2, 2, 2), 1.0f), std::sqrt(3.0f));
  EXPECT_FLOAT_EQ(sd_box(vec3(2, 2, 2), vec3(2, 2, 2), 0.0f), 1.0f);
}

TEST(Cylinder, CappedAtHalfHeight) {
  EXPECT_FLOAT_EQ(sd_cylinder(vec3(3, 0, 0), 1.0f, 2.0f), 2.0f);
  EXPECT_FLOAT_EQ(sd_cylinder(vec3(0, 3, 0), 1.0f, 2.0f), 2.0f);
  EXPECT_FLOAT_EQ(sd_cylinder(vec3(0, -3, 0), 1.0f, 2.0f), 2.0f);
  EXPECT_FLOAT_EQ(sd_cylinder(vec3(0, 0, 0), 1.0f, 2.0f), -1.0f);
  EXPECT_FLOAT_EQ(sd_cylinder(vec3(0, 0, 0.8f), 1.0f, 4.0f), -0.2f);
  // eq. 3.5 is a bound near the rim: max(1, 1) = 1 where the true distance is sqrt(2).
  EXPECT_FLOAT_EQ(sd_cylinder(vec3(2, 2, 0), 1.0f, 2.0f), 1.0f);
}

TEST(Cone, ApexAtOriginCapAtHeight) {
  const float s2 = std::sqrt(2.0f);
  // r = h = 1: theta = 45 degrees.
  EXPECT_NEAR(sd_cone(vec3(0, -1, 0), 1, 1), 1.0f, 1e-6f);   // below the apex
  EXPECT_NEAR(sd_cone(vec3(0, 2, 0), 1, 1), 1.0f, 1e-6f);    // above the cap
  EXPECT_NEAR(sd_cone(vec3(0.5f, 0.5f, 0), 1, 1), 0.0f, 1e-6f);  // on the slanted side
  EXPECT_NEAR(sd_cone(vec3(0, 0.8f, 0), 1, 1), -0.2f, 1e-6f);    // inside, nearest the cap
  EXPECT_NEAR(sd_cone(vec3(1.0f, 0.5f, 0), 1, 1), 0.5f / s2, 1e-6f);  // outside the side
  EXPECT_NEAR(sd_cone(vec3(0, 0.5f, 1.0f), 1, 1), 0.5f / s2, 1e-6f);  // symmetric in z
}

TEST(Torus, TwoCircles) {
  EXPECT_FLOAT_EQ(sd_torus(vec3(2, 0, 0), 2.0f, 0.5f), -0.5f);
  EXPECT_FLOAT_EQ(sd_torus(vec3(0, 0, 0), 2.0f, 0.5f), 1.5f);
  EXPECT_FLOAT_EQ(sd_torus(vec3(0, 1, -2), 2.0f, 0.5f), 0.5f);
  EXPECT_FLOAT_EQ(sd_torus(vec3(3.5f, 0, 0), 2.0f, 0.5f), 1.0f);
}

TEST(Operators, MinMaxAndLeafCarried) {
  const vec2 a(1.0f, 0.0f), b(-0.5f, 1.0f);
  EXPECT_EQ(op_union(a, b), b);
  EXPECT_EQ(op_intersection(a, b), a);
  EXPECT_EQ(op_difference(a, b), vec2(1.0f, 0.0f));           // max(1, 0.5) = 1 from a
  EXPECT_EQ(op_difference(vec2(0.2f, 0), b), vec2(0.5f, 1));  // max(0.2, 0.5): b's cut face
  EXPECT_EQ(op_union(a, vec2(1.0f, 3.0f)), a);                // ties keep the first operand
}

TEST(Transforms, ScaleCorrectsDistance) {
  // eq. 3.11 example: unit circle scaled by 2; Q = (3, 0) is 1 away from the boundary.
  const vec3 q = tr_scale_point(vec3(3, 0, 0), vec3(0.5f));
  EXPECT_FLOAT_EQ(tr_scale_distance(vec2(sd_sphere(q, 1.0f), 0), 2.0f).x, 1.0f);
  // Identity rows.
  const vec3 p = tr_rigid_inverse(vec3(1, 2, 3), vec4(1, 0, 0, -1), vec4(0, 1, 0, 0), vec4(0, 0, 1, 0));
  EXPECT_EQ(p, vec3(0, 2, 3));
}

}  // namespace
}  // namespace dfm::sdf::glsl
