// The render thread of the server (DESIGN.md "A frame", "Frames over the wire"). It owns
// the GL context and the Renderer; every GL call of the process happens here. It keeps the
// loaded program in step with the scene (a parameter edit uploads numbers, a topology edit
// recompiles while the previous program keeps serving, a failed compile is reported and
// the last good program stays), renders a frame for each viewer whose scene revision or
// state changed and whose mailbox is free, and runs one-shot work (picks, images) posted
// by the service. Encoding happens on a small pool beside it, so the render thread only
// renders. Nothing here blocks a gRPC thread: results come back through callbacks.
//
// Fair rendering: a still (render_image) larger than one tile is drawn tile by tile
// (render::ViewRequest::region, identical to an untiled render), one tile per turn of
// the loop, between the viewers' frames and the one-shot work; several stills take turns.
// A tile is sized from the measured cost of the still's earlier tiles so that it takes a
// fraction of a round of viewers' frames, and while viewers are served stills take a
// small share of the time (Options::still_share), so live viewers keep most of their
// frame rate; a small render or a pick waits one tile at most. Between
// tiles the still's client is asked whether it still wants the image (cancelled or past
// its deadline: the still stops there). A still shows the scene of its first tile: a
// parameter edit meanwhile is undone for its tiles alone (its parameters are uploaded
// around each tile), a topology or shader change starts it again.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <future>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "codegen/custom_shader.h"
#include "render/gl_context.h"
#include "render/view_backend.h"
#include "scene/manipulator.h"
#include "rpc/scene_host.h"
#include "rpc/viewer_session.h"
#include "rpc/work_queue.h"

namespace dfm::rpc {

struct PickResult {
  uint32_t node = 0;  // pick target, 0 = background
  glm::vec3 position{0.0f};
  float depth = 1.0f;
  uint64_t scene_revision = 0;
  uint32_t cell = 0;
};

struct EngineStats {
  std::string backend;
  std::string gl_renderer;
  bool software = false;
  uint64_t program_generation = 0;
  uint64_t frames_rendered = 0;
  uint64_t shown_revision = 0;
  std::string last_compile_error;
  double last_compile_ms = 0;
  uint64_t grid_gpu_bytes = 0;
  uint64_t image_gpu_bytes = 0;
  // Stills (render_image), drawn in tiles between the viewers' frames.
  uint64_t still_tiles_rendered = 0;
  uint64_t stills_completed = 0;
  uint64_t stills_cancelled = 0;  // their client cancelled or their deadline passed
  uint64_t stills_refused = 0;    // over the cost budget (still_cost_refusal)
  uint64_t stills_restarted = 0;  // a topology or shader change while they were drawn
  uint32_t stills_in_flight = 0;
  // Topologies whose programs were prepared off the render thread (sync_scene) while the
  // previous ones kept serving, and whether one is being prepared now.
  uint64_t programs_prepared = 0;
  bool preparing = false;
  // The serving program's evaluation (codegen::SceneEvaluation).
  codegen::SceneEvaluation evaluation = codegen::SceneEvaluation::kStraightLine;
};

class RenderEngine {
 public:
  struct Options {
    render::BackendKind backend = render::BackendKind::kAuto;
    int encoder_threads = 2;
    // Custom shaders (§5.2.4) only with this set (dfm-server --allow-custom-shaders).
    bool allow_custom_shaders = false;
    // While a custom shader serves, a frame's ray-marching passes stop after this long.
    double frame_budget_ms = 1000;
    // The most a still may cost, in ray-marching steps (still_cost): what is over it is
    // refused before any work. The default admits a 4096x4096 still of the demo scene's
    // settings with 2x2 supersampling; 0 = no budget.
    uint64_t still_step_budget = kDefaultStillStepBudget;
    // While viewers are being served, stills take at most this share of the time (a tile
    // of T ms is followed by T (1 - share) / share ms without one), in tiles of about
    // tile_share of a round of viewer frames, so viewers keep about 1 - still_share of
    // their frame rate and a frame waits at most a fraction of its own time for a tile.
    // With no viewer to serve, stills take all the time, in tiles of idle_tile_ms (what
    // a pick or small render may wait). Tests set max_tile_pixels to force small tiles.
    double still_share = 0.12;
    double tile_share = 0.25;
    double idle_tile_ms = 50;
    int64_t max_tile_pixels = 512 * 512;
    // Makes the renderer on the render thread; empty = the GL backend on `backend`. Tests
    // pass a render::NullViewBackend here.
    std::function<std::unique_ptr<render::ViewBackend>(std::string* error)> make_backend;
  };

