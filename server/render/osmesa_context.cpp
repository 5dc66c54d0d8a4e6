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

  bool make_current(std::string* error) override {
    begin_make_current();
    if (make_current_fn_(context_, buffer_.data(), GL_UNSIGNED_BYTE, kBufferSize,
                         kBufferSize) != GL_TRUE) {
      if (error != nullptr) *error = "OSMesaMakeCurrent failed";
      return false;
    }
    end_make_current();
    return true;
  }

  void* get_proc_address(const char* name) override {
    return reinterpret_cast<void*>(get_proc_address_(name));
  }

  // Loads the library, creates a core context (4.5, else 3.3), makes it current and fills
  // info(). Returns false with one reason in *error.
  bool init(std::string* error) {
    for (const char* name : {"libOSMesa.so.8", "libOSMesa.so"}) {
      library_ = dlopen(name, RTLD_NOW | RTLD_LOCAL);
      if (library_ != nullptr) {
        info_.device = name;
        break;
      }
      if (!error->empty()) *error += "; ";
      *error += dl_error();
    }
    if (library_ == nullptr) return false;
    error->clear();

    if (!resolve(&create_context_attribs_, "OSMesaCreateContextAttribs", error) ||
        !resolve(&make_current_fn_, "OSMesaMakeCurrent", error) ||
        !resolve(&destroy_context_, "OSMesaDestroyContext", error) ||
        !resolve(&get_proc_address_, "OSMesaGetProcAddress", error)) {
      return false;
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
      *error = "OSMesaCreateContextAttribs failed for OpenGL 4.5 and 3.3 core";
      return false;
    }
    return make_current(error) && query_gl_strings(error);
  }

 protected:
  // OSMesaMakeCurrent(NULL, NULL, ...) unbinds whatever OSMesa context is current; the
  // bookkeeping only calls this while this one is.
  void release_current() override { make_current_fn_(nullptr, nullptr, 0, 0, 0); }

 private:
  template <typename Fn>
  bool resolve(Fn* out, const char* name, std::string* error) {
    *out = reinterpret_cast<Fn>(dlsym(library_, name));
    if (*out == nullptr) {
      *error = std::string(name) + " not found in " + info_.device + " (Mesa older than 11.2?)";
      return false;
    }
    return true;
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

std::unique_ptr<GlContext> create_osmesa_context(std::string* log) {
  auto context = std::make_unique<OsMesaContext>();
  std::string error;
  if (!context->init(&error)) {
    *log += "osmesa: " + error + "\n";
    return nullptr;
  }
  return context;
}

}  // namespace detail
}  // namespace dfm::render

#endif  // DFM_HAVE_OSMESA
