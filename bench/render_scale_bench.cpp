// In-process figures of the frame's cost against the scene's size (issue 17): for N
// objects (spheres and boxes alternating, each under its own rigid_transform, on a grid
// that fills the demo camera's view, on the demo's ground under its two soft-shadowed
// lights with AO), the straight-line program and the data-driven interpreter side by
// side at 640x480: compile, first frame (llvmpipe compiles lazily at the first draw),
// median frame, and how long set_scene takes for a topology edit. This is what
// codegen::kStraightLineMaxInstructions is chosen from. bench/scale_bench measures the
// same scenes through a real dfm-server.
//
//   render_scale_bench [--sizes 1,10,100,1000] [--frames K] [--backend B] [--width W --height H]
//                      [--save DIR]   (DIR/scale_<N>_<evaluation>.png, to compare the two)
//                      [--only straight|templates]
// "frame cpu" is the process's CPU time over one frame (llvmpipe's threads included), which
// a loaded machine disturbs far less than the wall time.
#include <algorithm>
#include <chrono>
#include <ctime>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "render/image_io.h"
#include "render/renderer.h"
#include "scene/camera.h"
#include "scene/demo_scene.h"
#include "scene/flatten.h"
#include "scene/graph.h"
#include "scale_scene.h"

namespace {

using Clock = std::chrono::steady_clock;
using dfm::codegen::SceneEvaluation;
using dfm::scene::NodeKind;

double ms_since(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}


double cpu_ms_now() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return double(ts.tv_sec) * 1e3 + double(ts.tv_nsec) * 1e-6;
}

struct Figures {
  double set_scene_ms = 0, compile_ms = 0, first_frame_ms = 0, median_ms = 0, edit_ms = 0;
  double cpu_ms = 0;  // process CPU time of a frame (all llvmpipe threads): steadier under load
  bool ok = false;
};

