// End-to-end benchmark of dfm-server over loopback gRPC (figures for the closing note of
// the server issue). Starts its own dfm-server with the demo scene and measures
//   1. edit-to-frame latency: client A edits, client B (another channel) has a 640x480
//      JPEG viewer; latency = from just before A's call to B's arrival of the first frame
//      showing A's revision. Parameter edits (SetParams: no compile) and topology edits
//      (AddNode / DeleteNode: a shader compile each). Beside them, to show where the time
//      outside render_ms + encode_ms goes: the same edit to a 64x48 viewer and a one-shot
//      RenderImage;
//   2. frames per second delivered to 1, 4 and 8 simultaneous 640x480 viewers while an
//      animator edits a parameter at --edit-rate per second (60, a drag; 0: as fast as
//      its calls return);
//   3. JPEG encode time and bytes per frame at 640x480 and 1280x720, in-process
//      (render::encode_jpeg on a demo frame, and what allocating a frame's buffers costs)
//      and as the server reports it (Frame.encode_ms), with the edit-to-frame latency there.
// "rest" = edit-to-frame latency - render_ms - encode_ms: the edit call, waking the render
// thread, read-back and copies, queueing and transport.
// Prints numbers; asserts nothing.
//
//   build/bench/server_bench [--server PATH] [--backend B] [--quick] [--seconds S] [--edit-rate HZ]
//                            [--samples N] [--verbose]
// --verbose prints every latency sample.
// Mesa caches compiled shaders on disk, so topology edits that alternate between two
// scenes recompile from the cache after the first two; run with
// MESA_SHADER_CACHE_DISABLE=true (inherited by the server) for cold compiles.
#include <grpcpp/grpcpp.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "dfm.grpc.pb.h"
#include "dfm.pb.h"
#include "render/image_io.h"
#include "render/renderer.h"
#include "rpc/server_process.h"
#include "scene/demo_scene.h"
#include "scene/flatten.h"

namespace {

namespace v1 = dfm::v1;
using Clock = std::chrono::steady_clock;

// ---------------------------------------------------------------------------------------
// Small helpers
// ---------------------------------------------------------------------------------------
double ms_between(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

double median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// Nearest-rank percentile.
double percentile(std::vector<double> v, double p) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  size_t rank = size_t(std::ceil(p / 100.0 * double(v.size())));
  rank = std::clamp<size_t>(rank, 1, v.size());
  return v[rank - 1];
}

dfm::rpc::ServerProcess* g_server = nullptr;

// Prints the reason (and, when the server is gone, the tail of its stderr) and exits 1
// without running destructors: reader threads may still be blocked in gRPC.
[[noreturn]] void die(const std::string& what) {
  std::fflush(stdout);
  std::fprintf(stderr, "server_bench: %s\n", what.c_str());
  if (g_server) {
    if (!g_server->running()) {
      std::string err = g_server->stderr_text();
      if (err.size() > 4000) err = "..." + err.substr(err.size() - 4000);
      std::fprintf(stderr, "server_bench: dfm-server is not running; its stderr:\n%s\n", err.c_str());
    }
    g_server->stop(2000);
  }
  std::fflush(stderr);
  std::_Exit(1);
}

// Ctrl-C (or the end of a pipe) must not leave the child server running.
volatile pid_t g_server_pid = -1;
extern "C" void on_fatal_signal(int sig) {
  if (g_server_pid > 0) kill(g_server_pid, SIGKILL);
  _exit(128 + sig);
}

void check(const grpc::Status& st, const char* call) {
  if (st.ok()) return;
  die(std::string(call) + " failed: gRPC status " + std::to_string(int(st.error_code())) + ": " +
      st.error_message());
}

// Every client gets its own channel and its own TCP connection (a local subchannel pool,
// so gRPC does not share one connection between channels to the same address).
std::shared_ptr<grpc::Channel> make_channel(const std::string& address) {
  static std::atomic<int> serial{0};
  grpc::ChannelArguments args;
  args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);
  args.SetInt("dfm.bench.client", ++serial);
  args.SetMaxReceiveMessageSize(64 << 20);
  auto channel = grpc::CreateCustomChannel(address, grpc::InsecureChannelCredentials(), args);
  if (!channel->WaitForConnected(std::chrono::system_clock::now() + std::chrono::seconds(10))) {
    die("cannot connect to dfm-server at " + address);
  }
  return channel;
}

void set_deadline(grpc::ClientContext* ctx, int seconds = 60) {
  ctx->set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(seconds));
}

struct Client {
  std::shared_ptr<grpc::Channel> channel;
  std::unique_ptr<v1::Modeler::Stub> stub;
  explicit Client(const std::string& address)
      : channel(make_channel(address)), stub(v1::Modeler::NewStub(channel)) {}

