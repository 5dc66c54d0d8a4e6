// Materials (§5.9) in the scene layer: image assets decoded and validated from PNG and
// JPEG bytes (refusals store nothing), material nodes under Lighting with their reference
// rules, what is topology and what a parameter, images dropped with their last material,
// scene files that keep images, the parameterizations of shaders/sdf/texturing.glsl at
// known points, GL_LINEAR sampling, and displacement maps in the CPU evaluator.
#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <stb_image_write.h>

#include "scene/flatten.h"
#include "scene/image_asset.h"
#include "scene/image_test_util.h"
#include "scene/scene_test_util.h"
#include "scene/serialization.h"
#include "sdf/evaluator.h"
#include "sdf/glsl.h"

namespace dfm::scene {
namespace {

using test_util::must_add;

// A w x h PNG whose pixel (x, y) is (x * 255 / (w - 1), y * 255 / (h - 1), 7).
std::string gradient_png(int w, int h) {
  std::vector<uint8_t> px(size_t(w) * h * 3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      uint8_t* p = &px[(size_t(y) * w + x) * 3];
      p[0] = uint8_t(x * 255 / std::max(w - 1, 1));
      p[1] = uint8_t(y * 255 / std::max(h - 1, 1));
      p[2] = 7;
    }
  std::string out;
  stbi_write_png_to_func([](void* ctx, void* data, int size) {
    static_cast<std::string*>(ctx)->append(static_cast<const char*>(data), size_t(size));
  }, &out, w, h, 3, px.data(), w * 3);
  return out;
}

TEST(ImageAsset, DecodesPngToTheLayerWithRowZeroAtTheBottom) {
  Result<Asset> a = decode_image_asset(gradient_png(64, 32), "Ramp");
  ASSERT_TRUE(a.ok()) << a.status().message();
  EXPECT_EQ(a.value().kind, AssetKind::kImage);
  EXPECT_EQ(a.value().format, "png");
  EXPECT_EQ(a.value().width, 64);
  EXPECT_EQ(a.value().height, 32);
  const sdf::TextureImage& layer = *a.value().image;
  ASSERT_TRUE(layer.valid());
  const int n = sdf::TextureImage::kLayerSize;
  // Image row 0 (green 0) is the top: the layer's last row. Red grows along x.
  const uint8_t* top_left = &layer.rgba[(size_t(n - 1) * n) * 4];
  const uint8_t* bottom_right = &layer.rgba[(size_t(n) - 1) * 4];
  EXPECT_LE(top_left[0], 6);
  EXPECT_LE(top_left[1], 6);
  EXPECT_GE(bottom_right[0], 249);
  EXPECT_GE(bottom_right[1], 249);
  EXPECT_EQ(top_left[3], 255);
  // A ramp is smooth inside, but GL_REPEAT filters across its edges, where it jumps from
  // white to black: the steepest step is that seam.
  EXPECT_GT(layer.max_luminance_step, 0.5f);
}

TEST(ImageAsset, RefusesWhatIsNotAPngOrJpegNamingTheProblem) {
  const std::string png = gradient_png(16, 16);
  struct Case {
    std::string bytes;
    const char* says;
  } cases[] = {
      {"", "empty"},
      {"GIF89a......", "not a PNG or JPEG"},
      {png.substr(0, png.size() / 2), "damaged PNG"},
      {"\xff\xd8\xff\xe0" + std::string(100, '\x11'), "damaged JPEG"},
      {gradient_png(4097, 1), "4097 x 1 pixels"},
      {png.substr(0, 8) + std::string(kMaxImageFileBytes, '\0'), "bytes"},
  };
  for (const Case& c : cases) {
    Result<Asset> a = decode_image_asset(c.bytes, "x");
    ASSERT_FALSE(a.ok()) << c.says;
    EXPECT_EQ(a.status().code(), ErrorCode::kInvalidArgument);
    EXPECT_NE(a.status().message().find(c.says), std::string::npos) << a.status().message();
  }
}

NodeId add_image_material(SceneGraph& g, const std::string& png) {
  Result<Asset> a = decode_image_asset(png, "Img");
  EXPECT_TRUE(a.ok());
  Result<AssetId> id = g.add_asset(a.value());
  EXPECT_TRUE(id.ok());
  return must_add(g, NodeKind::kMaterial, {{"type", {1}}, {"image", {float(id.value())}}});
}

TEST(Materials, LiveUnderLightingAndReferencesAreChecked) {
  SceneGraph g;
  const NodeId m = must_add(g, NodeKind::kMaterial, {{"type", {2}}});
  EXPECT_EQ(g.node(m).parent, kLightingId);
  const NodeId ball = must_add(g, NodeKind::kSphere);
  AddNodeRequest wrong;
  wrong.kind = NodeKind::kMaterial;
  wrong.parent = kDistanceFieldId;
  EXPECT_FALSE(g.add_node(wrong).ok());
  const std::string before = save_scene_json(g);
  // `material` must name a material; displacement and environment an image material.
  EXPECT_FALSE(g.set_params(ball, {{"material", {float(ball)}}}).ok());
  EXPECT_FALSE(g.set_params(ball, {{"displacement", {float(m)}}}).ok());
  EXPECT_FALSE(g.set_params(kLightingId, {{"environment", {float(m)}}}).ok());
  EXPECT_FALSE(g.set_params(m, {{"image", {99}}}).ok());
  EXPECT_EQ(save_scene_json(g), before);
  // Assigning and editing are parameter edits.
  const uint64_t topology = g.topology_revision();
  ASSERT_TRUE(g.set_params(ball, {{"material", {float(m)}}}).ok());
  ASSERT_TRUE(g.set_params(m, {{"color", {0.1f, 0.2f, 0.3f}}, {"type", {3}}}).ok());
  EXPECT_EQ(g.topology_revision(), topology);
  // In use: deleting is refused with the user named.
  Status s = g.delete_node(m, false);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("Sphere"), std::string::npos) << s.message();
}

TEST(Materials, ImagesAreTopologyAndGoWithTheirLastMaterial) {
  SceneGraph g;
  const NodeId m = add_image_material(g, gradient_png(8, 8));
  const NodeId ball = must_add(g, NodeKind::kSphere);
  const AssetId image = AssetId(g.param(m, "image")[0]);
  // A displacement map adds code: topology.
  uint64_t topology = g.topology_revision();
  ASSERT_TRUE(g.set_params(ball, {{"displacement", {float(m)}}}).ok());
  EXPECT_GT(g.topology_revision(), topology);
  // Now the material cannot lose its image.
  EXPECT_FALSE(g.set_params(m, {{"image", {0}}}).ok());
  ASSERT_TRUE(g.set_params(ball, {{"displacement", {0}}}).ok());
  topology = g.topology_revision();
  ASSERT_TRUE(g.set_params(m, {{"image", {0}}}).ok());  // which image: topology too
  EXPECT_GT(g.topology_revision(), topology);
  ASSERT_TRUE(g.set_params(m, {{"image", {float(image)}}}).ok());
  ASSERT_TRUE(g.delete_node(m, false).ok());
  EXPECT_EQ(g.find_asset(image), nullptr);
}

TEST(Materials, FlattenedTableAndAppearanceSlots) {
  SceneGraph g;
  const NodeId checker = must_add(g, NodeKind::kMaterial, {{"type", {2}}, {"color", {1, 0, 0}}, {"frequency", {3}}});
  const NodeId img = add_image_material(g, gradient_png(8, 8));
  const NodeId ball = must_add(g, NodeKind::kSphere, {{"radius", {2}}, {"material", {float(img)}}});
  const NodeId cone = must_add(g, NodeKind::kCone, {{"radius", {1}}, {"height", {3}}, {"material", {float(checker)}}});
  FlatScene flat = flatten_scene(g);
  ASSERT_EQ(flat.materials, (std::vector<NodeId>{checker, img}));
  ASSERT_EQ(flat.program.images.size(), 1u);
  const auto& P = flat.program.params;
  EXPECT_EQ(P[flat.first_material_slot], glm::vec4(1, 0, 0, 2));
  EXPECT_EQ(P[flat.first_material_slot + 1].w, 3.0f);
  EXPECT_EQ(P[flat.first_material_slot + 2].x, -1.0f);  // no image
  EXPECT_EQ(P[flat.first_material_slot + kSlotsPerMaterial + 2].x, 0.0f);  // layer 0
  // Leaves: material index in .w, resolved mapping, centre and extents of the mapping box.
  ASSERT_EQ(flat.leaves.size(), 2u);
  const uint32_t b = flat.leaves[0].color_slot, c = flat.leaves[1].color_slot;
  EXPECT_EQ(flat.leaves[0].node, ball);
  EXPECT_EQ(P[b].w, 1.0f);
  EXPECT_EQ(P[b + 1].w, float(int(Mapping::kSphere)));
  EXPECT_EQ(P[b + 4], glm::vec4(2, 2, 2, -1));
  EXPECT_EQ(flat.leaves[1].node, cone);
  EXPECT_EQ(P[c].w, 0.0f);
  EXPECT_EQ(P[c + 1].w, float(int(Mapping::kCylinder)));
  EXPECT_EQ(P[c + 3], glm::vec4(0, 1.5f, 0, 1));  // centre, displacement scale 1
  // A parameter edit of a material repacks the same slots.
  ASSERT_TRUE(g.set_params(checker, {{"color", {0, 1, 0}}}).ok());
  pack_parameters(g, flat);
  EXPECT_EQ(flat.program.params[flat.first_material_slot], glm::vec4(0, 1, 0, 2));
}

TEST(Materials, SceneFilesKeepImagesAndRefuseDamagedOnes) {
  SceneGraph g;
  const NodeId m = add_image_material(g, gradient_png(20, 10));
  must_add(g, NodeKind::kSphere, {{"material", {float(m)}}});
  const std::string text = save_scene_json(g);
  Result<SceneGraph> back = parse_scene_json(text);
  ASSERT_TRUE(back.ok()) << back.status().message();
  const AssetId image = AssetId(g.param(m, "image")[0]);
  const Asset* a = back.value().find_asset(image);
  ASSERT_NE(a, nullptr);
  EXPECT_EQ(*a->encoded, *g.find_asset(image)->encoded);
  EXPECT_EQ(a->image->rgba, g.find_asset(image)->image->rgba);
  EXPECT_EQ(save_scene_json(back.value()), text);
  // Corrupt the base64 image data: the load fails naming the asset.
  const size_t at = text.find("\"data\"");
  ASSERT_NE(at, std::string::npos);
  std::string damaged = text;
  damaged.replace(text.find('"', at + 7) + 1, 12, "AAAAAAAAAAAA");
  Result<SceneGraph> bad = parse_scene_json(damaged);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("asset id " + std::to_string(image)), std::string::npos)
      << bad.status().message();
}

