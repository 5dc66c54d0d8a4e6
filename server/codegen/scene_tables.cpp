#include "codegen/scene_tables.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <map>
#include <set>
#include <thread>

#include <glm/common.hpp>

#include "sdf/culling.h"
#include "sdf/evaluator.h"

namespace dfm::codegen {
namespace {

constexpr float kInfinity = std::numeric_limits<float>::infinity();

using sdf::Instruction;
using sdf::OpCode;

// The lower bound an object's box (or a node's) gives on its field over the cell [alo,
// ahi]: kappa times the distance between the boxes, and nothing (-infinity) where they
// touch, since inside its box an object's field may be anything (sdf::ObjectBounds).
float cell_lower_bound(glm::vec3 alo, glm::vec3 ahi, glm::vec3 blo, glm::vec3 bhi, float kappa) {
  const glm::vec3 d = glm::max(glm::max(blo - ahi, alo - bhi), glm::vec3(0.0f));
  const float distance = glm::length(d);
  return distance > 0.0f ? kappa * distance : -std::numeric_limits<float>::infinity();
}

bool box_empty(const sdf::ObjectBounds& b) { return b.lo.x > b.hi.x || b.lo.y > b.hi.y || b.lo.z > b.hi.z; }

// Stack depths of one template's code (it is balanced: the flattener checks objects).
void template_depths(ObjectTemplate& t) {
  int pd = 1, hd = 0, max_pd = 1, max_hd = 1;
  for (const Instruction& ins : t.code) {
    if (sdf::is_leaf(ins.op)) ++hd;
    else if (sdf::is_push(ins.op)) ++pd;
    else if (ins.op == OpCode::kPopPoint || ins.op == OpCode::kPopScale) --pd;
    else if (sdf::is_fold(ins.op)) hd -= int(ins.arg) - 1;
    max_pd = std::max(max_pd, pd);
    max_hd = std::max(max_hd, hd);
  }
  t.max_point_depth = uint32_t(max_pd);
  t.max_hit_depth = uint32_t(max_hd);
}

}  // namespace

namespace {

// One object's template, its placement and its shape key; `identity`: placed by an
// identity rigid transform (an object with no transform of its own; see find_templates).
struct ShapedObject {
  ObjectTemplate t;
  SceneTemplates::Placement place;
  std::vector<uint32_t> key;
};

ShapedObject shape_object(const sdf::Program& p, const sdf::SceneObject& obj, bool identity) {
  ShapedObject out;
  ObjectTemplate& t = out.t;
  t.code.assign(p.object_code.begin() + long(obj.begin), p.object_code.begin() + long(obj.end));
  if (identity) {
    t.code.insert(t.code.begin(), Instruction{OpCode::kPushRigid, identity_rigid_base(p), 0});
    t.code.push_back(Instruction{OpCode::kPopPoint, 0, 0});
  }
  t.segment.assign(t.code.size(), 0);
  // Leading pushes are the transforms distributed onto the object from above, each with
  // its own slots; everything else is the object's own subtree, whose slots are one
  // contiguous run (the flattener allocates a subtree's slots depth first).
  uint32_t prefix = 0;
  while (prefix < t.code.size() && sdf::is_push(t.code[prefix].op)) ++prefix;
  prefix = std::min(prefix, kMaxSegments - 1);
  const uint8_t body = uint8_t(prefix);
  t.segments = prefix + 1;
  std::vector<uint8_t> open;
  for (size_t i = 0; i < t.code.size(); ++i) {
    const OpCode op = t.code[i].op;
    uint8_t seg = body;
    if (sdf::is_push(op)) {
      seg = i < prefix ? uint8_t(i) : body;
      open.push_back(seg);
    } else if (op == OpCode::kPopPoint || op == OpCode::kPopScale) {
      if (!open.empty()) {
        seg = open.back();
        open.pop_back();
      }
    }
    t.segment[i] = seg;
  }
  SceneTemplates::Placement& place = out.place;
  uint32_t body_base = UINT32_MAX, first_leaf = UINT32_MAX;
  for (size_t i = 0; i < t.code.size(); ++i) {
    const Instruction& ins = t.code[i];
    if (t.segment[i] == body && sdf::slots_read(ins.op) > 0) body_base = std::min(body_base, ins.slot);
    if (sdf::is_leaf(ins.op) && ins.op != OpCode::kEmpty) {
      first_leaf = std::min(first_leaf, ins.arg);
      ++t.leaves;
    }
  }
  if (body_base == UINT32_MAX) body_base = 0;
  if (first_leaf == UINT32_MAX) first_leaf = 0;
  for (uint32_t s = 0; s < prefix; ++s) place.bases[s] = t.code[s].slot;
  place.bases[body] = body_base;
  place.first_leaf = first_leaf;
  out.key = {t.segments};
  for (size_t i = 0; i < t.code.size(); ++i) {
    Instruction& ins = t.code[i];
    ins.slot = sdf::slots_read(ins.op) > 0 ? ins.slot - place.bases[t.segment[i]] : 0;
    if (sdf::is_leaf(ins.op)) ins.arg = ins.op == OpCode::kEmpty ? 0 : ins.arg - first_leaf;
    out.key.insert(out.key.end(), {uint32_t(ins.op), ins.slot, ins.arg, t.segment[i]});
  }
  return out;
}

}  // namespace

SceneTemplates find_templates(const scene::FlatScene& flat) {
  const sdf::Program& p = flat.program;
  SceneTemplates out;
  out.objects.resize(p.objects.size());
  const auto bare = [&](const sdf::SceneObject& obj) {
    return obj.end > obj.begin && !sdf::is_push(p.object_code[obj.begin].op);
  };
  // The shapes of the objects that stand under transforms: a bare object whose shape
  // placed by an identity rigid transform is one of them takes that template (a bare
  // sphere beside spheres under their own rigid_transform); one whose shape is not (a
  // ground plane, a scene of bare objects) keeps its own, and pays no transform.
  std::set<std::vector<uint32_t>> placed;
  for (const sdf::SceneObject& obj : p.objects)
    if (!bare(obj)) placed.insert(shape_object(p, obj, false).key);
  std::map<std::vector<uint32_t>, uint32_t> index;  // shape key -> template
  for (size_t o = 0; o < p.objects.size(); ++o) {
    const sdf::SceneObject& obj = p.objects[o];
    ShapedObject shaped = shape_object(p, obj, false);
    if (bare(obj)) {
      ShapedObject identity = shape_object(p, obj, true);
      if (placed.count(identity.key)) shaped = std::move(identity);
    }
    auto [it, added] = index.emplace(std::move(shaped.key), uint32_t(out.templates.size()));
    if (added) {
      template_depths(shaped.t);
      out.templates.push_back(std::move(shaped.t));
    }
    out.objects[o] = shaped.place;
    out.objects[o].template_index = it->second;
  }
  out.fits = out.templates.size() <= kMaxTemplates && out.objects.size() < (size_t(1) << kTemplateShift);
  return out;
}

ObjectTables object_tables(const scene::FlatScene& flat, const SceneTemplates& t) {
  const sdf::Program& p = flat.program;
  ObjectTables out;
  out.texels.reserve(2 * t.objects.size() + flat.leaves.size() + 1);
  std::vector<glm::uvec2> leaf_place(flat.leaves.size(), glm::uvec2(0u));
  for (size_t o = 0; o < t.objects.size(); ++o) {
    const SceneTemplates::Placement& place = t.objects[o];
    out.texels.push_back(glm::uvec4(place.first_leaf, place.bases[0], place.bases[1], place.bases[2]));
    out.texels.push_back(glm::uvec4(place.bases[3], place.template_index, 0u, 0u));
    for (uint32_t pc = p.objects[o].begin; pc < p.objects[o].end; ++pc) {
      const Instruction& ins = p.object_code[pc];
      if (sdf::is_leaf(ins.op) && ins.op != OpCode::kEmpty && ins.arg < leaf_place.size())
        leaf_place[ins.arg] = glm::uvec2(uint32_t(o), ins.arg - place.first_leaf);
    }
  }
  out.leaf_table = int(out.texels.size());
  for (size_t i = 0; i < flat.leaves.size(); ++i)
    out.texels.push_back(glm::uvec4(p.leaf_pick_ids[i], flat.leaves[i].color_slot, leaf_place[i].x, leaf_place[i].y));
  if (out.texels.empty()) out.texels.push_back(glm::uvec4(0u));  // GL has no empty buffer textures
  return out;
}

ObjectsHull objects_hull(const sdf::Program& p) {
  ObjectsHull h;
  if (p.object_bounds.size() != p.objects.size()) {
    h.unbounded = uint32_t(p.objects.size());  // no bounds: none is bounded
    return h;
  }
  for (const sdf::ObjectBounds& b : p.object_bounds) {
    if (!b.bounded) {
      ++h.unbounded;
      continue;
    }
    if (box_empty(b)) continue;
    h.lo = glm::min(h.lo, b.lo);
    h.hi = glm::max(h.hi, b.hi);
    h.kappa = std::min(h.kappa, b.kappa);
  }
  return h;
}

std::vector<uint32_t> exterior_objects(const sdf::Program& p, const std::vector<uint32_t>& bounded) {
  const size_t n = bounded.size();
  if (n < 8) return {};
  const size_t k = std::min(kMaxExterior, n / 8);
  std::vector<glm::vec3> centres(n);
  for (size_t i = 0; i < n; ++i)
    centres[i] = 0.5f * (p.object_bounds[bounded[i]].lo + p.object_bounds[bounded[i]].hi);
  std::vector<std::vector<uint32_t>> order(3, std::vector<uint32_t>(n));
  glm::vec3 spread(0.0f);  // the centres' spread along each axis, k extremes left out
  for (int a = 0; a < 3; ++a) {
    std::vector<uint32_t>& o = order[size_t(a)];
    for (uint32_t i = 0; i < n; ++i) o[i] = i;
    std::sort(o.begin(), o.end(), [&](uint32_t x, uint32_t y) { return centres[x][a] < centres[y][a]; });
    spread[a] = centres[o[n - 1 - k]][a] - centres[o[k]][a];
  }
  const float largest = std::max(spread.x, std::max(spread.y, spread.z));
  std::vector<bool> out(n, false);
  for (int a = 0; a < 3; ++a) {
    const std::vector<uint32_t>& o = order[size_t(a)];
    auto at = [&](size_t i) { return centres[o[i]][a]; };
    // The widest gap among the k + 1 largest (smallest) centres, if wider than the spread
    // along this axis and a tenth of the largest: a flat scene's layer is stretched as
    // much by a sphere hovering a fraction of its width above it.
    size_t top = n, bottom = 0;  // [bottom, top) stay
    const float gap = std::max(spread[a], 0.1f * largest);
    float widest = gap;
    for (size_t j = n - k; j < n; ++j)
      if (at(j) - at(j - 1) > widest) widest = at(j) - at(j - 1), top = j;
    widest = gap;
    for (size_t j = 1; j <= k; ++j)
      if (at(j) - at(j - 1) > widest) widest = at(j) - at(j - 1), bottom = j;
    for (size_t j = 0; j < bottom; ++j) out[o[j]] = true;
    for (size_t j = top; j < n; ++j) out[o[j]] = true;
  }
  std::vector<uint32_t> exterior;
  for (uint32_t i = 0; i < n; ++i)
    if (out[i]) exterior.push_back(i);
  if (exterior.size() > kMaxExterior) return {};
  return exterior;
}

CandidateGrid build_candidate_grid(const sdf::Program& p, float lipschitz, size_t target_cells) {
  CandidateGrid g;
  g.hull_lo = glm::vec3(1.0e30f);  // no bounded objects (sdf/hull.glsl) until some are found
  g.hull_hi = glm::vec3(-1.0e30f);
  const bool have_bounds = p.object_bounds.size() == p.objects.size();
  std::vector<uint32_t> bounded;
  for (uint32_t o = 0; o < p.objects.size(); ++o) {
    if (!have_bounds || !p.object_bounds[o].bounded) {
      g.lists.push_back(o);  // evaluated everywhere
      continue;
    }
    if (!box_empty(p.object_bounds[o])) bounded.push_back(o);
  }
  g.unbounded = uint32_t(g.lists.size());
  if (bounded.empty()) {
    g.cells.push_back(glm::vec4(0.0f, 0.0f, 1.0e20f, 0.0f));
    g.far_bound.push_back(kInfinity);
    return g;
  }
  // The exterior objects go to the list outside the grid; the box covers the others.
  const std::vector<uint32_t> exterior = exterior_objects(p, bounded);
  std::vector<bool> is_exterior(bounded.size(), false);
  for (uint32_t i : exterior) {
    is_exterior[i] = true;
    g.lists.push_back(bounded[i]);
  }
  g.exterior = uint32_t(exterior.size());
  glm::vec3 lo(1e30f), hi(-1e30f);
  float kappa = 1.0f;
  for (size_t i = 0; i < bounded.size(); ++i) {
    if (is_exterior[i]) continue;
    lo = glm::min(lo, p.object_bounds[bounded[i]].lo);
    hi = glm::max(hi, p.object_bounds[bounded[i]].hi);
    kappa = std::min(kappa, p.object_bounds[bounded[i]].kappa);
  }
  g.hull_lo = lo;
  g.hull_hi = hi;
  const size_t target =
      target_cells ? target_cells : std::clamp<size_t>(kCellsPerObject * bounded.size(), 64, kMaxCells);
  // The margin (CandidateGrid): 5% of the largest side, and at least three cells of the
  // hull's own resolution.
  const glm::vec3 hull = glm::max(hi - lo, glm::vec3(1e-3f));
  const float hull_cell = std::cbrt(hull.x * hull.y * hull.z / float(target));
  const float margin = std::max(0.05f * std::max(hull.x, std::max(hull.y, hull.z)), 3.0f * hull_cell);
  lo -= margin;
  hi += margin;
  const glm::vec3 extent = hi - lo;
  float h = std::cbrt(extent.x * extent.y * extent.z / float(target));
  for (int tries = 0;; ++tries) {
    g.dims = glm::max(glm::ivec3(glm::ceil(extent / h)), glm::ivec3(1));
    const double cells = double(g.dims.x) * g.dims.y * g.dims.z;
    if (cells <= 1.5 * double(target) || tries > 60) break;
    h *= 1.05f;
  }
  g.lo = lo;
  g.hi = hi;
  g.cell = extent / glm::vec3(g.dims);
  g.outside_kappa = kappa;
  const size_t cell_count = size_t(g.dims.x) * size_t(g.dims.y) * size_t(g.dims.z);
  // The full field at every cell centre (CPU, culled by the BVH, all threads).
  std::vector<glm::vec3> centres(cell_count);
  for (int z = 0; z < g.dims.z; ++z)
    for (int y = 0; y < g.dims.y; ++y)
      for (int x = 0; x < g.dims.x; ++x)
        centres[size_t(x) + size_t(g.dims.x) * (size_t(y) + size_t(g.dims.y) * size_t(z))] =
            lo + (glm::vec3(x, y, z) + 0.5f) * g.cell;
  std::vector<float> field(cell_count);
  sdf::evaluate_distances(p, centres.data(), cell_count, field.data(), nullptr);
  const float reach = std::max(1.0f, lipschitz) * 0.5f * glm::length(g.cell);
  g.cells.resize(cell_count);
  g.far_bound.resize(cell_count);
  // Each cell's candidates: the objects whose lower bound over the cell is at most the
  // cell's `upper`, the largest field value any of its points can have (Lipschitz from the
  // centre), slightly enlarged so float rounding never drops an object.
  std::vector<float> upper(cell_count);
  for (size_t c = 0; c < cell_count; ++c)
    upper[c] = field[c] + reach * 1.0001f + 1e-6f * (std::fabs(field[c]) + 1.0f);
  // Blocks of 2x2x2 cells query the BVH once, with the block's box and its cells' largest
  // `upper`: a cell's lower bound is never below its block's, so the block's candidates
  // hold every cell's, which then filter them. Slabs of blocks (one z layer each) run on
  // every hardware thread and join in slab order. A cell's list keeps the BVH's order (a
  // cut one: nearest first), so the grid is the same for any number of threads.
  const glm::ivec3 blocks = (g.dims + 1) / 2;
  const size_t slabs = size_t(blocks.z);
  std::vector<std::vector<uint32_t>> slab_lists(slabs);
  const auto cell_index = [&](int x, int y, int z) {
    return size_t(x) + size_t(g.dims.x) * (size_t(y) + size_t(g.dims.y) * size_t(z));
  };
  const auto build_slab = [&](size_t bz) {
    std::vector<uint32_t>& list = slab_lists[bz];
    std::vector<std::pair<float, uint32_t>> block_found, found;
    std::vector<uint32_t> stack;
    for (int by = 0; by < blocks.y; ++by) {
      for (int bx = 0; bx < blocks.x; ++bx) {
        const glm::ivec3 c0(2 * bx, 2 * by, 2 * int(bz));
        const glm::ivec3 c1 = glm::min(c0 + 2, g.dims);  // one past the block's last cell
        const glm::vec3 blo = lo + glm::vec3(c0) * g.cell, bhi = lo + glm::vec3(c1) * g.cell;
        float block_upper = -kInfinity;
        for (int z = c0.z; z < c1.z; ++z)
          for (int y = c0.y; y < c1.y; ++y)
            for (int x = c0.x; x < c1.x; ++x) block_upper = std::max(block_upper, upper[cell_index(x, y, z)]);
        block_found.clear();
        if (!p.bvh.empty() && have_bounds) {
          stack.assign(1, 0u);
          while (!stack.empty()) {
            const sdf::BvhNode& n = p.bvh[stack.back()];
            stack.pop_back();
            if (cell_lower_bound(blo, bhi, n.lo, n.hi, n.kappa) > block_upper) continue;
            if (n.count == 0) {
              stack.push_back(n.first);
              stack.push_back(n.first + 1);
              continue;
            }
            for (uint32_t k = n.first; k < n.first + n.count; ++k) {
              const uint32_t o = p.bvh_objects[k];
              const sdf::ObjectBounds& b = p.object_bounds[o];
              if (cell_lower_bound(blo, bhi, b.lo, b.hi, b.kappa) <= block_upper) block_found.push_back({0.0f, o});
            }
          }
        } else {
          for (uint32_t o : bounded) block_found.push_back({0.0f, o});
        }
        for (int z = c0.z; z < c1.z; ++z)
          for (int y = c0.y; y < c1.y; ++y)
            for (int x = c0.x; x < c1.x; ++x) {
              const size_t c = cell_index(x, y, z);
              const glm::vec3 clo = centres[c] - 0.5f * g.cell, chi = centres[c] + 0.5f * g.cell;
              found.clear();
              for (const auto& f : block_found) {
                const sdf::ObjectBounds& b = p.object_bounds[f.second];
                const float lb = cell_lower_bound(clo, chi, b.lo, b.hi, b.kappa);
                if (lb <= upper[c]) found.push_back({lb, f.second});
              }
              // Objects whose boxes touch the cell bound nothing there: they always stay. Of
              // the rest, the nearest fill the list up to kMaxCandidates, and the nearest
              // one dropped is the cell's bound (a selection after the touching ones, then a
              // sort of what is kept).
              float bound = 1.0e20f;
              if (found.size() > kMaxCandidates) {
                const auto touching = std::partition(found.begin(), found.end(), [](const std::pair<float, uint32_t>& f) {
                  return std::isinf(f.first);
                });
                const size_t keep = std::max(size_t(touching - found.begin()), size_t(kMaxCandidates));
                if (keep < found.size()) {
                  std::nth_element(touching, found.begin() + long(keep), found.end());
                  bound = found[keep].first;
                  found.resize(keep);
                }
                std::sort(found.begin(), found.end());  // nearest first, as a full sort had them
              }
              // The near part first: the boxes that touch the cell and those whose lower
              // bound is at most the field at the centre plus kNearReach of the reach (the
              // nearest object at the centre is one of them).
              const auto far = std::stable_partition(found.begin(), found.end(), [&](const std::pair<float, uint32_t>& f) {
                return f.first <= field[c] + kNearReach * reach;
              });
              float far_bound = kInfinity;
              for (auto it = far; it != found.end(); ++it) far_bound = std::min(far_bound, it->first);
              // The first entry is relative to the slab until the slabs are joined.
              // The bound is at most `upper` (scene_tables.h): a lower bound on the field of
              // everything but the unbounded objects too.
              bound = std::min(bound, upper[c]);
              g.cells[c] = glm::vec4(float(list.size()), float(found.size()), bound, float(far - found.begin()));
              g.far_bound[c] = far_bound;
              for (const auto& f : found) list.push_back(f.second);
            }
      }
    }
  };
  const unsigned threads = unsigned(std::clamp<size_t>(std::thread::hardware_concurrency(), 1, 64));
  std::atomic<size_t> next_slab{0};
  const auto worker = [&]() {
    for (size_t bz; (bz = next_slab.fetch_add(1)) < slabs;) build_slab(bz);
  };
  std::vector<std::thread> workers;
  for (unsigned t = 1; t < std::min<size_t>(threads, slabs); ++t) workers.emplace_back(worker);
  worker();
  for (std::thread& w : workers) w.join();
  for (size_t bz = 0; bz < slabs; ++bz) {
    const float offset = float(g.lists.size());
    for (int z = 2 * int(bz); z < std::min(2 * int(bz) + 2, g.dims.z); ++z)
      for (int y = 0; y < g.dims.y; ++y)
        for (int x = 0; x < g.dims.x; ++x) g.cells[cell_index(x, y, z)].x += offset;
    g.lists.insert(g.lists.end(), slab_lists[bz].begin(), slab_lists[bz].end());
  }
  return g;
}

GpuGrid pack_grid(const CandidateGrid& g, const SceneTemplates& t, const std::vector<uint32_t>& hoisting) {
  GpuGrid out;
  auto entry = [&t](uint32_t object) {
    const SceneTemplates::Placement& place = t.objects.at(object);
    return glm::uvec4(object | (place.template_index << kTemplateShift), place.first_leaf, place.bases[0],
                      place.bases[1]);
  };
  // By template first; within one template by object (the key's low bits).
  auto by_key = [](const glm::uvec4& a, const glm::uvec4& b) { return a.x < b.x; };
  auto separator = [](float far_bound, size_t far_count) {
    return glm::uvec4(kSeparator, glm::floatBitsToUint(far_bound), uint32_t(far_count), 0u);
  };
  std::vector<glm::uvec4> unbounded;
  unbounded.reserve(g.unbounded);
  for (uint32_t k = 0; k < g.unbounded; ++k) unbounded.push_back(entry(g.lists[k]));
  std::sort(unbounded.begin(), unbounded.end(), by_key);
  // Each slot of the plan takes the first object of its template not yet taken (in the
  // lists' order); the rest stay in every list.
  out.entries.assign(hoisting.size(), glm::uvec4(0u));
  std::vector<bool> taken(unbounded.size(), false);
  for (size_t j = 0; j < hoisting.size(); ++j)
    for (size_t k = 0; k < unbounded.size(); ++k)
      if (!taken[k] && (unbounded[k].x >> kTemplateShift) == hoisting[j]) {
        taken[k] = true;
        out.entries[j] = unbounded[k];
        out.hoisted |= 1u << j;
        break;
      }
  size_t kept = 0;
  for (size_t k = 0; k < unbounded.size(); ++k)
    if (!taken[k]) unbounded[kept++] = unbounded[k];
  unbounded.resize(kept);
  // The list outside the grid: those and the exterior objects (CandidateGrid).
  std::vector<glm::uvec4> outside = unbounded;
  for (uint32_t k = g.unbounded; k < g.unbounded + g.exterior; ++k) outside.push_back(entry(g.lists[k]));
  std::sort(outside.begin(), outside.end(), by_key);
  out.outside = uint32_t(outside.size());
  out.unhoisted = uint32_t(kept);
  out.entries.insert(out.entries.end(), outside.begin(), outside.end());
  out.entries.push_back(separator(kInfinity, 0));
  out.cells.reserve(g.cells.size());
  std::vector<glm::uvec4> list;
  for (size_t ci = 0; ci < g.cells.size(); ++ci) {
    const glm::vec4& c = g.cells[ci];
    const size_t first = size_t(c.x), count = size_t(c.y), near = size_t(c.w);
    const float far_bound = ci < g.far_bound.size() ? g.far_bound[ci] : kInfinity;
    list = unbounded;
    for (size_t k = first; k < first + near; ++k) list.push_back(entry(g.lists[k]));
    std::sort(list.begin(), list.end(), by_key);
    out.cells.push_back(glm::uvec4(uint32_t(out.entries.size()), uint32_t(list.size()),
                                   glm::floatBitsToUint(c.z), 0u));
    out.entries.insert(out.entries.end(), list.begin(), list.end());
    list.clear();
    for (size_t k = first + near; k < first + count; ++k) list.push_back(entry(g.lists[k]));
    std::sort(list.begin(), list.end(), by_key);
    out.entries.push_back(separator(far_bound, list.size()));
    out.entries.insert(out.entries.end(), list.begin(), list.end());
  }
  out.entries.push_back(glm::uvec4(UINT32_MAX));
  return out;
}

std::vector<uint32_t> hoisting_plan(const scene::FlatScene& flat, const SceneTemplates& t) {
  const sdf::Program& p = flat.program;
  std::vector<uint32_t> keys;  // (template, object), as pack_grid sorts them
  if (p.object_bounds.size() != p.objects.size()) return {};
  for (uint32_t o = 0; o < p.objects.size() && o < t.objects.size(); ++o)
    if (!p.object_bounds[o].bounded) keys.push_back(o | (t.objects[o].template_index << kTemplateShift));
  std::sort(keys.begin(), keys.end());
  std::vector<uint32_t> plan;
  for (uint32_t key : keys) {
    if (plan.size() == kMaxHoisted) break;
    const ObjectTemplate& tp = t.templates.at(key >> kTemplateShift);
    std::vector<std::pair<uint8_t, uint32_t>> slots;  // (segment, slot) read
    for (size_t i = 0; i < tp.code.size(); ++i)
      for (uint32_t k = 0; k < sdf::slots_read(tp.code[i].op); ++k) {
        const std::pair<uint8_t, uint32_t> s{tp.segment[i], tp.code[i].slot + k};
        if (std::find(slots.begin(), slots.end(), s) == slots.end()) slots.push_back(s);
      }
    if (slots.size() > kMaxHoistedSlots) break;
    plan.push_back(key >> kTemplateShift);
  }
  return plan;
}

bool always_unbounded(const ObjectTemplate& t) {
  size_t leaves = 0;
  for (const sdf::Instruction& ins : t.code) {
    const sdf::OpRow& row = sdf::op_row(ins.op);
    if (ins.op == sdf::OpCode::kPlane || ins.op == sdf::OpCode::kHalfSpace) ++leaves;
    else if (row.role != sdf::OpRole::kPush && row.role != sdf::OpRole::kPop) return false;
  }
  return leaves == 1;
}

std::vector<bool> listed_templates(const SceneTemplates& t, const std::vector<uint32_t>& plan) {
  std::vector<size_t> objects(t.templates.size(), 0), slots(t.templates.size(), 0);
  for (const SceneTemplates::Placement& place : t.objects) ++objects.at(place.template_index);
  for (uint32_t k : plan) ++slots.at(k);
  std::vector<bool> listed(t.templates.size(), true);
  for (size_t k = 0; k < t.templates.size(); ++k)
    listed[k] = !(always_unbounded(t.templates[k]) && slots[k] >= objects[k]);
  return listed;
}

float grid_bound_at(const CandidateGrid& g, glm::vec3 p) {
  if (g.dims.x <= 0) return 1.0e20f;
  const glm::ivec3 c = glm::ivec3(glm::floor((p - g.lo) / g.cell));
  if (glm::all(glm::greaterThanEqual(c, glm::ivec3(0))) && glm::all(glm::lessThan(c, g.dims)))
    return g.cells.at(size_t(c.x) + size_t(g.dims.x) * (size_t(c.y) + size_t(g.dims.y) * size_t(c.z))).z;
  return g.outside_kappa * sdf::box_distance(p, g.hull_lo, g.hull_hi);
}

}  // namespace dfm::codegen
