// A minimal hand-written sphere tracer: the floor for what dfm's frame code costs on one
// scene (issue 17, "The frame code").
//
// Adapted from ../shared/bench/reference_raymarch.cpp (built there with
// `g++ -O2 reference_raymarch.cpp -o ref -lEGL -lGL`); see ../shared/bench/README.md.
// The scene, the map, the normal, the soft shadow, the AO and the march are that file's,
// character for character. What changed:
//  - Built by CMake (bench/CMakeLists.txt), linking EGL only: every GL entry point is
//    resolved through eglGetProcAddress, as dfm's renderer does (render/gl_api.h).
//  - The shaders are also reachable from bench/frame_code_bench.cpp, which times them
//    next to dfm's renderer in one EGL context (compile with DFM_REFERENCE_NO_MAIN).
//  - The camera. The original's ray, normalize(vec3(uv.x * aspect, uv.y - 0.3, -1.5)),
//    is a sheared (off-axis) frustum that no look-at pinhole camera reproduces, so the
//    images could not be compared pixel by pixel. The adapted shader takes the pinhole
//    camera dfm uses (scene/camera.h: eye, unit forward, right, up, tan(fov_y / 2)) as
//    uniforms; the bench and this program set it to the eye (0, 1.5, 5) looking at the
//    origin, with the original's vertical field of view: its image plane at distance 1.5
//    spans 2 units, so tan(fov_y / 2) = 1 / 1.5 (fov_y = 67.38 degrees). The original
//    shader is kept too (reference_fragment_shader(false)), to show that the camera costs
//    nothing measurable.
#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <GL/glcorearb.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

namespace dfm::bench {

// The camera of the adapted reference (and of the bench's dfm scene): the eye, the point it
// looks at (world up +y) and tan(fov_y / 2).
void reference_camera(float eye[3], float target[3], float* tan_half_fov) {
  const float e[3] = {0.0f, 1.5f, 5.0f}, t[3] = {0.0f, 0.0f, 0.0f};
  for (int i = 0; i < 3; ++i) {
    eye[i] = e[i];
    target[i] = t[i];
  }
  *tan_half_fov = 1.0f / 1.5f;
}

const char* reference_vertex_shader() {
  return "#version 330 core\nout vec2 uv; void main(){ vec2 p = vec2((gl_VertexID<<1)&2, "
         "gl_VertexID&2); uv=p*2.0-1.0; gl_Position=vec4(p*2.0-1.0,0,1);}";
}

// `adapted`: the pinhole camera from uniforms (eye, fwd, right, up, tan_half_fov);
// otherwise the original's ray, verbatim (those uniforms are then unused).
std::string reference_fragment_shader(bool adapted) {
  const std::string head = R"(#version 330 core
in vec2 uv; out vec4 col; uniform vec2 res;
uniform vec3 eye; uniform vec3 fwd; uniform vec3 right; uniform vec3 up; uniform float tan_half_fov;
float sdBox(vec3 p, vec3 b){ vec3 q=abs(p)-b; return length(max(q,0.0))+min(max(q.x,max(q.y,q.z)),0.0);}
float sdTorus(vec3 p, vec2 t){ vec2 q=vec2(length(p.xz)-t.x,p.y); return length(q)-t.y;}
float map(vec3 p){ float d = length(p-vec3(-1.2,0,0))-0.8; d=min(d, sdBox(p-vec3(1.2,0,0), vec3(0.6))); d=min(d, sdTorus(p-vec3(0,0,-1.5), vec2(0.7,0.2))); d=min(d, p.y+1.0); return d;}
vec3 nrm(vec3 p){ vec2 e=vec2(1e-3,0); return normalize(vec3(map(p+e.xyy)-map(p-e.xyy),map(p+e.yxy)-map(p-e.yxy),map(p+e.yyx)-map(p-e.yyx)));}
float shadow(vec3 ro, vec3 rd){ float res=1.0,t=0.02; for(int i=0;i<64&&t<20.0;i++){ float h=map(ro+rd*t); if(h<1e-4) return 0.0; res=min(res,8.0*h/t); t+=h;} return clamp(res,0.0,1.0);}
float ao(vec3 p, vec3 n){ float o=0.0,w=0.5; for(int i=1;i<=5;i++){ float h=0.1*float(i); o+=w*(h-map(p+n*h)); w*=0.5;} return clamp(1.0-3.0*o,0.0,1.0);}
)";
  const std::string ray = adapted
                              ? "void main(){ vec3 ro=eye; vec3 rd=normalize(fwd + "
                                "right*(uv.x*res.x/res.y*tan_half_fov) + up*(uv.y*tan_half_fov));"
                              : "void main(){ vec3 ro=vec3(0,1.5,5); vec3 "
                                "rd=normalize(vec3(uv.x*res.x/res.y, uv.y-0.3, -1.5));";
  const std::string tail =
      R"( float t=0.0; int i; for(i=0;i<128;i++){ float h=map(ro+rd*t); if(h<1e-4||t>50.0) break; t+=h;} 
 if(t>50.0){ col=vec4(0.2,0.3,0.5,1); return;} vec3 p=ro+rd*t; vec3 n=nrm(p); vec3 l=normalize(vec3(2,4,3)); float dif=max(dot(n,l),0.0)*shadow(p,l); col=vec4(vec3(0.1+0.8*dif)*ao(p,n),1);} )";
  return head + ray + tail;
}

}  // namespace dfm::bench

