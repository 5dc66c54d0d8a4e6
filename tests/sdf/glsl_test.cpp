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

TEST(Transforms, RigidRotatesAboutTheObjectsCentreThenMoves) {
  // An object turned 90 degrees about z, then moved to (5, 0, 0): its local +x points
  // along world +y. The slots hold q^-1: a turn of -90 degrees about z.
  const float h = std::sqrt(0.5f);
  const vec4 q_inverse(0, 0, -h, h);
  const vec3 local = tr_rigid(vec3(5, 2, 0), q_inverse, vec3(5, 0, 0));
  EXPECT_NEAR(local.x, 2.0f, 1e-6f);
  EXPECT_NEAR(local.y, 0.0f, 1e-6f);
  EXPECT_NEAR(local.z, 0.0f, 1e-6f);
  EXPECT_EQ(tr_translate(vec3(5, 2, 0), vec3(5, 0, 0)), vec3(0, 2, 0));
}

TEST(Capsule, SegmentAlongY) {
  EXPECT_FLOAT_EQ(sd_capsule(vec3(0, 3, 0), 0.5f, 2.0f), 1.5f);   // beyond the end cap
  EXPECT_FLOAT_EQ(sd_capsule(vec3(2, 0.5f, 0), 0.5f, 2.0f), 1.5f);  // beside the segment
  EXPECT_FLOAT_EQ(sd_capsule(vec3(0, 0, 0), 0.5f, 2.0f), -0.5f);
  EXPECT_NEAR(sd_capsule(vec3(1, 2, 0), 0.5f, 2.0f), std::sqrt(2.0f) - 0.5f, 1e-6f);
}

TEST(RoundedBox, ExactBoxShrunkThenDilated) {
  // size 2, radius 0.25: faces stay where the box's are, corners are rounded.
  EXPECT_FLOAT_EQ(sd_rounded_box(vec3(3, 0, 0), vec3(2), 0.25f), 2.0f);
  EXPECT_FLOAT_EQ(sd_rounded_box(vec3(0, 0, 0), vec3(2), 0.25f), -1.0f);
  EXPECT_NEAR(sd_rounded_box(vec3(1), vec3(2), 0.25f), (std::sqrt(3.0f) * 0.25f) - 0.25f, 1e-6f);
  EXPECT_NEAR(sd_rounded_box(vec3(2), vec3(2), 0.25f), std::sqrt(3.0f) * 1.25f - 0.25f, 1e-6f);
  EXPECT_FLOAT_EQ(sd_rounded_box(vec3(2, 0.2f, 0), vec3(2), 0.0f), sd_box_exact(vec3(2, 0.2f, 0), vec3(2)));
}

TEST(Ellipsoid, ExactOnTheSurfaceAndAlongTheShortAxisNeverAbove) {
  const vec3 r(2.0f, 0.5f, 1.0f);
  EXPECT_NEAR(sd_ellipsoid(vec3(2, 0, 0), r), 0.0f, 1e-6f);
  EXPECT_NEAR(sd_ellipsoid(vec3(0, 0.5f, 0), r), 0.0f, 1e-6f);
  EXPECT_NEAR(sd_ellipsoid(vec3(0, 1.5f, 0), r), 1.0f, 1e-6f);  // along the shortest axis
  EXPECT_NEAR(sd_ellipsoid(vec3(0, 0, 0), r), -0.5f, 1e-6f);
  // Never above the true distance: compare with the nearest of dense surface samples.
  std::mt19937 rng(9);
  std::uniform_real_distribution<float> u(-4, 4);
  std::vector<vec3> surface;
  for (int i = 0; i <= 200; ++i)
    for (int j = 0; j <= 100; ++j) {
      const float th = 3.14159265f * float(j) / 100.0f, ph = 2.0f * 3.14159265f * float(i) / 200.0f;
      surface.push_back(r * vec3(std::sin(th) * std::cos(ph), std::cos(th), std::sin(th) * std::sin(ph)));
    }
  for (int n = 0; n < 300; ++n) {
    const vec3 p(u(rng), u(rng), u(rng));
    float nearest = 1e9f;
    for (const vec3& s : surface) nearest = std::min(nearest, length(p - s));
    const float d = sd_ellipsoid(p, r);
    if (d > 0) {
      ASSERT_LE(d, nearest + 1e-4f);
    } else {
      ASSERT_GE(d, -nearest - 1e-4f);
    }
  }
}

