// Fair rendering (issue 14 item 2): what a large still (RenderImage, default 4096x4096)
// costs the live viewers beside it, and how long small work waits during it. Starts its
// own dfm-server with a small one-sphere scene; an animator edits a parameter as fast as
// its calls return, so that --viewers viewers (160x120 JPEG, reading and acknowledging
// every frame at once) always need a new frame. Prints
//   - the viewers' frames per second without a still, and while the still is in flight
//     (the issue asks for at least 80% of the former),
//   - the latency of 1x1 renders without and during the still,
//   - the still's time beside the viewers, then alone (no animator), and its tiles.
// Asserts nothing (the behaviour is tested in tests/rpc/fair_render_test).
//
//   build/bench/fair_bench [--server PATH] [--backend B] [--size N] [--supersample S]
//                          [--viewers N] [--seconds S]
#include <grpcpp/grpcpp.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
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
  int size = 4096;
  int supersample = 1;
  int viewers = 2;
  double seconds = 4;
};

// A viewer on its own channel whose frames are read and acknowledged (window of 2) at once.
class Viewer {
 public:
  explicit Viewer(const std::string& address)
      : stub_(v1::Modeler::NewStub(make_channel(address))) {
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
    thread_ = std::thread([this] {
      v1::Frame frame;
      while (reader_->Read(&frame)) {
        count_.fetch_add(1);
        grpc::ClientContext ctx;
        v1::AckFramesRequest ack;
        ack.set_viewer_id(id_);
        ack.set_sequence(frame.sequence());
        v1::AckFramesResponse out;
        (void)stub_->AckFrames(&ctx, ack, &out);
      }
      (void)reader_->Finish();
    });
  }
  ~Viewer() {
    stream_ctx_.TryCancel();
    thread_.join();
  }
  size_t count() const { return count_.load(); }

 private:
  std::unique_ptr<Stub> stub_;
  uint32_t id_ = 0;
  grpc::ClientContext stream_ctx_;
  std::unique_ptr<grpc::ClientReader<v1::Frame>> reader_;
  std::atomic<size_t> count_{0};
  std::thread thread_;
};


v1::ServerInfo server_info(Stub& stub) {
  grpc::ClientContext ctx;
  set_deadline(&ctx, 30);
  v1::ServerInfo out;
  check(stub.GetServerInfo(&ctx, v1::GetServerInfoRequest(), &out), "GetServerInfo");
  return out;
}

// One 1x1 render's round trip, ms.
double tiny_render_ms(Stub& stub) {
  grpc::ClientContext ctx;
  set_deadline(&ctx, 600);
  v1::RenderImageRequest req;
  req.set_width(1);
  req.set_height(1);
  req.set_encoding(v1::ENCODING_RAW_RGB);
  v1::Frame out;
  const Clock::time_point t0 = Clock::now();
  check(stub.RenderImage(&ctx, req, &out), "RenderImage 1x1");
  return ms_between(t0, Clock::now());
}

size_t total(const std::vector<std::unique_ptr<Viewer>>& viewers) {
  size_t n = 0;
  for (const auto& v : viewers) n += v->count();
  return n;
}

// A still on its own thread and channel; returns its time in ms through `ms`.
std::thread start_still(const std::string& address, const Options& opt, std::atomic<bool>* done,
                        double* ms) {
  return std::thread([address, opt, done, ms] {
    auto stub = v1::Modeler::NewStub(make_channel(address));
    grpc::ClientContext ctx;
    set_deadline(&ctx, 3600);
    v1::RenderImageRequest req;
    req.set_width(uint32_t(opt.size));
    req.set_height(uint32_t(opt.size));
    req.set_supersample(uint32_t(opt.supersample));
    req.set_encoding(v1::ENCODING_JPEG);
    v1::Frame out;
    const Clock::time_point t0 = Clock::now();
    check(stub->RenderImage(&ctx, req, &out), "RenderImage");
    *ms = ms_between(t0, Clock::now());
    *done = true;
  });
}

