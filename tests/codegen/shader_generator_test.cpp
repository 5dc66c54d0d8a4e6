// CPU-only checks of the generated GLSL (CONVENTIONS.md §4): parameter edits never change
// the source, topology edits always do, and no parameter value is printed into it.
#include <charconv>
#include <cmath>
#include <cstring>
#include <random>
#include <regex>
#include <set>
#include <string>

#include <gtest/gtest.h>

#include "codegen/shader_generator.h"
#include "scene/demo_scene.h"
#include "scene/flatten.h"

namespace dfm::codegen {
namespace {

using scene::NodeKind;
using scene::SceneGraph;

std::string source(const SceneGraph& g, ShaderVariant v = ShaderVariant::kRaymarch,
                   ParamAccess access = ParamAccess::kDirect) {
  GeneratorOptions o;
  o.param_access = access;
  return generate_shader(scene::flatten_scene(g), v, o).fragment_source;
}

scene::NodeId first_of(const SceneGraph& g, NodeKind kind) {
  for (const auto& [id, n] : g.nodes())
    if (n.kind == kind) return id;
  return scene::kNoNode;
}

TEST(ShaderGenerator, ParameterEditsLeaveTheSourceByteForByte) {
  for (ShaderVariant v : {ShaderVariant::kRaymarch, ShaderVariant::kProbe}) {
    for (ParamAccess a : {ParamAccess::kDirect, ParamAccess::kPrivateCopy}) {
      SceneGraph g = scene::make_demo_scene();
      const std::string before = source(g, v, a);
      ASSERT_TRUE(g.set_params(first_of(g, NodeKind::kSphere), {{"radius", {1.2345f}}}).ok());
      ASSERT_TRUE(g.set_params(first_of(g, NodeKind::kBox), {{"exact", {0}}, {"size", {3, 2, 1}}}).ok());
      ASSERT_TRUE(g.set_params(first_of(g, NodeKind::kRigidTransform),
                               {{"translation", {7.5f, -2, 3}}, {"rotation", {0.3f, 0.2f, 0.1f, 0.9f}}}).ok());
      ASSERT_TRUE(g.set_params(first_of(g, NodeKind::kPointLight),
                               {{"position", {9, 9, 9}}, {"shadow", {1}}, {"color", {0.1f, 0.2f, 0.3f}}}).ok());
      ASSERT_TRUE(g.set_params(scene::kLightingId, {{"ambient", {0.5f, 0.5f, 0.5f}}}).ok());
      ASSERT_TRUE(g.set_render_settings({{"max_steps", {17}}, {"epsilon", {0.0123f}}}).ok());
      ASSERT_TRUE(g.rename(first_of(g, NodeKind::kSphere), "Renamed").ok());
      EXPECT_EQ(source(g, v, a), before);
    }
  }
}

TEST(ShaderGenerator, NoParameterValueIsPrintedIntoTheSource) {
  SceneGraph g = scene::make_demo_scene();
  ASSERT_TRUE(g.set_params(first_of(g, NodeKind::kSphere), {{"radius", {1.2345f}}}).ok());
  const std::string s = source(g);
  EXPECT_EQ(s.find("1.2345"), std::string::npos);
  EXPECT_EQ(s.find("0.75"), std::string::npos);  // the demo sphere's radius and placement
}

TEST(ShaderGenerator, TopologyEditsChangeTheSource) {
  SceneGraph g = scene::make_demo_scene();
  std::string last = source(g);
  auto changed = [&](const char* what) {
    const std::string now = source(g);
    EXPECT_NE(now, last) << what;
    last = now;
  };
  const auto sphere = g.add_node({NodeKind::kSphere, scene::kNoNode, -1, "", {}, {}});
  ASSERT_TRUE(sphere.ok());
  changed("add sphere");
  const auto torus = g.add_node({NodeKind::kTorus, scene::kNoNode, -1, "", {}, {}});
  ASSERT_TRUE(torus.ok());
  changed("add torus");
  const auto diff = g.add_node({NodeKind::kDifference, scene::kNoNode, -1, "", {}, {sphere.value(), torus.value()}});
  ASSERT_TRUE(diff.ok());
  changed("wrap in difference");
  ASSERT_TRUE(g.move_node(torus.value(), diff.value(), 0).ok());
  changed("reorder: torus minus sphere");
  const auto light = g.add_node({NodeKind::kPointLight, scene::kNoNode, -1, "", {}, {}});
  ASSERT_TRUE(light.ok());
  changed("add light");
  ASSERT_TRUE(g.delete_node(diff.value(), true).ok());
  changed("delete subtree");
}

// A sphere alone under a rigid transform only moves: its code reads the translation slot
// and not the rotation's; a box there turns, and a sphere beside another leaf does too.
TEST(ShaderGenerator, ASphereUnderItsOwnRigidTransformOnlyMoves) {
  SceneGraph g;
  auto add = [&g](NodeKind kind, std::vector<scene::NodeId> children) {
    auto r = g.add_node({kind, scene::kNoNode, -1, "", {}, children});
    EXPECT_TRUE(r.ok());
    return r.ok() ? r.value() : scene::kNoNode;
  };
  add(NodeKind::kRigidTransform, {add(NodeKind::kSphere, {})});
  add(NodeKind::kRigidTransform, {add(NodeKind::kBox, {})});
  add(NodeKind::kRigidTransform, {add(NodeKind::kUnion, {add(NodeKind::kSphere, {}), add(NodeKind::kSphere, {})})});
  const scene::FlatScene flat = scene::flatten_scene(g);
  std::vector<uint32_t> rigid_slots;
  for (const sdf::Instruction& ins : flat.program.code)
    if (ins.op == sdf::OpCode::kPushRigid) rigid_slots.push_back(ins.slot);
  ASSERT_EQ(rigid_slots.size(), 3u);
  const std::string s = source(g, ShaderVariant::kRaymarch, ParamAccess::kDirect);
  auto slot = [](uint32_t i) { return "DFM_P(" + std::to_string(i) + ")"; };
  EXPECT_NE(s.find("tr_translate(p0, " + slot(rigid_slots[0] + 1) + ".xyz)"), std::string::npos);
  const size_t scene_fn = s.find("vec2 dfm_scene(vec3 p0) {");
  ASSERT_NE(scene_fn, std::string::npos);
  const std::string body = s.substr(scene_fn, s.find("\n}\n", scene_fn) - scene_fn);
  EXPECT_EQ(body.find(slot(rigid_slots[0]) + ","), std::string::npos);  // its rotation is not read
  // Texturing still reads the sphere's own frame, rotation and all.
  EXPECT_NE(s.find("tr_rigid(p0, dfm_param(" + std::to_string(rigid_slots[0]) + "), "), std::string::npos);
  EXPECT_NE(s.find("tr_rigid(p0, " + slot(rigid_slots[1]) + ", " + slot(rigid_slots[1] + 1) + ".xyz)"),
            std::string::npos);
  EXPECT_NE(s.find("tr_rigid(p0, " + slot(rigid_slots[2]) + ", " + slot(rigid_slots[2] + 1) + ".xyz)"),
            std::string::npos);
}

// Planes along the ray (codegen RootSplit, shaders/raymarch.frag): a ray may step to a
// plane's surface in one step only where the field is the plane's min with the rest, so
// only the root union's own planes and half-spaces qualify. One under a smooth union
// (whose surface lies in front of the plane) or under a transform would be stepped past.
TEST(ShaderGenerator, PlanesAlongTheRayAreOnlyTheRootUnionsOwnPlanes) {
  auto add = [](SceneGraph& g, NodeKind kind, std::vector<scene::NodeId> children = {}) {
    auto r = g.add_node({kind, scene::kNoNode, -1, "", {}, children});
    EXPECT_TRUE(r.ok());
    return r.ok() ? r.value() : scene::kNoNode;
  };
  // The body of the function whose definition starts with `head`.
  auto body = [](const std::string& s, const std::string& head) {
    const size_t at = s.find(head);
    EXPECT_NE(at, std::string::npos) << head;
    return at == std::string::npos ? std::string() : s.substr(at, s.find("\n}\n", at) - at);
  };
  auto count = [](const std::string& s, const std::string& what) {
    size_t n = 0;
    for (size_t at = s.find(what); at != std::string::npos; at = s.find(what, at + 1)) ++n;
    return n;
  };
  {
    SceneGraph g;  // h0 the plane, h1 the half-space, h2 the sphere
    add(g, NodeKind::kPlane);
    add(g, NodeKind::kHalfSpace);
    add(g, NodeKind::kSphere);
    const std::string s = source(g);
    EXPECT_NE(body(s, "vec2 dfm_scene(vec3 p0) {").find("  g_scene_rest = h2.x;\n  h0 = op_union(h0, h1);"),
              std::string::npos);
    const std::string planes = body(s, "vec2 dfm_ray_planes(vec3 p, vec3 rd) {");
    EXPECT_EQ(count(planes, "rate_plane(rd, "), 1u);
    EXPECT_EQ(count(planes, "rate_half_space(rd, "), 1u);
  }
  {
    SceneGraph g;
    add(g, NodeKind::kSmoothUnion, {add(g, NodeKind::kPlane), add(g, NodeKind::kSphere)});
    add(g, NodeKind::kRigidTransform, {add(g, NodeKind::kPlane)});
    add(g, NodeKind::kDilate, {add(g, NodeKind::kHalfSpace)});
    add(g, NodeKind::kBox);
    const std::string s = source(g);
    const std::string scene = body(s, "vec2 dfm_scene(vec3 p0) {");
    EXPECT_EQ(count(scene, "g_scene_rest = "), 1u);
    EXPECT_NE(scene.find("  g_scene_rest = h0.x;\n  return h0;"), std::string::npos) << scene;
    EXPECT_EQ(count(body(s, "vec2 dfm_ray_planes(vec3 p, vec3 rd) {"), "rate_"), 0u);
  }
  {
    SceneGraph g;  // nothing but a ground: no rest at all
    add(g, NodeKind::kPlane);
    const std::string s = source(g);
    EXPECT_NE(body(s, "vec2 dfm_scene(vec3 p0) {").find("g_scene_rest = 1.0e30;"), std::string::npos);
    EXPECT_EQ(count(body(s, "vec2 dfm_ray_planes(vec3 p, vec3 rd) {"), "rate_plane(rd, "), 1u);
  }
}

TEST(ShaderGenerator, StructureOfTheOutput) {
  const SceneGraph g = scene::make_demo_scene();
  const std::string s = source(g);
  EXPECT_EQ(s.rfind("#version 330 core\n", 0), 0u);
  // The shared library is pasted exactly once, before the scene function uses it.
  for (const char* fn : {"float sd_sphere(", "float sd_box_exact(", "vec2 op_union(", "vec3 tr_rigid_inverse("}) {
    const size_t first = s.find(fn);
    ASSERT_NE(first, std::string::npos) << fn;
    EXPECT_EQ(s.find(fn, first + 1), std::string::npos) << fn;
    EXPECT_LT(first, s.find("vec2 dfm_scene(vec3 p0)"));
  }
  // One leaf per primitive, with the primitives' ids in the pick table.
  const scene::FlatScene flat = scene::flatten_scene(g);
  EXPECT_EQ(flat.leaves.size(), 6u);
  EXPECT_NE(s.find("const uint dfm_leaf_ids[6]"), std::string::npos);
  EXPECT_NE(s.find(std::to_string(first_of(g, NodeKind::kTorus)) + "u"), std::string::npos);
  EXPECT_NE(s.find("#define DFM_LIGHT_COUNT 2\n"), std::string::npos);
  // Every parameter read is by slot through DFM_P, and every slot is inside the buffer.
  const std::regex read(R"(DFM_P\((\d+)\))");
  int reads = 0;
  for (auto it = std::sregex_iterator(s.begin(), s.end(), read); it != std::sregex_iterator(); ++it) {
    EXPECT_LT(std::stoul((*it)[1]), flat.program.params.size());
    ++reads;
  }
  // Each primitive's geometry, each rigid transform's quaternion and translation, the
  // sphere's translation only.
  EXPECT_GE(reads, 6 + 4 * 2 + 1);
}

TEST(ShaderGenerator, EmptySceneStillProducesAValidShape) {
  const SceneGraph g;
  const std::string s = source(g);
  EXPECT_NE(s.find("vec2(1.0e20, -1.0)"), std::string::npos);
  EXPECT_NE(s.find("dfm_leaf_ids[1]"), std::string::npos);  // no zero-length arrays
  EXPECT_NE(s.find("#define DFM_LIGHT_COUNT 0\n"), std::string::npos);
}

TEST(ShaderGenerator, PrivateCopyHoldsExactlyTheSlotsTheSceneFunctionReads) {
  const SceneGraph g = scene::make_demo_scene();
  const std::string s = source(g, ShaderVariant::kRaymarch, ParamAccess::kPrivateCopy);
  const size_t prepare = s.find("void dfm_prepare() {");
  const size_t scene_fn = s.find("vec2 dfm_scene(vec3 p0) {");
  ASSERT_NE(prepare, std::string::npos);
  ASSERT_NE(scene_fn, std::string::npos);
  const std::string copy = s.substr(prepare, s.find("}\n", prepare) - prepare);
  const std::string body = s.substr(scene_fn, s.find("\n}\n", scene_fn) - scene_fn);
  std::set<unsigned long> copied, read;
  const std::regex assign(R"(dfm_p\[(\d+)\] = dfm_param\((\d+)\))"), use(R"(DFM_P\((\d+)\))");
  for (auto it = std::sregex_iterator(copy.begin(), copy.end(), assign); it != std::sregex_iterator(); ++it) {
    EXPECT_EQ((*it)[1], (*it)[2]);
    copied.insert(std::stoul((*it)[1]));
  }
  for (auto it = std::sregex_iterator(body.begin(), body.end(), use); it != std::sregex_iterator(); ++it)
    read.insert(std::stoul((*it)[1]));
  EXPECT_EQ(copied, read);
  // Nothing else reads the copy where it holds nothing: texturing's transforms in full,
  // rotations included, read the buffer.
  for (auto it = std::sregex_iterator(s.begin(), s.end(), use); it != std::sregex_iterator(); ++it)
    EXPECT_EQ(copied.count(std::stoul((*it)[1])), 1u) << "DFM_P(" << (*it)[1] << ") read but never copied";
  const size_t leaf_point = s.find("vec3 dfm_leaf_point(vec3 p0, int leaf) {");
  ASSERT_NE(leaf_point, std::string::npos);
  EXPECT_NE(s.find("tr_rigid(p0, dfm_param(", leaf_point), std::string::npos);
  // The demo's turned objects rotate by matrices made once per invocation from their
  // quaternions, which are therefore not copied.
  EXPECT_NE(copy.find("dfm_rot[0] = dfm_rotation(dfm_param("), std::string::npos);
  EXPECT_NE(body.find("= dfm_rot[0] * (p0 - DFM_P("), std::string::npos);
  // Lights and the lighting block are read by the frame code from the block, not copied.
  for (unsigned long slot = 0; slot < scene::kFirstLightSlot + 2 * scene::kSlotsPerLight; ++slot)
    EXPECT_EQ(copied.count(slot), 0u) << slot;
  const std::string u = source(g, ShaderVariant::kRaymarch, ParamAccess::kDirect);
  EXPECT_NE(u.find("#define DFM_P(i) dfm_param(i)"), std::string::npos);
  EXPECT_NE(s.find("#define DFM_P(i) dfm_p[i]"), std::string::npos);
}

// Issue 5's nodes, every one under another so the generated calls nest.
SceneGraph effects_scene() {
  SceneGraph g;
  auto add = [&](NodeKind k, scene::ParamList p, std::vector<scene::NodeId> adopt = {}) {
    auto id = g.add_node({k, scene::kNoNode, -1, "", std::move(p), std::move(adopt)});
    EXPECT_TRUE(id.ok()) << (id.ok() ? "" : id.status().message());
    return id.ok() ? id.value() : scene::kNoNode;
  };
  const auto box = add(NodeKind::kBox, {});
  const auto twist = add(NodeKind::kTwist, {{"rate", {1.0f}}}, {box});
  const auto torus = add(NodeKind::kTorus, {});
  const auto hyper = add(NodeKind::kHyperize, {}, {torus});
  const auto bend = add(NodeKind::kBend, {}, {hyper});
  const auto half = add(NodeKind::kHalfSpace, {});
  const auto ball = add(NodeKind::kSphere, {});
  const auto morph3 = add(NodeKind::kMorph, {{"weights", {1, 2, 3}}}, {twist, bend, half});
  const auto morph2 = add(NodeKind::kMorph, {}, {morph3, ball});
  const auto cone = add(NodeKind::kCone, {});
  const auto blend = add(NodeKind::kBlend, {}, {morph2, cone});
  add(NodeKind::kDisplace, {}, {blend});
  return g;
}

TEST(ShaderGenerator, EffectNodesBecomeLibraryCallsOnTheCurrentPoint) {
  const SceneGraph g = effects_scene();
  const std::string s = source(g);
  const std::string body = s.substr(s.find("vec2 dfm_scene(vec3 p0) {"));
  for (const char* call : {"tr_twist(p", "tr_bend(p", "tr_hyperize(p", "sd_half_space(p", "op_displace(h",
                           "op_blend(h"})
    EXPECT_NE(body.find(call), std::string::npos) << call;
  // The three-operand morph passes three hits, the two-operand one a zero third.
  EXPECT_TRUE(std::regex_search(body, std::regex(R"(op_morph\(h\d+, h\d+, h\d+, DFM_P\(\d+\)\))")));
  EXPECT_TRUE(std::regex_search(body, std::regex(R"(op_morph\(h\d+, h\d+, vec2\(0\.0\), DFM_P\(\d+\)\))")));
  // The blend and the displacement read the point of their own frame (the distance
  // field's, p0, here); the twist's child reads the twisted point.
  EXPECT_TRUE(std::regex_search(body, std::regex(R"(op_blend\(h\d+, h\d+, p0, )")));
  EXPECT_TRUE(std::regex_search(body, std::regex(R"(op_displace\(h\d+, p0, )")));
  EXPECT_TRUE(std::regex_search(body, std::regex(R"(p1 = tr_twist\(p0, .*\n.*sd_box\(p1, )")));
  // The Lipschitz factor's slot is named for the frame code (§4.2.2).
  EXPECT_NE(s.find("#define DFM_MARCH_SLOT " + std::to_string(scene::kMarchSlot) + "\n"), std::string::npos);
  EXPECT_NE(s.find("dfm_param(DFM_MARCH_SLOT)"), std::string::npos);
  EXPECT_NE(s.find("u_deceleration"), std::string::npos);
}

TEST(ShaderGenerator, EffectParameterEditsLeaveTheSourceByteForByte) {
  // Twist rates, weights, centres, octaves: all through the parameter buffer, and with
  // them the Lipschitz factor they change.
  for (ParamAccess a : {ParamAccess::kDirect, ParamAccess::kPrivateCopy}) {
    SceneGraph g = effects_scene();
    const std::string before = source(g, ShaderVariant::kRaymarch, a);
    const scene::FlatScene flat_before = scene::flatten_scene(g);
    ASSERT_TRUE(g.set_params(first_of(g, NodeKind::kTwist), {{"rate", {-7.5f}}, {"radius", {3.0f}}}).ok());
    ASSERT_TRUE(g.set_params(first_of(g, NodeKind::kHyperize), {{"exponent", {9.0f}}, {"axis", {2}}}).ok());
    ASSERT_TRUE(g.set_params(first_of(g, NodeKind::kMorph), {{"weights", {0, 0, 1}}}).ok());
    ASSERT_TRUE(g.set_params(first_of(g, NodeKind::kBlend), {{"center", {1, 2, 3}}, {"radius", {0.3f}}}).ok());
    ASSERT_TRUE(g.set_params(first_of(g, NodeKind::kDisplace), {{"octaves", {8}}, {"amplitude", {-1}}}).ok());
    ASSERT_TRUE(g.set_params(first_of(g, NodeKind::kHalfSpace), {{"axis", {0}}, {"flip", {1}}}).ok());
    ASSERT_TRUE(g.set_render_settings({{"deceleration", {1e4f}}}).ok());
    EXPECT_EQ(source(g, ShaderVariant::kRaymarch, a), before);
    EXPECT_NE(scene::scene_lipschitz(scene::flatten_scene(g)), scene::scene_lipschitz(flat_before));
  }
}

TEST(ShaderGenerator, GlslFloatsReadBackBitForBit) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-1e4f, 1e4f);
  std::vector<float> values = {0.0f, -0.0f, 1.0f, 0.1f, 1e-4f, 3.4e38f, 1.17549435e-38f, 16777217.0f};
  for (int i = 0; i < 2000; ++i) values.push_back(u(rng) * std::pow(10.0f, float(int(rng() % 12)) - 8.0f));
  const std::regex literal(R"(-?([0-9]+\.[0-9]*|[0-9]+(\.[0-9]*)?e[-+]?[0-9]+))");
  for (float v : values) {
    const std::string text = glsl_float(v);
    EXPECT_TRUE(std::regex_match(text, literal)) << text;  // a float literal, never an int
    float back = 0;
    std::from_chars(text.data(), text.data() + text.size(), back);
    EXPECT_EQ(std::memcmp(&back, &v, sizeof v), 0) << text;
  }
  EXPECT_EQ(glsl_float(1.0f), "1.0");
  EXPECT_EQ(glsl_float(0.1f), "0.1");
}

