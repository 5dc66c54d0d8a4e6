// The node catalogue (CONVENTIONS.md §2) against node_kinds.def, its own ranges and the
// thesis's classification of each distance function (exact or a bound).
#include <algorithm>
#include <cmath>
#include <cstring>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "scene/catalogue.h"
#include "scene/graph.h"

namespace dfm::scene {
namespace {

struct DefEntry {
  NodeKind kind;
  uint32_t number;
  const char* name;
};

// node_kinds.def expanded independently of the enum, so a kind added there but not to
// build_catalogue() (or given another number or name) is caught here.
const std::vector<DefEntry>& def_entries() {
  static const std::vector<DefEntry> kEntries = {
#define DFM_NODE_KIND(e, n, s) {NodeKind::e, n, s},
#include "scene/node_kinds.def"
#undef DFM_NODE_KIND
  };
  return kEntries;
}

TEST(Catalogue, EveryDefKindAppearsExactlyOnceWithItsNumberAndName) {
  const auto& cat = catalogue();
  ASSERT_EQ(cat.size(), def_entries().size()) << "catalogue and node_kinds.def disagree";
  for (const DefEntry& e : def_entries()) {
    int found = 0;
    for (const KindSpec& s : cat) {
      if (s.kind != e.kind) continue;
      ++found;
      EXPECT_EQ(uint32_t(s.kind), e.number) << e.name;
      EXPECT_STREQ(s.name, e.name);
    }
    EXPECT_EQ(found, 1) << e.name;
  }
}

TEST(Catalogue, NumbersNamesAndDisplayNamesAreUnique) {
  std::set<uint32_t> numbers;
  std::set<std::string> names, display;
  for (const KindSpec& s : catalogue()) {
    EXPECT_TRUE(numbers.insert(uint32_t(s.kind)).second) << s.name;
    EXPECT_TRUE(names.insert(s.name).second) << s.name;
    // Default node names are "<display> <n>": two kinds sharing a prefix would share names.
    EXPECT_TRUE(display.insert(s.display_name).second) << s.display_name;
    ASSERT_NE(s.equation, nullptr) << s.name;
    EXPECT_GT(std::strlen(s.equation), 0u) << s.name;
    EXPECT_GE(s.lipschitz, 1.0f) << s.name;  // the renderer divides by it
  }
}

TEST(Catalogue, FindKindByNameAndByEnumAgree) {
  for (const KindSpec& s : catalogue()) {
    EXPECT_EQ(find_kind(s.kind), &s) << s.name;
    EXPECT_EQ(find_kind(std::string_view(s.name)), &s) << s.name;
    EXPECT_EQ(&kind_spec(s.kind), &s) << s.name;
  }
  EXPECT_EQ(find_kind(NodeKind(999)), nullptr);
  EXPECT_EQ(find_kind(NodeKind(0)), nullptr);
  EXPECT_EQ(find_kind(std::string_view("blob")), nullptr);
  EXPECT_EQ(find_kind(std::string_view("")), nullptr);
  EXPECT_EQ(find_kind(std::string_view("Sphere")), nullptr);  // names are case-sensitive
  EXPECT_EQ(find_kind(std::string_view("sphere ")), nullptr);
}

TEST(Catalogue, ComponentCounts) {
  EXPECT_EQ(component_count(ParamType::kFloat), 1);
  EXPECT_EQ(component_count(ParamType::kInt), 1);
  EXPECT_EQ(component_count(ParamType::kBool), 1);
  EXPECT_EQ(component_count(ParamType::kVec3), 3);
  EXPECT_EQ(component_count(ParamType::kColor), 3);
  EXPECT_EQ(component_count(ParamType::kQuat), 4);
  std::set<std::string> type_names;
  for (ParamType t : {ParamType::kFloat, ParamType::kInt, ParamType::kBool, ParamType::kVec3,
                      ParamType::kColor, ParamType::kQuat})
    EXPECT_TRUE(type_names.insert(param_type_name(t)).second) << param_type_name(t);
}

TEST(Catalogue, DefaultsLieInRangeAndValidate) {
  for (const KindSpec& s : catalogue()) {
    std::set<std::string> param_names;
    for (const ParamSpec& p : s.params) {
      EXPECT_TRUE(param_names.insert(p.name).second) << s.name << "." << p.name;
      EXPECT_LE(p.min, p.max) << s.name << "." << p.name;
      for (int c = 0; c < component_count(p.type); ++c) {
        const float v = p.value[size_t(c)];
        EXPECT_TRUE(std::isfinite(v)) << s.name << "." << p.name;
        EXPECT_GE(v, p.min) << s.name << "." << p.name << "[" << c << "]";
        EXPECT_LE(v, p.max) << s.name << "." << p.name << "[" << c << "]";
      }
      std::vector<float> v(p.value.begin(), p.value.begin() + component_count(p.type));
      const std::vector<float> before = v;
      Status st = validate_param(p, v);
      EXPECT_TRUE(st.ok()) << s.name << "." << p.name << ": " << (st.ok() ? "" : st.message());
      // Defaults are stored as they are; a quaternion default must already be unit length.
      EXPECT_EQ(v, before) << s.name << "." << p.name;
    }
    const std::vector<float> values = default_values(s);
    Status st = validate_node_values(s, values);
    EXPECT_TRUE(st.ok()) << s.name << ": " << (st.ok() ? "" : st.message());
  }
}

TEST(Catalogue, DefaultValuesAndOffsetsFollowCatalogueOrder) {
  for (const KindSpec& s : catalogue()) {
    const std::vector<float> values = default_values(s);
    size_t total = 0;
    for (size_t i = 0; i < s.params.size(); ++i) {
      const ParamSpec& p = s.params[i];
      ASSERT_EQ(value_offset(s, int(i)), total) << s.name << "." << p.name;
      for (int c = 0; c < component_count(p.type); ++c)
        EXPECT_EQ(values.at(total + size_t(c)), p.value[size_t(c)]) << s.name << "." << p.name;
      EXPECT_EQ(find_param(s, p.name), int(i));
      total += size_t(component_count(p.type));
    }
    EXPECT_EQ(values.size(), total) << s.name;
    EXPECT_EQ(value_offset(s, int(s.params.size())), total) << s.name;
    EXPECT_EQ(find_param(s, "no_such_parameter"), -1);
  }
}

TEST(Catalogue, ChildrenRulesByCategory) {
  for (const KindSpec& s : catalogue()) {
    EXPECT_GE(s.min_children, 0) << s.name;
    if (s.max_children >= 0) {
      EXPECT_LE(s.min_children, s.max_children) << s.name;
    }
    switch (s.category) {
      case NodeCategory::kPrimitive:
      case NodeCategory::kLight:
      case NodeCategory::kMaterial:
        EXPECT_EQ(s.min_children, 0) << s.name;
        EXPECT_EQ(s.max_children, 0) << s.name;  // leaves
        break;
      case NodeCategory::kTransform:
        EXPECT_EQ(s.min_children, 1) << s.name;  // a transform of nothing is meaningless
        EXPECT_EQ(s.max_children, -1) << s.name;
        break;
      case NodeCategory::kOperator:
        EXPECT_GE(s.min_children, 1) << s.name;
        // Unlimited, but for the operators whose equation fixes the operands: the blend
        // of eq. 3.19 has two, the morph one weight per child in a vec3.
        if (s.kind == NodeKind::kBlend) {
          EXPECT_EQ(s.min_children, 2);
          EXPECT_EQ(s.max_children, 2);
        } else if (s.kind == NodeKind::kMorph) {
          EXPECT_EQ(s.min_children, 2);
          EXPECT_EQ(s.max_children, 3);
          const int w = find_param(s, "weights");
          ASSERT_GE(w, 0);
          EXPECT_EQ(component_count(s.params[size_t(w)].type), s.max_children);
        } else {
          EXPECT_EQ(s.max_children, -1) << s.name;
        }
        break;
      case NodeCategory::kRoot:
        EXPECT_EQ(s.min_children, 2) << s.name;  // "Distance Field" and "Lighting", §5.4
        EXPECT_EQ(s.max_children, 2) << s.name;
        break;
      case NodeCategory::kDistanceField:
      case NodeCategory::kLighting:
        EXPECT_EQ(s.min_children, 0) << s.name;  // an empty scene is valid
        EXPECT_EQ(s.max_children, -1) << s.name;
        break;
    }
  }
  // Intersection and difference need two operands (eq. 3.16, 3.17).
  EXPECT_EQ(kind_spec(NodeKind::kIntersection).min_children, 2);
  EXPECT_EQ(kind_spec(NodeKind::kDifference).min_children, 2);
}

TEST(Catalogue, ExactIfParamKindsNameAnExistingBoolParam) {
  int exact_if = 0;
  for (const KindSpec& s : catalogue()) {
    if (s.exactness != Exactness::kExactIfParam) {
      EXPECT_EQ(s.exact_param, nullptr) << s.name;
      continue;
    }
    ++exact_if;
    ASSERT_NE(s.exact_param, nullptr) << s.name;
    const int i = find_param(s, s.exact_param);
    ASSERT_GE(i, 0) << s.name << " names missing parameter " << s.exact_param;
    EXPECT_EQ(s.params[size_t(i)].type, ParamType::kBool) << s.name;
  }
  EXPECT_GE(exact_if, 1);  // the box (eq. 3.3 / 3.4)
}

TEST(Catalogue, ExactnessFollowsTheThesis) {
  // §3.4: sphere, plane and torus are exact; the cropped cylinder (eq. 3.5) and the
  // clipped cone (eq. 3.6) are bounds. §3.5: rigid motions and uniform scaling keep the
  // distance exact; non-uniform scaling only gives a bound (eq. 3.13). §3.6: min/max
  // of distances are bounds in general.
  EXPECT_EQ(kind_spec(NodeKind::kSphere).exactness, Exactness::kExact);
  EXPECT_EQ(kind_spec(NodeKind::kPlane).exactness, Exactness::kExact);
  EXPECT_EQ(kind_spec(NodeKind::kTorus).exactness, Exactness::kExact);
  EXPECT_EQ(kind_spec(NodeKind::kCylinder).exactness, Exactness::kBound);
  EXPECT_EQ(kind_spec(NodeKind::kCone).exactness, Exactness::kBound);
  EXPECT_EQ(kind_spec(NodeKind::kBox).exactness, Exactness::kExactIfParam);
  EXPECT_EQ(kind_spec(NodeKind::kRigidTransform).exactness, Exactness::kExact);
  EXPECT_EQ(kind_spec(NodeKind::kUniformScale).exactness, Exactness::kExact);
  EXPECT_EQ(kind_spec(NodeKind::kScale).exactness, Exactness::kBound);
  EXPECT_EQ(kind_spec(NodeKind::kUnion).exactness, Exactness::kBound);
  EXPECT_EQ(kind_spec(NodeKind::kIntersection).exactness, Exactness::kBound);
  EXPECT_EQ(kind_spec(NodeKind::kDifference).exactness, Exactness::kBound);
}

TEST(Catalogue, EveryPrimitiveHasAColourTheRendererCanRead) {
  // The flattener packs each leaf's "color" into a slot of its own (flatten.h).
  for (const KindSpec& s : catalogue()) {
    if (s.category != NodeCategory::kPrimitive) continue;
    const int i = find_param(s, "color");
    ASSERT_GE(i, 0) << s.name;
    EXPECT_EQ(s.params[size_t(i)].type, ParamType::kColor) << s.name;
  }
}

TEST(Catalogue, SizesAreStrictlyPositive) {
  // Zero-size objects are rejected: every length-like range starts above zero.
  for (const auto& [kind, param] : std::vector<std::pair<NodeKind, const char*>>{
           {NodeKind::kSphere, "radius"},        {NodeKind::kBox, "size"},
           {NodeKind::kCylinder, "radius"},      {NodeKind::kCylinder, "height"},
           {NodeKind::kCone, "radius"},          {NodeKind::kCone, "height"},
           {NodeKind::kTorus, "outer_radius"},   {NodeKind::kTorus, "inner_radius"},
           {NodeKind::kUniformScale, "factor"},  {NodeKind::kScale, "factors"}}) {
    const KindSpec& s = kind_spec(kind);
    const int i = find_param(s, param);
    ASSERT_GE(i, 0) << s.name << "." << param;
    EXPECT_GT(s.params[size_t(i)].min, 0.0f) << s.name << "." << param;
    std::vector<float> zero(size_t(component_count(s.params[size_t(i)].type)), 0.0f);
    EXPECT_FALSE(validate_param(s.params[size_t(i)], zero).ok()) << s.name << "." << param;
  }
}

TEST(RenderSettings, DefaultsValidateAndAreScalars) {
  std::set<std::string> names;
  for (const ParamSpec& p : render_setting_specs()) {
    EXPECT_TRUE(names.insert(p.name).second) << p.name;
    // RenderSettings holds one number per setting; unpack_render_settings relies on it.
    EXPECT_EQ(component_count(p.type), 1) << p.name;
    EXPECT_LE(p.min, p.max) << p.name;
    std::vector<float> v{p.value[0]};
    Status st = validate_param(p, v);
    EXPECT_TRUE(st.ok()) << p.name << ": " << (st.ok() ? "" : st.message());
  }
}

TEST(RenderSettings, UnpackMapsEverySettingByName) {
  // Give every setting a distinct valid value and check each field reads the setting of
  // its own name, so a reordering of the spec list or of unpack is caught.
  const auto& specs = render_setting_specs();
  std::vector<float> values;
  auto value_of = [&](const char* name) {
    for (size_t i = 0; i < specs.size(); ++i)
      if (std::string(specs[i].name) == name) return values.at(i);
    ADD_FAILURE() << "no render setting " << name;
    return -1.0f;
  };
  for (size_t i = 0; i < specs.size(); ++i) {
    const ParamSpec& p = specs[i];
    // Distinct and in range: integer i + 1, floats step through [min, max].
    float v = p.type == ParamType::kFloat ? p.min + (p.max - p.min) * float(i + 1) / 64.0f
                                          : std::clamp(float(i + 1), p.min, p.max);
    std::vector<float> check{v};
    ASSERT_TRUE(validate_param(p, check).ok()) << p.name;
    values.push_back(v);
  }
  const RenderSettings r = unpack_render_settings(values);
  EXPECT_EQ(r.max_steps, int(value_of("max_steps")));
  EXPECT_EQ(r.epsilon, value_of("epsilon"));
  EXPECT_EQ(r.max_distance, value_of("max_distance"));
  EXPECT_EQ(r.step_factor, value_of("step_factor"));
  EXPECT_EQ(r.normal_h, value_of("normal_h"));
  EXPECT_EQ(r.shadow_steps, int(value_of("shadow_steps")));
  EXPECT_EQ(r.ao_samples, int(value_of("ao_samples")));
  EXPECT_EQ(r.ao_step, value_of("ao_step"));
  EXPECT_EQ(r.ao_k1, value_of("ao_k1"));
  EXPECT_EQ(r.ao_k2, value_of("ao_k2"));
  EXPECT_EQ(r.deceleration, value_of("deceleration"));
  EXPECT_EQ(specs.size(), 11u);  // one per RenderSettings field
}

TEST(ValidateParam, RejectsNonFiniteOutOfRangeAndMalformedValues) {
  const ParamSpec& radius = kind_spec(NodeKind::kSphere).params[0];
  auto msg = [](const ParamSpec& p, std::vector<float> v) {
    Status s = validate_param(p, v);
    return s.ok() ? std::string("<ok>") : s.message();
  };
  EXPECT_NE(msg(radius, {std::nanf("")}).find("radius"), std::string::npos);
  EXPECT_NE(msg(radius, {INFINITY}).find("infinite"), std::string::npos);
  EXPECT_NE(msg(radius, {-INFINITY}).find("infinite"), std::string::npos);
  // The message names the parameter, its range and the offending value (graph.h).
  const std::string range = msg(radius, {-1.0f});
  EXPECT_EQ(range.rfind("radius must be in [", 0), 0u) << range;
  EXPECT_NE(range.find(", 10000], got -1"), std::string::npos) << range;
  EXPECT_NE(msg(radius, {1.0f, 2.0f}).find("1 component"), std::string::npos);
  EXPECT_NE(msg(radius, {}).find("radius"), std::string::npos);
  EXPECT_EQ(msg(radius, {1e-4f}), "<ok>");  // the range is inclusive
  EXPECT_EQ(msg(radius, {1e4f}), "<ok>");
  EXPECT_NE(msg(radius, {std::nextafter(1e4f, INFINITY)}), "<ok>");
}

TEST(ValidateParam, NormalizesQuaternions) {
  const KindSpec& t = kind_spec(NodeKind::kRigidTransform);
  const ParamSpec& rotation = t.params[size_t(find_param(t, "rotation"))];
  std::vector<float> q{0.0f, 0.0f, 1.0f, 1.0f};
  ASSERT_TRUE(validate_param(rotation, q).ok());
  EXPECT_NEAR(q[0], 0.0f, 1e-7f);
  EXPECT_NEAR(q[2], std::sqrt(0.5f), 1e-6f);
  EXPECT_NEAR(q[3], std::sqrt(0.5f), 1e-6f);
  std::vector<float> zero{0, 0, 0, 0};
  Status s = validate_param(rotation, zero);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("rotation"), std::string::npos);
  EXPECT_NE(s.message().find("zero"), std::string::npos);
}

}  // namespace
}  // namespace dfm::scene

