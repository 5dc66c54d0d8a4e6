// A slow consumer beside a fast one (the figures that tests/rpc/server_test.cpp used to
// assert as ratios). Starts its own dfm-server with a small one-sphere scene; an animator
// edits a parameter as fast as its calls return; a 160x120 JPEG viewer that reads and
// acknowledges every frame at once is measured
//   - alone, and
//   - beside a second viewer whose client consumes one frame per --slow-ms (1000),
// in alternation (--rounds rounds), so that other load on the machine weighs on both.
// Prints the fast viewer's frames per second in both cases, how many frames the slow one
// read, and the server's resident memory before and after the slow viewers (a backlog of
// frames kept for a lagging client would show there). Asserts nothing.
//
//   build/bench/slow_consumer_bench [--server PATH] [--backend B] [--rounds N] [--slow-ms MS]
#include <grpcpp/grpcpp.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "bench_util.h"
#include "dfm.grpc.pb.h"
#include "rpc/server_process.h"

namespace {

using namespace dfm::bench;
using Stub = v1::Modeler::Stub;

constexpr uint32_t kMove = 4;  // the rigid transform above the sphere in kScene

constexpr const char* kScene = R"({"format": "dfm-scene", "version": 1, "next_id": 8, "root": {"id": 1,
  "kind": "root", "name": "Scene", "children": [
  {"id": 2, "kind": "distance_field", "name": "Distance Field", "children": [
    {"id": 4, "kind": "rigid_transform", "name": "Move", "params": {"translation": [-1.5, 0.8, 0]}, "children": [
      {"id": 5, "kind": "sphere", "name": "Ball", "params": {"radius": 0.8, "color": [0.9, 0.2, 0.1]}}]},
    {"id": 7, "kind": "plane", "name": "Ground", "params": {"normal": [0, 1, 0], "offset": 0}}]},
  {"id": 3, "kind": "lighting", "name": "Lighting", "children": [
    {"id": 6, "kind": "point_light", "name": "Key", "params": {"position": [3, 6, 4]}}]}]},
  "render": {"ao_samples": 0}})";

struct Options {
  std::string server = DFM_SERVER_BINARY;
  std::string backend = "auto";
  int rounds = 3;
  int slow_ms = 1000;
};

// A viewer on its own channel whose frames are read on a thread and acknowledged (window
// of 2) after `consume_ms`, the time its client takes per frame.
class PacedViewer {
 public:
  PacedViewer(const std::string& address, int consume_ms)
      : channel_(make_channel(address)), stub_(v1::Modeler::NewStub(channel_)), consume_ms_(consume_ms) {
    v1::OpenViewerRequest req;
    req.set_width(160);
    req.set_height(120);
    req.mutable_quality()->set_encoding(v1::ENCODING_JPEG);
    grpc::ClientContext ctx;
    set_deadline(&ctx, 30);
    v1::ViewerState state;
    check(stub_->OpenViewer(&ctx, req, &state), "OpenViewer");
    id_ = state.viewer_id();
    v1::SubscribeFramesRequest sub;
    sub.set_viewer_id(id_);
    sub.set_max_unacked(2);
    reader_ = stub_->SubscribeFrames(&stream_ctx_, sub);
    thread_ = std::thread([this] { read_loop(); });
  }
  ~PacedViewer() {
    stream_ctx_.TryCancel();
    thread_.join();
  }
  size_t count() const { return count_.load(); }
  // Waits up to `timeout_s` for the first frame; false if none came.
  bool wait_first(double timeout_s) {
    std::unique_lock<std::mutex> lock(mutex_);
    return cv_.wait_for(lock, seconds(timeout_s), [this] { return count_.load() > 0; });
  }

