// Manipulator math (§5.7) and overlay geometry, without GL: cursor rays from pixels as the
// shader makes them, projected back with the overlay's matrices.
#include "scene/manipulator.h"

#include <gtest/gtest.h>

#include <random>
#include <set>

#include <glm/gtc/matrix_transform.hpp>

#include "scene_test_util.h"

namespace dfm::scene {
namespace {

constexpr int kW = 640, kH = 480;

glm::vec2 project(const Camera& camera, glm::vec3 p) {
  const glm::vec4 clip = projection_matrix(camera, float(kW) / float(kH)) * view_matrix(camera) *
                         glm::vec4(p, 1.0f);
  const glm::vec2 ndc = glm::vec2(clip) / clip.w;
  // Pixel centres: pixel_ray(x, y) goes through (x + 0.5, y + 0.5).
  return {(ndc.x * 0.5f + 0.5f) * float(kW) - 0.5f, (0.5f - ndc.y * 0.5f) * float(kH) - 0.5f};
}

Camera random_camera(std::mt19937& rng, glm::vec3 look_at) {
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  Camera c;
  glm::vec3 dir;
  do dir = {u(rng), u(rng), u(rng)}; while (glm::length(dir) < 0.3f || std::abs(glm::normalize(dir).y) > 0.95f);
  c.eye = look_at + glm::normalize(dir) * (4.0f + 6.0f * (u(rng) + 1.0f));
  c.target = look_at + glm::vec3(u(rng), u(rng), u(rng)) * 0.5f;
  c.fov_y_degrees = 30.0f + 30.0f * (u(rng) + 1.0f);
  if (u(rng) > 0.6f) {
    c.projection = Projection::kOrthographic;
    c.ortho_height = 4.0f + 4.0f * (u(rng) + 1.0f);
  }
  return c;
}

// §5.7.1: grab an arrow anywhere along it, move the cursor to where the arrow's line passes
// elsewhere on screen: the grabbed point, moved by the resulting translation, projects under
// the cursor within one pixel.
TEST(ManipulatorTest, TranslationKeepsTheGrabbedPointUnderTheCursor) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  int checked = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const glm::vec3 center(u(rng) * 3, u(rng) * 2, u(rng) * 3);
    const Camera cam = random_camera(rng, center);
    const Handle h = Handle(1 + trial % 3);
    const glm::vec3 axis = handle_axis(h);
    const float size = manipulator_size(cam, center, kH);
    const glm::vec3 grabbed = center + axis * (size * (0.3f + 0.5f * (u(rng) + 1.0f) * 0.5f));
    const glm::vec2 grab_px = project(cam, grabbed);
    const glm::vec2 axis_px = project(cam, center + axis * size) - project(cam, center);
    if (glm::length(axis_px) < 20.0f) continue;  // arrow seen end-on: not draggable
    const auto s0 = closest_on_axis(pixel_ray(cam, grab_px.x, grab_px.y, kW, kH), center, axis);
    ASSERT_TRUE(s0);
    // Somewhere else on the arrow's line on screen.
    const glm::vec3 target = grabbed + axis * (size * 1.5f * u(rng));
    const glm::vec2 cursor = project(cam, target);
    if (camera_space_depth(cam, target) < cam.near_plane * 4) continue;
    const auto s1 = closest_on_axis(pixel_ray(cam, cursor.x, cursor.y, kW, kH), center, axis);
    ASSERT_TRUE(s1);
    const glm::vec3 moved = grabbed + axis * (*s1 - *s0);  // the translation the drag applies
    EXPECT_LT(glm::length(project(cam, moved) - cursor), 1.0f) << "trial " << trial;
    ++checked;
  }
  EXPECT_GT(checked, 200);
}

// §5.7.2: the angle between grab and cursor points on the wheel's plane.
TEST(ManipulatorTest, RotationAngleComesFromTheWheelPlane) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  int checked = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const glm::vec3 center(u(rng) * 3, u(rng) * 2, u(rng) * 3);
    const Camera cam = random_camera(rng, center);
    const glm::vec3 axis = handle_axis(Handle(4 + trial % 3));
    const glm::vec3 view = camera_basis(cam).forward;
    if (std::abs(glm::dot(view, axis)) < 0.3f) continue;  // wheel nearly edge-on
    const glm::vec3 e1 = glm::normalize(glm::cross(axis, std::abs(axis.x) < 0.5f ? glm::vec3(1, 0, 0) : glm::vec3(0, 1, 0)));
    const glm::vec3 e2 = glm::cross(axis, e1);
    const float r = manipulator_size(cam, center, kH);
    const float a0 = 3.14159f * u(rng), a1 = a0 + 2.5f * u(rng);
    auto on_wheel = [&](float a) { return center + r * (std::cos(a) * e1 + std::sin(a) * e2); };
    const glm::vec2 p0 = project(cam, on_wheel(a0)), p1 = project(cam, on_wheel(a1));
    const auto q0 = on_plane(pixel_ray(cam, p0.x, p0.y, kW, kH), center, axis);
    const auto q1 = on_plane(pixel_ray(cam, p1.x, p1.y, kW, kH), center, axis);
    ASSERT_TRUE(q0 && q1);
    const float angle = wheel_angle(center, axis, *q0, *q1);
    float expected = a1 - a0;
    while (expected > 3.14159265f) expected -= 6.2831853f;
    while (expected < -3.14159265f) expected += 6.2831853f;
    EXPECT_NEAR(angle, expected, 0.02f) << "trial " << trial;
    ++checked;
  }
  EXPECT_GT(checked, 150);
}

