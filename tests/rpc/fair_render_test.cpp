// Fair, cancellable rendering (issue 14 item 2) against a real dfm-server: a 4096x4096
// still (the largest allowed) is drawn in tiles between the frames of two live viewers,
// so they keep receiving frames while it is in flight, and a 1x1 render, a pick and a
// distance query issued during it are answered before it finishes; a still whose client
// cancels, or whose deadline passes, stops (the server's counters in GetServerInfo say
// so, and no tile of it is drawn afterwards); a still over the step budget is refused
// with RESOURCE_EXHAUSTED naming the budget. Frame rates and latencies are printed by
// bench/fair_bench, not asserted here. Waits are on events (a call returning, a frame
// arriving) or on a server counter, polled, with a deadline only to fail.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <functional>
#include <memory>
#include <string>
#include <thread>

#include "rpc/rpc_test_util.h"

namespace dfm::rpc {
namespace {

using namespace test_util;

constexpr uint32_t kMove = 4;   // the rigid transform above the sphere in one_sphere_scene
constexpr int kBig = 4096;      // the largest image side the server allows

// Polls the server's counters until `pred` holds (the condition is the server's own
// state, not a guess at timing); false after `timeout`.
bool wait_info(Stub& stub, const std::function<bool(const v1::ServerInfo&)>& pred,
               std::chrono::seconds timeout = std::chrono::seconds(120)) {
  const auto deadline = Clock::now() + timeout;
  while (Clock::now() < deadline) {
    if (pred(info(stub))) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));  // a poll's pace, not a wait
  }
  return false;
}

// Edits the sphere's position as fast as the calls return, so that both viewers always
// need a new frame: the load under which a still must leave them their turn.
class Animator {
 public:
  explicit Animator(const std::string& address)
      : stub_(connect(address)), thread_([this] {
          for (int i = 0; !stop_.load(); ++i) {
            set_translation(*stub_, kMove, -1.5f + 0.01f * float(i % 100), 0.8f, 0.0f);
          }
        }) {}
  ~Animator() {
    stop_ = true;
    thread_.join();
  }

 private:
  std::unique_ptr<Stub> stub_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

// A RenderImage on its own thread and channel.
class StillCall {
 public:
  // `on_done` runs on the call's thread as soon as it returned.
  StillCall(const std::string& address, int width, int height,
            std::chrono::seconds deadline = std::chrono::seconds(900),
            std::function<void()> on_done = {})
      : stub_(connect(address)), on_done_(std::move(on_done)) {
    ctx_.set_deadline(std::chrono::system_clock::now() + deadline);
    thread_ = std::thread([this, width, height] {
      v1::RenderImageRequest req;
      req.set_width(uint32_t(width));
      req.set_height(uint32_t(height));
      req.set_encoding(v1::ENCODING_JPEG);
      status_ = stub_->RenderImage(&ctx_, req, &frame_);
      if (on_done_) on_done_();
      done_ = true;
    });
  }
  ~StillCall() { join(); }
  void cancel() { ctx_.TryCancel(); }
  void join() {
    if (thread_.joinable()) thread_.join();
  }
  bool done() const { return done_.load(); }
  const grpc::Status& status() const { return status_; }
  const v1::Frame& frame() const { return frame_; }

 private:
  std::unique_ptr<Stub> stub_;
  std::function<void()> on_done_;
  grpc::ClientContext ctx_;
  grpc::Status status_;
  v1::Frame frame_;
  std::atomic<bool> done_{false};
  std::thread thread_;
};

class FairRenderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    server_ = start_server();
    ASSERT_TRUE(server_);
    stub_ = connect(server_->address());
    load(*stub_, one_sphere_scene(-1.5f));
  }
  // Waits until the server is drawing tiles of a still.
  bool still_in_flight() {
    return wait_info(*stub_, [](const v1::ServerInfo& i) {
      return i.stills_in_flight() >= 1 && i.still_tiles_rendered() > 0;
    });
  }
  grpc::Status render_1x1(v1::Frame* out) {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(120));
    v1::RenderImageRequest req;
    req.set_width(1);
    req.set_height(1);
    req.set_encoding(v1::ENCODING_RAW_RGB);
    return stub_->RenderImage(&ctx, req, out);
  }

  std::unique_ptr<ServerProcess> server_;
  std::unique_ptr<Stub> stub_;
};

