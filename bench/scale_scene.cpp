#include "scale_scene.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <vector>

#include "scene/demo_scene.h"

namespace dfm::bench {

using scene::NodeKind;

// The demo's ground and lights, and N objects on a square grid in front of the camera.
scene::SceneGraph scale_scene(int n) {
  scene::SceneGraph g = scene::make_demo_scene();
  // Keep the ground and the lights; drop the demo's objects.
  std::vector<scene::NodeId> drop;
  for (scene::NodeId c : g.node(scene::kDistanceFieldId).children)
    if (g.node(c).kind != NodeKind::kPlane) drop.push_back(c);
  for (scene::NodeId c : drop) g.delete_node(c, true);
  const int side = std::max(1, int(std::ceil(std::sqrt(double(n)))));
  const float span = 8.0f, spacing = span / float(side), r = 0.35f * spacing;
  for (int i = 0; i < n; ++i) {
    const float x = -0.5f * span + spacing * (0.5f + float(i % side));
    const float z = 1.0f - spacing * (0.5f + float(i / side));
    scene::ParamList p;
    const NodeKind kind = i % 2 ? NodeKind::kBox : NodeKind::kSphere;
    if (kind == NodeKind::kSphere) p = {{"radius", {r}}};
    else p = {{"size", {1.6f * r, 1.6f * r, 1.6f * r}}};
    p.push_back({"color", {0.3f + 0.6f * float(i % 7) / 6.0f, 0.5f, 0.9f - 0.6f * float(i % 5) / 4.0f}});
    auto prim = g.add_node({kind, scene::kNoNode, -1, "", p, {}});
    if (!prim.ok()) std::abort();
    auto t = g.add_node({NodeKind::kRigidTransform, scene::kNoNode, -1, "",
                         {{"translation", {x, r, z}}}, {prim.value()}});
    if (!t.ok()) std::abort();
  }
  return g;
}

}  // namespace dfm::bench
