// A lab for the frame code of large scenes (issue 17): renders the scale scene of N
// objects (bench/render_scale_bench's) with the program dfm generates, or with a fragment
// shader read from a file in its place, and prints the median wall and process-CPU time
// of a frame. Writes the generated shader with --dump FILE, so a variant can be made by
// hand and timed against it in one process.
//
//   frame_lab N [--evaluation straight|templates] [--dump FILE] [--frag FILE ...]
//             [--frames K] [--save PREFIX] [--work] [--bench-view]
//
// --bench-view: scale_bench's scene and fixed view (the targets) instead of the
// demo camera's view of render_scale_bench's scene.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "render/image_io.h"
#include "render/renderer.h"
#include "scene/camera.h"
#include "scene/demo_scene.h"
#include "scene/flatten.h"
#include "scene/graph.h"
#include "scene/serialization.h"
#include "scale_scene.h"


namespace {

double cpu_ms_now() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return double(ts.tv_sec) * 1e3 + double(ts.tv_nsec) * 1e-6;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: frame_lab N [--evaluation straight|templates] [--dump FILE] [--frag FILE ...] [--frames K] [--save PREFIX]\n");
    return 2;
  }
  const int n = std::atoi(argv[1]);
  std::string evaluation = "templates", dump, save;
  std::vector<std::string> frags;
  int frames = 3;
  bool bench_view = false;
  dfm::render::ViewOptions view;  // --work: the work image (steps per pixel)
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string { return i + 1 < argc ? argv[++i] : ""; };
    if (a == "--evaluation") evaluation = next();
    else if (a == "--dump") dump = next();
    else if (a == "--frag") frags.push_back(next());
    else if (a == "--frames") frames = std::max(1, std::atoi(next().c_str()));
    else if (a == "--save") save = next();
    else if (a == "--bench-view") bench_view = true;
    else if (a == "--work") view.mode = dfm::render::ViewMode::kWorkImage;
  }
  auto created = dfm::render::Renderer::create(dfm::render::BackendKind::kAuto);
  if (!created.ok()) {
    std::fprintf(stderr, "%s\n", created.status().message().c_str());
    return 1;
  }
  dfm::render::Renderer& r = *created.value();
  dfm::scene::SceneGraph g;
  if (bench_view) {
    auto parsed = dfm::scene::parse_scene_json(dfm::bench::make_grid_scene(n).json);
    if (!parsed.ok()) {
      std::fprintf(stderr, "grid scene: %s\n", parsed.status().message().c_str());
      return 1;
    }
    g = std::move(parsed.value());
  } else {
    g = dfm::bench::scale_scene(n);
  }
  const dfm::scene::FlatScene flat = dfm::scene::flatten_scene(g);
  dfm::codegen::GeneratorOptions options = r.generator_options();
  options.evaluation = evaluation == "straight" ? dfm::codegen::SceneEvaluation::kStraightLine
                                                 : dfm::codegen::SceneEvaluation::kTemplates;
  if (auto s = r.set_scene(flat, options); !s.ok()) {
    std::fprintf(stderr, "set_scene: %s\n", s.message().c_str());
    return 1;
  }
  if (!dump.empty()) std::ofstream(dump) << r.raymarch_fragment_source();
  const std::string generated = r.raymarch_fragment_source();
  std::vector<std::pair<std::string, std::string>> variants = {{"generated", generated}};
  for (const std::string& f : frags) {
    std::stringstream text;
    text << std::ifstream(f).rdbuf();
    variants.push_back({f, text.str()});
  }
  const dfm::scene::Camera camera =
      bench_view ? dfm::bench::grid_scene_camera() : dfm::scene::demo_camera();
  // Alternate the variants, so a change in the machine's load hits all alike.
  std::vector<std::vector<double>> wall(variants.size()), cpu(variants.size());
  for (int round = 0; round <= frames; ++round) {
    for (size_t v = 0; v < variants.size(); ++v) {
      if (auto s = r.set_raymarch_fragment(variants[v].second); !s.ok()) {
        std::fprintf(stderr, "%s: %s\n", variants[v].first.c_str(), s.message().c_str());
        return 1;
      }
      dfm::render::Frame frame;
      const double j0 = cpu_ms_now();
      (void)r.render(camera, g.render_settings(), 16, 16, &frame);  // compile at first draw
      if (round == 0) {
        std::printf("%-40s link %6.1f ms, first 16x16 draw (the driver's code generation) %6.1f ms cpu\n",
                    variants[v].first.c_str(), r.last_compile_ms(), cpu_ms_now() - j0);
      }
      const double c0 = cpu_ms_now();
      if (auto s = r.render(camera, g.render_settings(), 640, 480, &frame, nullptr, view); !s.ok()) {
        std::fprintf(stderr, "render: %s\n", s.message().c_str());
        return 1;
      }
      if (round == 0) {
        if (!save.empty()) {
          dfm::render::Image image;
          image.width = frame.width;
          image.height = frame.height;
          image.channels = 4;
          image.pixels = frame.rgba;
          (void)dfm::render::write_png(save + std::to_string(v) + ".png", image);
        }
        continue;  // warm-up
      }
      cpu[v].push_back(cpu_ms_now() - c0);
      wall[v].push_back(frame.render_ms);
    }
  }
  for (size_t v = 0; v < variants.size(); ++v) {
    std::sort(wall[v].begin(), wall[v].end());
    std::sort(cpu[v].begin(), cpu[v].end());
    std::printf("%-40s wall %8.1f ms  cpu %8.1f ms (least %8.1f ms)\n", variants[v].first.c_str(),
                wall[v][wall[v].size() / 2], cpu[v][cpu[v].size() / 2], cpu[v].front());
  }
  return 0;
}
