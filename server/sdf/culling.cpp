#include "sdf/culling.h"

#include "sdf/check.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <glm/gtc/quaternion.hpp>

namespace dfm::sdf {
namespace {

using glm::dvec3;
using glm::vec2;
using glm::vec3;
using glm::vec4;

// Rounding allowance: every magnitude met on the way (box coordinates, grown amounts)
// contributes this fraction of itself to a bound's absolute error, about 80 float ulps
// per step, far above what one instruction's float arithmetic can lose.
constexpr float kRound = 1.0e-5f;
// Boxes reaching beyond this are treated as unbounded: distances there are not realistic
// and the padding arithmetic would lose its meaning.
constexpr float kMaxCoordinate = 1.0e15f;

// The abstract value of one hit: a box with its kappa (see culling.h), the empty field
// exactly, or no promise.
enum class Shape { kBox, kEmpty, kUnbounded };

struct Bound {
  Shape shape = Shape::kUnbounded;
  vec3 lo{0.0f};
  vec3 hi{0.0f};
  float kappa = 1.0f;
  float err = 0.0f;  // absolute rounding allowance on the field, in the current frame
  // The field may take values near or above kEmptyDistance (an empty field mixed in by a
  // morph or blend, or scaled): such a hit can beat the empty field in a max, so an
  // intersection with it is not known to be empty.
  bool huge = false;
};

float magnitude(vec3 lo, vec3 hi) {
  const vec3 m = glm::max(glm::abs(lo), glm::abs(hi));
  return std::max(m.x, std::max(m.y, m.z));
}

Bound make_box(vec3 lo, vec3 hi, float kappa, float extra = 0.0f) {
  Bound b;
  b.shape = Shape::kBox;
  b.lo = lo;
  b.hi = hi;
  b.kappa = kappa;
  b.err = kRound * (magnitude(lo, hi) + extra);
  return b;
}

Bound make_unbounded(bool huge = false) {
  Bound b;
  b.huge = huge;
  return b;
}

Bound make_empty() {
  Bound b;
  b.shape = Shape::kEmpty;
  return b;
}

// A modifier of the empty field keeps it only if the float result is still exactly
// kEmptyDistance; otherwise nothing is promised.
Bound empty_if(bool still_empty) { return still_empty ? make_empty() : make_unbounded(true); }

// Grows a box so that a field lowered by `amount` (>= 0, in field units) keeps the
// promise: each side moves out by amount / kappa. Outside the grown box the distance to
// the old one is at least that much more than to the new one (the grown box contains the
// Minkowski sum with a ball of that radius), so field - amount >= kappa * d(p, new box).
Bound grow(Bound b, float amount) {
  if (b.shape != Shape::kBox) return b;
  const float g = amount / b.kappa;
  b.lo -= vec3(g);
  b.hi += vec3(g);
  b.err += kRound * amount;
  return b;
}

// ---- grids ----

// The smallest sample on a grid's boundary layer, and over all samples; computed once per
// grid per build.
struct GridMinima {
  bool done = false;
  float boundary = 0.0f;
  float all = 0.0f;
};

GridMinima grid_minima(const DistanceGrid& g) {
  GridMinima m;
  m.done = true;
  m.boundary = std::numeric_limits<float>::infinity();
  m.all = std::numeric_limits<float>::infinity();
  for (float v : g.values) m.all = std::min(m.all, v);
  for (int z = 0; z < g.size.z; ++z)
    for (int y = 0; y < g.size.y; ++y) {
      const bool face = z == 0 || z == g.size.z - 1 || y == 0 || y == g.size.y - 1;
      if (face) {
        for (int x = 0; x < g.size.x; ++x) m.boundary = std::min(m.boundary, g.at(x, y, z));
      } else {
        m.boundary = std::min(m.boundary, std::min(g.at(0, y, z), g.at(g.size.x - 1, y, z)));
      }
    }
  return m;
}

struct Scratch {
  std::vector<Bound> hits;
  std::vector<const Instruction*> pushes;
  std::vector<GridMinima> grids;  // by grid index
};

// ---- leaves (shaders/sdf/primitives.glsl, sdf/distance_grid.h) ----

Bound leaf_bound(const Program& program, const Instruction& ins, Scratch& scratch) {
  const vec4* P = program.params.data();
  const OpRow& row = op_row(ins.op);
  switch (row.bound_rule) {
    case BoundRule::kLeafBox: {
      // The row's rule (sdf/ops.cpp states and proves each).
      const LeafBox box = row.bound(P + ins.slot);
      return box.bounded ? make_box(box.lo, box.hi, box.kappa) : make_unbounded();
    }
    case BoundRule::kGrid: {
      // sample_grid: |p - q| + inside(q), q = clamp(p, box). Outside, |p - q| is the
      // distance to the box and inside(q) interpolates samples of the boundary layer (the
      // clamp to the far face can leave a weight of a few ulps times the side on the next
      // layer: the error term). So field >= d(p, box) - max(0, -boundary minimum).
      const size_t index = size_t(P[ins.slot + 1].w);
      const DistanceGrid& grid = *program.grids.at(index);
      if (scratch.grids.size() < program.grids.size()) scratch.grids.resize(program.grids.size());
      GridMinima& m = scratch.grids[index];
      if (!m.done) m = grid_minima(grid);
      if (!std::isfinite(m.boundary) || !std::isfinite(m.all)) return make_unbounded();
      const int side = std::max(grid.size.x, std::max(grid.size.y, grid.size.z));
      const float leak = (float(side) * 1.0e-6f) * (m.boundary - m.all);
      Bound b = make_box(grid.box_min(), grid.box_max(), 1.0f, std::fabs(m.boundary));
      b.err += leak;
      return grow(b, std::max(0.0f, -m.boundary));
    }
    case BoundRule::kEmpty:
      return make_empty();
    case BoundRule::kLinearMap: case BoundRule::kScaleMap: case BoundRule::kRepeat:
    case BoundRule::kRepeatFinite: case BoundRule::kMirror: case BoundRule::kTwist: case BoundRule::kBend:
    case BoundRule::kHyperize: case BoundRule::kPop: case BoundRule::kDilate: case BoundRule::kShell:
    case BoundRule::kDisplace: case BoundRule::kDisplaceMap: case BoundRule::kUnion: case BoundRule::kSmoothUnion:
    case BoundRule::kChamferUnion: case BoundRule::kIntersection: case BoundRule::kSmoothIntersection:
    case BoundRule::kChamferIntersection: case BoundRule::kDifference: case BoundRule::kMorph:
    case BoundRule::kBlend:
      break;
  }
  DFM_UNREACHABLE("not a leaf's rule");
}

// ---- point transforms (shaders/sdf/transforms.glsl), applied when they are popped ----

// The largest singular value of a 3x3 matrix (the columns given), from the largest
// eigenvalue of its Gram matrix in closed form (the trigonometric solution for symmetric
// 3x3 matrices), in double.
double largest_singular_value(const glm::dmat3& f) {
  const glm::dmat3 a = glm::transpose(f) * f;
  const double p1 = a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2];
  double lambda;
  if (p1 == 0.0) {
    lambda = std::max(a[0][0], std::max(a[1][1], a[2][2]));
  } else {
    const double q = (a[0][0] + a[1][1] + a[2][2]) / 3.0;
    const double p2 = (a[0][0] - q) * (a[0][0] - q) + (a[1][1] - q) * (a[1][1] - q) +
                      (a[2][2] - q) * (a[2][2] - q) + 2.0 * p1;
    const double p = std::sqrt(p2 / 6.0);
    const glm::dmat3 b = (a - q * glm::dmat3(1.0)) * (1.0 / p);
    const double r = std::clamp(glm::determinant(b) / 2.0, -1.0, 1.0);
    lambda = q + 2.0 * p * std::cos(std::acos(r) / 3.0);
  }
  // The closed form loses a little for nearly equal eigenvalues (a rotation's Gram
  // matrix is the identity): a relative 1e-9 covers it.
  return std::sqrt(std::max(lambda, 0.0)) * (1.0 + 1.0e-9);
}

Bound pop_bound(Bound b, const Instruction& push, const Instruction& pop, const vec4* P) {
  if (b.shape == Shape::kUnbounded) return b;
  const vec4 s = P[push.slot];
  // The factor kPopScale multiplies the distance by (1 for kPopPoint).
  const float w = pop.op == OpCode::kPopScale ? P[pop.slot].w : 1.0f;
  if (b.shape == Shape::kEmpty) {
    // Every point map leaves the empty field as it is; a distance factor changes it.
    return w == 1.0f ? b : make_unbounded(true);
  }
  const float child_mag = magnitude(b.lo, b.hi);
  Bound out = b;
  const BoundRule rule = op_row(push.op).bound_rule;
  switch (rule) {
    case BoundRule::kLinearMap: {
      // q = M p + c. With z the nearest point of B to q and x = F (z - c), F = M^-1:
      // |q - z| = |M (p - x)| >= |p - x| / sigma_max(F) >= d(p, F(B)) / sigma_max(F),
      // and F(B) lies in the box of its corners: centre F(centre - c), half extents
      // |F| half. So field >= kappa * w / sigma_max(F) * d(p, box). A rotation has
      // sigma_max 1; a shear's sigma_max is 1 / w, kappa * w^2 as eq. 3.14 implies.
      if (!(w > 0.0f)) return make_unbounded(b.huge);
      glm::dmat3 m;  // columns
      dvec3 c;
      if (push.op == OpCode::kPushRigid) {  // q = R^-1 (p - t): M = R^-1, c = -R^-1 t
        const vec4 q = P[push.slot];
        m = glm::dmat3(glm::mat3_cast(glm::quat(q.w, q.x, q.y, q.z)));
        c = -(m * dvec3(vec3(P[push.slot + 1])));
      } else {
        for (int i = 0; i < 3; ++i) {
          const vec4 row = P[push.slot + uint32_t(i)];
          for (int j = 0; j < 3; ++j) m[j][i] = double(row[j]);
          c[i] = double(row.w);
        }
      }
      const double det = glm::determinant(m);
      if (!(std::fabs(det) > 1e-30) || !std::isfinite(det)) return make_unbounded(b.huge);
      const glm::dmat3 f = glm::inverse(m);
      const dvec3 centre = 0.5 * (dvec3(b.lo) + dvec3(b.hi)), half = 0.5 * (dvec3(b.hi) - dvec3(b.lo));
      glm::dmat3 fabs_f;
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) fabs_f[i][j] = std::fabs(f[i][j]);
      const dvec3 centre2 = f * (centre - c), half2 = fabs_f * half;
      out.lo = vec3(centre2 - half2);
      out.hi = vec3(centre2 + half2);
      out.kappa = float(double(b.kappa) * double(w) / largest_singular_value(f));
      out.err = b.err * w + kRound * (magnitude(out.lo, out.hi) + child_mag * w);
      return out;
    }
    case BoundRule::kScaleMap: {
      // q = p / f, field = w * child with w = min(f) (eq. 3.13; f for a uniform scale):
      // |q - z| >= |p - f z| / max|f|, so field >= kappa * w / max|f| * d(p, f B).
      const vec3 inv(s);
      if (!(w > 0.0f) || inv.x == 0.0f || inv.y == 0.0f || inv.z == 0.0f) return make_unbounded(b.huge);
      const vec3 f = 1.0f / inv;
      const vec3 a = b.lo * f, c = b.hi * f;
      out.lo = glm::min(a, c);
      out.hi = glm::max(a, c);
      const vec3 af = glm::abs(f);
      out.kappa = b.kappa * w / std::max(af.x, std::max(af.y, af.z));
      out.err = b.err * w + kRound * (magnitude(out.lo, out.hi) + child_mag * w);
      return out;
    }
    case BoundRule::kRepeat:
      // A positive period repeats the child without end; all periods <= 0 leave p alone.
      if (s.x > 0.0f || s.y > 0.0f || s.z > 0.0f) return make_unbounded(b.huge);
      return out;
    case BoundRule::kRepeatFinite: {
      // q = p - period (cell - half_span) with cell clamped to [0, count - 1] (when
      // count < 1 glm's clamp gives count - 1): q is p minus one offset o of the range
      // below, so field >= kappa d(p - o, B) = kappa d(p, B + o) >= kappa d(p, hull).
      const vec3 period(s), count(P[push.slot + 1]);
      const vec3 half_span = 0.5f * (count - 1.0f);
      const vec3 last = count - 1.0f;
      const vec3 first = glm::min(vec3(0.0f), last);
      const vec3 o0 = period * (first - half_span), o1 = period * (last - half_span);
      out.lo = b.lo + glm::min(o0, o1);
      out.hi = b.hi + glm::max(o0, o1);
      out.err = b.err + kRound * (magnitude(out.lo, out.hi) + magnitude(o0, o1));
      return out;
    }
    case BoundRule::kMirror: {
      // q is p reflected on some of the flagged axes: field >= kappa d(p, reflected B).
      for (int i = 0; i < 3; ++i)
        if (s[i] > 0.5f) {
          out.lo[i] = std::min(b.lo[i], -b.hi[i]);
          out.hi[i] = std::max(b.hi[i], -b.lo[i]);
        }
      out.err = b.err + kRound * magnitude(out.lo, out.hi);
      return out;
    }
    case BoundRule::kTwist:
    case BoundRule::kBend: {
      // The twist rotates x, z about the y axis (the bend x, y about the z axis) by an
      // angle that depends on p: it keeps the radius about that axis and the coordinate
      // along it. The cylinder slab C around B (radius the farthest corner) is made of
      // such radii and coordinates, so d(q, C) = d(p, C) and
      // field >= kappa d(q, B) >= kappa d(q, C) = kappa d(p, C) >= kappa d(p, box of C).
      if (s.x == 0.0f) return out;  // angle 0: the identity, exactly
      const int axis = rule == BoundRule::kTwist ? 1 : 2;
      float r2 = 0.0f;
      for (int i = 0; i < 3; ++i)
        if (i != axis) r2 += std::max(b.lo[i] * b.lo[i], b.hi[i] * b.hi[i]);
      const float r = std::sqrt(r2);
      for (int i = 0; i < 3; ++i)
        if (i != axis) {
          out.lo[i] = -r;
          out.hi[i] = r;
        }
      out.err = b.err + kRound * magnitude(out.lo, out.hi) * (1.0f + std::fabs(s.x) * r);
      return out;
    }
    case BoundRule::kHyperize: {
      // In the plane through the centre c perpendicular to the axis, q keeps p's
      // direction from c and the coordinate along the axis, and its radius is the L^n
      // norm of p's plane part: at least m times its Euclidean radius, m = 1 for n <= 2,
      // 2^(1/n - 1/2) for n > 2 (power means, in two dimensions). With C the cylinder
      // about the axis through c around B (radius R, the farthest corner):
      // d(q, C)^2 = max(rho_n - R, 0)^2 + d_axis^2 >= m^2 (max(rho - R/m, 0)^2 + d_axis^2),
      // so field >= kappa m d(p, C') with C' of radius R / m.
      const vec3 centre(s);
      const float n = s.w, a = P[push.slot + 1].x;
      const int axis = a < 0.5f ? 0 : (a < 1.5f ? 1 : 2);
      if (!(n > 0.0f) || !std::isfinite(n)) return make_unbounded(b.huge);
      const float m = std::min(1.0f, float(std::pow(2.0, 1.0 / double(n) - 0.5)));
      float r2 = 0.0f;
      for (int i = 0; i < 3; ++i)
        if (i != axis) {
          const float l = b.lo[i] - centre[i], h = b.hi[i] - centre[i];
          r2 += std::max(l * l, h * h);
        }
      const float r = std::sqrt(r2) / m;
      for (int i = 0; i < 3; ++i)
        if (i != axis) {
          out.lo[i] = centre[i] - r;
          out.hi[i] = centre[i] + r;
        }
      out.kappa = b.kappa * m;
      out.err = b.err + kRound * (magnitude(out.lo, out.hi) + child_mag);
      return out;
    }
    case BoundRule::kLeafBox: case BoundRule::kGrid: case BoundRule::kEmpty: case BoundRule::kPop:
    case BoundRule::kDilate: case BoundRule::kShell: case BoundRule::kDisplace: case BoundRule::kDisplaceMap:
    case BoundRule::kUnion: case BoundRule::kSmoothUnion: case BoundRule::kChamferUnion:
    case BoundRule::kIntersection: case BoundRule::kSmoothIntersection: case BoundRule::kChamferIntersection:
    case BoundRule::kDifference: case BoundRule::kMorph: case BoundRule::kBlend:
      break;
  }
  DFM_UNREACHABLE("not a push's rule");
}

