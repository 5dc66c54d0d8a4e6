#include "rpc/render_engine.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <future>
#include <utility>

#include "scene/distance_slice.h"
#include "sdf/evaluator.h"
#include "render/image_io.h"

namespace dfm::rpc {

using scene::Result;
using scene::Status;

namespace {

class WakeListener : public SceneListener {
 public:
  explicit WakeListener(RenderEngine* engine) : engine_(engine) {}
  void scene_changed() override { engine_->wake(); }

 private:
  RenderEngine* engine_;
};

// The plain view request of a viewer's state (render/view_renderer.h): its layout's cells
// with their cameras and view modes (dfm.proto ViewerState.view_modes: cell i shows
// view_modes[min(i, n - 1)]), and, when `decorated`, its overlays and selection outline.
render::ViewRequest view_request(const ViewerState& s, int width, int height, bool decorated) {
  render::ViewRequest r;
  r.width = width;
  r.height = height;
  const std::vector<CellRect> rects = layout_rects(s.layout, width, height, s.split_x, s.split_y);
  for (size_t i = 0; i < rects.size(); ++i) {
    render::ViewCell c;
    c.x = rects[i].x;
    c.y = rects[i].y;
    c.width = rects[i].width;
    c.height = rects[i].height;
    c.camera = s.cameras[std::min(i, s.cameras.size() - 1)].camera;
    if (!s.view_modes.empty()) {
      c.mode = s.view_modes[std::min(i, s.view_modes.size() - 1)];
    }
    r.cells.push_back(c);
  }
  r.supersample = s.quality.supersample;
  if (decorated) {
    r.overlays.grid = !s.hide_grid;
    r.overlays.axes = !s.hide_axes;
    r.overlays.manipulator =
        s.hide_manipulators ? scene::ManipulatorMode::kNone : manipulator_mode(s.mode);
    r.overlays.hovered = s.hovered;
    r.overlays.active = s.active;
    if (s.show_slice) r.overlays.slice = s.slice;
    r.selected = s.selected;
  }
  return r;
}

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

// Encodes the frame's pixels (render::encode_rgba) into frame->data.
Status encode_into(const std::vector<uint8_t>& rgba, int width, int height, Encoding encoding,
                   int jpeg_quality, v1::Frame* frame) {
  const Clock::time_point t0 = Clock::now();
  render::ImageEncoding how = render::ImageEncoding::kRawRgb;
  v1::Encoding wire = v1::ENCODING_RAW_RGB;
  switch (encoding) {
    case Encoding::kJpeg:
      how = render::ImageEncoding::kJpeg;
      wire = v1::ENCODING_JPEG;
      break;
    case Encoding::kPng:
      how = render::ImageEncoding::kPng;
      wire = v1::ENCODING_PNG;
      break;
    case Encoding::kRawRgb:
      break;
  }
  Result<std::vector<uint8_t>> data = render::encode_rgba(rgba, width, height, how, jpeg_quality);
  if (!data.ok()) return data.status();
  frame->set_data(data.value().data(), data.value().size());
  frame->set_encoding(wire);
  frame->set_width(uint32_t(width));
  frame->set_height(uint32_t(height));
  frame->set_encode_ms(ms_since(t0));
  return {};
}

// One camera filling the image, without overlays (RenderImage, PickCamera).
render::ViewRequest single_view(const scene::Camera& camera, int width, int height) {
  render::ViewRequest r;
  r.width = width;
  r.height = height;
  render::ViewCell c;
  c.width = width;
  c.height = height;
  c.camera = camera;
  r.cells.push_back(c);
  return r;
}

// Tiles are never smaller than this (a draw's fixed cost, and a software rasterizer's
// threads, want some pixels) nor, across, wider than the image.
constexpr int64_t kMinTilePixels = 32 * 32;
// The first tile of a still with no measurement to size it by.
constexpr int64_t kFirstTilePixels = 128 * 128;
// A topology or shader change restarts a still; after this many it is given up.
constexpr int kMaxStillRestarts = 3;

int supersample_factor(const render::ViewRequest& r) {
  return r.supersample >= 2 && 2 * r.width <= render::kMaxFrameSide &&
                 2 * r.height <= render::kMaxFrameSide
             ? 2
             : 1;
}

}  // namespace

RenderEngine::RenderEngine(SceneHost& host, ViewerRegistry& viewers, Options options)
    : host_(host), viewers_(viewers), options_(options), encoder_(options.encoder_threads) {}

RenderEngine::~RenderEngine() { stop(); }

bool RenderEngine::start(std::string* error) {
  std::promise<std::string> started;
  std::future<std::string> result = started.get_future();
  thread_ = std::thread([this, &started] { run(&started); });
  std::string failure = result.get();
  if (!failure.empty()) {
    thread_.join();
    *error = failure;
    return false;
  }
  listener_ = std::make_shared<WakeListener>(this);
  host_.add_listener(listener_);
  return true;
}

void RenderEngine::stop() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (stop_) return;
    stop_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
  encoder_.shutdown();
  listener_.reset();
}