TEST(HexPrism, ApothemAndCircumradius) {
  // Side faces face +-z (apothem 1); vertices point along +-x at 2/sqrt(3).
  EXPECT_NEAR(sd_hex_prism(vec3(0, 0, 2), 1.0f, 1.0f), 1.0f, 1e-6f);
  EXPECT_NEAR(sd_hex_prism(vec3(2, 0, 0), 1.0f, 1.0f), 2.0f - 2.0f / std::sqrt(3.0f), 1e-5f);
  EXPECT_NEAR(sd_hex_prism(vec3(0, 2, 0), 1.0f, 1.0f), 1.5f, 1e-6f);
  EXPECT_NEAR(sd_hex_prism(vec3(0, 0, 0), 1.0f, 1.0f), -0.5f, 1e-6f);  // nearest the caps
  EXPECT_NEAR(sd_hex_prism(vec3(0, 0, 0), 0.25f, 4.0f), -0.25f, 1e-6f);  // nearest a side
  // Sixfold symmetry about y.
  const float a = 3.14159265f / 3.0f;
  const vec3 p(0.3f, 0.1f, 1.7f), r(std::cos(a) * p.x + std::sin(a) * p.z, p.y, -std::sin(a) * p.x + std::cos(a) * p.z);
  EXPECT_NEAR(sd_hex_prism(p, 1.0f, 1.0f), sd_hex_prism(r, 1.0f, 1.0f), 1e-5f);
}

TEST(Repeat, FoldsIntoTheCentredCell) {
  EXPECT_NEAR(tr_repeat(vec3(2.6f, 0, 0), vec3(1, 0, 0)).x, -0.4f, 1e-6f);
  EXPECT_NEAR(tr_repeat(vec3(-2.6f, 7, 0), vec3(1, 0, 0)).x, 0.4f, 1e-6f);
  EXPECT_EQ(tr_repeat(vec3(-2.6f, 7, 0), vec3(1, 0, 0)).y, 7.0f);  // period 0: untouched
  // An infinite grid of spheres (Fig. 3.24b): every lattice point is a centre.
  for (vec3 c : {vec3(0), vec3(4, 0, -8), vec3(-12, 4, 400)})
    EXPECT_NEAR(sd_sphere(tr_repeat(c + vec3(0.5f, 0, 0), vec3(4)), 1.0f), -0.5f, 1e-4f);
}

TEST(RepeatFinite, CountCopiesThenTheNearest) {
  // 3 copies along x spaced 2: cells centred at -2, 0, 2.
  const vec3 period(2, 1, 1), count(3, 1, 1);
  EXPECT_NEAR(tr_repeat_finite(vec3(2.3f, 0, 0), period, count).x, 0.3f, 1e-6f);
  EXPECT_NEAR(tr_repeat_finite(vec3(-1.8f, 0, 0), period, count).x, 0.2f, 1e-6f);
  EXPECT_NEAR(tr_repeat_finite(vec3(9.0f, 0, 0), period, count).x, 7.0f, 1e-6f);  // past the last
  EXPECT_NEAR(tr_repeat_finite(vec3(0, 5.5f, 0), period, count).y, 5.5f, 1e-6f);   // count 1
  // An even count is centred too: 2 copies at -1 and 1.
  EXPECT_NEAR(tr_repeat_finite(vec3(1.2f, 0, 0), period, vec3(2, 1, 1)).x, 0.2f, 1e-6f);
  EXPECT_NEAR(tr_repeat_finite(vec3(-0.9f, 0, 0), period, vec3(2, 1, 1)).x, 0.1f, 1e-6f);
}

