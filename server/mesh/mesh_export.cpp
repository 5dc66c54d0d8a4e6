// export_mesh: CGAL Mesh_3 Delaunay refinement (§5.11.2) or dual contouring, then the
// quality report. Where the thesis answered the mesher's queries from a trilinear look-up
// table sliced out of the GPU (fast, but only as exact as the table), the oracle here is
// the CPU evaluator itself: the same math as the shader (DESIGN.md), exact everywhere.
#include "mesh/mesh_export.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <unordered_map>
#include <vector>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Labeled_mesh_domain_3.h>
#include <CGAL/Mesh_complex_3_in_triangulation_3.h>
#include <CGAL/Mesh_criteria_3.h>
#include <CGAL/Mesh_triangulation_3.h>
#include <CGAL/make_mesh_3.h>

#include "mesh/clipped_field.h"
#include "mesh/dual_contouring.h"

namespace dfm::mesh {
namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using BaseDomain = CGAL::Labeled_mesh_domain_3<K>;
using Point3 = K::Point_3;

// Mesh_3 starts from points on the surface that the domain supplies; the stock
// Labeled_mesh_domain_3 shoots random rays from the box's centre, which misses objects
// that no ray happens to hit (small ones, ones far from the centre) — and Delaunay
// refinement never discovers a component it was not seeded with. This domain supplies
// seeds found on every component instead (Fig. 5.25). make_mesh_3 is a template over
// the domain type, so hiding the base's construct_initial_points_object is enough.
class SeededDomain : public BaseDomain {
 public:
  using Seed = std::pair<Point3, BaseDomain::Index>;

  SeededDomain(BaseDomain base, std::vector<Seed> seeds)
      : BaseDomain(std::move(base)), seeds_(std::move(seeds)) {}

  struct Construct_initial_points {
    const SeededDomain& domain;
    template <class OutputIterator>
    OutputIterator operator()(OutputIterator out, int /*n*/ = 0) const {
      for (const Seed& s : domain.seeds_) *out++ = s;
      return out;
    }
  };
  Construct_initial_points construct_initial_points_object() const { return {*this}; }

