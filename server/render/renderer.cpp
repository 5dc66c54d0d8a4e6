#include "render/renderer.h"

#include <cstddef>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "render/gl_api.h"
#include "render/grid_textures.h"
#include "render/image_textures.h"
#include "scene/manipulator.h"

namespace dfm::shader_sources {
std::string_view find(std::string_view path);  // embedded at build time (shaders/)
}

namespace dfm::render {
namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

// Texture units of the scene's buffer textures (units 1 and 2 hold the grid atlas and the
// image array, 0 the probe's points).
constexpr int kParamTextureUnit = 3;
constexpr int kObjectTextureUnit = 4;
constexpr int kCellTextureUnit = 5;
constexpr int kListTextureUnit = 6;

// Fails with "GL error 0x0505 while <what>" when the context has recorded an error.
scene::Status check_gl_error(GlApi& gl, const char* what) {
  const GLenum e = gl.GetError();
  if (e == GL_NO_ERROR) return {};
  char code[16];
  std::snprintf(code, sizeof code, "0x%04x", unsigned(e));
  return scene::Status::precondition(std::string("GL error ") + code + " while " + what);
}

struct Program {
  GLuint id = 0;
  // Uniform locations, resolved once per link.
  GLint resolution = -1, eye = -1, forward = -1, right = -1, up = -1, tan_half_fov = -1,
        orthographic = -1, ortho_height = -1, near_plane = -1, far_plane = -1, max_steps = -1,
        epsilon = -1, max_distance = -1, step_factor = -1, normal_h = -1, shadow_steps = -1,
        ao_samples = -1, ao_step = -1, ao_k1 = -1, ao_k2 = -1, deceleration = -1, view_mode = -1, points = -1;
  // The scene's buffer textures and the candidate grid (shaders/sdf/scene_grid.glsl).
  GLint params = -1, objects = -1, cells = -1, lists = -1, leaf_table = -1, unbounded = -1, hoisted = -1,
        grid_lo = -1, grid_cell = -1, grid_dims = -1, hull_lo = -1, hull_hi = -1, outside_kappa = -1,
        unbounded_objects = -1, grid_hull_lo = -1, grid_hull_hi = -1;
};

// A buffer texture: a buffer object viewed as a 1D array of texels (RGBA32F or RGBA32UI),
// as large as GL_MAX_TEXTURE_BUFFER_SIZE. Render thread only.
struct BufferTexture {
  GLuint buffer = 0, texture = 0;
  GLenum format = 0;
  size_t capacity = 0;  // bytes allocated to the buffer

  void upload(GlApi& gl, GLenum texel_format, const void* data, size_t bytes) {
    if (!buffer) {
      gl.GenBuffers(1, &buffer);
      gl.GenTextures(1, &texture);
    }
    format = texel_format;
    gl.BindBuffer(GL_TEXTURE_BUFFER, buffer);
    if (bytes > capacity) {
      // Grown geometrically so a scene that grows node by node reallocates log(n) times.
      capacity = std::max(bytes, capacity + capacity / 2);
      // Never a power of two: llvmpipe generates a program's code anew for each
      // combination of its textures' power-of-two sizes, so a buffer growing into one
      // would cost a code generation at the next frame, and a ProgramPreparer's tables
      // would not match the server's.
      if ((capacity & (capacity - 1)) == 0) capacity += 16;
      gl.BufferData(GL_TEXTURE_BUFFER, GLsizeiptr(capacity), nullptr, GL_DYNAMIC_DRAW);
      gl.BindTexture(GL_TEXTURE_BUFFER, texture);
      gl.TexBuffer(GL_TEXTURE_BUFFER, format, buffer);
      gl.BindTexture(GL_TEXTURE_BUFFER, 0);
    }
    gl.BufferSubData(GL_TEXTURE_BUFFER, 0, GLsizeiptr(bytes), data);
    gl.BindBuffer(GL_TEXTURE_BUFFER, 0);
  }
  // Binds the texture to texture unit `unit` and, with `images`, to image unit `unit` too,
  // and points the program's uniform at `unit`: a samplerBuffer or an imageBuffer alike
  // (codegen::TableAccess), so a custom shader may read either way.
  void bind(GlApi& gl, int unit, GLint location, bool images) const {
    if (location < 0 || !texture) return;
    gl.ActiveTexture(GL_TEXTURE0 + GLenum(unit));
    gl.BindTexture(GL_TEXTURE_BUFFER, texture);
    gl.ActiveTexture(GL_TEXTURE0);
    if (images) gl.BindImageTexture(GLuint(unit), texture, 0, GL_FALSE, 0, GL_READ_ONLY, format);
    gl.Uniform1i(location, unit);
  }
  void release(GlApi& gl) {
    if (texture) gl.DeleteTextures(1, &texture);
    if (buffer) gl.DeleteBuffers(1, &buffer);
    *this = BufferTexture{};
  }
};

}  // namespace

struct Renderer::Impl {
  GlApi gl;
  GridTextures grids{gl};  // the distance-grid atlas of the scene program (grid_textures.h)
  ImageTextures images{gl};  // its images' texture array (image_textures.h)
  GLuint vao = 0;
  // The scene's parameters, and for templates the object tables and the candidate grid.
  BufferTexture params, objects, cells, lists;
  // GL 4.2 image loads, and image units for every buffer texture (codegen::TableAccess).
  bool image_loads = false;
  uint32_t param_slots = 0;  // slots the straight-line program reads; any for templates
  codegen::SceneEvaluation evaluation = codegen::SceneEvaluation::kStraightLine;
  int leaf_table = 0;        // of the object table in use
  codegen::CandidateGrid grid;  // its cells and lists are dropped once uploaded
  codegen::SceneTemplates templates;  // of the object tables in use (pack_grid's entries)
  std::vector<uint32_t> hoisting;     // the serving templates program's plan (pack_grid)
  uint32_t hoisted = 0, outside = 0;  // of the grid in use (codegen::GpuGrid)
  // The bounded objects' hull for shadow rays (shaders/sdf/hull.glsl), and the unbounded
  // objects it does not cover (the straight-line program's all; the templates' unhoisted).
  codegen::ObjectsHull objects_hull;
  uint32_t unbounded_objects = 0;
  uint64_t tables_topology = 0;
  bool tables_valid = false;
  Program raymarch, probe;
  std::string vertex_source, raymarch_source;  // of the programs now serving
  // Template programs linked before, by fragment source, newest last: a scene whose set of
  // shapes comes back (a primitive added bare, then moved into a transform) finds its
  // program here instead of compiling again. Owned here; `raymarch`/`probe` may be one.
  struct CachedPrograms {
    std::string raymarch_source, probe_source;
    Program raymarch, probe;
  };
  std::vector<CachedPrograms> program_cache;
  static constexpr size_t kProgramCacheSize = 6;
  bool serving_cached = false;  // raymarch/probe belong to program_cache
  bool custom_raymarch = false;  // raymarch is a custom shader's, owned here even then
  void drop_serving() {
    if (!serving_cached || custom_raymarch) {
      if (raymarch.id) gl.DeleteProgram(raymarch.id);
    }
    if (!serving_cached && probe.id) gl.DeleteProgram(probe.id);
    custom_raymarch = false;
  }
  // Frame targets, resized on demand: `targets` at the frame's size, `supersampled` at
  // twice it (ViewOptions::supersample), created only when first asked for.
  struct Targets {
    GLuint fbo = 0, color_tex = 0, id_tex = 0, depth_tex = 0;
    int w = 0, h = 0;
  };
  Targets targets, supersampled;
  // The same for tiles (ViewOptions::region), kept apart, so that frames drawn between
  // two tiles of a still leave them alone.
  Targets region_targets, region_supersampled;
  void release_targets(Targets& t) {
    if (!t.fbo) return;
    gl.DeleteFramebuffers(1, &t.fbo);
    GLuint texs[3] = {t.color_tex, t.id_tex, t.depth_tex};
    gl.DeleteTextures(3, texs);
    t = Targets();
  }