int run(const Options& opt) {
  dfm::rpc::ServerProcess server;
  std::string error;
  if (!server.start(opt.server, {"--listen", "127.0.0.1:0", "--backend", opt.backend, "--no-state"},
                    &error, 120000)) {
    std::fprintf(stderr, "fair_bench: %s\n", error.c_str());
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
  const v1::ServerInfo first = server_info(*control);
  std::printf("fair_bench: %s (%s), %d viewers 160x120 JPEG beside a %dx%d still (supersample %d)\n",
              first.gl_renderer().c_str(), first.backend().c_str(), opt.viewers, opt.size, opt.size,
              opt.supersample);
  std::vector<std::unique_ptr<Viewer>> viewers;
  for (int i = 0; i < opt.viewers; ++i) viewers.push_back(std::make_unique<Viewer>(server.address()));
  Animator animator(server.address(), kMove);
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));  // warm up

  // Without a still.
  std::vector<double> tiny_alone;
  const size_t n0 = total(viewers);
  const Clock::time_point t0 = Clock::now();
  while (ms_between(t0, Clock::now()) < opt.seconds * 1000) {
    tiny_alone.push_back(tiny_render_ms(*control));
    std::this_thread::sleep_for(std::chrono::milliseconds(100));  // the pace of the probes
  }
  const double fps_alone = double(total(viewers) - n0) / opt.viewers /
                           (ms_between(t0, Clock::now()) / 1000.0);

  // During the still: from its first tile to its answer.
  std::atomic<bool> done{false};
  double still_ms = 0;
  std::thread still = start_still(server.address(), opt, &done, &still_ms);
  while (!done && server_info(*control).still_tiles_rendered() == first.still_tiles_rendered() +
                                                                       tiny_alone.size()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  const size_t n1 = total(viewers);
  const Clock::time_point t1 = Clock::now();
  std::vector<double> tiny_during;
  while (!done) {
    tiny_during.push_back(tiny_render_ms(*control));
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  const double window_s = ms_between(t1, Clock::now()) / 1000.0;
  const double fps_during = double(total(viewers) - n1) / opt.viewers / window_s;
  still.join();
  const uint64_t tiles = server_info(*control).still_tiles_rendered();

  // The still alone: no edits, the viewers idle.
  animator.stop();
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  std::atomic<bool> done_alone{false};
  double alone_ms = 0;
  start_still(server.address(), opt, &done_alone, &alone_ms).join();
  const uint64_t tiles_alone = server_info(*control).still_tiles_rendered() - tiles;

  std::printf("viewer fps without a still   %8.1f\n", fps_alone);
  std::printf("viewer fps during the still  %8.1f  (%.0f%%, over %.1f s)\n", fps_during,
              fps_alone > 0 ? 100.0 * fps_during / fps_alone : 0.0, window_s);
  std::printf("1x1 render ms without        median %7.1f  max %7.1f  (%zu)\n", median(tiny_alone),
              max_of(tiny_alone), tiny_alone.size());
  if (!tiny_during.empty()) {
    std::printf("1x1 render ms during         median %7.1f  max %7.1f  (%zu)\n",
                median(tiny_during), max_of(tiny_during), tiny_during.size());
  }
  std::printf("still beside the viewers     %8.0f ms  (%llu tiles with the 1x1 renders)\n", still_ms,
              static_cast<unsigned long long>(tiles - first.still_tiles_rendered() -
                                              tiny_alone.size()));
  std::printf("still alone                  %8.0f ms  (%llu tiles)\n", alone_ms,
              static_cast<unsigned long long>(tiles_alone));
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Options opt;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "fair_bench: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--server") opt.server = value();
    else if (a == "--backend") opt.backend = value();
    else if (a == "--size") opt.size = std::clamp(std::atoi(value().c_str()), 1, 4096);
    else if (a == "--supersample") opt.supersample = std::clamp(std::atoi(value().c_str()), 1, 2);
    else if (a == "--viewers") opt.viewers = std::clamp(std::atoi(value().c_str()), 1, 16);
    else if (a == "--seconds") opt.seconds = std::max(0.5, std::atof(value().c_str()));
    else {
      std::fprintf(stderr,
                   "usage: fair_bench [--server PATH] [--backend B] [--size N] [--supersample S] "
                   "[--viewers N] [--seconds S]\n");
      return 2;
    }
  }
  try {
    return run(opt);
  } catch (const BenchError& e) {
    std::fprintf(stderr, "fair_bench: %s\n", e.what());
    return 1;
  }
}
