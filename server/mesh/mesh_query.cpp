// Both queries walk one bounding-volume hierarchy of our own. CGAL's AABB tree was the
// first choice for distances, but on the bunny's 128^3 grid it took 14-17 us per query
// (hinted or not, Epick or Simple_cartesian kernel) against 6-9 us here (nearest child
// first, small leaves), with the same answers to float rounding (mesh_query_test holds
// them equal). Far from the surface every node whose box lies within the answer's
// distance must be opened — a cap growing like sqrt(distance * box size) — which is
// what a far query costs either way.
#include "mesh/mesh_query.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numeric>
#include <vector>

namespace dfm::mesh {
namespace {

constexpr double kInvFourPi = 0.25 / 3.14159265358979323846;

// Solid angle of triangle (a, b, c) seen from the origin, over 4 pi: van Oosterom and
// Strackee 1983, tan(omega / 2) = a.(b x c) / (|a||b||c| + (a.b)|c| + (a.c)|b| + (b.c)|a|).
// Positive when the origin is behind the triangle (its normal (b-a)x(c-a) points away),
// so a closed outward-oriented mesh sums to 1 inside.
double solid_angle_fraction(const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c) {
  const double la = glm::length(a), lb = glm::length(b), lc = glm::length(c);
  const double det = glm::dot(a, glm::cross(b, c));
  const double den = la * lb * lc + glm::dot(a, b) * lc + glm::dot(a, c) * lb + glm::dot(b, c) * la;
  return 2.0 * std::atan2(det, den) * kInvFourPi;
}

// The point of triangle (a, b, c) nearest to p, by the Voronoi regions of its corners,
// edges and face (Ericson, Real-Time Collision Detection, §5.1.5).
template <typename V>
V closest_on_triangle(const V& p, const V& a, const V& b, const V& c) {
  using T = typename V::value_type;
  const V ab = b - a, ac = c - a, ap = p - a;
  const T d1 = glm::dot(ab, ap), d2 = glm::dot(ac, ap);
  if (d1 <= T(0) && d2 <= T(0)) return a;
  const V bp = p - b;
  const T d3 = glm::dot(ab, bp), d4 = glm::dot(ac, bp);
  if (d3 >= T(0) && d4 <= d3) return b;
  const T vc = d1 * d4 - d3 * d2;
  if (vc <= T(0) && d1 >= T(0) && d3 <= T(0)) return a + ab * (d1 / (d1 - d3));
  const V cp = p - c;
  const T d5 = glm::dot(ab, cp), d6 = glm::dot(ac, cp);
  if (d6 >= T(0) && d5 <= d6) return c;
  const T vb = d5 * d2 - d1 * d6;
  if (vb <= T(0) && d2 >= T(0) && d6 <= T(0)) return a + ac * (d2 / (d2 - d6));
  const T va = d3 * d6 - d5 * d4;
  if (va <= T(0) && d4 - d3 >= T(0) && d5 - d6 >= T(0)) {
    return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
  }
  const T denom = T(1) / (va + vb + vc);
  return a + ab * (vb * denom) + ac * (vc * denom);
}

float box_distance2(const glm::vec3& p, const glm::vec3& lo, const glm::vec3& hi) {
  const glm::vec3 d = glm::max(glm::max(lo - p, p - hi), glm::vec3(0.0f));
  return glm::dot(d, d);
}

// The distance queries' copy of the hierarchy, 32 bytes a node so a query's walk stays
// in cache (the winding data would triple that): float boxes (exact, the corners being
// floats), children, or for a leaf the range of its faces in `DistanceTree::faces`.
struct DistanceNode {
  glm::vec3 lo;
  int32_t left;   // child index, or -(face count) for a leaf
  glm::vec3 hi;
  int32_t right;  // child index, or the leaf's first face
};

// A node of the hierarchy over the triangles [begin, end) of the permuted order, for
// both queries: its bounding box (closest points), and the far-field expansion of its
// dipole field about `center` (winding numbers, Barill et al. 2018, §3): first order
// N = sum a_t n_t, second order M = sum a_t n_t (c_t - center)^T (exact per triangle,
// n_t being constant on it).
struct WindingNode {
  glm::dvec3 center{0.0};
  double radius = 0.0;  // farthest triangle corner from center
  glm::dvec3 normal_sum{0.0};
  glm::dmat3 moment{0.0};  // moment[j][i] = M_ij (GLM is column-major)
  int32_t left = -1, right = -1;  // children, or -1 for a leaf
  uint32_t begin = 0, end = 0;
};

constexpr uint32_t kLeafSize = 2;  // small leaves: less bounding-box slack for distances

}  // namespace

struct MeshQuery::Impl {
  std::vector<std::array<glm::dvec3, 3>> corners;  // the kept (non-degenerate) faces
  std::vector<WindingNode> nodes;          // nodes[0] is the root
  std::vector<uint32_t> order;             // triangle indices, permuted by the hierarchy
  std::vector<DistanceNode> dnodes;        // the same tree, for distances
  std::vector<std::array<glm::vec3, 3>> dfaces;  // corners in `order`; hints index this
  double area = 0.0;

