// The instruction table (sdf/ops.h, issue 17 item 6): every OpCode has a complete row,
// the row's argument list matches the GLSL function it names (parsed from the embedded
// shaders/sdf/*.glsl), and the CPU evaluator and the GLSL generator both follow the row:
// the CPU value equals a hand-written call of the C++ twin with the documented slot
// layout, and the generated line is the row's function applied to the row's slots.
#include <map>
#include <regex>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include <gtest/gtest.h>

#include "codegen/shader_generator.h"
#include "scene/flatten.h"
#include "sdf/evaluator.h"
#include "sdf/glsl.h"
#include "sdf/ops.h"

namespace dfm::shader_sources {
std::string_view find(std::string_view path);  // embedded at build time (shaders/)
}

namespace dfm::sdf {
namespace {

using glm::vec2;
using glm::vec3;
using glm::vec4;

std::vector<OpCode> all_ops() {
  std::vector<OpCode> ops;
  for (size_t i = 0; i < kOpCount; ++i) ops.push_back(OpCode(i));
  return ops;
}

TEST(OpTable, EveryOpCodeHasACompleteRowInOrder) {
  std::set<std::string> names;
  for (OpCode op : all_ops()) {
    const OpRow& r = op_row(op);
    SCOPED_TRACE(r.name ? r.name : "(no name)");
    EXPECT_EQ(r.op, op) << "rows out of op_codes.def order";
    ASSERT_NE(r.name, nullptr);
    EXPECT_TRUE(names.insert(r.name).second) << "duplicate row name";
    EXPECT_LE(r.arg_count, kMaxArgs);
    for (uint8_t i = 0; i < r.arg_count; ++i) EXPECT_LT(arg_slot(r.args[i]), r.slots) << "argument beyond the slots read";
    const int blocks = (r.leaf != nullptr) + (r.push != nullptr) + (r.modify != nullptr) + (r.fold != nullptr);
    if (r.form == OpForm::kCall) {
      // A call row: its GLSL function, and exactly the C++ block of its role.
      ASSERT_NE(r.glsl, nullptr);
      EXPECT_EQ(blocks, 1);
      EXPECT_EQ(r.leaf != nullptr, r.role == OpRole::kLeaf);
      EXPECT_EQ(r.push != nullptr, r.role == OpRole::kPush);
      EXPECT_EQ(r.modify != nullptr, r.role == OpRole::kModifier);
      EXPECT_EQ(r.fold != nullptr, r.role == OpRole::kFold);
      EXPECT_NE(r.role, OpRole::kPop);
    } else {
      EXPECT_EQ(blocks, 0) << "a form of its own has no generic CPU block";
      EXPECT_EQ(r.glsl != nullptr, r.form == OpForm::kGrid);
    }
    if (r.role != OpRole::kModifier) {
      EXPECT_FALSE(r.reads_point);
    }
    // Culling: call leaves carry their bound; every other rule is culling's own.
    EXPECT_EQ(r.bound_rule == BoundRule::kLeafBox, r.role == OpRole::kLeaf && r.form == OpForm::kCall);
    EXPECT_EQ(r.bound != nullptr, r.bound_rule == BoundRule::kLeafBox);
    EXPECT_EQ(r.role == OpRole::kPop, r.form == OpForm::kPopPoint || r.form == OpForm::kPopScale);
    EXPECT_EQ(r.role == OpRole::kPop, r.bound_rule == BoundRule::kPop);
  }
}

// `float name(vec3 p, float radius)` -> {"float", "vec3", "float"}.
std::map<std::string, std::vector<std::string>> glsl_signatures() {
  std::map<std::string, std::vector<std::string>> out;
  const std::regex fn(R"((float|vec2|vec3|vec4)\s+(\w+)\s*\(([^)]*)\)\s*\{)");
  const std::regex param(R"((float|vec2|vec3|vec4|uint|int)\s+\w+)");
  for (const char* file : {"sdf/primitives.glsl", "sdf/transforms.glsl", "sdf/operators.glsl", "sdf/grid.glsl",
                           "sdf/texturing.glsl"}) {
    const std::string text(shader_sources::find(file));
    EXPECT_FALSE(text.empty()) << file;
    for (auto it = std::sregex_iterator(text.begin(), text.end(), fn); it != std::sregex_iterator(); ++it) {
      std::vector<std::string> types{(*it)[1]};
      const std::string params = (*it)[3];
      for (auto p = std::sregex_iterator(params.begin(), params.end(), param); p != std::sregex_iterator(); ++p)
        types.push_back((*p)[1]);
      out[(*it)[2]] = types;
    }
  }
  return out;
}

std::string type_of(Swizzle s) {
  switch (s) {
    case Swizzle::kX: case Swizzle::kY: case Swizzle::kZ: case Swizzle::kW: return "float";
    case Swizzle::kXyz: return "vec3";
    case Swizzle::kXyzw: return "vec4";
  }
  return "?";
}

TEST(OpTable, RowArgumentsMatchTheGlslSignature) {
  const auto signatures = glsl_signatures();
  for (OpCode op : all_ops()) {
    const OpRow& r = op_row(op);
    if (!r.glsl) continue;
    SCOPED_TRACE(r.name);
    const auto it = signatures.find(r.glsl);
    ASSERT_NE(it, signatures.end()) << r.glsl << " is not defined in shaders/sdf";
    std::vector<std::string> expected;
    switch (r.role) {
      case OpRole::kLeaf: expected = {"float", "vec3"}; break;
      case OpRole::kPush: expected = {"vec3", "vec3"}; break;
      case OpRole::kModifier:
        expected = {"vec2", "vec2"};
        if (r.reads_point) expected.push_back("vec3");
        break;
      case OpRole::kFold: expected = {"vec2", "vec2", "vec2"}; break;
      case OpRole::kPop: FAIL() << "a pop names no function";
    }
    for (uint8_t i = 0; i < r.arg_count; ++i) expected.push_back(type_of(arg_swizzle(r.args[i])));
    EXPECT_EQ(it->second, expected) << "return type, then parameter types, of " << r.glsl;
  }
}

// ---- CPU and GPU follow the row ----

// The documented slot layouts (op_codes.def, ops.cpp), written out independently of the
// rows: what the CPU must compute for a call leaf or push.
float expected_leaf(OpCode op, vec3 p, const vec4* s) {
  switch (op) {
    case OpCode::kSphere: return glsl::sd_sphere(p, s[0].x);
    case OpCode::kPlane: return glsl::sd_plane(p, vec3(s[0]), s[0].w);
    case OpCode::kBox: return glsl::sd_box(p, vec3(s[0]), s[0].w);
    case OpCode::kCylinder: return glsl::sd_cylinder(p, s[0].x, s[0].y);
    case OpCode::kCone: return glsl::sd_cone(p, s[0].x, s[0].y);
    case OpCode::kTorus: return glsl::sd_torus(p, s[0].x, s[0].y);
    case OpCode::kCapsule: return glsl::sd_capsule(p, s[0].x, s[0].y);
    case OpCode::kRoundedBox: return glsl::sd_rounded_box(p, vec3(s[0]), s[0].w);
    case OpCode::kHexPrism: return glsl::sd_hex_prism(p, s[0].x, s[0].y);
    case OpCode::kEllipsoid: return glsl::sd_ellipsoid(p, vec3(s[0]));
    case OpCode::kHalfSpace: return glsl::sd_half_space(p, s[0].x, s[0].y, s[0].z);
    default: ADD_FAILURE() << "no expectation for call leaf " << op_row(op).name; return 0.0f;
  }
}

vec3 expected_push(OpCode op, vec3 p, const vec4* s) {
  switch (op) {
    case OpCode::kPushRigid: return glsl::tr_rigid(p, s[0], vec3(s[1]));
    case OpCode::kPushAffine: return glsl::tr_rigid_inverse(p, s[0], s[1], s[2]);
    case OpCode::kPushScale: return glsl::tr_scale_point(p, vec3(s[0]));
    case OpCode::kPushRepeat: return glsl::tr_repeat(p, vec3(s[0]));
    case OpCode::kPushRepeatFinite: return glsl::tr_repeat_finite(p, vec3(s[0]), vec3(s[1]));
    case OpCode::kPushMirror: return glsl::tr_mirror(p, vec3(s[0]));
    case OpCode::kPushTwist: return glsl::tr_twist(p, s[0].x);
    case OpCode::kPushBend: return glsl::tr_bend(p, s[0].x);
    case OpCode::kPushHyperize: return glsl::tr_hyperize(p, vec3(s[0]), s[1].x, s[0].w);
    default: ADD_FAILURE() << "no expectation for push " << op_row(op).name; return p;
  }
}

// The GLSL the generator must print for the row's arguments, absolute slots.
std::string glsl_arguments(const OpRow& r, uint32_t slot) {
  std::string out;
  for (uint8_t i = 0; i < r.arg_count; ++i)
    out += ", DFM_P(" + std::to_string(slot + arg_slot(r.args[i])) + ")" + swizzle_suffix(arg_swizzle(r.args[i]));
  return out;
}

// A flat scene around `code` (leaves 0..leaves-1), parameters in [0.5, 1.5] but for
// `fixed` slots, for the straight-line generator and the CPU.
scene::FlatScene flat_of(std::vector<Instruction> code, uint32_t leaves, uint32_t slots) {
  scene::FlatScene flat;
  flat.program.code = std::move(code);
  flat.program.params.assign(slots, vec4(0.0f));
  for (uint32_t i = 0; i < slots; ++i)
    flat.program.params[i] = vec4(0.5f + 0.1f * float(i % 7), 0.6f + 0.07f * float(i % 5), 0.9f, 0.75f);
  for (uint32_t i = 0; i < leaves; ++i) {
    flat.leaves.push_back({scene::NodeId(i + 1), 0});
    flat.program.leaf_pick_ids.push_back(i + 1);
  }
  EXPECT_TRUE(compute_stack_depths(flat.program));
  return flat;
}

std::string scene_source(const scene::FlatScene& flat) {
  codegen::GeneratorOptions o;
  o.evaluation = codegen::SceneEvaluation::kStraightLine;
  o.param_access = codegen::ParamAccess::kDirect;
  return codegen::generate_scene_function(flat, o);
}

const vec3 kPoints[] = {{0.3f, -0.2f, 0.7f}, {1.7f, 0.4f, -0.9f}, {-2.5f, 1.1f, 0.05f}};

TEST(OpTable, CpuAndGpuFollowTheRowForCallLeaves) {
  constexpr uint32_t kSlot = 9;  // any slot: absolute numbering shows in the source
  for (OpCode op : all_ops()) {
    const OpRow& r = op_row(op);
    if (r.role != OpRole::kLeaf || r.form != OpForm::kCall) continue;
    SCOPED_TRACE(r.name);
    const scene::FlatScene flat = flat_of({{op, kSlot, 0}}, 1, kSlot + r.slots);
    const std::string line = std::string("h0 = vec2(") + r.glsl + "(p0" + glsl_arguments(r, kSlot) + "), 0.0);";
    EXPECT_NE(scene_source(flat).find(line), std::string::npos) << "expected " << line;
    for (vec3 p : kPoints)
      EXPECT_EQ(evaluate_distance(flat.program, p, EvalPath::kWhole).distance,
                expected_leaf(op, p, flat.program.params.data() + kSlot));
  }
}

TEST(OpTable, CpuAndGpuFollowTheRowForCallPushes) {
  constexpr uint32_t kSlot = 5;
  for (OpCode op : all_ops()) {
    const OpRow& r = op_row(op);
    if (r.role != OpRole::kPush) continue;
    SCOPED_TRACE(r.name);
    // push; a sphere (radius: the sphere's slot .x) in the pushed frame; pop. Under a
    // rigid transform a box: a sphere there only moves (tr_translate, its own test).
    const uint32_t sphere = kSlot + r.slots;
    const bool box = op == OpCode::kPushRigid;
    const OpCode pop = is_scaling_push(op) ? OpCode::kPopScale : OpCode::kPopPoint;
    const scene::FlatScene flat =
        flat_of({{op, kSlot, 0}, {box ? OpCode::kBox : OpCode::kSphere, sphere, 0}, {pop, kSlot, 0}}, 1, sphere + 1);
    const std::string line = std::string("p1 = ") + r.glsl + "(p0" + glsl_arguments(r, kSlot) + ");";
    EXPECT_NE(scene_source(flat).find(line), std::string::npos) << "expected " << line;
    const vec4* s = flat.program.params.data();
    for (vec3 p : kPoints) {
      const vec3 q = expected_push(op, p, s + kSlot);
      vec2 hit(box ? glsl::sd_box(q, vec3(s[sphere]), s[sphere].w) : glsl::sd_sphere(q, s[sphere].x), 0.0f);
      if (pop == OpCode::kPopScale) hit = glsl::tr_scale_distance(hit, s[kSlot].w);
      EXPECT_EQ(evaluate_distance(flat.program, p, EvalPath::kWhole).distance, hit.x);
    }
  }
}

TEST(OpTable, CpuAndGpuFollowTheRowForCallModifiersAndFolds) {
  constexpr uint32_t kSlot = 4;
  for (OpCode op : all_ops()) {
    const OpRow& r = op_row(op);
    if (r.form != OpForm::kCall || (r.role != OpRole::kModifier && r.role != OpRole::kFold)) continue;
    SCOPED_TRACE(r.name);
    // Spheres of radius slot 0 .x at three offsets (folds) or one sphere (modifiers).
    std::vector<Instruction> code{{OpCode::kSphere, 0, 0}};
    std::string line;
    if (r.role == OpRole::kModifier) {
      code.push_back({op, kSlot, 0});
      line = std::string("h0 = ") + r.glsl + "(h0" + (r.reads_point ? ", p0" : "") + glsl_arguments(r, kSlot) + ");";
    } else {
      code.push_back({OpCode::kBox, 1, 1});
      code.push_back({OpCode::kTorus, 2, 2});
      code.push_back({op, kSlot, 3});
      line = std::string("h0 = ") + r.glsl + "(h0, h2" + glsl_arguments(r, kSlot) + ");";
    }
    scene::FlatScene flat = flat_of(code, r.role == OpRole::kFold ? 3 : 1, kSlot + std::max<uint32_t>(r.slots, 1));
    flat.program.params[kSlot].z = 3.0f;  // a displacement's octaves: a whole number
    EXPECT_NE(scene_source(flat).find(line), std::string::npos) << "expected " << line;
    const vec4* s = flat.program.params.data();
    for (vec3 p : kPoints) {
      vec2 expected(glsl::sd_sphere(p, s[0].x), 0.0f);
      vec2 result = expected;
      if (r.role == OpRole::kModifier) {
        // The same block the evaluator runs, against the hand-written call.
        r.modify(&result, &p, 1, s + kSlot);
        if (op == OpCode::kDilate) expected = glsl::op_dilate(expected, s[kSlot].x);
        if (op == OpCode::kShell) expected = glsl::op_shell(expected, s[kSlot].x);
        if (op == OpCode::kDisplace)
          expected = glsl::op_displace(expected, p, s[kSlot].x, s[kSlot].y, s[kSlot].z);
      } else {
        vec2 hits[3] = {expected, vec2(glsl::sd_box(p, vec3(s[1]), s[1].w), 1.0f),
                        vec2(glsl::sd_torus(p, s[2].x, s[2].y), 2.0f)};
        r.fold(hits, 1, 3, 1, s + kSlot);
        result = hits[0];
        expected = vec2(0.0f);
        const float k = s[kSlot].x;
        vec2 a = vec2(glsl::sd_sphere(p, s[0].x), 0.0f), b = vec2(glsl::sd_box(p, vec3(s[1]), s[1].w), 1.0f),
             c = vec2(glsl::sd_torus(p, s[2].x, s[2].y), 2.0f);
        auto both = [&](auto f) { return f(f(a, b), c); };
        switch (op) {
          case OpCode::kUnion: expected = both(glsl::op_union); break;
          case OpCode::kIntersection: expected = both(glsl::op_intersection); break;
          case OpCode::kDifference: expected = both(glsl::op_difference); break;
          case OpCode::kSmoothUnion: expected = both([k](vec2 x, vec2 y) { return glsl::op_smooth_union(x, y, k); }); break;
          case OpCode::kSmoothIntersection:
            expected = both([k](vec2 x, vec2 y) { return glsl::op_smooth_intersection(x, y, k); });
            break;
          case OpCode::kSmoothDifference:
            expected = both([k](vec2 x, vec2 y) { return glsl::op_smooth_difference(x, y, k); });
            break;
          case OpCode::kChamferUnion: expected = both([k](vec2 x, vec2 y) { return glsl::op_chamfer_union(x, y, k); }); break;
          case OpCode::kChamferIntersection:
            expected = both([k](vec2 x, vec2 y) { return glsl::op_chamfer_intersection(x, y, k); });
            break;
          case OpCode::kChamferDifference:
            expected = both([k](vec2 x, vec2 y) { return glsl::op_chamfer_difference(x, y, k); });
            break;
          default: ADD_FAILURE() << "no expectation for fold " << r.name;
        }
      }
      EXPECT_EQ(result, expected);
      EXPECT_EQ(evaluate_distance(flat.program, p, EvalPath::kWhole).distance, expected.x);
    }
  }
}

}  // namespace
}  // namespace dfm::sdf