#ifndef DFM_REFERENCE_NO_MAIN
// The original's program: `reference_raymarch [W H] [--original]` prints the compile and
// first-frame time and ms per frame (10 frames, each drawn and read back), writes out.ppm.
namespace {

// clang-format off
#define DFM_REF_GL(X) \
  X(PFNGLCREATESHADERPROC, CreateShader) \
  X(PFNGLSHADERSOURCEPROC, ShaderSource) \
  X(PFNGLCOMPILESHADERPROC, CompileShader) \
  X(PFNGLCREATEPROGRAMPROC, CreateProgram) \
  X(PFNGLATTACHSHADERPROC, AttachShader) \
  X(PFNGLLINKPROGRAMPROC, LinkProgram) \
  X(PFNGLUSEPROGRAMPROC, UseProgram) \
  X(PFNGLGENFRAMEBUFFERSPROC, GenFramebuffers) \
  X(PFNGLBINDFRAMEBUFFERPROC, BindFramebuffer) \
  X(PFNGLFRAMEBUFFERTEXTURE2DPROC, FramebufferTexture2D) \
  X(PFNGLGENVERTEXARRAYSPROC, GenVertexArrays) \
  X(PFNGLBINDVERTEXARRAYPROC, BindVertexArray) \
  X(PFNGLGETSHADERINFOLOGPROC, GetShaderInfoLog) \
  X(PFNGLUNIFORM2FPROC, Uniform2f) \
  X(PFNGLUNIFORM3FPROC, Uniform3f) \
  X(PFNGLUNIFORM1FPROC, Uniform1f) \
  X(PFNGLGETUNIFORMLOCATIONPROC, GetUniformLocation) \
  X(PFNGLGENTEXTURESPROC, GenTextures) \
  X(PFNGLBINDTEXTUREPROC, BindTexture) \
  X(PFNGLTEXIMAGE2DPROC, TexImage2D) \
  X(PFNGLVIEWPORTPROC, Viewport) \
  X(PFNGLDRAWARRAYSPROC, DrawArrays) \
  X(PFNGLREADPIXELSPROC, ReadPixels) \
  X(PFNGLGETSTRINGPROC, GetString)
// clang-format on

struct Gl {
#define DFM_REF_MEMBER(type, name) type name = nullptr;
  DFM_REF_GL(DFM_REF_MEMBER)
#undef DFM_REF_MEMBER
  bool load() {
    bool ok = true;
#define DFM_REF_LOAD(type, name)                                \
  name = reinterpret_cast<type>(eglGetProcAddress("gl" #name)); \
  if (!name) {                                                  \
    std::fprintf(stderr, "missing gl%s\n", #name);              \
    ok = false;                                                 \
  }
    DFM_REF_GL(DFM_REF_LOAD)
#undef DFM_REF_LOAD
    return ok;
  }
};

// Unit forward, right and up of a look-at camera with world up +y, as scene::camera_basis
// computes them (this program links no dfm library).
void look_at_basis(const float eye[3], const float target[3], float f[3], float r[3], float u[3]) {
  for (int i = 0; i < 3; ++i) f[i] = target[i] - eye[i];
  float n = std::sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]);
  for (int i = 0; i < 3; ++i) f[i] /= n;
  r[0] = -f[2];  // forward x (0, 1, 0)
  r[1] = 0.0f;
  r[2] = f[0];
  n = std::sqrt(r[0] * r[0] + r[2] * r[2]);
  r[0] /= n;
  r[2] /= n;
  u[0] = r[1] * f[2] - r[2] * f[1];  // right x forward
  u[1] = r[2] * f[0] - r[0] * f[2];
  u[2] = r[0] * f[1] - r[1] * f[0];
}

}  // namespace

int main(int argc, char** argv) {
  bool original = false;
  std::vector<int> size;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--original") == 0)
      original = true;
    else
      size.push_back(std::atoi(argv[i]));
  }
  const int W = size.size() > 0 ? size[0] : 640, H = size.size() > 1 ? size[1] : 480;
  if (W < 1 || H < 1) {
    std::fprintf(stderr, "usage: reference_raymarch [W H] [--original]\n");
    return 2;
  }
  auto qd = reinterpret_cast<PFNEGLQUERYDEVICESEXTPROC>(eglGetProcAddress("eglQueryDevicesEXT"));
  auto gpd = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(
      eglGetProcAddress("eglGetPlatformDisplayEXT"));
  EGLDisplay dpy = EGL_NO_DISPLAY;
  if (qd && gpd) {
    EGLDeviceEXT devs[8];
    EGLint n = 0;
    qd(8, devs, &n);
    std::printf("egl devices: %d\n", n);
    if (n > 0) dpy = gpd(EGL_PLATFORM_DEVICE_EXT, devs[0], nullptr);
  }
  if (dpy == EGL_NO_DISPLAY && gpd)
    dpy = gpd(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
  EGLint maj, min;
  if (!eglInitialize(dpy, &maj, &min)) {
    std::printf("init fail %x\n", eglGetError());
    return 1;
  }
  std::printf("EGL %d.%d %s\n", maj, min, eglQueryString(dpy, EGL_VENDOR));
  EGLint cfgattr[] = {EGL_SURFACE_TYPE, EGL_PBUFFER_BIT, EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT,
                      EGL_NONE};
  EGLConfig cfg;
  EGLint nc = 0;
  eglChooseConfig(dpy, cfgattr, &cfg, 1, &nc);
  eglBindAPI(EGL_OPENGL_API);
  EGLint ctxattr[] = {EGL_CONTEXT_MAJOR_VERSION,
                      3,
                      EGL_CONTEXT_MINOR_VERSION,
                      3,
                      EGL_CONTEXT_OPENGL_PROFILE_MASK,
                      EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT,
                      EGL_NONE};
  EGLContext ctx = eglCreateContext(dpy, nc ? cfg : nullptr, EGL_NO_CONTEXT, ctxattr);
  if (!ctx) {
    std::printf("ctx fail %x\n", eglGetError());
    return 1;
  }
  if (!eglMakeCurrent(dpy, EGL_NO_SURFACE, EGL_NO_SURFACE, ctx)) {
    std::printf("mc fail\n");
    return 1;
  }
  Gl gl;
  if (!gl.load()) return 1;
  std::printf("GL %s | %s\n", gl.GetString(GL_VERSION), gl.GetString(GL_RENDERER));
  const std::string fs_text = dfm::bench::reference_fragment_shader(!original);
  const char* vs = dfm::bench::reference_vertex_shader();
  const char* fs = fs_text.c_str();
  auto t0 = std::chrono::steady_clock::now();
  GLuint v = gl.CreateShader(GL_VERTEX_SHADER);
  gl.ShaderSource(v, 1, &vs, nullptr);
  gl.CompileShader(v);
  GLuint f = gl.CreateShader(GL_FRAGMENT_SHADER);
  gl.ShaderSource(f, 1, &fs, nullptr);
  gl.CompileShader(f);
  char log[2000] = {0};
  gl.GetShaderInfoLog(f, 2000, nullptr, log);
  if (log[0]) std::printf("log: %s\n", log);
  GLuint p = gl.CreateProgram();
  gl.AttachShader(p, v);
  gl.AttachShader(p, f);
  gl.LinkProgram(p);
  gl.UseProgram(p);
  GLuint tex;
  gl.GenTextures(1, &tex);
  gl.BindTexture(GL_TEXTURE_2D, tex);
  gl.TexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, W, H, 0, GL_RGBA, GL_UNSIGNED_BYTE, nullptr);
  GLuint fb;
  gl.GenFramebuffers(1, &fb);
  gl.BindFramebuffer(GL_FRAMEBUFFER, fb);
  gl.FramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, tex, 0);
  GLuint vao;
  gl.GenVertexArrays(1, &vao);
  gl.BindVertexArray(vao);
  gl.Viewport(0, 0, W, H);
  gl.Uniform2f(gl.GetUniformLocation(p, "res"), float(W), float(H));
  float eye[3], target[3], tan_half_fov;
  dfm::bench::reference_camera(eye, target, &tan_half_fov);
  float fwd[3], right[3], up[3];
  look_at_basis(eye, target, fwd, right, up);
  gl.Uniform3f(gl.GetUniformLocation(p, "eye"), eye[0], eye[1], eye[2]);
  gl.Uniform3f(gl.GetUniformLocation(p, "fwd"), fwd[0], fwd[1], fwd[2]);
  gl.Uniform3f(gl.GetUniformLocation(p, "right"), right[0], right[1], right[2]);
  gl.Uniform3f(gl.GetUniformLocation(p, "up"), up[0], up[1], up[2]);
  gl.Uniform1f(gl.GetUniformLocation(p, "tan_half_fov"), tan_half_fov);
  std::vector<unsigned char> px(size_t(W) * size_t(H) * 4);
  gl.DrawArrays(GL_TRIANGLES, 0, 3);
  gl.ReadPixels(0, 0, W, H, GL_RGBA, GL_UNSIGNED_BYTE, px.data());
  auto t1 = std::chrono::steady_clock::now();
  std::printf("compile+first frame %.1f ms\n",
              std::chrono::duration<double, std::milli>(t1 - t0).count());
  const int N = 10;
  for (int i = 0; i < N; i++) {
    gl.DrawArrays(GL_TRIANGLES, 0, 3);
    gl.ReadPixels(0, 0, W, H, GL_RGBA, GL_UNSIGNED_BYTE, px.data());
  }
  auto t2 = std::chrono::steady_clock::now();
  double ms = std::chrono::duration<double, std::milli>(t2 - t1).count() / N;
  std::printf("%dx%d: %.1f ms/frame (%.1f fps)\n", W, H, ms, 1000 / ms);
  FILE* o = std::fopen("out.ppm", "wb");
  if (!o) return 1;
  std::fprintf(o, "P6 %d %d 255\n", W, H);
  for (int y = H - 1; y >= 0; y--)
    for (int x = 0; x < W; x++) std::fwrite(&px[(size_t(y) * size_t(W) + size_t(x)) * 4], 1, 3, o);
  std::fclose(o);
  return 0;
}
#endif  // DFM_REFERENCE_NO_MAIN