  std::string shader_log(GLuint shader) {
    GLint len = 0;
    gl.GetShaderiv(shader, GL_INFO_LOG_LENGTH, &len);
    std::string log(size_t(std::max(len, 1)), '\0');
    gl.GetShaderInfoLog(shader, len, nullptr, log.data());
    log.resize(std::strlen(log.c_str()));
    return log;
  }

  // The shader, or the compiler's log prefixed with the stage.
  scene::Result<GLuint> compile(GLenum type, const std::string& source) {
    GLuint s = gl.CreateShader(type);
    const char* text = source.c_str();
    const GLint length = GLint(source.size());
    gl.ShaderSource(s, 1, &text, &length);
    gl.CompileShader(s);
    GLint ok = GL_FALSE;
    gl.GetShaderiv(s, GL_COMPILE_STATUS, &ok);
    if (!ok) {
      std::string log =
          (type == GL_VERTEX_SHADER ? "vertex shader: " : "fragment shader: ") + shader_log(s);
      gl.DeleteShader(s);
      return scene::Status::precondition(std::move(log));
    }
    return s;
  }

  // The linked program, or the compiler's or linker's log in full (codegen::parse_compile_log
  // reads it).
  scene::Result<Program> link(const std::string& vs_src, const std::string& fs_src) {
    scene::Result<GLuint> vs_compiled = compile(GL_VERTEX_SHADER, vs_src);
    if (!vs_compiled.ok()) return vs_compiled.status();
    const GLuint vs = vs_compiled.value();
    scene::Result<GLuint> fs_compiled = compile(GL_FRAGMENT_SHADER, fs_src);
    if (!fs_compiled.ok()) {
      gl.DeleteShader(vs);
      return fs_compiled.status();
    }
    const GLuint fs = fs_compiled.value();
    GLuint p = gl.CreateProgram();
    gl.AttachShader(p, vs);
    gl.AttachShader(p, fs);
    gl.LinkProgram(p);
    gl.DeleteShader(vs);
    gl.DeleteShader(fs);
    GLint ok = GL_FALSE;
    gl.GetProgramiv(p, GL_LINK_STATUS, &ok);
    if (!ok) {
      GLint len = 0;
      gl.GetProgramiv(p, GL_INFO_LOG_LENGTH, &len);
      std::string text(size_t(std::max(len, 1)), '\0');
      gl.GetProgramInfoLog(p, len, nullptr, text.data());
      gl.DeleteProgram(p);
      return scene::Status::precondition("link: " + std::string(text.c_str()));
    }
    Program r;
    r.id = p;
    auto loc = [&](const char* name) { return gl.GetUniformLocation(p, name); };
    r.resolution = loc("u_resolution");
    r.eye = loc("u_eye");
    r.forward = loc("u_forward");
    r.right = loc("u_right");
    r.up = loc("u_up");
    r.tan_half_fov = loc("u_tan_half_fov");
    r.orthographic = loc("u_orthographic");
    r.ortho_height = loc("u_ortho_height");
    r.near_plane = loc("u_near");
    r.far_plane = loc("u_far");
    r.max_steps = loc("u_max_steps");
    r.epsilon = loc("u_epsilon");
    r.max_distance = loc("u_max_distance");
    r.step_factor = loc("u_step_factor");
    r.normal_h = loc("u_normal_h");
    r.shadow_steps = loc("u_shadow_steps");
    r.ao_samples = loc("u_ao_samples");
    r.ao_step = loc("u_ao_step");
    r.ao_k1 = loc("u_ao_k1");
    r.ao_k2 = loc("u_ao_k2");
    r.deceleration = loc("u_deceleration");
    r.view_mode = loc("u_view_mode");
    r.points = loc("u_points");
    r.params = loc(codegen::kParamArrayName);
    r.objects = loc("dfm_objects");
    r.cells = loc("dfm_cells");
    r.lists = loc("dfm_lists");
    r.leaf_table = loc("u_leaf_table");
    r.unbounded = loc("u_unbounded");
    r.hoisted = loc("u_hoisted");
    r.grid_lo = loc("u_grid_lo");
    r.hull_lo = loc("u_hull_lo");
    r.hull_hi = loc("u_hull_hi");
    r.grid_cell = loc("u_grid_cell");
    r.grid_dims = loc("u_grid_dims");
    r.outside_kappa = loc("u_outside_kappa");
    r.unbounded_objects = loc("u_unbounded_objects");
    r.grid_hull_lo = loc("u_grid_hull_lo");
    r.grid_hull_hi = loc("u_grid_hull_hi");
    return r;
  }

