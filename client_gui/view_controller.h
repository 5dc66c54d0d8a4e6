// The controller of the central modeling view (§5.2.1 "Interaction Tasks", §5.6, §5.7):
// turns mouse and key events into camera moves, picks and manipulator drags. It never
// waits for an answer: a click sends one job and the drag goes on with what is known;
// the answer decides later whether the drag is a manipulator drag.
#pragma once

#include <chrono>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "commands.h"
#include "input.h"
#include "viewer_model.h"
#include "viewport.h"

namespace dfm::gui {

class ViewController {
 public:
  ViewController(Commands& commands, ViewerModel& viewer, std::string& save_path);

  // Where the frame is drawn this UI frame (window pixels) and the viewer's full size.
  void set_mapping(const FrameMapping& mapping) { mapping_ = mapping; }
  const FrameMapping& mapping() const { return mapping_; }

  void on_button(const InputEvent& e);
  void on_move(const InputEvent& e);
  void on_scroll(const InputEvent& e);
  // Keys of §5.2 and the usual shortcuts; false when the key means nothing here.
  bool on_key(const InputEvent& e);
  // Time-based work: throttled hovers, the end of a wheel zoom.
  void tick(std::chrono::steady_clock::time_point now);

  // A gesture is in progress (a button held, or a click waiting for its answer).
  bool busy() const { return gesture_ != Gesture::kNone || wheel_settle_pending_; }
  // For the status bar: what the left button does now, Ctrl included (§5.2.1).
  v1::ViewerMode effective_mode(int mods) const;

 private:
  enum class Gesture { kNone, kOrbit, kPan, kClickPending, kManipulate, kHeldAfterPick };

  void start_camera_drag(Gesture g, const InputEvent& e, int cell);
  void click_answered(uint64_t click, const ClickResult& r);
  bool manipulator_mode() const;

  Commands& commands_;
  ViewerModel& viewer_;
  std::string& save_path_;
  FrameMapping mapping_;

  Gesture gesture_ = Gesture::kNone;
  MouseButton gesture_button_ = MouseButton::kLeft;
  int gesture_cell_ = 0;
  glm::vec2 last_window_{0.0f};
  glm::vec2 latest_frame_{0.0f};  // newest cursor position in frame pixels
  glm::vec2 click_frame_{0.0f};
  bool released_early_ = false;   // button up before the click's answer arrived
  uint64_t click_serial_ = 0;

  using Clock = std::chrono::steady_clock;
  bool hover_due_ = false;
  glm::vec2 hover_at_{0.0f};
  Clock::time_point last_hover_sent_{};
  bool wheel_settle_pending_ = false;
  Clock::time_point wheel_settle_at_{};
};

}  // namespace dfm::gui
