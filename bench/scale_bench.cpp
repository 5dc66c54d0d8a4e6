// The benchmark of issue 17 ("Scenes of thousands of objects"): how frame time, shader
// compile, edit-to-frame latency, server memory and CPU distance queries grow with the
// number of objects, printed against the targets. Asserts nothing.
//
//   build/bench/scale_bench [--sizes 1,10,100,1000,10000] [--frames K] [--quick]
//       [--edits E] [--growth-edits G] [--growth-seconds S] [--points P] [--reps R]
//       [--timeout S] [--server PATH] [--backend B] [--save DIR] [--python PATH]
//       [--no-python] [--mesa-cache]
// --save DIR writes each size's scene file (scale_N.json: load it in dfm-server --scene or
// dfm-gui) and its first RenderImage (scale_N.jpg).
//
// The scene of size N: N objects, spheres and boxes alternating, each under its own
// rigid_transform (a rotation about y too, so no transform is the identity), on a grid
// on the ground that fills a fixed 640x480 view; the demo's ground plane and its two
// point lights with soft shadows; the default render settings (ambient occlusion with 5
// samples, 256 steps, 96 shadow steps), as the demo has them.
//
// For each N, in ascending order, a fresh dfm-server (so one size cannot leave memory,
// history or a hung render thread to the next, and RSS "after load" is that scene's):
//   1. the scene is generated as a scene file (JSON, in memory) and sent with one LoadScene
//      call; that is far faster than 2N AddNode calls, each of which would be validated,
//      recorded in the history and (today) compiled;
//   2. load -> first frame: a viewer (client B, its own channel) opened on the demo scene
//      before the load gets the first frame showing the loaded revision; compile = the
//      server's last_compile_ms when program_generation grew (GetServerInfo);
//   3. frame: K RenderImage calls (640x480 JPEG q90, after one warm-up): the server's
//      render_ms (the ray-marching passes) and the wall time of the call;
//   4. topology edit -> frame: client A adds a sphere / deletes it again (alternating, E
//      edits); latency = from just before A's call until B receives the first frame whose
//      scene_revision >= the edit's; also in units of the median frame wall time;
//   5. RSS of the server (/proc/PID/status VmRSS) after the load;
//   6. CPU distance queries: P random points in the box around the objects, through gRPC
//      from C++ (one QueryDistance call) and through the Python client (`dfm` package,
//      client.distance, spawned /usr/bin/python3 running bench/scale_distance.py);
//   7. at the largest N only: G structural edits in a row (add, delete, add, ...) with B
//      watching, then RSS again once B has shown the last one.
// A size that fails (LoadScene refused, a frame that says the program did not compile, a
// timeout, a crashed server) is reported with the reason, and the run goes on. When the
// largest size fails, step 7 runs at the largest size that loaded.
//
// Mesa caches compiled shaders on disk, so a second run would compile from the cache;
// the child server gets MESA_SHADER_CACHE_DISABLE=true unless --mesa-cache is given.
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <memory>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "bench_util.h"
#include "dfm.grpc.pb.h"
#include "dfm.pb.h"
#include "rpc/server_process.h"
#include "scale_scene.h"
#include "scene/serialization.h"

namespace {

using namespace dfm::bench;

void set_vec(dfm::v1::Vec3* v, const float (&p)[3]) {
  v->set_x(p[0]);
  v->set_y(p[1]);
  v->set_z(p[2]);
}

dfm::v1::Camera bench_camera() {
  dfm::v1::Camera c;
  c.set_name("Main Perspective");
  set_vec(c.mutable_eye(), kEye);
  set_vec(c.mutable_target(), kTarget);
  c.set_fov_y(kFovY);
  return c;
}


constexpr uint32_t kWidth = 640;
constexpr uint32_t kHeight = 480;
constexpr double kMB = 1e6;  // targets are in MB (10^6 bytes)

// The one thing a signal handler may reach: the pid of the running child server, so that
// Ctrl-C or a closed pipe never leaves it behind.
volatile std::sig_atomic_t g_child_pid = -1;
extern "C" void on_fatal_signal(int sig) {
  if (g_child_pid > 0) kill(pid_t(g_child_pid), SIGKILL);
  _exit(128 + sig);
}

struct Options {
  std::string server = DFM_SERVER_BINARY;
  std::string backend;
  std::string python = "/usr/bin/python3";
  std::string save_dir;  // folder for each size's scene file and first image; empty: none
  std::vector<int> sizes{1, 10, 100, 1000, 10000};
  int frames = 7;
  int edits = 10;
  int growth_edits = 1000;
  double growth_seconds = 900;  // the structural-edit run stops after this long
  int points = 1000000;
  int reps = 3;
  double timeout_s = 900;  // any one wait: a load's first frame, a call, a query
  bool quick = false;
  bool run_python = true;
  bool mesa_cache = false;
};

// ---------------------------------------------------------------------------------------
// Results
// ---------------------------------------------------------------------------------------
struct SizeResult {
  int n = 0;
  size_t nodes = 0;
  bool loaded = false;      // LoadScene accepted and a frame showed it
  std::string error;        // why the size failed (empty: it did not)
  std::vector<std::string> problems;  // sections that failed after the load
  double json_ms = 0;
  size_t json_bytes = 0;
  double load_call_ms = std::nan("");
  double load_to_frame_ms = std::nan("");
  double compile_ms = std::nan("");  // last_compile_ms of the load's program; nan: none seen
  bool load_compiled = false;        // program_generation grew with the load
  std::vector<double> frame_render_ms, frame_wall_ms;
  std::vector<double> edit_ms;
  int edits_missing = 0;
  int edit_compiles = 0;
  std::vector<double> edit_compile_ms;
  // Compiles seen outside the load and the edits (e.g. a program specialised in the
  // background): how many, and last_compile_ms each time one was seen.
  int other_compiles = 0;
  std::vector<double> other_compile_ms;
  long rss_idle_kib = -1, rss_load_kib = -1;
  double dist_cpp_rate = std::nan(""), dist_py_rate = std::nan("");
  // The structural-edit run (largest size only).
  bool growth_run = false;
  int growth_done = 0;
  double growth_s = 0, growth_catch_up_ms = std::nan("");
  long growth_rss_before_kib = -1, growth_rss_after_kib = -1, growth_hwm_kib = -1;

