#include "sdf/ops.h"

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <iterator>
#include <tuple>

#include "sdf/check.h"
#include "sdf/culling.h"

namespace dfm::sdf {
namespace {

using glm::vec2;
using glm::vec3;
using glm::vec4;

// ---- arguments ----

constexpr ArgCode x(uint8_t slot) { return arg(slot, Swizzle::kX); }
constexpr ArgCode y(uint8_t slot) { return arg(slot, Swizzle::kY); }
constexpr ArgCode z(uint8_t slot) { return arg(slot, Swizzle::kZ); }
constexpr ArgCode w(uint8_t slot) { return arg(slot, Swizzle::kW); }
constexpr ArgCode xyz(uint8_t slot) { return arg(slot, Swizzle::kXyz); }
constexpr ArgCode xyzw(uint8_t slot) { return arg(slot, Swizzle::kXyzw); }

// The C++ value of one argument: what GLSL's `DFM_P(slot + k)<suffix>` reads.
template <ArgCode A>
inline auto fetch(const vec4* s) {
  constexpr Swizzle kSwizzle = arg_swizzle(A);
  const vec4 v = s[arg_slot(A)];
  if constexpr (kSwizzle == Swizzle::kX) return v.x;
  else if constexpr (kSwizzle == Swizzle::kY) return v.y;
  else if constexpr (kSwizzle == Swizzle::kZ) return v.z;
  else if constexpr (kSwizzle == Swizzle::kW) return v.w;
  else if constexpr (kSwizzle == Swizzle::kXyz) return vec3(v);
  else return v;
}

// ---- CPU blocks: the row's function (a GLSL function compiled as C++) over n points ----
// The arguments are read once per block, before the loop: the stores into the hit stack
// are floats, as the slots are, so the compiler could not hoist the loads itself.

template <auto Fn, ArgCode... A>
void leaf_block(vec2* out, const vec3* p, size_t n, float leaf, const vec4* s) {
  const auto args = std::make_tuple(fetch<A>(s)...);
  for (size_t i = 0; i < n; ++i)
    out[i] = vec2(std::apply([&](auto... a) { return Fn(p[i], a...); }, args), leaf);
}

template <auto Fn, ArgCode... A>
void push_block(vec3* out, const vec3* p, size_t n, const vec4* s) {
  const auto args = std::make_tuple(fetch<A>(s)...);
  for (size_t i = 0; i < n; ++i) out[i] = std::apply([&](auto... a) { return Fn(p[i], a...); }, args);
}

template <auto Fn, bool kReadsPoint, ArgCode... A>
void modify_block(vec2* top, const vec3* p, size_t n, const vec4* s) {
  const auto args = std::make_tuple(fetch<A>(s)...);
  for (size_t i = 0; i < n; ++i) {
    if constexpr (kReadsPoint) {
      top[i] = std::apply([&](auto... a) { return Fn(top[i], p[i], a...); }, args);
    } else {
      top[i] = std::apply([&](auto... a) { return Fn(top[i], a...); }, args);
    }
  }
}

template <auto Fn, ArgCode... A>
void fold_block(vec2* base, size_t stride, uint32_t operands, size_t n, [[maybe_unused]] const vec4* s) {
  const auto args = std::make_tuple(fetch<A>(s)...);
  for (uint32_t k = 1; k < operands; ++k) {
    const vec2* rhs = base + size_t(k) * stride;
    for (size_t i = 0; i < n; ++i) base[i] = std::apply([&](auto... a) { return Fn(base[i], rhs[i], a...); }, args);
  }
}

// ---- building rows ----

struct ArgList {
  uint8_t count = 0;
  ArgCode codes[kMaxArgs] = {};
};

constexpr ArgList args_of(std::initializer_list<ArgCode> list) {
  ArgList a;
  for (ArgCode c : list) a.codes[a.count++] = c;
  return a;
}

// One call: the GLSL name and the C++ block of the same function with the same arguments.
template <typename Block>
struct Call {
  const char* glsl;
  ArgList args;
  Block block;
};

// DFM_<ROLE>(fn, arguments...): the GLSL function `fn` and its C++ twin glsl::fn, from one
// token, with one argument list.
#define DFM_LEAF(fn, ...) Call<LeafBlock>{#fn, args_of({__VA_ARGS__}), &leaf_block<&glsl::fn, __VA_ARGS__>}
#define DFM_PUSH(fn, ...) Call<PushBlock>{#fn, args_of({__VA_ARGS__}), &push_block<&glsl::fn, __VA_ARGS__>}
#define DFM_MODIFY(fn, ...) \
  Call<ModifyBlock>{#fn, args_of({__VA_ARGS__}), &modify_block<&glsl::fn, false, __VA_ARGS__>}
#define DFM_MODIFY_AT_POINT(fn, ...) \
  Call<ModifyBlock>{#fn, args_of({__VA_ARGS__}), &modify_block<&glsl::fn, true, __VA_ARGS__>}
#define DFM_FOLD(fn, ...) Call<FoldBlock>{#fn, args_of({__VA_ARGS__}), &fold_block<&glsl::fn, __VA_ARGS__>}
#define DFM_FOLD0(fn) Call<FoldBlock>{#fn, ArgList{}, &fold_block<&glsl::fn>}

constexpr OpRow base_row(OpCode op, const char* name, OpRole role, OpForm form, BoundRule rule, uint8_t slots) {
  OpRow r{op, name, role, form, rule, slots, nullptr, 0, {}, false, nullptr, nullptr, nullptr, nullptr, nullptr, nullptr};
  return r;
}

template <typename Block>
constexpr void set_call(OpRow& r, const Call<Block>& c) {
  r.glsl = c.glsl;
  r.arg_count = c.args.count;
  for (size_t i = 0; i < kMaxArgs; ++i) r.args[i] = c.args.codes[i];
}

constexpr OpRow leaf(OpCode op, const char* name, uint8_t slots, Call<LeafBlock> c, LeafBound bound) {
  OpRow r = base_row(op, name, OpRole::kLeaf, OpForm::kCall, BoundRule::kLeafBox, slots);
  set_call(r, c);
  r.leaf = c.block;
  r.bound = bound;
  return r;
}

// A leaf whose field is affine in the point, with the GLSL function of its rate (OpRow).
constexpr OpRow affine(OpRow r, const char* rate) {
  r.glsl_rate = rate;
  return r;
}

constexpr OpRow push(OpCode op, const char* name, uint8_t slots, Call<PushBlock> c, BoundRule rule) {
  OpRow r = base_row(op, name, OpRole::kPush, OpForm::kCall, rule, slots);
  set_call(r, c);
  r.push = c.block;
  return r;
}

constexpr OpRow modifier(OpCode op, const char* name, uint8_t slots, Call<ModifyBlock> c, BoundRule rule,
                         bool reads_point = false) {
  OpRow r = base_row(op, name, OpRole::kModifier, OpForm::kCall, rule, slots);
  set_call(r, c);
  r.modify = c.block;
  r.reads_point = reads_point;
  return r;
}

constexpr OpRow fold(OpCode op, const char* name, uint8_t slots, Call<FoldBlock> c, BoundRule rule) {
  OpRow r = base_row(op, name, OpRole::kFold, OpForm::kCall, rule, slots);
  set_call(r, c);
  r.fold = c.block;
  return r;
}

// ---- leaf bounds (culling.h; shaders/sdf/primitives.glsl) ----
// Each states the promise for any parameters, not only those in the catalogue's ranges.

constexpr float kInvSqrt2 = 0.70710678f, kInvSqrt3 = 0.57735027f;

LeafBox symmetric(vec3 half, float kappa) { return {-half, half, kappa, true}; }
LeafBox unbounded() { return {vec3(0.0f), vec3(0.0f), 1.0f, false}; }

LeafBox bound_sphere(const vec4* s) {  // exact; a negative radius only raises the field
  return symmetric(vec3(std::fabs(s[0].x)), 1.0f);
}

LeafBox bound_none(const vec4*) { return unbounded(); }  // planes and half-spaces

LeafBox bound_box(const vec4* s) {
  // Exact (eq. 3.3): the distance to the box itself. Approximate (eq. 3.4):
  // max(q) >= |max(q, 0)| / sqrt(3) outside. Both grow with |size|, so |size| bounds.
  const float kappa = s[0].w > 0.5f ? 1.0f : kInvSqrt3;
  return symmetric(0.5f * glm::abs(vec3(s[0])), kappa);
}

LeafBox bound_cylinder(const vec4* s) {
  // max(rho - r, |y| - h/2) >= sqrt(max(.,0)^2 + max(.,0)^2) / sqrt(2) = the exact
  // distance to the cylinder / sqrt(2) >= the distance to its box / sqrt(2).
  const float r = std::fabs(s[0].x), hh = 0.5f * std::fabs(s[0].y);
  return symmetric(vec3(r, hh, r), kInvSqrt2);
}

LeafBox bound_cone(const vec4* p) {
  // In the (rho, y) half-plane, with theta = atan(r/h), the field is
  // max(rho cos(theta) - |y| sin(theta), y - h, -y) and the box [0, r] x [0, h]
  // (the xz square contains the disk, so its 3D distance is at most this one):
  //  - 0 <= y <= h, rho > r: the side term is >= (rho - r) cos(theta), the distance;
  //  - y > h or y < 0, rho <= r: |y - h| or |y| is the distance;
  //  - y > h, rho > r, u = y - h, v = rho - r: r cos - h sin = 0, so the side term is
  //    v cos - u sin and max(u, v cos - u sin) over unit (u, v) is smallest where they
  //    are equal, u = cos(pi/4 + theta/2); y < 0 only adds r cos(theta) to the side.
  // cos(pi/4 + theta/2) <= cos(theta) on (0, pi/2), so it is kappa for all cases.
  // Below kMinKappa a flattened cone is not worth a box.
  const vec4 s = p[0];
  if (!(s.x > 0.0f && s.y > 0.0f)) return unbounded();
  const double theta = std::atan(double(s.x) / double(s.y));
  const float kappa = float(std::cos(0.78539816339744831 + 0.5 * theta));
  if (!(kappa >= kMinKappa)) return unbounded();
  return {vec3(-s.x, 0.0f, -s.x), vec3(s.x, s.y, s.x), kappa, true};
}

LeafBox bound_torus(const vec4* s) {
  // Exact: the distance to the circle of radius R, minus r (for R < 0 the first term
  // is the distance to the circle's far side, larger still).
  const float R = std::fabs(s[0].x), r = std::fabs(s[0].y);
  return symmetric(vec3(R + r, r, R + r), 1.0f);
}

LeafBox bound_capsule(const vec4* s) {
  const float r = std::fabs(s[0].x), hh = 0.5f * std::fabs(s[0].y);
  return symmetric(vec3(r, hh + r, r), 1.0f);
}

LeafBox bound_rounded_box(const vec4* s) {
  // q = |p| - (size/2 - r). For 0 <= r <= size/2 the exact distance to the rounded
  // box, which lies in the box. For r < 0 the exact distance to the box of half
  // extents size/2 + |r|, plus |r|. For r beyond half an extent, outside the box
  // some q_i > r >= 0, so the field is |max(q, 0)| - r >= max_i q_i - r =
  // max_i(|p_i| - size_i/2) >= distance / sqrt(3).
  const vec3 half = 0.5f * glm::abs(vec3(s[0]));
  const float r = s[0].w;
  if (r < 0.0f) return symmetric(half - r, 1.0f);
  const float smallest = std::min(half.x, std::min(half.y, half.z));
  return symmetric(half, r <= smallest ? 1.0f : kInvSqrt3);
}

LeafBox bound_hex_prism(const vec4* s) {
  // Exact; `radius` is the apothem a, the side faces perpendicular to z and at
  // +-30 degrees from it: vertices at (+-2a/sqrt(3), 0) and (+-a/sqrt(3), +-a) in xz.
  if (!(s[0].x > 0.0f)) return unbounded();
  const float a = s[0].x, hh = 0.5f * std::fabs(s[0].y);
  return symmetric(vec3(a * 1.15470054f, hh, a), 1.0f);
}

LeafBox bound_ellipsoid(const vec4* s) {
  // min(r) * sd_sphere(p / r, 1): the unit ball's distance at p / r is at least the
  // unit cube's, and dividing by r shrinks distances by at most 1 / max(r).
  const vec3 r = glm::abs(vec3(s[0]));
  const float lo = std::min(r.x, std::min(r.y, r.z)), hi = std::max(r.x, std::max(r.y, r.z));
  if (!(lo > 0.0f)) return unbounded();
  return symmetric(r, lo / hi);
}

// ---- the table, in op_codes.def order ----

using R = BoundRule;
using F = OpForm;

constexpr OpRow kRows[] = {
    // Leaves. Slot layouts are the flattener's (scene/flatten.h).
    leaf(OpCode::kSphere, "sphere", 1, DFM_LEAF(sd_sphere, x(0)), bound_sphere),
    affine(leaf(OpCode::kPlane, "plane", 1, DFM_LEAF(sd_plane, xyz(0), w(0)), bound_none), "rate_plane"),
    leaf(OpCode::kBox, "box", 1, DFM_LEAF(sd_box, xyz(0), w(0)), bound_box),
    leaf(OpCode::kCylinder, "cylinder", 1, DFM_LEAF(sd_cylinder, x(0), y(0)), bound_cylinder),
    leaf(OpCode::kCone, "cone", 1, DFM_LEAF(sd_cone, x(0), y(0)), bound_cone),
    leaf(OpCode::kTorus, "torus", 1, DFM_LEAF(sd_torus, x(0), y(0)), bound_torus),
    leaf(OpCode::kCapsule, "capsule", 1, DFM_LEAF(sd_capsule, x(0), y(0)), bound_capsule),
    leaf(OpCode::kRoundedBox, "rounded_box", 1, DFM_LEAF(sd_rounded_box, xyz(0), w(0)), bound_rounded_box),
    leaf(OpCode::kHexPrism, "hex_prism", 1, DFM_LEAF(sd_hex_prism, x(0), y(0)), bound_hex_prism),
    leaf(OpCode::kEllipsoid, "ellipsoid", 1, DFM_LEAF(sd_ellipsoid, xyz(0)), bound_ellipsoid),
    affine(leaf(OpCode::kHalfSpace, "half_space", 1, DFM_LEAF(sd_half_space, x(0), y(0), z(0)), bound_none),
           "rate_half_space"),
    // A sampled field (§3.9): slots (origin, spacing), (samples per axis, index into
    // Program::grids), (atlas texel of sample (0, 0, 0), 0). sd_grid exists in GLSL only
    // (shaders/sdf/grid.glsl reads the atlas); the CPU samples the grid itself.
    [] {
      OpRow r = base_row(OpCode::kGrid, "grid", OpRole::kLeaf, F::kGrid, R::kGrid, 3);
      r.glsl = "sd_grid";
      r.arg_count = 3;
      r.args[0] = xyzw(0);
      r.args[1] = xyzw(1);
      r.args[2] = xyzw(2);
      return r;
    }(),
    base_row(OpCode::kEmpty, "empty", OpRole::kLeaf, F::kEmpty, R::kEmpty, 0),
    // Point transforms.
    push(OpCode::kPushRigid, "push_rigid", 2, DFM_PUSH(tr_rigid, xyzw(0), xyz(1)),
         R::kLinearMap),  // (q^-1), (translation, 0)
    push(OpCode::kPushScale, "push_scale", 1, DFM_PUSH(tr_scale_point, xyz(0)),
         R::kScaleMap),  // (1/sx, 1/sy, 1/sz, distance factor)
    push(OpCode::kPushRepeat, "push_repeat", 1, DFM_PUSH(tr_repeat, xyz(0)), R::kRepeat),  // (period, 0)
    push(OpCode::kPushRepeatFinite, "push_repeat_finite", 2, DFM_PUSH(tr_repeat_finite, xyz(0), xyz(1)),
         R::kRepeatFinite),  // (period, 0), (count, 0)
    push(OpCode::kPushMirror, "push_mirror", 1, DFM_PUSH(tr_mirror, xyz(0)), R::kMirror),  // (axis flags, 0)
    push(OpCode::kPushTwist, "push_twist", 1, DFM_PUSH(tr_twist, x(0)), R::kTwist),  // (rate, radius, 0, 0); eq. 3.20
    push(OpCode::kPushBend, "push_bend", 1, DFM_PUSH(tr_bend, x(0)), R::kBend),      // (rate, radius, 0, 0)
    push(OpCode::kPushHyperize, "push_hyperize", 2, DFM_PUSH(tr_hyperize, xyz(0), x(1), w(0)),
         R::kHyperize),  // (centre, exponent), (axis, 0, 0, 0)
    push(OpCode::kPushAffine, "push_affine", 3, DFM_PUSH(tr_rigid_inverse, xyzw(0), xyzw(1), xyzw(2)),
         R::kLinearMap),  // inverse affine rows; closed by kPopScale
    // Closers.
    base_row(OpCode::kPopPoint, "pop_point", OpRole::kPop, F::kPopPoint, R::kPop, 0),
    base_row(OpCode::kPopScale, "pop_scale", OpRole::kPop, F::kPopScale, R::kPop, 1),
    // Modifiers of the top hit.
    modifier(OpCode::kDilate, "dilate", 1, DFM_MODIFY(op_dilate, x(0)), R::kDilate),  // slot.x: radius
    modifier(OpCode::kShell, "shell", 1, DFM_MODIFY(op_shell, x(0)), R::kShell),      // slot.x: thickness
    // (amplitude, frequency, octaves, 0); reads the current point (§3.7.3).
    modifier(OpCode::kDisplace, "displace", 1, DFM_MODIFY_AT_POINT(op_displace, x(0), y(0), z(0)), R::kDisplace,
             true),
    // A displacement map (§5.9.3) on a leaf's hit: slots (offset, mapping), (scale,
    // amount), (centre, 0), (half extents, index into Program::images); reads the
    // current point, the leaf's frame.
    base_row(OpCode::kDisplaceMap, "displace_map", OpRole::kModifier, F::kDisplaceMap, R::kDisplaceMap, 4),
    // Boolean folds over the top `arg` hits, left to right in child order; the smooth and
    // chamfered ones read their radius from slot.x.
    fold(OpCode::kUnion, "union", 0, DFM_FOLD0(op_union), R::kUnion),
    fold(OpCode::kIntersection, "intersection", 0, DFM_FOLD0(op_intersection), R::kIntersection),
    fold(OpCode::kDifference, "difference", 0, DFM_FOLD0(op_difference), R::kDifference),
    fold(OpCode::kSmoothUnion, "smooth_union", 1, DFM_FOLD(op_smooth_union, x(0)), R::kSmoothUnion),
    fold(OpCode::kSmoothIntersection, "smooth_intersection", 1, DFM_FOLD(op_smooth_intersection, x(0)),
         R::kSmoothIntersection),
    fold(OpCode::kSmoothDifference, "smooth_difference", 1, DFM_FOLD(op_smooth_difference, x(0)), R::kDifference),
    fold(OpCode::kChamferUnion, "chamfer_union", 1, DFM_FOLD(op_chamfer_union, x(0)), R::kChamferUnion),
    fold(OpCode::kChamferIntersection, "chamfer_intersection", 1, DFM_FOLD(op_chamfer_intersection, x(0)),
         R::kChamferIntersection),
    fold(OpCode::kChamferDifference, "chamfer_difference", 1, DFM_FOLD(op_chamfer_difference, x(0)),
         R::kDifference),
    // Whole rather than pairwise. Morph: 2 or 3 operands; slot (normalized weights,
    // index of the heaviest operand). Blend: 2 operands; slot (centre, k); reads the
    // current point (eq. 3.19).
    base_row(OpCode::kMorph, "morph", OpRole::kFold, F::kMorph, R::kMorph, 1),
    base_row(OpCode::kBlend, "blend", OpRole::kFold, F::kBlend, R::kBlend, 1),
};

#undef DFM_LEAF
#undef DFM_PUSH
#undef DFM_MODIFY
#undef DFM_MODIFY_AT_POINT
#undef DFM_FOLD
#undef DFM_FOLD0

constexpr bool rows_in_order() {
  for (size_t i = 0; i < std::size(kRows); ++i)
    if (size_t(kRows[i].op) != i) return false;
  return true;
}
static_assert(std::size(kRows) == kOpCount, "sdf/ops.cpp: one row per OpCode of op_codes.def");
static_assert(rows_in_order(), "sdf/ops.cpp: rows in the order of op_codes.def");

}  // namespace

const char* swizzle_suffix(Swizzle s) {
  switch (s) {
    case Swizzle::kX: return ".x";
    case Swizzle::kY: return ".y";
    case Swizzle::kZ: return ".z";
    case Swizzle::kW: return ".w";
    case Swizzle::kXyz: return ".xyz";
    case Swizzle::kXyzw: return "";
  }
  DFM_UNREACHABLE("not a Swizzle");
}

const OpRow& op_row(OpCode op) {
  DFM_CHECK(size_t(op) < kOpCount, "not an OpCode");
  return kRows[size_t(op)];
}

}  // namespace dfm::sdf
