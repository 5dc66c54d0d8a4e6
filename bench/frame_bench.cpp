// Frame-time benchmark of the demo scene (issue "Foundation", figures for the closing
// note): generated shader versus the same scene written by hand, at 640x480 and
// 1280x720, median of N frames each, plus shader compile times and the CPU evaluator's
// throughput. Prints numbers; asserts nothing.
//
//   build/bench/frame_bench [--frames N] [--backend B] [--hand FILE] [--dump]
// --hand times another hand-written scene function; --dump prints the generated one.
// Compile times are the slowest link seen; drivers that compile lazily (llvmpipe) pay
// the rest at the first draw, reported as "first frame". Run with
// MESA_SHADER_CACHE_DISABLE=true for cold figures: Mesa caches compiled shaders on disk.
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
#include "render/view_renderer.h"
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
  dfm::scene::Result<std::unique_ptr<dfm::render::Renderer>> created =
      dfm::render::Renderer::create(backend);
  if (!created.ok()) { std::fprintf(stderr, "%s\n", created.status().message().c_str()); return 1; }
  const std::unique_ptr<dfm::render::Renderer>& renderer = created.value();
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
  dfm::codegen::GeneratorOptions literal_options = renderer->generator_options();
  literal_options.param_access = dfm::codegen::ParamAccess::kLiterals;
  const auto lit = dfm::codegen::generate_shader(flat, dfm::codegen::ShaderVariant::kRaymarch, literal_options);
  const dfm::render::ProgramSources specialized{lit.vertex_source, lit.fragment_source, "", lit.param_slots};
  const dfm::render::ProgramSources hand{
      gen.vertex_source,
      dfm::codegen::assemble_fragment_shader(hand_function, gen.param_slots, gen.light_count,
                                             dfm::codegen::ShaderVariant::kRaymarch,
                                             renderer->generator_options().table_access),
      "", gen.param_slots};

  struct Size { int w, h; };
  for (Size size : {Size{640, 480}, Size{1280, 720}}) {
    std::vector<double> times[3];
    double compile[3] = {0, 0, 0}, first_frame[3] = {0, 0, 0};
    const dfm::render::ProgramSources* programs[3] = {&generated, &hand, &specialized};
    const char* names[3] = {"generated   ", "hand-written", "specialized "};
    // Interleave the programs in rounds of 3 frames so drift (other load on the machine)
    // hits all of them alike; the renderer holds one program, so each round relinks
    // (the driver's shader cache makes that cheap) and its first, untimed frame pays
    // the driver's lazy code generation.
    for (int round = 0; round < (frames + 2) / 3; ++round) {
      for (int which = 0; which < 3; ++which) {
        dfm::scene::Status failed = renderer->set_programs(*programs[which]);
        if (failed.ok()) failed = renderer->upload_parameters(flat);
        if (!failed.ok()) {
          std::fprintf(stderr, "compile failed:\n%s\n", failed.message().c_str());
          return 1;
        }
        compile[which] = std::max(compile[which], renderer->last_compile_ms());
        dfm::render::Frame frame;
        // The first frame after a link pays the driver's lazy code generation; not timed.
        (void)renderer->render(camera, settings, size.w, size.h, &frame);
        first_frame[which] = std::max(first_frame[which], frame.render_ms);
        for (int k = 0; k < 3; ++k) {
          if (dfm::scene::Status failed = renderer->render(camera, settings, size.w, size.h, &frame);
              !failed.ok()) {
            std::fprintf(stderr, "%s\n", failed.message().c_str());
            return 1;
          }
          times[which].push_back(frame.render_ms);
        }
      }
    }
    for (int which = 0; which < 3; ++which) {
      const double m = median(times[which]);
      std::printf("%4dx%-4d %s median %8.2f ms (%5.1f fps) over %zu frames | compile+link %.1f ms,"
                  " first frame %.1f ms\n",
                  size.w, size.h, names[which], m, 1000.0 / m, times[which].size(), compile[which],
                  first_frame[which]);
    }
    std::printf("%4dx%-4d ratio generated / hand-written = %.3f; specialized / hand-written = %.3f\n",
                size.w, size.h, median(times[0]) / median(times[1]), median(times[2]) / median(times[1]));
  }

  // The frame as a viewer gets it (render::ViewRenderer, as dfm-server draws it): the
  // generated program with the ground grid, axes and the selection outline of the sphere,
  // against the bare ray-marched frame. Wall time includes overlays, outline and readback.
  {
    dfm::scene::Status failed = renderer->set_programs(generated);
    if (failed.ok()) failed = renderer->upload_parameters(flat);
    if (!failed.ok()) {
      std::fprintf(stderr, "compile failed:\n%s\n", failed.message().c_str());
      return 1;
    }
    dfm::render::ViewRenderer view(*renderer);
    auto shared_flat = std::make_shared<const dfm::scene::FlatScene>(flat);
    view.set_scene(std::make_shared<const dfm::scene::SceneGraph>(scene), shared_flat, settings, 1);
    uint32_t sphere = 0;
    for (const auto& [id, node] : scene.nodes()) {
      if (node.name == "Sphere") sphere = id;
    }
    for (bool decorated : {false, true}) {
      dfm::render::ViewRequest request;
      request.width = 640;
      request.height = 480;
      dfm::render::ViewCell cell;
      cell.width = 640;
      cell.height = 480;
      cell.camera = camera;
      request.cells = {cell};
      request.overlays.grid = request.overlays.axes = decorated;
      request.selected = decorated ? sphere : 0;
      std::vector<double> wall, marched;
      dfm::render::ViewImage image;
      for (int k = 0; k < frames + 1; ++k) {
        const auto start = std::chrono::steady_clock::now();
        if (dfm::scene::Status failed = view.render(request, &image); !failed.ok()) {
          std::fprintf(stderr, "%s\n", failed.message().c_str());
          return 1;
        }
        if (k == 0) continue;  // lazy code generation of the overlay and outline programs
        wall.push_back(std::chrono::duration<double, std::milli>(
            std::chrono::steady_clock::now() - start).count());
        marched.push_back(image.render_ms);
      }
      std::printf(" 640x480  ViewRenderer, %s: median wall %.2f ms, of which ray marching %.2f ms\n",
                  decorated ? "grid, axes and outline" : "clean still           ",
                  median(wall), median(marched));
    }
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