// ---- modifiers (operators.glsl, texturing.glsl) ----

Bound modify_bound(Bound b, const Instruction& ins, const vec4* P) {
  const vec4 s = P[ins.slot];
  const vec2 empty(kEmptyDistance, -1.0f);
  switch (op_row(ins.op).bound_rule) {
    case BoundRule::kDilate:  // field - r
      if (b.shape == Shape::kEmpty) return empty_if(glsl::op_dilate(empty, s.x) == empty);
      return grow(b, std::max(s.x, 0.0f));
    case BoundRule::kShell:  // |field| - t/2, and outside the box the field is >= 0
      if (b.shape == Shape::kEmpty) return empty_if(glsl::op_shell(empty, s.x) == empty);
      return grow(b, std::max(0.5f * s.x, 0.0f));
    case BoundRule::kDisplace: {  // field + amplitude * fBm, fBm in [-1, 1]
      const float a = std::fabs(s.x);
      if (b.shape == Shape::kEmpty)
        return empty_if(kEmptyDistance + a == kEmptyDistance && kEmptyDistance - a == kEmptyDistance);
      return grow(b, a);
    }
    case BoundRule::kDisplaceMap: {
      // displace_far: d - |a| where d - |a| > band; else (d - amount h) * scale with h in
      // [0, 1] (or d + |a| deep inside). Outside the box grown by |a| / kappa,
      // d - |a| >= kappa d(p, grown box) >= 0, and both branches are at least
      // min(scale, 1) (d - |a|): kappa * min(scale, 1).
      const float amount = std::fabs(P[ins.slot + 1].w), scale = P[ins.slot + 2].w;
      if (b.shape == Shape::kEmpty || !(scale > 0.0f)) return make_unbounded(b.huge || b.shape == Shape::kEmpty);
      Bound out = grow(b, amount);
      if (out.shape == Shape::kBox) {
        out.kappa *= std::min(scale, 1.0f);
        out.err = out.err * std::max(scale, 1.0f) + kRound * amount;
      }
      return out;
    }
    case BoundRule::kLeafBox: case BoundRule::kGrid: case BoundRule::kEmpty: case BoundRule::kLinearMap:
    case BoundRule::kScaleMap: case BoundRule::kRepeat: case BoundRule::kRepeatFinite:
    case BoundRule::kMirror: case BoundRule::kTwist: case BoundRule::kBend: case BoundRule::kHyperize:
    case BoundRule::kPop: case BoundRule::kUnion: case BoundRule::kSmoothUnion:
    case BoundRule::kChamferUnion: case BoundRule::kIntersection: case BoundRule::kSmoothIntersection:
    case BoundRule::kChamferIntersection: case BoundRule::kDifference: case BoundRule::kMorph:
    case BoundRule::kBlend:
      break;
  }
  DFM_UNREACHABLE("not a modifier's rule");
}

