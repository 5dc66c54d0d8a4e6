// Helpers for the integration tests: a real dfm-server process on a free loopback port,
// real gRPC channels, and readers that collect a stream on their own thread.
#pragma once

#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "dfm.grpc.pb.h"
#include "rpc/server_process.h"

namespace dfm::rpc::test_util {

using Clock = std::chrono::steady_clock;
using Stub = v1::Modeler::Stub;

inline std::unique_ptr<Stub> connect(const std::string& address) {
  grpc::ChannelArguments args;
  args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);  // one connection per client
  args.SetMaxReceiveMessageSize(64 << 20);
  return v1::Modeler::NewStub(
      grpc::CreateCustomChannel(address, grpc::InsecureChannelCredentials(), args));
}

// Starts dfm-server with `args` plus a free loopback port; fails the test when it cannot.
// Tests keep no state unless they say where (--state-dir): `--no-state` is added, so no
// test writes into the real home (a fixed --listen port would otherwise use the per-user
// state directory). `default_state`: add neither, for the test of that default (it points
// XDG_STATE_HOME at a temporary directory first).
inline std::unique_ptr<ServerProcess> start_server(std::vector<std::string> args = {},
                                                   bool default_state = false) {
  auto server = std::make_unique<ServerProcess>();
  bool has_listen = false, has_state = false;
  for (const auto& a : args) {
    has_listen |= a == "--listen";
    has_state |= a == "--state-dir" || a == "--no-state";
  }
  if (!has_listen) {
    args.push_back("--listen");
    args.push_back("127.0.0.1:0");
  }
  if (!has_state && !default_state) args.push_back("--no-state");
  std::string error;
  if (!server->start(DFM_SERVER_BINARY, args, &error)) {
    ADD_FAILURE() << error;
    return nullptr;
  }
  return server;
}

// A scene with one sphere (radius 0.8) under a rigid transform at (x, 0.8, 0), a ground
// plane and one light: small enough for quick software renders.
inline std::string one_sphere_scene(float x) {
  return R"({"format": "dfm-scene", "version": 1, "next_id": 8, "root": {"id": 1,
    "kind": "root", "name": "Scene", "children": [
    {"id": 2, "kind": "distance_field", "name": "Distance Field", "children": [
      {"id": 4, "kind": "rigid_transform", "name": "Move", "params": {"translation": [)" +
         std::to_string(x) + R"(, 0.8, 0]}, "children": [
        {"id": 5, "kind": "sphere", "name": "Ball", "params": {"radius": 0.8, "color": [0.9, 0.2, 0.1]}}]},
      {"id": 7, "kind": "plane", "name": "Ground", "params": {"normal": [0, 1, 0], "offset": 0}}]},
    {"id": 3, "kind": "lighting", "name": "Lighting", "children": [
      {"id": 6, "kind": "point_light", "name": "Key", "params": {"position": [3, 6, 4]}}]}]},
    "render": {"ao_samples": 0}})";
}

inline uint64_t load(Stub& stub, const std::string& content) {
  grpc::ClientContext ctx;
  v1::LoadSceneRequest req;
  req.set_content(content);
  v1::EditResponse resp;
  const grpc::Status st = stub.LoadScene(&ctx, req, &resp);
  EXPECT_TRUE(st.ok()) << st.error_message();
  return resp.revision();
}

inline std::string save(Stub& stub) {
  grpc::ClientContext ctx;
  v1::SaveSceneResponse resp;
  const grpc::Status st = stub.SaveScene(&ctx, v1::SaveSceneRequest(), &resp);
  EXPECT_TRUE(st.ok()) << st.error_message();
  return resp.content();
}

inline v1::ServerInfo info(Stub& stub) {
  grpc::ClientContext ctx;
  v1::ServerInfo out;
  const grpc::Status st = stub.GetServerInfo(&ctx, v1::GetServerInfoRequest(), &out);
  EXPECT_TRUE(st.ok()) << st.error_message();
  return out;
}

inline uint64_t set_translation(Stub& stub, uint32_t node, float x, float y, float z,
                                uint32_t viewer = 0, bool interactive = false) {
  grpc::ClientContext ctx;
  v1::SetParamsRequest req;
  req.set_id(node);
  v1::Param* p = req.add_params();
  p->set_name("translation");
  p->add_value(x);
  p->add_value(y);
  p->add_value(z);
  req.mutable_origin()->set_viewer_id(viewer);
  req.mutable_origin()->set_interactive(interactive);
  v1::EditResponse resp;
  const grpc::Status st = stub.SetParams(&ctx, req, &resp);
  EXPECT_TRUE(st.ok()) << st.error_message();
  return resp.revision();
}

inline v1::ViewerState open_viewer(Stub& stub, int width, int height,
                                   v1::Encoding encoding = v1::ENCODING_JPEG,
                                   v1::Layout layout = v1::LAYOUT_SINGLE) {
  grpc::ClientContext ctx;
  v1::OpenViewerRequest req;
  req.set_width(uint32_t(width));
  req.set_height(uint32_t(height));
  req.set_layout(layout);
  req.mutable_quality()->set_encoding(encoding);
  req.mutable_quality()->set_subsample_while_interacting(true);
  v1::ViewerState out;
  const grpc::Status st = stub.OpenViewer(&ctx, req, &out);
  EXPECT_TRUE(st.ok()) << st.error_message();
  return out;
}