void RenderEngine::wake() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    dirty_ = true;
  }
  cv_.notify_one();
}

void RenderEngine::post(Task task) {
  bool rejected = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (stop_) {
      rejected = true;
    } else {
      tasks_.push_back(std::move(task));
    }
  }
  if (rejected) {
    task(false);
    return;
  }
  cv_.notify_one();
}

EngineStats RenderEngine::stats() const {
  std::lock_guard<std::mutex> lock(stats_mutex_);
  return stats_;
}

uint64_t RenderEngine::still_cost(int width, int height, int supersample) const {
  const FlatSnapshot snap = host_.flat_snapshot();
  const scene::RenderSettings& s = snap.settings;
  const uint64_t lights = std::max<uint64_t>(1, snap.flat ? snap.flat->lights.size() : 1);
  const uint64_t per_sample = uint64_t(std::max(0, s.max_steps)) +
                              uint64_t(std::max(0, s.shadow_steps)) * lights +
                              uint64_t(std::max(0, s.ao_samples));
  const uint64_t ss = supersample >= 2 ? 4 : 1;
  return uint64_t(width) * uint64_t(height) * ss * std::max<uint64_t>(1, per_sample);
}

std::string RenderEngine::still_cost_refusal(int width, int height, int supersample) {
  const uint64_t budget = options_.still_step_budget;
  if (budget == 0) return {};
  const uint64_t cost = still_cost(width, height, supersample);
  if (cost <= budget) return {};
  {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    stats_.stills_refused += 1;
  }
  return "a " + std::to_string(width) + "x" + std::to_string(height) + " image at supersample " +
         std::to_string(supersample) + " costs up to " + std::to_string(cost) +
         " ray-marching steps (pixels x supersample^2 x (max_steps + shadow_steps x lights + "
         "ao_samples)), over the server's render budget of " + std::to_string(budget) +
         " steps per request: render it smaller, without supersampling or with fewer steps";
}

void RenderEngine::run(std::promise<std::string>* started) {
  std::string error;
  if (options_.make_backend) {
    backend_ = options_.make_backend(&error);
  } else if (Result<std::unique_ptr<render::ViewBackend>> made =
                 render::create_gl_view_backend(options_.backend);
             made.ok()) {
    backend_ = std::move(made.value());
  } else {
    error = made.status().message();
  }
  if (!backend_) {
    started->set_value(error.empty() ? "no GL context" : error);
    return;
  }
  {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    stats_.backend = backend_->context_info().backend;
    stats_.gl_renderer = backend_->context_info().gl_renderer;
    stats_.software = backend_->context_info().software;
  }
  host_.set_max_param_slots(uint32_t(backend_->max_param_slots()));
  sync_scene(false);  // the first program before anyone is served
  started->set_value("");

  Clock::time_point next_deadline = Clock::now() + std::chrono::seconds(1);
  for (;;) {
    std::deque<Task> tasks;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      // Stills in flight: the next tile is work, once still_share's pause is over.
      const Clock::time_point until =
          stills_.empty() ? next_deadline : std::min(next_deadline, next_tile_at_);
      cv_.wait_until(lock, until, [&] { return stop_ || dirty_ || !tasks_.empty(); });
      if (stop_) {
        tasks.swap(tasks_);
        lock.unlock();
        for (Task& t : tasks) t(false);
        break;
      }
      tasks.swap(tasks_);
      dirty_ = false;
    }
    // One-shot work (picks, stills, shader requests) sees every edit made before it was
    // asked for: then a topology is compiled here rather than waited for.
    sync_scene(/*off_thread=*/tasks.empty());
    for (Task& t : tasks) t(true);
    const Clock::time_point now = Clock::now();
    next_deadline = now + std::chrono::seconds(1);
    viewers_.expire_idle(now);
    serve_viewers(&next_deadline);
    serve_stills();
  }
  for (std::unique_ptr<Still>& still : stills_) {
    still->done(Status::precondition("the server is shutting down"));
  }
  stills_.clear();
  served_.clear();
  {
    std::lock_guard<std::mutex> lock(prepare_mutex_);
    prepare_stop_ = true;
  }
  prepare_cv_.notify_all();
  if (preparer_.joinable()) preparer_.join();  // before the backend it reads goes
  backend_.reset();
}

