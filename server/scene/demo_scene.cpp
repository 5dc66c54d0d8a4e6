#include "scene/demo_scene.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace dfm::scene {
namespace {

// The demo is fixed data: a failing edit is a programmer error.
NodeId must(Result<NodeId> r) {
  if (!r.ok()) {
    std::fprintf(stderr, "dfm::scene::make_demo_scene(): %s\n", r.status().message().c_str());
    std::abort();
  }
  return r.value();
}

// Wraps a new primitive in a rigid body transform: translation, then a rotation by
// `degrees` about the unit `axis`.
NodeId placed(SceneGraph& g, glm::vec3 at, float degrees, glm::vec3 axis, NodeKind kind,
              ParamList params, const char* name) {
  const float half = 0.5f * degrees * 3.14159265f / 180.0f;
  const glm::vec3 q = axis * std::sin(half);
  const NodeId prim = must(g.add_node({kind, kNoNode, -1, name, std::move(params), {}}));
  must(g.add_node({NodeKind::kRigidTransform, kNoNode, -1, std::string("Place ") + name,
                   {{"translation", {at.x, at.y, at.z}}, {"rotation", {q.x, q.y, q.z, std::cos(half)}}},
                   {prim}}));
  return prim;
}

}  // namespace

SceneGraph make_demo_scene() {
  SceneGraph g;
  must(g.add_node({NodeKind::kPlane, kNoNode, -1, "Ground",
                   {{"normal", {0, 1, 0}}, {"offset", {0}}, {"color", {0.78f, 0.76f, 0.72f}}}, {}}));
  const glm::vec3 y_axis(0, 1, 0), x_axis(1, 0, 0);
  placed(g, {-3.0f, 0.75f, 0.0f}, 0, y_axis, NodeKind::kSphere,
         {{"radius", {0.75f}}, {"color", {0.86f, 0.22f, 0.18f}}}, "Sphere");
  placed(g, {-1.5f, 0.6f, -1.6f}, 25, y_axis, NodeKind::kBox,
         {{"size", {1.2f, 1.2f, 1.2f}}, {"color", {0.22f, 0.48f, 0.86f}}}, "Box");
  placed(g, {0.0f, 0.8f, 0.4f}, 0, y_axis, NodeKind::kCylinder,
         {{"radius", {0.55f}}, {"height", {1.6f}}, {"color", {0.28f, 0.72f, 0.34f}}}, "Cylinder");
  // eq. 3.6 puts the apex at the origin; turned over, the cone stands on its cap.
  placed(g, {1.6f, 1.5f, -1.5f}, 180, x_axis, NodeKind::kCone,
         {{"radius", {0.7f}}, {"height", {1.5f}}, {"color", {0.92f, 0.70f, 0.18f}}}, "Cone");
  placed(g, {3.0f, 0.3f, 0.3f}, 0, y_axis, NodeKind::kTorus,
         {{"outer_radius", {0.7f}}, {"inner_radius", {0.3f}}, {"color", {0.66f, 0.34f, 0.80f}}},
         "Torus");
  must(g.add_node({NodeKind::kPointLight, kNoNode, -1, "Key Light",
                   {{"position", {4.0f, 7.0f, 5.0f}}, {"intensity", {0.95f}}, {"shadow", {2}},
                    {"penumbra", {14}}}, {}}));
  must(g.add_node({NodeKind::kPointLight, kNoNode, -1, "Fill Light",
                   {{"position", {-6.0f, 4.0f, 3.0f}}, {"intensity", {0.3f}},
                    {"color", {0.75f, 0.82f, 1.0f}}, {"shadow", {2}}, {"penumbra", {6}}}, {}}));
  return g;
}

Camera demo_camera() {
  Camera c;
  c.eye = {0.0f, 3.6f, 8.4f};
  c.target = {0.0f, 0.45f, -0.4f};
  c.fov_y_degrees = 45.0f;
  return c;
}

}  // namespace dfm::scene