  v1::ServerInfo info() {
    grpc::ClientContext ctx;
    set_deadline(&ctx);
    v1::ServerInfo out;
    check(stub->GetServerInfo(&ctx, v1::GetServerInfoRequest(), &out), "GetServerInfo");
    return out;
  }
  uint64_t set_float(uint32_t node, const char* param, float value) {
    v1::SetParamsRequest req;
    req.set_id(node);
    v1::Param* p = req.add_params();
    p->set_name(param);
    p->add_value(value);
    grpc::ClientContext ctx;
    set_deadline(&ctx);
    v1::EditResponse out;
    check(stub->SetParams(&ctx, req, &out), "SetParams");
    return out.revision();
  }
};

// ---------------------------------------------------------------------------------------
// A viewer with its own channel and a reader thread that timestamps every frame
// ---------------------------------------------------------------------------------------
struct FrameRecord {
  Clock::time_point arrived;
  uint64_t sequence = 0;
  uint64_t scene_revision = 0;
  uint32_t width = 0, height = 0;
  bool reduced = false;
  double render_ms = 0, encode_ms = 0;
  size_t bytes = 0;
};

class Viewer {
 public:
  Viewer(const std::string& address, uint32_t width, uint32_t height, int jpeg_quality,
         const std::string& name)
      : client_(address) {
    v1::OpenViewerRequest req;
    req.set_width(width);
    req.set_height(height);
    req.set_client_name(name);
    req.mutable_quality()->set_encoding(v1::ENCODING_JPEG);
    req.mutable_quality()->set_jpeg_quality(jpeg_quality);
    req.mutable_quality()->set_subsample_while_interacting(false);
    grpc::ClientContext ctx;
    set_deadline(&ctx);
    v1::ViewerState state;
    check(client_.stub->OpenViewer(&ctx, req, &state), "OpenViewer");
    id_ = state.viewer_id();
    v1::SubscribeFramesRequest sub;
    sub.set_viewer_id(id_);
    reader_ = client_.stub->SubscribeFrames(&stream_ctx_, sub);
    thread_ = std::thread([this] { read_loop(); });
  }
  ~Viewer() { stop(); }
  Viewer(const Viewer&) = delete;
  Viewer& operator=(const Viewer&) = delete;

  // Ends the stream (which closes the viewer on the server) and joins the reader.
  void stop() {
    if (!thread_.joinable()) return;
    stream_ctx_.TryCancel();
    thread_.join();
  }

  uint32_t id() const { return id_; }
  size_t count() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return records_.size();
  }
  std::vector<FrameRecord> records() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return records_;
  }
  // Frames that arrived in [from, to).
  size_t count_between(Clock::time_point from, Clock::time_point to) const {
    std::lock_guard<std::mutex> lock(mutex_);
    return size_t(std::count_if(records_.begin(), records_.end(), [&](const FrameRecord& r) {
      return r.arrived >= from && r.arrived < to;
    }));
  }

  // Waits for the first frame at index >= `from` whose scene revision is >= `revision`.
  // False on timeout; exits when the stream ended.
  bool wait_for(size_t from, uint64_t revision, double timeout_s, FrameRecord* out,
                size_t* index = nullptr) {
    std::unique_lock<std::mutex> lock(mutex_);
    const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                             std::chrono::duration<double>(timeout_s));
    for (;;) {
      for (size_t i = from; i < records_.size(); ++i) {
        if (records_[i].scene_revision >= revision) {
          *out = records_[i];
          if (index) *index = i;
          return true;
        }
      }
      from = std::max(from, records_.size());
      if (ended_) {
        const grpc::Status st = end_status_;
        lock.unlock();
        die("the frame stream of viewer " + std::to_string(id_) + " ended: gRPC status " +
            std::to_string(int(st.error_code())) + ": " + st.error_message());
      }
      if (cv_.wait_until(lock, deadline) == std::cv_status::timeout) {
        for (size_t i = from; i < records_.size(); ++i) {
          if (records_[i].scene_revision >= revision) {
            *out = records_[i];
            if (index) *index = i;
            return true;
          }
        }
        return false;
      }
    }
  }
  // Waits until no frame arrived for `quiet_ms` (the viewer caught up with the scene).
  void wait_quiet(double quiet_ms, double timeout_s) {
    const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                             std::chrono::duration<double>(timeout_s));
    size_t seen = count();
    auto last_change = Clock::now();
    while (Clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
      const size_t n = count();
      if (n != seen) {
        seen = n;
        last_change = Clock::now();
      } else if (ms_between(last_change, Clock::now()) >= quiet_ms) {
        return;
      }
    }
  }

 private:
  void read_loop() {
    v1::Frame frame;
    while (reader_->Read(&frame)) {
      FrameRecord r;
      r.arrived = Clock::now();
      r.sequence = frame.sequence();
      r.scene_revision = frame.scene_revision();
      r.width = frame.width();
      r.height = frame.height();
      r.reduced = frame.reduced();
      r.render_ms = frame.render_ms();
      r.encode_ms = frame.encode_ms();
      r.bytes = frame.data().size();
      {
        std::lock_guard<std::mutex> lock(mutex_);
        records_.push_back(r);
      }
      cv_.notify_all();
    }
    grpc::Status st = reader_->Finish();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      ended_ = true;
      end_status_ = st;
    }
    cv_.notify_all();
  }

  Client client_;
  uint32_t id_ = 0;
  grpc::ClientContext stream_ctx_;
  std::unique_ptr<grpc::ClientReader<v1::Frame>> reader_;
  std::thread thread_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::vector<FrameRecord> records_;
  bool ended_ = false;
  grpc::Status end_status_;
};