TEST(Mirror, AbsPerFlaggedAxis) {
  EXPECT_EQ(tr_mirror(vec3(-1, -2, -3), vec3(1, 0, 1)), vec3(1, -2, 3));
  EXPECT_EQ(tr_mirror(vec3(-1, -2, -3), vec3(0, 0, 0)), vec3(-1, -2, -3));
}

TEST(SmoothOperators, SharpFarFromTheSeamFilletedNearIt) {
  const float k = 0.5f;
  // |a - b| >= k: exactly the sharp operator.
  EXPECT_EQ(op_smooth_union(vec2(1, 0), vec2(2, 1), k), vec2(1, 0));
  EXPECT_EQ(op_smooth_intersection(vec2(1, 0), vec2(2, 1), k), vec2(2, 1));
  // a == b: the fillet lowers the union by k/4 and raises the intersection by k/4.
  EXPECT_FLOAT_EQ(op_smooth_union(vec2(1, 0), vec2(1, 1), k).x, 1.0f - 0.125f);
  EXPECT_FLOAT_EQ(op_smooth_intersection(vec2(1, 0), vec2(1, 1), k).x, 1.0f + 0.125f);
  EXPECT_FLOAT_EQ(op_smooth_difference(vec2(1, 0), vec2(-1, 1), k).x, 1.0f + 0.125f);
  // Never above the sharp union, never below the sharp intersection.
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-2, 2);
  for (int i = 0; i < 1000; ++i) {
    const vec2 a(u(rng), 0), b(u(rng), 1);
    ASSERT_LE(op_smooth_union(a, b, k).x, std::min(a.x, b.x));
    ASSERT_GE(op_smooth_union(a, b, k).x, std::min(a.x, b.x) - 0.25f * k);
    ASSERT_GE(op_smooth_intersection(a, b, k).x, std::max(a.x, b.x));
  }
}

TEST(ChamferOperators, BevelAtTheSeam) {
  const float r = 0.4f, s = std::sqrt(0.5f);
  EXPECT_EQ(op_chamfer_union(vec2(1, 0), vec2(3, 1), r), vec2(1, 0));   // far from the seam
  EXPECT_NEAR(op_chamfer_union(vec2(0.1f, 0), vec2(0.1f, 1), r).x, (0.2f - r) * s, 1e-6f);
  EXPECT_NEAR(op_chamfer_intersection(vec2(-0.1f, 0), vec2(-0.1f, 1), r).x, (r - 0.2f) * s, 1e-6f);
  EXPECT_NEAR(op_chamfer_difference(vec2(-0.1f, 0), vec2(0.1f, 1), r).x, (r - 0.2f) * s, 1e-6f);
}

TEST(Morphological, DilateErodeAndShell) {
  // §3.7.5: a unit cube dilated by 1/4 keeps its faces 1/4 further out.
  EXPECT_FLOAT_EQ(op_dilate(vec2(sd_box_exact(vec3(1, 0, 0), vec3(1)), 0), 0.25f).x, 0.25f);
  EXPECT_FLOAT_EQ(op_dilate(vec2(0.5f, 3), -0.25f).x, 0.75f);
  EXPECT_EQ(op_dilate(vec2(0.5f, 3), -0.25f).y, 3.0f);
  EXPECT_FLOAT_EQ(op_shell(vec2(-0.3f, 0), 0.2f).x, 0.2f);
  EXPECT_FLOAT_EQ(op_shell(vec2(0.05f, 0), 0.2f).x, -0.05f);
}


// ---- issue 5: the rest of chapter 3 ----