// §5.7.3: the stretch ratio along a scale handle.
TEST(ManipulatorTest, ScaleFactorIsTheStretchRatio) {
  std::mt19937 rng(13);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  int checked = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const glm::vec3 center(u(rng) * 3, u(rng) * 2, u(rng) * 3);
    const Camera cam = random_camera(rng, center);
    const glm::vec3 axis = handle_axis(Handle(7 + trial % 3));
    const float size = manipulator_size(cam, center, kH);
    if (glm::length(project(cam, center + axis * size) - project(cam, center)) < 30.0f) continue;
    const float factor = 0.4f + 2.0f * (u(rng) + 1.0f) * 0.5f;
    const glm::vec2 g = project(cam, center + axis * size);
    const glm::vec2 c = project(cam, center + axis * size * factor);
    if (camera_space_depth(cam, center + axis * size * factor) < cam.near_plane * 4) continue;
    const auto s0 = closest_on_axis(pixel_ray(cam, g.x, g.y, kW, kH), center, axis);
    const auto s1 = closest_on_axis(pixel_ray(cam, c.x, c.y, kW, kH), center, axis);
    ASSERT_TRUE(s0 && s1);
    EXPECT_NEAR(*s1 / *s0, factor, 0.02f * factor) << "trial " << trial;
    ++checked;
  }
  EXPECT_GT(checked, 200);
}

TEST(ManipulatorTest, ClosestOnAxisHandWorked) {
  // A ray along -z through (2, 5, 10): the x axis through the origin is closest at x = 2.
  const auto s = closest_on_axis({{2, 5, 10}, {0, 0, -1}}, glm::vec3(0), glm::vec3(1, 0, 0));
  ASSERT_TRUE(s);
  EXPECT_NEAR(*s, 2.0f, 1e-5f);
  EXPECT_FALSE(closest_on_axis({{0, 0, 5}, {1, 0, 0}}, glm::vec3(0), glm::vec3(1, 0, 0)));
  EXPECT_NEAR(wheel_angle(glm::vec3(0), {0, 1, 0}, {1, 0, 0}, {0, 0, -1}), 1.5707963f, 1e-5f);
}

TEST(ManipulatorTest, CenterAndEditedNodeFollowTheTree) {
  SceneGraph g;
  using test_util::must_add;
  const NodeId s = must_add(g, NodeKind::kSphere);
  const NodeId t = must_add(g, NodeKind::kRigidTransform,
                            {{"translation", {1, 2, 3}}, {"rotation", {0, 0.7071068f, 0, 0.7071068f}}},
                            {s});
  const NodeId u = must_add(g, NodeKind::kUniformScale, {{"factor", {2}}}, {t});
  // Scaled by 2 about the origin after the move: the sphere's centre is at (2, 4, 6).
  const glm::vec3 c = manipulator_center(g, s);
  EXPECT_NEAR(glm::length(c - glm::vec3(2, 4, 6)), 0.0f, 1e-5f);
  // The placement's outermost node is the scale: a move must not go inside it (it would
  // be scaled by 2), so a new transform is inserted above the whole chain.
  EXPECT_EQ(placement_top(g, s), u);
  EXPECT_FALSE(manipulated_node(g, s, ManipulatorMode::kTranslate));
  EXPECT_EQ(node_to_insert_above(g, s, ManipulatorMode::kTranslate), u);
  EXPECT_EQ(manipulated_node(g, t, ManipulatorMode::kRotate), std::optional<NodeId>(t));
  EXPECT_FALSE(manipulated_node(g, s, ManipulatorMode::kScale));  // a uniform scale is not a scale node
  EXPECT_EQ(kind_to_insert(ManipulatorMode::kScale), NodeKind::kScale);
  // The rotation (90° about y) turns the sphere's local x into world -z, then scaled by 2.
  const glm::vec3 x_local = glm::vec3(node_to_world(g, s) * glm::vec4(1, 0, 0, 0));
  EXPECT_NEAR(glm::length(x_local - glm::vec3(0, 0, -2)), 0.0f, 1e-5f);
}