// ---- folds ----

Bound hull(const Bound* c, size_t n, const bool* use = nullptr) {
  Bound out = make_empty();
  bool any_box = false;
  for (size_t i = 0; i < n; ++i) {
    if (use && !use[i]) continue;
    out.huge = out.huge || c[i].huge;
    if (c[i].shape == Shape::kUnbounded) return make_unbounded(out.huge || c[i].huge);
    if (c[i].shape != Shape::kBox) continue;
    if (!any_box) {
      out.shape = Shape::kBox;
      out.lo = c[i].lo;
      out.hi = c[i].hi;
      out.kappa = c[i].kappa;
      out.err = c[i].err;
      any_box = true;
    } else {
      out.lo = glm::min(out.lo, c[i].lo);
      out.hi = glm::max(out.hi, c[i].hi);
      out.kappa = std::min(out.kappa, c[i].kappa);
      out.err = std::max(out.err, c[i].err);
    }
  }
  return out;
}

float volume(const Bound& b) {
  const vec3 e = b.hi - b.lo;
  return e.x * e.y * e.z;
}

// Whether folding `ins` over `n` empty fields gives the empty field exactly, through the
// row's own C++ fold (a union's).
bool empties_fold_to_empty(const Instruction& ins, size_t n, const vec4* P) {
  const OpRow& row = op_row(ins.op);
  DFM_CHECK(row.fold != nullptr, "a fold of one call");
  const vec2 e(kEmptyDistance, -1.0f);
  vec2 pair[2] = {e, e};
  for (size_t i = 1; i < n; ++i) {
    row.fold(pair, 1, 2, 1, P + ins.slot);
    pair[1] = e;
  }
  return pair[0] == e;
}

