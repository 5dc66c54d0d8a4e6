// dfm-render: renders one frame of a scene file (or the built-in demo scene) to a PNG,
// without a server (DESIGN.md "Contracts").
#include <chrono>
#include <cctype>
#include <cmath>
#include <cstring>
#include <vector>
#include <locale>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

#include "render/image_io.h"
#include "render/renderer.h"
#include "render/view_renderer.h"
#include "scene/demo_scene.h"
#include "scene/flatten.h"
#include "scene/serialization.h"

namespace {

void usage(FILE* out) {
  std::fprintf(out,
               "usage: dfm-render [SCENE.json] -o OUT.png|OUT.jpg [--width W] [--height H]\n"
               "                  [--backend auto|egl|egl-device|egl-surfaceless|osmesa]\n"
               "                  [--camera EX,EY,EZ,TX,TY,TZ[,FOV]] [--overlays] [--select NAME]\n"
               "                  [--view-mode shaded|work|shadows] [--supersample 1|2]\n"
               "Renders one frame, drawn as a viewer of dfm-server gets it (render::ViewRenderer).\n"
               "Without SCENE.json, renders the built-in demo scene (the five primitives of\n"
               "Fig. 3.4 on a ground plane). Without --overlays the frame is a clean still.\n"
               "  -o, --output FILE  image to write (required): PNG, or JPEG for .jpg/.jpeg\n"
               "  --width W          image width in pixels (default 640)\n"
               "  --height H         image height in pixels (default 480)\n"
               "  --backend B        GL backend (default auto: EGL device, EGL surfaceless, OSMesa)\n"
               "  --camera ...       eye and target (and vertical field of view in degrees)\n"
               "  --overlays         draw the viewer's ground grid and orientation axes\n"
               "  --select NAME      outline the node of this name as the selection (§5.6)\n"
               "  --view-mode M      shaded (default), work (sphere-tracing steps), shadows (AO)\n"
               "  --supersample N    2: 2x2 supersampled anti-aliasing (default 1)\n"
               "  -h, --help         this text\n");
}

bool parse_int(const char* text, int* out) {
  char* end = nullptr;
  const long v = std::strtol(text, &end, 10);
  if (!*text || *end || v < 1 || v > 8192) return false;
  *out = int(v);
  return true;
}

bool parse_camera(const std::string& text, dfm::scene::Camera* camera) {
  std::istringstream in(text);
  in.imbue(std::locale::classic());
  float v[7];
  int n = 0;
  for (std::string part; n < 7 && std::getline(in, part, ',');) {
    std::istringstream p(part);
    p.imbue(std::locale::classic());
    if (!(p >> v[n]) || !std::isfinite(v[n])) return false;
    ++n;
  }
  if (n != 6 && n != 7) return false;
  camera->eye = {v[0], v[1], v[2]};
  camera->target = {v[3], v[4], v[5]};
  if (n == 7) {
    if (v[6] <= 1.0f || v[6] >= 179.0f) return false;
    camera->fov_y_degrees = v[6];
  }
  return true;
}

bool ends_with(const std::string& s, const char* suffix) {
  const size_t n = std::strlen(suffix);
  if (s.size() < n) return false;
  for (size_t i = 0; i < n; ++i)
    if (std::tolower(static_cast<unsigned char>(s[s.size() - n + i])) != suffix[i]) return false;
  return true;
}

// PNG, or JPEG (quality 92) when the name ends in .jpg or .jpeg.
dfm::scene::Status write_image(const std::string& path, const dfm::render::Image& image) {
  if (!ends_with(path, ".jpg") && !ends_with(path, ".jpeg")) return dfm::render::write_png(path, image);
  const dfm::scene::Result<std::vector<uint8_t>> jpeg = dfm::render::encode_jpeg(image, 92);
  if (!jpeg.ok()) return jpeg.status();
  std::ofstream f(path, std::ios::binary);
  f.write(reinterpret_cast<const char*>(jpeg.value().data()), std::streamsize(jpeg.value().size()));
  if (!f) return dfm::scene::Status::precondition("could not write " + path);
  return {};
}

}  // namespace