TEST(HalfSpace, SignedDistanceToAnAxisPlane) {
  const vec3 p(1, 2, 3);
  EXPECT_FLOAT_EQ(sd_half_space(p, 1.0f, 0.5f, 0.0f), 1.5f);    // below y = 0.5 is solid
  EXPECT_FLOAT_EQ(sd_half_space(p, 1.0f, 0.5f, 1.0f), -1.5f);   // flipped: above is solid
  EXPECT_FLOAT_EQ(sd_half_space(p, 0.0f, -1.0f, 0.0f), 2.0f);
  EXPECT_FLOAT_EQ(sd_half_space(p, 2.0f, 3.5f, 0.0f), -0.5f);   // inside, 0.5 from the plane
}

TEST(Twist, Equation320RotatesXzByRateTimesY) {
  const float half_pi = 1.5707963f;
  // y = 0: no rotation; y = pi/2 at rate 1: a quarter turn, (x, z) -> (-z, x).
  EXPECT_EQ(tr_twist(vec3(1, 0, 2), 1.0f), vec3(1, 0, 2));
  const vec3 q = tr_twist(vec3(0, half_pi, 1), 1.0f);
  EXPECT_NEAR(q.x, -1.0f, 1e-6f);
  EXPECT_FLOAT_EQ(q.y, half_pi);
  EXPECT_NEAR(q.z, 0.0f, 1e-6f);
  // A slab 2 wide (x) and 0.2 thin (z), twisted: a quarter turn up it is 2 wide along z.
  const vec3 slab(2, 10, 0.2f);
  EXPECT_NEAR(sd_box_exact(tr_twist(vec3(0, half_pi, 1), 1.0f), slab), 0.0f, 1e-6f);
  EXPECT_NEAR(sd_box_exact(tr_twist(vec3(1, half_pi, 0), 1.0f), slab), 0.9f, 1e-6f);
  EXPECT_NEAR(sd_box_exact(tr_twist(vec3(1, 0, 0), 1.0f), slab), 0.0f, 1e-6f);
  // Radii about the axis are kept.
  const vec3 r = tr_twist(vec3(0.3f, 2.7f, -1.1f), 3.0f);
  EXPECT_NEAR(length(vec2(r.x, r.z)), length(vec2(0.3f, -1.1f)), 1e-6f);
}

TEST(Bend, RotatesXyByRateTimesX) {
  const float half_pi = 1.5707963f;
  const vec3 q = tr_bend(vec3(half_pi, 0, 0.5f), 1.0f);
  EXPECT_NEAR(q.x, 0.0f, 1e-6f);
  EXPECT_NEAR(q.y, half_pi, 1e-6f);
  EXPECT_FLOAT_EQ(q.z, 0.5f);
  EXPECT_EQ(tr_bend(vec3(0, 1, 2), 5.0f), vec3(0, 1, 2));  // x = 0 stays
  // The bend keeps distances from the z axis, like the twist those from y.
  const vec3 r = tr_bend(vec3(0.8f, -0.4f, 3.0f), -2.0f);
  EXPECT_NEAR(length(vec2(r.x, r.y)), length(vec2(0.8f, -0.4f)), 1e-6f);
}

