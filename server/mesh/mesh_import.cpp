// grid_from_mesh. The cost is one exact closest-point query per sample (the AABB tree,
// started from the neighbouring sample's nearest face, which bounds the search tightly)
// and far fewer winding numbers: a sign is computed once for a whole block of samples
// when the block lies well inside a ball free of surface (see sign_block), so winding
// numbers are only evaluated sample by sample in a thin band around the surface.
#include "mesh/mesh_import.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <limits>
#include <mutex>
#include <thread>
#include <vector>

#include "mesh/mesh_query.h"

namespace dfm::mesh {
namespace {

constexpr int kSlab = 8;  // z-slices per work item (and the sign blocks' edge)

struct Job {
  const MeshQuery& query;
  sdf::DistanceGrid& grid;
  const std::atomic<bool>* cancel;
  std::atomic<int> next_slab{0};
  std::atomic<int> slabs_done{0};
  std::atomic<bool> stop{false};
  int slabs = 0;

  glm::dvec3 position(int x, int y, int z) const {
    return glm::dvec3(grid.origin) + glm::dvec3(x, y, z) * double(grid.spacing);
  }

  // Unsigned distances of slices [z0, z1), row by row, each query hinted with its
  // neighbour's nearest face.
  void distances(int z0, int z1) {
    const glm::ivec3 n = grid.size;
    MeshQuery::Hint row_start;
    for (int z = z0; z < z1; ++z) {
      for (int y = 0; y < n.y; ++y) {
        if (cancelled(cancel) || stop.load(std::memory_order_relaxed)) {
          stop.store(true);
          return;
        }
        MeshQuery::Hint hint = row_start;
        for (int x = 0; x < n.x; ++x) {
          grid.values[grid.index(x, y, z)] = float(query.distance(position(x, y, z), &hint));
          if (x == 0) row_start = hint;
        }
      }
    }
  }

  // Signs the samples of the block [lo, hi) (inclusive lo, exclusive hi, per axis).
  // The generalized winding number w is harmonic away from the mesh, so in the ball of
  // radius R = d(c) around a sample c (d = distance to the mesh) it cannot jump. If
  // moreover 0 <= w <= 1 there (or -1 <= w <= 0 for a mesh oriented inward) — true for
  // closed meshes, and for the open meshes one imports in practice — Harnack's
  // inequality bounds w at distance r <= R/2 from c by w(c) R (R + r) / (R - r)^2 <=
  // 6 w(c), and 1 - w likewise; so when every sample of the block is within R/2 of c
  // and |w(c)| < 1/12 (or > 11/12), all of them are outside (inside). The thresholds
  // leave room for the fast winding number's error. Otherwise the block is split.
  void sign_block(glm::ivec3 lo, glm::ivec3 hi) {
    const glm::ivec3 ext = hi - lo;
    const glm::ivec3 c = lo + ext / 2;
    const size_t ci = grid.index(c.x, c.y, c.z);
    const float dc = grid.values[ci];
    if (ext.x * ext.y * ext.z == 1) {
      if (std::fabs(query.winding_number(position(c.x, c.y, c.z))) > 0.5) grid.values[ci] = -dc;
      return;
    }
    const glm::ivec3 far = glm::max(c - lo, hi - 1 - c);
    const double r = glm::length(glm::dvec3(far)) * grid.spacing;
    if (r <= 0.5 * double(dc)) {
      constexpr double kOutside = 1.0 / 12.0 - MeshQuery::kWindingError;
      const double w = std::fabs(query.winding_number(position(c.x, c.y, c.z)));
      if (w < kOutside) return;
      if (w > 1.0 - kOutside) {
        for (int z = lo.z; z < hi.z; ++z)
          for (int y = lo.y; y < hi.y; ++y)
            for (int x = lo.x; x < hi.x; ++x) grid.values[grid.index(x, y, z)] *= -1.0f;
        return;
      }
    }
    const int axis = ext.x >= ext.y && ext.x >= ext.z ? 0 : (ext.y >= ext.z ? 1 : 2);
    glm::ivec3 mid_hi = hi, mid_lo = lo;
    mid_hi[axis] = lo[axis] + ext[axis] / 2;
    mid_lo[axis] = mid_hi[axis];
    sign_block(lo, mid_hi);
    sign_block(mid_lo, hi);
  }

