// Step-size safety (§4.2.2): below every bound node the shader's sphere tracing, which
// divides steps by the field's Lipschitz factor (scene/flatten.h), finds the first
// surface along each ray and never steps through it. For each bound node, 10,000 rays
// (four random cameras, 50 x 50 pixels each) are traced by the shader; the hit distance
// comes back through the depth target (eq. 5.1, scene::depth_from_window) and is held
// against the first sign change of the field found by fine stepping on the CPU
// (sdf::evaluate_distances in one batch per camera, then bisection).
#include <algorithm>
#include <cmath>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "codegen/shader_generator.h"
#include "render/status_test_util.h"
#include "render/test_scenes.h"
#include "scene/camera.h"
#include "scene/flatten.h"
#include "sdf/evaluator.h"

namespace dfm::render {
namespace {

using glm::vec3;
using scene::NodeKind;
using scene::SceneGraph;

constexpr int kSide = 50;           // pixels per camera side
constexpr int kCameras = 4;         // 4 x 50 x 50 = 10,000 rays per node
constexpr float kEpsilon = 1e-3f;   // the hit threshold (render setting epsilon)
constexpr float kFineStep = 4e-3f;  // CPU stepping; thinner than every feature below
// A GPU hit may lie at most this far (along the ray) beyond the first crossing: float
// rounding of the hit point, the depth target and its inversion, a few 1e-5 here.
constexpr float kBeyond = 1e-3f;
// "Within epsilon": the hit test of §4.2 stops where the field drops below epsilon, so
// the hit lies short of the crossing by up to epsilon / s, s the field's slope along the
// ray there (1 / cos of the incidence for an exact field, less below a bound). A hit
// counts as at the crossing if it is within 1.5 epsilon / s (and never closer than
// 2 epsilon is asked for); the others must graze a surface: the field below 2 epsilon.
constexpr float kAgree = 2.0f * kEpsilon;

struct BoundCase {
  std::string name;
  SceneGraph graph;
  vec3 center;   // a sphere holding the whole object, or all but `unbounded`
  float radius;
  // The first crossing along a ray of the scene's parts outside the sphere, computed
  // exactly (planes, balls), or a negative value; none for most cases.
  std::function<float(const scene::Ray&)> unbounded;
  // Spheres holding the bounded parts outside the sphere (Outcome::unbounded_clear).
  std::vector<std::pair<vec3, float>> others;
};

struct Outcome {
  int rays = 0;
  int cpu_hits = 0;
  int agree = 0;      // GPU hit within kAgree of the CPU's first crossing
  int grazing = 0;    // GPU hit short of the crossing where the field is below 2 epsilon
  int tunnelled = 0;  // GPU hit beyond the first crossing: stepped through a surface
  int missed = 0;     // the CPU finds a surface the GPU missed
  int false_hits = 0; // GPU hit where the field is not near zero
  int unbounded_hits = 0;    // CPU crossings on BoundCase::unbounded, before the sphere's
  int unbounded_clear = 0;   // of those, the rays that pass nowhere near a bounded part first
  int unbounded_missed = 0;  // of those, the ones the GPU missed
  float worst_beyond = 0;
};

// The entry and exit of a ray through the bounding sphere; false if it misses.
bool sphere_span(vec3 o, vec3 d, vec3 c, float r, float* t0, float* t1) {
  const vec3 oc = o - c;
  const float b = glm::dot(oc, d), disc = b * b - (glm::dot(oc, oc) - r * r);
  if (disc <= 0) return false;
  *t0 = -b - std::sqrt(disc);
  *t1 = -b + std::sqrt(disc);
  return *t1 > 0;
}

// Renders `g` from `cameras` and compares every pixel with the CPU. With `honest` false
// the Lipschitz slot is overwritten with 1, as a renderer without §4.2.2 would march.
// `evaluation` picks the program; `max_steps` the march's budget.
Outcome trace_and_compare(Renderer& r, const BoundCase& c, const std::vector<scene::Camera>& cameras,
                          bool honest = true, float deceleration = 0.0f,
                          codegen::SceneEvaluation evaluation = codegen::SceneEvaluation::kAuto,
                          int max_steps = 3000) {
  Outcome out;
  scene::FlatScene flat = scene::flatten_scene(c.graph);
  codegen::GeneratorOptions options = r.generator_options();
  options.evaluation = evaluation;
  EXPECT_TRUE(testing::succeeded(r.set_scene(flat, options)));
  if (evaluation != codegen::SceneEvaluation::kAuto) EXPECT_EQ(r.evaluation(), evaluation);
  if (!honest) {
    flat.program.params[scene::kMarchSlot] = glm::vec4(1, 1, 0, 0);
    EXPECT_TRUE(testing::succeeded(r.upload_parameters(flat)));
  }
  scene::RenderSettings settings = c.graph.render_settings();
  settings.epsilon = kEpsilon;
  settings.max_steps = max_steps;  // 3000: enough for L up to ~6 at grazing angles
  settings.max_distance = 40.0f;
  settings.ao_samples = 0;
  settings.deceleration = deceleration;
  for (const scene::Camera& cam : cameras) {
    Frame frame;
    EXPECT_TRUE(testing::succeeded(r.render(cam, settings, kSide, kSide, &frame)));
    if (frame.depth.size() != size_t(kSide * kSide)) return out;
    const vec3 forward = scene::camera_basis(cam).forward;
    // Fine stepping through the bounding sphere for every ray, in one batch.
    struct RaySpan {
      scene::Ray ray;
      float t0 = 0, t1 = 0;
      size_t first = 0, count = 0;
      float exact = -1;  // the crossing of the unbounded parts, or -1
    };
    std::vector<RaySpan> spans(size_t(kSide * kSide));
    std::vector<vec3> points;
    for (int y = 0; y < kSide; ++y)
      for (int x = 0; x < kSide; ++x) {
        RaySpan& s = spans[size_t(y * kSide + x)];
        s.ray = scene::pixel_ray(cam, float(x), float(y), kSide, kSide);
        const float t_near = cam.near_plane / glm::dot(s.ray.direction, forward);  // as the shader
        if (c.unbounded) {
          const float e = c.unbounded(s.ray);
          if (e >= t_near && e <= settings.max_distance) s.exact = e;
        }
        if (!sphere_span(s.ray.origin, s.ray.direction, c.center, c.radius, &s.t0, &s.t1)) continue;
        s.t0 = std::max(s.t0, t_near);
        if (s.exact >= 0) s.t1 = std::min(s.t1, s.exact);  // nothing is stepped inside a plane's solid
        s.first = points.size();
        for (float t = s.t0; t <= s.t1; t += kFineStep) points.push_back(s.ray.origin + s.ray.direction * t);
        s.count = points.size() - s.first;
      }
    std::vector<float> d(points.size());
    sdf::evaluate_distances(flat.program, points.data(), points.size(), d.data(), nullptr);
    auto field = [&](vec3 p) { return sdf::evaluate_distance(flat.program, p).distance; };
    // How fast the field falls along the ray just before the crossing at t.
    auto slope = [&](float t, const scene::Ray& ray) {
      const float h = 0.5f * kEpsilon;
      return std::max(1e-6f, field(ray.origin + ray.direction * (t - h)) / h);
    };
    for (int y = 0; y < kSide; ++y)
      for (int x = 0; x < kSide; ++x) {
        const RaySpan& s = spans[size_t(y * kSide + x)];
        ++out.rays;
        // The CPU's first sign change, refined by bisection.
        float t_cpu = -1;
        for (size_t i = 0; i < s.count; ++i) {
          if (d[s.first + i] >= 0) continue;
          EXPECT_GT(i, 0u) << c.name << ": a ray starts inside the object";
          float lo = s.t0 + kFineStep * float(i == 0 ? 0 : i - 1), hi = s.t0 + kFineStep * float(i);
          for (int k = 0; k < 30; ++k) {
            const float mid = 0.5f * (lo + hi);
            (field(s.ray.origin + s.ray.direction * mid) < 0 ? hi : lo) = mid;
          }
          t_cpu = hi;
          break;
        }
        const bool on_unbounded = s.exact >= 0 && t_cpu < 0;
        // Clear: at least half a unit from the sphere until the crossing (sphere tracing
        // slows near any surface, and the slab fills its sphere).
        bool clear = on_unbounded;
        std::vector<std::pair<vec3, float>> parts = c.others;
        parts.push_back({c.center, c.radius});
        for (const auto& [centre, radius] : parts) {
          float c0 = 0, c1 = 0;
          if (sphere_span(s.ray.origin, s.ray.direction, centre, radius + 0.5f, &c0, &c1) && c0 < s.exact)
            clear = false;
        }
        if (on_unbounded) {
          t_cpu = s.exact;
          ++out.unbounded_hits;
          if (clear) ++out.unbounded_clear;
        }
        if (t_cpu >= 0) ++out.cpu_hits;
        const float depth = frame.depth_at(x, y);
        if (depth >= 1.0f) {  // the GPU saw nothing
          if (t_cpu >= 0) ++out.missed;
          if (clear) ++out.unbounded_missed;
          continue;
        }
        const float t_gpu = scene::depth_from_window(cam, depth) / glm::dot(s.ray.direction, forward);
        const float f_gpu = field(s.ray.origin + s.ray.direction * t_gpu);
        if (t_cpu >= 0 && t_gpu > t_cpu + kBeyond) {
          ++out.tunnelled;
          out.worst_beyond = std::max(out.worst_beyond, t_gpu - t_cpu);
        } else if (t_cpu >= 0 && t_cpu - t_gpu <= std::max(kAgree, 1.5f * kEpsilon / slope(t_cpu, s.ray))) {
          ++out.agree;
        } else if (f_gpu < 2.0f * kEpsilon) {
          ++out.grazing;  // short of the crossing (or none), at the surface all the same
        } else {
          ++out.false_hits;
        }
      }
  }
  return out;
}

// Four cameras on a sphere of radius `distance` about the object, in random directions
// (above the equator more often than not), framing its bounding sphere.
std::vector<scene::Camera> random_cameras(const BoundCase& c, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1, 1);
  std::vector<scene::Camera> cams;
  for (int i = 0; i < kCameras; ++i) {
    vec3 dir;
    do dir = vec3(u(rng), u(rng) * 0.8f + 0.2f, u(rng));
    while (glm::length(dir) < 0.3f || glm::length(dir) > 1.0f);
    scene::Camera cam;
    const float distance = 4.0f * c.radius;
    cam.eye = c.center + glm::normalize(dir) * distance;
    cam.target = c.center + 0.15f * c.radius * vec3(u(rng), u(rng), u(rng));
    cam.fov_y_degrees = 2.0f * glm::degrees(std::asin(c.radius / distance)) * 0.9f;
    cam.near_plane = 0.5f;  // depth precision where the object is
    cam.far_plane = 50.0f;
    cams.push_back(cam);
  }
  return cams;
}

// One scene per bound node, each made hard to trace: strong deformations of thin parts.
std::vector<BoundCase> bound_cases() {
  using testing::add;
  std::vector<BoundCase> cases;
  {
    // A thin slab twisted three times faster than a radian per unit: L = 1 + 3 * 0.85.
    SceneGraph g;
    const auto slab = add(g, NodeKind::kBox, {{"size", {1.6f, 2.6f, 0.2f}}});
    add(g, NodeKind::kTwist, {{"rate", {3.0f}}, {"radius", {0.85f}}}, {slab});
    cases.push_back({"twist", std::move(g), vec3(0), 1.6f});
  }
  {
    // A thin bar along x bent hard: L = 1 + 1.2 * 1.3.
    SceneGraph g;
    const auto bar = add(g, NodeKind::kBox, {{"size", {2.5f, 0.15f, 0.8f}}});
    add(g, NodeKind::kBend, {{"rate", {1.2f}}, {"radius", {1.3f}}}, {bar});
    cases.push_back({"bend", std::move(g), vec3(0), 1.5f});
  }
  {
    // A torus hyperized into a rounded diamond (n = 1.2, near the steepest end).
    SceneGraph g;
    const auto ring = add(g, NodeKind::kTorus, {{"outer_radius", {1.0f}}, {"inner_radius", {0.15f}}});
    add(g, NodeKind::kHyperize, {{"exponent", {1.2f}}}, {ring});
    cases.push_back({"hyperize", std::move(g), vec3(0), 1.3f});
  }
  {
    // A sphere displaced by three octaves of fBm, amplitude 0.15: L about 5.
    SceneGraph g;
    const auto ball = add(g, NodeKind::kSphere, {{"radius", {1.0f}}});
    add(g, NodeKind::kDisplace, {{"amplitude", {0.15f}}, {"frequency", {3.0f}}, {"octaves", {3}}}, {ball});
    cases.push_back({"displace", std::move(g), vec3(0), 1.3f});
  }
  {
    // eq. 3.19 with a small threshold: a thin plate shows near the centre, a ball away
    // from it; the blend is steep where the two differ most.
    SceneGraph g;
    const auto ball = add(g, NodeKind::kSphere, {{"radius", {0.9f}}});
    const auto plate = add(g, NodeKind::kBox, {{"size", {2.2f, 0.1f, 2.2f}}});
    add(g, NodeKind::kBlend, {{"center", {0.6f, 0, 0}}, {"radius", {0.7f}}}, {ball, plate});
    cases.push_back({"blend", std::move(g), vec3(0), 1.8f});
  }
  {
    // eq. 3.18 between a hollow thin shell and a box: a bound with factor 1.
    SceneGraph g;
    const auto ball = add(g, NodeKind::kSphere, {{"radius", {1.0f}}});
    const auto skin = add(g, NodeKind::kShell, {{"thickness", {0.08f}}}, {ball});
    const auto box = add(g, NodeKind::kBox, {{"size", {1.4f, 1.4f, 1.4f}}});
    add(g, NodeKind::kMorph, {{"weights", {0.7f, 0.3f, 0}}}, {skin, box});
    cases.push_back({"morph", std::move(g), vec3(0), 1.4f});
  }
  {
    // Shear (eq. 3.14) and non-uniform scale (eq. 3.13): bounds by their own correction.
    SceneGraph g;
    const auto plate = add(g, NodeKind::kBox, {{"size", {0.8f, 1.2f, 0.12f}}});
    add(g, NodeKind::kShear, {{"factor", {2.5f}}, {"axis", {2}}, {"by", {1}}}, {plate});
    cases.push_back({"shear", std::move(g), vec3(0), 1.8f});
  }
  {
    SceneGraph g;
    const auto ball = add(g, NodeKind::kSphere, {{"radius", {1.0f}}});
    add(g, NodeKind::kScale, {{"factors", {1.5f, 0.08f, 1.0f}}}, {ball});
    cases.push_back({"scale", std::move(g), vec3(0), 1.6f});
  }
  {
    // A sampled thin plate (§3.9), tilted: outside its grid's box the field is the box
    // distance plus the boundary value, up to sqrt(2) too large where rays graze a face
    // of the box (catalogue.cpp), and L = sqrt(2) must keep them from tunnelling.
    SceneGraph analytic;
    add(analytic, NodeKind::kBox, {{"size", {1.6f, 0.12f, 1.2f}}});
    SceneGraph g;
    const auto asset = scene::test_util::must_add_grid(
        g, scene::test_util::sample_scene(analytic, vec3(-1.0f, -0.26f, -0.8f), 0.04f, glm::ivec3(51, 14, 41)));
    const auto plate = add(g, NodeKind::kDistanceGrid, {{"grid", {float(asset)}}});
    testing::rigid(g, vec3(0), {0.3f, 0.1f, 0.2f, 0.9f}, plate);
    cases.push_back({"grid", std::move(g), vec3(0), 1.2f});
  }
  return cases;
}

class StepSafety : public ::testing::Test {
 protected:
  void SetUp() override {
    // One backend: the shader is the same on every one (the agreement tests run all).
    renderer_ = testing::make_renderer(testing::kBackends[0]);
    ASSERT_TRUE(renderer_);
  }
  std::unique_ptr<Renderer> renderer_;
};

TEST_F(StepSafety, EveryBoundNodeHitsTheFirstSurfaceAndNeverTunnels) {
  uint32_t seed = 100;
  for (const BoundCase& c : bound_cases()) {
    SCOPED_TRACE(c.name);
    const Outcome o = trace_and_compare(*renderer_, c, random_cameras(c, seed++));
    EXPECT_EQ(o.rays, kCameras * kSide * kSide);
    EXPECT_GT(o.cpu_hits, o.rays / 10) << "the object is out of view";
    EXPECT_EQ(o.tunnelled, 0) << "worst overshoot " << o.worst_beyond;
    EXPECT_EQ(o.missed, 0);
    EXPECT_EQ(o.false_hits, 0);
    // Nearly every hit is at the crossing itself; the rest graze the surface.
    EXPECT_GE(o.agree, int(0.98 * o.cpu_hits)) << o.grazing << " grazing of " << o.cpu_hits;
    std::printf("[ %-8s ] L = %.3f: %d rays, %d hit, %d agree, %d grazing\n", c.name.c_str(),
                scene::scene_lipschitz(scene::flatten_scene(c.graph)), o.rays, o.cpu_hits, o.agree,
                o.grazing);
  }
}

TEST_F(StepSafety, WithoutTheLipschitzFactorTheSameRaysTunnel) {
  // The check above can fail: marching the twist and the displacement with L = 1 (the
  // slot overwritten) overshoots surfaces and skips thin parts.
  const std::vector<BoundCase> cases = bound_cases();
  for (const char* name : {"twist", "displace"}) {
    SCOPED_TRACE(name);
    const BoundCase& c = *std::find_if(cases.begin(), cases.end(), [&](const BoundCase& b) { return b.name == name; });
    const Outcome o = trace_and_compare(*renderer_, c, random_cameras(c, 7), /*honest=*/false);
    EXPECT_GT(o.tunnelled + o.missed, 20) << o.agree << " agree of " << o.cpu_hits;
    std::printf("[ %-8s ] with L = 1: %d tunnelled, %d missed of %d hits\n", name, o.tunnelled, o.missed,
                o.cpu_hits);
  }
}

TEST_F(StepSafety, DecelerationOfFigure44OnlyEverShortensSteps) {
  // 1 - exp(-t d^2) multiplies every step: it never makes a safe march unsafe, it slows
  // the approach (at t = 1000 most rays run out of steps before the hit threshold, the
  // trade-off §4.2.2 warns of), and without the Lipschitz factor it avoids part of the
  // tunnelling, at the price of misses.
  const std::vector<BoundCase> cases = bound_cases();
  const BoundCase& c = *std::find_if(cases.begin(), cases.end(), [](const BoundCase& b) { return b.name == "displace"; });
  const std::vector<scene::Camera> cams = random_cameras(c, 7);
  const Outcome safe = trace_and_compare(*renderer_, c, cams, true, 1e4f);
  EXPECT_EQ(safe.tunnelled, 0);
  EXPECT_EQ(safe.false_hits, 0);
  EXPECT_GE(safe.agree, int(0.98 * safe.cpu_hits));
  const Outcome slow = trace_and_compare(*renderer_, c, cams, true, 1e3f);
  EXPECT_EQ(slow.tunnelled, 0);
  EXPECT_GT(slow.missed, slow.cpu_hits / 2);  // the steps really shrank: the uniform is read
  const Outcome plain = trace_and_compare(*renderer_, c, cams, false, 0.0f);
  const Outcome decelerated = trace_and_compare(*renderer_, c, cams, false, 1e3f);
  EXPECT_LT(decelerated.tunnelled, plain.tunnelled * 3 / 4);
}

// Planes along the ray (shaders/raymarch.frag): a ray steps by the smaller of the rest's
// bound and its distance along the ray to the scene's planes. The twisted slab of the
// first case (L = 3.55), and the same slab straight, stand just above a ground plane, with
// a half-space wall beyond it; low cameras see the ground to the far distance at grazing angles and the slab
// against it. No ray passes through the slab or the wall or stops short of the ground,
// in either program (the templates hold the two planes in registers), and with a budget
// of 48 steps every ray that meets the ground or the wall without passing near the slab
// still reaches it: sphere tracing alone needs hundreds of steps at
// these angles (with plain steps all of them miss).
// `twisted` false: the slab stands straight, so L = 1 and the grid's cells list only what
// is near (a twist makes every cell's reach 3.55 times as long).
BoundCase planes_case(bool twisted) {
  using testing::add;
  SceneGraph g;
  add(g, NodeKind::kPlane, {{"normal", {0, 1, 0}}, {"offset", {0}}});
  add(g, NodeKind::kHalfSpace, {{"axis", {0}}, {"offset", {9}}, {"flip", {1}}});  // x >= 9
  scene::NodeId slab = add(g, NodeKind::kBox, {{"size", {1.6f, 2.6f, 0.2f}}});
  if (twisted) slab = add(g, NodeKind::kTwist, {{"rate", {3.0f}}, {"radius", {0.85f}}}, {slab});
  testing::rigid(g, vec3(0, 1.35f, 0), {0, 0, 0, 1}, slab);
  // Four small balls far out on the ground stretch the templates' grid over the cameras,
  // whose rays then start in cells where the ground is nearer than any object (a cell's
  // bound must then still bound the rest: codegen/scene_tables.h).
  const vec3 balls[] = {{-7.5f, 0.25f, -7.5f}, {7.5f, 0.25f, -7.5f}, {-7.5f, 0.25f, 7.5f}, {7.5f, 0.25f, 7.5f}};
  for (vec3 b : balls) testing::rigid(g, b, {0, 0, 0, 1}, add(g, NodeKind::kSphere, {{"radius", {0.25f}}}));
  BoundCase c{"planes", std::move(g), vec3(0, 1.35f, 0), 1.6f, nullptr, {}};
  for (vec3 b : balls) c.others.push_back({b, 0.25f});
  c.unbounded = [balls](const scene::Ray& ray) {
    float t = -1;
    auto nearer = [&](float e) { t = (e > 0 && (t < 0 || e < t)) ? e : t; };
    if (ray.direction.y < 0) nearer(-ray.origin.y / ray.direction.y);
    if (ray.direction.x > 0) nearer((9.0f - ray.origin.x) / ray.direction.x);
    for (vec3 b : balls) {
      float t0 = 0, t1 = 0;
      if (sphere_span(ray.origin, ray.direction, b, 0.25f, &t0, &t1)) nearer(t0);
    }
    return t;
  };
  return c;
}

std::vector<scene::Camera> low_cameras() {
  std::vector<scene::Camera> cams;
  const float angles[kCameras] = {0.3f, 1.4f, 2.9f, 4.4f};
  for (float a : angles) {
    scene::Camera cam;
    cam.eye = vec3(6.0f * std::cos(a), 0.7f, 6.0f * std::sin(a));
    cam.target = vec3(0, 0.9f, 0);
    cam.fov_y_degrees = 50.0f;
    cam.near_plane = 0.5f;
    cam.far_plane = 50.0f;
    cams.push_back(cam);
  }
  return cams;
}

TEST_F(StepSafety, PlanesAlongTheRayAreReachedAndHideNothing) {
  for (bool twisted : {true, false})
  for (codegen::SceneEvaluation e : {codegen::SceneEvaluation::kStraightLine, codegen::SceneEvaluation::kTemplates}) {
    SCOPED_TRACE(e == codegen::SceneEvaluation::kTemplates ? "templates" : "straight-line");
    SCOPED_TRACE(twisted ? "twisted slab" : "straight slab");
    const BoundCase c = planes_case(twisted);
    const Outcome o = trace_and_compare(*renderer_, c, low_cameras(), true, 0.0f, e);
    EXPECT_GT(o.cpu_hits - o.unbounded_hits, o.rays / 20) << "the slab is out of view";
    EXPECT_GT(o.unbounded_hits, o.rays / 3) << "the ground is out of view";
    EXPECT_EQ(o.tunnelled, 0) << "worst overshoot " << o.worst_beyond;
    EXPECT_EQ(o.missed, 0);
    EXPECT_EQ(o.false_hits, 0);
    EXPECT_GE(o.agree, int(0.98 * o.cpu_hits)) << o.grazing << " grazing of " << o.cpu_hits;
    const Outcome budget = trace_and_compare(*renderer_, c, low_cameras(), true, 0.0f, e, 48);
    EXPECT_GT(budget.unbounded_clear, o.rays / 3);
    EXPECT_EQ(budget.unbounded_missed, 0) << "of " << budget.unbounded_clear << " rays to the planes";
    EXPECT_EQ(budget.tunnelled, 0);
    EXPECT_EQ(budget.false_hits, 0);
    std::printf("[ planes   ] %d rays, %d hit (%d on the planes), %d agree, %d grazing; 48 steps: %d of %d missed,"
                " %d of them past the slab\n",
                o.rays, o.cpu_hits, o.unbounded_hits, o.agree, o.grazing, budget.missed, budget.cpu_hits,
                budget.missed - budget.unbounded_missed);
  }
}

}  // namespace
}  // namespace dfm::render