TEST(Texturing, MapsAtKnownPoints) {
  using namespace sdf::glsl;
  const float eps = 1e-5f;
  // Sphere: +z faces s = 1/2 (the image's centre), +x is s = 3/4, north pole t = 1.
  EXPECT_NEAR(tex_sphere(vec3(0, 0, 1)).x, 0.5f, eps);
  EXPECT_NEAR(tex_sphere(vec3(0, 0, 1)).y, 0.5f, eps);
  EXPECT_NEAR(tex_sphere(vec3(3, 0, 0)).x, 0.75f, eps);
  EXPECT_NEAR(tex_sphere(vec3(0, 2, 0)).y, 1.0f, eps);
  EXPECT_NEAR(tex_sphere(vec3(0, -1, 0)).y, 0.0f, eps);
  // Box: the +z face shows the image upright, its corner (x, y) = ext at (1, 1).
  const vec3 ext(1, 2, 3);
  EXPECT_NEAR(tex_box(vec3(0.999f, 1.998f, 3), ext).x, 0.9995f, eps);
  EXPECT_NEAR(tex_box(vec3(0.999f, 1.998f, 3), ext).y, 0.9995f, eps);
  EXPECT_NEAR(tex_box(vec3(-0.999f, -1.998f, 3), ext).x, 0.0005f, eps);
  EXPECT_NEAR(tex_box(vec3(0.5f, 0, -3), ext).x, 0.25f, eps);  // -z, seen from behind
  EXPECT_NEAR(tex_box(vec3(1, 0, 1.5f), ext).x, 0.25f, eps);   // +x: s = 1/2 - z / 2 ext.z
  // Cylinder: t linear over the height.
  EXPECT_NEAR(tex_cylinder(vec3(1, -1, 0), vec3(1, 1, 1)).y, 0.0f, eps);
  EXPECT_NEAR(tex_cylinder(vec3(1, 0.5f, 0), vec3(1, 1, 1)).y, 0.75f, eps);
  // Torus R = 1, r = 0.25: outer equator t = 0, top of the tube 1/4, inner equator 1/2.
  const vec3 tor(1.25f, 0.25f, 1.25f);
  EXPECT_NEAR(tex_torus(vec3(1.25f, 0, 0), tor).y, 0.0f, eps);
  EXPECT_NEAR(tex_torus(vec3(1, 0.25f, 0), tor).y, 0.25f, eps);
  EXPECT_NEAR(tex_torus(vec3(0.75f, 0, 0), tor).y, 0.5f, eps);
  // Two-part box: a point inside maps like its projection onto the box.
  EXPECT_NEAR(tex_bounding_box(vec3(0.25f, 0.5f, 1.5f), ext).x, tex_box(vec3(0.5f, 1, 3), ext).x, eps);
  // Planar along +y: (x, -z) in units.
  EXPECT_NEAR(tex_planar(vec3(2.5f, 0, -1.25f), vec3(0, 1, 0)).y, 1.25f, eps);
}

