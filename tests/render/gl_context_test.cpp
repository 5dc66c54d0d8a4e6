// GL context backends: every backend must give a current 3.3+ core context that can render
// to integer and colour attachments, and backends must be able to follow and coexist with
// each other in one process. Mesa's llvmpipe is required on the test machines, so no
// backend is skipped: a failure to create a context is a failure.
#include "render/status_test_util.h"
#include "render/gl_context.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <ostream>
#include <regex>
#include <string>
#include <vector>

#include "render/gl_api.h"

namespace dfm::render {

// Names parameterised tests' failures "egl-device" rather than "4-byte object". Found by
// argument-dependent lookup, so it lives beside BackendKind, with internal linkage.
static void PrintTo(BackendKind kind, std::ostream* os) { *os << backend_kind_name(kind); }

namespace {

constexpr int kSize = 8;

struct Rgba {
  uint8_t r, g, b, a;
};

constexpr Rgba kBlue{51, 102, 204, 255};
constexpr Rgba kOrange{255, 153, 0, 255};
constexpr uint32_t kIdA = 0xDEADBEEFu;
constexpr uint32_t kIdB = 12345u;

const char* const kVertexShader = R"(#version 330 core
// A triangle that covers the whole viewport, from gl_VertexID alone: no vertex buffers.
void main() {
  vec2 p = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2));
  gl_Position = vec4(p * 2.0 - 1.0, 0.0, 1.0);
}
)";

const char* const kFragmentShader = R"(#version 330 core
uniform vec4 u_color;
uniform uint u_id;
layout(location = 0) out vec4 out_color;
layout(location = 1) out uint out_id;
void main() {
  out_color = u_color;
  out_id = u_id;
}
)";

// Everything one context needs to draw the full-screen triangle into two attachments.
struct Target {
  GLuint fbo = 0;
  GLuint color = 0;
  GLuint ids = 0;
  GLuint program = 0;
  GLuint vao = 0;
};

std::unique_ptr<GlContext> create_or_fail(BackendKind kind) {
  ContextResult result = create_gl_context(kind);
  EXPECT_NE(result.context, nullptr)
      << "create_gl_context(" << backend_kind_name(kind) << ") failed:\n"
      << result.error;
  if (result.context) {
    const ContextInfo& info = result.context->info();
    std::printf("[ gl info  ] %s -> backend=%s device=\"%s\" vendor=\"%s\" renderer=\"%s\" "
                "version=\"%s\" software=%d%s%s\n",
                backend_kind_name(kind), info.backend.c_str(), info.device.c_str(),
                info.gl_vendor.c_str(), info.gl_renderer.c_str(), info.gl_version.c_str(),
                info.software ? 1 : 0, result.error.empty() ? "" : "\n  notes: ",
                result.error.c_str());
  }
  return std::move(result.context);
}

void load_api(GlContext& context, GlApi* gl) {
  const scene::Status loaded = gl->load(context);
  EXPECT_TRUE(loaded.ok()) << "missing: " << loaded.message();
}

GLuint compile(const GlApi& gl, GLenum stage, const char* source, std::string* log) {
  GLuint shader = gl.CreateShader(stage);
  gl.ShaderSource(shader, 1, &source, nullptr);
  gl.CompileShader(shader);
  GLint ok = GL_FALSE;
  gl.GetShaderiv(shader, GL_COMPILE_STATUS, &ok);
  GLint length = 0;
  gl.GetShaderiv(shader, GL_INFO_LOG_LENGTH, &length);
  log->assign(static_cast<size_t>(length > 0 ? length : 0), '\0');
  if (length > 0) gl.GetShaderInfoLog(shader, length, nullptr, log->data());
  log->resize(log->find('\0') == std::string::npos ? log->size() : log->find('\0'));
  if (ok != GL_TRUE) {
    gl.DeleteShader(shader);
    return 0;
  }
  return shader;
}