int main(int argc, char** argv) {
  std::string scene_path, output;
  int width = 640, height = 480;
  dfm::render::BackendKind backend = dfm::render::BackendKind::kAuto;
  dfm::scene::Camera camera = dfm::scene::demo_camera();
  bool overlays = false;
  std::string select;
  dfm::render::ViewMode view_mode = dfm::render::ViewMode::kShaded;
  int supersample = 1;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](const char* flag) -> const char* {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "dfm-render: %s needs a value\n", flag);
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "-h" || a == "--help") {
      usage(stdout);
      return 0;
    } else if (a == "-o" || a == "--output") {
      output = value("-o");
    } else if (a == "--width") {
      if (!parse_int(value("--width"), &width)) {
        std::fprintf(stderr, "dfm-render: --width must be an integer in [1, 8192]\n");
        return 2;
      }
    } else if (a == "--height") {
      if (!parse_int(value("--height"), &height)) {
        std::fprintf(stderr, "dfm-render: --height must be an integer in [1, 8192]\n");
        return 2;
      }
    } else if (a == "--backend") {
      auto kind = dfm::render::parse_backend_kind(value("--backend"));
      if (!kind) {
        std::fprintf(stderr, "dfm-render: unknown backend '%s'\n", argv[i]);
        return 2;
      }
      backend = *kind;
    } else if (a == "--camera") {
      if (!parse_camera(value("--camera"), &camera)) {
        std::fprintf(stderr, "dfm-render: --camera takes EX,EY,EZ,TX,TY,TZ[,FOV] (FOV in (1, 179))\n");
        return 2;
      }
    } else if (a == "--overlays") {
      overlays = true;
    } else if (a == "--select") {
      select = value("--select");
    } else if (a == "--view-mode") {
      const std::string m = value("--view-mode");
      if (m == "shaded") {
        view_mode = dfm::render::ViewMode::kShaded;
      } else if (m == "work") {
        view_mode = dfm::render::ViewMode::kWorkImage;
      } else if (m == "shadows") {
        view_mode = dfm::render::ViewMode::kShadowsAndAo;
      } else {
        std::fprintf(stderr, "dfm-render: --view-mode takes shaded, work or shadows\n");
        return 2;
      }
    } else if (a == "--supersample") {
      const std::string n = value("--supersample");
      if (n != "1" && n != "2") {
        std::fprintf(stderr, "dfm-render: --supersample takes 1 or 2\n");
        return 2;
      }
      supersample = n == "2" ? 2 : 1;
    } else if (!a.empty() && a[0] == '-') {
      std::fprintf(stderr, "dfm-render: unknown option %s\n", a.c_str());
      usage(stderr);
      return 2;
    } else if (scene_path.empty()) {
      scene_path = a;
    } else {
      std::fprintf(stderr, "dfm-render: more than one scene file given\n");
      return 2;
    }
  }
  if (output.empty()) {
    std::fprintf(stderr, "dfm-render: -o OUT.png is required\n");
    usage(stderr);
    return 2;
  }

  dfm::scene::SceneGraph scene = dfm::scene::make_demo_scene();
  if (!scene_path.empty()) {
    std::ifstream f(scene_path, std::ios::binary);
    if (!f) {
      std::fprintf(stderr, "dfm-render: cannot open %s\n", scene_path.c_str());
      return 1;
    }
    std::stringstream text;
    text << f.rdbuf();
    dfm::scene::SceneGraph loaded;
    dfm::scene::Status s = dfm::scene::load_scene_json(text.str(), &loaded);
    if (!s.ok()) {
      std::fprintf(stderr, "dfm-render: %s: %s\n", scene_path.c_str(), s.message().c_str());
      return 1;
    }
    scene = std::move(loaded);
  }

  uint32_t selected = 0;
  if (!select.empty()) {
    for (const auto& [id, node] : scene.nodes()) {
      if (node.name == select) selected = id;
    }
    if (!selected) {
      std::fprintf(stderr, "dfm-render: no node named '%s' in the scene\n", select.c_str());
      return 1;
    }
  }

  dfm::scene::Result<std::unique_ptr<dfm::render::Renderer>> created =
      dfm::render::Renderer::create(backend);
  if (!created.ok()) {
    std::fprintf(stderr, "dfm-render: %s\n", created.status().message().c_str());
    return 1;
  }
  const std::unique_ptr<dfm::render::Renderer>& renderer = created.value();
  const auto& info = renderer->context_info();
  std::fprintf(stderr, "dfm-render: backend %s, GL_RENDERER \"%s\"%s\n", info.backend.c_str(),
               info.gl_renderer.c_str(), info.software ? " (software rendering)" : "");
  auto flat = std::make_shared<const dfm::scene::FlatScene>(dfm::scene::flatten_scene(scene));
  // One frame of fixed parameters: the specialization with folded constants is fastest
  // for small scenes; large ones use the data-driven program (its compile time does not
  // grow with the scene), as the server does.
  dfm::codegen::GeneratorOptions options = renderer->generator_options();
  options.param_access = dfm::codegen::ParamAccess::kLiterals;
  if (dfm::scene::Status compiled = renderer->set_scene(*flat, options); !compiled.ok()) {
    std::fprintf(stderr, "dfm-render: the scene's shader does not compile:\n%s\n",
                 compiled.message().c_str());
    return 1;
  }
  dfm::render::ViewRenderer view(*renderer);
  view.set_scene(std::make_shared<const dfm::scene::SceneGraph>(scene), flat,
                 scene.render_settings(), 1);
  dfm::render::ViewRequest request;
  request.width = width;
  request.height = height;
  dfm::render::ViewCell cell;
  cell.width = width;
  cell.height = height;
  cell.camera = camera;
  cell.mode = view_mode;
  request.cells = {cell};
  request.overlays.grid = overlays;
  request.overlays.axes = overlays;
  request.selected = selected;
  request.supersample = supersample;
  dfm::render::ViewImage frame;
  if (dfm::scene::Status drawn = view.render(request, &frame); !drawn.ok()) {
    std::fprintf(stderr, "dfm-render: %s\n", drawn.message().c_str());
    return 1;
  }
  dfm::render::Image image{frame.width, frame.height, 4, frame.rgba};
  if (dfm::scene::Status written = write_image(output, image); !written.ok()) {
    std::fprintf(stderr, "dfm-render: %s\n", written.message().c_str());
    return 1;
  }
  std::fprintf(stderr, "dfm-render: %dx%d in %.1f ms (shader compile %.1f ms)\n", width, height,
               frame.render_ms, renderer->last_compile_ms());
  std::printf("%s\n", output.c_str());
  return 0;
}
