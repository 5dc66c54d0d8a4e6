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