void create_target(const GlApi& gl, Target* t) {
  gl.GenTextures(1, &t->color);
  gl.BindTexture(GL_TEXTURE_2D, t->color);
  gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  gl.TexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, kSize, kSize, 0, GL_RGBA, GL_UNSIGNED_BYTE,
                nullptr);
  gl.GenTextures(1, &t->ids);
  gl.BindTexture(GL_TEXTURE_2D, t->ids);
  gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  gl.TexImage2D(GL_TEXTURE_2D, 0, GL_R32UI, kSize, kSize, 0, GL_RED_INTEGER, GL_UNSIGNED_INT,
                nullptr);
  gl.BindTexture(GL_TEXTURE_2D, 0);

  gl.GenFramebuffers(1, &t->fbo);
  gl.BindFramebuffer(GL_FRAMEBUFFER, t->fbo);
  gl.FramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, t->color, 0);
  gl.FramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT1, GL_TEXTURE_2D, t->ids, 0);
  const GLenum buffers[] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1};
  gl.DrawBuffers(2, buffers);
  ASSERT_EQ(gl.CheckFramebufferStatus(GL_FRAMEBUFFER), GLenum{GL_FRAMEBUFFER_COMPLETE});

  std::string log;
  GLuint vs = compile(gl, GL_VERTEX_SHADER, kVertexShader, &log);
  ASSERT_NE(vs, 0u) << log;
  GLuint fs = compile(gl, GL_FRAGMENT_SHADER, kFragmentShader, &log);
  ASSERT_NE(fs, 0u) << log;
  t->program = gl.CreateProgram();
  gl.AttachShader(t->program, vs);
  gl.AttachShader(t->program, fs);
  gl.LinkProgram(t->program);
  gl.DetachShader(t->program, vs);
  gl.DetachShader(t->program, fs);
  gl.DeleteShader(vs);
  gl.DeleteShader(fs);
  GLint linked = GL_FALSE;
  gl.GetProgramiv(t->program, GL_LINK_STATUS, &linked);
  ASSERT_EQ(linked, GL_TRUE);

  // A core profile refuses to draw without a vertex array object, even an empty one.
  gl.GenVertexArrays(1, &t->vao);
  ASSERT_EQ(gl.GetError(), GLenum{GL_NO_ERROR});
}

void draw(const GlApi& gl, const Target& t, Rgba color, uint32_t id) {
  gl.BindFramebuffer(GL_FRAMEBUFFER, t.fbo);
  gl.Viewport(0, 0, kSize, kSize);
  // Clear to values the draw must overwrite, so a draw that does nothing is caught.
  const GLfloat clear_color[] = {0.0f, 0.0f, 0.0f, 0.0f};
  const GLuint clear_id[] = {7u, 0u, 0u, 0u};
  gl.ClearBufferfv(GL_COLOR, 0, clear_color);
  gl.ClearBufferuiv(GL_COLOR, 1, clear_id);
  gl.UseProgram(t.program);
  gl.Uniform4f(gl.GetUniformLocation(t.program, "u_color"), color.r / 255.0f,
               color.g / 255.0f, color.b / 255.0f, color.a / 255.0f);
  gl.Uniform1ui(gl.GetUniformLocation(t.program, "u_id"), id);
  gl.BindVertexArray(t.vao);
  gl.DrawArrays(GL_TRIANGLES, 0, 3);
  gl.BindVertexArray(0);
  gl.UseProgram(0);
  ASSERT_EQ(gl.GetError(), GLenum{GL_NO_ERROR});
}

void check_pixels(const GlApi& gl, const Target& t, Rgba color, uint32_t id) {
  gl.BindFramebuffer(GL_FRAMEBUFFER, t.fbo);
  gl.PixelStorei(GL_PACK_ALIGNMENT, 1);
  std::vector<uint8_t> rgba(size_t{4} * kSize * kSize, 0);
  gl.ReadBuffer(GL_COLOR_ATTACHMENT0);
  gl.ReadPixels(0, 0, kSize, kSize, GL_RGBA, GL_UNSIGNED_BYTE, rgba.data());
  std::vector<uint32_t> ids(size_t{kSize} * kSize, 0);
  gl.ReadBuffer(GL_COLOR_ATTACHMENT1);
  gl.ReadPixels(0, 0, kSize, kSize, GL_RED_INTEGER, GL_UNSIGNED_INT, ids.data());
  ASSERT_EQ(gl.GetError(), GLenum{GL_NO_ERROR});

  int bad = 0;
  for (int i = 0; i < kSize * kSize && bad < 4; ++i) {
    const uint8_t* p = &rgba[size_t(i) * 4];
    // Float to unorm conversion may round either way; one step of slack.
    const bool color_ok = std::abs(p[0] - color.r) <= 1 && std::abs(p[1] - color.g) <= 1 &&
                          std::abs(p[2] - color.b) <= 1 && std::abs(p[3] - color.a) <= 1;
    if (!color_ok || ids[size_t(i)] != id) {
      ++bad;
      ADD_FAILURE() << "pixel " << i << ": rgba " << int(p[0]) << "," << int(p[1]) << ","
                    << int(p[2]) << "," << int(p[3]) << " id " << ids[size_t(i)]
                    << "; expected " << int(color.r) << "," << int(color.g) << ","
                    << int(color.b) << "," << int(color.a) << " id " << id;
    }
  }
}

