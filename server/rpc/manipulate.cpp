// RenderEngine::manipulate: manipulator drags (§5.7, dfm.proto Manipulate). It runs on the
// render thread because the handle under the cursor is read from the viewer's id target;
// the math is scene/manipulator.h's, the edits go through the SceneHost like any other
// client's (one undo group per drag).
#include <algorithm>
#include <cmath>

#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>

#include "rpc/render_engine.h"

namespace dfm::rpc {

using scene::Handle;
using scene::ManipulatorMode;
using scene::Result;
using scene::Status;

namespace {

const char* mode_verb(ManipulatorMode m) {
  switch (m) {
    case ManipulatorMode::kTranslate: return "Translate";
    case ManipulatorMode::kRotate: return "Rotate";
    case ManipulatorMode::kScale: return "Scale";
    default: return "Edit";
  }
}

glm::vec3 vec3_of(const std::vector<float>& v) { return {v[0], v[1], v[2]}; }

// The pixel (x, y, rows from the top) of a world point in a width x height cell.
glm::vec2 project(const scene::Camera& camera, glm::vec3 p, int width, int height) {
  const glm::vec4 clip = scene::projection_matrix(camera, float(width) / float(height)) *
                         scene::view_matrix(camera) * glm::vec4(p, 1.0f);
  const glm::vec2 ndc = glm::vec2(clip) / clip.w;
  return {(ndc.x * 0.5f + 0.5f) * float(width), (0.5f - ndc.y * 0.5f) * float(height)};
}

}  // namespace

void RenderEngine::manipulate(uint32_t viewer, Phase phase, float x, float y, uint32_t handle,
                              ManipulateDone done) {
  post([this, viewer, phase, x, y, handle, done = std::move(done)](bool alive) {
    if (!alive) return done(Status::precondition("the server is shutting down"));
    if (!std::isfinite(x) || !std::isfinite(y)) return done(Status::invalid("non-finite cursor"));
    if (handle > uint32_t(Handle::kScaleUniform)) {
      return done(Status::invalid("unknown manipulator handle " + std::to_string(handle)));
    }
    std::optional<ViewerSnapshot> v = viewers_.snapshot(viewer);
    if (!v) return done(Status::not_found("no viewer with id " + std::to_string(viewer)));
    ServedViewer& book = served_[viewer];
    Drag& drag = book.drag;
    const EditOrigin origin{viewer, true};
    ManipulateResult out;
    auto set_state = [&](uint32_t hovered, uint32_t active) {
      if (v->state.hovered == Handle(hovered) && v->state.active == Handle(active)) return;
      (void)viewers_.update(viewer, [hovered, active](ViewerState& s) {
        s.hovered = Handle(hovered);
        s.active = Handle(active);
        return Status();
      }, phase == Phase::kDrag);
    };
    auto report = [&](NodeId node) {
      out.node = node;
      out.revision = host_.revision();
      std::shared_ptr<const scene::SceneGraph> g = host_.snapshot();
      if (const scene::Node* n = g->find(node)) {
        if (n->kind == scene::NodeKind::kRigidTransform) {
          out.translation = vec3_of(g->param(node, "translation"));
          const std::vector<float> q = g->param(node, "rotation");
          out.rotation = {q[0], q[1], q[2], q[3]};
        } else if (n->kind == scene::NodeKind::kScale) {
          out.scale = vec3_of(g->param(node, "factors"));
        }
        out.center = scene::manipulator_center(*g, node);
      }
    };

    // The handle under the cursor, from the id target of the viewer's full-size frame.
    auto handle_under = [&](size_t* cell) -> uint32_t {
      std::string error;
      if (!ensure_pick(*v, book, &error)) return 0;
      Result<PickResult> hit = pick_in(book.pick, int(x), int(y));
      if (!hit.ok()) return 0;
      *cell = hit.value().cell;
      return uint32_t(scene::handle_of_id(hit.value().node));
    };

    switch (phase) {
      case Phase::kHover: {
        size_t cell = 0;
        out.handle = drag.active ? drag.handle : handle_under(&cell);
        if (!drag.active) set_state(out.handle, 0);
        return done(out);
      }
      case Phase::kBegin: {
        const ManipulatorMode mode = manipulator_mode(v->state.mode);
        if (mode == ManipulatorMode::kNone || !v->state.selected || drag.active) return done(out);
        size_t cell = 0;
        const uint32_t under = handle_under(&cell);
        const uint32_t h = handle ? handle : under;
        if (!h || scene::mode_of(Handle(h)) != mode) return done(out);  // a click, not a drag
        if (book.pick.cells.empty()) {
          return done(Status::precondition("the viewer has no rendered frame to drag in"));
        }
        std::shared_ptr<const scene::SceneGraph> g = host_.snapshot();
        const scene::Node* selected = g->find(v->state.selected);
        if (!selected) return done(Status::not_found("the selected node no longer exists"));
        drag = Drag{};
        drag.handle = h;
        const std::string label = std::string(mode_verb(mode)) + " " + selected->name;
        host_.begin_group(label, origin);
        std::optional<NodeId> node = scene::manipulated_node(*g, selected->id, mode);
        if (!node) {  // insert the transform the mode needs above the object
          scene::AddNodeRequest add;
          add.kind = scene::kind_to_insert(mode);
          add.adopt = {scene::node_to_insert_above(*g, selected->id, mode)};
          Result<AddResult> added = host_.add_node(add, origin);
          if (!added.ok()) {
            host_.end_group(origin);
            return done(added.status());
          }
          node = added.value().id;
          drag.edited = true;
          g = host_.snapshot();
        }
        drag.node = *node;
        drag.cell = std::min(cell, book.pick.cells.size() - 1);
        const render::ViewCell& view_cell = book.pick.cells[drag.cell];
        drag.rect = CellRect{view_cell.x, view_cell.y, view_cell.width, view_cell.height};
        drag.camera = view_cell.camera;
        drag.center = scene::manipulator_center(*g, drag.node);
        const scene::Node& n = g->node(drag.node);
        const glm::mat3 parent = glm::mat3(scene::node_to_world(*g, n.parent));
        drag.to_parent = glm::inverse(parent);
        if (n.kind == scene::NodeKind::kRigidTransform) {
          drag.translation0 = vec3_of(g->param(drag.node, "translation"));
          const std::vector<float> q = g->param(drag.node, "rotation");
          drag.rotation0 = glm::quat(q[3], q[0], q[1], q[2]);
          drag.axis = scene::handle_axis(Handle(h));
        } else {
          drag.factors0 = vec3_of(g->param(drag.node, "factors"));
          // Scale handles act along the scale node's own axes, as seen in the world.
          const glm::vec3 local = scene::handle_axis(Handle(h));
          drag.axis = glm::length(local) > 0 ? glm::normalize(parent * local) : local;
        }
        const scene::Ray ray = scene::pixel_ray(drag.camera, x - float(drag.rect.x),
                                                y - float(drag.rect.y), drag.rect.width,
                                                drag.rect.height);
        bool ok = true;
        if (mode == ManipulatorMode::kRotate) {
          const auto p = scene::on_plane(ray, drag.center, drag.axis);
          ok = p.has_value();
          if (p) drag.grab_point = *p;
        } else if (Handle(h) == Handle::kScaleUniform) {
          const glm::vec2 c = project(drag.camera, drag.center, drag.rect.width, drag.rect.height);
          drag.grab_radius = glm::length(glm::vec2(x - float(drag.rect.x), y - float(drag.rect.y)) - c);
          ok = drag.grab_radius > 1.0f;
        } else {
          const auto s = scene::closest_on_axis(ray, drag.center, drag.axis);
          ok = s.has_value() && (mode != ManipulatorMode::kScale || std::abs(*s) > 1e-4f);
          if (s) drag.grab_s = *s;
        }
        if (!ok) {  // the handle is seen edge-on: nothing sensible to drag
          host_.end_group(origin);
          if (drag.edited) (void)host_.undo(origin);
          drag = Drag{};
          return done(out);
        }
        drag.active = true;
        set_state(0, h);
        out.handle = h;
        report(drag.node);
        return done(out);
      }
      case Phase::kDrag: {
        if (!drag.active) return done(Status::precondition("no manipulator drag is in progress"));
        out.handle = drag.handle;
        const ManipulatorMode mode = scene::mode_of(Handle(drag.handle));
        const scene::Ray ray = scene::pixel_ray(drag.camera, x - float(drag.rect.x),
                                                y - float(drag.rect.y), drag.rect.width,
                                                drag.rect.height);
        scene::ParamList params;
        if (mode == ManipulatorMode::kTranslate) {
          // §5.7.1: the grabbed point of the arrow follows the cursor's ray.
          if (const auto s = scene::closest_on_axis(ray, drag.center, drag.axis)) {
            const glm::vec3 t = drag.translation0 + drag.to_parent * (drag.axis * (*s - drag.grab_s));
            params.push_back({"translation", {t.x, t.y, t.z}});
          }
        } else if (mode == ManipulatorMode::kRotate) {
          // §5.7.2: the angle between grab and cursor on the wheel's plane, composed as a
          // quaternion about the wheel's axis (in the parent's frame).
          if (const auto p = scene::on_plane(ray, drag.center, drag.axis)) {
            drag.last_angle = scene::wheel_angle(drag.center, drag.axis, drag.grab_point, *p);
            const glm::vec3 axis = glm::normalize(drag.to_parent * drag.axis);
            const glm::quat q = glm::normalize(glm::angleAxis(drag.last_angle, axis) * drag.rotation0);
            params.push_back({"rotation", {q.x, q.y, q.z, q.w}});
          }
        } else if (mode == ManipulatorMode::kScale) {
          // §5.7.3: the stretch ratio along the handle, or of screen distances from the
          // centre for the uniform handle.
          std::optional<float> ratio;
          if (Handle(drag.handle) == Handle::kScaleUniform) {
            const glm::vec2 c = project(drag.camera, drag.center, drag.rect.width, drag.rect.height);
            ratio = glm::length(glm::vec2(x - float(drag.rect.x), y - float(drag.rect.y)) - c) /
                    drag.grab_radius;
          } else if (const auto s = scene::closest_on_axis(ray, drag.center, drag.axis)) {
            ratio = *s / drag.grab_s;
          }
          if (ratio) {
            drag.last_factor = std::clamp(*ratio, 0.01f, 100.0f);
            glm::vec3 f = drag.factors0;
            if (Handle(drag.handle) == Handle::kScaleUniform) {
              f *= drag.last_factor;
            } else {
              f[int((drag.handle - uint32_t(Handle::kScaleX)) % 3)] *= drag.last_factor;
            }
            f = glm::clamp(f, glm::vec3(1e-3f), glm::vec3(1e3f));
            params.push_back({"factors", {f.x, f.y, f.z}});
          }
        }
        if (!params.empty()) {
          Result<uint64_t> r = host_.set_params(drag.node, params, origin);
          if (!r.ok()) return done(r.status());
          drag.edited = true;
        }
        viewers_.mark_interacting(viewer);
        report(drag.node);
        out.angle_degrees = glm::degrees(drag.last_angle);
        out.factor = drag.last_factor;
        return done(out);
      }
      case Phase::kEnd:
      case Phase::kCancel: {
        if (!drag.active) return done(out);
        out.handle = drag.handle;
        host_.end_group(origin);
        if (phase == Phase::kCancel && drag.edited) (void)host_.undo(origin);
        const NodeId node = drag.node;
        out.angle_degrees = glm::degrees(drag.last_angle);
        out.factor = drag.last_factor;
        drag = Drag{};
        set_state(0, 0);
        report(node);
        return done(out);
      }
    }
  });
}

}  // namespace dfm::rpc