  void work() {
    const glm::ivec3 n = grid.size;
    for (;;) {
      const int s = next_slab.fetch_add(1);
      if (s >= slabs || stop.load()) return;
      const int z0 = s * kSlab, z1 = std::min(n.z, z0 + kSlab);
      distances(z0, z1);
      if (stop.load()) return;
      for (int y0 = 0; y0 < n.y; y0 += kSlab) {
        for (int x0 = 0; x0 < n.x; x0 += kSlab) {
          if (cancelled(cancel)) { stop.store(true); return; }  // a block: at most ~2 ms
          sign_block({x0, y0, z0}, {std::min(n.x, x0 + kSlab), std::min(n.y, y0 + kSlab), z1});
        }
      }
      slabs_done.fetch_add(1);
    }
  }
};

}  // namespace

Result<sdf::DistanceGrid> grid_from_mesh(const TriangleMesh& mesh, const ImportOptions& options,
                                         const ProgressFn& progress, const std::atomic<bool>* cancel) {
  if (options.resolution < 8 || options.resolution > 512) {
    return Status::invalid("import: resolution must be in [8, 512], got " + std::to_string(options.resolution));
  }
  if (!(options.margin_fraction >= 0.0f && options.margin_fraction <= 10.0f)) {
    return Status::invalid("import: margin_fraction must be in [0, 10], got " +
                           std::to_string(options.margin_fraction));
  }
  Result<MeshQuery> built = MeshQuery::build(mesh);
  if (!built.ok()) return built.status();
  const MeshQuery& query = built.value();

  glm::vec3 lo(std::numeric_limits<float>::max()), hi(-std::numeric_limits<float>::max());
  for (const glm::uvec3& f : mesh.faces) {
    for (int k = 0; k < 3; ++k) {
      lo = glm::min(lo, mesh.vertices[f[k]]);
      hi = glm::max(hi, mesh.vertices[f[k]]);
    }
  }
  const glm::vec3 ext = hi - lo;
  const float longest = std::max({ext.x, ext.y, ext.z});
  const float margin = options.margin_fraction * longest;
  sdf::DistanceGrid grid;
  grid.origin = lo - glm::vec3(margin);
  const glm::vec3 padded = ext + glm::vec3(2.0f * margin);
  grid.spacing = (longest + 2.0f * margin) / float(options.resolution - 1);
  if (!(grid.spacing > 0.0f) || !std::isfinite(grid.spacing)) {
    return Status::invalid("import: the mesh's bounding box is degenerate");
  }
  for (int a = 0; a < 3; ++a) {
    grid.size[a] = std::clamp(int(std::ceil(padded[a] / grid.spacing - 1e-4f)) + 1, 2, options.resolution);
  }
  // Zero-filled up front (DistanceGrid owns a std::vector): the one step that does not
  // poll the cancel flag, a 64 MiB memory fill at 256^3.
  grid.values.assign(size_t(grid.size.x) * grid.size.y * grid.size.z, 0.0f);
  if (cancelled(cancel)) return Status::precondition("import cancelled");

  Job job{query, grid, cancel};
  job.slabs = (grid.size.z + kSlab - 1) / kSlab;
  const unsigned threads = std::max(1u, options.threads ? options.threads : std::thread::hardware_concurrency());
  std::vector<std::thread> workers;
  std::mutex m;
  std::condition_variable cv;
  std::atomic<unsigned> running{threads};
  for (unsigned t = 0; t < threads; ++t) {
    workers.emplace_back([&] {
      job.work();
      if (running.fetch_sub(1) == 1) {
        std::lock_guard<std::mutex> lock(m);
        cv.notify_all();
      }
    });
  }
  // This thread reports progress and watches the cancel flag while the workers run.
  while (running.load() > 0) {
    {
      std::unique_lock<std::mutex> lock(m);
      cv.wait_for(lock, std::chrono::milliseconds(20), [&] { return running.load() == 0; });
    }
    if (progress) progress(float(job.slabs_done.load()) / float(job.slabs), "importing");
  }
  for (std::thread& w : workers) w.join();
  if (job.stop.load() || cancelled(cancel)) return Status::precondition("import cancelled");
  if (progress) progress(1.0f, "importing");
  return grid;
}

// -- placement (ImportMeshRequest fit and scale) ---------------------------------------

namespace {

constexpr float kMinPlacement = 1.0e-4f, kMaxPlacement = 1.0e4f;

template <typename V>
auto largest(V v) { return std::max(v.x, std::max(v.y, v.z)); }

// The uniform factor and the offset (applied after scaling) of a placement for an object
// whose box is [lo, hi] (unscaled).
void placement_map(const Placement& p, glm::vec3 lo, glm::vec3 hi, float* factor, glm::vec3* offset) {
  *offset = glm::vec3(0.0f);
  if (p.fit > 0.0f) {
    *factor = p.fit / largest(hi - lo);
    const glm::vec3 lo_s = lo * *factor, hi_s = hi * *factor;
    *offset = glm::vec3(-0.5f * (lo_s.x + hi_s.x), -lo_s.y, -0.5f * (lo_s.z + hi_s.z));
  } else {
    *factor = p.scale > 0.0f ? p.scale : 1.0f;
  }
}

}  // namespace

Status check_placement(const Placement& p) {
  if (p.fit != 0.0f && p.scale != 0.0f) {
    return Status::invalid("import: give fit or scale, not both (fit sets the size, scale multiplies it)");
  }
  auto in_range = [](float v) { return v == 0.0f || (std::isfinite(v) && v >= kMinPlacement && v <= kMaxPlacement); };
  if (!in_range(p.fit)) return Status::invalid("import: fit must be in [1e-4, 1e4] world units (0: no fit)");
  if (!in_range(p.scale)) return Status::invalid("import: scale must be in [1e-4, 1e4] (0: the file's units)");
  return Status();
}

Status place_mesh(TriangleMesh* mesh, const Placement& p) {
  if (Status st = check_placement(p); !st.ok()) return st;
  if (p.fit == 0.0f && p.scale == 0.0f) return Status();
  glm::vec3 lo(std::numeric_limits<float>::max()), hi(-std::numeric_limits<float>::max());
  for (const glm::uvec3& f : mesh->faces)
    for (int k = 0; k < 3; ++k) {
      if (f[k] >= mesh->vertices.size()) return Status::invalid("import: a face names a vertex the mesh does not have");
      lo = glm::min(lo, mesh->vertices[f[k]]);
      hi = glm::max(hi, mesh->vertices[f[k]]);
    }
  if (mesh->faces.empty() || !(largest(hi - lo) > 0.0f)) {
    return Status::invalid("import: the mesh has no extent to fit");
  }
  float factor = 1.0f;
  glm::vec3 offset(0.0f);
  placement_map(p, lo, hi, &factor, &offset);
  for (glm::vec3& v : mesh->vertices) v = v * factor + offset;
  return Status();
}

Status place_grid(sdf::DistanceGrid* grid, const Placement& p) {
  if (Status st = check_placement(p); !st.ok()) return st;
  if (p.fit == 0.0f && p.scale == 0.0f) return Status();
  glm::vec3 lo = grid->box_min(), hi = grid->box_max();
  if (p.fit > 0.0f) {
    glm::ivec3 a(std::numeric_limits<int>::max()), b(-1);
    for (int z = 0; z < grid->size.z; ++z)
      for (int y = 0; y < grid->size.y; ++y)
        for (int x = 0; x < grid->size.x; ++x)
          if (grid->at(x, y, z) <= 0.0f) {
            a = glm::min(a, glm::ivec3(x, y, z));
            b = glm::max(b, glm::ivec3(x, y, z));
          }
    if (b.x >= 0 && largest(b - a) > 0) {
      lo = grid->origin + glm::vec3(a) * grid->spacing;
      hi = grid->origin + glm::vec3(b) * grid->spacing;
    }
  }
  float factor = 1.0f;
  glm::vec3 offset(0.0f);
  placement_map(p, lo, hi, &factor, &offset);
  grid->origin = grid->origin * factor + offset;
  grid->spacing *= factor;
  for (float& v : grid->values) v *= factor;
  return Status();
}

}  // namespace dfm::mesh