 private:
  void read_loop() {
    v1::Frame frame;
    while (reader_->Read(&frame)) {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        ++count_;
      }
      cv_.notify_all();
      // The simulated client's work on a frame: a bench's model of a slow reader.
      if (consume_ms_) std::this_thread::sleep_for(std::chrono::milliseconds(consume_ms_));
      grpc::ClientContext ctx;
      v1::AckFramesRequest ack;
      ack.set_viewer_id(id_);
      ack.set_sequence(frame.sequence());
      v1::AckFramesResponse out;
      (void)stub_->AckFrames(&ctx, ack, &out);
    }
    (void)reader_->Finish();
  }

  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<Stub> stub_;
  int consume_ms_;
  uint32_t id_ = 0;
  grpc::ClientContext stream_ctx_;
  std::unique_ptr<grpc::ClientReader<v1::Frame>> reader_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::atomic<size_t> count_{0};
  std::thread thread_;
};


// Frames per second the viewer receives during `window`.
double fps_over(const PacedViewer& v, std::chrono::milliseconds window) {
  const size_t n0 = v.count();
  std::this_thread::sleep_for(window);  // a measurement window, not synchronisation
  return double(v.count() - n0) / std::chrono::duration<double>(window).count();
}

int run(const Options& opt) {
  dfm::rpc::ServerProcess server;
  std::string error;
  if (!server.start(opt.server, {"--listen", "127.0.0.1:0", "--backend", opt.backend}, &error, 120000)) {
    std::fprintf(stderr, "slow_consumer_bench: %s\n", error.c_str());
    return 1;
  }
  auto control = v1::Modeler::NewStub(make_channel(server.address()));
  {
    grpc::ClientContext ctx;
    set_deadline(&ctx, 30);
    v1::LoadSceneRequest req;
    req.set_content(kScene);
    v1::EditResponse out;
    check(control->LoadScene(&ctx, req, &out), "LoadScene");
  }
  Animator animator(server.address(), kMove);
  PacedViewer fast(server.address(), 0);
  if (!fast.wait_first(60)) {
    std::fprintf(stderr, "slow_consumer_bench: the fast viewer got no frame\n");
    return 1;
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // warm up
  std::printf("backend %s, %d rounds, slow consumer %d ms per frame, 160x120 JPEG\n",
              opt.backend.c_str(), opt.rounds, opt.slow_ms);
  std::printf("%5s %12s %14s %10s %12s\n", "round", "alone fps", "beside fps", "slow read", "RSS KiB");
  double alone_sum = 0, beside_sum = 0;
  const long rss_start = server.rss_kib();
  long rss_end = rss_start;
  for (int round = 0; round < opt.rounds; ++round) {
    const double alone = fps_over(fast, std::chrono::milliseconds(1200));
    PacedViewer slow(server.address(), opt.slow_ms);
    slow.wait_first(30);
    const double beside = fps_over(fast, std::chrono::milliseconds(1500));
    rss_end = server.rss_kib();
    std::printf("%5d %12.1f %14.1f %10zu %12ld\n", round, alone, beside, slow.count(), rss_end);
    alone_sum += alone;
    beside_sum += beside;
  }
  animator.stop();
  const double alone = alone_sum / opt.rounds, beside = beside_sum / opt.rounds;
  std::printf("mean: %.1f fps alone, %.1f fps beside a slow consumer (%.0f%%); server RSS %ld -> %ld KiB "
              "(%+ld)\n",
              alone, beside, alone > 0 ? 100.0 * beside / alone : 0.0, rss_start, rss_end,
              rss_end - rss_start);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Options opt;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "slow_consumer_bench: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--server") opt.server = value();
    else if (a == "--backend") opt.backend = value();
    else if (a == "--rounds") opt.rounds = std::max(1, std::atoi(value().c_str()));
    else if (a == "--slow-ms") opt.slow_ms = std::max(0, std::atoi(value().c_str()));
    else {
      std::fprintf(stderr,
                   "usage: slow_consumer_bench [--server PATH] [--backend B] [--rounds N] [--slow-ms MS]\n");
      return 2;
    }
  }
  try {
    return run(opt);
  } catch (const BenchError& e) {
    std::fprintf(stderr, "slow_consumer_bench: %s\n", e.what());
    return 1;
  }
}