  // The shader panel's view of the programs (GetShader).
  struct ShaderState {
    std::string generated_source;  // for the current topology
    std::string custom_source;     // as the client sent it; empty when none serves
    bool custom_active = false;
    uint64_t topology_revision = 0;
    uint64_t program_generation = 0;
  };
  struct CustomShaderResult {
    scene::Status status;  // a refusal before compiling (stale topology)
    bool ok = false;
    std::vector<codegen::ShaderDiagnostic> diagnostics;
    std::string log;
  };
  static constexpr uint64_t kDefaultStillStepBudget = 32'000'000'000ull;
  // Viewers count as being served while their last frame is this recent.
  static constexpr std::chrono::milliseconds kViewersBusyWindow{250};
  RenderEngine(SceneHost& host, ViewerRegistry& viewers, Options options);
  ~RenderEngine();

  // Starts the render thread and waits until its GL context exists. False with the
  // reason (every backend tried) when no context could be made.
  bool start(std::string* error);
  void stop();
  // Something changed (scene, viewer state, a mailbox freed): look for work.
  void wake();

  // -- one-shot work; `done` runs on the render thread or the encoder pool --
  using PickDone = std::function<void(scene::Result<PickResult>)>;
  void pick_viewer(uint32_t viewer, int x, int y, bool select, PickDone done);
  void pick_camera(const scene::Camera& camera, int width, int height, int x, int y,
                   PickDone done);
  using ImageDone = std::function<void(scene::Result<std::shared_ptr<v1::Frame>>)>;
  // `supersample` 2: 2x2 supersampled anti-aliasing (render::ViewOptions), else 1.
  // `cancelled` (may be empty) is asked on the render thread before each tile, never
  // after `done`: true (the client cancelled, its deadline passed) stops the still there,
  // and `done` gets an error.
  void render_image(const scene::Camera& camera, int width, int height, Encoding encoding,
                    int jpeg_quality, int supersample, ImageDone done,
                    std::function<bool()> cancelled = {});
  // The cost of a still in ray-marching steps, an upper bound: pixels x supersample^2 x
  // (max_steps + shadow_steps x lights + ao_samples) at the scene's settings now.
  uint64_t still_cost(int width, int height, int supersample) const;
  // Why a still of this size is refused (over Options::still_step_budget; the service
  // answers RESOURCE_EXHAUSTED with it), or empty when it is admitted. Counts refusals.
  std::string still_cost_refusal(int width, int height, int supersample);

  // A manipulator command (dfm.proto Manipulate); runs on the render thread, where the
  // viewer's id target and its drag state live.
  struct ManipulateResult {
    uint32_t handle = 0;
    uint32_t node = 0;
    uint64_t revision = 0;
    glm::vec3 translation{0.0f};
    glm::vec4 rotation{0, 0, 0, 1};
    glm::vec3 scale{1.0f};
    float angle_degrees = 0;
    float factor = 1;
    glm::vec3 center{0.0f};
  };
  enum class Phase { kHover, kBegin, kDrag, kEnd, kCancel };
  using ManipulateDone = std::function<void(scene::Result<ManipulateResult>)>;
  void manipulate(uint32_t viewer, Phase phase, float x, float y, uint32_t handle,
                  ManipulateDone done);

  EngineStats stats() const;