TEST(ShaderGenerator, LiteralSpecializationPrintsTheCurrentValues) {
  SceneGraph g = scene::make_demo_scene();
  const std::string before = source(g, ShaderVariant::kRaymarch, ParamAccess::kLiterals);
  ASSERT_TRUE(g.set_params(first_of(g, NodeKind::kSphere), {{"radius", {1.2345f}}}).ok());
  const std::string after = source(g, ShaderVariant::kRaymarch, ParamAccess::kLiterals);
  EXPECT_NE(before, after);  // by design: this variant is recompiled for every edit
  EXPECT_NE(after.find("vec4(1.2345, 0.0, 0.0, 0.0)"), std::string::npos);
}

// ---------------------------------------------------------------------------------------
// Distance grids (§3.9): shaders/sdf/grid.glsl and sd_grid calls, only where grids are.

std::shared_ptr<sdf::DistanceGrid> flat_grid(float value) {
  auto g = std::make_shared<sdf::DistanceGrid>();
  g->size = {3, 4, 5};
  g->spacing = 0.5f;
  g->values.assign(60, value);
  return g;
}

scene::AssetId add_grid(SceneGraph& g, float value) {
  scene::Asset a;
  a.name = "G";
  a.grid = flat_grid(value);
  auto id = g.add_asset(a);
  EXPECT_TRUE(id.ok());
  return id.ok() ? id.value() : scene::kNoAsset;
}

