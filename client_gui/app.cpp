#include "app.h"

// GLFW's header brings the GL 1.x declarations the texture and the readback need.
#include <GLFW/glfw3.h>
#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_opengl3.h>
#include <imgui.h>
#include <stb_image_write.h>

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstdio>
#include <vector>

namespace dfm::gui {
namespace {

constexpr int kMaxViewerSide = 4096;  // dfm.proto: 1..4096

App* self(GLFWwindow* w) { return static_cast<App*>(glfwGetWindowUserPointer(w)); }

void glfw_error(int code, const char* text) { std::fprintf(stderr, "dfm-gui: GLFW %d: %s\n", code, text); }

ImVec2 im(glm::vec2 v) { return ImVec2(v.x, v.y); }

}  // namespace

App::App(AppOptions options)
    : options_(std::move(options)),
      connection_(std::make_unique<Connection>([this] {
        ConnectionOptions c;
        c.address = options_.server;
        c.token = options_.token;
        c.ca_cert_pem = options_.ca_cert_pem;
        c.client_name = "dfm-gui";
        c.wake = [] { glfwPostEmptyEvent(); };  // thread-safe in GLFW
        return c;
      }())),
      save_path_(options_.save_path),
      commands_(*connection_, viewer_, scene_, catalogue_),
      controller_(commands_, viewer_, save_path_),
      panels_(commands_, viewer_, scene_, catalogue_, save_path_) {}

App::~App() {
  // Threads first: they hold jobs that point into the members below.
  connection_.reset();
  script_.reset();
  close_window();
}

bool App::open_window(std::string* error) {
  glfwSetErrorCallback(glfw_error);
  if (!glfwInit()) {
    *error = "glfwInit failed (is DISPLAY set?)";
    return false;
  }
  glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
  glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
  glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
  const std::string title = "dfm-gui - " + options_.server;
  window_ = glfwCreateWindow(options_.width, options_.height, title.c_str(), nullptr, nullptr);
  if (!window_) {
    // An old driver without 3.3 core: take what it offers (the ImGui backend copes).
    glfwDefaultWindowHints();
    window_ = glfwCreateWindow(options_.width, options_.height, title.c_str(), nullptr, nullptr);
  }
  if (!window_) {
    *error = "cannot create a GL window";
    glfwTerminate();
    return false;
  }
  glfwMakeContextCurrent(window_);
  glfwSwapInterval(1);
  glfwSetWindowUserPointer(window_, this);
  // Our callbacks forward to ImGui's and then to the modeling view (dispatch).
  glfwSetMouseButtonCallback(window_, on_mouse_button);
  glfwSetCursorPosCallback(window_, on_cursor_pos);
  glfwSetScrollCallback(window_, on_scroll);
  glfwSetKeyCallback(window_, on_key);
  glfwSetCharCallback(window_, on_char);
  glfwSetWindowFocusCallback(window_, ImGui_ImplGlfw_WindowFocusCallback);
  glfwSetCursorEnterCallback(window_, ImGui_ImplGlfw_CursorEnterCallback);

  IMGUI_CHECKVERSION();
  ImGui::CreateContext();
  ImGuiIO& io = ImGui::GetIO();
  io.IniFilename = nullptr;  // no imgui.ini beside the user's files; the layout is fixed
  ImGui::StyleColorsDark();
  ImGui_ImplGlfw_InitForOpenGL(window_, false);
  ImGui_ImplOpenGL3_Init(nullptr);
  imgui_ready_ = true;

  glGenTextures(1, &texture_);
  glBindTexture(GL_TEXTURE_2D, texture_);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  return true;
}

void App::close_window() {
  if (!window_) return;
  if (texture_) glDeleteTextures(1, &texture_);
  texture_ = 0;
  if (imgui_ready_) {
    ImGui_ImplOpenGL3_Shutdown();
    ImGui_ImplGlfw_Shutdown();
    ImGui::DestroyContext();
    imgui_ready_ = false;
  }
  glfwDestroyWindow(window_);
  window_ = nullptr;
  glfwTerminate();
}

int App::run() {
  std::string error;
  if (!open_window(&error)) {
    std::fprintf(stderr, "dfm-gui: %s\n", error.c_str());
    return 1;
  }
  connection_->on_session_started = [this](const SessionInfo& i) { session_started(i); };
  connection_->on_session_lost = [this](const std::string& r) { session_lost(r); };
  connection_->on_scene_event = [this](const v1::SceneEvent& e) { scene_event(e); };
  {
    // The first viewer opens at about the size the view will have; set_size corrects it.
    v1::OpenViewerRequest open;
    int fw = 0, fh = 0;
    glfwGetFramebufferSize(window_, &fw, &fh);
    open.set_width(uint32_t(std::clamp(fw * 2 / 3, 1, kMaxViewerSide)));
    open.set_height(uint32_t(std::clamp(fh * 4 / 5, 1, kMaxViewerSide)));
    open.mutable_quality()->set_encoding(v1::ENCODING_JPEG);
    open.mutable_quality()->set_subsample_while_interacting(true);
    connection_->set_open_request(open);
  }
  connection_->start();
  if (!options_.script.empty()) script_ = std::make_unique<ScriptRunner>(options_.script, *this);

  while (!quit_ && !glfwWindowShouldClose(window_)) {
    const bool hurry = (script_ && script_->busy()) || controller_.busy() || connection_->pending() > 0;
    // Input, frames and RPC results wake the loop at once (glfwPostEmptyEvent); the timeout
    // only paces what moves by itself: a script, throttled hovers, the retry countdown.
    // (At most ~60 idle redraws a second: under Xvfb the window's GL is llvmpipe, on the
    // same cores as the server's renderer.)
    glfwWaitEventsTimeout(hurry ? 0.016 : 0.1);
    ui_frame();
  }
  connection_.reset();
  return 0;
}

// ---------------------------------------------------------------------------------------

void App::session_started(const SessionInfo& info) {
  const bool reconnect = sessions_seen_ > 0 && !viewer_.cameras.empty();
  const uint32_t previous_selection = viewer_.selected;
  ++sessions_seen_;
  catalogue_.reset(info.catalogue);
  commands_.on_new_session();
  scene_.clear();  // a SNAPSHOT follows on the new scene stream
  viewer_.adopt(info.viewer, reconnect);
  viewer_.width = int(info.viewer.width());
  viewer_.height = int(info.viewer.height());
  if (reconnect) {
    commands_.restore_viewer_state();
    if (previous_selection) commands_.select(previous_selection);
  }
  commands_.notify("connected: viewer " + std::to_string(info.viewer.viewer_id()) + " on " +
                       info.server.gl_renderer(), false);
  std::printf("viewer %u\n", info.viewer.viewer_id());
  std::fflush(stdout);
}

void App::session_lost(const std::string& reason) {
  viewer_.viewer_id = 0;  // commands become no-ops until the next session
  commands_.notify(reason, true);
}

void App::scene_event(const v1::SceneEvent& event) {
  if (!scene_.apply(event)) return;  // before the snapshot; the stream starts with one
  if (event.kind() == v1::SceneEvent::COMPILE_FAILED)
    commands_.notify("the shader did not compile (see Scene page)", true);
  if (event.kind() == v1::SceneEvent::SHADER_CHANGED) {
    commands_.set_custom_shader_active(event.message().find("custom shader is serving") !=
                                       std::string::npos);
    commands_.notify(event.message(), false);
  }
}

// ---------------------------------------------------------------------------------------

void App::show_frame(DecodedFrame frame) {
  glBindTexture(GL_TEXTURE_2D, texture_);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  glTexImage2D(GL_TEXTURE_2D, 0, GL_RGB8, frame.width, frame.height, 0, GL_RGB, GL_UNSIGNED_BYTE,
               frame.rgb.data());
  shown_ = std::move(frame.meta);
  have_frame_ = true;
  // Acknowledged once it is on the GPU: the server renders the next one only then
  // (pacing, SubscribeFramesRequest.max_unacked).
  if (viewer_.viewer_id) connection_->ack(viewer_.viewer_id, shown_.sequence());
  const Clock::time_point now = Clock::now();
  frame_times_.push_back(now);
  ++stats_.frames;
  stats_.width = frame.width;
  stats_.height = frame.height;
  stats_.reduced = shown_.reduced();
  stats_.render_ms = shown_.render_ms();
  stats_.program_error = shown_.program_error();
}

void App::sync_viewer_size(const Rect& view) {
  int ww = 0, wh = 0, fw = 0, fh = 0;
  glfwGetWindowSize(window_, &ww, &wh);
  glfwGetFramebufferSize(window_, &fw, &fh);
  const float sx = ww > 0 ? float(fw) / float(ww) : 1.0f, sy = wh > 0 ? float(fh) / float(wh) : 1.0f;
  desired_width_ = std::clamp(int(std::lround(view.w * sx)), 1, kMaxViewerSide);
  desired_height_ = std::clamp(int(std::lround(view.h * sy)), 1, kMaxViewerSide);
  const bool changed = desired_width_ != viewer_.width || desired_height_ != viewer_.height;
  if (changed) {
    if (viewer_.viewer_id) commands_.send_size(desired_width_, desired_height_);
    else viewer_.width = desired_width_, viewer_.height = desired_height_;
  }
  if (changed || ++frames_since_open_request_ >= 30) {
    // Kept current so that a reconnect opens the viewer as it is now.
    frames_since_open_request_ = 0;
    v1::OpenViewerRequest open;
    open.set_width(uint32_t(desired_width_));
    open.set_height(uint32_t(desired_height_));
    open.set_layout(viewer_.layout);
    for (const v1::Camera& c : viewer_.cell_cameras()) *open.add_cameras() = c;
    open.mutable_quality()->set_encoding(v1::ENCODING_JPEG);
    open.mutable_quality()->set_subsample_while_interacting(true);
    connection_->set_open_request(open);
  }
}

void App::draw_view(const Rect& view) {
  ImDrawList* dl = ImGui::GetBackgroundDrawList();
  dl->AddRectFilled(ImVec2(view.x, view.y), ImVec2(view.x + view.w, view.y + view.h),
                    IM_COL32(28, 30, 34, 255));
  const FrameMapping& m = controller_.mapping();
  if (have_frame_ && m.valid()) {
    dl->AddImage(reinterpret_cast<ImTextureID>(static_cast<intptr_t>(texture_)),
                 ImVec2(m.image.x, m.image.y), ImVec2(m.image.x + m.image.w, m.image.y + m.image.h));
    // The server composes the cells into one frame; outline the active one so the user
    // knows which camera the settings page and F act on.
    if (viewer_.layout != v1::LAYOUT_SINGLE) {
      const std::vector<CellRect> cells = layout_rects(viewer_.layout, m.frame_width, m.frame_height, viewer_.split_x, viewer_.split_y);
      for (size_t i = 0; i < cells.size(); ++i) {
        const CellRect& c = cells[i];
        const glm::vec2 a = m.to_window({float(c.x), float(c.y)});
        const glm::vec2 b = m.to_window({float(c.x + c.w), float(c.y + c.h)});
        const bool active = int(i) == viewer_.active_cell;
        dl->AddRect(im(a), im(b), active ? IM_COL32(140, 190, 255, 255) : IM_COL32(20, 20, 20, 255),
                    0.0f, 0, active ? 2.0f : 1.0f);
      }
    }
  }
  const LinkStatus link = connection_->status();
  std::string text;
  if (link.state == LinkState::kDisconnected) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "retrying in %.1f s", link.retry_in_s);
    text = "No connection to dfm-server at " + connection_->address() + "\n" + link.reason + "\n" + buf;
  } else if (link.state == LinkState::kConnecting && !link.reason.empty()) {
    text = "No connection to dfm-server at " + connection_->address() + "\n" + link.reason + "\nretrying now";
  } else if (link.state == LinkState::kConnecting) {
    text = "Connecting to dfm-server at " + connection_->address() + " ...";
  } else if (!have_frame_) {
    text = "Waiting for the first frame ...";
  }
  if (!text.empty()) {
    if (have_frame_ && link.state != LinkState::kConnected)  // the frame on screen is stale
      dl->AddRectFilled(ImVec2(view.x, view.y), ImVec2(view.x + view.w, view.y + view.h),
                        IM_COL32(0, 0, 0, 110));
    if (text.size() > 400) text = text.substr(0, 400) + " ...";  // gRPC's reasons can be long
    const float wrap = std::max(50.0f, view.w - 60.0f);
    ImFont* font = ImGui::GetFont();
    const float font_size = ImGui::GetFontSize();
    const ImVec2 size = font->CalcTextSizeA(font_size, FLT_MAX, wrap, text.c_str());
    const ImVec2 at(view.x + 0.5f * (view.w - size.x), view.y + 0.5f * (view.h - size.y));
    dl->AddRectFilled(ImVec2(at.x - 12, at.y - 10), ImVec2(at.x + size.x + 12, at.y + size.y + 10),
                      IM_COL32(0, 0, 0, 190), 6.0f);
    dl->AddText(font, font_size, at,
                link.state != LinkState::kConnected && !link.reason.empty() ? IM_COL32(255, 130, 110, 255)
                                                                            : IM_COL32(230, 230, 230, 255),
                text.c_str(), nullptr, wrap);
  }
}

