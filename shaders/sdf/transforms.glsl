// Domain transforms (thesis §3.5). A transform of an object applies the inverse
// transform to the point (§3.5), so parameters are packed already inverted: the
// renderer and the CPU evaluator never invert a matrix per sample.

// eq. 3.10 rigid body transform. The rows r0..r2 hold the inverse [R^T | -R^T t], so the
// result is R^-1 (p - t): rotate about the object's own centre, then translate (the
// order §3.5.1 asks for; eq. 3.10 as printed subtracts t after rotating).
vec3 tr_rigid_inverse(vec3 p, vec4 r0, vec4 r1, vec4 r2) {
  return vec3(dot(vec3(r0), p) + r0.w, dot(vec3(r1), p) + r1.w, dot(vec3(r2), p) + r2.w);
}

// eq. 3.11 / 3.13: scaling maps the point by the inverse factors; the distance of the
// children is then corrected by tr_scale_distance with the packed factor (s for a
// uniform scale, min(sx, sy, sz) for the non-uniform bound of eq. 3.13).
vec3 tr_scale_point(vec3 p, vec3 inverse_factors) {
  return p * inverse_factors;
}

vec2 tr_scale_distance(vec2 hit, float factor) {
  return vec2(hit.x * factor, hit.y);
}

// §3.7.4 infinite repetition: the point folded into the cell of size `period` centred on
// the origin, per axis; a period of 0 leaves that axis alone. Exact for a child that fits
// in its cell (and a bound only then: a child larger than the cell overestimates).
vec3 tr_repeat(vec3 p, vec3 period) {
  vec3 q = p - period * floor(p / max(period, vec3(1e-30f)) + 0.5f);
  return vec3(period.x > 0.0f ? q.x : p.x, period.y > 0.0f ? q.y : p.y,
              period.z > 0.0f ? q.z : p.z);
}

// Finite repetition: `count` copies per axis (1 = none), spaced by `period`, centred on the
// origin. Same exactness as tr_repeat; outside the array the nearest copy is used.
vec3 tr_repeat_finite(vec3 p, vec3 period, vec3 count) {
  vec3 half_span = 0.5f * (count - 1.0f);
  vec3 cell = clamp(floor(p / max(period, vec3(1e-30f)) + half_span + 0.5f), vec3(0.0f), count - 1.0f);
  return p - period * (cell - half_span);
}

// Mirror (symmetry): each axis with a flag above 0.5 is folded by abs(), so the child's
// half on the positive side also appears on the negative side. 1-Lipschitz: a bound.
vec3 tr_mirror(vec3 p, vec3 axes) {
  return vec3(axes.x > 0.5f ? abs(p.x) : p.x, axes.y > 0.5f ? abs(p.y) : p.y,
              axes.z > 0.5f ? abs(p.z) : p.z);
}