  void ensure_targets(Targets& t, int w, int h) {
    if (t.fbo && w == t.w && h == t.h) return;
    if (!t.fbo) {
      gl.GenFramebuffers(1, &t.fbo);
      gl.GenTextures(1, &t.color_tex);
      gl.GenTextures(1, &t.id_tex);
      gl.GenTextures(1, &t.depth_tex);
    }
    auto setup = [&](GLuint tex, GLint internal, GLenum format, GLenum type) {
      gl.BindTexture(GL_TEXTURE_2D, tex);
      gl.TexImage2D(GL_TEXTURE_2D, 0, internal, w, h, 0, format, type, nullptr);
      // Ids and depth must never be interpolated (§5.5): nearest everywhere.
      gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
      gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    };
    setup(t.color_tex, GL_RGBA8, GL_RGBA, GL_UNSIGNED_BYTE);
    setup(t.id_tex, GL_R32UI, GL_RED_INTEGER, GL_UNSIGNED_INT);
    setup(t.depth_tex, GL_DEPTH_COMPONENT32F, GL_DEPTH_COMPONENT, GL_FLOAT);
    gl.BindFramebuffer(GL_FRAMEBUFFER, t.fbo);
    gl.FramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, t.color_tex, 0);
    gl.FramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT1, GL_TEXTURE_2D, t.id_tex, 0);
    gl.FramebufferTexture2D(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_TEXTURE_2D, t.depth_tex, 0);
    const GLenum buffers[2] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1};
    gl.DrawBuffers(2, buffers);
    t.w = w;
    t.h = h;
  }

  // The supersampling resolve (§5.5), from `s` (2w x 2h) into `d` (w x h); with the
  // scissor test on, only the scissor's pixels change, each exactly as in a whole
  // resolve (the blit's rectangles are the frame's either way). At exactly 2:1 a linear
  // blit samples each destination pixel at the shared corner of its 2x2 source block, so
  // colour is the block's mean; ids (an integer format, where only nearest is allowed)
  // and depth take one sample of the block, never a blend: a blended id would name
  // another object, a blended depth lies between surfaces.
  void resolve_supersampled(const Targets& s, const Targets& d, int w, int h) {
    gl.BindFramebuffer(GL_READ_FRAMEBUFFER, s.fbo);
    gl.BindFramebuffer(GL_DRAW_FRAMEBUFFER, d.fbo);
    const GLenum color_only[2] = {GL_COLOR_ATTACHMENT0, GL_NONE};
    const GLenum id_only[2] = {GL_NONE, GL_COLOR_ATTACHMENT1};
    const GLenum both[2] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1};
    gl.ReadBuffer(GL_COLOR_ATTACHMENT0);
    gl.DrawBuffers(2, color_only);
    gl.BlitFramebuffer(0, 0, 2 * w, 2 * h, 0, 0, w, h, GL_COLOR_BUFFER_BIT, GL_LINEAR);
    gl.ReadBuffer(GL_COLOR_ATTACHMENT1);
    gl.DrawBuffers(2, id_only);
    gl.BlitFramebuffer(0, 0, 2 * w, 2 * h, 0, 0, w, h, GL_COLOR_BUFFER_BIT, GL_NEAREST);
    gl.BlitFramebuffer(0, 0, 2 * w, 2 * h, 0, 0, w, h, GL_DEPTH_BUFFER_BIT, GL_NEAREST);
    gl.DrawBuffers(2, both);
    gl.BindFramebuffer(GL_FRAMEBUFFER, d.fbo);
  }

  // -- the overlay pass (grid, manipulators, axes: scene/overlay.h) --
  GLuint overlay_program = 0, overlay_vao = 0, overlay_vbo = 0;
  GLint ov_view = -1, ov_projection = -1, ov_orthographic = -1, ov_near = -1, ov_far = -1,
        ov_bias = -1, ov_surface_normal = -1, ov_march_epsilon = -1, ov_eye = -1, ov_forward = -1;
  std::string overlay_error;  // a failed link is not retried

  // -- the selection outline (§5.6), drawn from the id target into the colour target --
  GLuint outline_program = 0, outline_fbo = 0, outline_fbo_color = 0;
  GLint ol_ids = -1, ol_selected = -1, ol_handle_base = -1;
  std::string outline_error;

  // Yellow where the id target changes between `selected` and anything else, two pixels
  // wide; manipulator handles (drawn over the object) are neither inside nor outside. The
  // pass writes colour through a framebuffer that holds only the colour target, so the
  // id target it samples is not attached while it draws (no feedback loop).
  scene::Status draw_outline(uint32_t selected, int width, int height) {
    if (!outline_program) {
      if (!outline_error.empty()) return scene::Status::precondition(outline_error);
      scene::Result<Program> linked = link(std::string(shader_sources::find("fullscreen.vert")),
                                           std::string(shader_sources::find("outline.frag")));
      if (!linked.ok()) {
        outline_error = "outline shader: " + linked.status().message();
        return scene::Status::precondition(outline_error);
      }
      const Program& p = linked.value();
      outline_program = p.id;
      ol_ids = gl.GetUniformLocation(p.id, "u_ids");
      ol_selected = gl.GetUniformLocation(p.id, "u_selected");
      ol_handle_base = gl.GetUniformLocation(p.id, "u_handle_base");
      gl.GenFramebuffers(1, &outline_fbo);
    }
    gl.BindFramebuffer(GL_FRAMEBUFFER, outline_fbo);
    if (outline_fbo_color != targets.color_tex) {
      gl.FramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D,
                              targets.color_tex, 0);
      outline_fbo_color = targets.color_tex;
    }
    gl.Viewport(0, 0, width, height);
    gl.Disable(GL_DEPTH_TEST);
    gl.Disable(GL_BLEND);
    gl.ColorMaski(0, GL_TRUE, GL_TRUE, GL_TRUE, GL_FALSE);  // alpha stays the tracer's
    gl.UseProgram(outline_program);
    gl.ActiveTexture(GL_TEXTURE0);
    gl.BindTexture(GL_TEXTURE_2D, targets.id_tex);
    gl.Uniform1i(ol_ids, 0);
    gl.Uniform1ui(ol_selected, selected);
    gl.Uniform1ui(ol_handle_base, scene::kHandleIdBase);
    gl.BindVertexArray(vao);
    gl.DrawArrays(GL_TRIANGLES, 0, 3);
    gl.BindVertexArray(0);
    gl.BindTexture(GL_TEXTURE_2D, 0);
    gl.ColorMaski(0, GL_TRUE, GL_TRUE, GL_TRUE, GL_TRUE);
    gl.Enable(GL_DEPTH_TEST);
    gl.BindFramebuffer(GL_FRAMEBUFFER, targets.fbo);
    return check_gl_error(gl, "drawing the selection outline");
  }

  scene::Status ensure_overlay_program() {
    if (overlay_program) return {};
    if (!overlay_error.empty()) return scene::Status::precondition(overlay_error);
    scene::Result<Program> linked = link(std::string(shader_sources::find("overlay.vert")),
                                         std::string(shader_sources::find("overlay.frag")));
    if (!linked.ok()) {
      overlay_error = "overlay shader: " + linked.status().message();
      return scene::Status::precondition(overlay_error);
    }
    const Program& p = linked.value();
    overlay_program = p.id;
    ov_view = gl.GetUniformLocation(p.id, "u_view");
    ov_projection = gl.GetUniformLocation(p.id, "u_projection");
    ov_orthographic = gl.GetUniformLocation(p.id, "u_orthographic");
    ov_near = gl.GetUniformLocation(p.id, "u_near");
    ov_far = gl.GetUniformLocation(p.id, "u_far");
    ov_bias = gl.GetUniformLocation(p.id, "u_depth_bias");
    ov_surface_normal = gl.GetUniformLocation(p.id, "u_surface_normal");
    ov_march_epsilon = gl.GetUniformLocation(p.id, "u_march_epsilon");
    ov_eye = gl.GetUniformLocation(p.id, "u_eye");
    ov_forward = gl.GetUniformLocation(p.id, "u_forward");
    gl.GenVertexArrays(1, &overlay_vao);
    gl.GenBuffers(1, &overlay_vbo);
    gl.BindVertexArray(overlay_vao);
    gl.BindBuffer(GL_ARRAY_BUFFER, overlay_vbo);
    const GLsizei stride = sizeof(scene::OverlayVertex);
    gl.EnableVertexAttribArray(0);
    gl.VertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, stride,
                           reinterpret_cast<const void*>(offsetof(scene::OverlayVertex, position)));
    gl.EnableVertexAttribArray(1);
    gl.VertexAttribPointer(1, 4, GL_UNSIGNED_BYTE, GL_TRUE, stride,
                           reinterpret_cast<const void*>(offsetof(scene::OverlayVertex, rgba)));
    gl.EnableVertexAttribArray(2);
    gl.VertexAttribIPointer(2, 1, GL_UNSIGNED_INT, stride,
                            reinterpret_cast<const void*>(offsetof(scene::OverlayVertex, id)));
    gl.BindVertexArray(0);
    return {};
  }

  // Rasterizes the overlay draws into the bound frame targets. Depth is tested against
  // the ray-marched depth but never written, so picking positions stay the scene's.
  scene::Status draw_overlays(const std::vector<scene::OverlayDraw>& draws, int width,
                              int height, float march_epsilon) {
    if (draws.empty()) return {};
    if (scene::Status ready = ensure_overlay_program(); !ready.ok()) return ready;
    gl.UseProgram(overlay_program);
    gl.BindVertexArray(overlay_vao);
    gl.BindBuffer(GL_ARRAY_BUFFER, overlay_vbo);
    gl.DepthMask(GL_FALSE);
    gl.Disable(GL_CULL_FACE);
    for (const scene::OverlayDraw& d : draws) {
      if (d.triangles.empty()) continue;
      const int vw = d.viewport[2] ? d.viewport[2] : width;
      const int vh = d.viewport[3] ? d.viewport[3] : height;
      gl.Viewport(d.viewport[0], d.viewport[1], vw, vh);
      const glm::mat4 view = scene::view_matrix(d.camera);
      const glm::mat4 projection = scene::projection_matrix(d.camera, float(vw) / float(vh));
      gl.UniformMatrix4fv(ov_view, 1, GL_FALSE, &view[0][0]);
      gl.UniformMatrix4fv(ov_projection, 1, GL_FALSE, &projection[0][0]);
      gl.Uniform1i(ov_orthographic, d.camera.projection == scene::Projection::kOrthographic ? 1 : 0);
      gl.Uniform1f(ov_near, d.camera.near_plane);
      gl.Uniform1f(ov_far, d.camera.far_plane);
      gl.Uniform1f(ov_bias, d.depth_bias);
      gl.Uniform3fv(ov_surface_normal, 1, &d.surface_normal[0]);
      gl.Uniform1f(ov_march_epsilon, march_epsilon);
      const glm::vec3 forward = scene::camera_basis(d.camera).forward;
      gl.Uniform3fv(ov_eye, 1, &d.camera.eye[0]);
      gl.Uniform3fv(ov_forward, 1, &forward[0]);
      if (d.depth_test) {
        gl.Enable(GL_DEPTH_TEST);
        gl.DepthFunc(GL_LESS);
      } else {
        gl.Disable(GL_DEPTH_TEST);
      }
      if (d.blend) {
        gl.Enable(GL_BLEND);
        gl.BlendFuncSeparate(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA, GL_ZERO, GL_ONE);
      } else {
        gl.Disable(GL_BLEND);
      }
      const GLboolean c = d.write_color ? GL_TRUE : GL_FALSE, i = d.write_id ? GL_TRUE : GL_FALSE;
      gl.ColorMaski(0, c, c, c, GL_FALSE);
      gl.ColorMaski(1, i, i, i, i);
      gl.BufferData(GL_ARRAY_BUFFER, GLsizeiptr(d.triangles.size() * sizeof(scene::OverlayVertex)),
                    d.triangles.data(), GL_STREAM_DRAW);
      gl.DrawArrays(GL_TRIANGLES, 0, GLsizei(d.triangles.size()));
    }
    gl.ColorMaski(0, GL_TRUE, GL_TRUE, GL_TRUE, GL_TRUE);
    gl.ColorMaski(1, GL_TRUE, GL_TRUE, GL_TRUE, GL_TRUE);
    gl.Disable(GL_BLEND);
    gl.Enable(GL_DEPTH_TEST);
    gl.DepthMask(GL_TRUE);
    gl.Viewport(0, 0, width, height);
    gl.BindVertexArray(0);
    return check_gl_error(gl, "drawing overlays");
  }

  // A templates program's parameters: the scene's, then the identity rigid transform that
  // places objects under none (codegen::find_templates, identity_rigid_base).
  void upload_template_params(const std::vector<glm::vec4>& scene_params) {
    std::vector<glm::vec4> with_identity;
    with_identity.reserve(scene_params.size() + codegen::kIdentityRigidSlots);
    with_identity.assign(scene_params.begin(), scene_params.end());
    with_identity.push_back(glm::vec4(0.0f, 0.0f, 0.0f, 1.0f));
    with_identity.push_back(glm::vec4(0.0f));
    static_assert(codegen::kIdentityRigidSlots == 2);
    params.upload(gl, GL_RGBA32F, with_identity.data(), with_identity.size() * sizeof(glm::vec4));
  }

  // Points `p`'s samplers at the scene's buffer textures and sets the table offsets.
  void bind_scene(const Program& p) {
    // Each only where the program reads it (the straight-line program reads none of the
    // tables; a probe of templates without leaf lookups reads no object table).
    params.bind(gl, kParamTextureUnit, p.params, image_loads);
    objects.bind(gl, kObjectTextureUnit, p.objects, image_loads);
    cells.bind(gl, kCellTextureUnit, p.cells, image_loads);
    lists.bind(gl, kListTextureUnit, p.lists, image_loads);
    gl.Uniform1i(p.leaf_table, leaf_table);
    gl.Uniform1i(p.unbounded, int(outside));
    gl.Uniform1i(p.hoisted, int(hoisted));
    gl.Uniform3f(p.grid_lo, grid.lo.x, grid.lo.y, grid.lo.z);
    gl.Uniform3f(p.grid_hull_lo, grid.hull_lo.x, grid.hull_lo.y, grid.hull_lo.z);
    gl.Uniform3f(p.grid_hull_hi, grid.hull_hi.x, grid.hull_hi.y, grid.hull_hi.z);
    gl.Uniform3f(p.hull_lo, objects_hull.lo.x, objects_hull.lo.y, objects_hull.lo.z);
    gl.Uniform3f(p.hull_hi, objects_hull.hi.x, objects_hull.hi.y, objects_hull.hi.z);
    gl.Uniform3f(p.grid_cell, grid.cell.x, grid.cell.y, grid.cell.z);
    gl.Uniform3i(p.grid_dims, grid.dims.x, grid.dims.y, grid.dims.z);
    gl.Uniform1f(p.outside_kappa, std::min(grid.outside_kappa, objects_hull.kappa));
    gl.Uniform1i(p.unbounded_objects, int(unbounded_objects));
  }

  void release() {
    for (BufferTexture* b : {&params, &objects, &cells, &lists}) b->release(gl);
    grids.release();
    images.release();
    if (overlay_program) gl.DeleteProgram(overlay_program);
    if (overlay_vbo) gl.DeleteBuffers(1, &overlay_vbo);
    if (overlay_vao) gl.DeleteVertexArrays(1, &overlay_vao);
    if (outline_program) gl.DeleteProgram(outline_program);
    if (outline_fbo) gl.DeleteFramebuffers(1, &outline_fbo);
    drop_serving();
    for (const CachedPrograms& c : program_cache) {
      gl.DeleteProgram(c.raymarch.id);
      if (c.probe.id) gl.DeleteProgram(c.probe.id);
    }
    for (Targets* t : {&targets, &supersampled, &region_targets, &region_supersampled}) {
      release_targets(*t);
    }
    if (vao) gl.DeleteVertexArrays(1, &vao);
  }
};

