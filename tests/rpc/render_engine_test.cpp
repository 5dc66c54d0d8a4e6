// The render thread's scheduling (rpc/render_engine.h) on the null backend
// (render/null_view_backend.h): no GL, no pixels, so it runs on any machine. What is
// asserted is what a viewer relies on: a new stream gets a frame, an edit shows, a slow
// reader costs one render per frame it reads (newest wins), a new subscription takes the
// stream over, idle viewers expire, a failed compile keeps the last good program serving,
// and work posted after shutdown is refused; stills (render_image) are drawn in tiles that
// put together give the untiled image, stop between tiles once their client gives up,
// leave viewers and smaller stills their turn, and show the scene of their first tile.
// Every wait is on an event (a frame written,
// a callback run, a render begun), with a deadline only to fail instead of hanging.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <functional>
#include <future>
#include <memory>
#include <mutex>
#include <vector>

#include <gtest/gtest.h>

#include "render/null_view_backend.h"
#include "rpc/render_engine.h"
#include "rpc/scene_host.h"
#include "rpc/viewer_session.h"
#include "scene/demo_scene.h"

namespace dfm::rpc {
namespace {

constexpr int kViewerW = 64, kViewerH = 48;
constexpr int kStillMinSide = 16;  // stills in these tests are at least this wide
constexpr auto kDeadline = std::chrono::seconds(30);

// A stream's writer that keeps every frame; the test decides when a write completes.
// It leaves its sink as it goes out of scope, so the render thread, which may still be
// serving the viewer, never writes to a writer that is gone (UBSan saw one in the
// DFM_SANITIZE run).
class RecordingWriter : public FrameSink::Writer {
 public:
  ~RecordingWriter() override {
    if (sink_) sink_->set_writer(nullptr);
  }
  void attached(std::shared_ptr<FrameSink> sink) { sink_ = std::move(sink); }
  void write_frame(const v1::Frame* frame) override {
    std::lock_guard<std::mutex> lock(mutex_);
    frames_.push_back(*frame);
    cv_.notify_all();
  }
  void sink_closed() override {
    std::lock_guard<std::mutex> lock(mutex_);
    closed_ = true;
    cv_.notify_all();
  }
  // Waits until `pred` holds over the frames written so far; false at the deadline.
  bool wait(const std::function<bool(const std::vector<v1::Frame>&, bool closed)>& pred) {
    std::unique_lock<std::mutex> lock(mutex_);
    return cv_.wait_for(lock, kDeadline, [&] { return pred(frames_, closed_); });
  }
  std::vector<v1::Frame> frames() {
    std::lock_guard<std::mutex> lock(mutex_);
    return frames_;
  }

 private:
  std::shared_ptr<FrameSink> sink_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::vector<v1::Frame> frames_;
  bool closed_ = false;
};

// A latch the null backend's render hook can wait on, so a test holds a frame in flight.
class Gate {
 public:
  void close() {
    std::lock_guard<std::mutex> lock(mutex_);
    open_ = false;
  }
  void open() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      open_ = true;
    }
    cv_.notify_all();
  }
  // Called on the render thread: blocks while closed, after telling the test it is here.
  void pass() {
    std::unique_lock<std::mutex> lock(mutex_);
    ++waiting_;
    cv_.notify_all();
    cv_.wait_for(lock, kDeadline, [&] { return open_; });
    --waiting_;
  }
  bool wait_for_waiter() {
    std::unique_lock<std::mutex> lock(mutex_);
    return cv_.wait_for(lock, kDeadline, [&] { return waiting_ > 0; });
  }

 private:
  std::mutex mutex_;
  std::condition_variable cv_;
  bool open_ = true;
  int waiting_ = 0;
};

class RenderEngineTest : public ::testing::Test {
 protected:
  void SetUp() override { start(); }
  void TearDown() override {
    gate_.open();
    prepare_gate_.open();
    if (engine_) engine_->stop();
  }

