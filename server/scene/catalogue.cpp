#include "scene/catalogue.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iterator>
#include <string_view>
#include <utility>

#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>

#include "scene/assets.h"
#include "sdf/check.h"

namespace dfm::scene {

float twist_lipschitz(float rate, float radius) { return 1.0f + std::fabs(rate) * radius; }

float hyperize_lipschitz(float exponent) {
  // The map keeps directions in the plane and scales the radius by g(theta), the L^n
  // radius of the unit vector at angle theta. In polar coordinates its Jacobian is
  // [[g, g'], [0, g]], whose largest singular value is (sqrt(g'^2 + 4 g^2) + |g'|) / 2.
  // g is symmetric about every multiple of 45 degrees, so [0, 45] degrees suffice; the
  // maximum over a fine sampling is raised by 0.5% for what falls between samples.
  const double n = std::max(1.0, double(exponent));
  constexpr int kSamples = 4096;
  double worst = 1.0;
  for (int i = 0; i <= kSamples; ++i) {
    const double th = 0.78539816339744831 * double(i) / kSamples;  // pi / 4
    const double c = std::cos(th), s = std::sin(th);
    const double sum = std::pow(c, n) + std::pow(s, n);
    const double g = std::pow(sum, 1.0 / n);
    const double dg = std::pow(sum, 1.0 / n - 1.0) * (std::pow(s, n - 1.0) * c - std::pow(c, n - 1.0) * s);
    worst = std::max(worst, 0.5 * (std::sqrt(dg * dg + 4.0 * g * g) + std::fabs(dg)));
  }
  return float(worst * 1.005);
}

float fbm_gradient_bound(float frequency, int octaves) {
  // noise_fbm (operators.glsl): octave i has amplitude 2^-i and frequency 2^i f, so each
  // adds at most 3 sqrt(3) f; the sum is divided by the amplitudes' sum 2 - 2^(1 - n).
  const int n = std::max(1, octaves);
  return 3.0f * std::sqrt(3.0f) * frequency * float(n) / (2.0f - std::ldexp(1.0f, 1 - n));
}

glm::vec4 morph_weights(glm::vec3 weights, size_t count) {
  float w[3] = {weights.x, count > 1 ? weights.y : 0.0f, count > 2 ? weights.z : 0.0f};
  float sum = w[0] + w[1] + w[2];
  if (!(sum > 0.0f)) {
    for (size_t i = 0; i < 3; ++i) w[i] = i < count ? 1.0f : 0.0f;
    sum = float(count);
  }
  int heaviest = 0;
  for (int i = 1; i < 3; ++i)
    if (w[i] > w[heaviest]) heaviest = i;
  return glm::vec4(w[0] / sum, w[1] / sum, w[2] / sum, float(heaviest));
}

float blend_lipschitz(float la, float lb, float gap, float k) {
  // eq. 3.19: grad d = beta grad dA + (1 - beta) grad dB + (dA - dB) grad beta. The first
  // two terms are at most max(La, Lb). beta = smoothstep(0, k, r) has slope 6 t (1 - t) / k
  // at r = t k, where |dA - dB| <= gap + (La + Lb) t k (gap = |dA(c) - dB(c)| at the
  // centre); 6 t (1 - t) gap / k + 6 t^2 (1 - t) (La + Lb) is at most 1.5 gap / k +
  // 8/9 (La + Lb) (t = 1/2 and t = 2/3).
  return std::max(la, lb) + (8.0f / 9.0f) * (la + lb) + 1.5f * gap / k;
}

const char* param_display_name(const char* name) {
  // One table for every kind and setting: sorted by identifier.
  static constexpr std::pair<std::string_view, const char*> kNames[] = {
      {"ambient", "Ambient light"},
      {"amplitude", "Amplitude"},
      {"ao_k1", "AO strength (k1)"},
      {"ao_k2", "AO falloff (k2)"},
      {"ao_samples", "AO samples"},
      {"ao_step", "AO step"},
      {"axes", "Mirror axes"},
      {"axis", "Axis"},
      {"background", "Background colour"},
      {"background_mode", "Background"},
      {"by", "Moves with"},
      {"center", "Centre"},
      {"color", "Colour"},
      {"color2", "Second colour"},
      {"count", "Copies"},
      {"deceleration", "Deceleration"},
      {"displacement", "Displacement map"},
      {"displacement_amount", "Displacement amount"},
      {"environment", "Environment"},
      {"epsilon", "Hit threshold"},
      {"exact", "Exact distance"},
      {"exponent", "Exponent"},
      {"factor", "Factor"},
      {"factors", "Factors"},
      {"flip", "Flip"},
      {"frequency", "Frequency"},
      {"grid", "Grid"},
      {"height", "Height"},
      {"image", "Image"},
      {"inner_radius", "Inner radius"},
      {"intensity", "Intensity"},
      {"mapping", "Texture mapping"},
      {"material", "Material"},
      {"max_distance", "Max distance"},
      {"max_steps", "Max steps"},
      {"normal", "Normal"},
      {"normal_h", "Normal spacing"},
      {"octaves", "Octaves"},
      {"offset", "Offset"},
      {"outer_radius", "Outer radius"},
      {"penumbra", "Penumbra"},
      {"period", "Period"},
      {"position", "Position"},
      {"radii", "Radii"},
      {"radius", "Radius"},
      {"rate", "Rate"},
      {"rotation", "Rotation"},
      {"shadow", "Shadow"},
      {"shadow_steps", "Shadow steps"},
      {"size", "Size"},
      {"specular_exponent", "Specular exponent"},
      {"step_factor", "Step factor"},
      {"texture_offset", "Texture offset"},
      {"texture_scale", "Texture scale"},
      {"thickness", "Thickness"},
      {"translation", "Translation"},
      {"turbulence", "Turbulence"},
      {"type", "Type"},
      {"weights", "Weights"},
  };
  const std::string_view key(name);
  const auto* end = std::end(kNames);
  const auto* it = std::lower_bound(std::begin(kNames), end, key,
                                    [](const auto& row, std::string_view k) { return row.first < k; });
  return it != end && it->first == key ? it->second : name;
}

namespace {

// Every spec of `specs` gets its display name (ParamSpec::display_name).
std::vector<ParamSpec> with_display_names(std::vector<ParamSpec> specs) {
  for (ParamSpec& p : specs)
    if (!p.display_name) p.display_name = param_display_name(p.name);
  return specs;
}

constexpr float kMaxLength = 1.0e4f;    // largest size or radius accepted (scene units)
constexpr float kMinLength = 1.0e-4f;   // smallest; zero-size objects are rejected
constexpr float kMaxPosition = 1.0e6f;  // largest coordinate of a translation or light

ParamSpec length_param(const char* name, float value, const char* doc) {
  return {name, ParamType::kFloat, {value, 0, 0, 0}, kMinLength, kMaxLength, doc};
}
ParamSpec color_param(float r, float g, float b) {
  return {"color", ParamType::kColor, {r, g, b, 0}, 0.0f, 1.0f, "diffuse colour (linear RGB)"};
}

// ---- lowering (Lowering in catalogue.h) ----

using glm::vec3;
using glm::vec4;
using sdf::OpCode;

// Slots an instruction reads: a kind owns at least those.
uint8_t op_slots(OpCode op) { return uint8_t(sdf::slots_read(op)); }

Lowering primitive(OpCode op, std::vector<PackField> fields, Mapping mapping, MappingBoxFunction box,
                   PackFunction pack = nullptr) {
  Lowering l;
  l.in_field = true;
  l.op = op;
  l.slots = op_slots(op);
  l.fields = std::move(fields);
  l.pack = pack;
  l.mapping = mapping;
  l.mapping_box = box;
  return l;
}

// `slots` 0: those the push reads.
Lowering transform(OpCode op, std::vector<PackField> fields, PackFunction pack = nullptr,
                   LipschitzRule rule = LipschitzRule::kFactor, uint8_t slots = 0, uint8_t factor_slot = 0,
                   ObjectMatrixFunction matrix = nullptr) {
  Lowering l;
  l.in_field = true;
  l.op = op;
  l.slots = slots ? slots : op_slots(op);
  l.fields = std::move(fields);
  l.pack = pack;
  l.lipschitz_rule = rule;
  l.factor_slot = factor_slot;
  l.object_matrix = matrix;
  return l;
}

Lowering operation(OpCode op, std::vector<PackField> fields, PackFunction pack = nullptr,
                   LipschitzRule rule = LipschitzRule::kFactor) {
  Lowering l;
  l.in_field = true;
  l.op = op;
  l.slots = op_slots(op);
  l.fields = std::move(fields);
  l.pack = pack;
  l.lipschitz_rule = rule;
  return l;
}

// The Distance Field node: the union of its children, no instruction of its own.
Lowering field_lowering() {
  Lowering l;
  l.lipschitz_rule = LipschitzRule::kLargest;
  return l;
}

// Packing that is more than copying (the slot layouts of sdf/ops.cpp's rows).
void pack_plane(const ParamValues& v, size_t, vec4* s) {
  s[0] = vec4(glm::normalize(v.v3("normal")), v.f("offset"));
}

void pack_rigid(const ParamValues& v, size_t, vec4* s) {
  const vec3 t = v.v3("translation");
  const vec4 q = v.v4("rotation");  // x, y, z, w
  // tr_rigid (shaders/sdf/transforms.glsl): the inverse rotation as a unit quaternion
  // (x, y, z, w), then the translation.
  const glm::quat inverse = glm::conjugate(glm::normalize(glm::quat(q[3], q[0], q[1], q[2])));
  s[0] = vec4(inverse.x, inverse.y, inverse.z, inverse.w);
  s[1] = vec4(t, 0.0f);
}

glm::mat4 matrix_rigid(const ParamValues& v) {
  const vec4 q = v.v4("rotation");  // stored x y z w
  const glm::quat rot(q[3], q[0], q[1], q[2]);
  // Object to world: rotate about the object's centre, then translate (§3.5.1).
  return glm::translate(glm::mat4(1.0f), v.v3("translation")) * glm::mat4_cast(rot);
}

glm::mat4 matrix_uniform_scale(const ParamValues& v) { return glm::scale(glm::mat4(1.0f), vec3(v.f("factor"))); }
glm::mat4 matrix_scale(const ParamValues& v) { return glm::scale(glm::mat4(1.0f), v.v3("factors")); }

void pack_uniform_scale(const ParamValues& v, size_t, vec4* s) {
  const float f = v.f("factor");
  s[0] = vec4(1.0f / f, 1.0f / f, 1.0f / f, f);  // eq. 3.11
}

void pack_scale(const ParamValues& v, size_t, vec4* s) {
  const vec3 f = v.v3("factors");
  s[0] = vec4(1.0f / f.x, 1.0f / f.y, 1.0f / f.z, std::min(f.x, std::min(f.y, f.z)));  // eq. 3.13
}

void pack_shear(const ParamValues& v, size_t, vec4* s) {
  // eq. 3.14: S moves coordinate `axis` by lambda times coordinate `by`; the domain
  // gets S^-1 (the same with -lambda). sigma = 1 / ||S^-1||_2, the largest singular
  // value of a shear: sqrt(1 + l^2/4) + |l|/2. d(S^-1 p) * sigma never overestimates,
  // since d is 1-Lipschitz and S^-1 stretches no distance by more than ||S^-1||.
  const float l = v.f("factor");
  const int axis = int(v.f("axis")), by = int(v.f("by"));
  glm::mat3 inv(1.0f);
  inv[by][axis] = -l;  // column `by`, row `axis`
  for (int i = 0; i < 3; ++i) s[i] = vec4(inv[0][i], inv[1][i], inv[2][i], 0.0f);
  const float norm = std::sqrt(1.0f + 0.25f * l * l) + 0.5f * std::fabs(l);
  s[3] = vec4(0, 0, 0, 1.0f / norm);
}

void pack_morph(const ParamValues& v, size_t children, vec4* s) { s[0] = morph_weights(v.v3("weights"), children); }

// Texture boxes (texturing.glsl).
void box_sphere(const ParamValues& v, vec3*, vec3* ext) { *ext = vec3(v.f("radius")); }
void box_box(const ParamValues& v, vec3*, vec3* ext) { *ext = 0.5f * v.v3("size"); }
void box_rounded_box(const ParamValues& v, vec3*, vec3* ext) { *ext = 0.5f * v.v3("size") + v.f("radius"); }
void box_ellipsoid(const ParamValues& v, vec3*, vec3* ext) { *ext = v.v3("radii"); }
void box_cylinder(const ParamValues& v, vec3*, vec3* ext) {  // and the hexagonal prism
  *ext = vec3(v.f("radius"), 0.5f * v.f("height"), v.f("radius"));
}
void box_cone(const ParamValues& v, vec3* centre, vec3* ext) {  // apex at the origin, cap at y = h
  *centre = vec3(0.0f, 0.5f * v.f("height"), 0.0f);
  *ext = vec3(v.f("radius"), 0.5f * v.f("height"), v.f("radius"));
}
void box_capsule(const ParamValues& v, vec3*, vec3* ext) {
  *ext = vec3(v.f("radius"), 0.5f * v.f("height") + v.f("radius"), v.f("radius"));
}
void box_torus(const ParamValues& v, vec3*, vec3* ext) {
  const float r = v.f("inner_radius"), R = v.f("outer_radius");
  *ext = vec3(R + r, r, R + r);
}
void box_plane(const ParamValues& v, vec3*, vec3* ext) { *ext = v.v3("normal"); }  // planar: the normal's axis
void box_half_space(const ParamValues& v, vec3*, vec3* ext) {
  vec3 axis(0.0f);
  axis[std::clamp(int(v.f("axis")), 0, 2)] = 1.0f;
  *ext = axis;
}

std::vector<KindSpec> build_catalogue() {
  using C = NodeCategory;
  using E = Exactness;
  std::vector<KindSpec> k;
  k.push_back({NodeKind::kRoot, "root", "Scene", C::kRoot, {}, 2, 2, E::kExact, nullptr, 1,
               "§5.4", Lowering{}});
  k.push_back({NodeKind::kDistanceField, "distance_field", "Distance Field", C::kDistanceField,
               {}, 0, -1, E::kBound, nullptr, 1, "§5.4, eq. 3.15",
               field_lowering()});
  k.push_back({NodeKind::kLighting,
               "lighting",
               "Lighting",
               C::kLighting,
               {{"ambient", ParamType::kColor, {0.12f, 0.13f, 0.15f, 0}, 0.0f, 1.0f,
                 "ambient term added to every lit surface (§4.4.2)"},
                {"specular_exponent", ParamType::kFloat, {32.0f, 0, 0, 0}, 1.0f, 4096.0f,
                 "Blinn-Phong exponent n (§4.4.2, Fig. 4.7)"},
                {"background", ParamType::kColor, {0.60f, 0.68f, 0.78f, 0}, 0.0f, 1.0f,
                 "colour of rays that hit nothing"},
                {"background_mode", ParamType::kInt, {0, 0, 0, 0}, 0.0f, 2.0f,
                 "0: the background colour as a gentle vertical gradient; 1: an inside-out "
                 "sphere, 2: an inside-out box, textured with `environment` (§3.6.3)"},
                {"environment", ParamType::kInt, {0, 0, 0, 0}, 0.0f, float(kMaxAssetId),
                 "id of the image material the environment shows (modes 1 and 2); 0: none"}},
               0,
               -1,
               E::kExact,
               nullptr,
               1,
               "§4.4, §4.6", Lowering{}});
  k.push_back({NodeKind::kSphere, "sphere", "Sphere", C::kPrimitive,
               {length_param("radius", 1.0f, "radius r"), color_param(0.85f, 0.25f, 0.2f)}, 0, 0,
               E::kExact, nullptr, 1, "eq. 3.1",
               primitive(OpCode::kSphere, {{"radius", 0, 0}}, Mapping::kSphere, box_sphere)});
  k.push_back({NodeKind::kPlane,
               "plane",
               "Plane",
               C::kPrimitive,
               {{"normal", ParamType::kVec3, {0, 1, 0, 0}, -1.0f, 1.0f,
                 "normal n0; normalized when packed, must not be zero"},
                {"offset", ParamType::kFloat, {0, 0, 0, 0}, -kMaxPosition, kMaxPosition,
                 "signed distance s of the plane from the origin"},
                color_param(0.8f, 0.8f, 0.8f)},
               0,
               0,
               E::kExact,
               nullptr,
               1,
               "eq. 3.2",
               primitive(OpCode::kPlane, {}, Mapping::kPlanar, box_plane, pack_plane)});
  k.push_back({NodeKind::kBox,
               "box",
               "Box",
               C::kPrimitive,
               {{"size", ParamType::kVec3, {1, 1, 1, 0}, kMinLength, kMaxLength,
                 "width, height, depth (full extents)"},
                {"exact", ParamType::kBool, {1, 0, 0, 0}, 0.0f, 1.0f,
                 "1: exact box (eq. 3.3); 0: the box approximation (eq. 3.4)"},
                color_param(0.25f, 0.55f, 0.85f)},
               0,
               0,
               E::kExactIfParam,
               "exact",
               1,
               "eq. 3.3, eq. 3.4",
               primitive(OpCode::kBox, {{"size", 0, 0}, {"exact", 0, 3}}, Mapping::kBox, box_box)});
  k.push_back({NodeKind::kCylinder, "cylinder", "Cylinder", C::kPrimitive,
               {length_param("radius", 0.5f, "radius r"),
                length_param("height", 1.0f, "height h, centred on the origin"),
                color_param(0.3f, 0.75f, 0.35f)},
               0, 0, E::kBound, nullptr, 1, "eq. 3.5",
               primitive(OpCode::kCylinder, {{"radius", 0, 0}, {"height", 0, 1}}, Mapping::kCylinder, box_cylinder)});
  k.push_back({NodeKind::kCone, "cone", "Cone", C::kPrimitive,
               {length_param("radius", 0.5f, "radius r of the cap at y = h"),
                length_param("height", 1.0f, "height h; the apex is at the origin"),
                color_param(0.9f, 0.7f, 0.2f)},
               0, 0, E::kBound, nullptr, 1, "eq. 3.6",
               primitive(OpCode::kCone, {{"radius", 0, 0}, {"height", 0, 1}}, Mapping::kCylinder, box_cone)});
  k.push_back({NodeKind::kTorus, "torus", "Torus", C::kPrimitive,
               {length_param("outer_radius", 1.0f, "radius ro of the circular inner axis"),
                length_param("inner_radius", 0.25f, "radius ri of the revolving circle"),
                color_param(0.7f, 0.35f, 0.8f)},
               0, 0, E::kExact, nullptr, 1, "eq. 3.7",
               primitive(OpCode::kTorus, {{"outer_radius", 0, 0}, {"inner_radius", 0, 1}}, Mapping::kTorus, box_torus)});
  k.push_back({NodeKind::kCapsule, "capsule", "Capsule", C::kPrimitive,
               {length_param("radius", 0.3f, "radius r"),
                length_param("height", 1.0f, "length of the axis segment, centred, along y"),
                color_param(0.35f, 0.7f, 0.75f)},
               0, 0, E::kExact, nullptr, 1, "segment thickened by r",
               primitive(OpCode::kCapsule, {{"radius", 0, 0}, {"height", 0, 1}}, Mapping::kCylinder, box_capsule)});
  k.push_back({NodeKind::kRoundedBox,
               "rounded_box",
               "Rounded Box",
               C::kPrimitive,
               {{"size", ParamType::kVec3, {1, 1, 1, 0}, kMinLength, kMaxLength,
                 "width, height, depth (full extents)"},
                {"radius", ParamType::kFloat, {0.1f, 0, 0, 0}, 0.0f, kMaxLength,
                 "edge radius, at most half the smallest extent"},
                color_param(0.4f, 0.6f, 0.9f)},
               0,
               0,
               E::kExact,
               nullptr,
               1,
               "eq. 3.3 dilated (§3.7.5)",
               primitive(OpCode::kRoundedBox, {{"size", 0, 0}, {"radius", 0, 3}}, Mapping::kBox, box_rounded_box)});
  k.push_back({NodeKind::kHexPrism, "hex_prism", "Hexagonal Prism", C::kPrimitive,
               {length_param("radius", 0.5f, "distance from the axis to a side face (apothem)"),
                length_param("height", 1.0f, "height, centred on the origin, along y"),
                color_param(0.8f, 0.5f, 0.3f)},
               0, 0, E::kExact, nullptr, 1, "hexagon extruded along y",
               primitive(OpCode::kHexPrism, {{"radius", 0, 0}, {"height", 0, 1}}, Mapping::kCylinder, box_cylinder)});
  k.push_back({NodeKind::kEllipsoid,
               "ellipsoid",
               "Ellipsoid",
               C::kPrimitive,
               {{"radii", ParamType::kVec3, {1.0f, 0.6f, 0.8f, 0}, kMinLength, kMaxLength,
                 "semi-axes along x, y, z"},
                color_param(0.9f, 0.45f, 0.55f)},
               0,
               0,
               E::kBound,
               nullptr,
               1,
               "§3.8.1 (bound of eq. 3.13)",
               primitive(OpCode::kEllipsoid, {{"radii", 0, 0}}, Mapping::kSphere, box_ellipsoid)});
  k.push_back({NodeKind::kHalfSpace,
               "half_space",
               "Half-Space",
               C::kPrimitive,
               {{"axis", ParamType::kInt, {1, 0, 0, 0}, 0.0f, 2.0f,
                 "the axis the bounding plane is perpendicular to: 0 x, 1 y, 2 z"},
                {"offset", ParamType::kFloat, {0, 0, 0, 0}, -kMaxPosition, kMaxPosition,
                 "position of the bounding plane along the axis"},
                {"flip", ParamType::kBool, {0, 0, 0, 0}, 0.0f, 1.0f,
                 "0: the solid below the plane (coordinate <= offset); 1: above it"},
                color_param(0.6f, 0.6f, 0.65f)},
               0,
               0,
               E::kExact,
               nullptr,
               1,
               "eq. 3.2 with an axis normal",
               primitive(OpCode::kHalfSpace, {{"axis", 0, 0}, {"offset", 0, 1}, {"flip", 0, 2}}, Mapping::kPlanar, box_half_space)});
  // A bound with Lipschitz factor sqrt(2), not 1 (§4.2.2). Inside the box trilinear
  // interpolation of a sampled distance field is 1-Lipschitz up to the curvature the
  // samples resolve. Outside, §3.9's |p - q| + field(q) grows by 1 normal to a face plus
  // the boundary field's slope along it, at right angles: up to sqrt(2) where the field's
  // gradient lies in the face (measured in tests/sdf/distance_grid_test.cpp), so it can
  // exceed the distance by that factor. With a factor of 1, rays could step that much too
  // far, and the soft shadows' closest-approach estimate (raymarch.frag), which assumes
  // the field grows no faster than the step, broke down into false shadows over the
  // object's faces (seen on a sampled box). Dividing by sqrt(2) makes both sound.
  k.push_back({NodeKind::kDistanceGrid,
               "distance_grid",
               "Distance Grid",
               C::kPrimitive,
               {{"grid", ParamType::kInt, {0, 0, 0, 0}, 0.0f, float(kMaxAssetId),
                 "id of the scene's grid asset whose samples this node shows (in the grid's "
                 "own coordinates; place it with a transform); 0: none, the empty field. "
                 "Must name an existing grid asset"},
                color_param(0.75f, 0.7f, 0.6f)},
               0,
               0,
               E::kBound,
               nullptr,
               1.41421356f,
               "§3.9, §5.11.1 (trilinear inside the box, box distance plus boundary value outside)",
               primitive(OpCode::kGrid, {}, Mapping::kBoundingBox, nullptr)});
  k.push_back({NodeKind::kRigidTransform,
               "rigid_transform",
               "Transform",
               C::kTransform,
               {{"translation", ParamType::kVec3, {0, 0, 0, 0}, -kMaxPosition, kMaxPosition,
                 "translation t"},
                {"rotation", ParamType::kQuat, {0, 0, 0, 1}, -kMaxPosition, kMaxPosition,
                 "rotation as a quaternion (x, y, z, w), stored normalized, §5.7.2"}},
               1,
               -1,
               E::kExact,
               nullptr,
               1,
               "eq. 3.8-3.10",
               transform(OpCode::kPushRigid, {}, pack_rigid, LipschitzRule::kFactor, 0, 0, matrix_rigid)});
  k.push_back({NodeKind::kUniformScale,
               "uniform_scale",
               "Uniform Scale",
               C::kTransform,
               {{"factor", ParamType::kFloat, {1, 0, 0, 0}, kMinLength, kMaxLength,
                 "scale factor s > 0"}},
               1,
               -1,
               E::kExact,
               nullptr,
               1,
               "eq. 3.11",
               transform(OpCode::kPushScale, {}, pack_uniform_scale, LipschitzRule::kFactor, 0, 0, matrix_uniform_scale)});
  k.push_back({NodeKind::kScale,
               "scale",
               "Scale",
               C::kTransform,
               {{"factors", ParamType::kVec3, {1, 1, 1, 0}, kMinLength, kMaxLength,
                 "scale factors sx, sy, sz > 0; the distance is multiplied by their minimum"}},
               1,
               -1,
               E::kBound,
               nullptr,
               1,
               "eq. 3.12, eq. 3.13",
               transform(OpCode::kPushScale, {}, pack_scale, LipschitzRule::kFactor, 0, 0, matrix_scale)});
  k.push_back({NodeKind::kRepeat, "repeat", "Repeat", C::kTransform,
               {{"period", ParamType::kVec3, {2, 2, 2, 0}, 0.0f, kMaxLength,
                 "cell size per axis; 0 leaves that axis unrepeated"}},
               1, -1, E::kBound, nullptr, 1, "§3.7.4 (exact while the child fits its cell)",
               transform(OpCode::kPushRepeat, {{"period", 0, 0}})});
  k.push_back({NodeKind::kRepeatFinite,
               "repeat_finite",
               "Repeat Finite",
               C::kTransform,
               {{"period", ParamType::kVec3, {2, 2, 2, 0}, kMinLength, kMaxLength,
                 "spacing of the copies per axis"},
                {"count", ParamType::kVec3, {3, 1, 3, 0}, 1.0f, 1000.0f,
                 "number of copies per axis (integers), centred on the origin"}},
               1,
               -1,
               E::kBound,
               nullptr,
               1,
               "§3.7.4, finite",
               transform(OpCode::kPushRepeatFinite, {{"period", 0, 0}, {"count", 1, 0}})});
  k.push_back({NodeKind::kMirror, "mirror", "Mirror", C::kTransform,
               {{"axes", ParamType::kVec3, {1, 0, 0, 0}, 0.0f, 1.0f,
                 "per axis 1 mirrors the positive half onto the negative, 0 leaves it"}},
               1, -1, E::kBound, nullptr, 1, "symmetry by abs() per axis",
               transform(OpCode::kPushMirror, {{"axes", 0, 0}})});
  k.push_back({NodeKind::kShear,
               "shear",
               "Shear",
               C::kTransform,
               {{"factor", ParamType::kFloat, {0.5f, 0, 0, 0}, -100.0f, 100.0f,
                 "shear factor lambda: coordinate `axis` moves by lambda times coordinate `by`"},
                {"axis", ParamType::kInt, {0, 0, 0, 0}, 0.0f, 2.0f, "the coordinate that moves: 0 x, 1 y, 2 z"},
                {"by", ParamType::kInt, {1, 0, 0, 0}, 0.0f, 2.0f, "the coordinate it moves with; not `axis`"}},
               1,
               -1,
               E::kBound,
               nullptr,
               1,
               "eq. 3.14, sigma = 1 / largest singular value of the inverse shear",
               transform(OpCode::kPushAffine, {}, pack_shear, LipschitzRule::kFactor, 4, 3)});
  // eq. 3.20 and its sibling: the factor is 1 + |rate| * radius (twist_lipschitz).
  const ParamSpec rate{"rate", ParamType::kFloat, {0.5f, 0, 0, 0}, -50.0f, 50.0f,
                       "rotation in radians per unit length along the axis"};
  k.push_back({NodeKind::kTwist,
               "twist",
               "Twist",
               C::kTransform,
               {rate,
                length_param("radius", 1.0f,
                             "the children lie within this distance of the y axis; the step "
                             "bound 1 + |rate| radius holds for them (§4.2.2)")},
               1,
               -1,
               E::kBound,
               nullptr,
               twist_lipschitz(0.5f, 1.0f),
               "eq. 3.20 about y; Lipschitz 1 + |rate| radius",
               transform(OpCode::kPushTwist, {{"rate", 0, 0}, {"radius", 0, 1}}, nullptr, LipschitzRule::kTwist)});
  k.push_back({NodeKind::kBend,
               "bend",
               "Bend",
               C::kTransform,
               {rate,
                length_param("radius", 1.0f,
                             "the children lie within this distance of the z axis; the step "
                             "bound 1 + |rate| radius holds for them (§4.2.2)")},
               1,
               -1,
               E::kBound,
               nullptr,
               twist_lipschitz(0.5f, 1.0f),
               "x-y rotation by rate * x (eq. 3.20 turned); Lipschitz 1 + |rate| radius",
               transform(OpCode::kPushBend, {{"rate", 0, 0}, {"radius", 0, 1}}, nullptr, LipschitzRule::kTwist)});
  k.push_back({NodeKind::kHyperize,
               "hyperize",
               "Hyperize",
               C::kTransform,
               {{"exponent", ParamType::kFloat, {4, 0, 0, 0}, 1.0f, 32.0f,
                 "n of the L^n radius: 2 changes nothing, 4 a squircle, large n a square"},
                {"axis", ParamType::kInt, {1, 0, 0, 0}, 0.0f, 2.0f,
                 "normal of the squared plane: 0 x, 1 y (the ground plane), 2 z"},
                {"center", ParamType::kVec3, {0, 0, 0, 0}, -kMaxPosition, kMaxPosition,
                 "the point the squaring is about"}},
               1,
               -1,
               E::kBound,
               nullptr,
               hyperize_lipschitz(4.0f),
               "§5.8 (Fig. 5.15b); Lipschitz from the exponent",
               transform(OpCode::kPushHyperize, {{"center", 0, 0}, {"exponent", 0, 3}, {"axis", 1, 0}}, nullptr, LipschitzRule::kHyperize)});
  k.push_back({NodeKind::kUnion, "union", "Union", C::kOperator, {}, 1, -1, E::kBound, nullptr,
               1, "eq. 3.15",
               operation(OpCode::kUnion, {})});
  k.push_back({NodeKind::kIntersection, "intersection", "Intersection", C::kOperator, {}, 2, -1,
               E::kBound, nullptr, 1, "eq. 3.16",
               operation(OpCode::kIntersection, {})});
  k.push_back({NodeKind::kDifference, "difference", "Difference", C::kOperator, {}, 2, -1,
               E::kBound, nullptr, 1, "eq. 3.17 (first child minus the rest)",
               operation(OpCode::kDifference, {})});
  // The chamfer's bevel plane (a + b - r) / sqrt(2) grows at up to sqrt(2) where the two
  // operands' gradients agree, so the chamfers are sqrt(2)-Lipschitz, not 1.
  constexpr float kSqrt2 = 1.41421356f;
  const ParamSpec blend{"radius", ParamType::kFloat, {0.25f, 0, 0, 0}, kMinLength, kMaxLength,
                        "blend radius k: the width of the fillet or bevel"};
  k.push_back({NodeKind::kSmoothUnion, "smooth_union", "Smooth Union", C::kOperator, {blend}, 2, -1,
               E::kBound, nullptr, 1, "polynomial smooth minimum",
               operation(OpCode::kSmoothUnion, {{"radius", 0, 0}})});
  k.push_back({NodeKind::kSmoothIntersection, "smooth_intersection", "Smooth Intersection",
               C::kOperator, {blend}, 2, -1, E::kBound, nullptr, 1, "polynomial smooth maximum",
               operation(OpCode::kSmoothIntersection, {{"radius", 0, 0}})});
  k.push_back({NodeKind::kSmoothDifference, "smooth_difference", "Smooth Difference", C::kOperator,
               {blend}, 2, -1, E::kBound, nullptr, 1, "first child minus the rest, smoothed",
               operation(OpCode::kSmoothDifference, {{"radius", 0, 0}})});
  k.push_back({NodeKind::kChamferUnion, "chamfer_union", "Chamfer Union", C::kOperator, {blend}, 2,
               -1, E::kBound, nullptr, kSqrt2, "union with a 45-degree bevel",
               operation(OpCode::kChamferUnion, {{"radius", 0, 0}})});
  k.push_back({NodeKind::kChamferIntersection, "chamfer_intersection", "Chamfer Intersection",
               C::kOperator, {blend}, 2, -1, E::kBound, nullptr, kSqrt2, "intersection with a bevel",
               operation(OpCode::kChamferIntersection, {{"radius", 0, 0}})});
  k.push_back({NodeKind::kChamferDifference, "chamfer_difference", "Chamfer Difference",
               C::kOperator, {blend}, 2, -1, E::kBound, nullptr, kSqrt2, "difference with a bevel",
               operation(OpCode::kChamferDifference, {{"radius", 0, 0}})});
  k.push_back({NodeKind::kDilate, "dilate", "Dilate", C::kOperator,
               {{"radius", ParamType::kFloat, {0.1f, 0, 0, 0}, -kMaxLength, kMaxLength,
                 "dilation by a sphere of this radius; negative erodes"}},
               1, -1, E::kBound, nullptr, 1, "§3.7.5",
               operation(OpCode::kDilate, {{"radius", 0, 0}})});
  k.push_back({NodeKind::kShell, "shell", "Shell", C::kOperator,
               {length_param("thickness", 0.05f, "thickness of the hollow skin")}, 1, -1, E::kBound,
               nullptr, 1, "onion: abs(d) - thickness / 2",
               operation(OpCode::kShell, {{"thickness", 0, 0}})});
  k.push_back({NodeKind::kMorph,
               "morph",
               "Morph",
               C::kOperator,
               {{"weights", ParamType::kVec3, {1, 1, 1, 0}, 0.0f, 1000.0f,
                 "weight of the first, second and third child, normalized by their sum over "
                 "the children present (all zero: equal weights)"}},
               2,
               3,
               E::kBound,
               nullptr,
               1,
               "eq. 3.18, weighted mean of two or three children",
               operation(OpCode::kMorph, {}, pack_morph, LipschitzRule::kMorph)});
  k.push_back({NodeKind::kBlend,
               "blend",
               "Blend",
               C::kOperator,
               {{"center", ParamType::kVec3, {0, 0, 0, 0}, -kMaxPosition, kMaxPosition,
                 "the point near which the second child shows"},
                length_param("radius", 1.0f,
                             "threshold k: from this distance on only the first child shows")},
               2,
               2,
               E::kBound,
               nullptr,
               blend_lipschitz(1.0f, 1.0f, 0.0f, 1.0f),
               "eq. 3.19; Lipschitz max(La, Lb) + 8/9 (La + Lb) + 1.5 |dA(c) - dB(c)| / k",
               operation(OpCode::kBlend, {{"center", 0, 0}, {"radius", 0, 3}}, nullptr, LipschitzRule::kBlend)});
  k.push_back({NodeKind::kDisplace,
               "displace",
               "Displace",
               C::kOperator,
               {{"amplitude", ParamType::kFloat, {0.1f, 0, 0, 0}, -kMaxLength, kMaxLength,
                 "largest displacement of the surface (scene units)"},
                length_param("frequency", 2.0f, "lattice cells of the first octave per unit"),
                {"octaves", ParamType::kInt, {4, 0, 0, 0}, 1.0f, 8.0f,
                 "octaves of value noise summed (lacunarity 2, gain 1/2)"}},
               1,
               -1,
               E::kBound,
               nullptr,
               1.0f + 0.1f * fbm_gradient_bound(2.0f, 4),
               "§3.7.3 fBm displacement; Lipschitz L + |amplitude| G(frequency, octaves)",
               operation(OpCode::kDisplace, {{"amplitude", 0, 0}, {"frequency", 0, 1}, {"octaves", 0, 2}}, nullptr, LipschitzRule::kDisplace)});
  k.push_back({NodeKind::kMaterial,
               "material",
               "Material",
               C::kMaterial,
               {{"type", ParamType::kInt, {0, 0, 0, 0}, 0.0f, 4.0f,
                 "0: plain colour, 1: image texture (§5.9.2), 2: 3D checkerboard, 3: wood, "
                 "4: marble (solid textures, §4.5.2)"},
                {"color", ParamType::kColor, {0.8f, 0.8f, 0.8f, 0}, 0.0f, 1.0f,
                 "the colour; the first colour of a solid texture; multiplies an image"},
                {"color2", ParamType::kColor, {0.2f, 0.2f, 0.2f, 0}, 0.0f, 1.0f,
                 "the second colour of a solid texture (checks, rings, veins)"},
                {"image", ParamType::kInt, {0, 0, 0, 0}, 0.0f, float(kMaxAssetId),
                 "id of the image asset of type 1; 0: none. Must name an image asset"},
                {"frequency", ParamType::kFloat, {4, 0, 0, 0}, 0.01f, 1000.0f,
                 "solid textures: checks, rings or veins per unit of the object's space"},
                {"turbulence", ParamType::kFloat, {1, 0, 0, 0}, 0.0f, 16.0f,
                 "wood and marble: how strongly noise bends the rings and veins"}},
               0,
               0,
               E::kExact,
               nullptr,
               1,
               "§5.9, §4.5", Lowering{}});
  k.push_back({NodeKind::kPointLight,
               "point_light",
               "Point Light",
               C::kLight,
               {{"position", ParamType::kVec3, {4, 6, 4, 0}, -kMaxPosition, kMaxPosition,
                 "position of the light"},
                {"color", ParamType::kColor, {1, 1, 1, 0}, 0.0f, 1.0f, "colour of the light"},
                {"intensity", ParamType::kFloat, {1, 0, 0, 0}, 0.0f, 100.0f,
                 "multiplier of the colour"},
                {"shadow", ParamType::kInt, {2, 0, 0, 0}, 0.0f, 2.0f,
                 "0: no shadow, 1: hard shadow (§4.6.1), 2: soft shadow (§4.6.2)"},
                {"penumbra", ParamType::kFloat, {16, 0, 0, 0}, 1.0f, 256.0f,
                 "soft shadow sharpness k: larger is harder (§4.6.2)"}},
               0,
               0,
               E::kExact,
               nullptr,
               1,
               "§4.4.2, §4.6", Lowering{}});
  // Every primitive takes a material and a texture placement (§4.5.1, §5.9) after its own
  // parameters.
  for (KindSpec& spec : k)
    if (spec.category == C::kPrimitive)
      spec.params.insert(spec.params.end(), appearance_params().begin(), appearance_params().end());
  for (KindSpec& spec : k) spec.params = with_display_names(std::move(spec.params));
  // Resolve the packing's parameter names once (flattening packs every node on every
  // parameter edit).
  for (KindSpec& spec : k)
    for (PackField& f : spec.lowering.fields) {
      const int i = find_param(spec, f.param);
      DFM_CHECK(i >= 0, "a packed parameter the kind does not have");
      f.offset = uint16_t(value_offset(spec, i));
      f.count = uint8_t(component_count(spec.params[size_t(i)].type));
      DFM_CHECK(f.slot < spec.lowering.slots && f.at + f.count <= 4, "a packed parameter outside the kind's slots");
    }
  return k;
}

}  // namespace

const std::vector<ParamSpec>& appearance_params() {
  static const std::vector<ParamSpec> kParams = with_display_names({
      {"material", ParamType::kInt, {0, 0, 0, 0}, 0.0f, float(kMaxAssetId),
       "id of the material node that colours the object; 0: its own `color`"},
      {"mapping", ParamType::kInt, {0, 0, 0, 0}, 0.0f, 6.0f,
       "texture parameterization (§4.5.1): 0 the kind's own, 1 sphere (longitude, "
       "latitude; two-part through a bounding sphere on other kinds), 2 box (planar by "
       "dominant axis), 3 cylinder, 4 torus, 5 two-part through the bounding box, 6 planar "
       "along the dominant axis of a plane's normal"},
      {"texture_offset", ParamType::kVec3, {0, 0, 0, 0}, -1.0e4f, 1.0e4f,
       "added to the texture coordinates (s, t; r for solid textures) after scaling"},
      {"texture_scale", ParamType::kVec3, {1, 1, 1, 0}, -1.0e4f, 1.0e4f,
       "multiplies the texture coordinates (s, t; r for solid textures)"},
      {"displacement", ParamType::kInt, {0, 0, 0, 0}, 0.0f, float(kMaxAssetId),
       "id of an image material used as a displacement map (§5.9.3); 0: none"},
      {"displacement_amount", ParamType::kFloat, {0.05f, 0, 0, 0}, -10.0f, 10.0f,
       "how far the map's brightest texels raise the surface (negative: engrave)"},
  });
  return kParams;
}

int component_count(ParamType type) {
  switch (type) {
    case ParamType::kFloat: case ParamType::kInt: case ParamType::kBool: return 1;
    case ParamType::kVec3: case ParamType::kColor: return 3;
    case ParamType::kQuat: return 4;
  }
  return 1;
}

const char* param_type_name(ParamType type) {
  switch (type) {
    case ParamType::kFloat: return "float";
    case ParamType::kInt: return "int";
    case ParamType::kBool: return "bool";
    case ParamType::kVec3: return "vec3";
    case ParamType::kColor: return "color";
    case ParamType::kQuat: return "quat";
  }
  return "?";
}

const std::vector<KindSpec>& catalogue() {
  static const std::vector<KindSpec> kCatalogue = build_catalogue();  // immutable after init
  return kCatalogue;
}

const KindSpec* find_kind(NodeKind kind) {
  for (const KindSpec& s : catalogue())
    if (s.kind == kind) return &s;
  return nullptr;
}

const KindSpec* find_kind(std::string_view name) {
  for (const KindSpec& s : catalogue())
    if (name == s.name) return &s;
  return nullptr;
}

const KindSpec& kind_spec(NodeKind kind) {
  const KindSpec* s = find_kind(kind);
  if (!s) {
    std::fprintf(stderr, "dfm::scene::kind_spec(): unknown node kind %u\n", unsigned(kind));
    std::abort();
  }
  return *s;
}

size_t ParamValues::offset(std::string_view name) const {
  const int i = find_param(spec_, name);
  DFM_CHECK(i >= 0, "no parameter of that name");
  return value_offset(spec_, i);
}

glm::vec3 ParamValues::v3(std::string_view name) const {
  const float* v = values_ + offset(name);
  return glm::vec3(v[0], v[1], v[2]);
}

glm::vec4 ParamValues::v4(std::string_view name) const {
  const float* v = values_ + offset(name);
  return glm::vec4(v[0], v[1], v[2], v[3]);
}

int find_param(const KindSpec& spec, std::string_view name) {
  for (size_t i = 0; i < spec.params.size(); ++i)
    if (name == spec.params[i].name) return int(i);
  return -1;
}

size_t value_offset(const KindSpec& spec, int index) {
  size_t off = 0;
  for (int i = 0; i < index; ++i) off += size_t(component_count(spec.params[size_t(i)].type));
  return off;
}

std::vector<float> default_values(const KindSpec& spec) {
  std::vector<float> v;
  for (const ParamSpec& p : spec.params)
    for (int c = 0; c < component_count(p.type); ++c) v.push_back(p.value[size_t(c)]);
  return v;
}

}  // namespace dfm::scene