void App::ui_frame() {
  connection_->drain_ui();
  if (std::optional<DecodedFrame> f = connection_->take_frame()) show_frame(std::move(*f));
  const Clock::time_point now = Clock::now();
  while (!frame_times_.empty() && now - frame_times_.front() > std::chrono::seconds(1))
    frame_times_.pop_front();
  stats_.fps = double(frame_times_.size());

  if (script_) script_->tick(now);
  controller_.tick(now);

  ImGui_ImplOpenGL3_NewFrame();
  ImGui_ImplGlfw_NewFrame();
  if (ui_click_phase_ > 0) {
    // A scripted click on a widget: over what the backend read from the real mouse,
    // hover first, then press, then release, one UI frame each.
    ImGuiIO& io = ImGui::GetIO();
    io.MousePos = ImVec2(ui_click_pos_.x, ui_click_pos_.y);
    io.MouseDown[0] = ui_click_phase_ == 2;
    --ui_click_phase_;
    glfwPostEmptyEvent();  // the next phase needs the next frame
  } else if (ui_mouse_held_) {
    // A scripted drag on the panels (ui_drag): the script runner sets the mouse for this
    // frame before it begins.
    ImGuiIO& io = ImGui::GetIO();
    io.MousePos = ImVec2(ui_mouse_pos_.x, ui_mouse_pos_.y);
    io.MouseDown[0] = ui_mouse_down_;
    glfwPostEmptyEvent();
  }
  ImGui::NewFrame();
  int ww = 0, wh = 0;
  glfwGetWindowSize(window_, &ww, &wh);
  const LinkStatus link = connection_->status();
  panels_.set_frame_mapping(controller_.mapping());  // last frame's: where a drop lands
  view_rect_ = panels_.draw(glm::vec2(float(ww), float(wh)), link, connection_->address(), stats_,
                            controller_.effective_mode(mods_));
  sync_viewer_size(view_rect_);
  FrameMapping mapping;
  mapping.frame_width = have_frame_ ? int(shown_.full_width()) : viewer_.width;
  mapping.frame_height = have_frame_ ? int(shown_.full_height()) : viewer_.height;
  mapping.image = letterbox(view_rect_, mapping.frame_width, mapping.frame_height);
  controller_.set_mapping(mapping);
  draw_view(view_rect_);
  ImGui::Render();

  int fw = 0, fh = 0;
  glfwGetFramebufferSize(window_, &fw, &fh);
  glViewport(0, 0, fw, fh);
  glClearColor(0.1f, 0.1f, 0.11f, 1.0f);
  glClear(GL_COLOR_BUFFER_BIT);
  ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
  if (screenshot_done_) {
    const std::string error = write_screenshot(screenshot_path_);
    auto done = std::move(screenshot_done_);
    screenshot_done_ = nullptr;
    done(error);
  }
  glfwSwapBuffers(window_);
}