  void start(std::chrono::milliseconds idle_timeout = std::chrono::seconds(60)) {
    viewers_ = std::make_unique<ViewerRegistry>(idle_timeout);
    RenderEngine::Options options;
    options.encoder_threads = 1;
    options.max_tile_pixels = max_tile_pixels_;
    options.still_step_budget = still_step_budget_;
    options.make_backend = [this](std::string*) {
      render::NullViewBackend::Hooks hooks;
      hooks.position_pattern = position_pattern_;
      hooks.on_render = [this](const render::ViewRequest& r) {
        if (r.region.width > 0 && r.width >= kStillMinSide) {  // a still's tile, not a pick
          tiles_.fetch_add(1);
          if (tile_hook_) tile_hook_(r);
        }
        if (r.width == kViewerW && r.height == kViewerH) {
          viewer_renders_.fetch_add(1);
          gate_.pass();
        }
      };
      hooks.on_compile = [this]() {
        if (!refuse_compiles_.load()) return scene::Status();
        return scene::Status::precondition("refused by the test");
      };
      if (prepare_off_thread_) {
        hooks.on_prepare = [this]() {
          prepare_gate_.pass();
          return scene::Status();
        };
      }
      auto b = std::make_unique<render::NullViewBackend>(hooks);
      backend_ = b.get();
      return b;
    };
    engine_ = std::make_unique<RenderEngine>(host_, *viewers_, options);
    viewers_->set_on_changed([this] { engine_->wake(); });
    viewers_->set_on_closed([this](uint32_t) { closed_.fetch_add(1); });
    std::string error;
    ASSERT_TRUE(engine_->start(&error)) << error;
  }

  uint32_t open_viewer() {
    ViewerState s;
    s.width = kViewerW;
    s.height = kViewerH;
    s.quality.encoding = Encoding::kRawRgb;
    return viewers_->open(s).id;
  }
  std::shared_ptr<FrameSink> attach(uint32_t viewer, RecordingWriter* writer) {
    scene::Result<std::shared_ptr<FrameSink>> sink =
        viewers_->attach_stream(viewer, [this] { engine_->wake(); });
    EXPECT_TRUE(sink.ok()) << sink.status().message();
    sink.value()->set_writer(writer);
    writer->attached(sink.value());
    return sink.value();
  }
  // Returns once the render thread has been round its loop at least once after the call:
  // the second of two posted tasks runs after the loop iteration of the first ended.
  void barrier() {
    for (int i = 0; i < 2; ++i) {
      std::promise<void> ran;
      engine_->pick_camera(scene::demo_camera(), 4, 4, 0, 0,
                           [&](scene::Result<PickResult>) { ran.set_value(); });
      ASSERT_EQ(ran.get_future().wait_for(kDeadline), std::future_status::ready);
    }
  }
  uint64_t param_edit(float radius) {
    std::shared_ptr<const scene::SceneGraph> g = host_.snapshot();
    NodeId sphere = 0;
    for (const auto& [id, n] : g->nodes()) {
      if (n.name == "Sphere") sphere = id;
    }
    scene::Result<uint64_t> r = host_.set_params(sphere, {{"radius", {radius}}}, EditOrigin{});
    EXPECT_TRUE(r.ok()) << r.status().message();
    return host_.revision();
  }
  uint64_t topology_edit() {
    scene::AddNodeRequest add;
    add.kind = scene::NodeKind::kSphere;
    scene::Result<AddResult> r = host_.add_node(add, EditOrigin{});
    EXPECT_TRUE(r.ok()) << r.status().message();
    return host_.revision();
  }
  static bool shows(const v1::Frame& f, uint64_t revision) {
    const uint32_t c = render::NullViewBackend::revision_colour(revision);
    return f.scene_revision() == revision && f.data().size() >= 3 &&
           uint8_t(f.data()[0]) == uint8_t(c >> 16) && uint8_t(f.data()[1]) == uint8_t(c >> 8) &&
           uint8_t(f.data()[2]) == uint8_t(c);
  }

