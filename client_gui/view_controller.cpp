#include "view_controller.h"

#include <GLFW/glfw3.h>

#include "camera_math.h"

namespace dfm::gui {
namespace {

// Hovers go out at most this often: each one may cost the server a frame.
constexpr std::chrono::milliseconds kHoverInterval{60};
// After the last wheel step the zoom is over and a full-quality frame is asked for.
constexpr std::chrono::milliseconds kWheelSettle{250};

}  // namespace

ViewController::ViewController(Commands& commands, ViewerModel& viewer, std::string& save_path)
    : commands_(commands), viewer_(viewer), save_path_(save_path) {}

v1::ViewerMode ViewController::effective_mode(int mods) const {
  if (!(mods & GLFW_MOD_CONTROL)) return viewer_.mode;
  // Ctrl maps the mouse to the selection mode in camera mode and to the camera mode in
  // every other mode (§5.2.1), for a continuous workflow.
  return viewer_.mode == v1::MODE_CAMERA ? v1::MODE_SELECT : v1::MODE_CAMERA;
}

bool ViewController::manipulator_mode() const {
  return viewer_.mode == v1::MODE_TRANSLATE || viewer_.mode == v1::MODE_ROTATE ||
         viewer_.mode == v1::MODE_SCALE;
}

void ViewController::start_camera_drag(Gesture g, const InputEvent& e, int cell) {
  gesture_ = g;
  gesture_button_ = e.button;
  gesture_cell_ = cell;
  last_window_ = e.pos;
}

void ViewController::on_button(const InputEvent& e) {
  if (!mapping_.valid()) return;
  const glm::vec2 p = mapping_.to_frame(e.pos);
  if (e.press) {
    if (gesture_ != Gesture::kNone) return;  // a second button during a drag: ignored
    const std::vector<CellRect> cells =
        layout_rects(viewer_.layout, mapping_.frame_width, mapping_.frame_height,
                     viewer_.split_x, viewer_.split_y);
    const int cell = cell_at(cells, p);
    if (cell < 0) return;  // on the letterbox bars
    viewer_.active_cell = cell;
    if (e.button != MouseButton::kLeft) {
      start_camera_drag(Gesture::kPan, e, cell);  // right (or middle) drag pans, any mode
      return;
    }
    if (effective_mode(e.mods) == v1::MODE_CAMERA) {
      start_camera_drag(Gesture::kOrbit, e, cell);
      return;
    }
    gesture_ = Gesture::kClickPending;
    gesture_button_ = e.button;
    gesture_cell_ = cell;
    click_frame_ = latest_frame_ = p;
    released_early_ = false;
    hover_due_ = false;
    const uint64_t serial = ++click_serial_;
    // In a manipulator mode with something selected the press may grab a handle (BEGIN);
    // otherwise, or when it grabs nothing, it is a pick (a miss deselects).
    const bool try_manipulator =
        effective_mode(e.mods) != v1::MODE_SELECT && manipulator_mode() && viewer_.selected != 0;
    commands_.click(p, try_manipulator,
                    [this, serial](const ClickResult& r) { click_answered(serial, r); });
    return;
  }
  // Release.
  if (e.button != gesture_button_) return;
  switch (gesture_) {
    case Gesture::kOrbit:
    case Gesture::kPan:
      commands_.send_cameras(false);  // the drag is over: a full-quality frame follows
      gesture_ = Gesture::kNone;
      break;
    case Gesture::kClickPending:
      latest_frame_ = p;
      released_early_ = true;  // the answer finishes the gesture
      break;
    case Gesture::kManipulate:
      commands_.manipulate(v1::ManipulateRequest::DRAG, p);
      commands_.manipulate(v1::ManipulateRequest::END, p);
      gesture_ = Gesture::kNone;
      break;
    case Gesture::kHeldAfterPick:
      gesture_ = Gesture::kNone;
      break;
    case Gesture::kNone: break;
  }
}

void ViewController::click_answered(uint64_t serial, const ClickResult& r) {
  if (serial != click_serial_ || gesture_ != Gesture::kClickPending) return;
  if (r.handle != v1::HANDLE_NONE) {
    // A handle was grabbed: catch up with where the cursor went meanwhile.
    if (latest_frame_ != click_frame_ || released_early_)
      commands_.manipulate(v1::ManipulateRequest::DRAG, latest_frame_);
    if (released_early_) {
      commands_.manipulate(v1::ManipulateRequest::END, latest_frame_);
      gesture_ = Gesture::kNone;
    } else {
      gesture_ = Gesture::kManipulate;
    }
    return;
  }
  gesture_ = released_early_ ? Gesture::kNone : Gesture::kHeldAfterPick;
}

void ViewController::on_move(const InputEvent& e) {
  if (!mapping_.valid()) return;
  const glm::vec2 p = mapping_.to_frame(e.pos);
  const glm::vec2 d_window = e.pos - last_window_;
  last_window_ = e.pos;
  switch (gesture_) {
    case Gesture::kOrbit: {
      if (v1::Camera* c = viewer_.cell_camera_ptr(gesture_cell_)) {
        if (orbit(c, d_window.x, d_window.y)) commands_.send_cameras(true);
      }
      break;
    }
    case Gesture::kPan: {
      v1::Camera* c = viewer_.cell_camera_ptr(gesture_cell_);
      if (!c) break;
      // Pan in frame pixels so the scene follows the cursor whatever the letterbox scale.
      const float s = float(mapping_.frame_width) / mapping_.image.w;
      const std::vector<CellRect> cells =
          layout_rects(viewer_.layout, mapping_.frame_width, mapping_.frame_height,
                     viewer_.split_x, viewer_.split_y);
      const int h = gesture_cell_ < int(cells.size()) ? cells[size_t(gesture_cell_)].h : mapping_.frame_height;
      pan(c, d_window.x * s, d_window.y * s, h);
      commands_.send_cameras(true);
      break;
    }
    case Gesture::kClickPending: latest_frame_ = p; break;
    case Gesture::kManipulate:
      latest_frame_ = p;
      commands_.manipulate(v1::ManipulateRequest::DRAG, p);
      break;
    case Gesture::kHeldAfterPick: break;
    case Gesture::kNone:
      if (manipulator_mode() && viewer_.selected && commands_.manipulators_supported() &&
          mapping_.image.contains(e.pos)) {
        hover_due_ = true;
        hover_at_ = p;
      }
      break;
  }
}

void ViewController::on_scroll(const InputEvent& e) {
  if (!mapping_.valid() || e.scroll == 0.0f) return;
  const glm::vec2 p = mapping_.to_frame(e.pos);
  const int cell = cell_at(layout_rects(viewer_.layout, mapping_.frame_width, mapping_.frame_height,
                     viewer_.split_x, viewer_.split_y), p);
  if (cell < 0) return;
  v1::Camera* c = viewer_.cell_camera_ptr(cell);
  if (!c) return;
  zoom(c, e.scroll);
  commands_.send_cameras(true);
  wheel_settle_pending_ = true;
  wheel_settle_at_ = Clock::now() + kWheelSettle;
}

bool ViewController::on_key(const InputEvent& e) {
  if (!e.press) return false;
  const bool ctrl = e.mods & GLFW_MOD_CONTROL, shift = e.mods & GLFW_MOD_SHIFT;
  if (ctrl) {
    switch (e.key) {
      case GLFW_KEY_Z:
        if (shift) commands_.redo();
        else commands_.undo();
        return true;
      case GLFW_KEY_Y: commands_.redo(); return true;
      case GLFW_KEY_S: commands_.save_scene(save_path_); return true;
      default: return false;
    }
  }
  switch (e.key) {
    case GLFW_KEY_Q: commands_.set_mode(v1::MODE_SELECT); return true;
    case GLFW_KEY_W: commands_.set_mode(v1::MODE_TRANSLATE); return true;
    case GLFW_KEY_E: commands_.set_mode(v1::MODE_ROTATE); return true;
    case GLFW_KEY_R: commands_.set_mode(v1::MODE_SCALE); return true;
    case GLFW_KEY_C: commands_.set_mode(v1::MODE_CAMERA); return true;
    case GLFW_KEY_F: commands_.frame_selection(); return true;
    case GLFW_KEY_DELETE: commands_.delete_selected(); return true;
    case GLFW_KEY_ESCAPE:
      if (gesture_ == Gesture::kManipulate) {
        commands_.manipulate(v1::ManipulateRequest::CANCEL, latest_frame_);
        gesture_ = Gesture::kHeldAfterPick;  // the button is still down; its release ends it
        return true;
      }
      return false;
    default: return false;
  }
}

void ViewController::tick(Clock::time_point now) {
  if (hover_due_ && gesture_ == Gesture::kNone && now - last_hover_sent_ >= kHoverInterval) {
    commands_.hover(hover_at_);
    last_hover_sent_ = now;
    hover_due_ = false;
  }
  if (wheel_settle_pending_ && now >= wheel_settle_at_) {
    wheel_settle_pending_ = false;
    commands_.send_cameras(false);
  }
}

}  // namespace dfm::gui