void RenderEngine::prepare_loop() {
  std::unique_ptr<render::ProgramPreparer> preparer;
  for (;;) {
    std::shared_ptr<const scene::FlatScene> job;
    uint64_t topology = 0;
    {
      std::unique_lock<std::mutex> lock(prepare_mutex_);
      prepare_cv_.wait(lock, [&] { return prepare_stop_ || prepare_job_ != nullptr; });
      if (prepare_stop_) break;
      job = std::move(prepare_job_);
      topology = prepare_job_topology_;
    }
    bool failed = false;
    if (!preparer) {
      std::string error;
      preparer = backend_->make_preparer(&error);
      failed = preparer == nullptr;
      if (failed) std::fprintf(stderr, "dfm-server: compiling on the render thread: %s\n", error.c_str());
    }
    // A compile error is not reported here: the render thread's set_scene meets it again
    // and reports it with the scene's revision.
    if (preparer) (void)preparer->prepare(*job);
    {
      std::lock_guard<std::mutex> lock(prepare_mutex_);
      prepared_topology_ = topology;
      prepare_busy_ = false;
      preparer_failed_ = failed;
    }
    {
      std::lock_guard<std::mutex> lock(stats_mutex_);
      if (!failed) stats_.programs_prepared += 1;
      stats_.preparing = false;
    }
    wake();
  }
  preparer.reset();  // on the thread it was made on
}

void RenderEngine::sync_scene(bool off_thread) {
  awaiting_preparation_ = false;
  FlatSnapshot snap = host_.flat_snapshot();
  if (snap.revision == shown_revision_) return;
  if (snap.topology_revision != compiled_topology_) {
    if (snap.topology_revision == failed_topology_) return;  // reported once; keep serving
    // A compile that a preparer can do elsewhere (llvmpipe: a second or more on a new
    // template shape, cold) is done there first; meanwhile the shown snapshot keeps
    // serving every viewer, and the compile here then finds the driver's cache warm.
    if (off_thread && checked_topology_ != snap.topology_revision) {
      checked_topology_ = snap.topology_revision;
      checked_off_thread_ = backend_->prepares_off_thread(*snap.flat);
    }
    if (off_thread && checked_off_thread_ && shown_revision_ != ~uint64_t(0)) {
      std::unique_lock<std::mutex> lock(prepare_mutex_);
      if (!preparer_failed_ && prepared_topology_ != snap.topology_revision) {
        if (!prepare_busy_) {
          prepare_job_ = snap.flat;
          prepare_job_topology_ = snap.topology_revision;
          prepare_busy_ = true;
          {
            // Before the job can end (prepare_loop clears it): never left set.
            std::lock_guard<std::mutex> stats_lock(stats_mutex_);
            stats_.preparing = true;
          }
          if (!preparer_.joinable()) preparer_ = std::thread([this] { prepare_loop(); });
          lock.unlock();
          prepare_cv_.notify_all();
        }
        awaiting_preparation_ = true;
        return;  // keep serving the shown snapshot; prepare_loop wakes us when done
      }
    }
    if (Status compiled = backend_->set_scene(*snap.flat); !compiled.ok()) {
      const std::string& log = compiled.message();  // the compiler's log in full
      failed_topology_ = snap.topology_revision;
      {
        std::lock_guard<std::mutex> lock(stats_mutex_);
        stats_.last_compile_error = log;
      }
      host_.report_compile_failure(snap.revision, log);
      return;
    }
    compiled_topology_ = snap.topology_revision;
    generated_source_ = backend_->raymarch_fragment_source();
    const bool replaced = custom_active_;  // it was written for the old topology
    custom_active_ = false;
    custom_source_.clear();
    publish_shader_state();  // before the event, so a client reacting to it sees the state
    if (replaced) {
      host_.report_shader_changed(
          snap.revision,
          "the custom shader was replaced by the generated shader, because a topology "
          "edit changed the scene's shader");
    }
  } else if (!backend_->upload_parameters(*snap.flat).ok()) {
    return;
  }
  shown_revision_ = snap.revision;
  backend_->show(snap.scene, snap.flat, snap.settings, snap.revision);
  shown_snap_ = snap;
  std::lock_guard<std::mutex> lock(stats_mutex_);
  stats_.program_generation = backend_->program_generation();
  stats_.last_compile_ms = backend_->last_compile_ms();
  stats_.evaluation = backend_->evaluation();
  stats_.grid_gpu_bytes = backend_->grid_memory_bytes();
  stats_.image_gpu_bytes = backend_->image_memory_bytes();
  stats_.shown_revision = shown_revision_;
  if (compiled_topology_ == snap.topology_revision) stats_.last_compile_error.clear();
}