Bound fold_bound(const Instruction& ins, const Bound* c, size_t n, const vec4* P) {
  const float r = slots_read(ins.op) ? P[ins.slot].x : 0.0f;
  bool any_huge = false, any_unbounded = false;
  size_t empties = 0;
  for (size_t i = 0; i < n; ++i) {
    any_huge = any_huge || c[i].huge;
    any_unbounded = any_unbounded || c[i].shape == Shape::kUnbounded;
    empties += c[i].shape == Shape::kEmpty;
  }
  const BoundRule rule = op_row(ins.op).bound_rule;
  switch (rule) {
    case BoundRule::kUnion:
    case BoundRule::kSmoothUnion:
    case BoundRule::kChamferUnion: {
      // The union is the hull: every operand is >= min kappa * d(p, hull). Empty
      // operands lose every min to a realistic distance, so they drop out. The smooth
      // union lowers the min by at most k/4 per step; the chamfer union of operands
      // >= K - delta and >= K (K = kappa d) is >= min(K - delta, (2K - delta - r)/sqrt2)
      // >= K - max(delta, (delta + r)/sqrt2): the deficit's recurrence, below.
      Bound out = hull(c, n);
      if (out.shape == Shape::kEmpty) return empties_fold_to_empty(ins, n, P) ? out : make_unbounded(true);
      if (out.shape != Shape::kBox) return out;
      const float k = std::fabs(r);
      if (rule == BoundRule::kSmoothUnion) return grow(out, 0.25f * k * float(n - 1));
      if (rule == BoundRule::kChamferUnion) {
        float deficit = 0.0f;
        for (size_t i = 1; i < n; ++i) deficit = std::max(deficit, (deficit + k) * 0.70710678f);
        return grow(out, deficit);
      }
      return out;
    }
    case BoundRule::kIntersection:
    case BoundRule::kSmoothIntersection:
    case BoundRule::kChamferIntersection: {
      // Each step is >= the max of its operands (the smooth one adds k h^2/4 >= 0, the
      // chamfer one maxes with the sharp result), so the field is >= every operand: the
      // bounded one with the smallest box serves. An empty operand wins every max against
      // realistic distances (not a chamfer of two empties: (2E + r)/sqrt2 > E).
      const bool empty = empties > 0 && !any_huge &&
                         (rule != BoundRule::kChamferIntersection || empties == 1);
      if (empty) return make_empty();
      const Bound* best = nullptr;
      for (size_t i = 0; i < n; ++i)
        if (c[i].shape == Shape::kBox && (!best || volume(c[i]) < volume(*best))) best = &c[i];
      if (!best) return make_unbounded(true);
      Bound out = *best;
      out.huge = any_huge;
      return out;
    }
    case BoundRule::kDifference: {
      // max(a, -b) and its smooth and chamfered forms are >= a at every step. An empty
      // first operand stays empty: -b never beats kEmptyDistance.
      Bound out = c[0];
      out.huge = any_huge;
      return out;
    }
    case BoundRule::kMorph: {
      // sum w_i f_i with w >= 0, sum 1: >= min kappa * d(p, hull of the operands with
      // w_i > 0); operands of weight 0 add 0 whatever they are. An empty operand adds a
      // huge term, still above the bound.
      const vec4 w = P[ins.slot];
      bool use[3] = {false, false, false};
      for (size_t i = 0; i < n && i < 3; ++i) {
        if (!(w[int(i)] >= 0.0f)) return make_unbounded(true);
        use[i] = w[int(i)] > 0.0f;
      }
      Bound out = hull(c, n, use);
      for (size_t i = 0; i < n; ++i)
        if (use[i] && c[i].shape == Shape::kEmpty) out.huge = true;
      if (out.shape == Shape::kEmpty) return make_unbounded(true);
      return out;
    }
    case BoundRule::kBlend: {
      // beta a + (1 - beta) b with beta in [0, 1]: a convex combination, as the morph.
      Bound out = hull(c, n);
      if (empties) out.huge = true;
      if (out.shape == Shape::kEmpty) return make_unbounded(true);
      return out;
    }
    case BoundRule::kLeafBox: case BoundRule::kGrid: case BoundRule::kEmpty: case BoundRule::kLinearMap:
    case BoundRule::kScaleMap: case BoundRule::kRepeat: case BoundRule::kRepeatFinite:
    case BoundRule::kMirror: case BoundRule::kTwist: case BoundRule::kBend: case BoundRule::kHyperize:
    case BoundRule::kPop: case BoundRule::kDilate: case BoundRule::kShell: case BoundRule::kDisplace:
    case BoundRule::kDisplaceMap:
      break;
  }
  (void)any_unbounded;
  DFM_UNREACHABLE("not a fold's rule");
}