TEST_F(FairRenderTest, ViewersKeepTheirFramesAndSmallWorkIsAnsweredDuringABigStill) {
  auto stub_a = connect(server_->address()), stub_b = connect(server_->address());
  const v1::ViewerState va = open_viewer(*stub_a, 160, 120);
  const v1::ViewerState vb = open_viewer(*stub_b, 160, 120);
  auto frames_a = read_frames(*stub_a, va.viewer_id());
  auto frames_b = read_frames(*stub_b, vb.viewer_id());
  ASSERT_TRUE(frames_a->wait_for([](const v1::Frame&) { return true; }));
  ASSERT_TRUE(frames_b->wait_for([](const v1::Frame&) { return true; }));
  auto animator = std::make_unique<Animator>(server_->address());

  const size_t a0 = frames_a->count(), b0 = frames_b->count();
  std::atomic<size_t> a1{0}, b1{0};
  // The frames the viewers had when the still came back.
  StillCall big(server_->address(), kBig, kBig, std::chrono::seconds(900), [&] {
    a1 = frames_a->count();
    b1 = frames_b->count();
  });
  ASSERT_TRUE(still_in_flight());

  // Small work issued now is answered while the still is still being drawn.
  v1::Frame tiny;
  const grpc::Status tiny_status = render_1x1(&tiny);
  const bool big_done_after_tiny = big.done();
  ASSERT_TRUE(tiny_status.ok()) << tiny_status.error_message();
  EXPECT_EQ(tiny.data().size(), 3u);
  EXPECT_FALSE(big_done_after_tiny) << "the 1x1 render waited for the 4096x4096 one";
  {
    grpc::ClientContext ctx;
    v1::PickRequest req;  // an image as large as the still's: only its pixel is drawn
    req.set_width(kBig);
    req.set_height(kBig);
    req.set_x(kBig / 2);
    req.set_y(kBig / 2);
    v1::PickResponse resp;
    const grpc::Status st = stub_->Pick(&ctx, req, &resp);
    ASSERT_TRUE(st.ok()) << st.error_message();
    EXPECT_FALSE(big.done()) << "the pick waited for the still";
  }
  {
    grpc::ClientContext ctx;
    v1::DistanceRequest req;
    for (float v : {0.0f, 10.0f, 0.0f}) req.add_points(v);
    v1::DistanceResponse resp;
    const grpc::Status st = stub_->QueryDistance(&ctx, req, &resp);
    ASSERT_TRUE(st.ok()) << st.error_message();
    EXPECT_EQ(resp.distances_size(), 1);
    EXPECT_FALSE(big.done()) << "the distance query waited for the still";
  }

  // Each viewer gets a few frames more while the still is in flight; then the edits stop,
  // so that the still has the render thread to itself and the test ends sooner.
  const auto last = [](FrameReader& r) {  // the newest frame's sequence so far
    uint64_t newest = 0;
    (void)r.wait_for([&](const v1::Frame& f) {
      newest = std::max(newest, f.sequence());
      return false;
    }, std::chrono::milliseconds(0));
    return newest;
  };
  const uint64_t seq_a = last(*frames_a), seq_b = last(*frames_b);
  ASSERT_TRUE(frames_a->wait_for([&](const v1::Frame& f) { return f.sequence() >= seq_a + 3; },
                                 std::chrono::seconds(120)));
  ASSERT_TRUE(frames_b->wait_for([&](const v1::Frame& f) { return f.sequence() >= seq_b + 3; },
                                 std::chrono::seconds(120)));
  EXPECT_FALSE(big.done()) << "the viewers' frames came only after the still";
  animator.reset();

  big.join();
  ASSERT_TRUE(big.status().ok()) << big.status().error_message();
  EXPECT_EQ(big.frame().width(), uint32_t(kBig));
  EXPECT_EQ(big.frame().height(), uint32_t(kBig));
  EXPECT_GT(big.frame().data().size(), 1000u);
  // Both viewers were served while the still was in flight (how many frames is the
  // bench's business; that it is more than a few is what a still holding the render
  // thread breaks).
  EXPECT_GE(a1.load() - a0, 3u) << "viewer A was held up by the still";
  EXPECT_GE(b1.load() - b0, 3u) << "viewer B was held up by the still";
  const v1::ServerInfo i = info(*stub_);
  EXPECT_EQ(i.stills_in_flight(), 0u);
  EXPECT_GE(i.stills_completed(), 2u);
  EXPECT_GT(i.still_tiles_rendered(), 4u) << "the big still was drawn in tiles";
}