void destroy_target(const GlApi& gl, Target* t) {
  gl.BindFramebuffer(GL_FRAMEBUFFER, 0);
  gl.DeleteFramebuffers(1, &t->fbo);
  gl.DeleteTextures(1, &t->color);
  gl.DeleteTextures(1, &t->ids);
  gl.DeleteProgram(t->program);
  gl.DeleteVertexArrays(1, &t->vao);
  gl.Finish();
  EXPECT_EQ(gl.GetError(), GLenum{GL_NO_ERROR});
  *t = Target{};
}

// Creates a context of `kind`, draws once and checks the pixels; the whole round trip.
void create_draw_destroy(BackendKind kind, Rgba color, uint32_t id) {
  SCOPED_TRACE(backend_kind_name(kind));
  std::unique_ptr<GlContext> context = create_or_fail(kind);
  ASSERT_NE(context, nullptr);
  GlApi gl;
  load_api(*context, &gl);
  ASSERT_NE(gl.GetError, nullptr);
  Target target;
  ASSERT_NO_FATAL_FAILURE(create_target(gl, &target));
  ASSERT_NO_FATAL_FAILURE(draw(gl, target, color, id));
  ASSERT_NO_FATAL_FAILURE(check_pixels(gl, target, color, id));
  destroy_target(gl, &target);
}

TEST(BackendKindTest, NamesRoundTrip) {
  for (BackendKind kind : {BackendKind::kAuto, BackendKind::kEgl, BackendKind::kEglDevice,
                           BackendKind::kEglSurfaceless, BackendKind::kOsMesa}) {
    const char* name = backend_kind_name(kind);
    std::optional<BackendKind> parsed = parse_backend_kind(name);
    ASSERT_TRUE(parsed.has_value()) << name;
    EXPECT_EQ(*parsed, kind) << name;
  }
  EXPECT_STREQ(backend_kind_name(BackendKind::kEglDevice), "egl-device");
  EXPECT_STREQ(backend_kind_name(BackendKind::kEglSurfaceless), "egl-surfaceless");
  EXPECT_STREQ(backend_kind_name(BackendKind::kOsMesa), "osmesa");
}

TEST(BackendKindTest, RejectsUnknownNames) {
  EXPECT_FALSE(parse_backend_kind("vulkan").has_value());
  EXPECT_FALSE(parse_backend_kind("").has_value());
  EXPECT_FALSE(parse_backend_kind("egl-").has_value());
}

TEST(SoftwareRendererTest, RecognisesSoftwareRasterizers) {
  EXPECT_TRUE(is_software_renderer("llvmpipe (LLVM 15.0.6, 256 bits)"));
  EXPECT_TRUE(is_software_renderer("softpipe"));
  EXPECT_TRUE(is_software_renderer("Software Rasterizer"));
  EXPECT_FALSE(is_software_renderer("NVIDIA H100 80GB HBM3/PCIe/SSE2"));
  EXPECT_FALSE(is_software_renderer("AMD Radeon RX 7900 XTX (radeonsi, navi31, LLVM 15.0.7)"));
}

class GlContextBackendTest : public ::testing::TestWithParam<BackendKind> {};