namespace dfm::scene {

const std::vector<ParamSpec>& render_setting_specs() {
  static const std::vector<ParamSpec> kSpecs = with_display_names({
      {"max_steps", ParamType::kInt, {256, 0, 0, 0}, 1, 4096, "sphere-tracing steps per ray"},
      {"epsilon", ParamType::kFloat, {1e-3f, 0, 0, 0}, 1e-6f, 1.0f, "hit threshold"},
      {"max_distance", ParamType::kFloat, {100, 0, 0, 0}, 0.1f, 1e5f, "longest ray"},
      {"step_factor", ParamType::kFloat, {1, 0, 0, 0}, 0.05f, 1.0f,
       "fraction of the distance stepped (§4.2.2)"},
      {"normal_h", ParamType::kFloat, {1e-3f, 0, 0, 0}, 1e-6f, 1.0f,
       "central-difference spacing h (eq. 4.2)"},
      {"shadow_steps", ParamType::kInt, {96, 0, 0, 0}, 1, 4096, "steps per shadow ray"},
      {"ao_samples", ParamType::kInt, {5, 0, 0, 0}, 0, 32, "n in eq. 4.3; 0 disables AO"},
      {"ao_step", ParamType::kFloat, {0.1f, 0, 0, 0}, 1e-4f, 10.0f, "delta in eq. 4.3"},
      {"ao_k1", ParamType::kFloat, {3.0f, 0, 0, 0}, 0.0f, 100.0f, "k1 in eq. 4.3"},
      {"ao_k2", ParamType::kFloat, {1.0f, 0, 0, 0}, 0.0f, 10.0f, "k2 in eq. 4.3"},
      {"deceleration", ParamType::kFloat, {0.0f, 0, 0, 0}, 0.0f, 1e8f,
       "t of Fig. 4.4: steps are multiplied by 1 - exp(-t d^2), slowing down near "
       "surfaces (d in scene units; t near 1 / epsilon^2 slows within a few epsilon); "
       "0 disables"},
  });
  return kSpecs;
}

RenderSettings unpack_render_settings(const std::vector<float>& v) {
  // Order of render_setting_specs(); every setting has one component.
  return RenderSettings{int(v.at(0)), v.at(1), v.at(2), v.at(3), v.at(4),
                        int(v.at(5)), int(v.at(6)), v.at(7), v.at(8), v.at(9), v.at(10)};
}

}  // namespace dfm::scene
