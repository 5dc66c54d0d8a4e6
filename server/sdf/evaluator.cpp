#include "sdf/evaluator.h"

#include "sdf/check.h"
#include "sdf/culling.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <thread>
#include <vector>

namespace dfm::sdf {
namespace {

using glsl::vec2;
using glsl::vec3;
using glsl::vec4;

constexpr size_t kBlock = 64;  // points per instruction dispatch

// Per-thread scratch: stacks laid out [depth][kBlock], deep enough for the whole program
// or (`objects`) for any one object. Object depths stay small however large the scene,
// where the whole program's hit stack holds every top-level object at once.
struct Stacks {
  std::vector<vec3> points;
  std::vector<vec2> hits;
  Stacks(const Program& program, bool objects)
      : points(size_t(objects ? program.max_object_point_depth : program.max_point_depth) * kBlock),
        hits(size_t(objects ? program.max_object_hit_depth : program.max_hit_depth) * kBlock) {}
};

// Runs the instructions [begin, end) (program.code or one object's stretch of
// object_code) over n <= kBlock points; leaves the one resulting hit per point in
// s.hits[0, n). kOne: n is 1 (the culled path's one point). Instructions of OpForm::kCall
// run their row's C++ block (sdf/ops.h), the same function the shader calls; the other
// forms are written out here.
template <bool kOne>
void run_code(const Program& program, const Instruction* begin, const Instruction* end, Stacks& s,
              const vec3* points, size_t block) {
  const size_t n = kOne ? 1 : block;
  const vec4* P = program.params.data();
  size_t pd = 0;  // point stack depth (1 = the input points)
  size_t hd = 0;  // hit stack depth
  std::copy(points, points + n, s.points.begin());
  pd = 1;
  for (const Instruction* it = begin; it != end; ++it) {
    const Instruction& ins = *it;
    const OpRow& row = op_row(ins.op);
    const vec3* p = &s.points[(pd - 1) * kBlock];
    const uint32_t k = ins.slot;
    switch (row.form) {
      case OpForm::kCall:
        switch (row.role) {
          case OpRole::kLeaf:
            row.leaf(&s.hits[hd * kBlock], p, n, float(ins.arg), P + k);
            ++hd;
            break;
          case OpRole::kPush:
            row.push(&s.points[pd * kBlock], p, n, P + k);
            ++pd;
            break;
          case OpRole::kModifier:
            row.modify(&s.hits[(hd - 1) * kBlock], p, n, P + k);
            break;
          case OpRole::kFold:
            hd -= ins.arg;
            row.fold(&s.hits[hd * kBlock], kBlock, ins.arg, n, P + k);
            ++hd;
            break;
          case OpRole::kPop:
            DFM_UNREACHABLE("a pop has a form of its own");
        }
        break;
      case OpForm::kGrid: {
        // §3.9 through the same sample_grid the mesh exporter and tests use; slot + 1 .w
        // holds the grid's index (checked by compute_stack_depths).
        const DistanceGrid& grid = *program.grids[size_t(P[k + 1].w)];
        vec2* h = &s.hits[hd * kBlock];
        const float leaf = float(ins.arg);
        for (size_t i = 0; i < n; ++i) h[i] = vec2(sample_grid(grid, p[i]), leaf);
        ++hd;
        break;
      }
      case OpForm::kEmpty: {
        vec2* h = &s.hits[hd * kBlock];
        for (size_t i = 0; i < n; ++i) h[i] = vec2(kEmptyDistance, -1.0f);
        ++hd;
        break;
      }
      case OpForm::kDisplaceMap: {
        // §5.9.3 through the same coordinates as the shader and GL_LINEAR's sampling.
        vec2* top = &s.hits[(hd - 1) * kBlock];
        const TextureImage& image = *program.images[size_t(P[k + 3].w)];
        const float amount = P[k + 1].w, scale = P[k + 2].w;
        for (size_t i = 0; i < n; ++i) {
          const float far = glsl::displace_far(top[i].x, amount);
          if (far != 0.0f) {
            top[i].x = far;
            continue;
          }
          const glm::vec2 st = glsl::displace_coords(p[i], P[k], P[k + 1], P[k + 2], P[k + 3]);
          top[i].x = (top[i].x - amount * sample_luminance(image, st)) * scale;
        }
        break;
      }
      case OpForm::kMorph: {
        hd -= ins.arg;
        vec2* base = &s.hits[hd * kBlock];
        const vec2* b = base + kBlock;
        const vec2* c = ins.arg > 2 ? base + 2 * kBlock : nullptr;
        const vec4 w = P[k];
        for (size_t i = 0; i < n; ++i)
          base[i] = glsl::op_morph(base[i], b[i], c ? c[i] : vec2(0.0f), w);
        ++hd;
        break;
      }
      case OpForm::kBlend: {
        hd -= ins.arg;
        vec2* base = &s.hits[hd * kBlock];
        const vec2* b = base + kBlock;
        const vec3 center = vec3(P[k]);
        const float radius = P[k].w;
        for (size_t i = 0; i < n; ++i) base[i] = glsl::op_blend(base[i], b[i], p[i], center, radius);
        ++hd;
        break;
      }
      case OpForm::kPopPoint:
        --pd;
        break;
      case OpForm::kPopScale: {
        --pd;
        const float factor = P[k].w;
        vec2* top = &s.hits[(hd - 1) * kBlock];
        for (size_t i = 0; i < n; ++i) top[i] = glsl::tr_scale_distance(top[i], factor);
        break;
      }
    }
  }
  DFM_CHECK(hd == 1 && pd == 1, "unbalanced program");
}

void write_results(const Program& program, const vec2* result, size_t n, float* distances, uint32_t* ids,
                   int32_t* leaves) {
  const size_t leaf_count = program.leaf_pick_ids.size();
  for (size_t i = 0; i < n; ++i) {
    distances[i] = result[i].x;
    if (leaves) leaves[i] = int32_t(result[i].y);
    if (ids) {
      const float leaf = result[i].y;
      ids[i] = (leaf >= 0.0f && size_t(leaf) < leaf_count) ? program.leaf_pick_ids[size_t(leaf)] : 0u;
    }
  }
}

const Instruction* object_begin(const Program& program, uint32_t object) {
  return program.object_code.data() + program.objects[object].begin;
}
const Instruction* object_end(const Program& program, uint32_t object) {
  return program.object_code.data() + program.objects[object].end;
}

// Every object in order, folded by op_union (ties keep the earlier object), over a block.
void fold_objects(const Program& program, Stacks& s, const vec3* points, size_t n, vec2* acc) {
  for (uint32_t o = 0; o < program.objects.size(); ++o) {
    run_code<false>(program, object_begin(program, o), object_end(program, o), s, points, n);
    if (o == 0) {
      std::copy(s.hits.begin(), s.hits.begin() + long(n), acc);
    } else {
      for (size_t i = 0; i < n; ++i) acc[i] = glsl::op_union(acc[i], s.hits[i]);
    }
  }
}

// The culled evaluation of one point (evaluator.h): unbounded objects first, then the
// BVH nearest child first, skipping a node or object whose kappa * distance exceeds the
// best distance so far (strictly: equal ones may still win a tie). A skipped object's
// field exceeds the final minimum, and so does an empty object's (kEmptyDistance) when
// the minimum is below it: the lowest-index minimum among the evaluated objects is the
// fold's. Otherwise (nothing realistic nearby, or a point that is not finite) the point
// takes the plain fold.
struct Culler {
  const Program& program;
  Stacks& s;
  std::vector<std::pair<uint32_t, float>> todo;  // nodes with their lower bounds

