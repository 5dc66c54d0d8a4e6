// Runs a --script (client_gui/README.md, "Scripts") on the UI thread, one command at a
// time across UI frames. Lines are read on a thread of their own (a script may be a pipe
// that a test writes into as it goes); every finished command is acknowledged on stdout
// ("ok LINE" or "error LINE: reason") so a driver can wait for it.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "input.h"
#include "script.h"
#include "viewport.h"

namespace dfm::gui {

// What the runner needs from the application.
class ScriptHost {
 public:
  virtual ~ScriptHost() = default;
  virtual FrameMapping frame_mapping() const = 0;
  // Into the same path as GLFW's callbacks.
  virtual void inject(const InputEvent& event) = 0;
  virtual uint64_t frames_shown() const = 0;
  // Nothing queued or in flight, no gesture going on.
  virtual bool quiet() const = 0;
  // Asks the server for its revisions; `done` on the UI thread.
  virtual void sync(std::function<void()> done) = 0;
  // The frame on screen is full size and shows the newest viewer state and scene known.
  virtual bool frame_current() const = 0;
  // Writes the window as drawn at the end of this UI frame; `done(error)` afterwards
  // (empty error on success).
  virtual void screenshot(const std::string& path, std::function<void(const std::string&)> done) = 0;
  virtual std::string state_line() const = 0;
  // What the wait_* commands watch, all as the UI thread sees it now:
  // the link's state as `print` names it (connected, connecting, disconnected);
  virtual const char* link_name() const = 0;
  // the revision of the last scene event applied to the scene mirror;
  virtual uint64_t scene_revision() const = 0;
  // whether the GUI believes a custom shader serves (shader calls, SHADER_CHANGED events);
  virtual bool custom_shader_active() const = 0;
  // the warning before a topology edit replaces a custom shader, drawn visibly;
  virtual bool warning_shown() const = 0;
  // the Meshes page's job.
  enum class JobPhase { kNone, kRunning, kSucceeded, kFailed };
  virtual JobPhase mesh_job(std::string* result) const = 0;
  // The settings page whose contents the last UI frame drew (show_page's numbering), -1
  // before the first.
  virtual int page_shown() const = 0;
  // The tool bar's layout buttons; the settings panel's pages (Panels::show_page).
  virtual void set_layout(int layout) = 0;
  virtual void show_page(int page) = 0;
  virtual void quit() = 0;
  // A left click that ImGui sees (panel widgets), at window pixels: move, press, release
  // over the next three UI frames.
  virtual void ui_click(float x, float y) = 0;
  // A ui_click whose release the widgets have not yet seen.
  virtual bool ui_click_pending() const = 0;
  // The mouse that ImGui sees in the coming UI frame (window pixels, left button down or
  // not), until ui_mouse_end gives the real mouse back (ui_drag).
  virtual void ui_mouse(float x, float y, bool down) = 0;
  virtual void ui_mouse_end() = 0;
  // The rectangle (window pixels) of a named widget drawn last UI frame (ui_press,
  // ui_where); false when none of that name was drawn.
  virtual bool ui_item(const std::string& name, Rect* rect) const = 0;
  // Sets a named text field of an open dialog (ui_set); false when there is none.
  virtual bool ui_set(const std::string& name, const std::string& text) = 0;
  // What the status bar says instead of the frame rate ("" while frames flow).
  virtual std::string activity() const = 0;
};

class ScriptRunner {
 public:
  using Clock = std::chrono::steady_clock;
  // `source`: a file, or "-" for standard input.
  ScriptRunner(const std::string& source, ScriptHost& host);
  ~ScriptRunner();
  ScriptRunner(const ScriptRunner&) = delete;
  ScriptRunner& operator=(const ScriptRunner&) = delete;

  // Advances the current command; once per UI frame.
  void tick(Clock::time_point now);
  // Lines are waiting or a command is running (the UI loop then polls instead of waiting).
  bool busy() const;

 private:
  enum class Phase { kStart, kRunning, kSyncing, kAfterSync, kWaitingScreenshot };

  void read_lines(int fd);
  void finish(bool ok, const std::string& reason = "");
  InputEvent mouse_event(InputEvent::Type type, glm::vec2 p) const;
  glm::vec2 to_window(float x, float y) const;

  ScriptHost& host_;
  std::thread reader_;
  std::atomic<bool> stop_{false};
  mutable std::mutex mutex_;
  std::deque<std::string> lines_;
  bool eof_ = false;
  bool reported_eof_ = false;
  std::string open_error_;

  std::optional<ScriptCommand> current_;
  Phase phase_ = Phase::kStart;
  int step_ = 0;
  uint64_t frames_at_start_ = 0;
  Clock::time_point started_{}, deadline_{}, quiet_since_{};
  bool quiet_seen_ = false;
  bool window_coords_ = false;  // `coords window`; frame pixels by default
  int held_mods_ = 0;           // modifiers held by key_down
  Rect item_rect_;                // ui_press, ui_where: the widget's rectangle last tick
  bool have_item_rect_ = false;
  std::string screenshot_error_;
  bool screenshot_done_ = false;
};

}  // namespace dfm::gui
