// The frame code against a minimal hand-written tracer (issue 17, "The frame code"): one
// four-object scene, the same settings, one process and one EGL context. Times
//  (a) the reference tracer's shader (bench/reference_raymarch.cpp) and
//  (b) dfm's Renderer as the server uses it (set_scene with renderer.generator_options(),
//      render() with the scene's settings; render_ms, the ray-marching pass to glFinish),
// interleaved over several alternations at 640x480 and 1280x720, and prints the medians
// and their ratio. It also prints how many times dfm_scene is called in the generated
// source (Mesa inlines every call site, so compile time grows with sites times scene
// size), compile+first-frame times (cold with MESA_SHADER_CACHE_DISABLE=true), and writes
// both 640x480 images as PNG with their mean absolute difference, and dfm's fragment shader
// as frame_code_dfm.frag. Asserts nothing.
//
//   build/bench/frame_code_bench [--alternations N] [--frames K] [--out DIR]
//                                [--literals] [--frame FILE] [--reference FILE] [--sites]
//                                [--640] [--compare DIR]
//                                [--backend egl|egl-device|egl-surfaceless]
// --literals also times dfm's program with parameters as literals (ParamAccess::kLiterals),
//   which separates the cost of the per-pixel parameter copy from the frame code's.
// --frame FILE assembles dfm's program with FILE in place of shaders/raymarch.frag (to try
//   frame code without rebuilding). --sites prints the call-site count and stops.
// --640 skips 1280x720.
// --reference FILE times FILE as the reference's fragment shader (same uniforms), to take
//   the reference apart the same way.
// --compare DIR holds dfm's images (all three view modes, written to --out as
//   frame_code_dfm*.png) against those of an earlier run in DIR, pixel by pixel.
//
// The scene (../shared/bench/README.md): sphere r = 0.8 at (-1.2, 0, 0), box of half-extent
// 0.6 at (1.2, 0, 0), torus 0.7 / 0.2 about y at (0, 0, -1.5), ground y = -1, one light toward
// (2, 4, 3) far away with a soft shadow (k = 8, 64 steps), AO of 5 samples (step 0.1, k1 3,
// k2 1), 128 steps, epsilon 1e-4, far 50, central differences of spacing 1e-3 (normal_h
// 2e-3), camera at (0, 1.5, 5) looking at the origin with the reference's vertical field of
// view (reference_raymarch.cpp explains the camera). The images differ in shading by
// design (dfm has colours, Blinn-Phong, gamma, a background gradient and haze). The bench
// also prints how many pixels are hit in one and missed in the other: 0.02% (rays near
// silhouettes and at the far distance). It was 2.5%, a band at the horizon where 128 steps
// did not reach the ground, before dfm stepped to planes along the ray
// (shaders/raymarch.frag); the reference still shades such a ray where it stopped.
#include <EGL/egl.h>
#include <GL/glcorearb.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "codegen/shader_generator.h"
#include "render/image_io.h"
#include "render/renderer.h"
#include "scene/camera.h"
#include "scene/flatten.h"
#include "scene/graph.h"

namespace dfm::bench {  // bench/reference_raymarch.cpp
void reference_camera(float eye[3], float target[3], float* tan_half_fov);
const char* reference_vertex_shader();
std::string reference_fragment_shader(bool adapted);
}  // namespace dfm::bench