// The placement rule (python_client/README.md) the GUI's drags share with the Python
// client: translate and rotate edit the outermost transform of the object's own chain,
// scale goes right above the object, and a group's transform is not the object's.
TEST(ManipulatorTest, DragsFollowThePlacementRule) {
  SceneGraph g;
  using test_util::must_add;
  const NodeId s = must_add(g, NodeKind::kSphere);
  const NodeId scale = must_add(g, NodeKind::kUniformScale, {{"factor", {3}}}, {s});
  const NodeId place = must_add(g, NodeKind::kRigidTransform, {{"translation", {1, 0, 0}}}, {scale});
  EXPECT_EQ(placement_top(g, s), place);
  EXPECT_EQ(manipulated_node(g, s, ManipulatorMode::kTranslate), std::optional<NodeId>(place));
  EXPECT_EQ(manipulated_node(g, s, ManipulatorMode::kRotate), std::optional<NodeId>(place));
  EXPECT_FALSE(manipulated_node(g, s, ManipulatorMode::kScale));  // uniform is not `scale`
  EXPECT_EQ(node_to_insert_above(g, s, ManipulatorMode::kScale), s);
  // In a group: the group's transform holds two objects and belongs to neither.
  const NodeId other = must_add(g, NodeKind::kBox);
  const NodeId group = must_add(g, NodeKind::kUnion, {}, {place, other});
  const NodeId moved = must_add(g, NodeKind::kRigidTransform, {}, {group});
  (void)moved;
  EXPECT_EQ(placement_top(g, other), other);
  EXPECT_FALSE(manipulated_node(g, other, ManipulatorMode::kTranslate));
  EXPECT_EQ(placement_top(g, s), place);
  EXPECT_EQ(placement_top(g, group), moved);
}

TEST(OverlayTest, LinesKeepTheirPixelWidthAndGridsFaceFixedCameras) {
  Camera cam;
  cam.eye = {0, 3, 9};
  cam.target = {0, 0, 0};
  OverlayDraw d;
  d.camera = cam;
  add_line(d, {-1, 0, 0}, {1, 0, 0}, 4.0f, rgba(1, 0, 0), 7, kH);
  ASSERT_EQ(d.triangles.size(), 6u);
  const glm::vec2 a = project(cam, d.triangles[0].position), b = project(cam, d.triangles[1].position);
  EXPECT_NEAR(glm::length(a - b), 4.0f, 0.1f);  // across the line at one end
  EXPECT_EQ(d.triangles[0].id, 7u);
  EXPECT_EQ(grid_plane(cam), GridPlane::kXZ);
  Camera front;
  front.projection = Projection::kOrthographic;
  front.eye = {0, 1, 30};
  front.target = {0, 1, 0};
  EXPECT_EQ(grid_plane(front), GridPlane::kXY);
  front.eye = {-30, 1, 0};
  EXPECT_EQ(grid_plane(front), GridPlane::kYZ);
  const OverlayDraw grid = build_grid(cam, kW, kH);
  EXPECT_TRUE(grid.depth_test);
  // Lines are camera-facing quads whose centre lines lie on the ground: vertices 0 and 1 of
  // each quad straddle one end of the line.
  ASSERT_EQ(grid.triangles.size() % 6, 0u);
  for (size_t i = 0; i < grid.triangles.size(); i += 6) {
    const glm::vec3 end = 0.5f * (grid.triangles[i].position + grid.triangles[i + 1].position);
    ASSERT_NEAR(end.y, 0.0f, 1e-5f);
  }
}

TEST(OverlayTest, ManipulatorHandlesCarryTheirIdsAndHighlight) {
  Camera cam;
  ManipulatorLook look;
  look.mode = ManipulatorMode::kScale;
  look.hovered = Handle::kScaleY;
  const auto draws = build_manipulator(look, cam, kW, kH);
  ASSERT_EQ(draws.size(), 2u);
  EXPECT_FALSE(draws[0].write_color);  // the enlarged id-only pass
  EXPECT_TRUE(draws[0].write_id);
  std::set<uint32_t> ids;
  bool yellow = false;
  for (const OverlayVertex& v : draws[1].triangles) {
    ids.insert(v.id);
    if (v.id == handle_id(Handle::kScaleY)) yellow |= v.rgba == rgba(1.0f, 0.87f, 0.0f);
  }
  EXPECT_EQ(ids, (std::set<uint32_t>{handle_id(Handle::kScaleX), handle_id(Handle::kScaleY),
                                     handle_id(Handle::kScaleZ), handle_id(Handle::kScaleUniform)}));
  EXPECT_TRUE(yellow);
  EXPECT_EQ(handle_of_id(handle_id(Handle::kRotateZ)), Handle::kRotateZ);
  EXPECT_EQ(handle_of_id(42), Handle::kNone);
}

}  // namespace
}  // namespace dfm::scene
