// Frame-time benchmark of the demo scene (issue "Foundation", figures for the closing
// note): generated shader versus the same scene written by hand, at 640x480 and
// 1280x720, median of N frames each, plus shader compile times and the CPU evaluator's
// throughput. Prints numbers; asserts nothing.
//
//   build/bench/frame_bench [--frames N] [--backend B] [--hand FILE] [--dump]
// --hand times another hand-written scene function; --dump prints the generated one.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "codegen/shader_generator.h"
#include "render/renderer.h"
#include "scene/demo_scene.h"
#include "scene/flatten.h"
#include "sdf/evaluator.h"

namespace {

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : (v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]));
}

std::string read_file(const char* path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

}  // namespace

int main(int argc, char** argv) {
  int frames = 21;
  std::string hand_path = DFM_BENCH_HANDWRITTEN;
  bool dump = false;
  dfm::render::BackendKind backend = dfm::render::BackendKind::kAuto;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--frames" && i + 1 < argc) frames = std::max(1, std::atoi(argv[++i]));
    else if (a == "--hand" && i + 1 < argc) hand_path = argv[++i];
    else if (a == "--dump") dump = true;
    else if (a == "--backend" && i + 1 < argc) {
      auto k = dfm::render::parse_backend_kind(argv[++i]);
      if (!k) { std::fprintf(stderr, "unknown backend\n"); return 2; }
      backend = *k;
    } else { std::fprintf(stderr, "usage: frame_bench [--frames N] [--backend B]\n"); return 2; }
  }
  std::string error, log;
  auto renderer = dfm::render::Renderer::create(backend, &error);
  if (!renderer) { std::fprintf(stderr, "%s\n", error.c_str()); return 1; }
  const auto& info = renderer->context_info();
  std::printf("backend %s | GL_RENDERER %s | GL_VERSION %s | %u hardware threads\n",
              info.backend.c_str(), info.gl_renderer.c_str(), info.gl_version.c_str(),
              std::thread::hardware_concurrency());

  const dfm::scene::SceneGraph scene = dfm::scene::make_demo_scene();
  const dfm::scene::FlatScene flat = dfm::scene::flatten_scene(scene);
  const dfm::scene::RenderSettings settings = scene.render_settings();
  const dfm::scene::Camera camera = dfm::scene::demo_camera();

  const auto gen = dfm::codegen::generate_shader(flat, dfm::codegen::ShaderVariant::kRaymarch,
                                                 renderer->generator_options());
  if (dump) {
    std::printf("%s\n", dfm::codegen::generate_scene_function(flat, renderer->generator_options()).c_str());
    for (size_t i = 0; i < flat.program.params.size(); ++i) {
      const glm::vec4 v = flat.program.params[i];
      std::printf("P %zu %.9g %.9g %.9g %.9g\n", i, v.x, v.y, v.z, v.w);
    }
    return 0;
  }
  const std::string hand_function = read_file(hand_path.c_str());
  if (hand_function.empty()) { std::fprintf(stderr, "cannot read %s\n", hand_path.c_str()); return 1; }
  const dfm::render::ProgramSources generated{gen.vertex_source, gen.fragment_source, "", gen.param_slots};
  const dfm::render::ProgramSources hand{
      gen.vertex_source,
      dfm::codegen::assemble_fragment_shader(hand_function, gen.param_slots, gen.light_count,
                                             dfm::codegen::ShaderVariant::kRaymarch),
      "", gen.param_slots};

  struct Size { int w, h; };
  for (Size size : {Size{640, 480}, Size{1280, 720}}) {
    std::vector<double> t_gen, t_hand;
    double compile_gen = 0, compile_hand = 0;
    // Alternate programs frame by frame so drift (thermal, other load) hits both alike;
    // switching programs costs a recompile-free UseProgram only... but our renderer
    // keeps one program, so run interleaved blocks of 3 frames instead.
    for (int round = 0; round < (frames + 2) / 3; ++round) {
      for (int which = 0; which < 2; ++which) {
        if (!renderer->set_programs(which == 0 ? generated : hand, &log) ||
            !renderer->upload_parameters(flat.program.params, &log)) {
          std::fprintf(stderr, "compile failed:\n%s\n", log.c_str());
          return 1;
        }
        (which == 0 ? compile_gen : compile_hand) = std::max(which == 0 ? compile_gen : compile_hand,
                                                            renderer->last_compile_ms());
        dfm::render::Frame frame;
        // The first frame after a link pays the driver's lazy code generation; not timed.
        renderer->render(camera, settings, size.w, size.h, &frame, &error);
        for (int k = 0; k < 3; ++k) {
          if (!renderer->render(camera, settings, size.w, size.h, &frame, &error)) {
            std::fprintf(stderr, "%s\n", error.c_str());
            return 1;
          }
          (which == 0 ? t_gen : t_hand).push_back(frame.render_ms);
        }
      }
    }
    const double mg = median(t_gen), mh = median(t_hand);
    std::printf("%4dx%-4d generated  median %8.2f ms (%5.1f fps) over %zu frames | compile+link %.1f ms\n",
                size.w, size.h, mg, 1000.0 / mg, t_gen.size(), compile_gen);
    std::printf("%4dx%-4d hand-written median %8.2f ms (%5.1f fps) over %zu frames | compile+link %.1f ms\n",
                size.w, size.h, mh, 1000.0 / mh, t_hand.size(), compile_hand);
    std::printf("%4dx%-4d ratio generated / hand-written = %.3f\n", size.w, size.h, mg / mh);
  }

  // CPU evaluator throughput on the demo scene, all hardware threads and one.
  const size_t n = 2'000'000;
  std::vector<glm::vec3> points(n);
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> u(-5, 5);
  for (auto& p : points) p = glm::vec3(u(rng), u(rng) * 0.5f + 1.5f, u(rng));
  std::vector<float> d(n);
  std::vector<uint32_t> ids(n);
  for (unsigned threads : {0u, 1u}) {
    std::vector<double> rates;
    for (int r = 0; r < 5; ++r) {
      const auto start = std::chrono::steady_clock::now();
      dfm::sdf::evaluate_distances(flat.program, points.data(), n, d.data(), ids.data(), threads);
      const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      rates.push_back(double(n) / s);
    }
    std::printf("CPU evaluator, demo scene, %s: median %.2f M points/s\n",
                threads == 0 ? "all threads" : "1 thread", median(rates) / 1e6);
  }
  return 0;
}
