// The built-in demo scene: the five primitives of Fig. 3.4 (sphere, box, cylinder,
// cone, torus) on a ground plane, lit by two point lights with soft shadows, and the
// camera that frames it.
#pragma once

#include "scene/camera.h"
#include "scene/graph.h"

namespace dfm::scene {

SceneGraph make_demo_scene();
Camera demo_camera();

}  // namespace dfm::scene