void RenderEngine::publish_shader_state() {
  std::lock_guard<std::mutex> lock(stats_mutex_);
  shader_state_.generated_source = generated_source_;
  shader_state_.custom_source = custom_source_;
  shader_state_.custom_active = custom_active_;
  shader_state_.topology_revision = compiled_topology_;
  shader_state_.program_generation = backend_->program_generation();
  stats_.program_generation = backend_->program_generation();
}

RenderEngine::ShaderState RenderEngine::shader_state() const {
  std::lock_guard<std::mutex> lock(stats_mutex_);
  return shader_state_;
}

void RenderEngine::invalidate_frames() {
  for (auto& [id, served] : served_) {
    served.has_frame = false;
    served.pick_valid = false;
  }
}

void RenderEngine::current_shader(std::function<void(ShaderState)> done) {
  post([this, done = std::move(done)](bool alive) {
    if (alive) sync_scene(false);
    done(shader_state());
  });
}

void RenderEngine::set_custom_shader(std::string source, uint64_t based_on_topology,
                                     CustomShaderDone done) {
  post([this, source = std::move(source), based_on_topology, done = std::move(done)](bool alive) {
    CustomShaderResult result;
    if (!alive) {
      result.log = "the server is shutting down";
      return done(std::move(result));
    }
    sync_scene(false);  // compile against the newest topology, so the shader isn't stale at once
    if (based_on_topology != 0 && based_on_topology != compiled_topology_) {
      result.status = scene::Status::precondition(
          "the scene's shader changed since this source was fetched (topology " +
          std::to_string(based_on_topology) + ", now " + std::to_string(compiled_topology_) +
          "): fetch the generated shader again");
      return done(std::move(result));
    }
    Result<std::string> guarded = codegen::guard_custom_shader(source);
    if (!guarded.ok()) {
      result.log = guarded.status().message();
      codegen::ShaderDiagnostic d;
      d.severity = "error";
      d.message = result.log;
      // "custom shader line N: ..." names the line the guard stopped at.
      const std::string prefix = "custom shader line ";
      if (result.log.rfind(prefix, 0) == 0) d.line = std::atoi(result.log.c_str() + prefix.size());
      result.diagnostics.push_back(std::move(d));
      return done(std::move(result));
    }
    // A failure's message is the compiler's log; a success has none.
    const Status compiled = backend_->set_raymarch_fragment(guarded.value());
    result.ok = compiled.ok();
    result.log = compiled.ok() ? std::string() : compiled.message();
    result.diagnostics = codegen::parse_compile_log(result.log);
    if (result.ok) {
      custom_active_ = true;
      custom_source_ = source;
      invalidate_frames();
      publish_shader_state();
      host_.report_shader_changed(shown_revision_, "a custom shader is serving frames");
    }
    done(std::move(result));
  });
}

void RenderEngine::regenerate_shader(std::function<void()> done) {
  post([this, done = std::move(done)](bool alive) {
    if (alive && custom_active_) {
      if (backend_->set_raymarch_fragment(generated_source_).ok()) {
        custom_active_ = false;
        custom_source_.clear();
        invalidate_frames();
        publish_shader_state();
        host_.report_shader_changed(shown_revision_, "the generated shader is serving again");
      }
    }
    done();
  });
}

