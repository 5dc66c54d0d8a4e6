#include "rpc/viewer_session.h"

#include <algorithm>
#include <utility>

#include "scene/demo_scene.h"

namespace dfm::rpc {

using scene::Status;

std::vector<NamedCamera> default_cameras() {
  auto ortho = [](glm::vec3 eye, glm::vec3 target, glm::vec3 up) {
    scene::Camera c;
    c.eye = eye;
    c.target = target;
    c.up = up;
    c.projection = scene::Projection::kOrthographic;
    c.ortho_height = 8.0f;
    return c;
  };
  // The fixed cameras look along -z, +x and -y from 30 units away (§5.3.1).
  return {{"Main Perspective", scene::demo_camera()},
          {"Front", ortho({0, 1, 30}, {0, 1, 0}, {0, 1, 0})},
          {"Left", ortho({-30, 1, 0}, {0, 1, 0}, {0, 1, 0})},
          {"Top", ortho({0, 30, 0}, {0, 0, 0}, {0, 0, -1})}};
}

scene::ManipulatorMode manipulator_mode(ViewerMode mode) {
  switch (mode) {
    case ViewerMode::kTranslate: return scene::ManipulatorMode::kTranslate;
    case ViewerMode::kRotate: return scene::ManipulatorMode::kRotate;
    case ViewerMode::kScale: return scene::ManipulatorMode::kScale;
    case ViewerMode::kCamera:
    case ViewerMode::kSelect: break;
  }
  return scene::ManipulatorMode::kNone;
}

int layout_cell_count(Layout layout) {
  switch (layout) {
    case Layout::kSingle: return 1;
    case Layout::kDual: return 2;
    case Layout::kQuad: return 4;
  }
  return 1;
}

std::vector<CellRect> layout_rects(Layout layout, int width, int height, float split_x,
                                   float split_y) {
  const int hw = std::clamp(int(float(width) * split_x), 1, std::max(1, width - 1));
  const int hh = std::clamp(int(float(height) * split_y), 1, std::max(1, height - 1));
  switch (layout) {
    case Layout::kSingle: return {{0, 0, width, height}};
    case Layout::kDual: return {{0, 0, hw, height}, {hw, 0, std::max(1, width - hw), height}};
    case Layout::kQuad: {
      const int rw = std::max(1, width - hw), rh = std::max(1, height - hh);
      return {{0, 0, hw, hh}, {hw, 0, rw, hh}, {0, hh, hw, rh}, {hw, hh, rw, rh}};
    }
  }
  return {{0, 0, width, height}};
}

// ---------------------------------------------------------------------------------------

void FrameSink::set_writer(Writer* writer) {
  std::lock_guard<std::recursive_mutex> lock(mutex_);
  writer_ = writer;
  pump_locked();
}

void FrameSink::close() {
  std::lock_guard<std::recursive_mutex> lock(mutex_);
  if (closed_) return;
  closed_ = true;
  Writer* w = writer_;
  writer_ = nullptr;
  mailbox_.reset();
  if (w) w->sink_closed();
}

bool FrameSink::closed() const {
  std::lock_guard<std::recursive_mutex> lock(mutex_);
  return closed_;
}

bool FrameSink::ready_for_render() const {
  std::lock_guard<std::recursive_mutex> lock(mutex_);
  return !closed_ && !rendering_ && !mailbox_ &&
         (window_ == 0 || last_delivered_ - acked_ < window_);
}

void FrameSink::begin_render() {
  std::lock_guard<std::recursive_mutex> lock(mutex_);
  rendering_ = true;
}

void FrameSink::cancel_render() {
  std::lock_guard<std::recursive_mutex> lock(mutex_);
  rendering_ = false;
}

void FrameSink::deliver(std::unique_ptr<v1::Frame> frame) {
  {
    std::lock_guard<std::recursive_mutex> lock(mutex_);
    rendering_ = false;
    if (closed_) return;
    last_delivered_ = frame->sequence();
    mailbox_ = std::move(frame);  // newest wins
    pump_locked();
  }
}

void FrameSink::write_done() {
  {
    std::lock_guard<std::recursive_mutex> lock(mutex_);
    writing_.reset();
    ++written_;
    pump_locked();
  }
  if (on_ready_) on_ready_();
}

void FrameSink::set_window(uint32_t max_unacked) {
  std::lock_guard<std::recursive_mutex> lock(mutex_);
  window_ = max_unacked;
}

void FrameSink::ack(uint64_t sequence) {
  {
    std::lock_guard<std::recursive_mutex> lock(mutex_);
    acked_ = std::max(acked_, std::min(sequence, last_delivered_));
  }
  if (on_ready_) on_ready_();
}

uint64_t FrameSink::frames_written() const {
  std::lock_guard<std::recursive_mutex> lock(mutex_);
  return written_;
}

void FrameSink::pump_locked() {
  if (!writer_ || writing_ || !mailbox_) return;
  writing_ = std::move(mailbox_);
  Writer* w = writer_;
  const v1::Frame* f = writing_.get();
  w->write_frame(f);
  // The mailbox is free again: the render thread may prepare the next frame while this
  // one travels (one frame in flight, one in preparation).
  if (on_ready_) on_ready_();
}

// ---------------------------------------------------------------------------------------

void ViewerRegistry::changed() {
  if (on_changed_) on_changed_();
}

ViewerState ViewerRegistry::open(ViewerState initial) {
  ViewerState out;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    initial.id = next_id_++;
    if (initial.cameras.empty()) initial.cameras = default_cameras();
    Entry e;
    e.state = std::move(initial);
    e.last_activity = Clock::now();
    out = e.state;
    viewers_.emplace(out.id, std::move(e));
  }
  changed();
  return out;
}