// ---------------------------------------------------------------------------------------
// The benchmark sections
// ---------------------------------------------------------------------------------------
struct Options {
  std::string server = DFM_SERVER_BINARY;
  std::string backend;
  bool quick = false;
  double edit_rate = 60;  // animator edits per second in the fps section; 0 = unthrottled
  double seconds = 8;
  int samples = 60;
  bool verbose = false;  // one line per latency sample
};

uint32_t find_sphere(Client& a) {
  grpc::ClientContext ctx;
  set_deadline(&ctx);
  v1::Scene scene;
  check(a.stub->GetScene(&ctx, v1::GetSceneRequest(), &scene), "GetScene");
  for (const v1::Node& n : scene.nodes()) {
    if (n.kind() == v1::NODE_KIND_SPHERE) return n.id();
  }
  die("the demo scene has no sphere");
}

struct Latencies {
  std::vector<double> latency, render, encode, call, stale;
  int missing = 0;
};

void print_latencies(const char* label, const Latencies& l) {
  std::printf("  %-22s median %7.1f ms  p95 %7.1f ms  min %7.1f ms  (n=%zu%s)\n", label,
              median(l.latency), percentile(l.latency, 95),
              l.latency.empty() ? std::nan("") : *std::min_element(l.latency.begin(), l.latency.end()),
              l.latency.size(),
              l.missing ? (", " + std::to_string(l.missing) + " edits without a frame").c_str() : "");
  std::vector<double> overhead;
  for (size_t i = 0; i < l.latency.size(); ++i) overhead.push_back(l.latency[i] - l.render[i] - l.encode[i]);
  std::printf("  %-22s frame render_ms median %.1f, encode_ms median %.1f; rest (edit call,"
              " queueing, transport) median %.1f ms\n",
              "", median(l.render), median(l.encode), median(overhead));
  std::printf("  %-22s edit call round trip median %.2f ms; older-revision frames that arrived"
              " first: %.0f in total\n",
              "", median(l.call), [&] { double s = 0; for (double x : l.stale) s += x; return s; }());
}