TEST_P(GlContextBackendTest, CreatesCurrentContextThatDraws) {
  const BackendKind kind = GetParam();
  std::unique_ptr<GlContext> context = create_or_fail(kind);
  ASSERT_NE(context, nullptr);

  const ContextInfo& info = context->info();
  switch (kind) {
    case BackendKind::kEglDevice: EXPECT_EQ(info.backend, "egl-device"); break;
    case BackendKind::kEglSurfaceless: EXPECT_EQ(info.backend, "egl-surfaceless"); break;
    case BackendKind::kOsMesa: EXPECT_EQ(info.backend, "osmesa"); break;
    case BackendKind::kEgl:
      EXPECT_TRUE(info.backend == "egl-device" || info.backend == "egl-surfaceless")
          << info.backend;
      break;
    case BackendKind::kAuto:
      EXPECT_TRUE(info.backend == "egl-device" || info.backend == "egl-surfaceless" ||
                  info.backend == "osmesa")
          << info.backend;
      break;
  }
  EXPECT_FALSE(info.device.empty());
  EXPECT_FALSE(info.gl_vendor.empty());
  EXPECT_FALSE(info.gl_renderer.empty());
  EXPECT_FALSE(info.gl_version.empty());
  // Consistency, not a hard-coded answer: llvmpipe here, a GPU on a GPU machine.
  EXPECT_EQ(info.software, is_software_renderer(info.gl_renderer)) << info.gl_renderer;
  if (info.gl_renderer.find("llvmpipe") != std::string::npos) {
    EXPECT_TRUE(info.software);
  }

  // create_gl_context leaves the context current; make_current again must also succeed.
  EXPECT_TRUE(testing::succeeded(context->make_current()));

  GlApi gl;
  load_api(*context, &gl);
  ASSERT_NE(gl.GetIntegerv, nullptr);
  EXPECT_EQ(gl_string(gl, GL_RENDERER), info.gl_renderer);
  GLint major = 0;
  GLint minor = 0;
  gl.GetIntegerv(GL_MAJOR_VERSION, &major);
  gl.GetIntegerv(GL_MINOR_VERSION, &minor);
  EXPECT_GE(major * 10 + minor, 33) << info.gl_version;
  GLint profile = 0;
  gl.GetIntegerv(GL_CONTEXT_PROFILE_MASK, &profile);
  EXPECT_NE(profile & GL_CONTEXT_CORE_PROFILE_BIT, 0) << "not a core profile context";

  Target target;
  ASSERT_NO_FATAL_FAILURE(create_target(gl, &target));
  ASSERT_NO_FATAL_FAILURE(draw(gl, target, kBlue, kIdA));
  ASSERT_NO_FATAL_FAILURE(check_pixels(gl, target, kBlue, kIdA));
  destroy_target(gl, &target);
}

INSTANTIATE_TEST_SUITE_P(AllBackends, GlContextBackendTest,
                         ::testing::Values(BackendKind::kEglDevice,
                                           BackendKind::kEglSurfaceless, BackendKind::kOsMesa,
                                           BackendKind::kEgl, BackendKind::kAuto),
                         [](const ::testing::TestParamInfo<BackendKind>& param) {
                           std::string name = backend_kind_name(param.param);
                           for (char& c : name) {
                             if (c == '-') c = '_';
                           }
                           return name;
                         });

TEST(GlContextTest, BrokenShaderLogNamesTheLine) {
  std::unique_ptr<GlContext> context = create_or_fail(BackendKind::kAuto);
  ASSERT_NE(context, nullptr);
  GlApi gl;
  load_api(*context, &gl);
  // The error is on line 5.
  const char* broken = R"(#version 330 core
out vec4 color;
void main() {
  color = vec4(1.0);
  color = undeclared_name * 2.0;
}
)";
  std::string log;
  EXPECT_EQ(compile(gl, GL_FRAGMENT_SHADER, broken, &log), 0u);
  EXPECT_FALSE(log.empty());
  // Mesa writes "0:5(11): error", NVIDIA "0(5) : error", others "ERROR: 0:5: ...".
  EXPECT_TRUE(std::regex_search(log, std::regex("[:(]5[:)(]"))) << log;
}

TEST(GlContextTest, BackendsFollowEachOtherInOneProcess) {
  ASSERT_NO_FATAL_FAILURE(create_draw_destroy(BackendKind::kEglDevice, kBlue, kIdA));
  ASSERT_NO_FATAL_FAILURE(create_draw_destroy(BackendKind::kOsMesa, kOrange, kIdB));
  ASSERT_NO_FATAL_FAILURE(create_draw_destroy(BackendKind::kEglSurfaceless, kBlue, kIdB));
  ASSERT_NO_FATAL_FAILURE(create_draw_destroy(BackendKind::kOsMesa, kBlue, kIdA));
  ASSERT_NO_FATAL_FAILURE(create_draw_destroy(BackendKind::kEglDevice, kOrange, kIdA));
}