// ---------------------------------------------------------------------------------------

void App::screenshot(const std::string& path, std::function<void(const std::string&)> done) {
  screenshot_path_ = path;
  screenshot_done_ = std::move(done);
}

std::string App::write_screenshot(const std::string& path) {
  int w = 0, h = 0;
  glfwGetFramebufferSize(window_, &w, &h);
  if (w <= 0 || h <= 0) return "the window has no pixels";
  std::vector<unsigned char> pixels(size_t(w) * size_t(h) * 3);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadBuffer(GL_BACK);
  glReadPixels(0, 0, w, h, GL_RGB, GL_UNSIGNED_BYTE, pixels.data());
  if (const GLenum err = glGetError(); err != GL_NO_ERROR)
    return "glReadPixels failed with GL error " + std::to_string(err);
  // GL rows run bottom to top; PNG rows top to bottom.
  std::vector<unsigned char> flipped(pixels.size());
  const size_t row = size_t(w) * 3;
  for (int y = 0; y < h; ++y)
    std::copy_n(pixels.begin() + std::ptrdiff_t(size_t(h - 1 - y) * row), row,
                flipped.begin() + std::ptrdiff_t(size_t(y) * row));
  if (!stbi_write_png(path.c_str(), w, h, 3, flipped.data(), int(row))) return "cannot write " + path;
  return "";
}