void latency_section(const std::string& address, const Options& opt) {
  std::printf("\n== 1. Edit-to-frame latency, loopback, one 640x480 JPEG viewer ==\n");
  Client a(address);
  const uint32_t sphere = find_sphere(a);
  Viewer b(address, 640, 480, 90, "bench latency viewer");
  FrameRecord first;
  if (!b.wait_for(0, 0, 60, &first)) die("no first frame within 60 s");
  b.wait_quiet(300, 10);
  std::printf("  first frame: render %.1f ms, encode %.1f ms, %zu bytes\n", first.render_ms,
              first.encode_ms, first.bytes);

  const double timeout_s = 20;
  // Parameter edits: the radius alternates, so every edit changes the image.
  Latencies params;
  for (int i = 0; i < opt.samples; ++i) {
    const float radius = (i % 2) ? 0.75f : 0.6f;
    const size_t from = b.count();
    const auto t0 = Clock::now();
    const uint64_t rev = a.set_float(sphere, "radius", radius);
    const auto t1 = Clock::now();
    FrameRecord f;
    size_t index = 0;
    if (!b.wait_for(from, rev, timeout_s, &f, &index)) {
      ++params.missing;
      continue;
    }
    params.latency.push_back(ms_between(t0, f.arrived));
    params.render.push_back(f.render_ms);
    params.encode.push_back(f.encode_ms);
    params.call.push_back(ms_between(t0, t1));
    params.stale.push_back(double(index - from));
    if (opt.verbose) {
      std::printf("    param #%d rev %llu: latency %.1f ms, call %.2f ms, render %.1f, encode %.1f,"
                  " frame seq %llu\n",
                  i, (unsigned long long)rev, params.latency.back(), params.call.back(), f.render_ms,
                  f.encode_ms, (unsigned long long)f.sequence);
    }
  }
  std::printf("  parameter edit (SetParams radius of node %u):\n", sphere);
  print_latencies("", params);

  // Where the rest goes: the same edit to a tiny viewer (is it per pixel?), and a one-shot
  // RenderImage (the same render and encode without the viewer stream).
  {
    const int n = opt.quick ? 3 : 10;
    b.stop();  // one viewer at a time, so the tiny one has the render thread to itself
    Viewer tiny(address, 64, 48, 90, "bench tiny viewer");
    FrameRecord f;
    if (!tiny.wait_for(0, 0, 60, &f)) die("no first frame within 60 s");
    Latencies small;
    for (int i = 0; i < n; ++i) {
      const size_t from = tiny.count();
      const auto t0 = Clock::now();
      const uint64_t rev = a.set_float(sphere, "radius", (i % 2) ? 0.75f : 0.6f);
      if (!tiny.wait_for(from, rev, timeout_s, &f)) continue;
      small.latency.push_back(ms_between(t0, f.arrived));
      small.render.push_back(f.render_ms);
      small.encode.push_back(f.encode_ms);
    }
    std::vector<double> rest;
    for (size_t i = 0; i < small.latency.size(); ++i) {
      rest.push_back(small.latency[i] - small.render[i] - small.encode[i]);
    }
    std::printf("  parameter edit, 64x48 viewer: latency median %.1f ms, render_ms %.1f, encode_ms"
                " %.2f, rest %.1f ms (n=%zu)\n",
                median(small.latency), median(small.render), median(small.encode), median(rest),
                small.latency.size());
    tiny.stop();
    std::vector<double> trip, render, encode, image_rest;
    for (int i = 0; i < n; ++i) {
      v1::RenderImageRequest req;
      req.set_width(640);
      req.set_height(480);
      req.set_encoding(v1::ENCODING_JPEG);
      req.set_jpeg_quality(90);
      grpc::ClientContext ctx;
      set_deadline(&ctx);
      v1::Frame out;
      const auto t0 = Clock::now();
      check(a.stub->RenderImage(&ctx, req, &out), "RenderImage");
      trip.push_back(ms_between(t0, Clock::now()));
      render.push_back(out.render_ms());
      encode.push_back(out.encode_ms());
      image_rest.push_back(trip.back() - out.render_ms() - out.encode_ms());
    }
    std::printf("  RenderImage 640x480 JPEG q90 round trip: median %.1f ms, render_ms %.1f,"
                " encode_ms %.2f, rest %.1f ms (n=%d)\n",
                median(trip), median(render), median(encode), median(image_rest), n);
  }
  Viewer b2(address, 640, 480, 90, "bench latency viewer 2");
  if (!b2.wait_for(0, 0, 60, &first)) die("no first frame within 60 s");
  b2.wait_quiet(300, 10);

  // Topology edits: AddNode of a small sphere (last child of Distance Field), then
  // DeleteNode of it; each recompiles the shader.
  const int topo_samples = opt.quick ? std::max(2, opt.samples) : std::max(4, opt.samples / 2);
  Latencies add, del;
  std::vector<double> compile_add, compile_del, gen_step;
  uint64_t last_generation = a.info().program_generation();
  uint32_t added = 0;
  for (int i = 0; i < topo_samples; ++i) {
    const bool adding = (i % 2) == 0;
    Latencies& l = adding ? add : del;
    const size_t from = b2.count();
    const auto t0 = Clock::now();
    uint64_t rev = 0;
    if (adding) {
      v1::AddNodeRequest req;
      req.set_kind(v1::NODE_KIND_SPHERE);
      req.set_parent(0);
      req.set_index(-1);
      req.set_name("Bench Sphere");
      v1::Param* p = req.add_params();
      p->set_name("radius");
      p->add_value(0.9f);
      grpc::ClientContext ctx;
      set_deadline(&ctx);
      v1::AddNodeResponse out;
      check(a.stub->AddNode(&ctx, req, &out), "AddNode");
      rev = out.revision();
      added = out.id();
    } else {
      v1::DeleteNodeRequest req;
      req.set_id(added);
      grpc::ClientContext ctx;
      set_deadline(&ctx);
      v1::EditResponse out;
      check(a.stub->DeleteNode(&ctx, req, &out), "DeleteNode");
      rev = out.revision();
    }
    const auto t1 = Clock::now();
    FrameRecord f;
    size_t index = 0;
    if (!b2.wait_for(from, rev, timeout_s, &f, &index)) {
      ++l.missing;
      continue;
    }
    l.latency.push_back(ms_between(t0, f.arrived));
    l.render.push_back(f.render_ms);
    l.encode.push_back(f.encode_ms);
    l.call.push_back(ms_between(t0, t1));
    l.stale.push_back(double(index - from));
    const v1::ServerInfo info = a.info();
    (adding ? compile_add : compile_del).push_back(info.last_compile_ms());
    gen_step.push_back(double(info.program_generation() - last_generation));
    if (opt.verbose) {
      std::printf("    %s #%d rev %llu: latency %.1f ms, call %.2f ms, render %.1f, encode %.1f,"
                  " last_compile_ms %.1f\n",
                  adding ? "add" : "delete", i, (unsigned long long)rev, l.latency.back(),
                  l.call.back(), f.render_ms, f.encode_ms, info.last_compile_ms());
    }
    last_generation = info.program_generation();
    if (!info.last_compile_error().empty()) {
      std::printf("  compile error reported: %s\n", info.last_compile_error().c_str());
    }
  }
  if (added != 0 && topo_samples % 2 == 1) {  // leave the demo scene as it was
    v1::DeleteNodeRequest req;
    req.set_id(added);
    grpc::ClientContext ctx;
    set_deadline(&ctx);
    v1::EditResponse out;
    check(a.stub->DeleteNode(&ctx, req, &out), "DeleteNode");
    b2.wait_quiet(300, 20);
  }
  Latencies both = add;
  for (size_t i = 0; i < del.latency.size(); ++i) {
    both.latency.push_back(del.latency[i]);
    both.render.push_back(del.render[i]);
    both.encode.push_back(del.encode[i]);
    both.call.push_back(del.call[i]);
    both.stale.push_back(del.stale[i]);
  }
  both.missing += del.missing;
  std::vector<double> compile_all = compile_add;
  compile_all.insert(compile_all.end(), compile_del.begin(), compile_del.end());
  std::printf("  topology edit (AddNode sphere / DeleteNode of it, alternating):\n");
  print_latencies("add + delete", both);
  std::printf("  %-22s median %7.1f ms  p95 %7.1f ms  (n=%zu) | frame render_ms median %.1f\n",
              "AddNode only", median(add.latency), percentile(add.latency, 95), add.latency.size(),
              median(add.render));
  std::printf("  %-22s median %7.1f ms  p95 %7.1f ms  (n=%zu) | frame render_ms median %.1f\n",
              "DeleteNode only", median(del.latency), percentile(del.latency, 95),
              del.latency.size(), median(del.render));
  std::printf("  %-22s server last_compile_ms median %.1f (add %.1f, delete %.1f), max %.1f;"
              " program_generation grew by %.0f per edit (median)\n",
              "", median(compile_all), median(compile_add), median(compile_del),
              compile_all.empty() ? 0.0 : *std::max_element(compile_all.begin(), compile_all.end()),
              median(gen_step));
  std::printf("  %-22s first frame after each compile: render_ms median %.1f (includes the"
              " driver's lazy code generation)\n",
              "", median(both.render));
}