TEST(Texturing, SamplingIsGlLinearWithRepeat) {
  sdf::TextureImage img;
  const int n = sdf::TextureImage::kLayerSize;
  img.rgba.assign(size_t(n) * n * 4, 0);
  img.rgba[0] = 255;                            // texel (0, 0) red
  img.rgba[(size_t(n) - 1) * 4] = 255;          // texel (n - 1, 0) red
  // At texel (0, 0)'s centre: exactly red; halfway to texel (1, 0): half; and across the
  // s = 0 edge the repeat blends texel (n - 1, 0) and (0, 0): both red.
  EXPECT_FLOAT_EQ(sdf::sample_texture(img, glm::vec2(0.5f / n, 0.5f / n)).r, 1.0f);
  EXPECT_FLOAT_EQ(sdf::sample_texture(img, glm::vec2(1.0f / n, 0.5f / n)).r, 0.5f);
  EXPECT_FLOAT_EQ(sdf::sample_texture(img, glm::vec2(0.0f, 0.5f / n)).r, 1.0f);
  EXPECT_FLOAT_EQ(sdf::sample_texture(img, glm::vec2(7.0f + 0.5f / n, -3.0f + 0.5f / n)).r, 1.0f);
  EXPECT_FLOAT_EQ(sdf::sample_texture(img, glm::vec2(0.5f, 0.5f)).r, 0.0f);
}