Bound interpret(const Program& program, const SceneObject& object, Scratch& scratch) {
  const vec4* P = program.params.data();
  std::vector<Bound>& hits = scratch.hits;
  std::vector<const Instruction*>& pushes = scratch.pushes;
  hits.clear();
  pushes.clear();
  for (uint32_t i = object.begin; i < object.end; ++i) {
    const Instruction& ins = program.object_code[i];
    switch (op_row(ins.op).role) {
      case OpRole::kLeaf:
        hits.push_back(leaf_bound(program, ins, scratch));
        break;
      case OpRole::kPush:
        pushes.push_back(&ins);
        break;
      case OpRole::kPop:
        DFM_CHECK(!pushes.empty() && !hits.empty(), "a pop without its push or a hit");
        hits.back() = pop_bound(hits.back(), *pushes.back(), ins, P);
        pushes.pop_back();
        break;
      case OpRole::kModifier:
        DFM_CHECK(!hits.empty(), "a modifier without a hit");
        hits.back() = modify_bound(hits.back(), ins, P);
        break;
      case OpRole::kFold: {
        DFM_CHECK(ins.arg >= 1 && ins.arg <= hits.size(), "a fold over more hits than exist");
        const size_t first = hits.size() - ins.arg;
        const Bound folded = fold_bound(ins, hits.data() + first, ins.arg, P);
        hits.resize(first);
        hits.push_back(folded);
        break;
      }
    }
  }
  DFM_CHECK(hits.size() == 1 && pushes.empty(), "unbalanced object");
  return hits.empty() ? make_unbounded(true) : hits.back();
}