 private:
  std::vector<Seed> seeds_;
};

using Tr = CGAL::Mesh_triangulation_3<BaseDomain, CGAL::Default, CGAL::Sequential_tag>::type;
using C3t3 = CGAL::Mesh_complex_3_in_triangulation_3<Tr>;
using Criteria = CGAL::Mesh_criteria_3<Tr>;

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

Status cancelled_status() { return Status::precondition("export cancelled"); }

bool finite(glm::vec3 v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

Status check_options(const ExportOptions& o) {
  if (!finite(o.box_min) || !finite(o.box_max)) return Status::invalid("export: the box must be finite");
  for (int a = 0; a < 3; ++a) {
    if (!(o.box_min[a] < o.box_max[a])) {
      return Status::invalid("export: box_min must be below box_max on every axis (axis " +
                             std::to_string(a) + ": " + std::to_string(o.box_min[a]) +
                             " vs " + std::to_string(o.box_max[a]) + ")");
    }
  }
  if (o.mode == ExportMode::kDelaunay) {
    if (!(o.facet_angle > 0.0 && o.facet_angle <= 30.0)) {
      return Status::invalid("export: facet_angle must be in (0, 30] degrees (Delaunay refinement "
                             "is only guaranteed to terminate up to 30), got " +
                             std::to_string(o.facet_angle));
    }
    if (!(o.facet_size >= 0.0) || !std::isfinite(o.facet_size)) {
      return Status::invalid("export: facet_size must be >= 0 (0 = automatic), got " + std::to_string(o.facet_size));
    }
    if (!(o.facet_distance >= 0.0) || !std::isfinite(o.facet_distance)) {
      return Status::invalid("export: facet_distance must be >= 0 (0 = automatic), got " +
                             std::to_string(o.facet_distance));
    }
  } else if (o.preview_resolution < 8 || o.preview_resolution > 512) {
    return Status::invalid("export: preview_resolution must be in [8, 512], got " +
                           std::to_string(o.preview_resolution));
  }
  return {};
}

// -- seeding: an inside point of every component of the sampled field --

struct SeedGrid {
  glm::ivec3 size;
  glm::vec3 origin;
  float spacing;
  std::vector<float> d;
  size_t index(int x, int y, int z) const { return (size_t(z) * size.y + y) * size.x + x; }
  glm::vec3 position(int x, int y, int z) const { return origin + glm::vec3(x, y, z) * spacing; }
};

constexpr int kSeedResolution = 64;  // samples along the box's longest side

// One inside point per 6-connected component of inside samples (its deepest sample), plus
// inside points of objects too small to contain a sample: a sample that is a local
// minimum of the field with no inside neighbour, yet closer to a surface than half a
// cell's diagonal, has a surface in its cell; descending the field from it finds the
// object's interior. (With a bound rather than an exact distance the descent still moves
// toward the surface, only in more steps; after 32 it gives up.)
std::vector<glm::vec3> inside_points(const ClippedField& field, const SeedGrid& g) {
  std::vector<glm::vec3> out;
  const glm::ivec3 n = g.size;
  std::vector<int32_t> label(g.d.size(), -1);
  std::vector<size_t> stack;
  const int nb6[6][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  for (int z = 0; z < n.z; ++z)
    for (int y = 0; y < n.y; ++y)
      for (int x = 0; x < n.x; ++x) {
        const size_t i = g.index(x, y, z);
        if (g.d[i] >= 0.0f || label[i] >= 0) continue;
        const int32_t id = int32_t(out.size());
        size_t deepest = i;
        label[i] = id;
        stack.assign(1, i);
        while (!stack.empty()) {
          const size_t j = stack.back();
          stack.pop_back();
          if (g.d[j] < g.d[deepest]) deepest = j;
          const int jx = int(j % n.x), jy = int((j / n.x) % n.y), jz = int(j / (size_t(n.x) * n.y));
          for (const auto& o : nb6) {
            const int qx = jx + o[0], qy = jy + o[1], qz = jz + o[2];
            if (qx < 0 || qy < 0 || qz < 0 || qx >= n.x || qy >= n.y || qz >= n.z) continue;
            const size_t q = g.index(qx, qy, qz);
            if (g.d[q] < 0.0f && label[q] < 0) {
              label[q] = id;
              stack.push_back(q);
            }
          }
        }
        const int dx = int(deepest % n.x), dy = int((deepest / n.x) % n.y),
                  dz = int(deepest / (size_t(n.x) * n.y));
        out.push_back(g.position(dx, dy, dz));
      }

  const float reach = 0.5f * std::sqrt(3.0f) * g.spacing * 1.01f;
  for (int z = 1; z + 1 < n.z; ++z)
    for (int y = 1; y + 1 < n.y; ++y)
      for (int x = 1; x + 1 < n.x; ++x) {
        const size_t i = g.index(x, y, z);
        const float di = g.d[i];
        if (di < 0.0f || di >= reach) continue;
        bool minimum = true;
        for (int oz = -1; oz <= 1 && minimum; ++oz)
          for (int oy = -1; oy <= 1 && minimum; ++oy)
            for (int ox = -1; ox <= 1 && minimum; ++ox) {
              if (ox == 0 && oy == 0 && oz == 0) continue;
              const size_t q = g.index(x + ox, y + oy, z + oz);
              // Ties go to the lower index, so a plateau yields one candidate.
              if (g.d[q] < di || (g.d[q] == di && q < i)) minimum = false;
            }
        if (!minimum) continue;
        glm::vec3 p = g.position(x, y, z);
        float f = di;
        const float e = g.spacing / 64.0f;
        for (int it = 0; it < 32 && f >= 0.0f; ++it) {
          const glm::vec3 grad(field(p + glm::vec3(e, 0, 0)) - field(p - glm::vec3(e, 0, 0)),
                               field(p + glm::vec3(0, e, 0)) - field(p - glm::vec3(0, e, 0)),
                               field(p + glm::vec3(0, 0, e)) - field(p - glm::vec3(0, 0, e)));
          const float len = glm::length(grad);
          if (!(len > 0.0f)) break;
          p -= (f + g.spacing / 256.0f) * grad / len;
          f = field(p);
        }
        if (f < 0.0f) out.push_back(p);
      }
  return out;
}

// Surface points around an inside point: march along 14 directions (axes and diagonals)
// in steps of the field's value (never past a surface for a distance bound, §4.2), and
// at the first outside point let the domain bisect the last step. The crossing found is
// on the component the march started in.
void surface_seeds(const ClippedField& field, const SeededDomain& domain, glm::vec3 start, float min_step,
                   float max_length, std::vector<SeededDomain::Seed>& seeds) {
  static const float kDirs[14][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1},
                                     {0, 0, -1}, {1, 1, 1}, {1, 1, -1}, {1, -1, 1}, {1, -1, -1},
                                     {-1, 1, 1}, {-1, 1, -1}, {-1, -1, 1}, {-1, -1, -1}};
  const auto intersect = domain.construct_intersection_object();
  for (const auto& dv : kDirs) {
    const glm::vec3 u = glm::normalize(glm::vec3(dv[0], dv[1], dv[2]));
    glm::vec3 prev = start, p = start;
    float f = field(p);
    float travelled = 0.0f;
    while (f < 0.0f && travelled <= max_length) {
      const float step = std::max(-f, min_step);
      prev = p;
      p += step * u;
      travelled += step;
      f = field(p);
    }
    if (f < 0.0f) continue;
    const auto hit = intersect(K::Segment_3(Point3(prev.x, prev.y, prev.z), Point3(p.x, p.y, p.z)));
    if (std::get<2>(hit) != 2) continue;  // no crossing after all (dimension 2 = surface)
    seeds.emplace_back(std::get<0>(hit), std::get<1>(hit));
  }
}

// Drops seeds closer than `spacing` to an earlier one: initial points are kept as mesh
// vertices, and a cluster of them would force needlessly small facets around it.
std::vector<SeededDomain::Seed> thin_out(const std::vector<SeededDomain::Seed>& seeds, double spacing) {
  std::vector<SeededDomain::Seed> kept;
  std::unordered_map<uint64_t, std::vector<size_t>> buckets;
  auto cell = [&](double v) { return int64_t(std::floor(v / spacing)); };
  auto key = [](int64_t x, int64_t y, int64_t z) {
    return (uint64_t(x) * 73856093u) ^ (uint64_t(y) * 19349663u) ^ (uint64_t(z) * 83492791u);
  };
  for (const auto& s : seeds) {
    const Point3& p = s.first;
    const int64_t cx = cell(p.x()), cy = cell(p.y()), cz = cell(p.z());
    bool near = false;
    for (int64_t z = cz - 1; z <= cz + 1 && !near; ++z)
      for (int64_t y = cy - 1; y <= cy + 1 && !near; ++y)
        for (int64_t x = cx - 1; x <= cx + 1 && !near; ++x) {
          auto it = buckets.find(key(x, y, z));
          if (it == buckets.end()) continue;
          for (size_t k : it->second) {
            if (CGAL::squared_distance(kept[k].first, p) < spacing * spacing) { near = true; break; }
          }
        }
    if (near) continue;
    buckets[key(cx, cy, cz)].push_back(kept.size());
    kept.push_back(s);
  }
  return kept;
}

// Boundary facets of the complex, oriented outward. Same rule as CGAL's
// facets_in_complex_3_to_triangle_soup for one subdomain: the facet opposite vertex s of
// a cell, listed as vertices s+1, s+2, s+3 (mod 4), faces into the cell for odd s.
TriangleMesh boundary_mesh(const C3t3& c3t3) {
  TriangleMesh mesh;
  std::unordered_map<const void*, uint32_t> index;
  for (auto fit = c3t3.facets_in_complex_begin(); fit != c3t3.facets_in_complex_end(); ++fit) {
    const Tr::Cell_handle c = fit->first;
    const int s = fit->second;
    const bool cell_inside = c3t3.is_in_complex(c);
    uint32_t v[3];
    for (int k = 0; k < 3; ++k) {
      const Tr::Vertex_handle vh = c->vertex((s + 1 + k) & 3);
      auto [it, inserted] = index.emplace(&*vh, uint32_t(mesh.vertices.size()));
      if (inserted) {
        const auto& p = vh->point().point();
        mesh.vertices.emplace_back(float(p.x()), float(p.y()), float(p.z()));
      }
      v[k] = it->second;
    }
    if (cell_inside == (s % 2 == 1)) std::swap(v[0], v[1]);
    mesh.faces.emplace_back(v[0], v[1], v[2]);
  }
  return mesh;
}

Result<TriangleMesh> delaunay_export(const ClippedField& field, const ExportOptions& o,
                                     const std::function<void(float, const char*)>& report,
                                     const std::atomic<bool>* cancel) {
  const glm::vec3 ext = o.box_max - o.box_min;
  const double diag = glm::length(glm::dvec3(ext));
  const double facet_size = o.facet_size > 0.0 ? o.facet_size : diag / 50.0;
  const double facet_distance = o.facet_distance > 0.0 ? o.facet_distance : diag / 1000.0;

  // Sampling: the coarse grid that finds the components.
  report(0.0f, "sampling");
  SeedGrid grid;
  grid.spacing = std::max({ext.x, ext.y, ext.z}) / float(kSeedResolution);
  grid.origin = o.box_min;
  for (int a = 0; a < 3; ++a) grid.size[a] = std::max(2, int(std::ceil(ext[a] / grid.spacing - 1e-4f)) + 1);
  {
    std::vector<glm::vec3> pts;
    pts.reserve(size_t(grid.size.x) * grid.size.y * grid.size.z);
    for (int z = 0; z < grid.size.z; ++z)
      for (int y = 0; y < grid.size.y; ++y)
        for (int x = 0; x < grid.size.x; ++x) pts.push_back(grid.position(x, y, z));
    grid.d = field.evaluate(pts);
  }
  if (cancelled(cancel)) return cancelled_status();

  // The oracle. Mesh_3 is sequential here, so it runs on this thread and may report
  // progress. The implicit domain labels points by its sign (< 0: subdomain 1, inside).
  std::atomic<bool> stop{false};
  size_t calls = 0;
  // Rough size of the job for the progress bar: surface area over facet area, estimated
  // from the seed grid's sign changes, times ~60 oracle calls per vertex.
  size_t crossings = 0;
  for (int z = 0; z + 1 < grid.size.z; ++z)
    for (int y = 0; y + 1 < grid.size.y; ++y)
      for (int x = 0; x + 1 < grid.size.x; ++x) {
        const bool in = grid.d[grid.index(x, y, z)] < 0.0f;
        crossings += (grid.d[grid.index(x + 1, y, z)] < 0.0f) != in;
        crossings += (grid.d[grid.index(x, y + 1, z)] < 0.0f) != in;
        crossings += (grid.d[grid.index(x, y, z + 1)] < 0.0f) != in;
      }
  const double area = double(crossings) * grid.spacing * grid.spacing / 1.5;
  const double expected_calls = std::max(1e4, 60.0 * 2.0 * area / (facet_size * facet_size));
  auto oracle = [&](const Point3& p) -> double {
    if (stop.load(std::memory_order_relaxed)) return 1.0;
    if ((++calls & 4095) == 0) {
      if (cancelled(cancel)) {
        stop.store(true);  // Mesh_3 polls this between refinement steps
        return 1.0;
      }
      report(float(0.1 + 0.8 * (1.0 - std::exp(-double(calls) / expected_calls))), "meshing");
    }
    return field(glm::vec3(float(p.x()), float(p.y()), float(p.z())));
  };
  const K::Iso_cuboid_3 box(Point3(o.box_min.x, o.box_min.y, o.box_min.z),
                            Point3(o.box_max.x, o.box_max.y, o.box_max.z));
  // Bisection stops at 1e-6 of the diagonal (CGAL's default 1e-3 would put vertices up
  // to 0.05% of the diagonal off the surface, a visible share of facet_distance).
  BaseDomain base = BaseDomain::create_implicit_mesh_domain(
      oracle, box, CGAL::parameters::relative_error_bound = 1e-6);
  SeededDomain probe(base, {});
  std::vector<SeededDomain::Seed> seeds, around;
  for (const glm::vec3& p : inside_points(field, grid)) {
    if (cancelled(cancel)) return cancelled_status();
    around.clear();
    surface_seeds(field, probe, p, grid.spacing / 16.0f, float(diag), around);
    if (around.empty()) continue;
    // Thinned per component, and never below a third of the component's own size: an
    // object smaller than a facet still needs its 14 seeds, or Mesh_3 gets one vertex
    // on it, no Voronoi edge crossing it, and drops it.
    CGAL::Bbox_3 extent;
    for (const auto& s : around) extent += s.first.bbox();
    const double size = std::sqrt(CGAL::square(extent.xmax() - extent.xmin()) +
                                  CGAL::square(extent.ymax() - extent.ymin()) +
                                  CGAL::square(extent.zmax() - extent.zmin()));
    for (const auto& s : thin_out(around, std::min(0.5 * facet_size, size / 3.0))) seeds.push_back(s);
  }
  if (seeds.empty()) return Status::precondition("export: the field has no surface inside the box");
  report(0.1f, "meshing");

  const SeededDomain domain(std::move(base), std::move(seeds));
  const Criteria criteria(CGAL::parameters::facet_angle = o.facet_angle,
                          CGAL::parameters::facet_size = facet_size,
                          CGAL::parameters::facet_distance = facet_distance);
  CGAL::parameters::internal::Mesh_3_options options;
  options.pointer_to_stop_atomic_boolean = &stop;
  TriangleMesh mesh;
  try {
    const C3t3 c3t3 = CGAL::make_mesh_3<C3t3>(domain, criteria, CGAL::parameters::manifold(),
                                              CGAL::parameters::no_perturb(),
                                              CGAL::parameters::no_exude(), options);
    if (stop.load() || cancelled(cancel)) return cancelled_status();
    mesh = boundary_mesh(c3t3);
  } catch (const std::exception& e) {
    // CGAL reports violated preconditions by exceptions; none may leave this layer.
    return Status::precondition(std::string("export: CGAL's mesher failed: ") + e.what());
  }
  if (mesh.faces.empty()) return Status::precondition("export: the mesher produced no surface facets");
  return mesh;
}

}  // namespace

Result<ExportResult> export_mesh(const sdf::Program& program, const ExportOptions& options,
                                 const ProgressFn& progress, const std::atomic<bool>* cancel) {
  const auto t0 = std::chrono::steady_clock::now();
  if (Status s = check_options(options); !s.ok()) return s;
  if (!program_is_valid(program)) return Status::invalid("export: the program is malformed");
  float last = 0.0f;
  auto report = [&](float f, const char* stage) {
    last = std::max(last, f);  // the contract says non-decreasing
    if (progress) progress(last, stage);
  };
  const ClippedField field(program, options.box_min, options.box_max);

  Result<TriangleMesh> mesh = [&]() -> Result<TriangleMesh> {
    if (options.mode == ExportMode::kDelaunay) return delaunay_export(field, options, report, cancel);
    const DualContourGrid grid = dual_contour_grid(options.box_min, options.box_max, options.preview_resolution);
    report(0.0f, "sampling");
    return dual_contour(field, grid, [&](float f) { report(0.9f * f, f < 0.6f ? "sampling" : "meshing"); },
                        cancel);
  }();
  if (!mesh.ok()) return mesh.status();
  if (cancelled(cancel)) return cancelled_status();

  report(0.9f, "checking");
  ExportResult result;
  result.report = quality_report(mesh.value(), program, options.box_min, options.box_max);
  result.mesh = std::move(mesh.value());
  result.report.seconds = seconds_since(t0);
  report(1.0f, "checking");
  return result;
}

}  // namespace dfm::mesh
