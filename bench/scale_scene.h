// The scenes of issue 17's benchmarks.
//  - scale_scene (render_scale_bench, frame_lab): the demo's ground and its two
//    soft-shadowed lights, and N objects (spheres and boxes alternating, each under its own
//    rigid_transform) on a square grid in front of the demo camera.
//  - make_grid_scene (scale_bench, frame_lab --bench-view): the target scene as a
//    scene file, N objects on a grid that fills scale_bench's fixed view.
#pragma once

#include <cstddef>
#include <string>

#include "scene/camera.h"
#include "scene/graph.h"

namespace dfm::bench {

scene::SceneGraph scale_scene(int n);

// The fixed view: a three-quarter view from above onto the grid's rectangle, which is
// sized so that it fills the 640x480 image (the far rows are wider in world units: a
// rectangle that is deeper than wide keeps the near corners in view).
constexpr float kEye[3] = {0.0f, 9.0f, 7.0f};
constexpr float kTarget[3] = {0.0f, 0.0f, -0.4f};
constexpr float kFovY = 45.0f;
constexpr float kGridWidth = 10.0f;  // along x
constexpr float kGridDepth = 9.5f;   // along z
constexpr float kGridCentreZ = -0.9f;
constexpr float kMaxObjectSize = 1.2f;  // N = 1, 2: one large object, not a giant

struct GridScene {
  int n = 0;
  int columns = 0, rows = 0;
  float cell = 0;         // grid spacing
  float object_size = 0;  // sphere radius; half the box's edge
  float box_min[3] = {0, 0, 0}, box_max[3] = {0, 0, 0};  // around the objects
  size_t node_count = 0;
  std::string json;
};

GridScene make_grid_scene(int n);

// scale_bench's fixed view as a scene camera.
scene::Camera grid_scene_camera();

}  // namespace dfm::bench