  // A still on the engine; `done` gets its result.
  void still(int width, int height, RenderEngine::ImageDone done,
             std::function<bool()> cancelled = {}) {
    engine_->render_image(scene::demo_camera(), width, height, Encoding::kRawRgb, 90, 1,
                          std::move(done), std::move(cancelled));
  }
  void restart(int64_t max_tile_pixels, bool position_pattern) {
    engine_->stop();
    engine_.reset();
    max_tile_pixels_ = max_tile_pixels;
    position_pattern_ = position_pattern;
    start();
  }

  SceneHost host_{scene::make_demo_scene()};
  int64_t max_tile_pixels_ = 512 * 512;
  uint64_t still_step_budget_ = RenderEngine::kDefaultStillStepBudget;
  bool position_pattern_ = false;
  std::atomic<int> tiles_{0};
  std::function<void(const render::ViewRequest&)> tile_hook_;  // render thread
  std::unique_ptr<ViewerRegistry> viewers_;
  std::unique_ptr<RenderEngine> engine_;
  render::NullViewBackend* backend_ = nullptr;  // owned by the engine
  Gate gate_;
  Gate prepare_gate_;             // held by the preparing thread (prepare_off_thread_)
  bool prepare_off_thread_ = false;
  std::atomic<int> viewer_renders_{0};
  std::atomic<int> closed_{0};
  std::atomic<bool> refuse_compiles_{false};
};

TEST_F(RenderEngineTest, ANewStreamGetsAFrameAndEditsShowWithoutRecompilingForParameters) {
  RecordingWriter writer;
  const uint32_t viewer = open_viewer();
  std::shared_ptr<FrameSink> sink = attach(viewer, &writer);
  const uint64_t first = host_.revision();
  ASSERT_TRUE(writer.wait([&](auto& f, bool) { return !f.empty(); }));
  const v1::Frame f0 = writer.frames().front();
  EXPECT_TRUE(shows(f0, first));
  EXPECT_EQ(f0.width(), uint32_t(kViewerW));
  EXPECT_EQ(f0.height(), uint32_t(kViewerH));
  EXPECT_EQ(f0.data().size(), size_t(kViewerW * kViewerH * 3)) << "raw RGB as the viewer asked";
  EXPECT_EQ(f0.sequence(), 1u);

  const uint64_t compiles = backend_->compiles();
  sink->write_done();
  const uint64_t edited = param_edit(0.7f);
  ASSERT_TRUE(writer.wait([&](auto& f, bool) { return shows(f.back(), edited); }));
  EXPECT_EQ(backend_->compiles(), compiles) << "a parameter edit is an upload";
  sink->write_done();
  const uint64_t added = topology_edit();
  ASSERT_TRUE(writer.wait([&](auto& f, bool) { return shows(f.back(), added); }));
  EXPECT_EQ(backend_->compiles(), compiles + 1) << "a topology edit compiles once";
  const std::vector<v1::Frame> all = writer.frames();
  for (size_t i = 1; i < all.size(); ++i) EXPECT_GT(all[i].sequence(), all[i - 1].sequence());
}

TEST_F(RenderEngineTest, ASlowReaderCostsOneRenderPerFrameItReadsAndGetsTheNewest) {
  RecordingWriter writer;
  const uint32_t viewer = open_viewer();
  std::shared_ptr<FrameSink> sink = attach(viewer, &writer);
  ASSERT_TRUE(writer.wait([&](auto& f, bool) { return f.size() == 1; }));
  // The first frame is being written (no write_done): the engine may prepare one more
  // into the mailbox, and then nothing until the reader takes it.
  uint64_t last = 0;
  for (int i = 0; i < 10; ++i) {
    last = param_edit(0.5f + 0.05f * float(i));
    barrier();
  }
  EXPECT_LE(viewer_renders_.load(), 2) << "renders for frames nobody reads";
  EXPECT_EQ(writer.frames().size(), 1u);
  // The reader catches up: the frame in the mailbox goes out, then one of the newest
  // revision, and the stream ends on what the scene is now.
  sink->write_done();
  ASSERT_TRUE(writer.wait([&](auto& f, bool) { return f.size() >= 2; }));
  sink->write_done();
  ASSERT_TRUE(writer.wait([&](auto& f, bool) { return shows(f.back(), last); }));
  EXPECT_LE(viewer_renders_.load(), 3);
}