Renderer::Renderer(std::unique_ptr<GlContext> context, std::unique_ptr<Impl> impl)
    : context_(std::move(context)), impl_(std::move(impl)) {}

Renderer::~Renderer() {
  if (context_ && context_->make_current().ok()) impl_->release();
}

scene::Result<std::unique_ptr<Renderer>> Renderer::create(BackendKind backend) {
  ContextResult ctx = create_gl_context(backend);
  if (!ctx.context) return scene::Status::precondition("no GL context: " + ctx.error);
  auto impl = std::make_unique<Impl>();
  if (scene::Status loaded = impl->gl.load(*ctx.context); !loaded.ok()) {
    return scene::Status::precondition("GL entry points missing: " + loaded.message());
  }
  GlApi& gl = impl->gl;
  gl.GenVertexArrays(1, &impl->vao);
  GLint max_texels = 0;
  gl.GetIntegerv(GL_MAX_TEXTURE_BUFFER_SIZE, &max_texels);
  GLint major = 0, minor = 0, image_units = 0, fragment_images = 0;
  gl.GetIntegerv(GL_MAJOR_VERSION, &major);
  gl.GetIntegerv(GL_MINOR_VERSION, &minor);
  if (major > 4 || (major == 4 && minor >= 2)) {
    gl.GetIntegerv(GL_MAX_IMAGE_UNITS, &image_units);
    gl.GetIntegerv(GL_MAX_FRAGMENT_IMAGE_UNIFORMS, &fragment_images);
  }
  impl->image_loads = gl.BindImageTexture != nullptr && image_units > kListTextureUnit &&
                      fragment_images >= 4;
  (void)gl.GetError();  // a 3.3 context may refuse the queries above
  std::unique_ptr<Renderer> r(new Renderer(std::move(ctx.context), std::move(impl)));
  r->max_param_slots_ = max_texels;
  return r;
}