  vec2 evaluate(vec3 p) {
    float best = std::numeric_limits<float>::infinity();
    float leaf = -1.0f;
    uint32_t best_object = std::numeric_limits<uint32_t>::max();
    auto run = [&](uint32_t o) {
      run_code<true>(program, object_begin(program, o), object_end(program, o), s, &p, 1);
      const vec2 h = s.hits[0];
      if (h.x < best || (h.x == best && o < best_object)) {
        best = h.x;
        leaf = h.y;
        best_object = o;
      }
    };
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) return fold_one(p);
    for (uint32_t o : program.unbounded_objects) run(o);
    const std::vector<BvhNode>& bvh = program.bvh;
    if (!bvh.empty()) {
      todo.clear();
      todo.push_back({0u, field_lower_bound(p, bvh[0].lo, bvh[0].hi, bvh[0].kappa)});
      while (!todo.empty()) {
        const auto [index, bound] = todo.back();
        todo.pop_back();
        if (bound > best) continue;
        const BvhNode& node = bvh[index];
        if (node.count > 0) {
          for (uint32_t i = node.first; i < node.first + node.count; ++i) {
            const uint32_t o = program.bvh_objects[i];
            const ObjectBounds& b = program.object_bounds[o];
            if (field_lower_bound(p, b.lo, b.hi, b.kappa) > best) continue;
            run(o);
          }
          continue;
        }
        const BvhNode& a = bvh[node.first];
        const BvhNode& b = bvh[node.first + 1];
        const float da = field_lower_bound(p, a.lo, a.hi, a.kappa);
        const float db = field_lower_bound(p, b.lo, b.hi, b.kappa);
        // The nearer child is popped first.
        if (da <= db) {
          if (db <= best) todo.push_back({node.first + 1, db});
          if (da <= best) todo.push_back({node.first, da});
        } else {
          if (da <= best) todo.push_back({node.first, da});
          if (db <= best) todo.push_back({node.first + 1, db});
        }
      }
    }
    if (!(best < kEmptyDistance)) return fold_one(p);
    return vec2(best, leaf);
  }

