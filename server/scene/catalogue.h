// The node catalogue: every node kind with its parameters (defaults, valid ranges), its
// children rule and whether its distance is exact or a bound (CONVENTIONS.md §2). The
// scene graph validates against it, files are read and written by it, and the flattener
// (flatten.h) and code generator expand it.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string_view>
#include <vector>

#include "sdf/glsl.h"

#include <glm/mat4x4.hpp>

#include "sdf/ops.h"

namespace dfm::scene {

enum class NodeKind : uint32_t {
#define DFM_NODE_KIND(e, n, s) e = n,
#include "scene/node_kinds.def"
#undef DFM_NODE_KIND
};

enum class NodeCategory {
  kRoot,           // the single root
  kDistanceField,  // "Distance Field": holds primitives, transforms, operators (a union)
  kLighting,       // "Lighting": holds lights and materials; global lighting settings
  kPrimitive,      // a leaf with a distance function
  kTransform,      // changes the domain of its children (their union)
  kOperator,       // combines its children (Boolean operators)
  kLight,          // a light under Lighting
  kMaterial,       // a material under Lighting (§5.9): colour, image or solid texture
};

enum class ParamType {
  kFloat,  // 1 component
  kInt,    // 1 component holding an integer (enumerations)
  kBool,   // 1 component, 0 or 1
  kVec3,   // 3 components
  kColor,  // 3 components in [0, 1] (linear RGB)
  kQuat,   // 4 components (x, y, z, w), normalized on write; zero length is rejected
};

int component_count(ParamType type);
const char* param_type_name(ParamType type);

struct ParamSpec {
  const char* name;             // the thesis's name, used in files, proto and Python
  ParamType type;
  std::array<float, 4> value;   // default
  float min;                    // inclusive range of every component
  float max;
  const char* doc;
  // What a user interface shows ("Outer radius"; `name` goes into its tooltip). Filled in
  // by catalogue(), appearance_params() and render_setting_specs() for every spec they
  // return (param_display_name); rows need not spell it.
  const char* display_name = nullptr;
};

// The display name of the parameter called `name` (the same word means the same thing in
// every kind), or `name` itself for one the table does not know yet.
const char* param_display_name(const char* name);

enum class Exactness {
  kExact,         // the Euclidean distance
  kBound,         // divided by its Lipschitz factor (1 for most), never above the Euclidean
                  // distance: safe for sphere tracing (§4.2.2)
  kExactIfParam,  // exact when the bool parameter `exact_param` is set, a bound otherwise
};

// Texture parameterizations (§4.5.1), the values of a primitive's `mapping`.
enum class Mapping : int {
  kAuto = 0, kSphere = 1, kBox = 2, kCylinder = 3, kTorus = 4, kBoundingBox = 5, kPlanar = 6,
};

struct KindSpec;

// Read access to one node's parameter values (flattened in catalogue order) by name, for
// the kinds' packing and mapping functions. Names are the catalogue's; an unknown name is
// a programmer error (DFM_CHECK).
class ParamValues {
 public:
  ParamValues(const KindSpec& spec, const float* values) : spec_(spec), values_(values) {}
  float f(std::string_view name) const { return values_[offset(name)]; }
  glm::vec3 v3(std::string_view name) const;
  glm::vec4 v4(std::string_view name) const;