scene::Status Renderer::set_programs(const ProgramSources& sources) {
  if (int(sources.param_slots) > max_param_slots_) {
    return scene::Status::precondition("the scene needs " + std::to_string(sources.param_slots) +
                                       " parameter slots; this GL allows " +
                                       std::to_string(max_param_slots_));
  }
  const auto start = Clock::now();
  scene::Result<Program> raymarch_linked = impl_->link(sources.vertex, sources.raymarch_fragment);
  if (!raymarch_linked.ok()) return raymarch_linked.status();
  const Program raymarch = raymarch_linked.value();
  Program probe;
  if (!sources.probe_fragment.empty()) {
    scene::Result<Program> probe_linked = impl_->link(sources.vertex, sources.probe_fragment);
    if (!probe_linked.ok()) {
      impl_->gl.DeleteProgram(raymarch.id);
      return probe_linked.status();
    }
    probe = probe_linked.value();
  }
  impl_->gl.Finish();
  last_compile_ms_ = ms_since(start);
  impl_->drop_serving();
  impl_->serving_cached = false;
  impl_->raymarch = raymarch;
  impl_->probe = probe;
  impl_->param_slots = sources.param_slots;
  impl_->evaluation = codegen::SceneEvaluation::kStraightLine;  // set_scene says otherwise
  impl_->raymarch_source = sources.raymarch_fragment;
  impl_->vertex_source = sources.vertex;
  ++program_generation_;
  return {};
}

scene::Status Renderer::set_raymarch_fragment(const std::string& fragment) {
  if (!impl_->raymarch.id) return scene::Status::precondition("no scene program is loaded");
  if (scene::Status current = context_->make_current(); !current.ok()) return current;
  const auto start = Clock::now();
  scene::Result<Program> linked = impl_->link(impl_->vertex_source, fragment);
  if (!linked.ok()) return linked.status();
  const Program raymarch = linked.value();
  // A straight-line shader reads the slots of the scene it was generated for: one made
  // for another topology would show other parameters (a buffer texture reads zeros past
  // its end, never outside memory). Its slot count says which scene that was.
  GlApi& gl = impl_->gl;
  const size_t marker = fragment.find(codegen::kParamSlotsDefine);
  if (marker != std::string::npos && impl_->evaluation == codegen::SceneEvaluation::kStraightLine) {
    const unsigned long slots = std::strtoul(fragment.c_str() + marker + std::strlen(codegen::kParamSlotsDefine), nullptr, 10);
    if (slots != impl_->param_slots) {
      gl.DeleteProgram(raymarch.id);
      return scene::Status::precondition(
          "the shader's parameter block holds " + std::to_string(slots) + " slots; the scene's holds " +
          std::to_string(impl_->param_slots) + " (was the shader generated for another version of the scene?)");
    }
  }
  gl.Finish();
  last_compile_ms_ = ms_since(start);
  if (!impl_->serving_cached || impl_->custom_raymarch) impl_->gl.DeleteProgram(impl_->raymarch.id);
  impl_->custom_raymarch = impl_->serving_cached;
  impl_->raymarch = raymarch;
  impl_->raymarch_source = fragment;
  ++program_generation_;
  return {};
}

bool Renderer::image_loads() const { return impl_->image_loads; }

const std::string& Renderer::raymarch_fragment_source() const { return impl_->raymarch_source; }

codegen::GeneratorOptions Renderer::generator_options() const {
  codegen::GeneratorOptions o;
  o.param_access = context_->info().software ? codegen::ParamAccess::kPrivateCopy
                                             : codegen::ParamAccess::kDirect;
  // Image loads where they measured faster (llvmpipe); GPUs keep texel fetches, the path
  // their texture caches are built for, until measured there.
  o.table_access = context_->info().software && impl_->image_loads ? codegen::TableAccess::kImageLoad
                                                                   : codegen::TableAccess::kTexelFetch;
  o.evaluation = codegen::SceneEvaluation::kAuto;
  return o;
}

scene::Status Renderer::set_scene(const scene::FlatScene& flat) {
  return set_scene(flat, generator_options());
}

