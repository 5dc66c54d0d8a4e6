#include "scene/manipulator.h"

#include <cmath>
#include <vector>

#include <glm/gtc/matrix_transform.hpp>

namespace dfm::scene {

ManipulatorMode mode_of(Handle h) {
  const uint32_t v = uint32_t(h);
  if (v >= 1 && v <= 3) return ManipulatorMode::kTranslate;
  if (v >= 4 && v <= 6) return ManipulatorMode::kRotate;
  if (v >= 7 && v <= 10) return ManipulatorMode::kScale;
  return ManipulatorMode::kNone;
}

glm::vec3 handle_axis(Handle h) {
  const uint32_t v = uint32_t(h);
  if (v == 0 || v == 10) return glm::vec3(0.0f);
  glm::vec3 a(0.0f);
  a[int((v - 1) % 3)] = 1.0f;
  return a;
}

namespace {

// The node's own object-to-parent matrix, from its kind's row (catalogue.h); identity
// for kinds without one (every non-transform, and transforms no matrix describes).
glm::mat4 own_matrix(const SceneGraph& scene, const Node& n) {
  const KindSpec& k = kind_spec(n.kind);
  if (!k.lowering.object_matrix) return glm::mat4(1.0f);
  return k.lowering.object_matrix(ParamValues(k, n.values.data()));
}

}  // namespace

glm::mat4 node_to_world(const SceneGraph& scene, NodeId node) {
  glm::mat4 m(1.0f);
  for (const Node* n = scene.find(node); n && n->id != kRootId; n = scene.find(n->parent)) {
    m = own_matrix(scene, *n) * m;
  }
  return m;
}

glm::vec3 manipulator_center(const SceneGraph& scene, NodeId node) {
  return glm::vec3(node_to_world(scene, node) * glm::vec4(0, 0, 0, 1));
}

NodeKind kind_to_insert(ManipulatorMode mode) {
  return mode == ManipulatorMode::kScale ? NodeKind::kScale : NodeKind::kRigidTransform;
}

namespace {

bool is_placement(NodeKind k) {
  return k == NodeKind::kRigidTransform || k == NodeKind::kUniformScale || k == NodeKind::kScale;
}

}  // namespace

NodeId placement_top(const SceneGraph& scene, NodeId node) {
  const Node* n = scene.find(node);
  if (!n) return node;
  for (const Node* p = scene.find(n->parent);
       p && is_placement(p->kind) && p->children.size() == 1; p = scene.find(p->parent)) {
    n = p;
  }
  return n->id;
}

std::optional<NodeId> manipulated_node(const SceneGraph& scene, NodeId selected,
                                       ManipulatorMode mode) {
  const Node* n = scene.find(selected);
  if (!n || mode == ManipulatorMode::kNone) return std::nullopt;
  const NodeKind want = kind_to_insert(mode);
  if (n->kind == want) return n->id;
  if (mode == ManipulatorMode::kScale) {
    const Node* p = scene.find(n->parent);
    if (p && p->kind == want && p->children.size() == 1) return p->id;
    return std::nullopt;
  }
  const NodeId top = placement_top(scene, selected);
  if (top != selected && scene.find(top)->kind == want) return top;
  return std::nullopt;
}

NodeId node_to_insert_above(const SceneGraph& scene, NodeId selected, ManipulatorMode mode) {
  return mode == ManipulatorMode::kScale ? selected : placement_top(scene, selected);
}

std::optional<float> closest_on_axis(const Ray& ray, glm::vec3 center, glm::vec3 axis) {
  // Closest points of the lines c + s a and o + t d (§5.7.1): with w = c − o,
  // s = (b e − c' d') / (a c' − b²) in the usual notation.
  const glm::vec3 a = glm::normalize(axis), d = ray.direction, w = center - ray.origin;
  const float ad = glm::dot(a, d);
  const float denom = 1.0f - ad * ad;  // both unit
  if (denom < 1e-6f) return std::nullopt;
  return (ad * glm::dot(d, w) - glm::dot(a, w)) / denom;
}

std::optional<glm::vec3> on_plane(const Ray& ray, glm::vec3 center, glm::vec3 axis) {
  const float dn = glm::dot(ray.direction, axis);
  if (std::abs(dn) < 1e-6f) return std::nullopt;
  const float t = glm::dot(center - ray.origin, axis) / dn;
  if (t < 0.0f) return std::nullopt;
  return ray.origin + ray.direction * t;
}

float wheel_angle(glm::vec3 center, glm::vec3 axis, glm::vec3 from, glm::vec3 to) {
  const glm::vec3 a = from - center, b = to - center;
  return std::atan2(glm::dot(axis, glm::cross(a, b)), glm::dot(a, b));
}

float manipulator_size(const Camera& camera, glm::vec3 center, int viewport_height) {
  return kManipulatorPixels * world_per_pixel(camera, center, viewport_height);
}

std::vector<OverlayDraw> build_manipulator(const ManipulatorLook& look, const Camera& camera,
                                           int width, int height) {
  std::vector<OverlayDraw> out;
  if (look.mode == ManipulatorMode::kNone) return out;
  OverlayDraw pick, visible;
  pick.camera = visible.camera = camera;
  pick.write_color = false;
  pick.write_id = true;
  visible.write_id = true;
  const float size = manipulator_size(camera, look.center, height);
  const uint32_t axis_color[3] = {rgba(0.92f, 0.22f, 0.20f), rgba(0.30f, 0.82f, 0.28f),
                                  rgba(0.26f, 0.46f, 0.96f)};
  const uint32_t highlight = rgba(1.0f, 0.87f, 0.0f);
  auto color_of = [&](Handle h, int axis) {
    return (h == look.hovered || h == look.active) ? highlight
           : axis < 0                              ? rgba(0.85f, 0.85f, 0.85f)
                                                   : axis_color[axis];
  };
  const glm::vec3 c = look.center;
  const glm::vec3 axes[3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  const float px = size / kManipulatorPixels;  // world units per pixel at the centre
  for (int i = 0; i < 3; ++i) {
    const glm::vec3 a = axes[i];
    switch (look.mode) {
      case ManipulatorMode::kTranslate: {
        const Handle h = Handle(uint32_t(Handle::kTranslateX) + uint32_t(i));
        const uint32_t id = handle_id(h), col = color_of(h, i);
        add_line(pick, c, c + a * size, 14.0f, 0, id, height);
        add_cone(pick, c + a * size * 0.8f, c + a * size * 1.15f, 10.0f * px, 0, id);
        add_line(visible, c, c + a * size * 0.82f, 3.0f, col, id, height);
        add_cone(visible, c + a * size * 0.8f, c + a * size * 1.1f, 6.0f * px, col, id);
        break;
      }
      case ManipulatorMode::kRotate: {
        const Handle h = Handle(uint32_t(Handle::kRotateX) + uint32_t(i));
        const uint32_t id = handle_id(h), col = color_of(h, i);
        const glm::vec3 u = axes[(i + 1) % 3], v = axes[(i + 2) % 3];
        constexpr int kSegments = 64;
        for (int k = 0; k < kSegments; ++k) {
          const float t0 = 6.2831853f * float(k) / kSegments, t1 = 6.2831853f * float(k + 1) / kSegments;
          const glm::vec3 p0 = c + size * (std::cos(t0) * u + std::sin(t0) * v);
          const glm::vec3 p1 = c + size * (std::cos(t1) * u + std::sin(t1) * v);
          add_line(pick, p0, p1, 12.0f, 0, id, height);
          add_line(visible, p0, p1, 3.0f, col, id, height);
        }
        break;
      }
      case ManipulatorMode::kScale: {
        const Handle h = Handle(uint32_t(Handle::kScaleX) + uint32_t(i));
        const uint32_t id = handle_id(h), col = color_of(h, i);
        add_line(pick, c, c + a * size, 14.0f, 0, id, height);
        add_cube(pick, c + a * size, 10.0f * px, 0, id);
        add_line(visible, c, c + a * size, 3.0f, col, id, height);
        add_cube(visible, c + a * size, 6.0f * px, col, id);
        break;
      }
      case ManipulatorMode::kNone: break;
    }
  }
  if (look.mode == ManipulatorMode::kScale) {
    const uint32_t id = handle_id(Handle::kScaleUniform);
    add_cube(pick, c, 12.0f * px, 0, id);
    add_cube(visible, c, 8.0f * px, color_of(Handle::kScaleUniform, -1), id);
  }
  (void)width;
  out.push_back(std::move(pick));
  out.push_back(std::move(visible));
  return out;
}

}  // namespace dfm::scene