  // Fills dnodes (same indices as nodes) and dfaces.
  void build_distance_tree() {
    dnodes.resize(nodes.size());
    dfaces.resize(order.size());
    for (size_t k = 0; k < order.size(); ++k) {
      for (int c = 0; c < 3; ++c) dfaces[k][c] = glm::vec3(corners[order[k]][c]);
    }
    // Children always come after their parent (build_node is depth-first), so one
    // backward pass sees children's boxes before their parent's.
    for (size_t i = nodes.size(); i-- > 0;) {
      const WindingNode& n = nodes[i];
      DistanceNode& d = dnodes[i];
      if (n.left < 0) {
        d.lo = glm::vec3(std::numeric_limits<float>::max());
        d.hi = -d.lo;
        for (uint32_t k = n.begin; k < n.end; ++k)
          for (const glm::vec3& p : dfaces[k]) { d.lo = glm::min(d.lo, p); d.hi = glm::max(d.hi, p); }
        d.left = -int32_t(n.end - n.begin);
        d.right = int32_t(n.begin);
      } else {
        d.left = n.left;
        d.right = n.right;
        d.lo = glm::min(dnodes[size_t(n.left)].lo, dnodes[size_t(n.right)].lo);
        d.hi = glm::max(dnodes[size_t(n.left)].hi, dnodes[size_t(n.right)].hi);
      }
    }
  }

  uint32_t build_node(uint32_t begin, uint32_t end, const std::vector<glm::dvec3>& centroid,
                      const std::vector<double>& areas) {
    const uint32_t index = uint32_t(nodes.size());
    nodes.emplace_back();
    WindingNode node;
    node.begin = begin;
    node.end = end;
    double total = 0.0;
    glm::dvec3 weighted(0.0), lo(1e300), hi(-1e300);
    for (uint32_t k = begin; k < end; ++k) {
      const uint32_t t = order[k];
      total += areas[t];
      weighted += areas[t] * centroid[t];
      lo = glm::min(lo, centroid[t]);
      hi = glm::max(hi, centroid[t]);
    }
    node.center = total > 0.0 ? weighted / total : 0.5 * (lo + hi);
    for (uint32_t k = begin; k < end; ++k) {
      const uint32_t t = order[k];
      const auto& v = corners[t];
      const glm::dvec3 an = 0.5 * glm::cross(v[1] - v[0], v[2] - v[0]);  // area * normal
      node.normal_sum += an;
      node.moment += glm::outerProduct(centroid[t] - node.center, an);  // [j][i] = an_i d_j
      for (const glm::dvec3& p : v) node.radius = std::max(node.radius, glm::length(p - node.center));
    }
    if (end - begin > kLeafSize) {
      const glm::dvec3 ext = hi - lo;
      const int axis = ext.x >= ext.y && ext.x >= ext.z ? 0 : (ext.y >= ext.z ? 1 : 2);
      const uint32_t mid = begin + (end - begin) / 2;
      std::nth_element(order.begin() + begin, order.begin() + mid, order.begin() + end,
                       [&](uint32_t a, uint32_t b) { return centroid[a][axis] < centroid[b][axis]; });
      node.left = int32_t(build_node(begin, mid, centroid, areas));
      node.right = int32_t(build_node(mid, end, centroid, areas));
    }
    nodes[index] = node;
    return index;
  }

  // Nearest face by branch and bound, nearer child first, so the bound shrinks fast and
  // most of the tree is never opened; `best` starts from the hinted face when there is
  // one. Single precision, like the mesh's own coordinates: exact up to float rounding
  // (box distances are shrunk by 1e-6 relative so rounding never prunes the answer).
  glm::dvec3 closest(const glm::dvec3& qd, int64_t& face) const {
    const glm::vec3 q(qd);
    float best = std::numeric_limits<float>::infinity();
    glm::vec3 best_point(0.0f);
    int64_t best_face = -1;
    auto try_face = [&](uint32_t k) {
      const auto& v = dfaces[k];
      const glm::vec3 c = closest_on_triangle(q, v[0], v[1], v[2]);
      const float d2 = glm::dot(c - q, c - q);
      if (d2 < best) {
        best = d2;
        best_point = c;
        best_face = k;
      }
    };
    if (face >= 0 && size_t(face) < dfaces.size()) try_face(uint32_t(face));
    constexpr float kShrink = 1.0f - 1e-6f;
    struct Entry {
      int32_t node;
      float d2;
    };
    Entry stack[128];
    int top = 0;
    stack[top++] = {0, kShrink * box_distance2(q, dnodes[0].lo, dnodes[0].hi)};
    while (top > 0) {
      const Entry e = stack[--top];
      if (e.d2 >= best) continue;
      const DistanceNode& n = dnodes[size_t(e.node)];
      if (n.left < 0) {
        for (int32_t k = n.right; k < n.right - n.left; ++k) try_face(uint32_t(k));
        continue;
      }
      const DistanceNode& l = dnodes[size_t(n.left)];
      const DistanceNode& r = dnodes[size_t(n.right)];
      Entry el{n.left, kShrink * box_distance2(q, l.lo, l.hi)};
      Entry er{n.right, kShrink * box_distance2(q, r.lo, r.hi)};
      if (el.d2 < er.d2) std::swap(el, er);  // push the farther first: the nearer pops first
      if (el.d2 < best) stack[top++] = el;
      if (er.d2 < best) stack[top++] = er;
    }
    face = best_face;
    return glm::dvec3(best_point);
  }