void RenderEngine::serve_viewers(Clock::time_point* next_deadline) {
  std::vector<ViewerSnapshot> snaps = viewers_.snapshots();
  // Forget viewers that closed.
  for (auto it = served_.begin(); it != served_.end();) {
    const bool alive = std::any_of(snaps.begin(), snaps.end(),
                                   [&](const ViewerSnapshot& s) { return s.state.id == it->first; });
    it = alive ? std::next(it) : served_.erase(it);
  }
  if (snaps.empty()) return;
  // Start each round one viewer later, so no viewer is always served first.
  const size_t n = snaps.size();
  const size_t start = round_robin_++ % n;
  const Clock::time_point round_start = Clock::now();
  bool rendered = false;
  for (size_t k = 0; k < n; ++k) {
    const ViewerSnapshot& v = snaps[(start + k) % n];
    if (!v.sink) continue;
    ServedViewer& book = served_[v.state.id];
    if (book.sink != v.sink) {  // a new stream: start with a first frame; sequence goes on
      book.sink = v.sink;
      book.has_frame = false;
      book.reduced = false;
    }
    const ViewerQuality& q = v.state.quality;
    const bool reduced =
        v.interacting && q.subsample_while_interacting && q.interactive_scale < 1.0f;
    if (book.reduced && v.interacting) *next_deadline = std::min(*next_deadline, v.interacting_until);
    const bool needed = !book.has_frame || book.scene_revision != shown_revision_ ||
                        book.state_revision != v.state.state_revision ||
                        (book.reduced && !reduced);
    if (!needed || !v.sink->ready_for_render()) continue;
    sync_scene();  // edits that arrived during this round show in its later frames
    // A viewer's first frame shows the scene as it is: one opened while an edit is being
    // prepared waits for it (those served already keep getting frames meanwhile).
    if (!book.has_frame && awaiting_preparation_) continue;
    render_viewer(v, book, reduced);
    rendered = true;
    if (reduced) *next_deadline = std::min(*next_deadline, v.interacting_until);
  }
  if (rendered) {  // what a still's tile is measured against (tile_pixels)
    last_viewer_frame_ = Clock::now();
    viewer_round_ms_ =
        std::chrono::duration<double, std::milli>(last_viewer_frame_ - round_start).count();
  }
}

bool RenderEngine::render_view(render::ViewRequest request, render::ViewImage* out,
                               std::string* error) {
  // Only a custom shader's cost is unknown to the server: the budget is for it alone.
  request.budget_ms = custom_active_ ? options_.frame_budget_ms : 0;
  if (Status drawn = backend_->render(request, out); !drawn.ok()) {
    *error = drawn.message();
    return false;
  }
  std::lock_guard<std::mutex> lock(stats_mutex_);
  stats_.frames_rendered += 1;
  return true;
}

void RenderEngine::render_viewer(const ViewerSnapshot& v, ServedViewer& book, bool reduced) {
  const ViewerState& s = v.state;
  const float scale = reduced ? std::clamp(s.quality.interactive_scale, 0.05f, 1.0f) : 1.0f;
  const int w = std::max(1, int(float(s.width) * scale + 0.5f));
  const int h = std::max(1, int(float(s.height) * scale + 0.5f));
  book.has_frame = true;
  book.scene_revision = shown_revision_;
  book.state_revision = s.state_revision;
  book.reduced = reduced;

  render::ViewImage c;
  std::string error;
  v.sink->begin_render();
  render::ViewRequest request = view_request(s, w, h, true);
  // Frames reduced while interacting are never supersampled: they are meant to be cheap.
  if (reduced) request.supersample = 1;
  const int samples = w * h * supersample_factor(request);
  if (!render_view(std::move(request), &c, &error)) {
    v.sink->cancel_render();
    return;
  }
  if (c.render_ms > 0) viewer_ms_per_sample_ = c.render_ms / double(samples);
  if (!reduced) {  // keep ids and depth for picks at this state
    book.pick.width = c.width;
    book.pick.height = c.height;
    book.pick.ids = std::move(c.ids);
    book.pick.depth = std::move(c.depth);
    book.pick.cells = std::move(c.cells);
    book.pick_valid = true;
    book.pick_scene_revision = shown_revision_;
    book.pick_state_revision = s.state_revision;
  }

  auto frame = std::make_unique<v1::Frame>();
  frame->set_sequence(++book.sequence);
  frame->set_scene_revision(shown_revision_);
  frame->set_state_revision(s.state_revision);
  frame->set_full_width(uint32_t(s.width));
  frame->set_full_height(uint32_t(s.height));
  frame->set_reduced(reduced);
  frame->set_render_ms(c.render_ms);
  frame->set_custom_shader(custom_active_);
  if (c.abandoned) {
    frame->set_abandoned(true);
    frame->set_abandoned_at_row(uint32_t(reduced ? c.abandoned_at_row : c.abandoned_at_row));
    char text[200];
    std::snprintf(text, sizeof text,
                  "frame abandoned after %.0f ms (budget %.0f ms): the custom shader is too "
                  "slow for this view; fix it or regenerate",
                  c.render_ms, options_.frame_budget_ms);
    frame->set_notice(text);
  }
  {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    frame->set_program_error(stats_.last_compile_error);
  }
  const Encoding encoding = s.quality.encoding;
  const int quality = reduced ? s.quality.interactive_jpeg_quality : s.quality.jpeg_quality;
  encoder_.post([sink = v.sink, frame = std::shared_ptr<v1::Frame>(std::move(frame)),
                 rgba = std::move(c.rgba), w, h, encoding, quality]() mutable {
    if (!encode_into(rgba, w, h, encoding, quality, frame.get()).ok()) {
      sink->cancel_render();
      return;
    }
    sink->deliver(std::make_unique<v1::Frame>(std::move(*frame)));
  });
}