TEST_F(RenderEngineTest, AFrameInFlightIsNotLostWhenEditsArriveDuringIt) {
  RecordingWriter writer;
  const uint32_t viewer = open_viewer();
  gate_.close();  // the first render waits at the gate
  std::shared_ptr<FrameSink> sink = attach(viewer, &writer);
  ASSERT_TRUE(gate_.wait_for_waiter());
  const uint64_t before = host_.revision();
  const uint64_t after = param_edit(0.9f);
  gate_.open();
  // The held frame shows what the scene was when it started; the edit follows it.
  ASSERT_TRUE(writer.wait([&](auto& f, bool) { return !f.empty(); }));
  EXPECT_TRUE(shows(writer.frames().front(), before));
  sink->write_done();
  ASSERT_TRUE(writer.wait([&](auto& f, bool) { return shows(f.back(), after); }));
}

TEST_F(RenderEngineTest, ANewSubscriptionTakesTheStreamOver) {
  RecordingWriter first, second;
  const uint32_t viewer = open_viewer();
  std::shared_ptr<FrameSink> a = attach(viewer, &first);
  ASSERT_TRUE(first.wait([&](auto& f, bool) { return !f.empty(); }));
  std::shared_ptr<FrameSink> b = attach(viewer, &second);
  ASSERT_TRUE(first.wait([&](auto&, bool closed) { return closed; })) << "the old stream ends";
  ASSERT_TRUE(second.wait([&](auto& f, bool) { return !f.empty(); }))
      << "the new stream starts with a frame although nothing changed";
  EXPECT_GT(second.frames().front().sequence(), first.frames().back().sequence())
      << "sequence numbers go on across the takeover";
  EXPECT_EQ(viewers_->stream_count(), 1u);
}

TEST_F(RenderEngineTest, AFailedCompileKeepsTheLastGoodProgramServing) {
  RecordingWriter writer;
  const uint32_t viewer = open_viewer();
  std::shared_ptr<FrameSink> sink = attach(viewer, &writer);
  const uint64_t good = host_.revision();
  ASSERT_TRUE(writer.wait([&](auto& f, bool) { return !f.empty(); }));
  refuse_compiles_ = true;
  const uint64_t generation = backend_->program_generation();
  topology_edit();
  barrier();
  EXPECT_EQ(engine_->stats().last_compile_error, "refused by the test");
  EXPECT_EQ(engine_->stats().shown_revision, good);
  EXPECT_EQ(backend_->program_generation(), generation);
  // The next topology edit that compiles is shown, and the error clears.
  refuse_compiles_ = false;
  const uint64_t fixed = topology_edit();
  sink->write_done();
  ASSERT_TRUE(writer.wait([&](auto& f, bool) { return shows(f.back(), fixed); }));
  EXPECT_TRUE(engine_->stats().last_compile_error.empty());
}