TEST(ShaderGenerator, TheGridLibraryIsEmittedOnlyForScenesWithGrids) {
  SceneGraph g = scene::make_demo_scene();
  EXPECT_EQ(source(g).find(kGridAtlasName), std::string::npos);
  // A grid node naming nothing is the empty field: still no sampler.
  auto none = g.add_node({NodeKind::kDistanceGrid, scene::kNoNode, -1, "", {}, {}});
  ASSERT_TRUE(none.ok());
  EXPECT_EQ(source(g).find(kGridAtlasName), std::string::npos);
  const scene::AssetId a = add_grid(g, 0.25f);
  ASSERT_TRUE(g.set_params(none.value(), {{"grid", {float(a)}}}).ok());
  for (ShaderVariant v : {ShaderVariant::kRaymarch, ShaderVariant::kProbe}) {
    const std::string s = source(g, v);
    const size_t lib = s.find("uniform sampler3D dfm_grid_atlas;");
    ASSERT_NE(lib, std::string::npos);
    EXPECT_EQ(s.find("float sd_grid(", s.find("float sd_grid(") + 1), std::string::npos);  // once
    EXPECT_LT(s.find("float sd_grid("), s.find("vec2 dfm_scene(vec3 p0)"));
    EXPECT_NE(s.find("textureLod(dfm_grid_atlas"), std::string::npos);
    // The call reads the node's three contiguous geometry slots (flatten.h).
    const scene::FlatScene flat = scene::flatten_scene(g);
    uint32_t slot = 0;
    for (const sdf::Instruction& ins : flat.program.code)
      if (ins.op == sdf::OpCode::kGrid) slot = ins.slot;
    const std::string call = "sd_grid(p0, DFM_P(" + std::to_string(slot) + "), DFM_P(" + std::to_string(slot + 1) +
                             "), DFM_P(" + std::to_string(slot + 2) + "))";
    EXPECT_NE(s.find(call), std::string::npos) << call;
  }
}