bool Renderer::needs_compile(const scene::FlatScene& flat) const {
  const codegen::GeneratedShader raymarch =
      codegen::generate_shader(flat, codegen::ShaderVariant::kRaymarch, generator_options());
  // Straight-line programs are compiled for every topology (set_scene).
  if (raymarch.evaluation != codegen::SceneEvaluation::kTemplates) return true;
  if (impl_->raymarch.id && impl_->raymarch_source == raymarch.fragment_source) return false;
  for (const Impl::CachedPrograms& c : impl_->program_cache)
    if (c.raymarch_source == raymarch.fragment_source) return false;
  return true;
}

scene::Status Renderer::set_scene(const scene::FlatScene& flat,
                                  const codegen::GeneratorOptions& options) {
  return load_scene(flat, options, true);
}

scene::Status Renderer::set_scene_programs(const scene::FlatScene& flat) {
  return load_scene(flat, generator_options(), false);
}

scene::Status Renderer::load_scene(const scene::FlatScene& flat, const codegen::GeneratorOptions& options,
                                   bool tables) {
  if (scene::Status current = context_->make_current(); !current.ok()) return current;
  const codegen::GeneratedShader raymarch =
      codegen::generate_shader(flat, codegen::ShaderVariant::kRaymarch, options);
  const codegen::GeneratedShader probe =
      codegen::generate_shader(flat, codegen::ShaderVariant::kProbe, options);
  ProgramSources sources{raymarch.vertex_source, raymarch.fragment_source, probe.fragment_source,
                         raymarch.param_slots};
  const bool interpret = raymarch.evaluation == codegen::SceneEvaluation::kTemplates;
  if (interpret && flat.program.params.size() + codegen::kIdentityRigidSlots > size_t(max_param_slots_)) {
    return scene::Status::precondition("the scene needs " +
                                       std::to_string(flat.program.params.size()) +
                                       " parameter slots; this GL's buffer textures hold " +
                                       std::to_string(max_param_slots_));
  }
  // The templates' source is the same for most topologies (every one of the same shapes):
  // then the programs in use stay, and the edit is an upload (no compile,
  // program_generation unchanged).
  bool same_program = interpret && impl_->evaluation == raymarch.evaluation &&
                      impl_->raymarch.id && impl_->raymarch_source == sources.raymarch_fragment;
  auto& cache = impl_->program_cache;
  const auto cached = std::find_if(cache.begin(), cache.end(), [&](const Impl::CachedPrograms& c) {
    return c.raymarch_source == sources.raymarch_fragment && c.probe_source == sources.probe_fragment;
  });
  // The grid atlas is staged first (an atlas that cannot fit fails like a compile error)
  // and only takes over with the new programs, so a failure keeps the previous pair.
  if (scene::Status staged = impl_->grids.stage(flat.program); !staged.ok()) return staged;
  if (scene::Status staged = impl_->images.stage(flat.program); !staged.ok()) {
    impl_->grids.discard();
    return staged;
  }
  if (!same_program && interpret && cached != cache.end()) {
    // A program linked before: serve it again, no compile (program_generation moves on:
    // another program serves).
    impl_->drop_serving();
    impl_->raymarch = cached->raymarch;
    impl_->probe = cached->probe;
    impl_->raymarch_source = cached->raymarch_source;
    impl_->vertex_source = sources.vertex;
    impl_->serving_cached = true;
    last_compile_ms_ = 0;
    ++program_generation_;
    same_program = true;
  }
  if (!same_program) {
    if (scene::Status compiled = set_programs(sources); !compiled.ok()) {
      impl_->grids.discard();
      impl_->images.discard();
      return compiled;
    }
  }
  if (interpret && !impl_->serving_cached) {
    // Keep the new template program for later (cache owns it from now on).
    if (cache.size() >= Impl::kProgramCacheSize) {
      impl_->gl.DeleteProgram(cache.front().raymarch.id);
      if (cache.front().probe.id) impl_->gl.DeleteProgram(cache.front().probe.id);
      cache.erase(cache.begin());
    }
    cache.push_back({sources.raymarch_fragment, sources.probe_fragment, impl_->raymarch, impl_->probe});
    impl_->serving_cached = true;
  }
  impl_->grids.commit();
  impl_->images.commit();
  impl_->evaluation = raymarch.evaluation;
  if (!interpret) impl_->param_slots = raymarch.param_slots;
  impl_->tables_valid = false;
  if (interpret && !tables) {
    // Zero texels for each table: no candidates anywhere (grid dims 0, no unbounded list).
    const glm::uvec4 empty[3] = {};
    for (BufferTexture* b : {&impl_->objects, &impl_->cells, &impl_->lists})
      b->upload(impl_->gl, GL_RGBA32UI, empty, sizeof empty);
    impl_->grid = codegen::CandidateGrid{};
    impl_->hoisted = impl_->outside = 0;
    impl_->objects_hull = codegen::ObjectsHull{};
    impl_->unbounded_objects = 0;
    impl_->leaf_table = 0;
    impl_->upload_template_params(flat.program.params);
    return {};
  }
  if (interpret) {
    impl_->templates = codegen::find_templates(flat);
    impl_->hoisting = raymarch.hoisting;  // the serving program's: its source says the same
    const codegen::ObjectTables tables = codegen::object_tables(flat, impl_->templates);
    impl_->objects.upload(impl_->gl, GL_RGBA32UI, tables.texels.data(), tables.texels.size() * sizeof(glm::uvec4));
    impl_->leaf_table = tables.leaf_table;
    impl_->tables_topology = flat.topology_revision;
    impl_->tables_valid = true;
  }
  return upload_parameters(flat);
}

scene::Status Renderer::upload_parameters(const scene::FlatScene& flat) {
  const std::vector<glm::vec4>& params = flat.program.params;
  GlApi& gl = impl_->gl;
  if (impl_->evaluation == codegen::SceneEvaluation::kTemplates) {
    if (!impl_->tables_valid || impl_->tables_topology != flat.topology_revision) {
      return scene::Status::precondition(
          "the parameters are for topology " + std::to_string(flat.topology_revision) +
          "; the object tables are for " + std::to_string(impl_->tables_topology));
    }
    impl_->grid = codegen::build_candidate_grid(flat.program, scene::scene_lipschitz(flat));
    codegen::CandidateGrid& g = impl_->grid;
    const codegen::GpuGrid packed = codegen::pack_grid(g, impl_->templates, impl_->hoisting);
    impl_->hoisted = packed.hoisted;
    impl_->outside = packed.outside;
    impl_->objects_hull = codegen::objects_hull(flat.program);
    impl_->unbounded_objects = packed.unhoisted;
    impl_->cells.upload(gl, GL_RGBA32UI, packed.cells.data(), packed.cells.size() * sizeof(glm::uvec4));
    impl_->lists.upload(gl, GL_RGBA32UI, packed.entries.data(), packed.entries.size() * sizeof(glm::uvec4));
    g.cells = {};
    g.lists = {};
    impl_->upload_template_params(params);
    return {};
  } else if (params.size() != impl_->param_slots) {
    return scene::Status::precondition("parameter buffer has " + std::to_string(params.size()) +
                                       " slots; the program expects " +
                                       std::to_string(impl_->param_slots));
  }
  impl_->params.upload(gl, GL_RGBA32F, params.data(), params.size() * sizeof(glm::vec4));
  // The hull follows the parameters, as the culling bounds do (shadow rays stop beyond it).
  impl_->objects_hull = codegen::objects_hull(flat.program);
  impl_->grid = codegen::CandidateGrid{};
  impl_->unbounded_objects = impl_->objects_hull.unbounded;
  return {};
}