bool App::quiet() const {
  return connection_->status().state == LinkState::kConnected && viewer_.viewer_id != 0 &&
         connection_->pending() == 0 && connection_->ui_empty() && !controller_.busy() &&
         desired_width_ == viewer_.width && desired_height_ == viewer_.height;
}

bool App::frame_current() const {
  if (!have_frame_) return false;
  if (!shown_.program_error().empty()) return !shown_.reduced();  // shows the last good scene
  return !shown_.reduced() && shown_.state_revision() >= viewer_.state_revision &&
         shown_.scene_revision() >= std::max(scene_.revision(), commands_.known_scene_revision()) &&
         int(shown_.full_width()) == viewer_.width && int(shown_.full_height()) == viewer_.height;
}

const char* App::link_name() const {
  const LinkState link = connection_->status().state;
  return link == LinkState::kConnected    ? "connected"
         : link == LinkState::kConnecting ? "connecting"
                                          : "disconnected";
}

ScriptHost::JobPhase App::mesh_job(std::string* result) const {
  const MeshJob* job = panels_.mesh_job();
  if (!job) return JobPhase::kNone;
  const JobState& s = job->state();
  *result = s.result;
  // A finished job always leaves its sentence (MeshJob::start_export, start_import).
  if (s.running) return JobPhase::kRunning;
  if (s.result.empty()) return JobPhase::kNone;
  return s.error ? JobPhase::kFailed : JobPhase::kSucceeded;
}

