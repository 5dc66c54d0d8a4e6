// The images' texture array (render/image_textures.h) in a real renderer: uploaded once
// per set of images (never for material edits, assignments or unrelated topology edits),
// one 1024^2 RGBA8 layer per image, and the GPU's displaced field (the probe shader,
// sampling the array) agreeing with the CPU evaluator's.
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "render/status_test_util.h"
#include "render/test_scenes.h"
#include "scene/flatten.h"
#include "scene/image_test_util.h"
#include "sdf/evaluator.h"

namespace dfm::render {
namespace {

using glm::vec3;
using scene::NodeKind;

class ImageArray : public ::testing::TestWithParam<BackendKind> {};

scene::NodeId image_material(scene::SceneGraph& g, uint32_t seed) {
  const scene::AssetId image = scene::test_util::must_add_image(g, seed);
  return testing::add(g, NodeKind::kMaterial, {{"type", {1}}, {"image", {float(image)}}});
}

TEST_P(ImageArray, UploadsOnlyWhenTheSetOfImagesChangesAndDisplacesLikeTheCpu) {
  auto r = testing::make_renderer(GetParam());
  ASSERT_TRUE(r);
  scene::SceneGraph g;
  const scene::NodeId ball = testing::add(g, NodeKind::kSphere, {{"radius", {1.0f}}});
  scene::FlatScene flat = scene::flatten_scene(g);
  ASSERT_TRUE(testing::succeeded(r->set_scene(flat)));
  EXPECT_EQ(r->image_uploads(), 0u);
  EXPECT_EQ(r->image_memory_bytes(), 0u);
  // One image material, assigned: a new program and one layer.
  const scene::NodeId a = image_material(g, 3);
  ASSERT_TRUE(g.set_params(ball, {{"material", {float(a)}}}).ok());
  flat = scene::flatten_scene(g);
  ASSERT_TRUE(testing::succeeded(r->set_scene(flat)));
  EXPECT_EQ(r->image_uploads(), 1u);
  EXPECT_EQ(r->image_memory_bytes(), size_t(1024) * 1024 * 4);
  // Editing the material or assigning another: parameters only.
  ASSERT_TRUE(g.set_params(a, {{"color", {0.5f, 0.5f, 1.0f}}}).ok());
  scene::pack_parameters(g, flat);
  ASSERT_TRUE(testing::succeeded(r->upload_parameters(flat)));
  // A topology edit elsewhere: the same array.
  testing::add(g, NodeKind::kBox, {});
  flat = scene::flatten_scene(g);
  ASSERT_TRUE(testing::succeeded(r->set_scene(flat)));
  EXPECT_EQ(r->image_uploads(), 1u);
  // A second image: a new array of two layers.
  const scene::NodeId b = image_material(g, 5);
  flat = scene::flatten_scene(g);
  ASSERT_TRUE(testing::succeeded(r->set_scene(flat)));
  EXPECT_EQ(r->image_uploads(), 2u);
  EXPECT_EQ(r->image_memory_bytes(), size_t(2) * 1024 * 1024 * 4);
  // The second as the ball's displacement map: GPU and CPU fields agree near the surface.
  ASSERT_TRUE(g.set_params(ball, {{"displacement", {float(b)}}, {"displacement_amount", {0.1f}}}).ok());
  flat = scene::flatten_scene(g);
  ASSERT_TRUE(testing::succeeded(r->set_scene(flat)));
  EXPECT_EQ(r->image_uploads(), 2u);  // the same two images
  std::vector<vec3> points;
  for (int i = 0; i < 64; ++i) {
    const float u = float(i) * 0.61803f, v = float(i) / 64.0f * 2.0f - 1.0f;
    const float s = std::sqrt(1.0f - v * v);
    points.push_back(vec3(s * std::cos(u * 6.2831853f), v, s * std::sin(u * 6.2831853f)) *
                     (0.95f + 0.002f * float(i)));
  }
  std::vector<glm::vec2> gpu;
  ASSERT_TRUE(testing::succeeded(r->probe(points, &gpu)));
  ASSERT_EQ(gpu.size(), points.size());
  for (size_t i = 0; i < points.size(); ++i)
    EXPECT_NEAR(gpu[i].x, sdf::evaluate_distance(flat.program, points[i]).distance, 2e-3f) << i;
}

INSTANTIATE_TEST_SUITE_P(Backends, ImageArray, ::testing::ValuesIn(testing::kBackends), testing::backend_test_name);

}  // namespace
}  // namespace dfm::render
