#include "script_runner.h"

#include <GLFW/glfw3.h>
#include <fcntl.h>
#include <poll.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

namespace dfm::gui {
namespace {

constexpr std::chrono::milliseconds kDefaultWait{60000};
// How long "idle" must hold before wait_idle trusts it: a state change the server made on
// its own (a hover highlight) shows up as a new frame within this time.
constexpr std::chrono::milliseconds kIdleQuiet{150};

int modifier_bit(int key) {
  switch (key) {
    case GLFW_KEY_LEFT_CONTROL: case GLFW_KEY_RIGHT_CONTROL: return GLFW_MOD_CONTROL;
    case GLFW_KEY_LEFT_SHIFT: case GLFW_KEY_RIGHT_SHIFT: return GLFW_MOD_SHIFT;
    case GLFW_KEY_LEFT_ALT: case GLFW_KEY_RIGHT_ALT: return GLFW_MOD_ALT;
    default: return 0;
  }
}

}  // namespace

ScriptRunner::ScriptRunner(const std::string& source, ScriptHost& host) : host_(host) {
  const int fd = source == "-" ? STDIN_FILENO : ::open(source.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    open_error_ = "cannot open script " + source + ": " + std::strerror(errno);
    eof_ = true;
    return;
  }
  reader_ = std::thread([this, fd, source] {
    read_lines(fd);
    if (source != "-") ::close(fd);
  });
}

ScriptRunner::~ScriptRunner() {
  stop_ = true;
  if (reader_.joinable()) reader_.join();
}

void ScriptRunner::read_lines(int fd) {
  // poll() with a timeout rather than a blocking read, so the thread ends with the window
  // even while a driver keeps the pipe open.
  std::string pending;
  char buf[4096];
  while (!stop_) {
    pollfd p{fd, POLLIN, 0};
    const int r = ::poll(&p, 1, 100);
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) continue;
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    std::lock_guard<std::mutex> lock(mutex_);
    if (n <= 0) {
      if (!pending.empty()) lines_.push_back(pending);
      eof_ = true;
      return;
    }
    pending.append(buf, size_t(n));
    for (size_t nl; (nl = pending.find('\n')) != std::string::npos;) {
      lines_.push_back(pending.substr(0, nl));
      pending.erase(0, nl + 1);
    }
  }
}

bool ScriptRunner::busy() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return current_.has_value() || !lines_.empty();
}

void ScriptRunner::finish(bool ok, const std::string& reason) {
  if (ok) std::printf("ok %s\n", current_->line.c_str());
  else std::printf("error %s: %s\n", current_->line.c_str(), reason.c_str());
  std::fflush(stdout);
  current_.reset();
  phase_ = Phase::kStart;
  step_ = 0;
}

glm::vec2 ScriptRunner::to_window(float x, float y) const {
  if (window_coords_) return {x, y};
  return host_.frame_mapping().to_window({x, y});
}

InputEvent ScriptRunner::mouse_event(InputEvent::Type type, glm::vec2 p) const {
  InputEvent e;
  e.type = type;
  e.pos = p;
  e.mods = held_mods_;
  e.scripted = true;
  return e;
}