  double frame_render() const { return median(frame_render_ms); }
  double frame_wall() const { return median(frame_wall_ms); }
};

double mb(long kib) { return kib < 0 ? std::nan("") : double(kib) * 1024.0 / kMB; }

// /proc/loadavg's first three fields: on a shared machine, read figures against them.
std::string load_average() {
  std::ifstream in("/proc/loadavg");
  std::string a, b, c;
  in >> a >> b >> c;
  return in ? a + " " + b + " " + c : "unknown";
}

std::string fmt(double v, const char* format) {
  char buf[64];
  std::snprintf(buf, sizeof buf, format, v);
  return buf;
}

// ---------------------------------------------------------------------------------------
// One size
// ---------------------------------------------------------------------------------------
class SizeRun {
 public:
  SizeRun(const Options& opt, int n, bool growth_only) : opt_(opt), growth_only_(growth_only) {
    result_.n = n;
  }

  SizeResult run(bool with_growth) {
    std::printf("\n== N = %d%s == (load average %s)\n", result_.n,
                growth_only_ ? " (structural-edit run only)" : "", load_average().c_str());
    std::fflush(stdout);
    try {
      start_server();
      load();
    } catch (const std::exception& e) {  // BenchError, or anything a size may run into
      result_.error = e.what();
      report_server_gone();
      std::printf("  FAILED: %s\n", result_.error.c_str());
      shutdown();
      return result_;
    }
    if (!growth_only_) {
      section("frames", [&] { frames(); });
      section("topology edits", [&] { edits(); });
      section("distance (C++)", [&] { distance_cpp(); });
      if (opt_.run_python) section("distance (Python)", [&] { distance_python(); });
      section("compiles", [&] { note_compiles("the distance queries"); });
    }
    if (with_growth) section("structural edits", [&] { growth(); });
    shutdown();
    return result_;
  }

 private:
  template <typename F>
  void section(const char* name, F&& f) {
    if (!server_.running()) {
      result_.problems.push_back(std::string(name) + ": skipped, the server is gone");
      return;
    }
    try {
      f();
    } catch (const std::exception& e) {
      result_.problems.push_back(std::string(name) + ": " + e.what());
      std::printf("  %s FAILED: %s\n", name, e.what());
      report_server_gone();
    }
    std::fflush(stdout);
  }

  void report_server_gone() {
    if (server_.pid() <= 0 || server_.running()) return;
    std::string err = server_.stderr_text();
    if (err.size() > 3000) err = "..." + err.substr(err.size() - 3000);
    std::printf("  dfm-server is no longer running; its stderr ends:\n%s\n", err.c_str());
  }

  void start_server() {
    std::vector<std::string> args{"--listen", "127.0.0.1:0"};
    if (!opt_.backend.empty()) {
      args.push_back("--backend");
      args.push_back(opt_.backend);
    }
    std::string error;
    if (!server_.start(opt_.server, args, &error, 120000)) {
      throw BenchError("cannot start " + opt_.server + ": " + error);
    }
    g_child_pid = server_.pid();
    address_ = server_.address();
    channel_a_ = make_channel(address_);
    a_ = dfm::v1::Modeler::NewStub(channel_a_);
    channel_b_ = make_channel(address_);
    b_ = dfm::v1::Modeler::NewStub(channel_b_);
  }

  void shutdown() {
    if (viewer_) viewer_->stop();
    viewer_.reset();
    if (server_.pid() > 0) {
      const int status = server_.stop(5000);
      if (status != 0) std::printf("  dfm-server exit status %d\n", status);
    }
    g_child_pid = -1;
    std::fflush(stdout);
  }

  dfm::v1::ServerInfo info() {
    grpc::ClientContext ctx;
    set_deadline(&ctx, 60);
    dfm::v1::ServerInfo out;
    check(a_->GetServerInfo(&ctx, dfm::v1::GetServerInfoRequest(), &out), "GetServerInfo");
    return out;
  }

