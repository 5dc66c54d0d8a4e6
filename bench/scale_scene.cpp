#include "scale_scene.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <vector>

#include "scene/demo_scene.h"
#include "scene/serialization.h"

namespace dfm::bench {

using scene::NodeKind;

// The demo's ground and lights, and N objects on a square grid in front of the camera.
scene::SceneGraph scale_scene(int n) {
  scene::SceneGraph g = scene::make_demo_scene();
  // Keep the ground and the lights; drop the demo's objects.
  std::vector<scene::NodeId> drop;
  for (scene::NodeId c : g.node(scene::kDistanceFieldId).children)
    if (g.node(c).kind != NodeKind::kPlane) drop.push_back(c);
  for (scene::NodeId c : drop) (void)g.delete_node(c, true);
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

// Shortest text that reads back to the same float, whatever the locale.
static void append_float(std::string& s, float v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  s.append(buf, r.ptr);
}

static void append_vec(std::string& s, float x, float y, float z) {
  s += '[';
  append_float(s, x);
  s += ',';
  append_float(s, y);
  s += ',';
  append_float(s, z);
  s += ']';
}

// The scene file of size n (format: server/scene/serialization.h). Written directly rather
// than through scene::SceneGraph, so it costs milliseconds at any N and does not depend on
// the in-process graph's own limits; the server validates it.
GridScene make_grid_scene(int n) {
  GridScene g;
  g.n = n;
  const float aspect = kGridWidth / kGridDepth;
  g.columns = std::clamp(int(std::lround(std::sqrt(double(n) * aspect))), 1, n);
  g.rows = std::max(1, (n + g.columns - 1) / g.columns);
  g.cell = std::min(kGridWidth / float(g.columns), kGridDepth / float(g.rows));
  g.object_size = std::min(0.35f * g.cell, kMaxObjectSize);
  const float x0 = -0.5f * g.cell * float(g.columns - 1);
  const float z0 = kGridCentreZ - 0.5f * g.cell * float(g.rows - 1);
  g.box_min[0] = x0 - 0.5f * g.cell;
  g.box_max[0] = -g.box_min[0];
  g.box_min[1] = -g.object_size;
  g.box_max[1] = 3.0f * g.object_size;
  g.box_min[2] = z0 - 0.5f * g.cell;
  g.box_max[2] = z0 + g.cell * (float(g.rows) - 0.5f);

  std::string& s = g.json;
  s.reserve(size_t(n) * 260 + 2048);
  s += "{\"format\":\"dfm-scene\",\"version\":";
  s += std::to_string(dfm::scene::kSceneFormatVersion);
  s += ",\"next_id\":";
  s += std::to_string(7 + 2 * n);
  s += ",\"root\":{\"id\":1,\"kind\":\"root\",\"name\":\"Scene\",\"children\":[";
  s += "{\"id\":2,\"kind\":\"distance_field\",\"name\":\"Distance Field\",\"children\":[";
  // The demo's ground.
  s += "{\"id\":4,\"kind\":\"plane\",\"name\":\"Ground\",\"params\":{\"normal\":[0,1,0],"
       "\"offset\":0,\"color\":[0.78,0.76,0.72]}}";
  uint32_t id = 7;
  for (int i = 0; i < n; ++i) {
    const int col = i % g.columns, row = i / g.columns;
    const bool sphere = (i % 2) == 0;
    const float x = x0 + g.cell * float(col);
    const float z = z0 + g.cell * float(g.rows - 1 - row);  // a partial row at the back
    const float r = g.object_size;
    const float half = sphere ? r : 0.85f * r;  // the box's half edge: similar coverage
    const float angle = 0.5f * float(i % 12) * (3.14159265f / 12.0f);  // half of i * 15 deg
    const float t = float(i % 7) / 6.0f;
    s += ",{\"id\":";
    s += std::to_string(id);
    s += ",\"kind\":\"rigid_transform\",\"name\":\"Place ";
    s += std::to_string(i);
    s += "\",\"params\":{\"translation\":";
    append_vec(s, x, half, z);
    s += ",\"rotation\":[0,";
    append_float(s, std::sin(angle));
    s += ",0,";
    append_float(s, std::cos(angle));
    s += "]},\"children\":[{\"id\":";
    s += std::to_string(id + 1);
    if (sphere) {
      s += ",\"kind\":\"sphere\",\"name\":\"Sphere ";
      s += std::to_string(i);
      s += "\",\"params\":{\"radius\":";
      append_float(s, r);
      s += ",\"color\":";
      append_vec(s, 0.86f, 0.22f + 0.4f * t, 0.18f);
    } else {
      s += ",\"kind\":\"box\",\"name\":\"Box ";
      s += std::to_string(i);
      s += "\",\"params\":{\"size\":";
      append_vec(s, 2 * half, 2 * half, 2 * half);
      s += ",\"color\":";
      append_vec(s, 0.22f, 0.48f - 0.2f * t, 0.86f);
    }
    s += "}}]}";
    id += 2;
  }
  s += "]},";
  // The demo's two lights, both with soft shadows.
  s += "{\"id\":3,\"kind\":\"lighting\",\"name\":\"Lighting\",\"children\":["
       "{\"id\":5,\"kind\":\"point_light\",\"name\":\"Key Light\",\"params\":{\"position\":[4,7,5],"
       "\"intensity\":0.95,\"shadow\":2,\"penumbra\":14}},"
       "{\"id\":6,\"kind\":\"point_light\",\"name\":\"Fill Light\",\"params\":{\"position\":[-6,4,3],"
       "\"intensity\":0.3,\"color\":[0.75,0.82,1],\"shadow\":2,\"penumbra\":6}}]}]}}";
  g.node_count = 6 + 2 * size_t(n);
  return g;
}
scene::Camera grid_scene_camera() {
  scene::Camera c;
  c.eye = {kEye[0], kEye[1], kEye[2]};
  c.target = {kTarget[0], kTarget[1], kTarget[2]};
  c.fov_y_degrees = kFovY;
  return c;
}

}  // namespace dfm::bench