TEST(ShaderGenerator, GridColourAndOtherGridsLeaveTheSource) {
  SceneGraph g;
  const scene::AssetId a = add_grid(g, 0.25f), b = add_grid(g, -1.0f);
  auto n = g.add_node({NodeKind::kDistanceGrid, scene::kNoNode, -1, "", {{"grid", {float(a)}}}, {}});
  ASSERT_TRUE(n.ok());
  const std::string before = source(g, ShaderVariant::kRaymarch, ParamAccess::kPrivateCopy);
  ASSERT_TRUE(g.set_params(n.value(), {{"color", {0.1f, 0.9f, 0.1f}}}).ok());
  EXPECT_EQ(source(g, ShaderVariant::kRaymarch, ParamAccess::kPrivateCopy), before);
  // Another grid of the same count is other numbers in the same slots and another atlas:
  // the graph calls it a topology change (the atlas must follow), the source is the same.
  ASSERT_TRUE(g.set_params(n.value(), {{"grid", {float(b)}}}).ok());
  EXPECT_EQ(source(g, ShaderVariant::kRaymarch, ParamAccess::kPrivateCopy), before);
  // The private copy holds the three geometry slots, not the colour.
  const scene::FlatScene flat = scene::flatten_scene(g);
  ASSERT_EQ(flat.leaves.size(), 1u);
  const std::string color = "dfm_p[" + std::to_string(flat.leaves[0].color_slot) + "] = ";
  EXPECT_EQ(before.find(color), std::string::npos);
  for (uint32_t k = 0; k < 3; ++k) {
    const std::string copied = "dfm_p[" + std::to_string(flat.slots[0].first + k) + "] = ";
    EXPECT_NE(before.find(copied), std::string::npos) << copied;
  }
}

}  // namespace
}  // namespace dfm::codegen