  // Viewer B, on its own channel: the one camera of the benchmark, single layout, JPEG q90,
  // full-size frames only (an edit must show at full size to count).
  void open_viewer() {
    dfm::v1::OpenViewerRequest req;
    req.set_width(kWidth);
    req.set_height(kHeight);
    req.set_client_name("scale_bench viewer B");
    *req.add_cameras() = bench_camera();
    req.set_layout(dfm::v1::LAYOUT_SINGLE);
    req.mutable_quality()->set_encoding(dfm::v1::ENCODING_JPEG);
    req.mutable_quality()->set_jpeg_quality(90);
    req.mutable_quality()->set_subsample_while_interacting(false);
    grpc::ClientContext ctx;
    set_deadline(&ctx, 60);
    dfm::v1::ViewerState state;
    check(b_->OpenViewer(&ctx, req, &state), "OpenViewer");
    viewer_ = std::make_unique<FrameStream>(b_.get(), state.viewer_id());
  }

  void load() {
    const auto g0 = Clock::now();
    scene_ = make_grid_scene(result_.n);
    result_.json_ms = ms_between(g0, Clock::now());
    result_.json_bytes = scene_.json.size();
    result_.nodes = scene_.node_count;
    if (!opt_.save_dir.empty()) {
      std::ofstream(opt_.save_dir + "/scale_" + std::to_string(result_.n) + ".json") << scene_.json;
    }
    std::printf("  scene: %d objects (%dx%d grid, cell %.3g, object size %.3g), %zu nodes, file"
                " %.2f MB generated in %.1f ms\n",
                result_.n, scene_.columns, scene_.rows, scene_.cell, scene_.object_size,
                scene_.node_count, double(scene_.json.size()) / kMB, result_.json_ms);

    // B watches the demo scene first, so the load's first frame is a frame of a running
    // viewer (no viewer creation in the figure).
    open_viewer();
    FrameRecord f;
    if (viewer_->wait_for_revision(0, 0, opt_.timeout_s, &f) < 0) {
      throw BenchError("no first frame of the demo scene within " + std::to_string(int(opt_.timeout_s)) + " s");
    }
    viewer_->wait_quiet(300, 30);
    const dfm::v1::ServerInfo before = info();
    result_.rss_idle_kib = proc_status_kib(server_.pid(), "VmRSS");

    dfm::v1::LoadSceneRequest req;
    req.set_content(scene_.json);
    const size_t from = viewer_->count();
    grpc::ClientContext ctx;
    set_deadline(&ctx, opt_.timeout_s);
    dfm::v1::EditResponse resp;
    const auto t0 = Clock::now();
    const grpc::Status st = a_->LoadScene(&ctx, req, &resp);
    const auto t1 = Clock::now();
    result_.load_call_ms = ms_between(t0, t1);
    check(st, "LoadScene");
    std::printf("  LoadScene: %.1f ms (revision %llu)\n", result_.load_call_ms,
                (unsigned long long)resp.revision());
    std::fflush(stdout);
    if (viewer_->wait_for_revision(from, resp.revision(), opt_.timeout_s, &f) < 0) {
      throw BenchError("no frame showing the loaded scene within " + std::to_string(int(opt_.timeout_s)) + " s");
    }
    if (!f.program_error.empty()) {
      throw BenchError("the loaded scene did not compile: " + f.program_error);
    }
    result_.load_to_frame_ms = ms_between(t0, f.arrived);
    const dfm::v1::ServerInfo after = info();
    result_.load_compiled = after.program_generation() > before.program_generation();
    generation_ = after.program_generation();
    if (result_.load_compiled) result_.compile_ms = after.last_compile_ms();
    result_.loaded = true;
    viewer_->wait_quiet(300, 30);
    result_.rss_load_kib = proc_status_kib(server_.pid(), "VmRSS");
    std::printf("  load -> first frame at viewer B: %.1f ms (that frame: render_ms %.1f); compile:"
                " %s; program_generation %llu -> %llu\n",
                result_.load_to_frame_ms, f.render_ms,
                result_.load_compiled ? (fmt(after.last_compile_ms(), "%.1f ms")).c_str()
                                      : "none (program_generation unchanged)",
                (unsigned long long)before.program_generation(),
                (unsigned long long)after.program_generation());
    std::printf("  server RSS: %.1f MB before the load (demo scene), %.1f MB after\n",
                mb(result_.rss_idle_kib), mb(result_.rss_load_kib));
  }

  // Compiles since the last look that no edit asked for (a specialised program built in
  // the background, say): counted, with the latest one's last_compile_ms.
  void note_compiles(const char* during) {
    const dfm::v1::ServerInfo in = info();
    if (in.program_generation() <= generation_) return;
    const uint64_t k = in.program_generation() - generation_;
    result_.other_compiles += int(k);
    result_.other_compile_ms.push_back(in.last_compile_ms());
    generation_ = in.program_generation();
    std::printf("  %llu compile%s during %s (last_compile_ms %.1f)\n", (unsigned long long)k,
                k == 1 ? "" : "s", during, in.last_compile_ms());
  }

  dfm::v1::Frame render_image() {
    dfm::v1::RenderImageRequest req;
    req.set_width(kWidth);
    req.set_height(kHeight);
    *req.mutable_camera() = bench_camera();
    req.set_encoding(dfm::v1::ENCODING_JPEG);
    req.set_jpeg_quality(90);
    grpc::ClientContext ctx;
    set_deadline(&ctx, opt_.timeout_s);
    dfm::v1::Frame out;
    check(a_->RenderImage(&ctx, req, &out), "RenderImage");
    if (!out.program_error().empty()) throw BenchError("RenderImage: " + out.program_error());
    return out;
  }

