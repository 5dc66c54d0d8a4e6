// Manipulators (§5.7): where they sit, what they look like, and the math of dragging them.
// Pure functions of the scene, a camera and cursor rays, so the GUI, Python scripts and
// tests drive the same manipulators through the server (dfm.proto Manipulate).
#pragma once

#include <cstdint>
#include <optional>

#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>

#include "scene/camera.h"
#include "scene/graph.h"
#include "scene/overlay.h"

namespace dfm::scene {

enum class ManipulatorMode { kNone, kTranslate, kRotate, kScale };

// dfm.proto ManipulatorHandle numbers.
enum class Handle : uint32_t {
  kNone = 0,
  kTranslateX = 1, kTranslateY, kTranslateZ,
  kRotateX = 4, kRotateY, kRotateZ,
  kScaleX = 7, kScaleY, kScaleZ,
  kScaleUniform = 10,
};
constexpr uint32_t kHandleIdBase = 0xFFFFFF00u;  // id target value of handle h: base + h
constexpr uint32_t handle_id(Handle h) { return kHandleIdBase + uint32_t(h); }
inline bool is_handle_id(uint32_t id) { return id > kHandleIdBase; }
inline Handle handle_of_id(uint32_t id) {
  return is_handle_id(id) && id - kHandleIdBase <= 10 ? Handle(id - kHandleIdBase) : Handle::kNone;
}
ManipulatorMode mode_of(Handle h);
// The handle's world axis (unit x, y or z); zero for the uniform scale handle.
glm::vec3 handle_axis(Handle h);

// The matrix taking a node's own coordinates to world coordinates: the product of the
// transforms above it and of the node itself when it is one (rigid transforms, uniform and
// non-uniform scale; domain operators such as repetition are ignored).
glm::mat4 node_to_world(const SceneGraph& scene, NodeId node);
// Where the manipulator of `node` sits: the world position of its own origin.
glm::vec3 manipulator_center(const SceneGraph& scene, NodeId node);

// An object's placement (python_client/README.md, "One rule for placing objects"): the
// chain of rigid_transform, uniform_scale and scale nodes above `node`, each with the node
// below as its only child. Returns its outermost node, or `node` when there is none.
NodeId placement_top(const SceneGraph& scene, NodeId node);

// The node a drag in `mode` edits for the object `selected`, by the placement rule the
// Python client follows too: the object itself when it is a transform of the right kind;
// for translate and rotate the outermost node of its placement when that is a
// rigid_transform (a move is never scaled by a scale inside it); for scale the `scale`
// right above it when that wraps it alone (it scales in place). Else nothing: a node of
// kind_to_insert must be inserted, above placement_top for translate and rotate, right
// above `selected` for scale (node_to_insert_above).
std::optional<NodeId> manipulated_node(const SceneGraph& scene, NodeId selected,
                                       ManipulatorMode mode);
NodeKind kind_to_insert(ManipulatorMode mode);
NodeId node_to_insert_above(const SceneGraph& scene, NodeId selected, ManipulatorMode mode);

// -- the math of a drag (§5.7.1–5.7.3) --

// The parameter s of the point c + s·axis on the axis line closest to the ray (the
// closest points between two lines); nullopt when ray and axis are (nearly) parallel.
std::optional<float> closest_on_axis(const Ray& ray, glm::vec3 center, glm::vec3 axis);
// Where the ray meets the plane through `center` with normal `axis`.
std::optional<glm::vec3> on_plane(const Ray& ray, glm::vec3 center, glm::vec3 axis);
// The signed angle (radians, right-handed about `axis`) from `from` to `to`, both points
// on the wheel's plane, seen from `center` (§5.7.2).
float wheel_angle(glm::vec3 center, glm::vec3 axis, glm::vec3 from, glm::vec3 to);

// Size of the manipulator in world units: a constant number of pixels on screen.
float manipulator_size(const Camera& camera, glm::vec3 center, int viewport_height);
constexpr float kManipulatorPixels = 90.0f;

struct ManipulatorLook {
  ManipulatorMode mode = ManipulatorMode::kNone;
  glm::vec3 center{0.0f};
  Handle hovered = Handle::kNone;
  Handle active = Handle::kNone;
};
// Two draws for one camera and cell: the handles enlarged, writing only ids (easy to
// grab), then the visible handles (colours and ids), both on top of the scene.
std::vector<OverlayDraw> build_manipulator(const ManipulatorLook& look, const Camera& camera,
                                           int width, int height);

}  // namespace dfm::scene