ObjectBounds finish(const Bound& b) {
  ObjectBounds out;
  if (b.shape == Shape::kEmpty) {
    out.lo = vec3(1.0f);
    out.hi = vec3(-1.0f);
    return out;
  }
  if (b.shape == Shape::kBox) {
    const float pad = b.err / b.kappa;
    out.lo = b.lo - vec3(pad);
    out.hi = b.hi + vec3(pad);
    out.kappa = b.kappa * (1.0f - kKappaSlack);
    const bool finite = std::isfinite(pad) && magnitude(out.lo, out.hi) <= kMaxCoordinate;
    if (finite && out.kappa >= kMinKappa && out.kappa <= 1.0f && glm::all(glm::lessThanEqual(out.lo, out.hi)))
      return out;
  }
  out = ObjectBounds{};
  out.bounded = false;
  return out;
}

ObjectBounds bounds_of(const Program& program, size_t index, Scratch& scratch) {
  return finish(interpret(program, program.objects[index], scratch));
}

// ---- the BVH ----

struct Ref {
  vec3 lo, hi, centre;
  float kappa;
  uint32_t object;
};

float area(vec3 lo, vec3 hi) {
  const vec3 e = glm::max(hi - lo, vec3(0.0f));
  return e.x * e.y + e.y * e.z + e.z * e.x;
}