  void frames() {
    // One warm-up frame (the driver may still finish code generation on first use).
    const dfm::v1::Frame first = render_image();
    if (!opt_.save_dir.empty()) {
      const std::string path = opt_.save_dir + "/scale_" + std::to_string(result_.n) + ".jpg";
      std::ofstream(path, std::ios::binary) << first.data();
    }
    for (int i = 0; i < opt_.frames; ++i) {
      const auto t0 = Clock::now();
      const dfm::v1::Frame f = render_image();
      result_.frame_wall_ms.push_back(ms_between(t0, Clock::now()));
      result_.frame_render_ms.push_back(f.render_ms());
    }
    std::printf("  frame (RenderImage 640x480 JPEG, %d after a warm-up): render_ms median %.1f"
                " (min %.1f, max %.1f), wall median %.1f ms\n",
                opt_.frames, result_.frame_render(),
                *std::min_element(result_.frame_render_ms.begin(), result_.frame_render_ms.end()),
                max_of(result_.frame_render_ms), result_.frame_wall());
  }

  // AddNode of a sphere at the origin (under Distance Field; half sunk in the ground, so a
  // dome shows between the grid's objects); returns (revision, id).
  std::pair<uint64_t, uint32_t> add_sphere() {
    dfm::v1::AddNodeRequest req;
    req.set_kind(dfm::v1::NODE_KIND_SPHERE);
    req.set_parent(0);
    req.set_index(-1);
    req.set_name("Bench Sphere");
    dfm::v1::Param* p = req.add_params();
    p->set_name("radius");
    p->add_value(std::min(1.0f, 0.5f * scene_.cell));
    grpc::ClientContext ctx;
    set_deadline(&ctx, opt_.timeout_s);
    dfm::v1::AddNodeResponse out;
    check(a_->AddNode(&ctx, req, &out), "AddNode");
    return {out.revision(), out.id()};
  }

  uint64_t delete_node(uint32_t id) {
    dfm::v1::DeleteNodeRequest req;
    req.set_id(id);
    grpc::ClientContext ctx;
    set_deadline(&ctx, opt_.timeout_s);
    dfm::v1::EditResponse out;
    check(a_->DeleteNode(&ctx, req, &out), "DeleteNode");
    return out.revision();
  }

  void edits() {
    viewer_->wait_quiet(300, 30);
    note_compiles("the frames before the edits");
    uint32_t added = 0;
    for (int i = 0; i < opt_.edits; ++i) {
      const size_t from = viewer_->count();
      const auto t0 = Clock::now();
      uint64_t rev = 0;
      if (added == 0) {
        std::tie(rev, added) = add_sphere();
      } else {
        rev = delete_node(added);
        added = 0;
      }
      FrameRecord f;
      if (viewer_->wait_for_revision(from, rev, opt_.timeout_s, &f) < 0) {
        ++result_.edits_missing;
        continue;
      }
      if (!f.program_error.empty()) throw BenchError("after an edit: " + f.program_error);
      result_.edit_ms.push_back(ms_between(t0, f.arrived));
      const dfm::v1::ServerInfo in = info();
      if (in.program_generation() > generation_) {
        result_.edit_compiles += int(in.program_generation() - generation_);
        result_.edit_compile_ms.push_back(in.last_compile_ms());
        generation_ = in.program_generation();
      }
    }
    if (added != 0) {  // leave the scene as loaded
      const size_t from = viewer_->count();
      const uint64_t rev = delete_node(added);
      FrameRecord f;
      viewer_->wait_for_revision(from, rev, opt_.timeout_s, &f);
    }
    const double unit = result_.frame_wall();
    std::printf("  topology edit (AddNode sphere / DeleteNode) -> frame at viewer B, %zu edits%s:"
                " median %.1f ms, worst %.1f ms = %.2f / %.2f frame times (frame wall %.1f ms);"
                " compiles %d (last_compile_ms max %.1f)\n",
                result_.edit_ms.size(),
                result_.edits_missing ? (", " + std::to_string(result_.edits_missing) +
                                         " without a frame").c_str() : "",
                median(result_.edit_ms), max_of(result_.edit_ms), median(result_.edit_ms) / unit,
                max_of(result_.edit_ms) / unit, unit, result_.edit_compiles,
                max_of(result_.edit_compile_ms));
  }

  // Uniform random points in the box around the objects (a fixed seed: the same points in
  // every run).
  std::vector<float> random_points(int count) const {
    std::mt19937 rng(17);
    std::uniform_real_distribution<float> u[3] = {
        std::uniform_real_distribution<float>(scene_.box_min[0], scene_.box_max[0]),
        std::uniform_real_distribution<float>(scene_.box_min[1], scene_.box_max[1]),
        std::uniform_real_distribution<float>(scene_.box_min[2], scene_.box_max[2])};
    std::vector<float> p(size_t(count) * 3);
    for (size_t i = 0; i < p.size(); ++i) p[i] = u[i % 3](rng);
    return p;
  }