TEST(Texturing, DisplacementLowersTheDistanceByTheMapScaledToKeepTheFactor) {
  SceneGraph g;
  const NodeId m = add_image_material(g, gradient_png(64, 64));
  const NodeId ball = must_add(g, NodeKind::kSphere, {{"radius", {1}}});
  const float plain_l = scene_lipschitz(flatten_scene(g));
  ASSERT_TRUE(g.set_params(ball, {{"displacement", {float(m)}}, {"displacement_amount", {0.2f}}}).ok());
  const FlatScene flat = flatten_scene(g);
  // The scene's factor stays: the displaced leaf scales its own distance.
  EXPECT_EQ(scene_lipschitz(flat), plain_l);
  const float scale = flat.program.params[flat.leaves[0].color_slot + 3].w;
  EXPECT_GT(scale, 0.0f);
  EXPECT_LT(scale, 1.0f);
  const sdf::TextureImage& layer = *g.material_image(m);
  // Near the surface: (d - amount * h) * scale.
  for (const glm::vec3 p : {glm::vec3(0, 0, 1.1f), glm::vec3(0.6f, 0.5f, -0.7f), glm::vec3(-0.2f, -1.05f, 0.3f)}) {
    const glm::vec2 st = sdf::glsl::tex_sphere(p);
    const float want = (glm::length(p) - 1.0f - 0.2f * sdf::sample_luminance(layer, st)) * scale;
    EXPECT_NEAR(sdf::evaluate_distance(flat.program, p).distance, want, 1e-6f);
  }
  // Beyond the band (0.2 + 0.11): d -+ 0.2.
  EXPECT_FLOAT_EQ(sdf::evaluate_distance(flat.program, glm::vec3(0, 2, 0)).distance, 0.8f);
  EXPECT_FLOAT_EQ(sdf::evaluate_distance(flat.program, glm::vec3(0, 0, 0)).distance, -0.8f);
}

}  // namespace
}  // namespace dfm::scene