// Issue 17: a topology whose programs compile off the render thread (a new template shape
// on llvmpipe) leaves every viewer served meanwhile: a viewer that moves gets frames of the
// scene shown so far, and the edit shows once its programs are ready. One-shot work asked
// for after the edit (a still) does not wait for that: it compiles at once and shows it.
TEST_F(RenderEngineTest, ATopologyPreparedOffTheRenderThreadLeavesViewersServed) {
  engine_->stop();
  engine_.reset();
  prepare_off_thread_ = true;
  start();
  RecordingWriter writer;
  const uint32_t viewer = open_viewer();
  std::shared_ptr<FrameSink> sink = attach(viewer, &writer);
  const uint64_t before = host_.revision();
  ASSERT_TRUE(writer.wait([&](auto& f, bool) { return !f.empty(); }));
  EXPECT_EQ(backend_->preparations(), 0u) << "the first program is compiled before serving";
  const uint64_t compiles = backend_->compiles();

  prepare_gate_.close();
  const uint64_t added = topology_edit();
  ASSERT_TRUE(prepare_gate_.wait_for_waiter()) << "the edit is prepared off the render thread";
  EXPECT_TRUE(engine_->stats().preparing);
  // The viewer moves while the preparation is held: a frame of the shown scene comes.
  sink->write_done();
  ASSERT_TRUE(viewers_->update(viewer, [](ViewerState& st) {
    st.selected = 1;
    return scene::Status();
  }, false).ok());
  const uint64_t moved = viewers_->get(viewer).value().state_revision;
  ASSERT_TRUE(writer.wait([&](auto& f, bool) { return f.back().state_revision() == moved; }));
  EXPECT_TRUE(shows(writer.frames().back(), before));
  EXPECT_EQ(backend_->compiles(), compiles) << "nothing compiled on the render thread yet";

  // Released: the edit shows, compiled once on the render thread after its preparation.
  sink->write_done();
  prepare_gate_.open();
  ASSERT_TRUE(writer.wait([&](auto& f, bool) { return shows(f.back(), added); }));
  EXPECT_EQ(backend_->preparations(), 1u);
  EXPECT_EQ(backend_->compiles(), compiles + 1);
  EXPECT_EQ(engine_->stats().programs_prepared, 1u);
  EXPECT_FALSE(engine_->stats().preparing);

  // A still asked for right after a topology edit shows it, held preparation or not.
  prepare_gate_.close();
  const uint64_t again = topology_edit();
  ASSERT_TRUE(prepare_gate_.wait_for_waiter());
  std::promise<scene::Result<std::shared_ptr<v1::Frame>>> image;
  still(kStillMinSide, kStillMinSide, [&](scene::Result<std::shared_ptr<v1::Frame>> r) { image.set_value(std::move(r)); });
  auto got = image.get_future();
  ASSERT_EQ(got.wait_for(kDeadline), std::future_status::ready);
  scene::Result<std::shared_ptr<v1::Frame>> result = got.get();
  ASSERT_TRUE(result.ok()) << result.status().message();
  EXPECT_TRUE(shows(*result.value(), again));
  prepare_gate_.open();
}

TEST_F(RenderEngineTest, IdleViewersExpireAndViewersWithAStreamDoNot) {
  engine_->stop();
  engine_.reset();
  start(std::chrono::milliseconds(0));
  // Hold the render thread inside a task while both viewers open, so the streaming one
  // has its stream before the loop looks for idle viewers.
  std::promise<void> holding, release;
  std::shared_future<void> released = release.get_future().share();
  engine_->pick_camera(scene::demo_camera(), 4, 4, 0, 0, [&](scene::Result<PickResult>) {
    holding.set_value();
    released.wait();
  });
  ASSERT_EQ(holding.get_future().wait_for(kDeadline), std::future_status::ready);
  RecordingWriter writer;
  const uint32_t streaming = open_viewer();
  std::shared_ptr<FrameSink> sink = attach(streaming, &writer);
  const uint32_t idle = open_viewer();
  release.set_value();
  barrier();
  EXPECT_FALSE(viewers_->snapshot(idle).has_value()) << "closed by the render loop";
  EXPECT_TRUE(viewers_->snapshot(streaming).has_value());
  EXPECT_EQ(closed_.load(), 1);
}

TEST_F(RenderEngineTest, WorkPostedAfterShutdownIsRefused) {
  engine_->stop();
  bool called = false;
  scene::Status status;
  engine_->pick_camera(scene::demo_camera(), 4, 4, 0, 0, [&](scene::Result<PickResult> r) {
    called = true;
    status = r.status();
  });
  EXPECT_TRUE(called) << "refused at once, not queued";
  EXPECT_NE(status.message().find("shutting down"), std::string::npos) << status.message();
}

// A result slot a callback on another thread fills, waited for as an event.
template <typename T>
struct Slot {
  std::promise<T> promise;
  std::future<T> future = promise.get_future();
  bool wait() { return future.wait_for(kDeadline) == std::future_status::ready; }
};
using StillResult = scene::Result<std::shared_ptr<v1::Frame>>;