TEST_F(FairRenderTest, AStillWhoseClientCancelsOrWhoseDeadlinePassesStops) {
  {
    StillCall big(server_->address(), kBig, kBig);
    ASSERT_TRUE(still_in_flight());
    big.cancel();
    big.join();
    EXPECT_EQ(big.status().error_code(), grpc::StatusCode::CANCELLED);
  }
  ASSERT_TRUE(wait_info(*stub_, [](const v1::ServerInfo& i) {
    return i.stills_cancelled() == 1 && i.stills_in_flight() == 0;
  })) << "the server went on drawing the cancelled still";
  // No tile of it is drawn any more: a 1x1 render (one tile) goes round the render loop,
  // and the tile count grows by that one alone.
  const uint64_t tiles = info(*stub_).still_tiles_rendered();
  v1::Frame tiny;
  ASSERT_TRUE(render_1x1(&tiny).ok());
  EXPECT_EQ(info(*stub_).still_tiles_rendered(), tiles + 1);

  // The same for a deadline the still cannot meet.
  {
    StillCall late(server_->address(), kBig, kBig, std::chrono::seconds(2));
    late.join();
    EXPECT_EQ(late.status().error_code(), grpc::StatusCode::DEADLINE_EXCEEDED);
  }
  ASSERT_TRUE(wait_info(*stub_, [](const v1::ServerInfo& i) {
    return i.stills_cancelled() == 2 && i.stills_in_flight() == 0;
  })) << "the server went on drawing a still past its deadline";
  EXPECT_EQ(info(*stub_).stills_completed(), 1u) << "only the 1x1 render completed";
}

TEST_F(FairRenderTest, AStillOverTheStepBudgetIsRefusedNamingTheLimit) {
  // The most steps a ray may take: a 4096x4096 image at 2x2 supersampling would cost
  // 4096^2 x 4 x (4096 + 96) steps, over the default budget.
  std::string scene = one_sphere_scene(-1.5f);
  const std::string render = R"("render": {"ao_samples": 0})";
  scene.replace(scene.find(render), render.size(), R"("render": {"ao_samples": 0, "max_steps": 4096})");
  load(*stub_, scene);
  const uint64_t budget = info(*stub_).still_step_budget();
  ASSERT_GT(budget, 0u);
  grpc::ClientContext ctx;
  v1::RenderImageRequest req;
  req.set_width(kBig);
  req.set_height(kBig);
  req.set_supersample(2);
  v1::Frame out;
  const grpc::Status st = stub_->RenderImage(&ctx, req, &out);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_NE(st.error_message().find("budget of " + std::to_string(budget)), std::string::npos)
      << st.error_message();
  const v1::ServerInfo i = info(*stub_);
  EXPECT_EQ(i.stills_refused(), 1u);
  EXPECT_EQ(i.still_tiles_rendered(), 0u) << "refused before any work";
  // A small image of the same scene is within it.
  v1::Frame tiny;
  EXPECT_TRUE(render_1x1(&tiny).ok());
}

}  // namespace
}  // namespace dfm::rpc
