// Domain transforms (thesis §3.5). A transform of an object applies the inverse
// transform to the point (§3.5), so parameters are packed already inverted: the
// renderer and the CPU evaluator never invert a matrix per sample.

// eq. 3.10 rigid body transform: R^-1 (p - t), so the object rotates about its own centre,
// then moves by t (the order §3.5.1 asks for; eq. 3.10 as printed subtracts t after
// rotating). The rotation is the unit quaternion q^-1 = (u, w), so two slots (q^-1),
// (t, 0) hold the transform: R^-1 v = v + w c + u x c with c = 2 u x v. A slot costs a
// texel fetch per evaluation where the parameters are data (codegen/scene_tables.h),
// which is more than the six extra multiplies against three rows.
vec3 tr_rigid(vec3 p, vec4 q, vec3 t) {
  vec3 v = p - t;
  vec3 u = vec3(q.x, q.y, q.z);
  vec3 c = cross(u, v) * 2.0f;
  return v + c * q.w + cross(u, c);
}

// The same for a child whose field does not change under rotation about its centre (a
// sphere): the shader generator emits this in place of tr_rigid there.
vec3 tr_translate(vec3 p, vec3 t) {
  return p - t;
}

// An affine map (shear, push_affine): rows r0..r2 of the inverse [A^-1 | -A^-1 t].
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

// eq. 3.20 twist about the y axis: x and z rotate by a(y) = rate * y. Distances are not
// preserved: the domain map stretches by at most 1 + |rate| * r at distance r from the
// axis, so the flattener divides steps by 1 + |rate| * radius for a child that lies
// within `radius` of the axis (scene/flatten.cpp, §4.2.2).
vec3 tr_twist(vec3 p, float rate) {
  float a = rate * p.y;
  float c = cos(a);
  float s = sin(a);
  return vec3(c * p.x - s * p.z, p.y, s * p.x + c * p.z);
}

// Bend: the twist's sibling in the x-y plane, which rotates by a(x) = rate * x about the
// z axis, so a bar along x bends into an arch, its ends down for rate > 0 (up for
// rate < 0). The same step bound as the twist, 1 + |rate| * radius, for a child within
// `radius` of the z axis.
vec3 tr_bend(vec3 p, float rate) {
  float a = rate * p.x;
  float c = cos(a);
  float s = sin(a);
  return vec3(c * p.x - s * p.y, s * p.x + c * p.y, p.z);
}

// The L^n norm of a vector (any n >= 1), scaled by its largest component so that
// |x|^n cannot overflow for large n.
float lp_norm(vec3 v, float n) {
  vec3 a = abs(v);
  float m = max(a.x, max(a.y, a.z));
  if (m <= 0.0f) return 0.0f;
  vec3 q = a / m;
  return m * pow(pow(q.x, n) + pow(q.y, n) + pow(q.z, n), 1.0f / n);
}

// Hyperize (§5.8, the cup's handle): "squaring the domain of the ground plane". In the
// plane through `center` perpendicular to `axis` (0 x, 1 y, 2 z; 1 is the ground plane),
// the point keeps its direction from the centre but its Euclidean radius is replaced by
// its L^n radius. A child that is round about the axis (a torus, a cylinder) turns into
// a rounded square: n = 2 changes nothing, n = 4 is a squircle, large n a square; n < 2
// gives a rounded diamond. The map's Lipschitz factor depends on n only
// (scene/flatten.cpp, hyperize_lipschitz).
vec3 tr_hyperize(vec3 p, vec3 center, float axis, float exponent) {
  vec3 q = p - center;
  vec3 e = vec3(axis < 0.5f ? 1.0f : 0.0f, (axis > 0.5f && axis < 1.5f) ? 1.0f : 0.0f,
                axis > 1.5f ? 1.0f : 0.0f);
  vec3 along = dot(q, e) * e;
  vec3 plane = q - along;
  float r2 = length(plane);
  float s = r2 > 0.0f ? lp_norm(plane, exponent) / r2 : 1.0f;
  return center + along + plane * s;
}