TEST_F(RenderEngineTest, AStillDrawnInTilesEqualsTheUntiledImage) {
  restart(/*max_tile_pixels=*/700, /*position_pattern=*/true);
  const int w = 100, h = 70;  // tiles that do not divide the image
  Slot<StillResult> result;
  still(w, h, [&](StillResult r) { result.promise.set_value(std::move(r)); });
  ASSERT_TRUE(result.wait());
  const StillResult r = result.future.get();
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_GE(tiles_.load(), w * h / 700) << "drawn in tiles";
  const std::string& data = r.value()->data();
  ASSERT_EQ(data.size(), size_t(w * h * 3));
  // The null backend's pattern of the whole image: (x, y, revision) in every pixel.
  const uint8_t revision = uint8_t(host_.revision());
  size_t wrong = 0;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const size_t i = (size_t(y) * w + size_t(x)) * 3;
      wrong += uint8_t(data[i]) != uint8_t(x) || uint8_t(data[i + 1]) != uint8_t(y) ||
               uint8_t(data[i + 2]) != revision;
    }
  }
  EXPECT_EQ(wrong, 0u);
  EXPECT_EQ(engine_->stats().stills_completed, 1u);
  EXPECT_EQ(engine_->stats().still_tiles_rendered, uint64_t(tiles_.load()));
}

TEST_F(RenderEngineTest, ACancelledStillStopsWithinOneTile) {
  restart(/*max_tile_pixels=*/256, /*position_pattern=*/false);
  std::atomic<bool> gave_up{false};
  // The client gives up while the third tile is being drawn.
  tile_hook_ = [&](const render::ViewRequest&) {
    if (tiles_.load() == 3) gave_up = true;
  };
  Slot<StillResult> result;
  still(64, 64, [&](StillResult r) { result.promise.set_value(std::move(r)); },
        [&] { return gave_up.load(); });
  ASSERT_TRUE(result.wait());
  const StillResult r = result.future.get();
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("cancelled"), std::string::npos) << r.status().message();
  EXPECT_EQ(tiles_.load(), 3) << "no tile after the one during which the client gave up";
  EXPECT_EQ(engine_->stats().stills_cancelled, 1u);
  EXPECT_EQ(engine_->stats().stills_completed, 0u);
  EXPECT_EQ(engine_->stats().stills_in_flight, 0u);
}

TEST_F(RenderEngineTest, ASmallStillIssuedDuringABigOneFinishesFirst) {
  restart(/*max_tile_pixels=*/256, /*position_pattern=*/false);
  Gate first_tile;
  first_tile.close();
  tile_hook_ = [&](const render::ViewRequest&) {
    if (tiles_.load() == 1) first_tile.pass();
  };
  std::atomic<int> order{0};
  std::atomic<int> big_done{0}, small_done{0};
  Slot<StillResult> big, small;
  still(128, 128, [&](StillResult r) {  // 64 tiles
    big_done = ++order;
    big.promise.set_value(std::move(r));
  });
  ASSERT_TRUE(first_tile.wait_for_waiter()) << "the big still is being drawn";
  still(16, 16, [&](StillResult r) {  // one tile
    small_done = ++order;
    small.promise.set_value(std::move(r));
  });
  first_tile.open();
  ASSERT_TRUE(small.wait());
  ASSERT_TRUE(big.wait());
  EXPECT_TRUE(small.future.get().ok());
  EXPECT_TRUE(big.future.get().ok());
  EXPECT_LT(small_done.load(), big_done.load()) << "the small still waited for the big one";
}