std::string App::state_line() const {
  char buf[360];
  const FrameMapping& m = controller_.mapping();
  std::snprintf(buf, sizeof buf,
                "link=%s viewer=%u size=%dx%d mode=%d selected=%u layout=%d frames=%llu "
                "image=%.1f,%.1f,%.1fx%.1f state_revision=%llu scene_revision=%llu",
                link_name(), viewer_.viewer_id, viewer_.width, viewer_.height, int(viewer_.mode), viewer_.selected,
                int(viewer_.layout), static_cast<unsigned long long>(stats_.frames), double(m.image.x),
                double(m.image.y), double(m.image.w), double(m.image.h),
                static_cast<unsigned long long>(viewer_.state_revision),
                static_cast<unsigned long long>(scene_.revision()));
  return buf;
}

// ---------------------------------------------------------------------------------------

void App::dispatch(const InputEvent& e) {
  // Real events that ImGui wants (a click on a panel, typing in a field) stay with ImGui;
  // scripted ones never reached ImGui and aim at the view by construction.
  const ImGuiIO& io = ImGui::GetIO();
  switch (e.type) {
    case InputEvent::Type::kButton: {
      const unsigned bit = 1u << unsigned(e.button);
      if (e.press) {
        if ((!e.scripted && io.WantCaptureMouse) || !view_rect_.contains(e.pos)) return;
        pressed_buttons_ |= bit;
        controller_.on_button(e);
      } else if (pressed_buttons_ & bit) {
        // A release always reaches the view that took the press, wherever it happens.
        pressed_buttons_ &= ~bit;
        controller_.on_button(e);
      }
      return;
    }
    case InputEvent::Type::kMove:
      if (!e.scripted && io.WantCaptureMouse && !pressed_buttons_) return;
      controller_.on_move(e);
      return;
    case InputEvent::Type::kScroll:
      if ((!e.scripted && io.WantCaptureMouse) || !view_rect_.contains(e.pos)) return;
      controller_.on_scroll(e);
      return;
    case InputEvent::Type::kKey:
      if (!e.scripted && (io.WantCaptureKeyboard || io.WantTextInput)) return;
      controller_.on_key(e);
      return;
  }
}