Result<PickResult> RenderEngine::pick_in(const render::ViewImage& image, int x, int y) const {
  Result<render::ViewHit> hit = render::hit_at(image, x, y);
  if (!hit.ok()) return hit.status();
  PickResult r;
  r.node = hit.value().node;
  r.position = hit.value().position;
  r.depth = hit.value().depth;
  r.cell = hit.value().cell;
  r.scene_revision = shown_revision_;
  return r;
}

void RenderEngine::pick_viewer(uint32_t viewer, int x, int y, bool select, PickDone done) {
  post([this, viewer, x, y, select, done = std::move(done)](bool alive) {
    if (!alive) return done(Status::precondition("the server is shutting down"));
    std::optional<ViewerSnapshot> v = viewers_.snapshot(viewer);
    if (!v) return done(Status::not_found("no viewer with id " + std::to_string(viewer)));
    ServedViewer& served = served_[viewer];
    std::string error;
    if (!ensure_pick(*v, served, &error)) return done(Status::precondition(error));
    Result<PickResult> r = pick_in(served.pick, x, y);
    // A manipulator handle belongs to the selected object.
    if (r.ok() && scene::is_handle_id(r.value().node)) r.value().node = v->state.selected;
    if (r.ok() && select) {
      const uint32_t node = r.value().node;
      (void)viewers_.update(viewer, [node](ViewerState& s) {
        s.selected = node;
        return Status();
      }, false);
    }
    done(std::move(r));
  });
}

bool RenderEngine::ensure_pick(const ViewerSnapshot& v, ServedViewer& book, std::string* error) {
  if (book.pick_valid && book.pick_scene_revision == shown_revision_ &&
      book.pick_state_revision == v.state.state_revision) {
    return true;
  }
  // Overlays are drawn: the manipulator's handles are in the id target, to be picked.
  if (!render_view(view_request(v.state, v.state.width, v.state.height, true), &book.pick,
                   error)) {
    book.pick_valid = false;
    return false;
  }
  book.pick.rgba.clear();
  book.pick_valid = true;
  book.pick_scene_revision = shown_revision_;
  book.pick_state_revision = v.state.state_revision;
  return true;
}

void RenderEngine::pick_camera(const scene::Camera& camera, int width, int height, int x, int y,
                               PickDone done) {
  post([this, camera, width, height, x, y, done = std::move(done)](bool alive) {
    if (!alive) return done(Status::precondition("the server is shutting down"));
    // Only the picked pixel is drawn (a tile of one pixel: the same ids and depth as the
    // whole image's), so a pick costs one pixel whatever the image's size.
    render::ViewImage c;
    std::string error;
    render::ViewRequest request = single_view(camera, width, height);
    request.region = {x, y, 1, 1};
    const bool drawn = render_view(std::move(request), &c, &error);
    if (stills_.empty()) backend_->release_tile_memory();
    if (!drawn) return done(Status::precondition(error));
    done(pick_in(c, x, y));
  });
}

void RenderEngine::render_image(const scene::Camera& camera, int width, int height,
                                Encoding encoding, int jpeg_quality, int supersample,
                                ImageDone done, std::function<bool()> cancelled) {
  auto still = std::make_shared<std::unique_ptr<Still>>(std::make_unique<Still>());
  Still& st = **still;
  st.request = single_view(camera, width, height);
  st.request.supersample = supersample;
  st.encoding = encoding;
  st.jpeg_quality = jpeg_quality;
  st.done = std::move(done);
  st.cancelled = std::move(cancelled);
  post([this, still](bool alive) {
    if (!alive) return (*still)->done(Status::precondition("the server is shutting down"));
    stills_.push_back(std::move(*still));
    std::lock_guard<std::mutex> lock(stats_mutex_);
    stats_.stills_in_flight = uint32_t(stills_.size());
  });
}

