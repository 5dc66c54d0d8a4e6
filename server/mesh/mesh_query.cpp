#include "mesh/mesh_query.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>
#include <vector>

#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>

namespace dfm::mesh {
namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = K::Point_3;
using Triangle = K::Triangle_3;
using TriangleIterator = std::vector<Triangle>::const_iterator;
using Primitive = CGAL::AABB_triangle_primitive<K, TriangleIterator>;
using Tree = CGAL::AABB_tree<CGAL::AABB_traits<K, Primitive>>;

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

// A node of the winding-number hierarchy (Barill et al. 2018, §3): the triangles
// [begin, end) of the permuted order, and the far-field expansion of their dipole
// field about `center`: first order N = sum a_t n_t, second order
// M = sum a_t n_t (c_t - center)^T (exact per triangle, n_t being constant on it).
struct WindingNode {
  glm::dvec3 center{0.0};
  double radius = 0.0;  // farthest triangle corner from center
  glm::dvec3 normal_sum{0.0};
  glm::dmat3 moment{0.0};  // moment[j][i] = M_ij (GLM is column-major)
  int32_t left = -1, right = -1;  // children, or -1 for a leaf
  uint32_t begin = 0, end = 0;
};

constexpr uint32_t kLeafSize = 8;

}  // namespace

struct MeshQuery::Impl {
  std::vector<Triangle> triangles;        // the AABB tree refers into this; never resized
  std::vector<std::array<glm::dvec3, 3>> corners;  // same order, for winding numbers
  Tree tree;
  std::vector<WindingNode> nodes;          // nodes[0] is the root
  std::vector<uint32_t> order;             // triangle indices, permuted by the hierarchy
  double area = 0.0;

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
  impl->triangles.reserve(mesh.faces.size());
  impl->corners.reserve(mesh.faces.size());
  std::vector<glm::dvec3> centroid;
  std::vector<double> areas;
  for (const glm::uvec3& f : mesh.faces) {
    const glm::dvec3 a(mesh.vertices[f.x]), b(mesh.vertices[f.y]), c(mesh.vertices[f.z]);
    const double area = 0.5 * glm::length(glm::cross(b - a, c - a));
    if (!(area > 0.0)) continue;
    impl->triangles.emplace_back(Point(a.x, a.y, a.z), Point(b.x, b.y, b.z), Point(c.x, c.y, c.z));
    impl->corners.push_back({a, b, c});
    centroid.push_back((a + b + c) / 3.0);
    areas.push_back(area);
    impl->area += area;
  }
  if (impl->triangles.empty()) {
    return Status::invalid("mesh: every face has zero area (a degenerate mesh)");
  }
  try {
    impl->tree.insert(impl->triangles.cbegin(), impl->triangles.cend());
    impl->tree.build();
    impl->tree.accelerate_distance_queries();
  } catch (const std::exception& e) {
    return Status::invalid(std::string("mesh: cannot index the mesh (") + e.what() + ")");
  }
  impl->order.resize(impl->triangles.size());
  std::iota(impl->order.begin(), impl->order.end(), 0u);
  impl->nodes.reserve(2 * impl->triangles.size() / kLeafSize + 2);
  impl->build_node(0, uint32_t(impl->order.size()), centroid, areas);
  return MeshQuery(std::move(impl));
}

size_t MeshQuery::face_count() const { return impl_->triangles.size(); }
double MeshQuery::area() const { return impl_->area; }

glm::dvec3 MeshQuery::closest_point(glm::dvec3 p, Hint* hint) const {
  const Point q(p.x, p.y, p.z);
  Tree::Point_and_primitive_id result;
  if (hint != nullptr && hint->face >= 0 && size_t(hint->face) < impl_->triangles.size()) {
    // Any point of the hinted face bounds the search; its closest point bounds it best.
    const Triangle& t = impl_->triangles[size_t(hint->face)];
    const Point start = K().construct_projected_point_3_object()(t, q);
    result = impl_->tree.closest_point_and_primitive(
        q, Tree::Point_and_primitive_id(start, impl_->triangles.cbegin() + hint->face));
  } else {
    result = impl_->tree.closest_point_and_primitive(q);
  }
  if (hint != nullptr) hint->face = int64_t(result.second - impl_->triangles.cbegin());
  return {result.first.x(), result.first.y(), result.first.z()};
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
