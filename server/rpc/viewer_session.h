// Viewer sessions (thesis §5.3): each connected viewer has its own cameras, viewport size
// and layout, mode and selection, and at most one frame stream. The FrameSink between the
// render thread and a stream is the newest-frame-wins mailbox of DESIGN.md "Frames over
// the wire": the render thread renders for a viewer only when its sink is ready (nothing
// being rendered or waiting for it), so one frame is in flight per stream and a slow
// reader costs one render per frame it actually reads.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "dfm.pb.h"
#include "render/renderer.h"
#include "scene/camera.h"
#include "scene/distance_slice.h"
#include "scene/manipulator.h"
#include "scene/status.h"

namespace dfm::rpc {

using Clock = std::chrono::steady_clock;

// The viewer's side of dfm.proto's enums; proto_convert.h converts, checking the wire's
// values, so nothing past it holds a number that names no enumerator.
enum class Layout { kSingle, kDual, kQuad };
enum class Encoding { kJpeg, kPng, kRawRgb };
enum class ViewerMode { kCamera, kSelect, kTranslate, kRotate, kScale };

// The manipulator a viewer in `mode` shows and drags (none in camera and select modes).
scene::ManipulatorMode manipulator_mode(ViewerMode mode);

struct ViewerQuality {
  Encoding encoding = Encoding::kJpeg;
  int jpeg_quality = 90;
  bool subsample_while_interacting = true;
  float interactive_scale = 0.5f;
  int interactive_jpeg_quality = 60;
  int refine_delay_ms = 150;
  int supersample = 1;  // 1 or 2: 2x2 supersampling of full frames (render::ViewOptions)
};

struct NamedCamera {
  std::string name;
  scene::Camera camera;
};

constexpr int kMaxImageSide = 4096;

struct ViewerState {
  uint32_t id = 0;
  int width = 640;
  int height = 480;
  Layout layout = Layout::kSingle;
  std::vector<NamedCamera> cameras;
  ViewerMode mode = ViewerMode::kCamera;
  uint32_t selected = 0;
  bool hide_grid = false;
  bool hide_axes = false;
  bool hide_manipulators = false;
  bool show_slice = false;    // the distance-analysis plane in the 3D view
  scene::SliceSpec slice;     // its plane and transfer function (sample counts unused)
  scene::Handle hovered = scene::Handle::kNone;  // drawn highlighted (Manipulate HOVER)
  scene::Handle active = scene::Handle::kNone;   // being dragged
  float split_x = 0.5f;  // dual and quad layouts: where the cells divide (dfm.proto)
  float split_y = 0.5f;
  // The view mode per layout cell in camera order: cell i shows view_modes[min(i, n - 1)];
  // empty = all shaded (dfm.proto ViewerState.view_modes).
  std::vector<render::ViewMode> view_modes;
  ViewerQuality quality;
  uint64_t state_revision = 1;
  std::string client_name;
};

// Main Perspective, Front, Left, Top (§5.3.1).
std::vector<NamedCamera> default_cameras();
// How many cells (and so cameras) a layout shows; layout_rects gives the cells themselves.
int layout_cell_count(Layout layout);
struct CellRect {
  int x, y, width, height;  // rows from the top
};
// The layout's cells in an image of width x height, in camera order, divided at the
// fractions split_x of the width and split_y of the height.
std::vector<CellRect> layout_rects(Layout layout, int width, int height, float split_x = 0.5f,
                                   float split_y = 0.5f);

// The mailbox of one frame stream. Writer methods are called with the sink's mutex held
// (a recursive one, so a reaction that runs inline cannot deadlock).
class FrameSink {
 public:
  class Writer {
   public:
    virtual ~Writer() = default;
    virtual void write_frame(const v1::Frame* frame) = 0;  // starts an asynchronous write
    virtual void sink_closed() = 0;  // no more frames: end the stream
  };
  explicit FrameSink(std::function<void()> on_ready) : on_ready_(std::move(on_ready)) {}