void fps_section(const std::string& address, const Options& opt) {
  if (opt.edit_rate > 0) {
    std::printf("\n== 2. Frames per second delivered, 640x480 JPEG viewers, animator editing at"
                " %.0f edits/s like a drag (window %.1f s after 1 s warm-up) ==\n",
                opt.edit_rate, opt.seconds);
  } else {
    std::printf("\n== 2. Frames per second delivered, 640x480 JPEG viewers, animator editing as"
                " fast as its calls return (window %.1f s after 1 s warm-up) ==\n",
                opt.seconds);
  }
  Client animator_client(address);
  const uint32_t sphere = find_sphere(animator_client);
  for (int k : {1, 4, 8}) {
    std::vector<std::unique_ptr<Viewer>> viewers;
    for (int i = 0; i < k; ++i) {
      viewers.push_back(std::make_unique<Viewer>(address, 640, 480, 90,
                                                 "bench fps viewer " + std::to_string(i)));
    }
    for (auto& v : viewers) {
      FrameRecord f;
      if (!v->wait_for(0, 0, 60, &f)) die("a viewer got no first frame within 60 s");
    }
    std::atomic<bool> stop{false};
    std::atomic<uint64_t> edits{0};
    std::atomic<bool> window_open{false};
    std::atomic<uint64_t> window_edits{0};
    // (revision, time just before the call that produced it), in revision order: the age
    // of a frame is its arrival minus the time its revision's edit was sent.
    std::vector<std::pair<uint64_t, Clock::time_point>> sent;
    sent.reserve(1 << 16);
    std::thread animator([&] {
      const auto period = opt.edit_rate > 0
                              ? std::chrono::duration_cast<Clock::duration>(
                                    std::chrono::duration<double>(1.0 / opt.edit_rate))
                              : Clock::duration::zero();
      auto next = Clock::now();
      for (uint64_t i = 0; !stop.load(); ++i) {
        if (opt.edit_rate > 0) {
          next += period;
          std::this_thread::sleep_until(next);
        }
        const auto t = Clock::now();
        const uint64_t rev =
            animator_client.set_float(sphere, "radius", 0.6f + 0.15f * float(i % 16) / 15.0f);
        sent.emplace_back(rev, t);
        edits.fetch_add(1);
        if (window_open.load()) window_edits.fetch_add(1);
      }
    });
    std::this_thread::sleep_for(std::chrono::seconds(1));
    const auto t0 = Clock::now();
    window_open = true;
    std::this_thread::sleep_for(std::chrono::duration<double>(opt.seconds));
    window_open = false;
    const auto t1 = Clock::now();
    stop = true;
    animator.join();
    const double window_s = ms_between(t0, t1) / 1000.0;
    std::vector<double> fps;
    std::vector<double> render_ms, encode_ms, age_ms;
    uint64_t skipped = 0, delivered = 0;
    for (auto& v : viewers) {
      fps.push_back(double(v->count_between(t0, t1)) / window_s);
      const std::vector<FrameRecord> records = v->records();
      for (size_t i = 0; i < records.size(); ++i) {
        const FrameRecord& r = records[i];
        if (r.arrived < t0 || r.arrived >= t1) continue;
        ++delivered;
        render_ms.push_back(r.render_ms);
        encode_ms.push_back(r.encode_ms);
        // Rendered for this viewer but never delivered (the mailbox kept a newer one).
        if (i > 0 && r.sequence > records[i - 1].sequence + 1) {
          skipped += r.sequence - records[i - 1].sequence - 1;
        }
        auto it = std::lower_bound(
            sent.begin(), sent.end(), r.scene_revision,
            [](const std::pair<uint64_t, Clock::time_point>& e, uint64_t rev) { return e.first < rev; });
        if (it != sent.end() && it->first == r.scene_revision) {
          age_ms.push_back(ms_between(it->second, r.arrived));
        }
      }
    }
    double sum = 0;
    for (double f : fps) sum += f;
    std::printf("  %d viewer%s: per-viewer mean %6.2f fps, min %6.2f fps, aggregate %6.2f fps |"
                " animator %7.1f edits/s\n",
                k, k == 1 ? " " : "s", sum / double(k), *std::min_element(fps.begin(), fps.end()),
                sum, double(window_edits.load()) / window_s);
    std::printf("             frame render_ms median %.1f, encode_ms median %.1f | age of the"
                " shown edit at arrival median %.0f ms, p95 %.0f ms | %llu frames delivered,"
                " %llu rendered but dropped\n",
                median(render_ms), median(encode_ms), median(age_ms), percentile(age_ms, 95),
                (unsigned long long)delivered, (unsigned long long)skipped);
    for (auto& v : viewers) v->stop();
    viewers.clear();
  }
  // Viewers close when their streams end; give the server a moment and check.
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const v1::ServerInfo info = animator_client.info();
  std::printf("  after closing: server viewer_count %u, frame_stream_count %u, frames_rendered %llu\n",
              info.viewer_count(), info.frame_stream_count(),
              (unsigned long long)info.frames_rendered());
}

