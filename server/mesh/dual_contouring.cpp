#include "mesh/dual_contouring.h"

#include <algorithm>
#include <array>
#include <cstdint>
#include <cmath>
#include <memory>
#include <unordered_map>
#include <vector>

#include "mesh/progress.h"

namespace dfm::mesh {
namespace {

// A sign change of the field along one grid edge.
struct Crossing {
  size_t sample;      // the edge's lower sample (linear index)
  int axis;           // 0, 1, 2: the edge runs from `sample` along +axis
  bool inside_first;  // field < 0 at the lower sample
  glm::vec3 lo, hi;   // bracket: lo inside, hi outside (bisected)
  float f_lo = 0.0f, f_hi = 0.0f;
  glm::vec3 point{0.0f};
  glm::vec3 normal{0.0f};
};

// Sums of the quadric error function of one cell: sum (n.(x - p))^2 over its crossings
// is x^T AtA x - 2 x^T Atb + const; the mass point regularizes the solve.
struct Qef {
  double ata[6] = {0, 0, 0, 0, 0, 0};  // xx, xy, xz, yy, yz, zz
  glm::dvec3 atb{0.0};
  glm::dvec3 mass{0.0};
  int count = 0;
  void add(const glm::vec3& p, const glm::vec3& n) {
    const glm::dvec3 dn(n), dp(p);
    ata[0] += dn.x * dn.x; ata[1] += dn.x * dn.y; ata[2] += dn.x * dn.z;
    ata[3] += dn.y * dn.y; ata[4] += dn.y * dn.z; ata[5] += dn.z * dn.z;
    atb += dn * glm::dot(dn, dp);
    mass += dp;
    ++count;
  }
};

// Eigen-decomposition of a symmetric 3x3 matrix by cyclic Jacobi rotations; columns of
// v are the eigenvectors of the eigenvalues in w.
void symmetric_eigen(double a[3][3], double w[3], double v[3][3]) {
  for (int i = 0; i < 3; ++i) for (int j = 0; j < 3; ++j) v[i][j] = i == j ? 1.0 : 0.0;
  for (int sweep = 0; sweep < 32; ++sweep) {
    const double off = a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2];
    if (off < 1e-30) break;
    for (int p = 0; p < 2; ++p) {
      for (int q = p + 1; q < 3; ++q) {
        if (std::fabs(a[p][q]) < 1e-300) continue;
        const double theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
        const double t = (theta >= 0 ? 1.0 : -1.0) / (std::fabs(theta) + std::sqrt(theta * theta + 1.0));
        const double c = 1.0 / std::sqrt(t * t + 1.0), s = t * c;
        for (int k = 0; k < 3; ++k) {  // a = J^T a J
          const double akp = a[k][p], akq = a[k][q];
          a[k][p] = c * akp - s * akq;
          a[k][q] = s * akp + c * akq;
        }
        for (int k = 0; k < 3; ++k) {
          const double apk = a[p][k], aqk = a[q][k];
          a[p][k] = c * apk - s * aqk;
          a[q][k] = s * apk + c * aqk;
        }
        for (int k = 0; k < 3; ++k) {
          const double vkp = v[k][p], vkq = v[k][q];
          v[k][p] = c * vkp - s * vkq;
          v[k][q] = s * vkp + c * vkq;
        }
      }
    }
  }
  for (int i = 0; i < 3; ++i) w[i] = a[i][i];
}

// The QEF minimizer nearest the mass point: pseudo-inverse with eigenvalues below 2% of
// the largest treated as zero (singular values below ~14%, close to the classic 0.1), so
// a flat patch fixes only the offset along its normal, two planes a line, three a point.
glm::dvec3 solve_qef(const Qef& q) {
  const glm::dvec3 c = q.mass / double(q.count);
  double a[3][3] = {{q.ata[0], q.ata[1], q.ata[2]}, {q.ata[1], q.ata[3], q.ata[4]}, {q.ata[2], q.ata[4], q.ata[5]}};
  // Right-hand side relative to the mass point: AtA y = Atb - AtA c.
  const glm::dvec3 ac(a[0][0] * c.x + a[0][1] * c.y + a[0][2] * c.z,
                      a[1][0] * c.x + a[1][1] * c.y + a[1][2] * c.z,
                      a[2][0] * c.x + a[2][1] * c.y + a[2][2] * c.z);
  const glm::dvec3 rhs = q.atb - ac;
  double w[3], v[3][3];
  symmetric_eigen(a, w, v);
  const double wmax = std::max({std::fabs(w[0]), std::fabs(w[1]), std::fabs(w[2])});
  glm::dvec3 y(0.0);
  for (int k = 0; k < 3; ++k) {
    if (!(std::fabs(w[k]) > 0.02 * wmax)) continue;
    const glm::dvec3 e(v[0][k], v[1][k], v[2][k]);
    y += e * (glm::dot(e, rhs) / w[k]);
  }
  return c + y;
}

// The QEF's minimizer within the cell [lo, hi] when the free minimizer lies outside it:
// projected gradient descent on the convex quadratic x^T A x - 2 b^T x, plus a small pull
// toward the mass point so the minimum is unique. Along a sharp edge whose line crosses
// the cell this finds a point of the line inside the cell, where clamping the free
// solution coordinate-wise would step off the line (and off the surface).
glm::dvec3 solve_qef_in_cell(const Qef& q, glm::dvec3 x, const glm::dvec3& lo, const glm::dvec3& hi) {
  const glm::dvec3 m = q.mass / double(q.count);
  const double trace = q.ata[0] + q.ata[3] + q.ata[5];
  const double reg = 1e-3 * trace;
  // The step 1 / L with L >= the largest eigenvalue of A + reg I (trace bounds it).
  const double step = 1.0 / (trace + reg);
  x = glm::clamp(x, lo, hi);
  for (int it = 0; it < 256; ++it) {
    const glm::dvec3 ax(q.ata[0] * x.x + q.ata[1] * x.y + q.ata[2] * x.z,
                        q.ata[1] * x.x + q.ata[3] * x.y + q.ata[4] * x.z,
                        q.ata[2] * x.x + q.ata[4] * x.y + q.ata[5] * x.z);
    const glm::dvec3 grad = ax - q.atb + reg * (x - m);
    const glm::dvec3 next = glm::clamp(x - step * grad, lo, hi);
    if (glm::dot(next - x, next - x) < 1e-24 * glm::dot(hi - lo, hi - lo)) break;
    x = next;
  }
  return x;
}

// -- one vertex per surface patch of a cell --
//
// Plain dual contouring gives each cell one vertex, which makes the mesh non-manifold
// wherever a cell holds two separate pieces of surface (near a turned box's corners, or
// two objects a cell apart). Here, as in Nielsen's dual marching cubes (2004), a cell
// gets one vertex per marching-cubes patch: its crossed edges are grouped by walking
// around its faces, and a face with four crossed edges (inside corners diagonal) is
// always resolved the same way — its inside corners kept apart — so the two cells
// sharing it agree on which edges are joined, every mesh edge has exactly two faces.
//
// Cell corners are numbered x + 2y + 4z (0/1 offsets); the 4 edges along axis a are
// numbered 4a + bu + 2bv, bu and bv being the offsets along (a+1)%3 and (a+2)%3.

struct PatchTable {
  int8_t patch[256][12];  // sign configuration (bit i: corner i inside) -> edge -> patch
  int8_t count[256];      // patches per configuration
};

int corner_index(const int b[3]) { return b[0] + 2 * b[1] + 4 * b[2]; }

// The two corners of cell edge e.
void edge_corners(int e, int& c0, int& c1) {
  const int a = e / 4, u = (a + 1) % 3, v = (a + 2) % 3;
  int b[3] = {0, 0, 0};
  b[u] = e & 1;
  b[v] = (e >> 1) & 1;
  c0 = corner_index(b);
  b[a] = 1;
  c1 = corner_index(b);
}

// The cell edge between corners that differ along one axis.
int edge_between(int c0, int c1) {
  const int diff = c0 ^ c1;
  const int a = diff == 1 ? 0 : (diff == 2 ? 1 : 2);
  const int lo = std::min(c0, c1);
  const int b[3] = {lo & 1, (lo >> 1) & 1, (lo >> 2) & 1};
  return 4 * a + b[(a + 1) % 3] + 2 * b[(a + 2) % 3];
}

PatchTable make_patch_table() {
  PatchTable t;
  for (int config = 0; config < 256; ++config) {
    auto inside = [&](int c) { return (config >> c) & 1; };
    int parent[12];
    for (int e = 0; e < 12; ++e) parent[e] = e;
    auto find = [&](int e) {
      while (parent[e] != e) e = parent[e];
      return e;
    };
    auto crossed = [&](int e) {
      int c0, c1;
      edge_corners(e, c0, c1);
      return inside(c0) != inside(c1);
    };
    for (int f = 0; f < 3; ++f) {
      for (int side = 0; side < 2; ++side) {
        // The face's corners in cyclic order.
        const int u = (f + 1) % 3, v = (f + 2) % 3;
        int ring[4];
        const int offs[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
        for (int k = 0; k < 4; ++k) {
          int b[3];
          b[f] = side;
          b[u] = offs[k][0];
          b[v] = offs[k][1];
          ring[k] = corner_index(b);
        }
        int edges[4], n = 0;
        for (int k = 0; k < 4; ++k) {
          const int e = edge_between(ring[k], ring[(k + 1) % 4]);
          if (crossed(e)) edges[n++] = e;
        }
        if (n == 2) {
          parent[find(edges[0])] = find(edges[1]);
        } else if (n == 4) {
          // Ambiguous: join the two edges at each inside corner.
          for (int k = 0; k < 4; ++k) {
            if (!inside(ring[k])) continue;
            const int before = edge_between(ring[(k + 3) % 4], ring[k]);
            const int after = edge_between(ring[k], ring[(k + 1) % 4]);
            parent[find(before)] = find(after);
          }
        }
      }
    }
    int label[12];
    int count = 0;
    for (int e = 0; e < 12; ++e) label[e] = -1;
    for (int e = 0; e < 12; ++e) {
      if (!crossed(e)) { t.patch[config][e] = -1; continue; }
      const int r = find(e);
      if (label[r] < 0) label[r] = count++;
      t.patch[config][e] = int8_t(label[r]);
    }
    t.count[config] = int8_t(count);
  }
  return t;
}

const PatchTable& patch_table() {
  static const PatchTable table = make_patch_table();
  return table;
}

Status cancelled_status() { return Status::precondition("export cancelled"); }

}  // namespace

DualContourGrid dual_contour_grid(glm::vec3 box_min, glm::vec3 box_max, int resolution) {
  const glm::vec3 ext = box_max - box_min;
  const float longest = std::max({ext.x, ext.y, ext.z});
  DualContourGrid g;
  g.spacing = longest / float(resolution - 1);
  g.origin = box_min;
  for (int a = 0; a < 3; ++a) {
    g.size[a] = std::max(2, int(std::ceil(ext[a] / g.spacing - 1e-4f)) + 1);
  }
  return g;
}

Result<TriangleMesh> dual_contour(const ClippedField& field, const DualContourGrid& grid,
                                  const std::function<void(float)>& progress,
                                  const std::atomic<bool>* cancel) {
  auto report = [&](float f) {
    if (progress) progress(f);
  };
  const glm::ivec3 n = grid.size;
  const float h = grid.spacing;
  const size_t sx = 1, sy = size_t(n.x), sz = size_t(n.x) * size_t(n.y);
  const size_t total = sz * size_t(n.z);
  auto position = [&](int x, int y, int z) { return grid.origin + glm::vec3(x, y, z) * h; };

  // 1. Samples, a slab of z-slices per batch so cancellation and progress stay live.
  // Not a zero-filled vector: touching hundreds of megabytes up front (512^3 samples are
  // 512 MiB) would delay the first cancellation check by as long as the filling takes.
  std::unique_ptr<float[]> d(new float[total]);
  {
    std::vector<glm::vec3> pts;
    const int slab = std::max(1, int(262144 / sz));
    for (int z0 = 0; z0 < n.z; z0 += slab) {
      if (cancelled(cancel)) return cancelled_status();
      const int z1 = std::min(n.z, z0 + slab);
      pts.clear();
      for (int z = z0; z < z1; ++z)
        for (int y = 0; y < n.y; ++y)
          for (int x = 0; x < n.x; ++x) pts.push_back(position(x, y, z));
      field.evaluate(pts.data(), pts.size(), d.get() + size_t(z0) * sz);
      report(0.6f * float(z1) / float(n.z));
    }
  }

  // 2. Crossed edges. Only edges all of whose four neighbouring cells exist can carry a
  // quad; the clipped field is >= 0 on the grid's outer faces, so others never cross.
  std::vector<Crossing> crossings;
  const size_t stride[3] = {sx, sy, sz};
  for (int z = 0; z < n.z; ++z) {
    if (cancelled(cancel)) return cancelled_status();
    for (int y = 0; y < n.y; ++y) {
      for (int x = 0; x < n.x; ++x) {
        const size_t i = x * sx + y * sy + z * sz;
        const int c[3] = {x, y, z};
        for (int a = 0; a < 3; ++a) {
          if (c[a] + 1 >= n[a]) continue;
          const size_t j = i + stride[a];
          const bool in_i = d[i] < 0.0f, in_j = d[j] < 0.0f;
          if (in_i == in_j) continue;
          const int u = (a + 1) % 3, v = (a + 2) % 3;
          if (c[u] == 0 || c[v] == 0 || c[u] + 1 >= n[u] || c[v] + 1 >= n[v]) continue;
          Crossing k;
          k.sample = i;
          k.axis = a;
          k.inside_first = in_i;
          glm::vec3 pi = position(x, y, z), pj = pi;
          pj[a] += h;
          k.lo = in_i ? pi : pj;
          k.hi = in_i ? pj : pi;
          k.f_lo = in_i ? d[i] : d[j];
          k.f_hi = in_i ? d[j] : d[i];
          crossings.push_back(k);
        }
      }
    }
  }
  if (crossings.empty()) return Status::precondition("export: the field has no surface inside the box");

  // 3. Where exactly each edge crosses: bisection on the field itself (batched), then
  // linear interpolation in the last 1/256 of the edge. Interpolating the samples alone
  // would be off wherever the field bends inside a cell, as it does near edges.
  std::vector<glm::vec3> pts(crossings.size());
  std::vector<float> f(crossings.size());
  for (int iter = 0; iter < 8; ++iter) {
    if (cancelled(cancel)) return cancelled_status();
    for (size_t k = 0; k < crossings.size(); ++k) pts[k] = 0.5f * (crossings[k].lo + crossings[k].hi);
    field.evaluate(pts.data(), pts.size(), f.data());
    for (size_t k = 0; k < crossings.size(); ++k) {
      Crossing& c = crossings[k];
      if (f[k] < 0.0f) { c.lo = pts[k]; c.f_lo = f[k]; }
      else { c.hi = pts[k]; c.f_hi = f[k]; }
    }
    report(0.6f + 0.15f * float(iter + 1) / 8.0f);
  }
  for (Crossing& c : crossings) {
    const float den = c.f_lo - c.f_hi;
    const float t = den < 0.0f ? std::clamp(c.f_lo / den, 0.0f, 1.0f) : 0.5f;
    c.point = c.lo + t * (c.hi - c.lo);
  }

  // 4. Normals: central differences of the field at each crossing (6 points each).
  {
    if (cancelled(cancel)) return cancelled_status();
    const float e = h / 256.0f;
    std::vector<glm::vec3> probe(crossings.size() * 6);
    for (size_t k = 0; k < crossings.size(); ++k) {
      for (int a = 0; a < 3; ++a) {
        glm::vec3 off(0.0f);
        off[a] = e;
        probe[6 * k + 2 * a] = crossings[k].point + off;
        probe[6 * k + 2 * a + 1] = crossings[k].point - off;
      }
    }
    std::vector<float> fp(probe.size());
    field.evaluate(probe.data(), probe.size(), fp.data());
    for (size_t k = 0; k < crossings.size(); ++k) {
      glm::vec3 g(fp[6 * k] - fp[6 * k + 1], fp[6 * k + 2] - fp[6 * k + 3], fp[6 * k + 4] - fp[6 * k + 5]);
      const float len = glm::length(g);
      if (len > 1e-12f && std::isfinite(len)) {
        crossings[k].normal = g / len;
      } else {  // flat field: the edge's own direction, pointing outward
        glm::vec3 axis(0.0f);
        axis[crossings[k].axis] = crossings[k].inside_first ? 1.0f : -1.0f;
        crossings[k].normal = axis;
      }
    }
    report(0.85f);
  }

  // 5. Vertices: one per patch of each active cell (cells keyed by their lower sample's
  // index; `first` is the cell's first vertex, its patches follow).
  auto cell_of = [&](size_t sample, int a, int du, int dv) {
    const int u = (a + 1) % 3, v = (a + 2) % 3;
    return sample - size_t(du) * stride[u] - size_t(dv) * stride[v];
  };
  const PatchTable& table = patch_table();
  struct Cell {
    uint32_t first;
    uint8_t config;
  };
  std::unordered_map<size_t, Cell> cells;
  std::vector<Qef> qefs;
  std::vector<size_t> vertex_cell;  // the cell each vertex belongs to
  cells.reserve(crossings.size());
  auto cell_vertex = [&](const Crossing& c, int du, int dv) -> uint32_t {
    const size_t cell = cell_of(c.sample, c.axis, du, dv);
    auto it = cells.find(cell);
    if (it == cells.end()) {
      uint8_t config = 0;
      for (int k = 0; k < 8; ++k) {
        const size_t corner = cell + size_t(k & 1) * sx + size_t((k >> 1) & 1) * sy + size_t((k >> 2) & 1) * sz;
        if (d[corner] < 0.0f) config = uint8_t(config | (1u << k));
      }
      it = cells.emplace(cell, Cell{uint32_t(qefs.size()), config}).first;
      qefs.resize(qefs.size() + size_t(table.count[config]));
      vertex_cell.resize(qefs.size(), cell);
    }
    const int local = 4 * c.axis + du + 2 * dv;  // this edge in that cell
    return it->second.first + uint32_t(table.patch[it->second.config][local]);
  };
  std::vector<std::array<uint32_t, 4>> quads(crossings.size());
  for (size_t k = 0; k < crossings.size(); ++k) {
    const Crossing& c = crossings[k];
    // Counter-clockwise about +axis: cells at (u, v) offsets (-,-), (+,-), (+,+), (-,+).
    quads[k] = {cell_vertex(c, 1, 1), cell_vertex(c, 0, 1), cell_vertex(c, 0, 0), cell_vertex(c, 1, 0)};
    for (uint32_t vi : quads[k]) qefs[vi].add(c.point, c.normal);
  }
  if (cancelled(cancel)) return cancelled_status();
  TriangleMesh mesh;
  mesh.vertices.resize(qefs.size());
  for (size_t vi = 0; vi < qefs.size(); ++vi) {
    const size_t cell = vertex_cell[vi];
    const int x = int(cell % sy), y = int((cell / sy) % size_t(n.y)), z = int(cell / sz);
    const glm::dvec3 lo(position(x, y, z)), hi = lo + glm::dvec3(h);
    // Kept in its cell: a vertex that strays out folds the quads around it.
    glm::dvec3 v = solve_qef(qefs[vi]);
    if (glm::any(glm::lessThan(v, lo)) || glm::any(glm::greaterThan(v, hi))) {
      v = solve_qef_in_cell(qefs[vi], v, lo, hi);
    }
    mesh.vertices[vi] = glm::vec3(v);
  }
  report(0.93f);

  // 6. A quad per crossed edge through its four cells, counter-clockwise about +axis when
  // the lower sample is inside (the outward normal then points along +axis), split along
  // the diagonal that leaves the two triangles closer to coplanar.
  mesh.faces.reserve(crossings.size() * 2);
  // The four cells of a quad are distinct, so its corners have distinct indices; two may
  // still sit at the same point (both solved onto one corner of the shape). The
  // zero-area triangle is kept: dropping it would open the mesh there.
  auto add_triangle = [&](uint32_t a, uint32_t b, uint32_t c) { mesh.faces.emplace_back(a, b, c); };
  for (size_t k = 0; k < crossings.size(); ++k) {
    const Crossing& c = crossings[k];
    uint32_t q[4] = {quads[k][0], quads[k][1], quads[k][2], quads[k][3]};
    if (!c.inside_first) std::swap(q[1], q[3]);
    const glm::vec3 &p0 = mesh.vertices[q[0]], &p1 = mesh.vertices[q[1]], &p2 = mesh.vertices[q[2]],
                    &p3 = mesh.vertices[q[3]];
    auto unit = [](glm::vec3 v) {
      const float l = glm::length(v);
      return l > 0.0f ? v / l : v;
    };
    const float flat02 = glm::dot(unit(glm::cross(p1 - p0, p2 - p0)), unit(glm::cross(p2 - p0, p3 - p0)));
    const float flat13 = glm::dot(unit(glm::cross(p2 - p1, p3 - p1)), unit(glm::cross(p3 - p1, p0 - p1)));
    if (flat02 >= flat13) {
      add_triangle(q[0], q[1], q[2]);
      add_triangle(q[0], q[2], q[3]);
    } else {
      add_triangle(q[1], q[2], q[3]);
      add_triangle(q[1], q[3], q[0]);
    }
  }
  report(1.0f);
  return mesh;
}

}  // namespace dfm::mesh