TEST(Hyperize, SquaresTheGroundPlaneAboutTheCentre) {
  const vec3 o(0.0f);
  // n = 2 is the identity.
  const vec3 p(0.7f, -1.3f, 0.4f);
  const vec3 same = tr_hyperize(p, o, 1.0f, 2.0f);
  EXPECT_NEAR(same.x, p.x, 1e-6f);
  EXPECT_NEAR(same.y, p.y, 1e-6f);
  EXPECT_NEAR(same.z, p.z, 1e-6f);
  // n = 4 about y: (1, y, 1) has L4 radius 2^(1/4), so it moves to 2^(1/4) / sqrt(2).
  const float s = std::pow(2.0f, 0.25f) / std::sqrt(2.0f);
  const vec3 q = tr_hyperize(vec3(1, 5, 1), o, 1.0f, 4.0f);
  EXPECT_NEAR(q.x, s, 1e-6f);
  EXPECT_FLOAT_EQ(q.y, 5.0f);
  EXPECT_NEAR(q.z, s, 1e-6f);
  // On the axes nothing moves.
  EXPECT_EQ(tr_hyperize(vec3(3, 2, 0), o, 1.0f, 4.0f), vec3(3, 2, 0));
  // A unit torus hyperized: the ring is the L4 unit circle, so its diagonal point
  // (2^-1/4, 0, 2^-1/4) lies on the ring's axis, inner_radius deep inside.
  const float c = std::pow(2.0f, -0.25f);
  EXPECT_NEAR(sd_torus(tr_hyperize(vec3(c, 0, c), o, 1.0f, 4.0f), 1.0f, 0.2f), -0.2f, 1e-5f);
  // The axis and the centre: about z through (1, 1, 0), the x-y plane is squared.
  const vec3 r = tr_hyperize(vec3(2, 2, 7), vec3(1, 1, 0), 2.0f, 4.0f);
  EXPECT_NEAR(r.x, 1.0f + s, 1e-6f);
  EXPECT_NEAR(r.y, 1.0f + s, 1e-6f);
  EXPECT_FLOAT_EQ(r.z, 7.0f);
  // Large exponents stay finite far away (the norm is scaled by the largest component).
  const vec3 far = tr_hyperize(vec3(1e4f, 0, 1e4f), o, 1.0f, 32.0f);
  EXPECT_NEAR(far.x, 1e4f * std::pow(2.0f, 1.0f / 32.0f) / std::sqrt(2.0f), 1.0f);
  EXPECT_EQ(tr_hyperize(vec3(0, 3, 0), o, 1.0f, 4.0f), vec3(0, 3, 0));  // on the axis
}

TEST(Morph, Equation318WeightedMeanAndTheHeaviestLeaf) {
  // alpha = 0.25: 0.25 * 1 + 0.75 * 3 = 2.5; the second operand weighs more.
  EXPECT_EQ(op_morph(vec2(1, 0), vec2(3, 1), vec2(0), vec4(0.25f, 0.75f, 0, 1)), vec2(2.5f, 1));
  EXPECT_EQ(op_morph(vec2(1, 0), vec2(3, 1), vec2(0), vec4(1, 0, 0, 0)), vec2(1, 0));  // alpha = 1: A
  // Three operands.
  const vec2 m = op_morph(vec2(-1, 4), vec2(2, 5), vec2(5, 6), vec4(0.5f, 0.25f, 0.25f, 0));
  EXPECT_FLOAT_EQ(m.x, -0.5f + 0.5f + 1.25f);
  EXPECT_EQ(m.y, 4.0f);
  EXPECT_EQ(op_morph(vec2(-1, 4), vec2(2, 5), vec2(5, 6), vec4(0.2f, 0.2f, 0.6f, 2)).y, 6.0f);
}

TEST(Blend, Equation319SmoothstepOfTheDistanceToTheCentre) {
  const vec2 a(2, 0), b(-1, 1);
  const vec3 c(1, 1, 1);
  EXPECT_EQ(op_blend(a, b, c, c, 2.0f), b);                        // at the centre: B
  EXPECT_EQ(op_blend(a, b, c + vec3(0, 2, 0), c, 2.0f), a);        // from k on: A
  EXPECT_EQ(op_blend(a, b, c + vec3(0, 0, 5), c, 2.0f), a);
  // Halfway, smoothstep is 1/2: 0.5 * 2 + 0.5 * -1, with A's leaf.
  EXPECT_EQ(op_blend(a, b, c + vec3(1, 0, 0), c, 2.0f), vec2(0.5f, 0));
  // A quarter of the way: smoothstep(0.25) = 0.15625.
  EXPECT_NEAR(op_blend(a, b, c + vec3(0, 0.5f, 0), c, 2.0f).x, 0.15625f * 2 - 0.84375f, 1e-6f);
  EXPECT_EQ(op_blend(a, b, c + vec3(0, 0.5f, 0), c, 2.0f).y, 1.0f);
}

