// Texture parameterizations (§4.5.1), in the GLSL/C++ common subset (sdf/glsl.h): the
// renderer colours surfaces with them and the distance function displaces with them
// (§5.9.3), and the CPU evaluator runs the same code, so displaced surfaces agree.
//
// Every map takes q, the point in the primitive's own frame minus the centre of its
// mapping box, and the half extents `ext` of that box (flatten.cpp), and returns texture
// coordinates (s, t) whose unit square covers the image once, t = 1 at the image's top:
//   1 sphere       s = 1/2 + atan2(x, z) / 2π (the image's centre faces +z, the default
//                  view, and s grows eastward, so images read unmirrored), t = 1 - θ/π
//                  with θ the polar angle from +y. Independent of |q|: on other kinds this
//                  is the two-part mapping through a bounding sphere.
//   2 box          planar by the dominant axis of q / ext (on a box: its face normal):
//                  each face shows the whole image, upright on the four sides, seen from
//                  outside; the top and bottom faces have s along +x.
//   3 cylinder     s as the sphere's; t linear in y over the height 2 ext.y.
//   4 torus        s as the sphere's around the y axis; t = atan2(y, ρ - R) / 2π around
//                  the tube (t = 0 on the outer equator, 1/4 on top), R = ext.x - ext.y.
//   5 bounding box two-part (Bier and Sloan): q is first pushed along the ray from the
//                  centre onto the bounding box's surface, then mapped as a box.
//   6 planar       along the dominant axis of `ext` (a plane's normal there): the other
//                  two coordinates in units, one image per unit square.

const float TEX_PI = 3.14159265358979f;

float tex_longitude(vec3 q) {
  return 0.5f + atan(q.x, q.z) / (2.0f * TEX_PI);
}

vec2 tex_sphere(vec3 q) {
  float r = length(q);
  float c = r > 0.0f ? clamp(q.y / r, -1.0f, 1.0f) : 0.0f;
  return vec2(tex_longitude(q), 1.0f - acos(c) / TEX_PI);
}

// The face's own (s, t) for the dominant axis of q / ext.
vec2 tex_box(vec3 q, vec3 ext) {
  vec3 a = abs(q) / max(ext, vec3(1e-6f));
  vec3 n = 0.5f * q / max(ext, vec3(1e-6f));  // each coordinate in [-1/2, 1/2] on the box
  if (a.x >= a.y && a.x >= a.z) return vec2(q.x > 0.0f ? -n.z : n.z, n.y) + 0.5f;
  if (a.y >= a.z) return vec2(n.x, q.y > 0.0f ? -n.z : n.z) + 0.5f;
  return vec2(q.z > 0.0f ? n.x : -n.x, n.y) + 0.5f;
}

vec2 tex_cylinder(vec3 q, vec3 ext) {
  return vec2(tex_longitude(q), 0.5f + 0.5f * q.y / max(ext.y, 1e-6f));
}

vec2 tex_torus(vec3 q, vec3 ext) {
  float ring = length(vec2(q.x, q.z)) - (ext.x - ext.y);
  float t = atan(q.y, ring) / (2.0f * TEX_PI);
  return vec2(tex_longitude(q), t < 0.0f ? t + 1.0f : t);
}

vec2 tex_bounding_box(vec3 q, vec3 ext) {
  vec3 a = abs(q) / max(ext, vec3(1e-6f));
  float m = max(a.x, max(a.y, a.z));
  return tex_box(m > 0.0f ? q / m : q, ext);
}

vec2 tex_planar(vec3 q, vec3 axis) {
  vec3 a = abs(axis);
  if (a.x >= a.y && a.x >= a.z) return vec2(axis.x > 0.0f ? -q.z : q.z, q.y);
  if (a.y >= a.z) return vec2(q.x, axis.y > 0.0f ? -q.z : q.z);
  return vec2(axis.z > 0.0f ? q.x : -q.x, q.y);
}

// `mode` is resolved (1 to 6; flatten.cpp turns 0 into the kind's own).
vec2 tex_map(int mode, vec3 q, vec3 ext) {
  if (mode == 2) return tex_box(q, ext);
  if (mode == 3) return tex_cylinder(q, ext);
  if (mode == 4) return tex_torus(q, ext);
  if (mode == 5) return tex_bounding_box(q, ext);
  if (mode == 6) return tex_planar(q, ext);
  return tex_sphere(q);
}

// Texture coordinates with the object's placement: (offset, scale) as in §5.9.2.
vec2 tex_coords(int mode, vec3 q, vec3 ext, vec3 offset, vec3 scale) {
  vec2 st = tex_map(mode, q, ext);
  return vec2(st.x * scale.x + offset.x, st.y * scale.y + offset.y);
}

// Displacement maps (sdf::OpCode::kDisplaceMap, §5.9.3): the height h in [0, 1] at the
// leaf's own point lowers its distance d by amount * h (bright texels raise the surface),
// and near the surface the result is multiplied by the leaf's displacement scale
// (appearance slot 3 .w, scene/flatten.cpp) so it keeps the primitive's Lipschitz factor.
// The surface moves at most |amount|, so outside a band around it d - |amount| (inside,
// d + |amount|) bounds the displaced distance without sampling the map: displace_far
// returns that bound, or 0 inside the band. The band reaches displace_band(amount) beyond
// |amount|, so the bound never comes near the hit threshold (epsilon < 0.01).
float displace_band(float amount) { return 0.5f * abs(amount) + 0.01f; }

float displace_far(float d, float amount) {
  float a = abs(amount);
  float tau = displace_band(amount);
  if (d - a > tau) return d - a;
  if (d + a < -tau) return d + a;
  return 0.0f;
}

// The map's texture coordinates at p from appearance slots 1 to 4 (scene/flatten.h).
vec2 displace_coords(vec3 p, vec4 s1, vec4 s2, vec4 s3, vec4 s4) {
  return tex_coords(int(s1.w + 0.5f), p - vec3(s3), vec3(s4), vec3(s1), vec3(s2));
}