Status ViewerRegistry::close(uint32_t id) {
  std::shared_ptr<FrameSink> sink;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = viewers_.find(id);
    if (it == viewers_.end()) return Status::not_found("no viewer with id " + std::to_string(id));
    sink = std::move(it->second.sink);
    viewers_.erase(it);
  }
  if (sink) sink->close();
  if (on_closed_) on_closed_(id);
  changed();
  return {};
}

scene::Result<ViewerState> ViewerRegistry::get(uint32_t id) {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = viewers_.find(id);
  if (it == viewers_.end()) return Status::not_found("no viewer with id " + std::to_string(id));
  it->second.last_activity = Clock::now();
  return it->second.state;
}

scene::Result<ViewerState> ViewerRegistry::update(
    uint32_t id, const std::function<Status(ViewerState&)>& edit, bool interacting) {
  ViewerState out;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = viewers_.find(id);
    if (it == viewers_.end()) return Status::not_found("no viewer with id " + std::to_string(id));
    ViewerState trial = it->second.state;
    if (Status st = edit(trial); !st.ok()) return st;
    trial.id = id;
    trial.state_revision = it->second.state.state_revision + 1;
    it->second.state = std::move(trial);
    const Clock::time_point now = Clock::now();
    it->second.last_activity = now;
    if (interacting) {
      it->second.interacting_until =
          now + std::chrono::milliseconds(it->second.state.quality.refine_delay_ms);
    }
    out = it->second.state;
  }
  changed();
  return out;
}

void ViewerRegistry::mark_interacting(uint32_t id) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = viewers_.find(id);
    if (it == viewers_.end()) return;
    const Clock::time_point now = Clock::now();
    it->second.last_activity = now;
    it->second.interacting_until =
        now + std::chrono::milliseconds(it->second.state.quality.refine_delay_ms);
  }
  changed();
}

scene::Result<std::shared_ptr<FrameSink>> ViewerRegistry::attach_stream(
    uint32_t id, std::function<void()> on_ready) {
  std::shared_ptr<FrameSink> sink, previous;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = viewers_.find(id);
    if (it == viewers_.end()) return Status::not_found("no viewer with id " + std::to_string(id));
    previous = std::move(it->second.sink);
    sink = std::make_shared<FrameSink>(std::move(on_ready));
    it->second.sink = sink;
    it->second.last_activity = Clock::now();
  }
  if (previous) previous->close();  // its stream ends; the viewer stays
  changed();
  return sink;
}

Status ViewerRegistry::ack(uint32_t id, uint64_t sequence) {
  std::shared_ptr<FrameSink> sink;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = viewers_.find(id);
    if (it == viewers_.end()) return Status::not_found("no viewer with id " + std::to_string(id));
    if (!it->second.sink) {
      return Status::precondition("viewer " + std::to_string(id) + " has no frame stream");
    }
    it->second.last_activity = Clock::now();
    sink = it->second.sink;
  }
  sink->ack(sequence);
  return {};
}

void ViewerRegistry::detach_stream(uint32_t id, const std::shared_ptr<FrameSink>& sink,
                                   bool keep_viewer) {
  sink->close();
  bool close_it = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = viewers_.find(id);
    if (it == viewers_.end() || it->second.sink != sink) return;  // already closed/replaced
    it->second.sink.reset();
    it->second.last_activity = Clock::now();
    close_it = !keep_viewer;
  }
  if (close_it) (void)close(id);
}

std::vector<ViewerSnapshot> ViewerRegistry::snapshots() const {
  std::vector<ViewerSnapshot> out;
  const Clock::time_point now = Clock::now();
  std::lock_guard<std::mutex> lock(mutex_);
  out.reserve(viewers_.size());
  for (const auto& [id, e] : viewers_) {
    out.push_back({e.state, e.sink, e.interacting_until > now, e.interacting_until});
  }
  return out;
}

std::optional<ViewerSnapshot> ViewerRegistry::snapshot(uint32_t id) const {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = viewers_.find(id);
  if (it == viewers_.end()) return std::nullopt;
  const Entry& e = it->second;
  return ViewerSnapshot{e.state, e.sink, e.interacting_until > Clock::now(), e.interacting_until};
}

size_t ViewerRegistry::expire_idle(Clock::time_point now) {
  std::vector<uint32_t> idle;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& [id, e] : viewers_) {
      if (!e.sink && now - e.last_activity > idle_timeout_) idle.push_back(id);
    }
  }
  for (uint32_t id : idle) (void)close(id);
  return idle.size();
}

size_t ViewerRegistry::viewer_count() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return viewers_.size();
}

size_t ViewerRegistry::stream_count() const {
  std::lock_guard<std::mutex> lock(mutex_);
  size_t n = 0;
  for (const auto& [id, e] : viewers_) n += (e.sink && !e.sink->closed()) ? 1 : 0;
  return n;
}

}  // namespace dfm::rpc