  // -- the shader panel --
  const Options& options() const { return options_; }
  ShaderState shader_state() const;
  // The shader of the scene as it is now: the render thread first catches up with the
  // newest topology (compiling it if needed), so a source fetched right after an edit is
  // not already stale. `done` runs on the render thread.
  void current_shader(std::function<void(ShaderState)> done);
  // Guards, compiles and (on success) serves `source` instead of the generated shader.
  // The caller checks options().allow_custom_shaders. `done` runs on the render thread.
  using CustomShaderDone = std::function<void(CustomShaderResult)>;
  // `based_on_topology` (0 = any) must be the topology the shader is generated for now.
  void set_custom_shader(std::string source, uint64_t based_on_topology, CustomShaderDone done);
  // Serves the generated shader again; `done` runs on the render thread.
  void regenerate_shader(std::function<void()> done);

 private:
  struct Drag {  // a manipulator drag in progress
    bool active = false;
    uint32_t handle = 0;
    NodeId node = 0;      // the transform or scale node being edited
    bool edited = false;  // something entered the undo group (CANCEL undoes it)
    size_t cell = 0;
    CellRect rect{0, 0, 1, 1};
    scene::Camera camera;
    glm::vec3 center{0.0f};
    glm::vec3 axis{0.0f};        // world direction of the handle
    glm::mat3 to_parent{1.0f};   // world vectors -> the node's parent space
    float grab_s = 0;            // translate/scale: parameter on the axis at BEGIN
    glm::vec3 grab_point{0.0f};  // rotate: point on the wheel plane at BEGIN
    float grab_radius = 0;       // uniform scale: screen distance from the centre
    glm::vec3 translation0{0.0f};
    glm::quat rotation0{1, 0, 0, 0};
    glm::vec3 factors0{1.0f};
    float last_angle = 0;
    float last_factor = 1;
  };
  // What the render thread keeps of each viewer it serves: the stream it feeds, which
  // scene and state its last frame showed, the ids and depth of its last full-size frame
  // (picks and drags read them without a render) and its drag.
  struct ServedViewer {
    std::shared_ptr<FrameSink> sink;
    bool has_frame = false;
    uint64_t scene_revision = 0;
    uint64_t state_revision = 0;
    bool reduced = false;
    uint64_t sequence = 0;
    // The latest full-size composite's ids and depth, for picking without a render.
    bool pick_valid = false;
    uint64_t pick_scene_revision = 0;
    uint64_t pick_state_revision = 0;
    render::ViewImage pick;  // colour dropped
    Drag drag;
  };
  using Task = std::function<void(bool alive)>;

  // A still being drawn tile by tile (render_image), render thread only.
  struct Still {
    render::ViewRequest request;  // one camera filling the image
    Encoding encoding = Encoding::kPng;
    int jpeg_quality = 90;
    ImageDone done;
    std::function<bool()> cancelled;
    FlatSnapshot snap;            // the scene its tiles show (that of its first tile)
    uint64_t generation = 0;      // the program its tiles are drawn with
    bool begun = false;
    int restarts = 0;
    std::vector<uint8_t> rgba;    // the whole image, filled tile by tile
    int x = 0, y = 0, strip_height = 0;  // the next tile's corner; the current strip's rows
    double ms_per_sample = 0;     // measured on its tiles
    double render_ms = 0;
    int tiles = 0;
    bool cut_short = false;       // a tile ran past a custom shader's frame budget
    std::optional<scene::Status> error;  // why it stopped unfinished
  };

