// Distance functions of the basic primitives (thesis §3.4).
//
// Written once in the common subset of GLSL 3.30 and C++/GLM (DESIGN.md): the shader
// generator pastes this file into every generated fragment shader, and the CPU
// evaluator compiles it as C++ through server/sdf/glsl.h. Rules for this file:
// float literals carry `f`; no in/out/inout qualifiers; swizzles only inside a
// constructor (`vec2(p.x, p.z)`); no preprocessor directives.
//
// Every primitive is centred at the origin in its local frame; rigid body transforms
// place it (§3.5.1). Sizes are full extents, as in the thesis's figures.

// eq. 3.1, exact.
float sd_sphere(vec3 p, float radius) {
  return length(p) - radius;
}

// eq. 3.2, exact for a unit normal; `normal` is normalized when parameters are packed.
float sd_plane(vec3 p, vec3 normal, float offset) {
  return dot(p, normal) - offset;
}

// eq. 3.3, exact. The eight cases of the box equation collapse to this form: outside,
// length(max(q, 0)) is the distance to the nearest face, edge or vertex V of |P|
// (components with q <= 0 drop out); inside, the max of the face distances.
float sd_box_exact(vec3 p, vec3 size) {
  vec3 q = abs(p) - 0.5f * size;
  return length(max(q, 0.0f)) + min(max(q.x, max(q.y, q.z)), 0.0f);
}

// eq. 3.4, the box as an intersection of three slabs: a bound, never above the exact
// distance and at least 1/sqrt(3) of it.
float sd_box_approx(vec3 p, vec3 size) {
  vec3 q = abs(p) - 0.5f * size;
  return max(q.x, max(q.y, q.z));
}

// eq. 3.5, an infinite cylinder about y cropped by |y| = height/2: a bound (the
// cross-section behaves like the box approximation near the rims).
float sd_cylinder(vec3 p, float radius, float height) {
  return max(length(vec2(p.x, p.z)) - radius, abs(p.y) - 0.5f * height);
}

// eq. 3.6 with theta = arctan(r/h): the infinite double cone clipped by the planes
// y = 0 and y = h. As in the thesis the apex is at the origin and the circular cap of
// radius r at y = h (the cup of §5.8 uses it this way up). A bound.
float sd_cone(vec3 p, float radius, float height) {
  float slant = sqrt(radius * radius + height * height);
  float side = (length(vec2(p.x, p.z)) * height - abs(p.y) * radius) / slant;
  return max(side, max(p.y - height, -p.y));
}

// eq. 3.7, exact: revolve a circle of radius inner_radius about the circle of radius
// outer_radius in the x-z plane.
float sd_torus(vec3 p, float outer_radius, float inner_radius) {
  vec2 q = vec2(length(vec2(p.x, p.z)) - outer_radius, p.y);
  return length(q) - inner_radius;
}

// The box node picks eq. 3.3 or eq. 3.4 by its `exact` parameter at run time, so
// toggling it is a parameter edit and never recompiles the shader.
float sd_box(vec3 p, vec3 size, float exact) {
  return (exact > 0.5f) ? sd_box_exact(p, size) : sd_box_approx(p, size);
}

// ---- primitives users expect beyond the thesis's (exact unless noted) ----

// A capsule: the segment from y = -height/2 to y = height/2, thickened by radius.
float sd_capsule(vec3 p, float radius, float height) {
  float half_h = 0.5f * height;
  vec3 q = vec3(p.x, p.y - clamp(p.y, -half_h, half_h), p.z);
  return length(q) - radius;
}

// A box of full extents `size` whose edges are rounded by `radius` (at most half the
// smallest extent): the exact box shrunk by radius, then dilated by it (§3.7.5).
float sd_rounded_box(vec3 p, vec3 size, float radius) {
  vec3 q = abs(p) - (0.5f * size - vec3(radius));
  return length(max(q, 0.0f)) + min(max(q.x, max(q.y, q.z)), 0.0f) - radius;
}

// A hexagonal prism about y: `radius` is the distance from the axis to a side face (the
// apothem), `height` the full extent in y. Exact.
float sd_hex_prism(vec3 p, float radius, float height) {
  // Fold into one sector with the mirror across the line at 30 degrees.
  vec3 k = vec3(-0.8660254f, 0.5f, 0.57735027f);
  vec2 q = vec2(abs(p.x), abs(p.z));
  q = q - 2.0f * min(dot(vec2(k.x, k.y), q), 0.0f) * vec2(k.x, k.y);
  vec2 d = vec2(length(q - vec2(clamp(q.x, -k.z * radius, k.z * radius), radius)) * sign(q.y - radius),
                abs(p.y) - 0.5f * height);
  return min(max(d.x, d.y), 0.0f) + length(max(d, 0.0f));
}

// §3.8.1 ellipsoid with semi-axes `radii`. The exact distance needs the roots of a
// sixth-degree polynomial; this is the unit sphere under the non-uniform scale of
// eq. 3.13, (|p / r| - 1) * min(r): a bound that never overestimates, exact on the
// surface and along the shortest axis.
float sd_ellipsoid(vec3 p, vec3 radii) {
  return (length(p / radii) - 1.0f) * min(radii.x, min(radii.y, radii.z));
}

// An axis-aligned half-space: the solid p[axis] <= offset, or p[axis] >= offset when
// `flip` is set. Exact. The plane node (eq. 3.2) is the same solid with any normal; this
// form is for cuts in CSG, where the axis is an enumeration and no normal can be zero.
float sd_half_space(vec3 p, float axis, float offset, float flip) {
  float c = axis < 0.5f ? p.x : (axis < 1.5f ? p.y : p.z);
  return (flip > 0.5f) ? offset - c : c - offset;
}

// The two fields above are affine in the point: along a unit direction d each changes at
// a constant rate, so a ray from p meets the surface at t = -sd(p) / rate where the rate
// is negative, and never where it is not (sdf/ops.h OpRow::glsl_rate).
float rate_plane(vec3 d, vec3 normal, float offset) {
  return dot(d, normal);
}
float rate_half_space(vec3 d, float axis, float offset, float flip) {
  return sd_half_space(d, axis, 0.0f, flip);
}
