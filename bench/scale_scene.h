// The in-process scale scene of issue 17 (render_scale_bench, frame_lab): the demo's
// ground and its two soft-shadowed lights, and N objects (spheres and boxes alternating,
// each under its own rigid_transform) on a square grid in front of the demo camera.
#pragma once

#include "scene/graph.h"

namespace dfm::bench {

scene::SceneGraph scale_scene(int n);

}  // namespace dfm::bench