void jpeg_server_section(const std::string& address, const Options& opt) {
  std::printf("\n== 3b. JPEG on the server (Frame.encode_ms includes RGBA->RGB), demo scene ==\n");
  Client a(address);
  const uint32_t sphere = find_sphere(a);
  const int frames = opt.quick ? 3 : 10;
  struct Size { uint32_t w, h; };
  for (Size size : {Size{640, 480}, Size{1280, 720}}) {
    for (int quality : {90, 60}) {
      Viewer v(address, size.w, size.h, quality, "bench jpeg viewer");
      FrameRecord f;
      if (!v.wait_for(0, 0, 60, &f)) die("no first frame within 60 s");
      std::vector<double> encode{f.encode_ms}, render{f.render_ms}, bytes{double(f.bytes)};
      std::vector<double> latency, rest;
      for (int i = 0; i < frames; ++i) {
        const size_t from = v.count();
        const auto t0 = Clock::now();
        const uint64_t rev = a.set_float(sphere, "radius", (i % 2) ? 0.75f : 0.6f);
        if (!v.wait_for(from, rev, 20, &f)) continue;
        latency.push_back(ms_between(t0, f.arrived));
        rest.push_back(latency.back() - f.render_ms - f.encode_ms);
        encode.push_back(f.encode_ms);
        render.push_back(f.render_ms);
        bytes.push_back(double(f.bytes));
      }
      std::printf("  %4ux%-4u q%d: encode_ms median %6.2f | %7.0f bytes median | render_ms"
                  " median %6.1f | edit-to-frame %6.1f ms, rest %5.1f ms (n=%zu)\n",
                  size.w, size.h, quality, median(encode), median(bytes), median(render),
                  median(latency), median(rest), encode.size());
    }
  }
  // Leave the sphere as the demo has it.
  a.set_float(sphere, "radius", 0.75f);
}

