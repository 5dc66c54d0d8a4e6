// Camera framing (scene/camera.h frame_ball, FrameSelection): what framing means, checked
// through the same view and projection matrices the overlays are drawn with. A framed ball
// lies wholly inside the view and in front of the eye, fills the narrower side of the view
// up to the margin (not framed from absurdly far), and the camera looks at its centre
// along its old direction.
#include "scene/camera.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace dfm::scene {
namespace {

struct Fit {
  float max_ndc_x = 0.0f;  // largest |x|, |y| in normalized device coordinates over the ball
  float max_ndc_y = 0.0f;
  float min_depth = std::numeric_limits<float>::infinity();  // nearest camera-space depth
};

// Projects points spread over the ball's surface (a Fibonacci sphere) and its centre.
Fit project_ball(const Camera& c, glm::vec3 center, float radius, float aspect) {
  const glm::mat4 m = projection_matrix(c, aspect) * view_matrix(c);
  Fit f;
  constexpr int kPoints = 4000;
  for (int i = 0; i < kPoints; ++i) {
    const float y = 1.0f - 2.0f * (float(i) + 0.5f) / float(kPoints);
    const float r = std::sqrt(1.0f - y * y);
    const float phi = float(i) * 2.39996323f;
    const glm::vec3 p = center + radius * glm::vec3(r * std::cos(phi), y, r * std::sin(phi));
    const glm::vec4 clip = m * glm::vec4(p, 1.0f);
    f.max_ndc_x = std::max(f.max_ndc_x, std::fabs(clip.x / clip.w));
    f.max_ndc_y = std::max(f.max_ndc_y, std::fabs(clip.y / clip.w));
    f.min_depth = std::min(f.min_depth, camera_space_depth(c, p));
  }
  return f;
}

glm::vec2 ndc_of(const Camera& c, glm::vec3 p, float aspect) {
  const glm::vec4 clip = projection_matrix(c, aspect) * view_matrix(c) * glm::vec4(p, 1.0f);
  return glm::vec2(clip) / clip.w;
}

Camera perspective(float fov) {
  Camera c;
  c.eye = {3, 4, 9};
  c.target = {0, 0.5f, 0};
  c.fov_y_degrees = fov;
  return c;
}

Camera orthographic() {
  Camera c;
  c.eye = {0, 1, 30};
  c.target = {0, 1, 0};
  c.projection = Projection::kOrthographic;
  c.ortho_height = 8.0f;
  return c;
}

void expect_framed(const Camera& before, const Camera& c, glm::vec3 center, float radius,
                   float aspect) {
  SCOPED_TRACE(testing::Message() << "fov " << before.fov_y_degrees << " aspect " << aspect
                                  << " radius " << radius);
  EXPECT_EQ(c.target, center);
  // Looks where it looked: only the distance changed.
  EXPECT_GT(glm::dot(camera_basis(c).forward, camera_basis(before).forward), 0.99999f);
  EXPECT_EQ(c.up, before.up);
  EXPECT_EQ(c.fov_y_degrees, before.fov_y_degrees);
  EXPECT_EQ(c.projection, before.projection);
  const glm::vec2 mid = ndc_of(c, center, aspect);
  EXPECT_NEAR(mid.x, 0.0f, 1e-4f);
  EXPECT_NEAR(mid.y, 0.0f, 1e-4f);
  const Fit f = project_ball(c, center, radius, aspect);
  EXPECT_GT(f.min_depth, c.near_plane);  // wholly in front of the eye
  EXPECT_LE(f.max_ndc_x, 1.0f / kFrameMargin + 1e-3f);  // inside the view, with the margin
  EXPECT_LE(f.max_ndc_y, 1.0f / kFrameMargin + 1e-3f);
  // The narrower side is filled up to the margin: framing is not just "far away". (Unless
  // a very wide angle would bring the eye within the near plane of the ball: then it stays
  // just beyond, and the ball is smaller.)
  const bool held_off = glm::length(c.eye - center) <= radius + 2.0f * c.near_plane + 1e-5f;
  if (!held_off) {
    EXPECT_GE(std::max(f.max_ndc_x, f.max_ndc_y), 1.0f / kFrameMargin - 0.01f);
  }
}

TEST(CameraFramingTest, PerspectiveBallFitsAtEveryFieldOfViewAndAspect) {
  const glm::vec3 center(1.5f, -0.5f, 2.0f);
  for (float fov : {20.0f, 45.0f, 90.0f, 120.0f}) {
    for (float aspect : {0.4f, 1.0f, 16.0f / 9.0f}) {
      for (float radius : {0.3f, 1.0f, 40.0f}) {
        const Camera before = perspective(fov);
        expect_framed(before, frame_ball(before, center, radius, aspect), center, radius, aspect);
      }
    }
  }
}

TEST(CameraFramingTest, AtAVeryWideAngleTheBallStaysBeyondTheNearPlane) {
  const Camera before = perspective(178.0f);
  const Camera c = frame_ball(before, glm::vec3(0), kMinFrameRadius, 1.0f);
  const Fit f = project_ball(c, glm::vec3(0), kMinFrameRadius, 1.0f);
  EXPECT_GT(f.min_depth, c.near_plane);
  EXPECT_LE(std::max(f.max_ndc_x, f.max_ndc_y), 1.0f / kFrameMargin + 1e-3f);
}

TEST(CameraFramingTest, OrthographicBallFitsAndTheEyeStaysOutsideIt) {
  const glm::vec3 center(-2.0f, 3.0f, 0.5f);
  for (float aspect : {0.5f, 1.0f, 2.0f}) {
    for (float radius : {0.5f, 3.0f, 100.0f}) {
      const Camera before = orthographic();
      const Camera c = frame_ball(before, center, radius, aspect);
      expect_framed(before, c, center, radius, aspect);
      if (radius < 10.0f) {  // room enough: the eye keeps its distance (30) to the target
        EXPECT_NEAR(glm::length(c.target - c.eye), 30.0f, 1e-3f);
      }
    }
  }
}

TEST(CameraFramingTest, SmallerBallsAreFramedCloser) {
  const Camera before = perspective(45.0f);
  const Camera near = frame_ball(before, glm::vec3(0), 0.5f, 1.0f);
  const Camera far = frame_ball(before, glm::vec3(0), 5.0f, 1.0f);
  EXPECT_LT(glm::length(near.eye), glm::length(far.eye));
  const Camera o = orthographic();
  EXPECT_LT(frame_ball(o, glm::vec3(0), 0.5f, 1.0f).ortho_height,
            frame_ball(o, glm::vec3(0), 5.0f, 1.0f).ortho_height);
}

TEST(CameraFramingTest, DegenerateBoundsFrameASmallBallAboutTheCentre) {
  const glm::vec3 center(0.0f, 1.0f, -3.0f);
  const float nan = std::nanf("");
  const float inf = std::numeric_limits<float>::infinity();
  for (const Camera& before : {perspective(45.0f), orthographic()}) {
    for (float radius : {0.0f, -2.0f, 1e-7f, nan, inf}) {
      const Camera c = frame_ball(before, center, radius, 1.0f);
      expect_framed(before, c, center, kMinFrameRadius, 1.0f);
      EXPECT_TRUE(std::isfinite(c.eye.x) && std::isfinite(c.eye.y) && std::isfinite(c.eye.z));
      EXPECT_TRUE(std::isfinite(c.ortho_height));
    }
    for (float aspect : {0.0f, -1.0f, nan}) {  // treated as square
      expect_framed(before, frame_ball(before, center, 1.0f, aspect), center, 1.0f, 1.0f);
    }
  }
}

TEST(CameraFramingTest, NonFiniteCentreLeavesTheCameraUnchanged) {
  const Camera before = perspective(45.0f);
  const Camera c = frame_ball(before, glm::vec3(std::nanf(""), 0.0f, 0.0f), 1.0f, 1.0f);
  EXPECT_EQ(c.eye, before.eye);
  EXPECT_EQ(c.target, before.target);
  const Camera o = frame_ball(orthographic(), glm::vec3(0.0f, std::numeric_limits<float>::infinity(), 0.0f), 1.0f, 1.0f);
  EXPECT_EQ(o.eye, orthographic().eye);
  EXPECT_EQ(o.ortho_height, orthographic().ortho_height);
}

}  // namespace
}  // namespace dfm::scene