  void distance_cpp() {
    dfm::v1::DistanceRequest req;
    const std::vector<float> pts = random_points(opt_.points);
    req.mutable_points()->Add(pts.begin(), pts.end());
    std::vector<double> secs;
    for (int r = 0; r < opt_.reps; ++r) {
      grpc::ClientContext ctx;
      set_deadline(&ctx, opt_.timeout_s);
      dfm::v1::DistanceResponse resp;
      const auto t0 = Clock::now();
      check(a_->QueryDistance(&ctx, req, &resp), "QueryDistance");
      secs.push_back(ms_between(t0, Clock::now()) / 1000.0);
      if (resp.distances_size() != opt_.points) {
        throw BenchError("QueryDistance answered " + std::to_string(resp.distances_size()) +
                         " distances for " + std::to_string(opt_.points) + " points");
      }
    }
    result_.dist_cpp_rate = double(opt_.points) / median(secs);
    std::printf("  distance queries, C++ gRPC (one QueryDistance of %d points, %d reps): median"
                " %.3f s = %.2f M points/s\n",
                opt_.points, opt_.reps, median(secs), result_.dist_cpp_rate / 1e6);
  }

  static std::string quote(const std::string& s) {
    std::string q = "'";
    for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return q + "'";
  }

  void distance_python() {
    char box[256];
    std::snprintf(box, sizeof box, "%.9g %.9g %.9g %.9g %.9g %.9g", scene_.box_min[0],
                  scene_.box_min[1], scene_.box_min[2], scene_.box_max[0], scene_.box_max[1],
                  scene_.box_max[2]);
    const std::string cmd =
        "PYTHONPATH=" + quote(std::string(DFM_SOURCE_DIR) + "/python_client") +
        " DFM_STUBS_DIR=" + quote(DFM_STUBS_DIR) + " " + quote(opt_.python) + " " +
        quote(DFM_SCALE_DISTANCE_PY) + " " + quote(address_) + " --points " +
        std::to_string(opt_.points) + " --reps " + std::to_string(opt_.reps) + " --timeout " +
        std::to_string(int(opt_.timeout_s)) + " --box " + box + " 2>&1";
    FILE* pipe = popen(cmd.c_str(), "r");
    if (!pipe) throw BenchError("cannot run " + opt_.python + ": " + std::strerror(errno));
    std::string out;
    char buf[4096];
    while (size_t k = std::fread(buf, 1, sizeof buf, pipe)) out.append(buf, k);
    const int status = pclose(pipe);
    std::vector<double> secs;
    std::istringstream lines(out);
    for (std::string line; std::getline(lines, line);) {
      if (line.rfind("seconds:", 0) == 0) {
        std::istringstream v(line.substr(8));
        for (double s; v >> s;) secs.push_back(s);
      }
    }
    if (status != 0 || secs.empty()) {
      if (out.size() > 2000) out = "..." + out.substr(out.size() - 2000);
      throw BenchError("the Python client run failed (status " + std::to_string(status) + "):\n" + out);
    }
    result_.dist_py_rate = double(opt_.points) / median(secs);
    std::printf("  distance queries, Python client (client.distance of %d points, %zu reps):"
                " median %.3f s = %.2f M points/s\n",
                opt_.points, secs.size(), median(secs), result_.dist_py_rate / 1e6);
  }

  void growth() {
    result_.growth_run = true;
    viewer_->wait_quiet(300, 30);
    result_.growth_rss_before_kib = proc_status_kib(server_.pid(), "VmRSS");
    const auto t0 = Clock::now();
    const auto stop_at = t0 + seconds(opt_.growth_seconds);
    uint32_t added = 0;
    uint64_t rev = 0;
    const size_t from = viewer_->count();
    int done = 0;
    for (; done < opt_.growth_edits && Clock::now() < stop_at; ++done) {
      if (added == 0) {
        std::tie(rev, added) = add_sphere();
      } else {
        rev = delete_node(added);
        added = 0;
      }
    }
    result_.growth_done = done;
    result_.growth_s = ms_between(t0, Clock::now()) / 1000.0;
    FrameRecord f;
    const auto t1 = Clock::now();
    if (done > 0 && viewer_->wait_for_revision(from, rev, opt_.timeout_s, &f) >= 0) {
      result_.growth_catch_up_ms = ms_between(t1, f.arrived);
    }
    viewer_->wait_quiet(1000, 60);
    result_.growth_rss_after_kib = proc_status_kib(server_.pid(), "VmRSS");
    result_.growth_hwm_kib = proc_status_kib(server_.pid(), "VmHWM");
    std::printf("  %d structural edits in a row (AddNode / DeleteNode alternating, viewer B"
                " open) in %.1f s (%.0f edits/s)%s; B showed the last %.0f ms after it\n",
                done, result_.growth_s, double(done) / result_.growth_s,
                done < opt_.growth_edits ? " (stopped at --growth-seconds)" : "",
                result_.growth_catch_up_ms);
    std::printf("  server RSS %.1f MB before, %.1f MB after: grew %.1f MB (peak VmHWM %.1f MB)\n",
                mb(result_.growth_rss_before_kib), mb(result_.growth_rss_after_kib),
                mb(result_.growth_rss_after_kib) - mb(result_.growth_rss_before_kib),
                mb(result_.growth_hwm_kib));
    note_compiles("the structural edits");
  }