struct Range {
  uint32_t node, begin, end;
};

void build_bvh(std::vector<Ref>& refs, std::vector<BvhNode>& nodes) {
  constexpr int kBins = 16;
  nodes.clear();
  if (refs.empty()) return;
  nodes.reserve(2 * (refs.size() / kBvhLeafSize + 1));
  nodes.emplace_back();
  std::vector<Range> todo{{0, 0, uint32_t(refs.size())}};
  while (!todo.empty()) {
    const Range r = todo.back();
    todo.pop_back();
    BvhNode node;
    node.lo = vec3(std::numeric_limits<float>::infinity());
    node.hi = vec3(-std::numeric_limits<float>::infinity());
    vec3 clo = node.lo, chi = node.hi;
    for (uint32_t i = r.begin; i < r.end; ++i) {
      node.lo = glm::min(node.lo, refs[i].lo);
      node.hi = glm::max(node.hi, refs[i].hi);
      node.kappa = std::min(node.kappa, refs[i].kappa);
      clo = glm::min(clo, refs[i].centre);
      chi = glm::max(chi, refs[i].centre);
    }
    const uint32_t count = r.end - r.begin;
    if (count <= kBvhLeafSize) {
      node.first = r.begin;
      node.count = count;
      nodes[r.node] = node;
      continue;
    }
    // Binned SAH along the axis of the widest centroid spread.
    const vec3 spread = chi - clo;
    const int axis = spread.x >= spread.y && spread.x >= spread.z ? 0 : (spread.y >= spread.z ? 1 : 2);
    uint32_t mid = r.begin + count / 2;
    if (spread[axis] > 0.0f) {
      struct Bin {
        vec3 lo{std::numeric_limits<float>::infinity()}, hi{-std::numeric_limits<float>::infinity()};
        uint32_t n = 0;
      } bins[kBins];
      const float scale = float(kBins) / spread[axis];
      auto bin_of = [&](const Ref& ref) {
        return std::min(kBins - 1, int((ref.centre[axis] - clo[axis]) * scale));
      };
      for (uint32_t i = r.begin; i < r.end; ++i) {
        Bin& b = bins[bin_of(refs[i])];
        b.lo = glm::min(b.lo, refs[i].lo);
        b.hi = glm::max(b.hi, refs[i].hi);
        ++b.n;
      }
      // Sweep from the right for the costs of the right parts, then from the left.
      constexpr float kInf = std::numeric_limits<float>::infinity();
      float right_cost[kBins];
      vec3 lo(kInf), hi(-kInf);
      uint32_t n = 0;
      for (int i = kBins - 1; i > 0; --i) {
        lo = glm::min(lo, bins[i].lo);
        hi = glm::max(hi, bins[i].hi);
        n += bins[i].n;
        right_cost[i] = n ? area(lo, hi) * float(n) : 0.0f;
      }
      float best = kInf;
      int split = -1;
      lo = vec3(kInf);
      hi = vec3(-kInf);
      n = 0;
      for (int i = 0; i < kBins - 1; ++i) {
        lo = glm::min(lo, bins[i].lo);
        hi = glm::max(hi, bins[i].hi);
        n += bins[i].n;
        if (n == 0 || n == count) continue;
        const float cost = area(lo, hi) * float(n) + right_cost[i + 1];
        if (cost < best) {
          best = cost;
          split = i;
        }
      }
      if (split >= 0) {
        const auto it = std::partition(refs.begin() + r.begin, refs.begin() + r.end,
                                       [&](const Ref& ref) { return bin_of(ref) <= split; });
        mid = uint32_t(it - refs.begin());
      }
    }
    if (mid == r.begin || mid == r.end || spread[axis] <= 0.0f) {
      // Coincident centroids (or a bin holding all): the median by object index keeps
      // the tree balanced and the build deterministic.
      mid = r.begin + count / 2;
      std::nth_element(refs.begin() + r.begin, refs.begin() + mid, refs.begin() + r.end,
                       [&](const Ref& a, const Ref& b) {
                         return a.centre[axis] < b.centre[axis] ||
                                (a.centre[axis] == b.centre[axis] && a.object < b.object);
                       });
    }
    node.first = uint32_t(nodes.size());
    node.count = 0;
    nodes[r.node] = node;
    nodes.emplace_back();
    nodes.emplace_back();
    todo.push_back({node.first, r.begin, mid});
    todo.push_back({node.first + 1, mid, r.end});
  }
}

}  // namespace

ObjectBounds compute_object_bounds(const Program& program, size_t index) {
  Scratch scratch;
  return bounds_of(program, index, scratch);
}

void build_culling(Program& program) {
  const size_t n = program.objects.size();
  program.object_bounds.resize(n);
  program.unbounded_objects.clear();
  Scratch scratch;
  std::vector<Ref> refs;
  refs.reserve(n);
  for (size_t i = 0; i < n; ++i) {
    const ObjectBounds b = bounds_of(program, i, scratch);
    program.object_bounds[i] = b;
    if (!b.bounded) {
      program.unbounded_objects.push_back(uint32_t(i));
    } else if (glm::all(glm::lessThanEqual(b.lo, b.hi))) {
      refs.push_back({b.lo, b.hi, 0.5f * (b.lo + b.hi), b.kappa, uint32_t(i)});
    }
  }
  build_bvh(refs, program.bvh);
  program.bvh_objects.resize(refs.size());
  for (size_t i = 0; i < refs.size(); ++i) program.bvh_objects[i] = refs[i].object;
}

}  // namespace dfm::sdf