// Reads one server stream on its own thread, keeping what arrived with arrival times.
template <typename Message>
class StreamReader {
 public:
  using Starter = std::function<std::unique_ptr<grpc::ClientReader<Message>>(grpc::ClientContext*)>;
  // `consumed` runs after each message (a frame stream acknowledges it there). A `held`
  // reader stops after each message, before `consumed`, until release(): a client that
  // has stopped reading, caught up when the test says so, never after some time.
  explicit StreamReader(const Starter& start, std::function<void(const Message&)> consumed = {},
                        bool held = false)
      : held_(held) {
    reader_ = start(&ctx_);
    thread_ = std::thread([this, consumed] {
      Message m;
      while (reader_->Read(&m)) {
        {
          std::unique_lock<std::mutex> lock(mutex_);
          items_.push_back({Clock::now(), m});
          ++count_;
          while (items_.size() > 256) items_.pop_front();  // keep memory bounded
          cv_.notify_all();
          released_cv_.wait(lock, [this] { return !held_; });
        }
        if (consumed) consumed(m);
      }
      status_ = reader_->Finish();
      {
        std::lock_guard<std::mutex> lock(mutex_);
        done_ = true;
      }
      cv_.notify_all();
    });
  }
  ~StreamReader() {
    ctx_.TryCancel();
    release();
    thread_.join();
  }
  // The first message kept (the newest 256) that satisfies `pred`, waiting for it to
  // arrive; nullopt once the stream ended or `timeout` passed without one.
  std::optional<Message> wait_for(const std::function<bool(const Message&)>& pred,
                                  std::chrono::milliseconds timeout = std::chrono::seconds(30)) {
    std::unique_lock<std::mutex> lock(mutex_);
    const auto deadline = Clock::now() + timeout;
    for (;;) {
      for (const auto& item : items_) {
        if (pred(item.second)) return item.second;
      }
      if (done_ || cv_.wait_until(lock, deadline) == std::cv_status::timeout) {
        for (const auto& item : items_) {
          if (pred(item.second)) return item.second;
        }
        return std::nullopt;
      }
    }
  }
  // Waits until the stream has ended (its status is then final); false on timeout.
  bool wait_done(std::chrono::milliseconds timeout = std::chrono::seconds(30)) {
    std::unique_lock<std::mutex> lock(mutex_);
    return cv_.wait_for(lock, timeout, [this] { return done_; });
  }
  size_t count() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return count_;
  }
  bool done() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return done_;
  }
  // A held reader reads on from here.
  void release() {
    std::lock_guard<std::mutex> lock(mutex_);
    held_ = false;
    released_cv_.notify_all();
  }
  grpc::Status status() const { return status_; }
  void cancel() { ctx_.TryCancel(); }

 private:
  grpc::ClientContext ctx_;
  std::unique_ptr<grpc::ClientReader<Message>> reader_;
  std::thread thread_;
  mutable std::mutex mutex_;
  std::condition_variable cv_, released_cv_;
  std::deque<std::pair<Clock::time_point, Message>> items_;
  size_t count_ = 0;
  bool done_ = false;
  bool held_ = false;
  grpc::Status status_;
};

using FrameReader = StreamReader<v1::Frame>;
using EventReader = StreamReader<v1::SceneEvent>;

// Subscribes to a viewer's frames, acknowledging each one once consumed with a window of
// `max_unacked` frames, as dfm-gui and the Python client do; 0 leaves pacing to HTTP/2
// flow control. `held`: see StreamReader (the frame is acknowledged once released).
inline std::unique_ptr<FrameReader> read_frames(Stub& stub, uint32_t viewer,
                                                uint32_t max_unacked = 2, bool held = false) {
  return std::make_unique<FrameReader>(
      [&stub, viewer, max_unacked](grpc::ClientContext* ctx) {
        v1::SubscribeFramesRequest req;
        req.set_viewer_id(viewer);
        req.set_max_unacked(max_unacked);
        return stub.SubscribeFrames(ctx, req);
      },
      [&stub, viewer, max_unacked](const v1::Frame& f) {
        if (!max_unacked) return;
        grpc::ClientContext ctx;
        v1::AckFramesRequest req;
        req.set_viewer_id(viewer);
        req.set_sequence(f.sequence());
        v1::AckFramesResponse resp;
        (void)stub.AckFrames(&ctx, req, &resp);
      },
      held);
}

inline std::unique_ptr<EventReader> read_events(Stub& stub) {
  return std::make_unique<EventReader>([&stub](grpc::ClientContext* ctx) {
    return stub.SubscribeScene(ctx, v1::SubscribeSceneRequest());
  });
}

// Polls `pred` until true or the timeout passes: for server state that no stream reports
// (viewer and stream counts in GetServerInfo, which change when a reactor finishes), so
// each check reads the state itself; a deadline, not a duration the test relies on.
inline bool eventually(const std::function<bool()>& pred,
                       std::chrono::milliseconds timeout = std::chrono::seconds(15)) {
  const auto deadline = Clock::now() + timeout;
  while (Clock::now() < deadline) {
    if (pred()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return pred();
}

}  // namespace dfm::rpc::test_util
