// The candidate grid as the shader walks it (codegen/scene_tables.h, shaders/sdf/scene_grid.glsl
// and the generated dfm_scene): the near part of the point's cell, then, only where the
// field so far is at or above the far bound, the far part. Walked here on the CPU entry by
// entry from the packed buffers, the result must equal the full field wherever the full
// field is below the cell's bound, and never exceed it anywhere. With a hoisting plan the
// hoisted unbounded objects come first (from their slots, not from any list).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include <glm/glm.hpp>

#include "codegen/scene_tables.h"
#include "scene/flatten.h"
#include "scene/graph.h"
#include "sdf/evaluator.h"

namespace dfm::codegen {
namespace {

using glm::vec3;
using scene::NodeKind;

// N objects under rigid transforms: turned spheres, boxes, smooth unions of two spheres
// whose blend crosses their boxes, and a ground plane (unbounded).
scene::SceneGraph random_scene(int n, uint32_t seed, int planes = 1) {
  scene::SceneGraph g;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> pos(-6.0f, 6.0f), size(0.1f, 0.6f), unit(-1.0f, 1.0f);
  auto add = [&g](NodeKind kind, scene::ParamList params, std::vector<scene::NodeId> children) {
    auto r = g.add_node({kind, scene::kNoNode, -1, "", std::move(params), std::move(children)});
    EXPECT_TRUE(r.ok()) << (r.ok() ? "" : r.status().message());
    return r.ok() ? r.value() : scene::kNoNode;
  };
  for (int i = 0; i < planes; ++i) add(NodeKind::kPlane, {{"offset", {-1.0f - 0.5f * float(i)}}}, {});
  for (int i = 0; i < n; ++i) {
    scene::NodeId child;
    if (i % 3 == 0) {
      child = add(NodeKind::kSphere, {{"radius", {size(rng)}}}, {});
    } else if (i % 3 == 1) {
      child = add(NodeKind::kBox, {{"size", {2 * size(rng), 2 * size(rng), 2 * size(rng)}}}, {});
    } else {
      const scene::NodeId a = add(NodeKind::kSphere, {{"radius", {size(rng)}}}, {});
      const scene::NodeId b = add(NodeKind::kSphere, {{"radius", {size(rng)}}}, {});
      const scene::NodeId moved = add(NodeKind::kRigidTransform, {{"translation", {0.5f, 0.0f, 0.0f}}}, {b});
      child = add(NodeKind::kSmoothUnion, {{"radius", {0.3f}}}, {a, moved});
    }
    // Boxes unturned, so their bounds are tight and a far part can hold the nearest.
    glm::vec4 q = i % 3 == 1 ? glm::vec4(0, 0, 0, 1) : glm::vec4(unit(rng), unit(rng), unit(rng), unit(rng));
    if (glm::length(q) < 1e-3f) q = glm::vec4(0, 0, 0, 1);
    q = glm::normalize(q);
    add(NodeKind::kRigidTransform,
        {{"translation", {pos(rng), 0.5f * pos(rng), pos(rng)}}, {"rotation", {q.x, q.y, q.z, q.w}}}, {child});
  }
  return g;
}

// One object's field: its own code on the scene's parameters.
struct ObjectFields {
  std::vector<sdf::Program> programs;
  explicit ObjectFields(const sdf::Program& p) {
    for (const sdf::SceneObject& o : p.objects) {
      sdf::Program one;
      one.params = p.params;
      one.grids = p.grids;
      one.code.assign(p.object_code.begin() + o.begin, p.object_code.begin() + o.end);
      EXPECT_TRUE(sdf::compute_stack_depths(one));
      programs.push_back(std::move(one));
    }
  }
  float at(uint32_t object, vec3 p) const {
    return sdf::evaluate_distance(programs[object], p, sdf::EvalPath::kWhole).distance;
  }
};

struct Walk {
  float distance = 0;
  bool far_part = false;  // the far part ran
  float far_least = std::numeric_limits<float>::infinity();  // its least field at the point
  float far_bound = 0;    // the separator's
  size_t evaluated = 0;   // candidates evaluated
};

// The shader's walk: dfm_cell, the near part's loops, the separator, the far part.
Walk walk(const CandidateGrid& g, const GpuGrid& packed, size_t slots, const ObjectFields& fields, vec3 p) {
  uint32_t first = uint32_t(slots), count = packed.outside;
  float bound = 1.0e20f;
  if (g.dims.x > 0) {
    const glm::ivec3 c = glm::ivec3(glm::floor((p - g.lo) / g.cell));
    if (glm::all(glm::greaterThanEqual(c, glm::ivec3(0))) && glm::all(glm::lessThan(c, g.dims))) {
      const glm::uvec4 cell = packed.cells.at(size_t(c.x) + size_t(g.dims.x) * (size_t(c.y) + size_t(g.dims.y) * size_t(c.z)));
      first = cell.x;
      count = cell.y;
      bound = glm::uintBitsToFloat(cell.z);
    } else {
      bound = grid_bound_at(g, p);
    }
  }
  Walk w;
  float best = bound;
  for (size_t j = 0; j < slots; ++j)
    if (packed.hoisted & (1u << j)) best = std::min(best, fields.at(packed.entries.at(j).x & ((1u << kTemplateShift) - 1), p));
  auto run = [&](uint32_t from, uint32_t n) {
    for (uint32_t i = from; i < from + n; ++i) {
      const glm::uvec4 e = packed.entries.at(i);
      EXPECT_NE(e.x >> kTemplateShift, kSeparator >> kTemplateShift) << "a separator inside a list";
      best = std::min(best, fields.at(e.x & ((1u << kTemplateShift) - 1), p));
      ++w.evaluated;
    }
  };
  run(first, count);
  const glm::uvec4 separator = packed.entries.at(first + count);
  EXPECT_EQ(separator.x, kSeparator);
  if (!(best < glm::uintBitsToFloat(separator.y))) {
    w.far_part = true;
    run(first + count + 1, separator.z);
  }
  // The far bound holds at this point, whether the far part ran or not: skipping it where
  // the near part is already below that bound changes nothing.
  for (uint32_t i = first + count + 1; i < first + count + 1 + separator.z; ++i) {
    const uint32_t o = packed.entries.at(i).x & ((1u << kTemplateShift) - 1);
    w.far_least = std::min(w.far_least, fields.at(o, p));
  }
  w.far_bound = glm::uintBitsToFloat(separator.y);
  w.distance = best;
  return w;
}

// The walk of `packed` (with `slots` plan slots) at points all over the grid, near
// surfaces and in cells with a far part, against the full field.
void expect_walk_is_the_field(const scene::FlatScene& flat, const CandidateGrid& grid, const GpuGrid& packed,
                              size_t slots) {
  const sdf::Program& program = flat.program;

  const ObjectFields fields(program);
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> x(grid.lo.x - 1.0f, grid.hi.x + 1.0f), y(grid.lo.y - 1.0f, grid.hi.y + 1.0f),
      z(grid.lo.z - 1.0f, grid.hi.z + 1.0f);
  std::vector<vec3> points;
  for (int i = 0; i < 6000; ++i) points.push_back(vec3(x(rng), y(rng), z(rng)));
  // Points near surfaces too: nudged off random objects' centres toward their surfaces.
  std::uniform_int_distribution<uint32_t> object(1, uint32_t(program.objects.size()) - 1);
  std::uniform_real_distribution<float> nudge(-0.7f, 0.7f);
  for (int i = 0; i < 4000; ++i) {
    const sdf::ObjectBounds& b = program.object_bounds.at(object(rng));
    points.push_back(0.5f * (b.lo + b.hi) + vec3(nudge(rng), nudge(rng), nudge(rng)) * (b.hi - b.lo));
  }
  // And points in cells with a far part, where skipping it is a decision.
  std::vector<size_t> split;
  for (size_t c = 0; c < grid.cells.size(); ++c)
    if (grid.cells[c].w < grid.cells[c].y) split.push_back(c);
  ASSERT_FALSE(split.empty());
  std::uniform_int_distribution<size_t> pick(0, split.size() - 1);
  std::uniform_real_distribution<float> in_cell(0.0f, 1.0f);
  for (int i = 0; i < 6000; ++i) {
    const size_t c = split[pick(rng)];
    const glm::ivec3 at(int(c % size_t(grid.dims.x)), int((c / size_t(grid.dims.x)) % size_t(grid.dims.y)),
                        int(c / (size_t(grid.dims.x) * size_t(grid.dims.y))));
    points.push_back(grid.lo + (vec3(at) + vec3(in_cell(rng), in_cell(rng), in_cell(rng))) * grid.cell);
  }
  std::vector<float> full(points.size());
  sdf::evaluate_distances(program, points.data(), points.size(), full.data(), nullptr, 0, nullptr,
                          sdf::EvalPath::kWhole);
  size_t skipped = 0, far_runs = 0, exact = 0;
  for (size_t i = 0; i < points.size(); ++i) {
    const vec3 p = points[i];
    const Walk w = walk(grid, packed, slots, fields, p);
    const float tolerance = 1e-5f * (1.0f + std::fabs(full[i]));
    EXPECT_LE(w.distance, full[i] + tolerance) << "point " << i;
    if (full[i] < grid_bound_at(grid, p)) {
      EXPECT_NEAR(w.distance, full[i], tolerance) << "point " << i;
      ++exact;
    }
    (w.far_part ? far_runs : skipped) += 1;
    EXPECT_GE(w.far_least, w.far_bound - tolerance) << "point " << i;
  }
  // Most points are where the field is exact; the far part is skipped at most of them
  // (otherwise the split buys nothing) and runs at some.
  EXPECT_GT(exact, points.size() * 4 / 5);
  EXPECT_GT(skipped, points.size() / 2);
  EXPECT_GT(far_runs, 0u);
}

TEST(CandidateGrid, TheWalkWithItsSkippedFarPartsEqualsTheFullFieldBelowTheBound) {
  const scene::SceneGraph g = random_scene(600, 17);
  const scene::FlatScene flat = scene::flatten_scene(g);
  ASSERT_EQ(flat.program.objects.size(), 601u);
  const SceneTemplates templates = find_templates(flat);
  ASSERT_TRUE(templates.fits);
  const CandidateGrid grid = build_candidate_grid(flat.program, scene::scene_lipschitz(flat));
  ASSERT_GT(grid.dims.x, 0);
  ASSERT_EQ(grid.unbounded, 1u);
  ASSERT_EQ(grid.far_bound.size(), grid.cells.size());
  const GpuGrid packed = pack_grid(grid, templates);
  ASSERT_EQ(packed.cells.size(), grid.cells.size());
  EXPECT_EQ(packed.hoisted, 0u);
  EXPECT_EQ(packed.outside, 1u);
  // The list outside the grid: the plane, then a separator with nothing after it.
  EXPECT_EQ(packed.entries.at(1), glm::uvec4(kSeparator, glm::floatBitsToUint(std::numeric_limits<float>::infinity()), 0u, 0u));
  expect_walk_is_the_field(flat, grid, packed, 0);
}

// The ground plane in registers: in its slot, in no list, and the walk unchanged.
TEST(CandidateGrid, AHoistedPlaneIsInNoListAndTheWalkStillEqualsTheField) {
  const scene::SceneGraph g = random_scene(600, 17);
  const scene::FlatScene flat = scene::flatten_scene(g);
  const SceneTemplates templates = find_templates(flat);
  const std::vector<uint32_t> plan = hoisting_plan(flat, templates);
  const uint32_t plane = flat.program.unbounded_objects.at(0);
  ASSERT_EQ(plan, std::vector<uint32_t>{templates.objects.at(plane).template_index});
  const std::vector<bool> listed = listed_templates(templates, plan);
  EXPECT_FALSE(listed.at(plan[0])) << "the plane's template needs no loop";
  EXPECT_EQ(std::count(listed.begin(), listed.end(), false), 1);
  const CandidateGrid grid = build_candidate_grid(flat.program, scene::scene_lipschitz(flat));
  const GpuGrid packed = pack_grid(grid, templates, plan);
  EXPECT_EQ(packed.hoisted, 1u);
  EXPECT_EQ(packed.outside, 0u);
  EXPECT_EQ(packed.entries.at(0).x & ((1u << kTemplateShift) - 1), plane);
  for (size_t i = 1; i < packed.entries.size(); ++i)
    if (packed.entries[i].x != kSeparator && packed.entries[i].x != UINT32_MAX)
      ASSERT_NE(packed.entries[i].x & ((1u << kTemplateShift) - 1), plane) << "entry " << i;
  expect_walk_is_the_field(flat, grid, packed, plan.size());
}

// More planes than slots: the plan holds kMaxHoisted, the others stay in every list (their
// template keeps its loop). A slot whose template has no unbounded object left (as after
// a parameter edit that bounds one) stays empty, and the other slots still fill.
TEST(CandidateGrid, PlanesBeyondTheSlotsStayInTheListsAndUnfilledSlotsStayEmpty) {
  const scene::SceneGraph g = random_scene(300, 23, 6);
  const scene::FlatScene flat = scene::flatten_scene(g);
  const SceneTemplates templates = find_templates(flat);
  const std::vector<uint32_t> plan = hoisting_plan(flat, templates);
  ASSERT_EQ(plan.size(), kMaxHoisted);
  const uint32_t plane_template = templates.objects.at(flat.program.unbounded_objects.at(0)).template_index;
  EXPECT_TRUE(listed_templates(templates, plan).at(plane_template));
  const CandidateGrid grid = build_candidate_grid(flat.program, scene::scene_lipschitz(flat));
  ASSERT_EQ(grid.unbounded, 6u);
  const GpuGrid packed = pack_grid(grid, templates, plan);
  EXPECT_EQ(packed.hoisted, (1u << kMaxHoisted) - 1);
  EXPECT_EQ(packed.outside, 2u);
  expect_walk_is_the_field(flat, grid, packed, plan.size());

  // A slot for a template with no unbounded object (the last object's, a sphere's).
  std::vector<uint32_t> odd = plan;
  odd.insert(odd.begin() + 1, templates.objects.back().template_index);
  const GpuGrid with_empty = pack_grid(grid, templates, odd);
  EXPECT_EQ(with_empty.hoisted, 0b11101u);
  EXPECT_EQ(with_empty.outside, 2u);
  expect_walk_is_the_field(flat, grid, with_empty, odd.size());
}

// Objects apart from the rest (exterior_objects): a ball far above a scene and a box far
// to one side would stretch the grid's box to thousands of times the scene's volume. They
// go to the list outside the grid instead, the box covers the others, and the walk still
// equals the field everywhere: inside the grid, and beside the two outside it.
TEST(CandidateGrid, ObjectsFarApartStayOutOfTheGridsBoxAndInTheListOutsideIt) {
  const scene::FlatScene plain = scene::flatten_scene(random_scene(600, 17));
  EXPECT_EQ(build_candidate_grid(plain.program, scene::scene_lipschitz(plain)).exterior, 0u)
      << "nothing lies apart in an even scatter";

  scene::SceneGraph g = random_scene(600, 17);
  auto add = [&g](NodeKind kind, scene::ParamList params, std::vector<scene::NodeId> children) {
    auto r = g.add_node({kind, scene::kNoNode, -1, "", std::move(params), std::move(children)});
    EXPECT_TRUE(r.ok());
    return r.ok() ? r.value() : scene::kNoNode;
  };
  const vec3 ball_at(1.0f, 120.0f, 0.0f), box_at(-90.0f, 0.0f, 40.0f);
  add(NodeKind::kRigidTransform, {{"translation", {ball_at.x, ball_at.y, ball_at.z}}},
      {add(NodeKind::kSphere, {{"radius", {0.5f}}}, {})});
  add(NodeKind::kRigidTransform, {{"translation", {box_at.x, box_at.y, box_at.z}}},
      {add(NodeKind::kBox, {{"size", {1.0f, 2.0f, 1.0f}}}, {})});
  const scene::FlatScene flat = scene::flatten_scene(g);
  const SceneTemplates templates = find_templates(flat);
  ASSERT_TRUE(templates.fits);
  const CandidateGrid grid = build_candidate_grid(flat.program, scene::scene_lipschitz(flat));
  EXPECT_EQ(grid.exterior, 2u);
  EXPECT_LT(grid.hi.y, 20.0f) << "the box reaches up toward the ball";
  EXPECT_GT(grid.lo.x, -20.0f) << "the box reaches out toward the box";
  const GpuGrid packed = pack_grid(grid, templates);
  EXPECT_EQ(packed.outside, 3u);  // the plane and the two
  EXPECT_EQ(packed.unhoisted, 1u);
  expect_walk_is_the_field(flat, grid, packed, 0);

  const ObjectFields fields(flat.program);
  std::mt19937 rng(9);
  std::uniform_real_distribution<float> around(-3.0f, 3.0f);
  std::vector<vec3> points;
  for (int i = 0; i < 2000; ++i) points.push_back((i % 2 ? ball_at : box_at) + vec3(around(rng), around(rng), around(rng)));
  std::vector<float> full(points.size());
  sdf::evaluate_distances(flat.program, points.data(), points.size(), full.data(), nullptr, 0, nullptr,
                          sdf::EvalPath::kWhole);
  for (size_t i = 0; i < points.size(); ++i) {
    const float tolerance = 1e-5f * (1.0f + std::fabs(full[i]));
    ASSERT_LT(full[i], grid_bound_at(grid, points[i])) << "point " << i << ": the field beside the two is exact";
    EXPECT_NEAR(walk(grid, packed, 0, fields, points[i]).distance, full[i], tolerance) << "point " << i;
  }
}

}  // namespace
}  // namespace dfm::codegen