  double exact_sum(const glm::dvec3& q, uint32_t begin, uint32_t end) const {
    double w = 0.0;
    for (uint32_t k = begin; k < end; ++k) {
      const auto& v = corners[order[k]];
      w += solid_angle_fraction(v[0] - q, v[1] - q, v[2] - q);
    }
    return w;
  }

  double fast_winding(const glm::dvec3& q, double beta) const {
    double w = 0.0;
    uint32_t stack[128];
    int top = 0;
    stack[top++] = 0;
    while (top > 0) {
      const WindingNode& n = nodes[stack[--top]];
      const glm::dvec3 r = n.center - q;  // from the query to the expansion centre
      const double d2 = glm::dot(r, r);
      if (d2 > beta * beta * n.radius * n.radius) {
        // Far field: the kernel K(x) = (x - q) / |x - q|^3 / 4 pi and its Jacobian
        // J = (I / d^3 - 3 r r^T / d^5) / 4 pi at the centre, contracted with the
        // node's first and second moments.
        const double d = std::sqrt(d2);
        const double inv3 = 1.0 / (d2 * d);
        const double inv5 = inv3 / d2;
        const double first = glm::dot(r, n.normal_sum) * inv3;
        const glm::dmat3& m = n.moment;
        const double trace = m[0][0] + m[1][1] + m[2][2];
        const double rmr = glm::dot(r, glm::transpose(m) * r);  // r^T M r, M_ij = m[j][i]
        w += (first + trace * inv3 - 3.0 * rmr * inv5) * kInvFourPi;
      } else if (n.left < 0) {
        w += exact_sum(q, n.begin, n.end);
      } else {
        stack[top++] = uint32_t(n.left);
        stack[top++] = uint32_t(n.right);
      }
    }
    return w;
  }
};

MeshQuery::MeshQuery(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
MeshQuery::MeshQuery(MeshQuery&&) noexcept = default;
MeshQuery& MeshQuery::operator=(MeshQuery&&) noexcept = default;
MeshQuery::~MeshQuery() = default;

Result<MeshQuery> MeshQuery::build(const TriangleMesh& mesh) {
  if (Status s = check_mesh(mesh); !s.ok()) return s;
  auto impl = std::make_unique<Impl>();
  impl->corners.reserve(mesh.faces.size());
  std::vector<glm::dvec3> centroid;
  std::vector<double> areas;
  for (const glm::uvec3& f : mesh.faces) {
    const glm::dvec3 a(mesh.vertices[f.x]), b(mesh.vertices[f.y]), c(mesh.vertices[f.z]);
    const double area = 0.5 * glm::length(glm::cross(b - a, c - a));
    if (!(area > 0.0)) continue;
    impl->corners.push_back({a, b, c});
    centroid.push_back((a + b + c) / 3.0);
    areas.push_back(area);
    impl->area += area;
  }
  if (impl->corners.empty()) {
    return Status::invalid("mesh: every face has zero area (a degenerate mesh)");
  }
  impl->order.resize(impl->corners.size());
  std::iota(impl->order.begin(), impl->order.end(), 0u);
  impl->nodes.reserve(2 * impl->corners.size() / kLeafSize + 2);
  impl->build_node(0, uint32_t(impl->order.size()), centroid, areas);
  impl->build_distance_tree();
  return MeshQuery(std::move(impl));
}

size_t MeshQuery::face_count() const { return impl_->corners.size(); }
double MeshQuery::area() const { return impl_->area; }

glm::dvec3 MeshQuery::closest_point(glm::dvec3 p, Hint* hint) const {
  int64_t face = hint != nullptr ? hint->face : -1;
  const glm::dvec3 c = impl_->closest(p, face);
  if (hint != nullptr) hint->face = face;
  return c;
}

double MeshQuery::distance(glm::dvec3 p, Hint* hint) const {
  return glm::length(closest_point(p, hint) - p);
}

double MeshQuery::exact_winding_number(glm::dvec3 p) const {
  return impl_->exact_sum(p, 0, uint32_t(impl_->order.size()));
}

double MeshQuery::winding_number(glm::dvec3 p, double beta) const {
  return impl_->fast_winding(p, std::max(beta, 1.0));
}

}  // namespace dfm::mesh