  vec2 fold_one(vec3 p) {
    vec2 acc;
    fold_objects(program, s, &p, 1, &acc);
    return acc;
  }
};

// Whether `program` carries objects with current culling data.
bool has_culling(const Program& program) {
  return !program.objects.empty() && program.object_bounds.size() == program.objects.size();
}

EvalPath choose_path(const Program& program, EvalPath path) {
  if (path == EvalPath::kWhole) return path;
  if (!has_culling(program)) return EvalPath::kWhole;
  if (path != EvalPath::kAuto) return path;
  return program.bvh_objects.size() >= kMinCulledObjects ? EvalPath::kCulled : EvalPath::kWhole;
}

void evaluate_range(const Program& program, const vec3* points, size_t count,
                    float* distances, uint32_t* ids, int32_t* leaves, EvalPath path) {
  Stacks stacks(program, path == EvalPath::kCulled || path == EvalPath::kObjects);
  Culler culler{program, stacks, {}};
  vec2 hits[kBlock];
  for (size_t start = 0; start < count; start += kBlock) {
    const size_t n = std::min(kBlock, count - start);
    const vec3* p = points + start;
    switch (path) {
      case EvalPath::kCulled:
        for (size_t i = 0; i < n; ++i) hits[i] = culler.evaluate(p[i]);
        break;
      case EvalPath::kObjects:
        fold_objects(program, stacks, p, n, hits);
        break;
      case EvalPath::kAuto:
      case EvalPath::kWhole:
        run_code<false>(program, program.code.data(), program.code.data() + program.code.size(), stacks, p, n);
        std::copy(stacks.hits.begin(), stacks.hits.begin() + long(n), hits);
        break;
    }
    write_results(program, hits, n, distances + start, ids ? ids + start : nullptr,
                  leaves ? leaves + start : nullptr);
  }
}

}  // namespace