namespace {

using Clock = std::chrono::steady_clock;
using dfm::scene::NodeKind;

double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  if (v.empty()) return 0.0;
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

// The bench scene is fixed data: a refused edit is a programmer error.
dfm::scene::NodeId must(dfm::scene::Result<dfm::scene::NodeId> r) {
  if (!r.ok()) {
    std::fprintf(stderr, "frame_code_bench: %s\n", r.status().message().c_str());
    std::exit(1);
  }
  return r.value();
}

// A primitive under a rigid_transform that only translates (as a client places objects).
void placed(dfm::scene::SceneGraph& g, NodeKind kind, dfm::scene::ParamList params, glm::vec3 at) {
  const dfm::scene::NodeId prim =
      must(g.add_node({kind, dfm::scene::kNoNode, -1, "", std::move(params), {}}));
  must(g.add_node({NodeKind::kRigidTransform,
                   dfm::scene::kNoNode,
                   -1,
                   "",
                   {{"translation", {at.x, at.y, at.z}}, {"rotation", {0, 0, 0, 1}}},
                   {prim}}));
}

dfm::scene::SceneGraph make_scene() {
  dfm::scene::SceneGraph g;
  must(g.add_node({NodeKind::kPlane,
                   dfm::scene::kNoNode,
                   -1,
                   "Ground",
                   {{"normal", {0, 1, 0}}, {"offset", {-1}}},
                   {}}));
  placed(g, NodeKind::kSphere, {{"radius", {0.8f}}}, {-1.2f, 0, 0});
  placed(g, NodeKind::kBox, {{"size", {1.2f, 1.2f, 1.2f}}}, {1.2f, 0, 0});
  placed(g, NodeKind::kTorus, {{"outer_radius", {0.7f}}, {"inner_radius", {0.2f}}}, {0, 0, -1.5f});
  // A point light 5,385 units away along (2, 4, 3): a directional light to within 0.1
  // degree over the scene.
  must(g.add_node(
      {NodeKind::kPointLight,
       dfm::scene::kNoNode,
       -1,
       "Sun",
       {{"position", {2000, 4000, 3000}}, {"intensity", {1}}, {"shadow", {2}}, {"penumbra", {8}}},
       {}}));
  const dfm::scene::Status s = g.set_render_settings({{"max_steps", {128}},
                                                      {"epsilon", {1e-4f}},
                                                      {"max_distance", {50}},
                                                      {"step_factor", {1}},
                                                      {"normal_h", {2e-3f}},
                                                      {"shadow_steps", {64}},
                                                      {"ao_samples", {5}},
                                                      {"ao_step", {0.1f}},
                                                      {"ao_k1", {3}},
                                                      {"ao_k2", {1}},
                                                      {"deceleration", {0}}});
  if (!s.ok()) {
    std::fprintf(stderr, "frame_code_bench: %s\n", s.message().c_str());
    std::exit(1);
  }
  return g;
}

dfm::scene::Camera make_camera() {
  float eye[3], target[3], tan_half_fov;
  dfm::bench::reference_camera(eye, target, &tan_half_fov);
  dfm::scene::Camera c;
  c.eye = {eye[0], eye[1], eye[2]};
  c.target = {target[0], target[1], target[2]};
  c.fov_y_degrees = float(2.0 * std::atan(double(tan_half_fov)) * 180.0 / 3.14159265358979);
  return c;
}

size_t count(const std::string& text, const std::string& what) {
  size_t n = 0;
  for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

// How many copies of dfm_scene the compiler inlines into main() of the frame code (the
// part of `source` from `marker` on): every textual call in a function counts once per
// textual call of that function (a call inside a loop is one site), `#if NAME > 0` blocks
// follow the generated `#define NAME v`. Expects the frame code's layout: functions start
// at column 0 with "type name(" and end with "}" alone on a line (or on their first line).
size_t inlined_scene_sites(const std::string& source, const std::string& marker) {
  std::map<std::string, long> defines;
  std::vector<std::string> lines;
  {
    std::istringstream in(source);
    bool in_frame = false;
    std::vector<bool> live{true};
    for (std::string line; std::getline(in, line);) {
      if (line.rfind("#define ", 0) == 0) {
        std::istringstream d(line.substr(8));
        std::string name;
        long value = 0;
        if (d >> name >> value) defines[name] = value;
      }
      if (line + "\n" == marker) in_frame = true;
      if (!in_frame) continue;
      if (line.rfind("#if ", 0) == 0) {
        std::istringstream c(line.substr(4));
        std::string name, op;
        long value = 0;
        c >> name >> op >> value;
        const bool cond = op == ">" ? defines[name] > value : defines[name] != 0;
        live.push_back(live.back() && cond);
      } else if (line.rfind("#else", 0) == 0 && live.size() > 1) {
        const bool parent = live[live.size() - 2];
        live.back() = parent && !live.back();
      } else if (line.rfind("#endif", 0) == 0 && live.size() > 1) {
        live.pop_back();
      } else if (live.back()) {
        lines.push_back(line);
      }
    }
  }
  // Function bodies by name.
  std::map<std::string, std::string> bodies;
  std::string current;
  for (const std::string& line : lines) {
    if (current.empty()) {
      if (line.empty() || line[0] == ' ' || line[0] == '/' || line.find('(') == std::string::npos ||
          line.find('{') == std::string::npos)
        continue;
      const size_t paren = line.find('(');
      const size_t space = line.rfind(' ', paren);
      if (space == std::string::npos) continue;
      current = line.substr(space + 1, paren - space - 1);
      bodies[current] += line.substr(paren) + "\n";  // += : overloads share a name
      if (line.find('}', line.find('{')) != std::string::npos) current.clear();  // one line
    } else if (line == "}") {
      current.clear();
    } else {
      bodies[current] += line + "\n";
    }
  }
  // Recursion (which GLSL forbids) would loop: a function still being counted counts 0.
  std::map<std::string, size_t> memo;
  std::function<size_t(const std::string&)> sites = [&](const std::string& f) -> size_t {
    const auto known = memo.find(f);
    if (known != memo.end()) return known->second;
    memo[f] = 0;
    const std::string& body = bodies[f];
    // dfm_scene_distance() is a second function of the same loop (its field alone).
    size_t n = count(body, "dfm_scene(") + count(body, "dfm_scene_distance(");
    for (const auto& entry : bodies) {
      const std::string& g = entry.first;
      if (g == f || g == "dfm_scene_distance") continue;  // counted as a site above
      const size_t calls =
          count(body, " " + g + "(") + count(body, "(" + g + "(") + count(body, "!" + g + "(");
      if (calls) n += calls * sites(g);
    }
    return memo[f] = n;
  };
  return sites("main");
}

// The GL calls the reference needs, resolved in the renderer's (current) EGL context.
// clang-format off
#define DFM_BENCH_GL(X) \
  X(PFNGLCREATESHADERPROC, CreateShader) \
  X(PFNGLSHADERSOURCEPROC, ShaderSource) \
  X(PFNGLCOMPILESHADERPROC, CompileShader) \
  X(PFNGLGETSHADERIVPROC, GetShaderiv) \
  X(PFNGLGETSHADERINFOLOGPROC, GetShaderInfoLog) \
  X(PFNGLCREATEPROGRAMPROC, CreateProgram) \
  X(PFNGLATTACHSHADERPROC, AttachShader) \
  X(PFNGLLINKPROGRAMPROC, LinkProgram) \
  X(PFNGLGETPROGRAMIVPROC, GetProgramiv) \
  X(PFNGLUSEPROGRAMPROC, UseProgram) \
  X(PFNGLDELETESHADERPROC, DeleteShader) \
  X(PFNGLGENFRAMEBUFFERSPROC, GenFramebuffers) \
  X(PFNGLBINDFRAMEBUFFERPROC, BindFramebuffer) \
  X(PFNGLFRAMEBUFFERTEXTURE2DPROC, FramebufferTexture2D) \
  X(PFNGLDRAWBUFFERSPROC, DrawBuffers) \
  X(PFNGLGENVERTEXARRAYSPROC, GenVertexArrays) \
  X(PFNGLBINDVERTEXARRAYPROC, BindVertexArray) \
  X(PFNGLUNIFORM1FPROC, Uniform1f) \
  X(PFNGLUNIFORM2FPROC, Uniform2f) \
  X(PFNGLUNIFORM3FPROC, Uniform3f) \
  X(PFNGLGETUNIFORMLOCATIONPROC, GetUniformLocation) \
  X(PFNGLGENTEXTURESPROC, GenTextures) \
  X(PFNGLBINDTEXTUREPROC, BindTexture) \
  X(PFNGLTEXIMAGE2DPROC, TexImage2D) \
  X(PFNGLVIEWPORTPROC, Viewport) \
  X(PFNGLDRAWARRAYSPROC, DrawArrays) \
  X(PFNGLREADPIXELSPROC, ReadPixels) \
  X(PFNGLPIXELSTOREIPROC, PixelStorei) \
  X(PFNGLREADBUFFERPROC, ReadBuffer) \
  X(PFNGLFINISHPROC, Finish) \
  X(PFNGLDISABLEPROC, Disable)
// clang-format on

struct Gl {
#define DFM_BENCH_MEMBER(type, name) type name = nullptr;
  DFM_BENCH_GL(DFM_BENCH_MEMBER)
#undef DFM_BENCH_MEMBER
  bool load() {
    bool ok = true;
#define DFM_BENCH_LOAD(type, name)                              \
  name = reinterpret_cast<type>(eglGetProcAddress("gl" #name)); \
  if (!name) {                                                  \
    std::fprintf(stderr, "frame_code_bench: no gl%s\n", #name); \
    ok = false;                                                 \
  }
    DFM_BENCH_GL(DFM_BENCH_LOAD)
#undef DFM_BENCH_LOAD
    return ok;
  }
};

// The reference tracer: its program, drawn into an RGBA8 target of its own. The
// renderer sets every piece of state it draws with, so sharing the context is safe.
class Reference {
 public:
  Reference(Gl& gl, bool adapted, std::string fragment = "")
      : gl_(gl), adapted_(adapted), fragment_(std::move(fragment)) {}

  // Compiles and links; false with the log on stderr.
  bool build() {
    const std::string fs_text =
        fragment_.empty() ? dfm::bench::reference_fragment_shader(adapted_) : fragment_;
    const char* sources[2] = {dfm::bench::reference_vertex_shader(), fs_text.c_str()};
    const GLenum types[2] = {GL_VERTEX_SHADER, GL_FRAGMENT_SHADER};
    program_ = gl_.CreateProgram();
    for (int i = 0; i < 2; ++i) {
      const GLuint s = gl_.CreateShader(types[i]);
      gl_.ShaderSource(s, 1, &sources[i], nullptr);
      gl_.CompileShader(s);
      GLint ok = GL_FALSE;
      gl_.GetShaderiv(s, GL_COMPILE_STATUS, &ok);
      if (!ok) {
        char log[4096] = {0};
        gl_.GetShaderInfoLog(s, sizeof log, nullptr, log);
        std::fprintf(stderr, "reference shader: %s\n", log);
        return false;
      }
      gl_.AttachShader(program_, s);
      gl_.DeleteShader(s);
    }
    gl_.LinkProgram(program_);
    GLint ok = GL_FALSE;
    gl_.GetProgramiv(program_, GL_LINK_STATUS, &ok);
    if (!ok) {
      std::fprintf(stderr, "reference program does not link\n");
      return false;
    }
    gl_.GenVertexArrays(1, &vao_);
    gl_.GenFramebuffers(1, &fbo_);
    gl_.GenTextures(1, &texture_);
    return true;
  }

  // Draws one frame to glFinish; returns its milliseconds.
  double draw(const dfm::scene::Camera& camera, int w, int h) {
    if (w != w_ || h != h_) {
      gl_.BindTexture(GL_TEXTURE_2D, texture_);
      gl_.TexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, w, h, 0, GL_RGBA, GL_UNSIGNED_BYTE, nullptr);
      gl_.BindFramebuffer(GL_FRAMEBUFFER, fbo_);
      gl_.FramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, texture_, 0);
      const GLenum buffers[1] = {GL_COLOR_ATTACHMENT0};
      gl_.DrawBuffers(1, buffers);
      w_ = w;
      h_ = h;
    }
    gl_.BindFramebuffer(GL_FRAMEBUFFER, fbo_);
    gl_.Disable(GL_DEPTH_TEST);
    gl_.Viewport(0, 0, w, h);
    gl_.UseProgram(program_);
    const dfm::scene::CameraBasis b = dfm::scene::camera_basis(camera);
    auto loc = [&](const char* name) { return gl_.GetUniformLocation(program_, name); };
    gl_.Uniform2f(loc("res"), float(w), float(h));
    gl_.Uniform3f(loc("eye"), camera.eye.x, camera.eye.y, camera.eye.z);
    gl_.Uniform3f(loc("fwd"), b.forward.x, b.forward.y, b.forward.z);
    gl_.Uniform3f(loc("right"), b.right.x, b.right.y, b.right.z);
    gl_.Uniform3f(loc("up"), b.up.x, b.up.y, b.up.z);
    gl_.Uniform1f(loc("tan_half_fov"), std::tan(glm::radians(camera.fov_y_degrees) * 0.5f));
    gl_.BindVertexArray(vao_);
    const auto start = Clock::now();
    gl_.DrawArrays(GL_TRIANGLES, 0, 3);
    gl_.Finish();
    return ms_since(start);
  }

  // The last frame as RGB, top row first.
  dfm::render::Image read() {
    std::vector<uint8_t> rgba(size_t(w_) * size_t(h_) * 4);
    gl_.BindFramebuffer(GL_FRAMEBUFFER, fbo_);
    gl_.ReadBuffer(GL_COLOR_ATTACHMENT0);
    gl_.PixelStorei(GL_PACK_ALIGNMENT, 1);
    gl_.ReadPixels(0, 0, w_, h_, GL_RGBA, GL_UNSIGNED_BYTE, rgba.data());
    dfm::render::Image img{w_, h_, 3, {}};
    img.pixels.reserve(size_t(w_) * size_t(h_) * 3);
    for (int y = h_ - 1; y >= 0; --y)
      for (int x = 0; x < w_; ++x) {
        const uint8_t* p = &rgba[(size_t(y) * size_t(w_) + size_t(x)) * 4];
        img.pixels.insert(img.pixels.end(), {p[0], p[1], p[2]});
      }
    return img;
  }

 private:
  Gl& gl_;
  bool adapted_;
  std::string fragment_;
  GLuint program_ = 0, vao_ = 0, fbo_ = 0, texture_ = 0;
  int w_ = 0, h_ = 0;
};

dfm::render::Image to_rgb(const dfm::render::Frame& f) {
  dfm::render::Image img{f.width, f.height, 3, {}};
  img.pixels.reserve(size_t(f.width) * size_t(f.height) * 3);
  for (size_t i = 0; i < f.rgba.size(); i += 4)
    img.pixels.insert(img.pixels.end(), {f.rgba[i], f.rgba[i + 1], f.rgba[i + 2]});
  return img;
}

std::string read_text(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

}  // namespace

struct Size {
  int w, h;
};

int main(int argc, char** argv) {
  int alternations = 7, frames = 3;
  std::string out_dir = ".", frame_path, compare_dir, reference_path;
  bool literals = false, sites_only = false, only_640 = false;
  dfm::render::BackendKind backend = dfm::render::BackendKind::kEgl;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--alternations" && i + 1 < argc)
      alternations = std::max(1, std::atoi(argv[++i]));
    else if (a == "--frames" && i + 1 < argc)
      frames = std::max(1, std::atoi(argv[++i]));
    else if (a == "--out" && i + 1 < argc)
      out_dir = argv[++i];
    else if (a == "--frame" && i + 1 < argc)
      frame_path = argv[++i];
    else if (a == "--literals")
      literals = true;
    else if (a == "--sites")
      sites_only = true;
    else if (a == "--640")
      only_640 = true;
    else if (a == "--compare" && i + 1 < argc)
      compare_dir = argv[++i];
    else if (a == "--reference" && i + 1 < argc)
      reference_path = argv[++i];
    else if (a == "--backend" && i + 1 < argc) {
      const auto k = dfm::render::parse_backend_kind(argv[++i]);
      if (!k || *k == dfm::render::BackendKind::kOsMesa) {
        std::fprintf(stderr, "frame_code_bench needs an EGL backend\n");
        return 2;
      }
      backend = *k;
    } else {
      std::fprintf(
          stderr,
          "usage: frame_code_bench [--alternations N] [--frames K] [--out DIR] [--literals]"
          " [--frame FILE] [--reference FILE] [--sites] [--640] [--compare DIR] [--backend B]\n");
      return 2;
    }
  }

  dfm::scene::Result<std::unique_ptr<dfm::render::Renderer>> created =
      dfm::render::Renderer::create(backend);
  if (!created.ok()) {
    std::fprintf(stderr, "%s\n", created.status().message().c_str());
    return 1;
  }
  const std::unique_ptr<dfm::render::Renderer>& renderer = created.value();
  if (eglGetCurrentContext() == EGL_NO_CONTEXT) {
    std::fprintf(stderr, "frame_code_bench: the renderer's EGL context is not current\n");
    return 1;
  }
  const auto& info = renderer->context_info();
  const char* cache = std::getenv("MESA_SHADER_CACHE_DISABLE");
  std::printf("backend %s | GL_RENDERER %s | MESA_SHADER_CACHE_DISABLE=%s\n", info.backend.c_str(),
              info.gl_renderer.c_str(), cache ? cache : "(unset)");
  Gl gl;
  if (!gl.load()) return 1;

  const dfm::scene::SceneGraph scene = make_scene();
  const dfm::scene::FlatScene flat = dfm::scene::flatten_scene(scene);
  const dfm::scene::RenderSettings settings = scene.render_settings();
  const dfm::scene::Camera camera = make_camera();
  std::printf("camera eye (0, 1.5, 5) -> origin, fov_y %.3f degrees\n",
              double(camera.fov_y_degrees));

  // dfm's program, as the server builds it (Renderer::set_scene), or with other frame code.
  const dfm::codegen::GeneratorOptions options = renderer->generator_options();
  dfm::render::ProgramSources served;
  {
    const auto raymarch =
        dfm::codegen::generate_shader(flat, dfm::codegen::ShaderVariant::kRaymarch, options);
    const auto probe =
        dfm::codegen::generate_shader(flat, dfm::codegen::ShaderVariant::kProbe, options);
    served = {raymarch.vertex_source, raymarch.fragment_source, probe.fragment_source,
              raymarch.param_slots};
  }
  const std::string kFrameMarker = "// ---- shaders/raymarch.frag ----\n";
  auto with_frame_code = [&](std::string source) {
    if (frame_path.empty()) return source;
    const std::string frame = read_text(frame_path);
    const size_t at = source.find(kFrameMarker);
    if (frame.empty() || at == std::string::npos) {
      std::fprintf(stderr, "frame_code_bench: cannot use %s\n", frame_path.c_str());
      std::exit(1);
    }
    return source.substr(0, at + kFrameMarker.size()) + frame;
  };
  served.raymarch_fragment = with_frame_code(served.raymarch_fragment);
  {
    // Counted without // comments, but for the marker line (itself a comment).
    std::string src;
    {
      std::istringstream in(served.raymarch_fragment);
      for (std::string line; std::getline(in, line);)
        src += (line + "\n" == kFrameMarker ? line : line.substr(0, line.find("//"))) + "\n";
    }
    const size_t frame_at = src.find(kFrameMarker);
    const size_t total = count(src, "dfm_scene(") + count(src, "dfm_scene_distance(") -
                         count(src, "vec2 dfm_scene(vec3") - count(src, "float dfm_scene_distance(vec3");
    const size_t in_frame = frame_at == std::string::npos
                                ? 0
                                : count(src.substr(frame_at), "dfm_scene(") +
                                      count(src.substr(frame_at), "dfm_scene_distance(");
    std::printf(
        "dfm_scene call sites in the raymarch shader: %zu in the source (frame code %zu), %zu"
        " after inlining into main(); source %zu bytes%s\n",
        total, in_frame, inlined_scene_sites(src, kFrameMarker), served.raymarch_fragment.size(),
        frame_path.empty() ? "" : (" with " + frame_path).c_str());
    std::ofstream(out_dir + "/frame_code_dfm.frag")
        << served.raymarch_fragment;  // for reading, e.g. beside --frame
    if (sites_only) return 0;
  }

  // Compile and the first frame (llvmpipe compiles lazily, at the first draw).
  double dfm_compile_ms = 0, dfm_first_ms = 0, dfm_total_ms = 0;
  {
    dfm::render::Frame frame;
    const auto start = Clock::now();
    dfm::scene::Status loaded =
        frame_path.empty() ? renderer->set_scene(flat) : renderer->set_programs(served);
    if (loaded.ok() && !frame_path.empty()) loaded = renderer->upload_parameters(flat);
    if (!loaded.ok()) {
      std::fprintf(stderr, "dfm program: %s\n", loaded.message().c_str());
      return 1;
    }
    dfm_compile_ms = renderer->last_compile_ms();
    if (dfm::scene::Status failed = renderer->render(camera, settings, 640, 480, &frame);
        !failed.ok()) {
      std::fprintf(stderr, "%s\n", failed.message().c_str());
      return 1;
    }
    dfm_first_ms = frame.render_ms;
    dfm_total_ms = ms_since(start);
  }
  Reference reference(gl, true, reference_path.empty() ? "" : read_text(reference_path)),
      original(gl, false);
  double ref_total_ms = 0, ref_first_ms = 0;
  {
    const auto start = Clock::now();
    if (!reference.build()) return 1;
    ref_first_ms = reference.draw(camera, 640, 480);
    ref_total_ms = ms_since(start);
  }
  if (!original.build()) return 1;
  std::printf(
      "compile+first frame 640x480: dfm %.1f ms (set_scene %.1f ms: raymarch and probe"
      " programs, first frame %.1f ms); reference %.1f ms (first frame %.1f ms)\n",
      dfm_total_ms, dfm_compile_ms, dfm_first_ms, ref_total_ms, ref_first_ms);

  dfm::render::ProgramSources literal_sources;
  if (literals) {
    dfm::codegen::GeneratorOptions lit = options;
    lit.param_access = dfm::codegen::ParamAccess::kLiterals;
    const auto raymarch =
        dfm::codegen::generate_shader(flat, dfm::codegen::ShaderVariant::kRaymarch, lit);
    literal_sources = {raymarch.vertex_source, with_frame_code(raymarch.fragment_source), "",
                       raymarch.param_slots};
  }
  auto load = [&](const dfm::render::ProgramSources& s) {
    dfm::scene::Status failed = renderer->set_programs(s);
    if (failed.ok()) failed = renderer->upload_parameters(flat);
    if (!failed.ok()) {
      std::fprintf(stderr, "dfm program: %s\n", failed.message().c_str());
      std::exit(1);
    }
  };

  std::vector<Size> sizes = {Size{640, 480}, Size{1280, 720}};
  if (only_640) sizes.resize(1);
  for (const Size size : sizes) {
    enum { kReference, kOriginal, kDfm, kLiterals, kCount };
    const char* names[kCount] = {"reference (dfm camera)  ", "reference (as shipped)  ",
                                 "dfm Renderer (as served)", "dfm, parameters literal "};
    std::vector<double> times[kCount];
    dfm::render::Frame frame;
    auto render_dfm = [&]() {
      if (dfm::scene::Status failed = renderer->render(camera, settings, size.w, size.h, &frame);
          !failed.ok()) {
        std::fprintf(stderr, "%s\n", failed.message().c_str());
        std::exit(1);
      }
      return frame.render_ms;
    };
    // Untimed first frames: target allocation at a new size.
    reference.draw(camera, size.w, size.h);
    original.draw(camera, size.w, size.h);
    render_dfm();
    for (int a = 0; a < alternations; ++a) {
      // Alternate the order too, so drift (other load on the machine) hits all alike.
      const int order[2][kCount] = {{kReference, kOriginal, kDfm, kLiterals},
                                    {kLiterals, kDfm, kOriginal, kReference}};
      for (const int which : order[a % 2]) {
        if (which == kLiterals) {
          if (!literals) continue;
          load(literal_sources);
          render_dfm();  // untimed: the driver's lazy code generation
          for (int k = 0; k < frames; ++k) times[kLiterals].push_back(render_dfm());
          load(served);
          render_dfm();
          continue;
        }
        for (int k = 0; k < frames; ++k)
          times[which].push_back(which == kDfm         ? render_dfm()
                                 : which == kReference ? reference.draw(camera, size.w, size.h)
                                                       : original.draw(camera, size.w, size.h));
      }
    }
    // Each alternation's ratio too (its frames' median over the reference's): drift between
    // alternations cancels there.
    auto ratios = [&](int which) {
      std::vector<double> r;
      for (size_t at = 0; at + size_t(frames) <= times[which].size(); at += size_t(frames)) {
        const auto chunk = [&](int w) {
          return median(std::vector<double>(times[w].begin() + long(at),
                                            times[w].begin() + long(at) + frames));
        };
        r.push_back(chunk(which) / chunk(kReference));
      }
      return median(r);
    };
    const double ref = median(times[kReference]);
    for (int which = 0; which < kCount; ++which) {
      if (times[which].empty()) continue;
      const double m = median(times[which]);
      std::printf(
          "%4dx%-4d %s median %7.2f ms over %zu frames (min %.2f) | / reference %.3f"
          " (per alternation %.3f)\n",
          size.w, size.h, names[which], m, times[which].size(),
          *std::min_element(times[which].begin(), times[which].end()), m / ref, ratios(which));
    }
    if (size.w != 640) continue;

    // The images, and how far apart they are.
    reference.draw(camera, size.w, size.h);
    const dfm::render::Image ref_img = reference.read();
    const std::string ref_path = out_dir + "/frame_code_reference.png";
    const std::string dfm_path = out_dir + "/frame_code_dfm.png";
    if (dfm::scene::Status failed = dfm::render::write_png(ref_path, ref_img); !failed.ok()) {
      std::fprintf(stderr, "%s\n", failed.message().c_str());
      return 1;
    }
    // dfm's three view modes; the shaded one last, so `frame` holds it below.
    const dfm::render::ViewMode modes[3] = {dfm::render::ViewMode::kWorkImage,
                                            dfm::render::ViewMode::kShadowsAndAo,
                                            dfm::render::ViewMode::kShaded};
    const char* mode_files[3] = {"frame_code_dfm_work.png", "frame_code_dfm_shadows.png",
                                 "frame_code_dfm.png"};
    dfm::render::Image dfm_img;
    for (int m = 0; m < 3; ++m) {
      dfm::render::ViewOptions view;
      view.mode = modes[m];
      if (dfm::scene::Status failed = renderer->render(camera, settings, size.w, size.h, &frame, nullptr, view);
          !failed.ok()) {
        std::fprintf(stderr, "%s\n", failed.message().c_str());
        return 1;
      }
      dfm_img = to_rgb(frame);
      if (dfm::scene::Status failed = dfm::render::write_png(out_dir + "/" + mode_files[m], dfm_img);
          !failed.ok()) {
        std::fprintf(stderr, "%s\n", failed.message().c_str());
        return 1;
      }
      if (compare_dir.empty()) continue;
      // Against the same image of an earlier run (other frame code: the image must not move).
      const dfm::scene::Result<dfm::render::Image> read =
          dfm::render::read_image_rgb(compare_dir + "/" + mode_files[m]);
      if (!read.ok() || read.value().pixels.size() != dfm_img.pixels.size()) {
        std::fprintf(stderr, "cannot compare with %s/%s\n", compare_dir.c_str(), mode_files[m]);
        continue;
      }
      const dfm::render::Image& before = read.value();
      double diff = 0;
      int worst = 0;
      size_t changed = 0;
      for (size_t i = 0; i < before.pixels.size(); ++i) {
        const int d = std::abs(int(before.pixels[i]) - int(dfm_img.pixels[i]));
        diff += d;
        worst = std::max(worst, d);
        changed += d != 0;
      }
      std::printf("%s against %s: mean absolute difference %.4f, largest %d, %zu channels differ\n",
                  mode_files[m], compare_dir.c_str(), diff / double(before.pixels.size()), worst,
                  changed);
    }
    // The reference's background is one colour (the top-left pixel is sky in both).
    const uint8_t* sky = ref_img.pixels.data();
    double sum = 0;
    size_t silhouette = 0;
    const size_t n = size_t(size.w) * size_t(size.h);
    for (size_t i = 0; i < n; ++i) {
      const uint8_t* r = &ref_img.pixels[i * 3];
      const uint8_t* d = &dfm_img.pixels[i * 3];
      for (int c = 0; c < 3; ++c) sum += std::abs(int(r[c]) - int(d[c]));
      const bool ref_hit = r[0] != sky[0] || r[1] != sky[1] || r[2] != sky[2];
      const bool dfm_hit = frame.ids[i] != 0;
      silhouette += ref_hit != dfm_hit;
    }
    std::printf(
        "images %s, %s: mean absolute difference %.2f levels per channel (shading differs"
        " by design); hit in one and missed in the other: %zu pixels (%.3f%%; rays that run"
        " out of steps are hits to the reference where they stop, misses to dfm)\n",
        ref_path.c_str(), dfm_path.c_str(), sum / double(n * 3), silhouette,
        100.0 * double(silhouette) / double(n));
  }
  return 0;
}