void jpeg_inprocess_section(const Options& opt) {
  std::printf("\n== 3a. JPEG in-process (render::encode_jpeg of a demo-camera frame) ==\n");
  dfm::render::BackendKind backend = dfm::render::BackendKind::kAuto;
  if (!opt.backend.empty()) {
    auto k = dfm::render::parse_backend_kind(opt.backend);
    if (!k) {
      std::printf("  skipped: unknown backend '%s'\n", opt.backend.c_str());
      return;
    }
    backend = *k;
  }
  dfm::scene::Result<std::unique_ptr<dfm::render::Renderer>> created =
      dfm::render::Renderer::create(backend);
  if (!created.ok()) {
    std::printf("  skipped: no in-process renderer: %s\n", created.status().message().c_str());
    return;
  }
  const std::unique_ptr<dfm::render::Renderer>& renderer = created.value();
  const dfm::scene::SceneGraph scene = dfm::scene::make_demo_scene();
  if (dfm::scene::Status failed = renderer->set_scene(dfm::scene::flatten_scene(scene));
      !failed.ok()) {
    std::printf("  skipped: the demo scene does not compile: %s\n", failed.message().c_str());
    return;
  }
  std::printf("  renderer %s (%s)\n", renderer->context_info().gl_renderer.c_str(),
              renderer->context_info().backend.c_str());
  const int reps = opt.quick ? 5 : 20;
  struct Size { int w, h; };
  for (Size size : {Size{640, 480}, Size{1280, 720}}) {
    dfm::render::Frame frame;
    dfm::scene::Status drawn = renderer->render(dfm::scene::demo_camera(), scene.render_settings(),
                                                size.w, size.h, &frame);
    if (drawn.ok()) {
      drawn = renderer->render(dfm::scene::demo_camera(), scene.render_settings(), size.w, size.h,
                               &frame);
    }
    if (!drawn.ok()) {
      std::printf("  %dx%d: render failed: %s\n", size.w, size.h, drawn.message().c_str());
      continue;
    }
    // render_ms is the draw alone (glFinish-bounded); the call also reads back colour, ids
    // and depth and flips them.
    std::vector<double> call_ms, draw_ms;
    for (int r = 0; r < std::min(reps, 5); ++r) {
      const auto t0 = Clock::now();
      (void)renderer->render(dfm::scene::demo_camera(), scene.render_settings(), size.w, size.h,
                             &frame);
      call_ms.push_back(ms_between(t0, Clock::now()));
      draw_ms.push_back(frame.render_ms);
    }
    // The same with a fresh Frame each call (as the server's render_composite does): its
    // buffers are allocated and first touched every frame.
    std::vector<double> fresh_ms, fresh_draw_ms;
    for (int r = 0; r < std::min(reps, 5); ++r) {
      dfm::render::Frame fresh;
      const auto t0 = Clock::now();
      (void)renderer->render(dfm::scene::demo_camera(), scene.render_settings(), size.w, size.h,
                             &fresh);
      fresh_ms.push_back(ms_between(t0, Clock::now()));
      fresh_draw_ms.push_back(fresh.render_ms);
    }
    // And the bare cost of allocating and zeroing a frame's worth of buffers.
    std::vector<double> alloc_ms;
    for (int r = 0; r < std::min(reps, 5); ++r) {
      const auto t0 = Clock::now();
      std::vector<uint8_t> rgba(size_t(size.w) * size_t(size.h) * 4);
      std::vector<uint32_t> ids(size_t(size.w) * size_t(size.h));
      std::vector<float> depth(size_t(size.w) * size_t(size.h), 1.0f);
      alloc_ms.push_back(ms_between(t0, Clock::now()));
      if (rgba[rgba.size() / 2] + ids[ids.size() / 3] + depth[7] == 42) std::printf(" ");
    }
    std::printf("  %4dx%-4d Renderer::render wall %.1f ms median, of which render_ms (draw) %.1f ms;"
                " with a fresh Frame each call %.1f ms (draw %.1f); allocating + zeroing rgba, ids,"
                " depth alone %.2f ms\n",
                size.w, size.h, median(call_ms), median(draw_ms), median(fresh_ms),
                median(fresh_draw_ms), median(alloc_ms));
    // The server encodes RGB (it drops alpha first); time that conversion apart.
    std::vector<double> convert;
    dfm::render::Image rgb{size.w, size.h, 3, {}};
    for (int r = 0; r < reps; ++r) {
      const auto t0 = Clock::now();
      rgb.pixels.resize(frame.rgba.size() / 4 * 3);
      for (size_t i = 0, j = 0; i + 3 < frame.rgba.size(); i += 4, j += 3) {
        rgb.pixels[j] = frame.rgba[i];
        rgb.pixels[j + 1] = frame.rgba[i + 1];
        rgb.pixels[j + 2] = frame.rgba[i + 2];
      }
      convert.push_back(ms_between(t0, Clock::now()));
    }
    for (int quality : {90, 60}) {
      std::vector<double> times;
      size_t bytes = 0;
      for (int r = 0; r < reps; ++r) {
        const auto t0 = Clock::now();
        const dfm::scene::Result<std::vector<uint8_t>> jpeg = dfm::render::encode_jpeg(rgb, quality);
        times.push_back(ms_between(t0, Clock::now()));
        if (!jpeg.ok()) {
          std::printf("  %dx%d q%d: encode failed: %s\n", size.w, size.h, quality,
                      jpeg.status().message().c_str());
          break;
        }
        bytes = jpeg.value().size();
      }
      std::printf("  %4dx%-4d q%d: encode median %6.2f ms | %7zu bytes | (RGBA->RGB %.2f ms;"
                  " %d reps)\n",
                  size.w, size.h, quality, median(times), bytes, median(convert), reps);
    }
  }
}