namespace {

// The stack depths of one instruction stream run from one point; false if it is
// malformed (see compute_stack_depths).
bool stream_depths(const Program& program, const Instruction* begin, const Instruction* end,
                   uint32_t* point_depth, uint32_t* hit_depth) {
  long pd = 1, hd = 0, max_pd = 1, max_hd = 0;
  std::vector<OpCode> pushes;
  for (const Instruction* it = begin; it != end; ++it) {
    const Instruction& ins = *it;
    if (is_leaf(ins.op)) {
      ++hd;
    } else if (is_push(ins.op)) {
      pushes.push_back(ins.op);
      ++pd;
    } else if (ins.op == OpCode::kPopPoint || ins.op == OpCode::kPopScale) {
      if (pushes.empty()) return false;
      if ((ins.op == OpCode::kPopScale) != is_scaling_push(pushes.back())) return false;
      if (ins.op == OpCode::kPopScale && hd < 1) return false;
      pushes.pop_back();
      --pd;
    } else if (is_modifier(ins.op)) {
      if (hd < 1) return false;
    } else {  // folds
      if (ins.arg < 1 || long(ins.arg) > hd) return false;
      // Morph folds two or three operands (its weights), the blend exactly two (eq. 3.19).
      if (ins.op == OpCode::kMorph && (ins.arg < 2 || ins.arg > 3)) return false;
      if (ins.op == OpCode::kBlend && ins.arg != 2) return false;
      hd -= long(ins.arg) - 1;
    }
    max_pd = std::max(max_pd, pd);
    max_hd = std::max(max_hd, hd);
    if (size_t(ins.slot) + slots_read(ins.op) > program.params.size()) return false;
    if (ins.op == OpCode::kDisplaceMap) {
      const float index = program.params[ins.slot + 3].w;
      if (!(index >= 0.0f) || index != std::floor(index) || size_t(index) >= program.images.size() ||
          !program.images[size_t(index)])
        return false;
    }
    if (ins.op == OpCode::kGrid) {
      const float index = program.params[ins.slot + 1].w;
      if (!(index >= 0.0f) || index != std::floor(index) || size_t(index) >= program.grids.size() ||
          !program.grids[size_t(index)])
        return false;
    }
  }
  if (hd != 1 || pd != 1 || !pushes.empty()) return false;
  *point_depth = uint32_t(max_pd);
  *hit_depth = uint32_t(max_hd);
  return true;
}

}  // namespace

bool compute_stack_depths(Program& program) {
  uint32_t pd = 1, hd = 1;
  if (!stream_depths(program, program.code.data(), program.code.data() + program.code.size(), &pd, &hd))
    return false;
  program.max_point_depth = pd;
  program.max_hit_depth = hd;
  return true;
}

bool compute_object_stack_depths(Program& program) {
  uint32_t max_pd = 1, max_hd = 1;
  for (const SceneObject& o : program.objects) {
    if (o.begin >= o.end || o.end > program.object_code.size()) return false;
    uint32_t pd = 1, hd = 1;
    if (!stream_depths(program, program.object_code.data() + o.begin, program.object_code.data() + o.end, &pd, &hd))
      return false;
    max_pd = std::max(max_pd, pd);
    max_hd = std::max(max_hd, hd);
  }
  program.max_object_point_depth = max_pd;
  program.max_object_hit_depth = max_hd;
  return true;
}

Sample evaluate_distance(const Program& program, glm::vec3 point, EvalPath path) {
  Sample s{0.0f, 0};
  evaluate_distances(program, &point, 1, &s.distance, &s.id, 1, nullptr, path);
  return s;
}

void evaluate_distances(const Program& program, const glm::vec3* points, size_t count,
                        float* distances, uint32_t* ids, unsigned threads, int32_t* leaves,
                        EvalPath path) {
  if (count == 0) return;
  path = choose_path(program, path);
  if (threads == 0) threads = std::max(1u, std::thread::hardware_concurrency());
  constexpr size_t kMinPerThread = 4096;
  threads = unsigned(std::min<size_t>(threads, (count + kMinPerThread - 1) / kMinPerThread));
  if (threads <= 1) {
    evaluate_range(program, points, count, distances, ids, leaves, path);
    return;
  }
  // Split on block boundaries so every thread but the last gets whole blocks.
  const size_t blocks = (count + kBlock - 1) / kBlock;
  const size_t per = (blocks + threads - 1) / threads * kBlock;
  std::vector<std::thread> workers;
  for (unsigned t = 1; t < threads; ++t) {
    const size_t start = per * t;
    if (start >= count) break;
    const size_t n = std::min(per, count - start);
    workers.emplace_back(evaluate_range, std::cref(program), points + start, n,
                         distances + start, ids ? ids + start : nullptr,
                         leaves ? leaves + start : nullptr, path);
  }
  evaluate_range(program, points, std::min(per, count), distances, ids, leaves, path);
  for (std::thread& w : workers) w.join();
}

}  // namespace dfm::sdf