codegen::SceneEvaluation Renderer::evaluation() const { return impl_->evaluation; }

void Renderer::release_region_targets() {
  if (!context_->make_current().ok()) return;
  impl_->release_targets(impl_->region_targets);
  impl_->release_targets(impl_->region_supersampled);
}

size_t Renderer::grid_memory_bytes() const { return impl_->grids.memory_bytes(); }
uint64_t Renderer::grid_uploads() const { return impl_->grids.upload_count(); }
size_t Renderer::image_memory_bytes() const { return impl_->images.memory_bytes(); }
uint64_t Renderer::image_uploads() const { return impl_->images.upload_count(); }

scene::Status Renderer::render(const scene::Camera& camera, const scene::RenderSettings& s,
                               int width, int height, Frame* frame,
                               const std::vector<scene::OverlayDraw>* overlays,
                               const ViewOptions& view) {
  if (!impl_->raymarch.id) return scene::Status::precondition("no scene program is loaded");
  if (width < 1 || height < 1 || width > kMaxFrameSide || height > kMaxFrameSide) {
    return scene::Status::invalid("frame size " + std::to_string(width) + "x" +
                                  std::to_string(height) + " is outside [1, " +
                                  std::to_string(kMaxFrameSide) + "]");
  }
  const PixelRect& region = view.region;
  const bool tile = region.width > 0;
  if (tile && (region.x < 0 || region.y < 0 || region.height < 1 ||
               region.x + region.width > width || region.y + region.height > height)) {
    return scene::Status::invalid("tile (" + std::to_string(region.x) + ", " +
                                  std::to_string(region.y) + ", " + std::to_string(region.width) +
                                  "x" + std::to_string(region.height) + ") is not inside the " +
                                  std::to_string(width) + "x" + std::to_string(height) + " frame");
  }
  if (tile && ((overlays && !overlays->empty()) || view.outline != 0)) {
    return scene::Status::invalid("a tile is drawn without overlays or outline");
  }
  if (scene::Status current = context_->make_current(); !current.ok()) return current;
  GlApi& gl = impl_->gl;
  // Ray-marched at (rw, rh): the frame's size, or twice it when supersampling.
  const int ss = (view.supersample >= 2 && 2 * width <= kMaxFrameSide &&
                  2 * height <= kMaxFrameSide) ? 2 : 1;
  const int rw = width * ss, rh = height * ss;
  // The part drawn, in GL pixels of the frame (rows bottom-up): all of it, or the tile.
  const PixelRect part = tile ? PixelRect{region.x, height - region.y - region.height,
                                          region.width, region.height}
                              : PixelRect{0, 0, width, height};
  Impl::Targets& targets = tile ? impl_->region_targets : impl_->targets;
  Impl::Targets& supersampled = tile ? impl_->region_supersampled : impl_->supersampled;
  if (tile) {
    // Grown, never shrunk: the frame sits in the bottom-left corner. The supersampled one
    // is the frame's size exactly, for the resolve's nearest samples of ids and depth
    // depend on the source texture's size.
    impl_->ensure_targets(targets, std::max(width, targets.w), std::max(height, targets.h));
    if (ss > 1) impl_->ensure_targets(supersampled, rw, rh);
  } else {
    impl_->ensure_targets(targets, width, height);
    if (ss > 1) impl_->ensure_targets(supersampled, rw, rh);
  }
  gl.BindFramebuffer(GL_FRAMEBUFFER, ss > 1 ? supersampled.fbo : targets.fbo);
  gl.Viewport(0, 0, rw, rh);
  // A tile's clears and draws stay inside it (glClearBuffer* obey the scissor).
  if (tile) {
    gl.Enable(GL_SCISSOR_TEST);
    gl.Scissor(part.x * ss, part.y * ss, part.width * ss, part.height * ss);
  }
  const GLuint zero_id[4] = {0, 0, 0, 0};
  const GLfloat black[4] = {0, 0, 0, 1};
  gl.ClearBufferfv(GL_COLOR, 0, black);
  gl.ClearBufferuiv(GL_COLOR, 1, zero_id);
  gl.ClearBufferfi(GL_DEPTH_STENCIL, 0, 1.0f, 0);
  gl.Enable(GL_DEPTH_TEST);
  gl.DepthFunc(GL_ALWAYS);  // the ray marcher writes every pixel's depth itself
  gl.DepthMask(GL_TRUE);

  const Program& p = impl_->raymarch;
  const scene::CameraBasis b = scene::camera_basis(camera);
  gl.UseProgram(p.id);
  gl.Uniform2f(p.resolution, float(rw), float(rh));
  gl.Uniform3f(p.eye, camera.eye.x, camera.eye.y, camera.eye.z);
  gl.Uniform3f(p.forward, b.forward.x, b.forward.y, b.forward.z);
  gl.Uniform3f(p.right, b.right.x, b.right.y, b.right.z);
  gl.Uniform3f(p.up, b.up.x, b.up.y, b.up.z);
  gl.Uniform1f(p.tan_half_fov, std::tan(glm::radians(camera.fov_y_degrees) * 0.5f));
  gl.Uniform1i(p.orthographic, camera.projection == scene::Projection::kOrthographic ? 1 : 0);
  gl.Uniform1f(p.ortho_height, camera.ortho_height);
  gl.Uniform1f(p.near_plane, camera.near_plane);
  gl.Uniform1f(p.far_plane, camera.far_plane);
  gl.Uniform1i(p.max_steps, s.max_steps);
  gl.Uniform1f(p.epsilon, s.epsilon);
  gl.Uniform1f(p.max_distance, s.max_distance);
  gl.Uniform1f(p.step_factor, s.step_factor);
  gl.Uniform1f(p.normal_h, s.normal_h);
  gl.Uniform1i(p.shadow_steps, s.shadow_steps);
  gl.Uniform1i(p.ao_samples, s.ao_samples);
  gl.Uniform1f(p.ao_step, s.ao_step);
  gl.Uniform1f(p.ao_k1, s.ao_k1);
  gl.Uniform1f(p.ao_k2, s.ao_k2);
  gl.Uniform1f(p.deceleration, s.deceleration);  // Fig. 4.4, §4.2.2
  gl.Uniform1i(p.view_mode, int(view.mode));      // -1 (a custom shader without it): no-op
  impl_->bind_scene(p);
  impl_->grids.bind(p.id);
  impl_->images.bind(p.id);
  gl.BindVertexArray(impl_->vao);
  const auto start = Clock::now();
  frame->abandoned = false;
  frame->abandoned_at_row = 0;
  if (frame_budget_ms_ <= 0) {
    gl.DrawArrays(GL_TRIANGLES, 0, 3);
    gl.Finish();
  } else {
    // Bands from the top of the part down (GL rows run bottom-up), so an abandoned frame
    // shows its finished part where the viewer expects the picture to start.
    constexpr int kBands = 16;
    const int part_rows = part.height * ss, part_top = (part.y + part.height) * ss;
    const int band = std::max(1, (part_rows + kBands - 1) / kBands);
    gl.Enable(GL_SCISSOR_TEST);
    for (int top = 0; top < part_rows; top += band) {
      if (ms_since(start) > frame_budget_ms_) {
        frame->abandoned = true;
        frame->abandoned_at_row = top / ss;
        break;
      }
      const int rows = std::min(band, part_rows - top);
      gl.Scissor(part.x * ss, part_top - top - rows, part.width * ss, rows);
      gl.DrawArrays(GL_TRIANGLES, 0, 3);
      gl.Finish();
    }
  }
  if (ss > 1) {
    // Blits obey the scissor: a tile's resolve writes the tile's pixels alone.
    if (tile) {
      gl.Enable(GL_SCISSOR_TEST);
      gl.Scissor(part.x, part.y, part.width, part.height);
    } else {
      gl.Disable(GL_SCISSOR_TEST);
    }
    impl_->resolve_supersampled(supersampled, targets, width, height);
    gl.Viewport(0, 0, width, height);
    gl.Finish();
  }
  gl.Disable(GL_SCISSOR_TEST);
  frame->render_ms = ms_since(start);
  gl.DepthFunc(GL_LESS);
  if (overlays) {
    if (scene::Status drawn = impl_->draw_overlays(*overlays, width, height, s.epsilon); !drawn.ok()) return drawn;
  }
  if (view.outline != 0) {
    if (scene::Status drawn = impl_->draw_outline(view.outline, width, height); !drawn.ok()) return drawn;
  }

  // What is read back: the frame, or the tile (then the frame is the tile's pixels).
  width = part.width;
  height = part.height;
  frame->width = width;
  frame->height = height;
  const size_t n = size_t(width) * size_t(height);
  frame->rgba.resize(n * 4);  // reuses the caller's buffers frame after frame
  frame->ids.resize(n);
  frame->depth.resize(n);
  gl.BindFramebuffer(GL_FRAMEBUFFER, targets.fbo);
  gl.PixelStorei(GL_PACK_ALIGNMENT, 1);
  gl.ReadBuffer(GL_COLOR_ATTACHMENT0);
  gl.ReadPixels(part.x, part.y, width, height, GL_RGBA, GL_UNSIGNED_BYTE, frame->rgba.data());
  gl.ReadBuffer(GL_COLOR_ATTACHMENT1);
  gl.ReadPixels(part.x, part.y, width, height, GL_RED_INTEGER, GL_UNSIGNED_INT, frame->ids.data());
  gl.ReadPixels(part.x, part.y, width, height, GL_DEPTH_COMPONENT, GL_FLOAT, frame->depth.data());
  // GL rows run bottom-up; frames are top row first: flip in place.
  for (int y = 0; y < height / 2; ++y) {
    const size_t a = size_t(y) * size_t(width), b = size_t(height - 1 - y) * size_t(width);
    std::swap_ranges(frame->rgba.begin() + long(a * 4), frame->rgba.begin() + long((a + size_t(width)) * 4),
                     frame->rgba.begin() + long(b * 4));
    std::swap_ranges(frame->ids.begin() + long(a), frame->ids.begin() + long(a + size_t(width)),
                     frame->ids.begin() + long(b));
    std::swap_ranges(frame->depth.begin() + long(a), frame->depth.begin() + long(a + size_t(width)),
                     frame->depth.begin() + long(b));
  }
  return check_gl_error(gl, "rendering");
}