 private:
  size_t offset(std::string_view name) const;
  const KindSpec& spec_;
  const float* values_;
};

// Copies parameter `param` (all its components) into the node's slot `slot` from
// component `at`. `offset` and `count` are filled in when the catalogue is built.
struct PackField {
  const char* param;
  uint8_t slot;
  uint8_t at;
  uint16_t offset = 0;  // in the node's values
  uint8_t count = 0;    // components
};

// Writes a node's own slots from its values where they are not plain copies (a
// normalized normal, an inverse matrix). `children`: the node's number of children.
using PackFunction = void (*)(const ParamValues& values, size_t children, glm::vec4* slots);
// A primitive's texture box (texturing.glsl, §4.5.1): centre and half extents in its frame.
using MappingBoxFunction = void (*)(const ParamValues& values, glm::vec3* centre, glm::vec3* ext);

// A transform's object-to-parent matrix (the manipulators' frames, manipulator.h).
using ObjectMatrixFunction = glm::mat4 (*)(const ParamValues& values);

// How the flattener composes the factor of a node (§4.2.2) from its children's.
enum class LipschitzRule {
  kFactor,    // the kind's constant `lipschitz` times the largest child factor
  kLargest,   // the largest child factor (the Distance Field)
  kTwist,     // twist_lipschitz(rate, radius) times the largest (twist, bend)
  kHyperize,  // hyperize_lipschitz(exponent) times the largest
  kDisplace,  // the largest plus |amplitude| fbm_gradient_bound(frequency, octaves)
  kMorph,     // the weighted mean of the children's
  kBlend,     // blend_lipschitz of the children and their gap at the centre
};

// How a kind compiles into the flat program (scene/flatten.h): the instruction it
// becomes, the slots it owns and how its parameters fill them. The instruction's own
// row (sdf/ops.h) says how the evaluator, the shader and culling treat it; together the
// two rows are everything the pipeline knows about a kind.
struct Lowering {
  bool in_field = false;  // becomes an instruction (primitives, transforms, operators)
  // The leaf (primitives), push (transforms), modifier (effects) or fold (Booleans). A
  // transform's children are unioned between its push and the pop; an effect's children
  // are unioned, then modified.
  sdf::OpCode op = sdf::OpCode::kEmpty;
  uint8_t slots = 0;  // own slots; a primitive's kAppearanceSlots follow them
  std::vector<PackField> fields;  // copied into the own slots (zeroed first) ...
  PackFunction pack = nullptr;    // ... then this, where set
  // Transforms closed by kPopScale: the own slot whose .w is the distance factor.
  uint8_t factor_slot = 0;
  LipschitzRule lipschitz_rule = LipschitzRule::kFactor;
  // Primitives: the parameterization `mapping` 0 stands for, and the texture box. A grid
  // (sdf::OpForm::kGrid) takes its box from its samples instead.
  Mapping mapping = Mapping::kBoundingBox;
  MappingBoxFunction mapping_box = nullptr;
  // Transforms a manipulator edits: object to parent. nullptr: the identity (shear,
  // repetitions and bends move the manipulator nowhere).
  ObjectMatrixFunction object_matrix = nullptr;
};

struct KindSpec {
  NodeKind kind;
  const char* name;          // file/proto name: "sphere"
  const char* display_name;  // default name prefix: "Sphere" -> "Sphere 1"
  NodeCategory category;
  std::vector<ParamSpec> params;
  int min_children;  // children rule; primitives and lights: 0..0
  int max_children;  // -1 = unlimited
  Exactness exactness;
  const char* exact_param;  // for kExactIfParam
  // Lipschitz factor of the node's own mapping at its default parameters, for children
  // that are 1-Lipschitz (§4.2.2). The renderer divides every step by the factor of the
  // whole tree, which flatten.cpp composes from the current parameters: the product along
  // each path, the largest over paths. For twist, bend, hyperize, blend and displace it
  // depends on parameters (the functions below); for the rest it is this constant.
  float lipschitz;
  const char* equation;  // where the thesis defines it
  Lowering lowering;     // into the flat program
};

// The parameters every primitive has after its own (catalogue order): `material`,
// `mapping`, `texture_offset`, `texture_scale`, `displacement`, `displacement_amount`.
const std::vector<ParamSpec>& appearance_params();

// Material types, the values of a material's `type`.
enum class MaterialType : int { kColor = 0, kImage = 1, kChecker = 2, kWood = 3, kMarble = 4 };

// Lipschitz factors that depend on parameters (derivations in catalogue.cpp).
// Twist (eq. 3.20) and bend, for children within `radius` of their axis: 1 + |rate| r.
float twist_lipschitz(float rate, float radius);
// Hyperize's domain map for an L^n exponent (1 at n = 2).
float hyperize_lipschitz(float exponent);
// The largest gradient of noise_fbm(p * frequency, octaves) (operators.glsl).
float fbm_gradient_bound(float frequency, int octaves);
// Blend (eq. 3.19) of children with factors la, lb whose distances differ by `gap` at
// the centre, threshold k.
float blend_lipschitz(float la, float lb, float gap, float k);
// eq. 3.18 weights of a morph over `count` children, normalized to sum 1 (all zero: equal
// weights), in xyz; in w the index of the heaviest child (the first of equals), whose leaf
// the morph reports.
glm::vec4 morph_weights(glm::vec3 weights, size_t count);

// All kinds, in catalogue order.
const std::vector<KindSpec>& catalogue();
// nullptr for an unknown kind.
const KindSpec* find_kind(NodeKind kind);
const KindSpec* find_kind(std::string_view name);
const KindSpec& kind_spec(NodeKind kind);  // asserts the kind is known

// Index of a parameter in the kind's list, or -1.
int find_param(const KindSpec& spec, std::string_view name);

// Node parameter values: every parameter of the kind, flattened in catalogue order.
std::vector<float> default_values(const KindSpec& spec);
// Offset of parameter `index` in the flattened values.
size_t value_offset(const KindSpec& spec, int index);

}  // namespace dfm::scene

namespace dfm::scene {

// Ray-marching settings (§4.2, §4.4.1, §4.6.3), validated like node parameters and
// saved with the scene. Changing them is a parameter edit: the shader reads them as
// uniforms and never recompiles.
const std::vector<ParamSpec>& render_setting_specs();

struct RenderSettings {
  int max_steps;        // sphere-tracing iterations per primary ray
  float epsilon;        // hit threshold
  float max_distance;   // rays longer than this miss
  float step_factor;    // fraction of the distance stepped (§4.2.2), 1 = plain sphere tracing
  float normal_h;       // central-difference spacing h (eq. 4.2)
  int shadow_steps;     // sphere-tracing iterations per shadow ray
  int ao_samples;       // n in eq. 4.3; 0 disables ambient occlusion
  float ao_step;        // delta in eq. 4.3
  float ao_k1;          // k1 in eq. 4.3
  float ao_k2;          // k2 in eq. 4.3
  float deceleration;   // t of Fig. 4.4: steps times 1 - exp(-t d^2); 0 = off (§4.2.2)
};

RenderSettings unpack_render_settings(const std::vector<float>& values);

}  // namespace dfm::scene