  const Options& opt_;
  bool growth_only_;
  SizeResult result_;
  GridScene scene_;
  dfm::rpc::ServerProcess server_;
  std::string address_;
  std::shared_ptr<grpc::Channel> channel_a_, channel_b_;
  std::unique_ptr<dfm::v1::Modeler::Stub> a_, b_;
  std::unique_ptr<FrameStream> viewer_;
  uint64_t generation_ = 0;  // program_generation when last looked at
};

// ---------------------------------------------------------------------------------------
// Summary against the targets of issue 17
// ---------------------------------------------------------------------------------------
const SizeResult* find(const std::vector<SizeResult>& all, int n) {
  for (const SizeResult& r : all) {
    if (r.n == n && r.loaded && !r.frame_render_ms.empty()) return &r;
  }
  return nullptr;
}

const SizeResult* find_loaded(const std::vector<SizeResult>& all, int n) {
  for (const SizeResult& r : all) {
    if (r.n == n && r.loaded) return &r;
  }
  return nullptr;
}

const char* verdict(bool measured, bool ok) { return !measured ? "n/a" : ok ? "MET" : "MISSED"; }

void print_summary(const std::vector<SizeResult>& all, const Options& opt) {
  std::printf("\n== Summary (640x480; frame = RenderImage median of %d; edit = topology edit ->"
              " frame at a second viewer; MB = 10^6 bytes) ==\n",
              opt.frames);
  std::printf("%7s %7s %9s %10s %9s %9s %9s %9s %9s %7s %8s %8s %8s\n", "N", "nodes",
              "load ms", "load>frame", "compile", "render", "wall", "edit med", "edit max",
              "x frame", "RSS MB", "C++ M/s", "py M/s");
  for (const SizeResult& r : all) {
    if (!r.loaded) {
      std::printf("%7d %7zu  FAILED: %s\n", r.n, r.nodes, r.error.c_str());
      continue;
    }
    const std::string compile = r.load_compiled ? fmt(r.compile_ms, "%.1f") : "none";
    std::printf("%7d %7zu %9.1f %10.1f %9s %9.1f %9.1f %9.1f %9.1f %7.2f %8.1f %8.2f %8.2f\n",
                r.n, r.nodes, r.load_call_ms, r.load_to_frame_ms, compile.c_str(),
                r.frame_render(), r.frame_wall(), median(r.edit_ms), max_of(r.edit_ms),
                max_of(r.edit_ms) / r.frame_wall(), mb(r.rss_load_kib), r.dist_cpp_rate / 1e6,
                r.dist_py_rate / 1e6);
    for (const std::string& p : r.problems) std::printf("%7s   problem: %s\n", "", p.c_str());
  }
  std::printf("  (compile = server last_compile_ms for the loaded scene, ms; render = server"
              " render_ms; wall = RenderImage call; x frame = worst edit / frame wall)\n");

  std::printf("\n== Targets of issue 17 ==\n");
  const SizeResult* f10 = find(all, 10);
  const SizeResult* f1000 = find(all, 1000);
  const SizeResult* f10000 = find(all, 10000);
  for (const SizeResult& r : all) {
    if (!f10 || !find(all, r.n) || r.n == 10) continue;
    std::printf("  frame(%d)/frame(10) = %.2f (render_ms), %.2f (wall)\n", r.n,
                r.frame_render() / f10->frame_render(), r.frame_wall() / f10->frame_wall());
  }
  auto ratio_line = [&](const SizeResult* big, int n, double target) {
    if (!f10 || !big) {
      std::printf("  frame(%d)/frame(10) <= %.0f: n/a (%s not measured)\n", n, target,
                  !f10 ? "N=10" : ("N=" + std::to_string(n)).c_str());
      return;
    }
    const double q = big->frame_render() / f10->frame_render();
    std::printf("  frame(%d)/frame(10) <= %.0f: %.2f (render_ms; wall %.2f)  %s\n", n, target, q,
                big->frame_wall() / f10->frame_wall(), verdict(true, q <= target));
  };
  ratio_line(f1000, 1000, 3);
  ratio_line(f10000, 10000, 5);
  if (f1000 && !f1000->edit_ms.empty()) {
    const double worst = max_of(f1000->edit_ms) / f1000->frame_wall();
    std::printf("  topology edit at N=1000 shows at a second viewer within 2 frame times: worst"
                " %.2f, median %.2f frame times  %s\n",
                worst, median(f1000->edit_ms) / f1000->frame_wall(), verdict(true, worst <= 2));
  } else {
    std::printf("  topology edit at N=1000 within 2 frame times: n/a (N=1000 not measured)\n");
  }
  double worst_compile = std::nan("");
  int worst_compile_n = 0;
  for (const SizeResult& r : all) {
    std::vector<double> c = r.edit_compile_ms;
    c.insert(c.end(), r.other_compile_ms.begin(), r.other_compile_ms.end());
    if (r.load_compiled) c.push_back(r.compile_ms);
    for (double v : c) {
      if (!(worst_compile >= v)) {
        worst_compile = v;
        worst_compile_n = r.n;
      }
    }
  }
  const bool any_loaded =
      std::any_of(all.begin(), all.end(), [](const SizeResult& r) { return r.loaded; });
  if (!any_loaded) {
    std::printf("  no compile longer than 250 ms at any N: n/a (no size loaded)\n");
  } else if (std::isnan(worst_compile)) {
    std::printf("  no compile longer than 250 ms at any N: no compile reported  %s\n",
                verdict(true, true));
  } else {
    std::printf("  no compile longer than 250 ms at any N: longest %.1f ms (N=%d)  %s\n",
                worst_compile, worst_compile_n, verdict(true, worst_compile <= 250));
  }
  if (const SizeResult* r10000 = find_loaded(all, 10000)) {
    std::printf("  server RSS at N=10000 < 400 MB: %.1f MB after the load  %s\n",
                mb(r10000->rss_load_kib), verdict(true, mb(r10000->rss_load_kib) < 400));
  } else {
    std::printf("  server RSS at N=10000 < 400 MB: n/a (N=10000 not measured)\n");
  }
  const SizeResult* g = nullptr;
  for (const SizeResult& r : all) {
    if (r.growth_run && r.growth_rss_after_kib >= 0) g = &r;
  }
  if (g) {
    const double grown = mb(g->growth_rss_after_kib) - mb(g->growth_rss_before_kib);
    // The verdict only under the target's conditions: 1,000 edits on the 10,000-object scene.
    const bool as_target = g->n == 10000 && g->growth_done >= 1000;
    std::printf("  1000 structural edits at N=10000 grow RSS by <= 50 MB: %.1f MB after %d edits"
                " at N=%d  %s\n",
                grown, g->growth_done, g->n,
                as_target ? verdict(true, grown <= 50) : "n/a (not the target's N and count)");
  } else {
    std::printf("  structural edits grow RSS by <= 50 MB: n/a (not measured)\n");
  }
  const SizeResult* d10000 = find_loaded(all, 10000);
  if (d10000 && !std::isnan(d10000->dist_py_rate)) {
    std::printf("  CPU distance queries at N=10000 >= 1 M points/s through the Python client:"
                " %.2f M/s (C++ gRPC %.2f M/s)  %s\n",
                d10000->dist_py_rate / 1e6, d10000->dist_cpp_rate / 1e6,
                verdict(true, d10000->dist_py_rate >= 1e6));
  } else {
    std::printf("  CPU distance queries at N=10000 >= 1 M points/s (Python): n/a (not measured)\n");
  }
  if (opt.points < 1000000) {
    std::printf("  (distance rates from %d points, not the target's 1 M)\n", opt.points);
  }
}


void usage(FILE* out) {
  std::fprintf(out,
               "usage: scale_bench [--sizes 1,10,100,1000,10000] [--frames K] [--quick]\n"
               "                   [--edits E] [--growth-edits G] [--growth-seconds S]\n"
               "                   [--points P] [--reps R] [--timeout S] [--server PATH]\n"
               "                   [--backend B] [--save DIR] [--python PATH]\n"
               "                   [--no-python] [--mesa-cache]\n"
               "--quick: sizes 1,10,100, 2 frames, 2 edits, 20 structural edits, 100,000 points,\n"
               "one rep (each still overridable). See the top of bench/scale_bench.cpp.\n");
}

bool parse_sizes(const std::string& text, std::vector<int>* out) {
  out->clear();
  std::istringstream in(text);
  for (std::string item; std::getline(in, item, ',');) {
    char* end = nullptr;
    const long v = std::strtol(item.c_str(), &end, 10);
    if (item.empty() || *end != '\0' || v < 1 || v > 1000000) return false;
    out->push_back(int(v));
  }
  std::sort(out->begin(), out->end());
  out->erase(std::unique(out->begin(), out->end()), out->end());
  return !out->empty();
}

}  // namespace