scene::Status Renderer::probe(const std::vector<glm::vec3>& points, std::vector<glm::vec2>* out) {
  if (!impl_->probe.id) return scene::Status::precondition("no probe program is loaded");
  if (scene::Status current = context_->make_current(); !current.ok()) return current;
  out->clear();
  if (points.empty()) return {};
  GlApi& gl = impl_->gl;
  // Points go into a square-ish RGBA32F texture, one texel per point.
  const int w = int(std::min<size_t>(points.size(), 1024));
  const int h = int((points.size() + size_t(w) - 1) / size_t(w));
  if (h > kMaxFrameSide) return scene::Status::invalid("too many points for one probe");
  std::vector<float> texels(size_t(w) * size_t(h) * 4, 0.0f);
  for (size_t i = 0; i < points.size(); ++i) {
    texels[i * 4 + 0] = points[i].x;
    texels[i * 4 + 1] = points[i].y;
    texels[i * 4 + 2] = points[i].z;
  }
  GLuint tex[2], fbo;
  gl.GenTextures(2, tex);
  gl.BindTexture(GL_TEXTURE_2D, tex[0]);
  gl.TexImage2D(GL_TEXTURE_2D, 0, GL_RGBA32F, w, h, 0, GL_RGBA, GL_FLOAT, texels.data());
  gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  gl.BindTexture(GL_TEXTURE_2D, tex[1]);
  gl.TexImage2D(GL_TEXTURE_2D, 0, GL_RGBA32F, w, h, 0, GL_RGBA, GL_FLOAT, nullptr);
  gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  gl.GenFramebuffers(1, &fbo);
  gl.BindFramebuffer(GL_FRAMEBUFFER, fbo);
  gl.FramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, tex[1], 0);
  const GLenum buffers[1] = {GL_COLOR_ATTACHMENT0};
  gl.DrawBuffers(1, buffers);
  gl.Disable(GL_DEPTH_TEST);
  gl.Viewport(0, 0, w, h);
  gl.UseProgram(impl_->probe.id);
  gl.ActiveTexture(GL_TEXTURE0);
  gl.BindTexture(GL_TEXTURE_2D, tex[0]);
  gl.Uniform1i(impl_->probe.points, 0);
  impl_->bind_scene(impl_->probe);
  impl_->grids.bind(impl_->probe.id);
  impl_->images.bind(impl_->probe.id);
  gl.BindVertexArray(impl_->vao);
  gl.DrawArrays(GL_TRIANGLES, 0, 3);
  std::vector<float> result(size_t(w) * size_t(h) * 4);
  gl.PixelStorei(GL_PACK_ALIGNMENT, 1);
  gl.ReadBuffer(GL_COLOR_ATTACHMENT0);
  gl.ReadPixels(0, 0, w, h, GL_RGBA, GL_FLOAT, result.data());
  gl.DeleteFramebuffers(1, &fbo);
  gl.DeleteTextures(2, tex);
  out->resize(points.size());
  for (size_t i = 0; i < points.size(); ++i) (*out)[i] = glm::vec2(result[i * 4], result[i * 4 + 1]);
  return check_gl_error(gl, "probing");
}

}  // namespace dfm::render