void usage() {
  std::fprintf(stderr,
               "usage: server_bench [--server PATH] [--backend B] [--quick] [--seconds S] [--edit-rate HZ]"
               " [--samples N] [--verbose]\n");
}

}  // namespace

int main(int argc, char** argv) {
  Options opt;
  bool seconds_set = false, samples_set = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--server" && i + 1 < argc) opt.server = argv[++i];
    else if (a == "--backend" && i + 1 < argc) opt.backend = argv[++i];
    else if (a == "--quick") opt.quick = true;
    else if (a == "--edit-rate" && i + 1 < argc) opt.edit_rate = std::atof(argv[++i]);
    else if (a == "--verbose") opt.verbose = true;
    else if (a == "--seconds" && i + 1 < argc) { opt.seconds = std::atof(argv[++i]); seconds_set = true; }
    else if (a == "--samples" && i + 1 < argc) { opt.samples = std::atoi(argv[++i]); samples_set = true; }
    else if (a == "-h" || a == "--help") { usage(); return 0; }
    else { usage(); return 2; }
  }
  if (opt.quick) {
    if (!seconds_set) opt.seconds = 2;
    if (!samples_set) opt.samples = 6;
  }
  if (!(opt.seconds > 0) || opt.samples < 1) {
    std::fprintf(stderr, "server_bench: --seconds must be > 0 and --samples >= 1\n");
    return 2;
  }

  std::printf("server_bench: %u hardware threads (cores) on this machine\n",
              std::thread::hardware_concurrency());
  const char* cache = std::getenv("MESA_SHADER_CACHE_DISABLE");
  std::printf("Mesa shader disk cache: %s\n",
              cache && std::string(cache) != "false" && std::string(cache) != "0"
                  ? "disabled (MESA_SHADER_CACHE_DISABLE set)"
                  : "enabled (set MESA_SHADER_CACHE_DISABLE=true for cold compiles)");

  dfm::rpc::ServerProcess server;
  g_server = &server;
  std::vector<std::string> args{"--listen", "127.0.0.1:0"};
  if (!opt.backend.empty()) {
    args.push_back("--backend");
    args.push_back(opt.backend);
  }
  std::string error;
  const auto start = Clock::now();
  if (!server.start(opt.server, args, &error)) {
    g_server = nullptr;
    std::fprintf(stderr, "server_bench: cannot start %s: %s\n", opt.server.c_str(), error.c_str());
    return 1;
  }
  const std::string address = server.address();
  g_server_pid = server.pid();
  std::signal(SIGPIPE, SIG_IGN);
  for (int sig : {SIGINT, SIGTERM, SIGHUP}) std::signal(sig, on_fatal_signal);
  {
    Client probe(address);
    const v1::ServerInfo info = probe.info();
    std::printf("dfm-server %s at %s (ready in %.0f ms, pid %d)\n", info.version().c_str(),
                address.c_str(), ms_between(start, Clock::now()), int(server.pid()));
    std::printf("GL_RENDERER %s | backend %s%s\n", info.gl_renderer().c_str(),
                info.backend().c_str(), info.software() ? " (software)" : "");
  }

  latency_section(address, opt);
  fps_section(address, opt);
  jpeg_server_section(address, opt);
  jpeg_inprocess_section(opt);

  {
    Client probe(address);
    const v1::ServerInfo info = probe.info();
    std::printf("\nserver at the end: frames_rendered %llu, program_generation %llu, scene_revision"
                " %llu, RSS %ld KiB\n",
                (unsigned long long)info.frames_rendered(),
                (unsigned long long)info.program_generation(),
                (unsigned long long)info.scene_revision(), server.rss_kib());
  }
  std::fflush(stdout);
  g_server = nullptr;
  const int status = server.stop(5000);
  g_server_pid = -1;
  if (status != 0) std::printf("dfm-server exit status %d\n", status);
  return 0;
}