  void post(Task task);
  void run(std::promise<std::string>* started);
  // Loads the newest snapshot's programs and parameters. A topology whose programs the
  // backend can prepare off the render thread (ViewBackend::prepares_off_thread) is handed
  // to the preparing thread first, with `off_thread`, and the shown snapshot keeps serving
  // until that is done; without, or once it is, the compile happens here.
  void sync_scene(bool off_thread = true);
  // The preparing thread: runs one job at a time with a preparer it makes, uses and
  // destroys itself (its GL context lives on that thread).
  void prepare_loop();
  // After the serving program changed outside sync_scene: every viewer gets a new frame.
  void invalidate_frames();
  void publish_shader_state();
  void serve_viewers(Clock::time_point* next_deadline);
  // One tile of the still whose turn it is (or the whole of a still that fits in one).
  void serve_stills();
  // Draws the next tile of `still`; false when it is finished or stopped (`error`).
  bool draw_tile(Still& still);
  // Takes stills_[i], finished or stopped, out of the queue and answers its client.
  void retire_still(size_t i);
  // Encodes a finished still and answers its client (on the encoder pool).
  void finish_still(Still& still);
  // The pixel count of the next tile: what tile_share of a round of viewers' frames (or
  // idle_tile_ms) buys at the still's measured cost.
  int64_t tile_pixels(const Still& still) const;
  bool viewers_busy(Clock::time_point now) const {
    return now - last_viewer_frame_ < kViewersBusyWindow;
  }
  void render_viewer(const ViewerSnapshot& viewer, ServedViewer& served, bool reduced);
  // Renders `request` with the serving program (and the custom shader's budget).
  bool render_view(render::ViewRequest request, render::ViewImage* out, std::string* error);
  // The viewer's full-size ids and depth for its current state (rendered when stale).
  bool ensure_pick(const ViewerSnapshot& v, ServedViewer& served, std::string* error);
  // A picked pixel as the service reports it.
  scene::Result<PickResult> pick_in(const render::ViewImage& image, int x, int y) const;

  SceneHost& host_;
  ViewerRegistry& viewers_;
  Options options_;
  std::unique_ptr<render::ViewBackend> backend_;  // render thread only
  WorkQueue encoder_;

  std::shared_ptr<SceneListener> listener_;
  std::thread thread_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  bool stop_ = false;
  bool dirty_ = true;
  std::deque<Task> tasks_;

  // render thread only
  uint64_t compiled_topology_ = ~uint64_t(0);
  uint64_t failed_topology_ = ~uint64_t(0);
  uint64_t shown_revision_ = ~uint64_t(0);
  std::map<uint32_t, ServedViewer> served_;
  size_t round_robin_ = 0;
  FlatSnapshot shown_snap_;  // the snapshot of shown_revision_
  std::deque<std::unique_ptr<Still>> stills_;
  size_t still_turn_ = 0;
  Clock::time_point next_tile_at_{};     // while viewers are busy: still_share's pause
  double last_tile_ms_ = 0;
  double viewer_round_ms_ = 0;           // time of the last round that rendered frames
  Clock::time_point last_viewer_frame_{};
  double viewer_ms_per_sample_ = 0;      // measured on viewers' frames: a first guess
  bool custom_active_ = false;
  std::string custom_source_;     // as the client sent it
  std::string generated_source_;  // the raymarch fragment of compiled_topology_

  // Preparing programs off the render thread (sync_scene, prepare_loop).
  std::thread preparer_;
  std::mutex prepare_mutex_;
  std::condition_variable prepare_cv_;
  std::shared_ptr<const scene::FlatScene> prepare_job_;  // under prepare_mutex_
  uint64_t prepare_job_topology_ = 0;                    // under prepare_mutex_
  bool prepare_busy_ = false;        // a job queued or running (under prepare_mutex_)
  bool prepare_stop_ = false;        // under prepare_mutex_
  bool preparer_failed_ = false;     // no preparer could be made (under prepare_mutex_)
  uint64_t prepared_topology_ = ~uint64_t(0);  // the last job done (under prepare_mutex_)
  // render thread only: whether the backend prepares this topology off the thread
  uint64_t checked_topology_ = ~uint64_t(0);
  bool checked_off_thread_ = false;
  bool awaiting_preparation_ = false;  // the newest topology is being prepared

  mutable std::mutex stats_mutex_;
  EngineStats stats_;
  ShaderState shader_state_;  // under stats_mutex_
};

}  // namespace dfm::rpc
