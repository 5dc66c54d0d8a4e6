// OSMesa backend: Mesa's off-screen software rasterizer (llvmpipe), for machines with no
// usable EGL. libOSMesa is loaded with dlopen(RTLD_LOCAL) and never linked: it exports the
// whole gl* API itself, and linking it would interpose those symbols on the EGL driver's in
// the same process. Every GL entry point goes through OSMesaGetProcAddress instead.
#if DFM_HAVE_OSMESA

// Types and constants only (this pulls in <GL/gl.h>, which is why no other GL header is
// included in this file); the functions are resolved with dlsym.
#include <GL/osmesa.h>
#include <dlfcn.h>

#include <array>
#include <utility>

#include "render/gl_context.h"

namespace dfm::render {
namespace {

using CreateContextAttribsFn = OSMesaContext (*)(const int* attribs, OSMesaContext share);
using MakeCurrentFn = GLboolean (*)(OSMesaContext ctx, void* buffer, GLenum type,
                                    GLsizei width, GLsizei height);
using DestroyContextFn = void (*)(OSMesaContext ctx);
using GetProcAddressFn = OSMESAproc (*)(const char* name);

// The default framebuffer OSMesa binds: tiny, because nothing renders into it (the
// renderer uses its own FBOs), but OSMesaMakeCurrent will not make a context current
// without one.
constexpr GLsizei kBufferSize = 4;

std::string dl_error() {
  const char* text = dlerror();
  return text == nullptr ? std::string("unknown dl error") : std::string(text);
}

class OsMesaContext final : public GlContext {
 public:
  OsMesaContext() { info_.backend = "osmesa"; }

  ~OsMesaContext() override {
    teardown([this] {
      if (context_ != nullptr) destroy_context_(context_);
    });
    // Only now: nothing of the library's may run after this (its glapi stubs included).
    if (library_ != nullptr) dlclose(library_);
  }

  scene::Status make_current() override {
    begin_make_current();
    if (make_current_fn_(context_, buffer_.data(), GL_UNSIGNED_BYTE, kBufferSize,
                         kBufferSize) != GL_TRUE) {
      return scene::Status::precondition("OSMesaMakeCurrent failed");
    }
    end_make_current();
    return {};
  }

  void* get_proc_address(const char* name) override {
    return reinterpret_cast<void*>(get_proc_address_(name));
  }

  // Loads the library, creates a core context (4.5, else 3.3), makes it current and fills
  // info(). Fails with one reason.
  scene::Status init() {
    std::string error;
    for (const char* name : {"libOSMesa.so.8", "libOSMesa.so"}) {
      library_ = dlopen(name, RTLD_NOW | RTLD_LOCAL);
      if (library_ != nullptr) {
        info_.device = name;
        break;
      }
      if (!error.empty()) error += "; ";
      error += dl_error();
    }
    if (library_ == nullptr) return scene::Status::precondition(error);

    for (scene::Status resolved :
         {resolve(&create_context_attribs_, "OSMesaCreateContextAttribs"),
          resolve(&make_current_fn_, "OSMesaMakeCurrent"),
          resolve(&destroy_context_, "OSMesaDestroyContext"),
          resolve(&get_proc_address_, "OSMesaGetProcAddress")}) {
      if (!resolved.ok()) return resolved;
    }

    for (const auto& [major, minor] : {std::pair<int, int>{4, 5}, {3, 3}}) {
      const int attribs[] = {OSMESA_FORMAT, OSMESA_RGBA,
                             OSMESA_DEPTH_BITS, 0,
                             OSMESA_PROFILE, OSMESA_CORE_PROFILE,
                             OSMESA_CONTEXT_MAJOR_VERSION, major,
                             OSMESA_CONTEXT_MINOR_VERSION, minor,
                             0};
      context_ = create_context_attribs_(attribs, nullptr);
      if (context_ != nullptr) break;
    }
    if (context_ == nullptr) {
      return scene::Status::precondition(
          "OSMesaCreateContextAttribs failed for OpenGL 4.5 and 3.3 core");
    }
    if (scene::Status current = make_current(); !current.ok()) return current;
    return query_gl_strings();
  }

 protected:
  // OSMesaMakeCurrent(NULL, NULL, ...) unbinds whatever OSMesa context is current; the
  // bookkeeping only calls this while this one is.
  void release_current() override { make_current_fn_(nullptr, nullptr, 0, 0, 0); }

 private:
  template <typename Fn>
  scene::Status resolve(Fn* out, const char* name) {
    *out = reinterpret_cast<Fn>(dlsym(library_, name));
    if (*out == nullptr) {
      return scene::Status::precondition(std::string(name) + " not found in " + info_.device +
                                         " (Mesa older than 11.2?)");
    }
    return {};
  }

  void* library_ = nullptr;
  OSMesaContext context_ = nullptr;
  CreateContextAttribsFn create_context_attribs_ = nullptr;
  MakeCurrentFn make_current_fn_ = nullptr;
  DestroyContextFn destroy_context_ = nullptr;
  GetProcAddressFn get_proc_address_ = nullptr;
  // The default framebuffer's pixels; the destructor body destroys the context before any
  // member goes, so it never points at freed memory.
  std::array<unsigned char, 4 * kBufferSize * kBufferSize> buffer_{};
};

}  // namespace

namespace detail {

ContextResult create_osmesa_context() {
  auto context = std::make_unique<OsMesaContext>();
  if (scene::Status ready = context->init(); !ready.ok()) {
    return ContextResult{nullptr, "osmesa: " + ready.message() + "\n"};
  }
  return ContextResult{std::move(context), ""};
}

}  // namespace detail
}  // namespace dfm::render

#endif  // DFM_HAVE_OSMESA