int main(int argc, char** argv) {
  Options opt;
  bool sizes_set = false, frames_set = false, edits_set = false, growth_set = false,
       points_set = false, reps_set = false;
  auto number = [&](int& i, const char* name) -> double {
    if (i + 1 >= argc) {
      std::fprintf(stderr, "scale_bench: %s needs a value\n", name);
      std::exit(2);
    }
    char* end = nullptr;
    const double v = std::strtod(argv[++i], &end);
    if (*end != '\0' || !(v >= 0)) {
      std::fprintf(stderr, "scale_bench: %s: not a number >= 0: %s\n", name, argv[i]);
      std::exit(2);
    }
    return v;
  };
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--sizes" && i + 1 < argc) {
      if (!parse_sizes(argv[++i], &opt.sizes)) {
        std::fprintf(stderr, "scale_bench: --sizes wants positive integers separated by commas\n");
        return 2;
      }
      sizes_set = true;
    } else if (a == "--frames") { opt.frames = int(number(i, "--frames")); frames_set = true; }
    else if (a == "--edits") { opt.edits = int(number(i, "--edits")); edits_set = true; }
    else if (a == "--growth-edits") { opt.growth_edits = int(number(i, "--growth-edits")); growth_set = true; }
    else if (a == "--growth-seconds") opt.growth_seconds = number(i, "--growth-seconds");
    else if (a == "--points") { opt.points = int(number(i, "--points")); points_set = true; }
    else if (a == "--reps") { opt.reps = int(number(i, "--reps")); reps_set = true; }
    else if (a == "--timeout") opt.timeout_s = number(i, "--timeout");
    else if (a == "--server" && i + 1 < argc) opt.server = argv[++i];
    else if (a == "--backend" && i + 1 < argc) opt.backend = argv[++i];
    else if (a == "--save" && i + 1 < argc) opt.save_dir = argv[++i];
    else if (a == "--python" && i + 1 < argc) opt.python = argv[++i];
    else if (a == "--no-python") opt.run_python = false;
    else if (a == "--mesa-cache") opt.mesa_cache = true;
    else if (a == "--quick") opt.quick = true;
    else if (a == "-h" || a == "--help") { usage(stdout); return 0; }
    else { usage(stderr); return 2; }
  }
  if (opt.quick) {
    if (!sizes_set) opt.sizes = {1, 10, 100};
    if (!frames_set) opt.frames = 2;
    if (!edits_set) opt.edits = 2;
    if (!growth_set) opt.growth_edits = 20;
    if (!points_set) opt.points = 100000;
    if (!reps_set) opt.reps = 1;
  }
  if (opt.frames < 1 || opt.reps < 1 || opt.points < 1 || opt.points > 1048576 ||
      !(opt.timeout_s > 0)) {
    std::fprintf(stderr, "scale_bench: --frames and --reps >= 1, --points in 1..1048576 (the"
                         " server's limit per query), --timeout > 0\n");
    return 2;
  }
  // Cold compiles: the child server inherits the environment.
  if (!opt.mesa_cache) setenv("MESA_SHADER_CACHE_DISABLE", "true", 1);
  std::signal(SIGPIPE, SIG_IGN);
  for (int sig : {SIGINT, SIGTERM, SIGHUP}) std::signal(sig, on_fatal_signal);

  std::string sizes_text;
  for (int n : opt.sizes) sizes_text += (sizes_text.empty() ? "" : ",") + std::to_string(n);
  std::printf("scale_bench: sizes %s | %d frames | %d edits | %d structural edits at the largest"
              " size | %d distance points x %d reps | timeout %.0f s per wait\n",
              sizes_text.c_str(), opt.frames, opt.edits, opt.growth_edits, opt.points, opt.reps,
              opt.timeout_s);
  std::printf("server %s | %u hardware threads, load average %s | Mesa shader disk cache %s\n",
              opt.server.c_str(), std::thread::hardware_concurrency(), load_average().c_str(),
              opt.mesa_cache ? "as the environment says" : "off (MESA_SHADER_CACHE_DISABLE=true)");
  std::printf("scene: N objects (spheres and boxes alternating, each under a rigid_transform) on"
              " a grid filling a %ux%u view, the demo's ground and two soft-shadowed lights, AO;"
              " built with one LoadScene of a generated scene file, a fresh server per N\n",
              kWidth, kHeight);
  std::fflush(stdout);

  // The renderer and driver, once (from a short-lived server).
  {
    dfm::rpc::ServerProcess probe;
    std::vector<std::string> args{"--listen", "127.0.0.1:0"};
    if (!opt.backend.empty()) {
      args.push_back("--backend");
      args.push_back(opt.backend);
    }
    std::string error;
    if (!probe.start(opt.server, args, &error, 120000)) {
      std::fprintf(stderr, "scale_bench: cannot start %s: %s\n", opt.server.c_str(), error.c_str());
      return 1;
    }
    g_child_pid = probe.pid();
    try {
      auto channel = make_channel(probe.address());
      auto stub = dfm::v1::Modeler::NewStub(channel);
      grpc::ClientContext ctx;
      set_deadline(&ctx, 60);
      dfm::v1::ServerInfo info;
      check(stub->GetServerInfo(&ctx, dfm::v1::GetServerInfoRequest(), &info), "GetServerInfo");
      std::printf("dfm-server %s | GL_RENDERER %s | backend %s%s\n", info.version().c_str(),
                  info.gl_renderer().c_str(), info.backend().c_str(),
                  info.software() ? " (software)" : "");
    } catch (const BenchError& e) {
      std::printf("dfm-server info: %s\n", e.what());
    }
    probe.stop(5000);
    g_child_pid = -1;
  }

  std::vector<SizeResult> results;
  const int largest = opt.sizes.back();
  for (int n : opt.sizes) {
    SizeRun run(opt, n, false);
    results.push_back(run.run(n == largest && opt.growth_edits > 0));
  }
  // The structural-edit run belongs to the largest size; when that size failed, run it at
  // the largest one that loaded.
  if (opt.growth_edits > 0 && !results.back().loaded) {
    for (auto it = results.rbegin(); it != results.rend(); ++it) {
      if (!it->loaded) continue;
      std::printf("\n(N=%d failed, so the structural-edit run goes to N=%d)\n", largest, it->n);
      SizeRun run(opt, it->n, true);
      const SizeResult g = run.run(true);
      it->growth_run = g.growth_run;
      it->growth_done = g.growth_done;
      it->growth_s = g.growth_s;
      it->growth_catch_up_ms = g.growth_catch_up_ms;
      it->growth_rss_before_kib = g.growth_rss_before_kib;
      it->growth_rss_after_kib = g.growth_rss_after_kib;
      it->growth_hwm_kib = g.growth_hwm_kib;
      it->other_compiles += g.other_compiles;
      it->other_compile_ms.insert(it->other_compile_ms.end(), g.other_compile_ms.begin(),
                                  g.other_compile_ms.end());
      for (const std::string& p : g.problems) it->problems.push_back(p);
      if (!g.error.empty()) it->problems.push_back("structural-edit run: " + g.error);
      break;
    }
  }
  print_summary(results, opt);
  std::printf("load average at the end: %s\n", load_average().c_str());
  std::fflush(stdout);
  return 0;
}