int64_t RenderEngine::tile_pixels(const Still& still) const {
  const double target_ms = viewers_busy(Clock::now()) && viewer_round_ms_ > 0
                               ? std::clamp(options_.tile_share * viewer_round_ms_, 0.5,
                                            options_.idle_tile_ms)
                               : options_.idle_tile_ms;
  const double per_sample = still.ms_per_sample > 0 ? still.ms_per_sample : viewer_ms_per_sample_;
  const int64_t max_pixels = std::max<int64_t>(1, options_.max_tile_pixels);
  if (per_sample <= 0) return std::min(kFirstTilePixels, max_pixels);
  const int ss = supersample_factor(still.request);
  const double pixels = target_ms / per_sample / double(ss * ss);
  return std::clamp<int64_t>(int64_t(pixels), std::min(kMinTilePixels, max_pixels), max_pixels);
}

void RenderEngine::serve_stills() {
  if (stills_.empty()) return;
  Clock::time_point now = Clock::now();
  const bool busy = viewers_busy(now);
  size_t i = still_turn_++ % stills_.size();
  if (busy && now < next_tile_at_) {
    // The viewers' turn; only a still that fits in one tile, small work like a pick,
    // is drawn now (it adds no pause).
    const auto small = std::find_if(stills_.begin(), stills_.end(), [&](const auto& st) {
      return st->tiles == 0 &&
             int64_t(st->request.width) * int64_t(st->request.height) <= tile_pixels(*st);
    });
    if (small == stills_.end()) return;
    i = size_t(small - stills_.begin());
    const Clock::time_point pause_end = next_tile_at_;
    const bool more = draw_tile(*stills_[i]);
    next_tile_at_ = pause_end;
    if (!more) retire_still(i);
    return;
  }
  const bool more = draw_tile(*stills_[i]);
  now = Clock::now();
  // The share of time stills take while viewers are served (Options::still_share).
  const double share = std::clamp(options_.still_share, 0.01, 1.0);
  next_tile_at_ = busy ? now + std::chrono::duration_cast<Clock::duration>(
                                   std::chrono::duration<double, std::milli>(
                                       last_tile_ms_ * (1.0 - share) / share))
                       : now;
  if (!more) retire_still(i);
}

void RenderEngine::retire_still(size_t i) {
  std::unique_ptr<Still> still = std::move(stills_[i]);
  stills_.erase(stills_.begin() + long(i));
  if (stills_.empty()) backend_->release_tile_memory();  // up to 1 GiB for 4096^2 at 2x2
  {
    // Before the client hears: what it reads in GetServerInfo then counts this still.
    std::lock_guard<std::mutex> lock(stats_mutex_);
    stats_.stills_in_flight = uint32_t(stills_.size());
    if (!still->error) stats_.stills_completed += 1;
  }
  if (still->error) return still->done(*still->error);
  finish_still(*still);
}

