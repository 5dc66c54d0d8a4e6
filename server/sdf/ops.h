// The instruction table: one row per OpCode (sdf/op_codes.def) saying everything the
// three consumers of an instruction need (issue 17 item 6): what it reads, the GLSL
// function the generator calls (codegen/shader_generator.cpp) and its arguments, the C++
// twin of that function the CPU evaluator runs (sdf/evaluator.cpp; the same source,
// shaders/sdf/*.glsl compiled as C++ by sdf/glsl.h), and the rule culling bounds it by
// (sdf/culling.cpp). The GLSL name and the C++ function of a row come from one token
// (DFM_CALL in ops.cpp), so CPU and GPU cannot call different functions for one row.
//
// A new primitive whose distance is one function of its slots is one row here (its
// function, arguments and bound) and an enumerator in op_codes.def; nothing in the
// evaluator, the generator or culling changes. The few instructions that are not one
// function call (a grid, the empty field, pops, the displacement map, morph, blend) have
// an OpForm of their own, and every consumer handles them in a switch over OpForm
// without `default:`, so a new form is named by the compiler wherever it is missing;
// likewise a new BoundRule in culling.
#pragma once

#include <cstddef>
#include <cstdint>

#include "sdf/glsl.h"

namespace dfm::sdf {

enum class OpCode : uint8_t {
#define DFM_OP_CODE(e) e,
#include "sdf/op_codes.def"
#undef DFM_OP_CODE
};

constexpr size_t kOpCount = 0
#define DFM_OP_CODE(e) +1
#include "sdf/op_codes.def"
#undef DFM_OP_CODE
    ;

enum class OpRole : uint8_t {
  kLeaf,      // pushes a hit {distance, leaf index}; `arg` is the leaf index
  kPush,      // pushes a transformed copy of the current point
  kPop,       // pops the point of the matching push
  kModifier,  // replaces the top hit
  kFold,      // replaces the top `arg` hits by one
};

// How an instruction is evaluated and emitted. kCall rows are handled from the row alone
// by the rule of their role (below); the others by code of their own in each consumer.
enum class OpForm : uint8_t {
  kCall,         // one call of the row's function; see OpRow
  kGrid,         // leaf: GLSL calls sd_grid like a kCall leaf; the CPU samples Program::grids
  kEmpty,        // leaf: the empty field, distance kEmptyDistance, leaf -1
  kPopPoint,     // after every push but kPushScale and kPushAffine
  kPopScale,     // closes kPushScale or kPushAffine; multiplies the top hit's distance by slot.w
  kDisplaceMap,  // a displacement map on a leaf's hit (§5.9.3), sampling Program::images
  kMorph,        // 2 or 3 operands at once
  kBlend,        // exactly 2 operands, reads the current point (eq. 3.19)
};

// How culling (sdf/culling.cpp) bounds an instruction. kLeafBox leaves use the row's
// `bound`; every other rule is a case of culling's switch over BoundRule.
enum class BoundRule : uint8_t {
  kLeafBox,
  kGrid,
  kEmpty,
  kLinearMap,     // affine pushes: inverse rows in three slots; rigid: (q^-1), (t, 0)
  kScaleMap,      // (1 / factors, distance factor)
  kRepeat,
  kRepeatFinite,
  kMirror,
  kTwist,         // rotation about y by an angle that depends on the point
  kBend,          // rotation about z by an angle that depends on the point
  kHyperize,
  kPop,           // applied together with its push
  kDilate,
  kShell,
  kDisplace,
  kDisplaceMap,
  kUnion,
  kSmoothUnion,
  kChamferUnion,
  kIntersection,
  kSmoothIntersection,
  kChamferIntersection,
  kDifference,    // plain, smooth and chamfered: all at least the first operand
  kMorph,
  kBlend,
};

// One argument of a row's function after the point (leaves, pushes), the hit (modifiers)
// or the two hits (folds): a component selection of a slot relative to the instruction's
// own `slot`. Packed in a byte so rows can pass them as template arguments.
enum class Swizzle : uint8_t { kX, kY, kZ, kW, kXyz, kXyzw };
using ArgCode = uint8_t;
constexpr ArgCode arg(uint8_t slot, Swizzle s) { return ArgCode(slot << 3 | uint8_t(s)); }
constexpr uint8_t arg_slot(ArgCode a) { return uint8_t(a >> 3); }
constexpr Swizzle arg_swizzle(ArgCode a) { return Swizzle(a & 7); }
// The GLSL suffix of a swizzle: ".x", ..., "" for the whole vec4.
const char* swizzle_suffix(Swizzle s);

constexpr size_t kMaxArgs = 5;

// What a primitive's bound promises (culling.h): outside [lo, hi] the field is at least
// kappa times the distance to the box; `bounded` false promises nothing.
struct LeafBox {
  glm::vec3 lo{0.0f};
  glm::vec3 hi{0.0f};
  float kappa = 1.0f;
  bool bounded = true;
};

// CPU block functions: the row's function over n points (one block of the evaluator).
// `s` points at the instruction's first slot. Folds combine base[0..n) with the
// operands at base + k * stride, k = 1 .. operands - 1, left to right.
using LeafBlock = void (*)(glm::vec2* out, const glm::vec3* p, size_t n, float leaf, const glm::vec4* s);
using PushBlock = void (*)(glm::vec3* out, const glm::vec3* p, size_t n, const glm::vec4* s);
using ModifyBlock = void (*)(glm::vec2* top, const glm::vec3* p, size_t n, const glm::vec4* s);
using FoldBlock = void (*)(glm::vec2* base, size_t stride, uint32_t operands, size_t n, const glm::vec4* s);
using LeafBound = LeafBox (*)(const glm::vec4* s);

struct OpRow {
  OpCode op;
  const char* name;  // for messages and tests: "sphere", "push_rigid"
  OpRole role;
  OpForm form;
  BoundRule bound_rule;
  uint8_t slots;  // parameter slots read, from the instruction's `slot`
  // The function in shaders/sdf/*.glsl, and its arguments after the point, hit or hits:
  //   leaf      h = vec2(glsl(p, args), leaf)
  //   push      p' = glsl(p, args)
  //   modifier  top = glsl(top, p, args) if reads_point, else glsl(top, args)
  //   fold      base = glsl(base, h_k, args) for every further operand
  // nullptr for forms that emit code of their own (kEmpty, pops, kDisplaceMap, kMorph,
  // kBlend); kGrid has one (sd_grid, in shaders/sdf/grid.glsl, GPU only).
  const char* glsl;
  uint8_t arg_count;
  ArgCode args[kMaxArgs];
  bool reads_point;
  // The C++ twin of `glsl` over a block, for kCall rows: the one of the row's role is set.
  LeafBlock leaf;
  PushBlock push;
  ModifyBlock modify;
  FoldBlock fold;
  LeafBound bound;  // kLeafBox leaves
  // Leaves whose field is affine in the point (planes, half-spaces): the GLSL function
  // that gives its rate along a unit direction, `glsl_rate(d, args)` with `glsl`'s
  // arguments. A ray then reaches the surface in one step (shaders/raymarch.frag: "Planes
  // along the ray"); nullptr for every other row.
  const char* glsl_rate;
};

// The row of `op`; aborts (DFM_CHECK) for a value that is not an OpCode, which only a
// programmer error produces: programs are built by the flattener, never read from files.
const OpRow& op_row(OpCode op);

inline bool is_leaf(OpCode op) { return op_row(op).role == OpRole::kLeaf; }
inline bool is_push(OpCode op) { return op_row(op).role == OpRole::kPush; }
inline bool is_pop(OpCode op) { return op_row(op).role == OpRole::kPop; }
inline bool is_fold(OpCode op) { return op_row(op).role == OpRole::kFold; }
inline bool is_modifier(OpCode op) { return op_row(op).role == OpRole::kModifier; }
// Pushes closed by kPopScale (they change distances) rather than kPopPoint.
inline bool is_scaling_push(OpCode op) { return op == OpCode::kPushScale || op == OpCode::kPushAffine; }
// How many parameter slots an instruction reads, starting at its `slot`.
inline uint32_t slots_read(OpCode op) { return op_row(op).slots; }

}  // namespace dfm::sdf