TEST_F(RenderEngineTest, ViewersGetFramesBetweenTheTilesOfAStillThatShowsItsFirstScene) {
  restart(/*max_tile_pixels=*/256, /*position_pattern=*/true);
  RecordingWriter writer;
  const uint32_t viewer = open_viewer();
  std::shared_ptr<FrameSink> sink = attach(viewer, &writer);
  ASSERT_TRUE(writer.wait([&](auto& f, bool) { return !f.empty(); }));
  sink->write_done();
  const uint64_t first = host_.revision();
  // Tile 5 waits while the test edits the scene; tile 6 waits until the viewer has its
  // frame of the edit, which the render thread drew between the two tiles.
  Gate tile5, tile6;
  tile5.close();
  tile6.close();
  tile_hook_ = [&](const render::ViewRequest&) {
    if (tiles_.load() == 5) tile5.pass();
    if (tiles_.load() == 6) tile6.pass();
  };
  std::atomic<bool> still_done{false};
  Slot<StillResult> result;
  still(64, 64, [&](StillResult r) {  // 16 tiles
    still_done = true;
    result.promise.set_value(std::move(r));
  });
  ASSERT_TRUE(tile5.wait_for_waiter());
  const uint64_t edited = param_edit(0.6f);
  tile5.open();
  ASSERT_TRUE(writer.wait([&](auto& f, bool) {
    return !f.empty() && f.back().scene_revision() == edited;
  })) << "the viewer's frame of the edit came while the still was in flight";
  EXPECT_FALSE(still_done.load());
  EXPECT_EQ(engine_->stats().stills_in_flight, 1u);
  tile6.open();
  ASSERT_TRUE(result.wait());
  const StillResult r = result.future.get();
  ASSERT_TRUE(r.ok()) << r.status().message();
  // Every tile shows the scene of the first tile, those after the edit too.
  EXPECT_EQ(r.value()->scene_revision(), first);
  const std::string& data = r.value()->data();
  size_t other = 0;
  for (size_t i = 2; i < data.size(); i += 3) other += uint8_t(data[i]) != uint8_t(first);
  EXPECT_EQ(other, 0u);
}

TEST_F(RenderEngineTest, ATopologyEditDuringAStillStartsItAgainOnTheNewScene) {
  restart(/*max_tile_pixels=*/256, /*position_pattern=*/true);
  Gate tile3;
  tile3.close();
  tile_hook_ = [&](const render::ViewRequest&) {
    if (tiles_.load() == 3) tile3.pass();
  };
  Slot<StillResult> result;
  still(64, 64, [&](StillResult r) { result.promise.set_value(std::move(r)); });
  ASSERT_TRUE(tile3.wait_for_waiter());
  const uint64_t added = topology_edit();
  tile3.open();
  ASSERT_TRUE(result.wait());
  const StillResult r = result.future.get();
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_EQ(r.value()->scene_revision(), added);
  const std::string& data = r.value()->data();
  size_t other = 0;
  for (size_t i = 2; i < data.size(); i += 3) other += uint8_t(data[i]) != uint8_t(added);
  EXPECT_EQ(other, 0u) << "no tile of the old scene is left";
  EXPECT_EQ(engine_->stats().stills_restarted, 1u);
  EXPECT_EQ(tiles_.load(), 3 + 16);
}

TEST_F(RenderEngineTest, AStillOverTheStepBudgetIsRefusedNamingIt) {
  engine_->stop();
  engine_.reset();
  // The demo scene: 256 steps, 96 shadow steps for each of its lights, 5 AO samples.
  still_step_budget_ = 64 * 64 * 1000;
  start();
  EXPECT_EQ(engine_->still_cost_refusal(32, 32, 1), "") << "admitted";
  const uint64_t cost = engine_->still_cost(256, 256, 2);
  EXPECT_EQ(cost % (256 * 256 * 4), 0u);
  EXPECT_GT(cost, 256u * 256 * 4 * 256) << "at least max_steps per sample";
  const std::string refusal = engine_->still_cost_refusal(256, 256, 2);
  EXPECT_NE(refusal.find("budget of " + std::to_string(still_step_budget_)), std::string::npos)
      << refusal;
  EXPECT_NE(refusal.find(std::to_string(cost)), std::string::npos) << refusal;
  EXPECT_EQ(engine_->stats().stills_refused, 1u);
}

}  // namespace
}  // namespace dfm::rpc