void App::on_mouse_button(GLFWwindow* w, int button, int action, int mods) {
  ImGui_ImplGlfw_MouseButtonCallback(w, button, action, mods);
  if (button > GLFW_MOUSE_BUTTON_MIDDLE) return;
  double x = 0, y = 0;
  glfwGetCursorPos(w, &x, &y);
  InputEvent e;
  e.type = InputEvent::Type::kButton;
  e.pos = {float(x), float(y)};
  e.button = button == GLFW_MOUSE_BUTTON_LEFT    ? MouseButton::kLeft
             : button == GLFW_MOUSE_BUTTON_RIGHT ? MouseButton::kRight
                                                 : MouseButton::kMiddle;
  e.press = action == GLFW_PRESS;
  e.mods = mods;
  self(w)->dispatch(e);
}

void App::on_cursor_pos(GLFWwindow* w, double x, double y) {
  App* app = self(w);
  InputEvent e;
  e.type = InputEvent::Type::kMove;
  e.pos = {float(x), float(y)};
  e.mods = app->mods_;
  app->dispatch(e);
}

void App::on_scroll(GLFWwindow* w, double dx, double dy) {
  ImGui_ImplGlfw_ScrollCallback(w, dx, dy);
  App* app = self(w);
  double x = 0, y = 0;
  glfwGetCursorPos(w, &x, &y);
  InputEvent e;
  e.type = InputEvent::Type::kScroll;
  e.pos = {float(x), float(y)};
  e.scroll = float(dy);
  e.mods = app->mods_;
  app->dispatch(e);
}

void App::on_key(GLFWwindow* w, int key, int scancode, int action, int mods) {
  ImGui_ImplGlfw_KeyCallback(w, key, scancode, action, mods);
  App* app = self(w);
  // GLFW reports the modifiers held before this key; track the modifier keys themselves
  // so a Ctrl pressed now counts for the next click.
  int bit = 0;
  if (key == GLFW_KEY_LEFT_CONTROL || key == GLFW_KEY_RIGHT_CONTROL) bit = GLFW_MOD_CONTROL;
  if (key == GLFW_KEY_LEFT_SHIFT || key == GLFW_KEY_RIGHT_SHIFT) bit = GLFW_MOD_SHIFT;
  if (key == GLFW_KEY_LEFT_ALT || key == GLFW_KEY_RIGHT_ALT) bit = GLFW_MOD_ALT;
  app->mods_ = action == GLFW_RELEASE ? (mods & ~bit) : (mods | bit);
  if (action == GLFW_REPEAT) return;
  InputEvent e;
  e.type = InputEvent::Type::kKey;
  e.key = key;
  e.mods = mods;
  e.press = action == GLFW_PRESS;
  app->dispatch(e);
}

void App::on_char(GLFWwindow* w, unsigned int c) { ImGui_ImplGlfw_CharCallback(w, c); }

}  // namespace dfm::gui