TEST(Noise, LatticeValuesAreTheHashOfTheirCoordinates) {
  // lowbias32 maps 0 to 0 and 1 to 0x688990c0 (worked out from the constants).
  EXPECT_EQ(noise_hash(0u), 0u);
  EXPECT_EQ(noise_hash(1u), 0x688990c0u);
  // Lattice point (0, 0, 0) of octave 0 hashes to 0: the value -1.
  EXPECT_EQ(noise_lattice(0, 0, 0, 0), -1.0f);
  EXPECT_EQ(noise_value(vec3(0.0f), 0), -1.0f);
  EXPECT_EQ(noise_fbm(vec3(0.0f), 1), -1.0f);
  // Other points and octaves (values from the same hash, computed independently).
  EXPECT_FLOAT_EQ(noise_lattice(1, 0, 0, 0), 0.38228929f);
  EXPECT_FLOAT_EQ(noise_lattice(0, 0, 0, 1), -0.009672999f);
  EXPECT_FLOAT_EQ(noise_lattice(-1, 2, 3, 0), -0.76706314f);
  EXPECT_FLOAT_EQ(noise_value(vec3(1, 0, 0), 0), 0.38228929f);   // at lattice points
  EXPECT_FLOAT_EQ(noise_value(vec3(-1, 2, 3), 0), -0.76706314f);  // negative coordinates
  // Halfway between (0,0,0) and (1,0,0) the fade is 1/2.
  EXPECT_FLOAT_EQ(noise_value(vec3(0.5f, 0, 0), 0), 0.5f * (-1.0f + 0.38228929f));
  // Two octaves at the origin: (v0 + 0.5 v1) / 1.5 with v1 from octave 1.
  EXPECT_FLOAT_EQ(noise_fbm(vec3(0.0f), 2), (-1.0f + 0.5f * -0.009672999f) / 1.5f);
}

TEST(Noise, FbmStaysInRangeAndWithinItsGradientBound) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-20, 20), e(-1, 1);
  const float g = 3.0f * std::sqrt(3.0f);  // value noise's gradient bound (operators.glsl)
  float worst = 0;
  for (int i = 0; i < 20000; ++i) {
    const vec3 p(u(rng), u(rng), u(rng));
    const vec3 q = p + 1e-3f * vec3(e(rng), e(rng), e(rng));
    const float a = noise_fbm(p, 4), b = noise_fbm(q, 4);
    ASSERT_GE(a, -1.0f);
    ASSERT_LE(a, 1.0f);
    // Four octaves: at most g * 4 / 1.875 per unit.
    const float ratio = std::fabs(a - b) / length(p - q);
    ASSERT_LE(ratio, g * 4.0f / 1.875f * 1.01f);
    worst = std::max(worst, ratio);
  }
  EXPECT_GT(worst, 1.0f);  // and it is not flat
  // Deterministic: the same point gives the same value.
  EXPECT_EQ(noise_fbm(vec3(1.3f, -2.7f, 9.1f), 5), noise_fbm(vec3(1.3f, -2.7f, 9.1f), 5));
}

TEST(Displace, AddsAmplitudeTimesFbm) {
  // At the origin fBm of one octave is -1: 1 + 0.5 * -1.
  EXPECT_EQ(op_displace(vec2(1, 2), vec3(0), 0.5f, 1.0f, 1.0f), vec2(0.5f, 2));
  // Frequency scales the point: at (0.5, 0, 0) with frequency 2 the noise reads (1, 0, 0).
  EXPECT_FLOAT_EQ(op_displace(vec2(1, 2), vec3(0.5f, 0, 0), 0.5f, 2.0f, 1.0f).x, 1.0f + 0.5f * 0.38228929f);
}

}  // namespace
}  // namespace dfm::sdf::glsl