// Switching between live EGL and OSMesa contexts must switch where GL calls go: what one
// context drew is still there, untouched by the other, when it is made current again.
TEST(GlContextTest, EglAndOsMesaContextsCoexist) {
  std::unique_ptr<GlContext> egl = create_or_fail(BackendKind::kEglDevice);
  ASSERT_NE(egl, nullptr);
  GlApi egl_gl;
  load_api(*egl, &egl_gl);
  Target egl_target;
  ASSERT_NO_FATAL_FAILURE(create_target(egl_gl, &egl_target));
  ASSERT_NO_FATAL_FAILURE(draw(egl_gl, egl_target, kBlue, kIdA));
  egl_gl.Finish();

  std::unique_ptr<GlContext> osmesa = create_or_fail(BackendKind::kOsMesa);
  ASSERT_NE(osmesa, nullptr);
  GlApi osmesa_gl;
  load_api(*osmesa, &osmesa_gl);
  Target osmesa_target;
  ASSERT_NO_FATAL_FAILURE(create_target(osmesa_gl, &osmesa_target));
  ASSERT_NO_FATAL_FAILURE(draw(osmesa_gl, osmesa_target, kOrange, kIdB));
  ASSERT_NO_FATAL_FAILURE(check_pixels(osmesa_gl, osmesa_target, kOrange, kIdB));

  ASSERT_TRUE(testing::succeeded(egl->make_current()));
  ASSERT_NO_FATAL_FAILURE(check_pixels(egl_gl, egl_target, kBlue, kIdA));
  destroy_target(egl_gl, &egl_target);

  ASSERT_TRUE(testing::succeeded(osmesa->make_current()));
  ASSERT_NO_FATAL_FAILURE(check_pixels(osmesa_gl, osmesa_target, kOrange, kIdB));

  // Destroying the one that is not current leaves the current one current and intact.
  egl.reset();
  ASSERT_NO_FATAL_FAILURE(check_pixels(osmesa_gl, osmesa_target, kOrange, kIdB));
  destroy_target(osmesa_gl, &osmesa_target);
  osmesa.reset();
}

// The same the other way round: OSMesa first, destroyed while EGL is current.
TEST(GlContextTest, OsMesaDestroyedWhileEglCurrent) {
  std::unique_ptr<GlContext> osmesa = create_or_fail(BackendKind::kOsMesa);
  ASSERT_NE(osmesa, nullptr);
  GlApi osmesa_gl;
  load_api(*osmesa, &osmesa_gl);
  Target osmesa_target;
  ASSERT_NO_FATAL_FAILURE(create_target(osmesa_gl, &osmesa_target));
  ASSERT_NO_FATAL_FAILURE(draw(osmesa_gl, osmesa_target, kOrange, kIdB));

  std::unique_ptr<GlContext> egl = create_or_fail(BackendKind::kEglSurfaceless);
  ASSERT_NE(egl, nullptr);
  GlApi egl_gl;
  load_api(*egl, &egl_gl);
  Target egl_target;
  ASSERT_NO_FATAL_FAILURE(create_target(egl_gl, &egl_target));
  ASSERT_NO_FATAL_FAILURE(draw(egl_gl, egl_target, kBlue, kIdA));

  ASSERT_TRUE(testing::succeeded(osmesa->make_current()));
  ASSERT_NO_FATAL_FAILURE(check_pixels(osmesa_gl, osmesa_target, kOrange, kIdB));
  destroy_target(osmesa_gl, &osmesa_target);
  ASSERT_TRUE(testing::succeeded(egl->make_current()));
  osmesa.reset();
  ASSERT_NO_FATAL_FAILURE(check_pixels(egl_gl, egl_target, kBlue, kIdA));
  ASSERT_NO_FATAL_FAILURE(draw(egl_gl, egl_target, kOrange, kIdB));
  ASSERT_NO_FATAL_FAILURE(check_pixels(egl_gl, egl_target, kOrange, kIdB));
  destroy_target(egl_gl, &egl_target);
}

// Two contexts on one EGL device share one EGLDisplay; destroying the first must not
// terminate the display under the second.
TEST(GlContextTest, TwoContextsOnOneEglDisplay) {
  std::unique_ptr<GlContext> first = create_or_fail(BackendKind::kEglDevice);
  ASSERT_NE(first, nullptr);
  std::unique_ptr<GlContext> second = create_or_fail(BackendKind::kEglDevice);
  ASSERT_NE(second, nullptr);
  EXPECT_EQ(first->info().device, second->info().device);
  first.reset();

  ASSERT_TRUE(testing::succeeded(second->make_current()));
  GlApi gl;
  load_api(*second, &gl);
  Target target;
  ASSERT_NO_FATAL_FAILURE(create_target(gl, &target));
  ASSERT_NO_FATAL_FAILURE(draw(gl, target, kOrange, kIdA));
  ASSERT_NO_FATAL_FAILURE(check_pixels(gl, target, kOrange, kIdA));
  destroy_target(gl, &target);
}

}  // namespace
}  // namespace dfm::render
