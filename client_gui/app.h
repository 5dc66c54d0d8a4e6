// dfm-gui's main window (§5.2): a GLFW window with Dear ImGui, the streamed frame in the
// middle, panels around it. Owns the models, the connection and the controllers, and runs
// the UI loop; all network work happens on Connection's threads.
#pragma once

#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <string>

#include "commands.h"
#include "connection.h"
#include "input.h"
#include "panels.h"
#include "scene_mirror.h"
#include "script_runner.h"
#include "view_controller.h"
#include "viewer_model.h"
#include "viewport.h"

struct GLFWwindow;

namespace dfm::gui {

struct AppOptions {
  std::string server = "127.0.0.1:50051";
  std::string token;
  std::string ca_cert_pem;          // --ca-cert FILE's contents: TLS when not empty
  std::string script;               // --script FILE or "-"
  std::string save_path = "scene.json";
  int width = 1280, height = 800;   // window size in screen coordinates
};

class App : public ScriptHost {
 public:
  explicit App(AppOptions options);
  ~App() override;
  App(const App&) = delete;
  App& operator=(const App&) = delete;

  // Opens the window and runs until it closes or a script quits; the exit status.
  int run();

  // ScriptHost
  FrameMapping frame_mapping() const override { return controller_.mapping(); }
  void inject(const InputEvent& event) override { dispatch(event); }
  uint64_t frames_shown() const override { return stats_.frames; }
  bool quiet() const override;
  void sync(std::function<void()> done) override { commands_.sync(std::move(done)); }
  bool frame_current() const override;
  void screenshot(const std::string& path, std::function<void(const std::string&)> done) override;
  std::string state_line() const override;
  const char* link_name() const override;
  uint64_t scene_revision() const override { return scene_.revision(); }
  bool custom_shader_active() const override { return commands_.custom_shader_active(); }
  bool warning_shown() const override { return panels_.warning_shown(); }
  JobPhase mesh_job(std::string* result) const override;
  int page_shown() const override { return panels_.page_shown(); }
  void quit() override { quit_ = true; }
  void set_layout(int layout) override { commands_.send_layout(v1::Layout(layout)); }
  void show_page(int page) override { panels_.show_page(page); }
  void ui_click(float x, float y) override {
    ui_click_pos_ = glm::vec2(x, y);
    ui_click_phase_ = 3;
  }
  bool ui_click_pending() const override { return ui_click_phase_ > 0; }
  void ui_mouse(float x, float y, bool down) override {
    ui_mouse_pos_ = glm::vec2(x, y);
    ui_mouse_down_ = down;
    ui_mouse_held_ = true;
  }
  void ui_mouse_end() override { ui_mouse_held_ = false; }

 private:
  using Clock = std::chrono::steady_clock;

  bool open_window(std::string* error);
  void close_window();
  void ui_frame();
  void dispatch(const InputEvent& event);
  void show_frame(DecodedFrame frame);
  void draw_view(const Rect& view);
  void sync_viewer_size(const Rect& view);
  std::string write_screenshot(const std::string& path);

  void session_started(const SessionInfo& info);
  void session_lost(const std::string& reason);
  void scene_event(const v1::SceneEvent& event);

  static void on_mouse_button(GLFWwindow* w, int button, int action, int mods);
  static void on_cursor_pos(GLFWwindow* w, double x, double y);
  static void on_scroll(GLFWwindow* w, double dx, double dy);
  static void on_key(GLFWwindow* w, int key, int scancode, int action, int mods);
  static void on_char(GLFWwindow* w, unsigned int c);

  AppOptions options_;
  // The connection is stopped first in ~App: its threads run jobs that refer to the
  // models and commands below.
  std::unique_ptr<Connection> connection_;
  ViewerModel viewer_;
  SceneMirror scene_;
  CatalogueIndex catalogue_;
  std::string save_path_;
  Commands commands_;
  ViewController controller_;
  Panels panels_;
  std::unique_ptr<ScriptRunner> script_;

  GLFWwindow* window_ = nullptr;
  bool imgui_ready_ = false;
  unsigned int texture_ = 0;
  bool have_frame_ = false;
  v1::Frame shown_;               // meta of the frame on screen
  FrameStats stats_;
  std::deque<Clock::time_point> frame_times_;  // the last second's frames, for fps
  uint64_t sessions_seen_ = 0;
  int mods_ = 0;                  // modifiers held, from key events
  unsigned int pressed_buttons_ = 0;  // presses the view took (so it gets their releases)
  Rect view_rect_;                // the modeling view, window pixels
  int desired_width_ = 0, desired_height_ = 0;  // the view in framebuffer pixels
  int frames_since_open_request_ = 0;
  bool quit_ = false;
  glm::vec2 ui_click_pos_{0.0f};  // a scripted click for ImGui (ui_click)
  int ui_click_phase_ = 0;         // 3 move, 2 press, 1 release, 0 none
  glm::vec2 ui_mouse_pos_{0.0f};   // a scripted mouse for ImGui, frame by frame (ui_drag)
  bool ui_mouse_down_ = false;
  bool ui_mouse_held_ = false;     // ui_mouse_pos_/down_ replace the real mouse
  std::string screenshot_path_;
  std::function<void(const std::string&)> screenshot_done_;
};

}  // namespace dfm::gui