void ScriptRunner::tick(Clock::time_point now) {
  if (!current_) {
    std::string line;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (lines_.empty()) {
        if (eof_ && !reported_eof_) {
          reported_eof_ = true;
          if (!open_error_.empty()) std::printf("error %s\n", open_error_.c_str());
          std::fflush(stdout);
        }
        return;
      }
      line = lines_.front();
      lines_.pop_front();
    }
    ScriptCommand cmd;
    std::string error;
    if (!parse_script_line(line, &cmd, &error)) {
      std::printf("error %s: %s\n", line.c_str(), error.c_str());
      std::fflush(stdout);
      return;
    }
    if (cmd.op == ScriptOp::kNone) return;
    current_ = cmd;
    phase_ = Phase::kStart;
    step_ = 0;
  }
  ScriptCommand& c = *current_;
  const auto& n = c.numbers;
  if (phase_ == Phase::kStart) {
    started_ = now;
    deadline_ = now + (is_wait(c.op) && !n.empty() ? std::chrono::milliseconds(int(n[0])) : kDefaultWait);
    frames_at_start_ = host_.frames_shown();
    quiet_seen_ = false;
    phase_ = Phase::kRunning;
  }
  const bool needs_frame = c.op == ScriptOp::kClick || c.op == ScriptOp::kDown ||
                           c.op == ScriptOp::kUp || c.op == ScriptOp::kMove ||
                           c.op == ScriptOp::kDrag || c.op == ScriptOp::kScroll;
  if (needs_frame && !window_coords_ && !host_.frame_mapping().valid()) {
    // Frame coordinates mean nothing before the first frame: wait for one.
    if (now > deadline_) finish(false, "no frame to aim at");
    return;
  }
  switch (c.op) {
    case ScriptOp::kNone: finish(true); return;
    case ScriptOp::kWaitFrame:
      if (host_.frames_shown() > frames_at_start_) finish(true);
      else if (now > deadline_) finish(false, "timeout");
      return;
    case ScriptOp::kWaitIdle:
      // Three steps: the client is quiet; the server's revisions are fetched; the frame on
      // screen shows them (and stays quiet a moment).
      if (now > deadline_) {
        finish(false, std::string("timeout (") +
                          (phase_ == Phase::kRunning ? "client busy" : "frame not current") + ")");
        return;
      }
      if (phase_ == Phase::kRunning) {
        if (!host_.quiet()) return;
        phase_ = Phase::kSyncing;
        host_.sync([this] { if (phase_ == Phase::kSyncing) phase_ = Phase::kAfterSync; });
        return;
      }
      if (phase_ == Phase::kAfterSync) {
        if (!host_.quiet() || !host_.frame_current()) {
          quiet_seen_ = false;
          return;
        }
        if (!quiet_seen_) {
          quiet_seen_ = true;
          quiet_since_ = now;
          return;
        }
        if (now - quiet_since_ >= kIdleQuiet) finish(true);
      }
      return;
    case ScriptOp::kWaitLink:
      if (c.text == host_.link_name()) finish(true);
      else if (now > deadline_) finish(false, std::string("timeout (link ") + host_.link_name() + ")");
      return;
    case ScriptOp::kWaitScene:
      if (host_.scene_revision() >= c.revision) finish(true);
      else if (now > deadline_)
        finish(false, "timeout (scene revision " + std::to_string(host_.scene_revision()) + ")");
      return;
    case ScriptOp::kWaitShader:
      if (host_.custom_shader_active() == (c.text == "custom")) finish(true);
      else if (now > deadline_) finish(false, "timeout");
      return;
    case ScriptOp::kWaitWarning:
      if (host_.warning_shown()) finish(true);
      else if (now > deadline_) finish(false, "timeout (no warning shown)");
      return;
    case ScriptOp::kWaitJob: {
      std::string result;
      switch (host_.mesh_job(&result)) {
        case ScriptHost::JobPhase::kNone: finish(false, "no job was started"); return;
        case ScriptHost::JobPhase::kSucceeded: finish(true); return;
        case ScriptHost::JobPhase::kFailed: finish(false, result); return;
        case ScriptHost::JobPhase::kRunning:
          if (now > deadline_) finish(false, "timeout (the job still runs)");
          return;
      }
      return;
    }
    case ScriptOp::kClick:
    case ScriptOp::kDown:
    case ScriptOp::kUp: {
      InputEvent e = mouse_event(InputEvent::Type::kButton, to_window(n[0], n[1]));
      e.button = c.button;
      if (step_ == 0) {
        // Put the cursor there first, as a real mouse would be.
        host_.inject(mouse_event(InputEvent::Type::kMove, e.pos));
        e.press = c.op != ScriptOp::kUp;
        host_.inject(e);
        ++step_;
        if (c.op != ScriptOp::kClick) finish(true);
        return;
      }
      e.press = false;  // the click's release, one UI frame later
      host_.inject(e);
      finish(true);
      return;
    }
    case ScriptOp::kMove:
      host_.inject(mouse_event(InputEvent::Type::kMove, to_window(n[0], n[1])));
      finish(true);
      return;
    case ScriptOp::kDrag: {
      // Step 0 presses at the start, steps 1..N move along the line, N+1 releases at the
      // end: one event per UI frame, like a hand on a mouse.
      const int steps = int(n[4]);
      const glm::vec2 a(n[0], n[1]), b(n[2], n[3]);
      if (step_ == 0) {
        host_.inject(mouse_event(InputEvent::Type::kMove, to_window(a.x, a.y)));
        InputEvent e = mouse_event(InputEvent::Type::kButton, to_window(a.x, a.y));
        e.button = c.button;
        e.press = true;
        host_.inject(e);
      } else if (step_ <= steps) {
        const glm::vec2 p = a + (b - a) * (float(step_) / float(steps));
        host_.inject(mouse_event(InputEvent::Type::kMove, to_window(p.x, p.y)));
      } else {
        InputEvent e = mouse_event(InputEvent::Type::kButton, to_window(b.x, b.y));
        e.button = c.button;
        e.press = false;
        host_.inject(e);
        finish(true);
        return;
      }
      ++step_;
      return;
    }
    case ScriptOp::kScroll: {
      InputEvent e = mouse_event(InputEvent::Type::kScroll, to_window(n[0], n[1]));
      e.scroll = n[2];
      host_.inject(mouse_event(InputEvent::Type::kMove, e.pos));
      host_.inject(e);
      finish(true);
      return;
    }
    case ScriptOp::kKey:
    case ScriptOp::kKeyDown:
    case ScriptOp::kKeyUp: {
      InputEvent e;
      e.type = InputEvent::Type::kKey;
      e.key = c.chord.key;
      e.scripted = true;
      const int bit = modifier_bit(c.chord.key);
      if (c.op == ScriptOp::kKeyDown) held_mods_ |= bit;
      e.mods = c.chord.mods | held_mods_;
      if (c.op != ScriptOp::kKeyUp) {
        e.press = true;
        host_.inject(e);
      }
      if (c.op != ScriptOp::kKeyDown) {
        e.press = false;
        host_.inject(e);
      }
      if (c.op == ScriptOp::kKeyUp) held_mods_ &= ~bit;
      finish(true);
      return;
    }
    case ScriptOp::kScreenshot:
      if (phase_ == Phase::kRunning) {
        phase_ = Phase::kWaitingScreenshot;
        screenshot_done_ = false;
        host_.screenshot(c.text, [this](const std::string& error) {
          screenshot_error_ = error;
          screenshot_done_ = true;
        });
        return;
      }
      if (screenshot_done_) finish(screenshot_error_.empty(), screenshot_error_);
      return;
    case ScriptOp::kSleep:
      if (now - started_ >= std::chrono::milliseconds(int(n[0]))) finish(true);
      return;
    case ScriptOp::kCoords:
      window_coords_ = c.text == "window";
      finish(true);
      return;
    case ScriptOp::kLayout:
      host_.set_layout(c.text == "single" ? 0 : c.text == "dual" ? 1 : 2);
      finish(true);
      return;
    case ScriptOp::kPage: {
      // Done once a UI frame has drawn the page's contents (ImGui switches tabs a frame
      // after the request), so the next line sees what the page shows and what it asked
      // the server for.
      const int page = c.text == "viewport" ? 0 : c.text == "scene" ? 1 : c.text == "raymarching" ? 2
                       : c.text == "lighting" ? 3 : c.text == "analysis" ? 4
                       : c.text == "shader" ? 5 : c.text == "meshes" ? 6 : 7;
      if (step_ == 0) {
        host_.show_page(page);
        ++step_;
        return;
      }
      if (host_.page_shown() == page) finish(true);
      else if (now > deadline_) finish(false, "timeout (the page was not drawn)");
      return;
    }
    case ScriptOp::kUiPress:
    case ScriptOp::kUiWhere: {
      // Named widgets appear a frame after what opens them (a dialog, a page): wait for it.
      // The rectangle must be where it was a frame ago: a window that grows or centres
      // itself (a dialog whose error line appears) moves its widgets for a frame.
      Rect r;
      if (step_ == 0) {
        const bool drawn = host_.ui_item(c.text, &r);
        const bool settled = drawn && have_item_rect_ && r == item_rect_;
        have_item_rect_ = drawn;
        item_rect_ = r;
        if (!settled) {
          if (now > deadline_) finish(false, "no widget '" + c.text + "' on screen");
          return;
        }
        have_item_rect_ = false;
        if (c.op == ScriptOp::kUiWhere) {
          std::printf("item %s %.1f %.1f %.1f %.1f\n", c.text.c_str(), double(r.x), double(r.y), double(r.x + r.w),
                      double(r.y + r.h));
          finish(true);
          return;
        }
        host_.ui_click(r.x + 0.5f * r.w, r.y + 0.5f * r.h);
        ++step_;
        return;
      }
      if (!host_.ui_click_pending()) finish(true);
      return;
    }
    case ScriptOp::kUiSet:
      if (host_.ui_set(c.text, c.words.empty() ? std::string() : c.words[0])) finish(true);
      else if (now > deadline_) finish(false, "no open field '" + c.text + "'");
      return;
    case ScriptOp::kWaitActivity:
      if (host_.activity().rfind(c.text, 0) == 0) finish(true);
      else if (now > deadline_) finish(false, "timeout (the status bar says '" + host_.activity() + "')");
      return;
    case ScriptOp::kPrint:
      std::printf("state %s\n", host_.state_line().c_str());
      finish(true);
      return;
    case ScriptOp::kQuit:
      finish(true);
      host_.quit();
      return;
    case ScriptOp::kUiClick:
      // Done once the widgets have seen the release (a button acts on it), so the next
      // line sees what the click started.
      if (step_ == 0) {
        host_.ui_click(float(n[0]), float(n[1]));
        ++step_;
        return;
      }
      if (!host_.ui_click_pending()) finish(true);
      return;
    case ScriptOp::kUiDrag: {
      // One mouse state per UI frame, as ImGui needs to see them: hover at the start, press
      // (two frames, so the widget there becomes active), STEPS moves with the button held
      // (a drag-and-drop source starts past ImGui's drag threshold), three frames held at
      // the end (the target under it accepts the payload), release (the drop), one frame
      // up; then the real mouse again.
      const int steps = n.size() > 4 ? int(n[4]) : 8;
      const glm::vec2 a(n[0], n[1]), b(n[2], n[3]);
      const int moved = 3 + steps;
      if (step_ == 0) {
        host_.ui_mouse(a.x, a.y, false);
      } else if (step_ < 3) {
        host_.ui_mouse(a.x, a.y, true);
      } else if (step_ < moved) {
        const glm::vec2 p = a + (b - a) * (float(step_ - 2) / float(steps));
        host_.ui_mouse(p.x, p.y, true);
      } else if (step_ < moved + 3) {
        host_.ui_mouse(b.x, b.y, true);
      } else if (step_ <= moved + 4) {
        host_.ui_mouse(b.x, b.y, false);
      } else {
        host_.ui_mouse_end();
        finish(true);
        return;
      }
      ++step_;
      return;
    }
  }
}

}  // namespace dfm::gui