bool RenderEngine::draw_tile(Still& still) {
  const render::ViewRequest& r = still.request;
  if (still.cancelled && still.cancelled()) {
    {
      std::lock_guard<std::mutex> lock(stats_mutex_);
      stats_.stills_cancelled += 1;
    }
    still.error = Status::precondition(
        "the render was stopped after " + std::to_string(still.tiles) +
        " tiles: its client cancelled it or its deadline passed");
    return false;
  }
  // The scene its tiles show: that of its first tile. A topology or shader change
  // restarts it (the program it was drawn with may be gone).
  const uint64_t generation = backend_->program_generation();
  if (still.begun && (still.snap.topology_revision != compiled_topology_ ||
                      still.generation != generation || !still.snap.flat)) {
    if (++still.restarts > kMaxStillRestarts) {
      still.error = Status::precondition(
          "the scene's shader changed " + std::to_string(still.restarts) +
          " times while the image was rendered: render it again");
      return false;
    }
    still.begun = false;
    std::lock_guard<std::mutex> lock(stats_mutex_);
    stats_.stills_restarted += 1;
  }
  if (!still.begun) {
    sync_scene(false);  // the newest edits, compiled here if they are being prepared
    still.begun = true;
    still.snap = shown_snap_;
    still.generation = generation;
    still.x = still.y = still.strip_height = 0;
    still.tiles = 0;
    still.render_ms = 0;
  }
  const int64_t pixels = tile_pixels(still);
  const bool whole = still.tiles == 0 && int64_t(r.width) * int64_t(r.height) <= pixels;
  render::ViewRequest request = r;
  if (!whole) {
    if (still.rgba.empty()) still.rgba.assign(size_t(r.width) * size_t(r.height) * 4, 0);
    if (still.x == 0) {  // a new strip of rows, about as tall as a square tile
      const int side = int(std::lround(std::sqrt(double(pixels))));
      still.strip_height = std::clamp(side, 1, r.height - still.y);
    }
    int w = int(std::clamp<int64_t>(pixels / still.strip_height, 1, r.width - still.x));
    if (r.width - still.x - w < w / 4) w = r.width - still.x;  // no sliver at the end
    request.region = {still.x, still.y, w, still.strip_height};
  }
  // A parameter edit since its first tile is undone for this tile alone.
  const bool pinned = shown_snap_.revision != still.snap.revision;
  if (pinned) {
    (void)backend_->upload_parameters(*still.snap.flat);
    backend_->show(still.snap.scene, still.snap.flat, still.snap.settings, still.snap.revision);
  }
  request.budget_ms = custom_active_ ? options_.frame_budget_ms : 0;
  render::ViewImage tile;
  const Clock::time_point t0 = Clock::now();
  const Status drawn = backend_->render(request, &tile);
  const double ms = ms_since(t0);
  last_tile_ms_ = ms;
  if (pinned) {
    (void)backend_->upload_parameters(*shown_snap_.flat);
    backend_->show(shown_snap_.scene, shown_snap_.flat, shown_snap_.settings,
                   shown_snap_.revision);
  }
  if (!drawn.ok()) {
    still.error = Status::precondition(drawn.message());
    return false;
  }
  still.tiles += 1;
  still.render_ms += tile.render_ms;
  {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    stats_.still_tiles_rendered += 1;
  }
  const int ss = supersample_factor(r);
  const double samples = double(tile.width) * double(tile.height) * double(ss * ss);
  if (samples > 0 && ms > 0) {  // the newest tile weighs most: cost varies over the image
    still.ms_per_sample =
        still.ms_per_sample > 0 ? 0.5 * (still.ms_per_sample + ms / samples) : ms / samples;
  }
  if (whole) {
    still.rgba = std::move(tile.rgba);
  } else {
    for (int y = 0; y < tile.height; ++y) {
      std::memcpy(&still.rgba[(size_t(still.y + y) * size_t(r.width) + size_t(still.x)) * 4],
                  &tile.rgba[size_t(y) * size_t(tile.width) * 4], size_t(tile.width) * 4);
    }
    still.x += tile.width;
    if (still.x >= r.width) {
      still.x = 0;
      still.y += still.strip_height;
    }
  }
  still.cut_short = tile.abandoned;
  const bool finished = whole || still.y >= r.height || tile.abandoned;
  return !finished;
}

void RenderEngine::finish_still(Still& still) {
  {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    stats_.frames_rendered += 1;
  }
  auto frame = std::make_shared<v1::Frame>();
  frame->set_sequence(1);
  frame->set_scene_revision(still.snap.revision);
  frame->set_full_width(uint32_t(still.request.width));
  frame->set_full_height(uint32_t(still.request.height));
  frame->set_render_ms(still.render_ms);
  frame->set_custom_shader(custom_active_);
  if (still.cut_short) {  // the rest of the image stays black
    frame->set_abandoned(true);
    frame->set_notice("image cut short: the custom shader ran past the frame budget of " +
                      std::to_string(int(options_.frame_budget_ms)) + " ms in a tile");
  }
  auto rgba = std::make_shared<std::vector<uint8_t>>(std::move(still.rgba));
  encoder_.post([rgba, frame, w = still.request.width, h = still.request.height,
                 encoding = still.encoding, quality = still.jpeg_quality,
                 done = std::move(still.done)]() {
    if (Status encoded = encode_into(*rgba, w, h, encoding, quality, frame.get()); !encoded.ok()) {
      return done(Status::precondition(encoded.message()));
    }
    done(frame);
  });
}

}  // namespace dfm::rpc