Figures measure(dfm::render::Renderer& r, dfm::scene::SceneGraph g, SceneEvaluation evaluation,
                int frames, int width, int height, const std::string& save) {
  Figures f;
  dfm::codegen::GeneratorOptions options = r.generator_options();
  options.evaluation = evaluation;
  auto t = Clock::now();
  const dfm::scene::FlatScene flat = dfm::scene::flatten_scene(g);
  if (dfm::scene::Status failed = r.set_scene(flat, options); !failed.ok()) {
    std::printf("    set_scene failed: %.200s\n", failed.message().c_str());
    return f;
  }
  f.set_scene_ms = ms_since(t);
  f.compile_ms = r.last_compile_ms();
  const dfm::scene::Camera camera = dfm::scene::demo_camera();
  dfm::render::Frame frame;
  t = Clock::now();
  if (dfm::scene::Status failed = r.render(camera, g.render_settings(), width, height, &frame);
      !failed.ok()) {
    std::printf("    render failed: %s\n", failed.message().c_str());
    return f;
  }
  f.first_frame_ms = ms_since(t);
  std::vector<double> times, cpu;
  for (int i = 0; i < frames; ++i) {
    const double c0 = cpu_ms_now();
    (void)r.render(camera, g.render_settings(), width, height, &frame);
    cpu.push_back(cpu_ms_now() - c0);
    times.push_back(frame.render_ms);
  }
  std::sort(times.begin(), times.end());
  std::sort(cpu.begin(), cpu.end());
  f.median_ms = times[times.size() / 2];
  f.cpu_ms = cpu[cpu.size() / 2];
  if (!save.empty()) {
    dfm::render::Image image;
    image.width = frame.width;
    image.height = frame.height;
    image.channels = 4;
    image.pixels = frame.rgba;
    if (dfm::scene::Status failed = dfm::render::write_png(save, image); !failed.ok()) {
      std::printf("    %s\n", failed.message().c_str());
    }
  }
  // A topology edit: one more sphere under its own transform (a shape already present),
  // flattened and handed to the renderer.
  auto s = g.add_node({NodeKind::kSphere, dfm::scene::kNoNode, -1, "", {{"radius", {0.2f}}}, {}});
  if (s.ok()) s = g.add_node({NodeKind::kRigidTransform, dfm::scene::kNoNode, -1, "",
                              {{"translation", {0.0f, 2.0f, 0.0f}}}, {s.value()}});
  if (s.ok()) {
    t = Clock::now();
    const dfm::scene::FlatScene edited = dfm::scene::flatten_scene(g);
    (void)r.set_scene(edited, options);
    (void)r.render(camera, g.render_settings(), 1, 1, &frame);  // includes any lazy compile
    f.edit_ms = ms_since(t);
  }
  f.ok = true;
  return f;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<int> sizes = {1, 10, 30, 100, 1000};
  int frames = 5, width = 640, height = 480;
  std::string backend = "auto", save_dir, only;  // only: "straight" or "templates"
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> const char* { return i + 1 < argc ? argv[++i] : ""; };
    if (a == "--sizes") {
      sizes.clear();
      std::string list = next();
      for (size_t p = 0; p < list.size();) {
        sizes.push_back(std::atoi(list.c_str() + p));
        p = list.find(',', p);
        if (p == std::string::npos) break;
        ++p;
      }
    } else if (a == "--frames") {
      frames = std::max(1, std::atoi(next()));
    } else if (a == "--backend") {
      backend = next();
    } else if (a == "--save") {
      save_dir = next();
    } else if (a == "--only") {
      only = next();
    } else if (a == "--width") {
      width = std::atoi(next());
    } else if (a == "--height") {
      height = std::atoi(next());
    } else {
      std::fprintf(stderr, "usage: render_scale_bench [--sizes 1,10,100] [--frames K] [--backend B] [--width W --height H] [--save DIR] [--only straight|templates]\n");
      return 2;
    }
  }
  const auto kind = dfm::render::parse_backend_kind(backend);
  if (!kind) {
    std::fprintf(stderr, "render_scale_bench: unknown backend %s\n", backend.c_str());
    return 2;
  }
  dfm::scene::Result<std::unique_ptr<dfm::render::Renderer>> created =
      dfm::render::Renderer::create(*kind);
  if (!created.ok()) {
    std::fprintf(stderr, "render_scale_bench: %s\n", created.status().message().c_str());
    return 1;
  }
  const std::unique_ptr<dfm::render::Renderer>& r = created.value();
  std::printf("backend %s (%s), %dx%d, median of %d frames\n", r->context_info().backend.c_str(),
              r->context_info().gl_renderer.c_str(), width, height, frames);
  std::printf("%7s %6s %-13s %10s %10s %12s %10s %10s %12s\n", "N", "instr", "evaluation", "set_scene", "compile",
              "first frame", "frame", "frame cpu", "topo edit");
  for (int n : sizes) {
    const dfm::scene::SceneGraph g = dfm::bench::scale_scene(n);
    const size_t instructions = dfm::scene::flatten_scene(g).program.code.size();
    for (SceneEvaluation e : {SceneEvaluation::kStraightLine, SceneEvaluation::kTemplates}) {
      // The straight-line program of a large scene takes minutes to compile on llvmpipe.
      if (e == SceneEvaluation::kStraightLine && n > 120) continue;
      if (!only.empty() && only != (e == SceneEvaluation::kStraightLine ? "straight" : "templates")) continue;
      const std::string save = save_dir.empty() ? "" : save_dir + "/scale_" + std::to_string(n) +
                                   (e == SceneEvaluation::kStraightLine ? "_straight.png" : "_templates.png");
      const Figures f = measure(*r, g, e, frames, width, height, save);
      if (!f.ok) continue;
      std::printf("%7d %6zu %-13s %8.1fms %8.1fms %10.1fms %8.1fms %8.1fms %10.1fms\n", n, instructions,
                  e == SceneEvaluation::kStraightLine ? "straight-line" : "templates", f.set_scene_ms,
                  f.compile_ms, f.first_frame_ms, f.median_ms, f.cpu_ms, f.edit_ms);
      std::fflush(stdout);
    }
  }
  return 0;
}