namespace dfm::scene {
namespace {

// Issue 17 item 6: a kind's catalogue row says how it lowers into the flat program, and
// that row is complete: the instruction fits the category, the slots hold what the
// instruction reads, every own parameter is packed (by a field or the kind's function),
// and primitives say how they are textured.
TEST(Catalogue, EveryKindInTheFieldHasACompleteLowering) {
  const std::vector<ParamSpec>& appearance = appearance_params();
  for (const KindSpec& s : catalogue()) {
    SCOPED_TRACE(s.name);
    const Lowering& l = s.lowering;
    const bool field = s.category == NodeCategory::kPrimitive || s.category == NodeCategory::kTransform ||
                       s.category == NodeCategory::kOperator;
    EXPECT_EQ(l.in_field, field);
    if (!field) {
      EXPECT_TRUE(l.fields.empty());
      EXPECT_EQ(l.pack, nullptr);
      EXPECT_EQ(l.slots, 0);
      EXPECT_EQ(l.lipschitz_rule, s.kind == NodeKind::kDistanceField ? LipschitzRule::kLargest : LipschitzRule::kFactor);
      continue;
    }
    const sdf::OpRow& row = sdf::op_row(l.op);
    switch (s.category) {
      case NodeCategory::kPrimitive: EXPECT_EQ(row.role, sdf::OpRole::kLeaf); break;
      case NodeCategory::kTransform: EXPECT_EQ(row.role, sdf::OpRole::kPush); break;
      case NodeCategory::kOperator:
        EXPECT_TRUE(row.role == sdf::OpRole::kFold || row.role == sdf::OpRole::kModifier);
        break;
      case NodeCategory::kRoot: case NodeCategory::kDistanceField: case NodeCategory::kLighting:
      case NodeCategory::kLight: case NodeCategory::kMaterial:
        ADD_FAILURE();
        break;
    }
    EXPECT_NE(row.form, sdf::OpForm::kEmpty) << "the empty field is no kind's instruction";
    EXPECT_GE(l.slots, row.slots) << "fewer slots than the instruction reads";
    if (sdf::is_scaling_push(l.op)) {
      EXPECT_LT(l.factor_slot, l.slots);
    } else {
      EXPECT_EQ(l.factor_slot, 0);
    }
    // Fields lie in the own slots and never overlap.
    uint32_t written[8] = {};
    for (const PackField& f : l.fields) {
      ASSERT_LT(f.slot, 8);
      ASSERT_GE(find_param(s, f.param), 0) << f.param;
      for (uint8_t c = 0; c < f.count; ++c) {
        const uint32_t bit = 1u << (f.at + c);
        EXPECT_EQ(written[f.slot] & bit, 0u) << f.param << " overlaps another field";
        written[f.slot] |= bit;
      }
    }
    // Every own parameter (not the appearance a primitive shares) is packed.
    const size_t own = s.params.size() - (s.category == NodeCategory::kPrimitive ? appearance.size() : 0);
    for (size_t i = 0; i < own; ++i) {
      // A primitive's colour goes to its first appearance slot, with the appearance.
      if (s.category == NodeCategory::kPrimitive && std::strcmp(s.params[i].name, "color") == 0) continue;
      const bool in_fields = std::any_of(l.fields.begin(), l.fields.end(), [&](const PackField& f) {
        return std::strcmp(f.param, s.params[i].name) == 0;
      });
      const bool grid = row.form == sdf::OpForm::kGrid;  // packs its asset's samples
      EXPECT_TRUE(in_fields || l.pack || grid) << s.params[i].name << " reaches no slot";
    }
    if (s.category == NodeCategory::kPrimitive) {
      EXPECT_NE(l.mapping, Mapping::kAuto);
      EXPECT_EQ(l.mapping_box != nullptr, row.form != sdf::OpForm::kGrid) << "texture box";
    } else {
      EXPECT_EQ(l.mapping_box, nullptr);
    }
    if (s.category != NodeCategory::kTransform) {
      EXPECT_EQ(l.object_matrix, nullptr);
    }
  }
}

}  // namespace
}  // namespace dfm::scene