  void set_writer(Writer* writer);
  // No more writes: the stream is ending. Drops the mailbox.
  void close();
  bool closed() const;
  // -- render thread --
  bool ready_for_render() const;
  void begin_render();
  void cancel_render();
  // -- encoder: the newest frame replaces whatever waits in the mailbox --
  void deliver(std::unique_ptr<v1::Frame> frame);
  // -- writer: the previous write completed --
  void write_done();
  // -- pacing by acknowledgement (dfm.proto SubscribeFramesRequest.max_unacked) --
  void set_window(uint32_t max_unacked);
  void ack(uint64_t sequence);
  uint64_t frames_written() const;

 private:
  void pump_locked();
  mutable std::recursive_mutex mutex_;
  Writer* writer_ = nullptr;
  bool closed_ = false;
  bool rendering_ = false;
  std::unique_ptr<v1::Frame> mailbox_;
  std::unique_ptr<v1::Frame> writing_;
  uint64_t written_ = 0;
  uint32_t window_ = 0;          // 0: no acknowledgements expected
  uint64_t last_delivered_ = 0;  // sequence of the newest frame handed to the mailbox
  uint64_t acked_ = 0;
  std::function<void()> on_ready_;
};

struct ViewerSnapshot {
  ViewerState state;
  std::shared_ptr<FrameSink> sink;  // null when no stream
  bool interacting = false;         // input arrived less than refine_delay_ms ago
  Clock::time_point interacting_until;
};

class ViewerRegistry {
 public:
  // Viewers with neither a stream nor a call for this long are closed.
  explicit ViewerRegistry(std::chrono::milliseconds idle_timeout = std::chrono::seconds(60))
      : idle_timeout_(idle_timeout) {}

  // Called (without the registry lock) when a viewer closes, and when any viewer's state
  // changes (the render thread wakes).
  void set_on_closed(std::function<void(uint32_t)> f) { on_closed_ = std::move(f); }
  void set_on_changed(std::function<void()> f) { on_changed_ = std::move(f); }

  ViewerState open(ViewerState initial);
  scene::Status close(uint32_t id);
  scene::Result<ViewerState> get(uint32_t id);
  // Applies `edit` to a copy of the state; when it returns ok, the copy replaces the state
  // and its state revision grows. `interacting` marks the viewer as being dragged.
  scene::Result<ViewerState> update(uint32_t id,
                                    const std::function<scene::Status(ViewerState&)>& edit,
                                    bool interacting);
  void mark_interacting(uint32_t id);

  // Attaches a frame stream. One that the viewer already has ends: the newest
  // subscription takes over (a client reconnecting must not wait for its old, perhaps
  // half-open, connection to time out).
  scene::Result<std::shared_ptr<FrameSink>> attach_stream(uint32_t id,
                                                          std::function<void()> on_ready);
  // The viewer's client consumed frames up to `sequence` (NOT_FOUND without a stream).
  scene::Status ack(uint32_t id, uint64_t sequence);
  // The stream ended; closes the viewer unless `keep_viewer`.
  void detach_stream(uint32_t id, const std::shared_ptr<FrameSink>& sink, bool keep_viewer);

  std::vector<ViewerSnapshot> snapshots() const;
  std::optional<ViewerSnapshot> snapshot(uint32_t id) const;
  // Closes viewers idle past the timeout; returns how many.
  size_t expire_idle(Clock::time_point now);
  size_t viewer_count() const;
  size_t stream_count() const;

 private:
  struct Entry {
    ViewerState state;
    std::shared_ptr<FrameSink> sink;
    Clock::time_point interacting_until{};
    Clock::time_point last_activity{};
  };
  void changed();
  mutable std::mutex mutex_;
  std::map<uint32_t, Entry> viewers_;
  uint32_t next_id_ = 1;
  std::chrono::milliseconds idle_timeout_;
  std::function<void(uint32_t)> on_closed_;
  std::function<void()> on_changed_;
};

}  // namespace dfm::rpc
