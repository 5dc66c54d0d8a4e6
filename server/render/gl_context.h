// GL context backends (CONVENTIONS.md §3): each one gives a current OpenGL 3.3+ core
// context with no window and no display, plus a way to resolve GL entry points, so the
// renderer never links libGL/libOpenGL directly and EGL and OSMesa can live in one binary.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "scene/status.h"

namespace dfm::render {

enum class BackendKind {
  kAuto,            // EGL device (hardware preferred) -> EGL surfaceless -> OSMesa
  kEgl,             // EGL device, then EGL surfaceless
  kEglDevice,       // EGL_EXT_platform_device only
  kEglSurfaceless,  // EGL_MESA_platform_surfaceless only
  kOsMesa,          // libOSMesa.so.8, loaded with dlopen
};

// Parses "auto", "egl", "egl-device", "egl-surfaceless", "osmesa".
std::optional<BackendKind> parse_backend_kind(std::string_view text);
const char* backend_kind_name(BackendKind kind);

struct ContextInfo {
  std::string backend;      // "egl-device", "egl-surfaceless" or "osmesa"
  std::string device;       // EGL device description / DRM node, or "" when unknown
  std::string gl_vendor;    // glGetString(GL_VENDOR)
  std::string gl_renderer;  // glGetString(GL_RENDERER), e.g. "llvmpipe (LLVM 15.0.6, 256 bits)"
  std::string gl_version;   // glGetString(GL_VERSION)
  bool software = false;    // true for llvmpipe/softpipe/swrast: a software fallback is never silent
};

// Threads: a context is used (made current, called through, destroyed) by one thread at a
// time, and is destroyed on the thread where it was last made current or after that thread
// has made another context current. Contexts of different backends may be alive together;
// make_current switches between them, and destroying one leaves whichever other context
// was current on the thread current.
class GlContext {
 public:
  virtual ~GlContext();
  GlContext(const GlContext&) = delete;
  GlContext& operator=(const GlContext&) = delete;

  // Makes the context current on the calling thread; on failure the driver's error.
  virtual scene::Status make_current() = 0;
  // Resolves a GL entry point (core or extension) for this context; nullptr if absent.
  virtual void* get_proc_address(const char* name) = 0;

  const ContextInfo& info() const { return info_; }

 protected:
  GlContext();

  // Which of our contexts is bound on each thread. Mesa's EGL driver and libOSMesa are two
  // copies of Mesa sharing one current-context slot (libglapi's), and each trusts that what
  // it finds there is its own: EGL skips a rebind it thinks redundant, and either one's
  // destroy call briefly binds its context and then restores whatever it found. So at most
  // one of our contexts may be bound on a thread, and none while another is destroyed:
  //  - make_current implementations call begin_make_current() before binding (it releases
  //    the context last made current on this thread, if that is another one) and
  //    end_make_current() after binding successfully;
  //  - destructors do all their driver teardown inside teardown(), which releases this
  //    context if bound here, or else unbinds the other one for the duration and rebinds it
  //    afterwards.
  void begin_make_current();
  void end_make_current();
  void teardown(const std::function<void()>& destroy);
  // Unbinds this context from the calling thread, where it is bound; backends override.
  virtual void release_current() {}

  // Fills info_.gl_vendor/gl_renderer/gl_version and info_.software from glGetString,
  // resolved through get_proc_address. The context must be current. Backends call it once
  // before handing the context out; fails with the reason when glGetString is
  // unavailable or returns null.
  scene::Status query_gl_strings();

  ContextInfo info_;

 private:
  // Releases the context last bound on this thread when it is another live one; returns it
  // (null when none) with its serial in *serial.
  GlContext* release_other_bound(uint64_t* serial);

  uint64_t serial_;  // tells a live context from a dead one at a reused address
};

struct ContextResult {
  std::unique_ptr<GlContext> context;  // null on failure
  // Every attempt that failed and why, one per line, no trailing newline. It can be non-empty
  // on success too (e.g. kAuto fell back to OSMesa, or a hardware EGL device was skipped), so
  // test `context`, not `error`, for success.
  std::string error;
};

// Creates a context of the requested kind (current on the calling thread on success; any
// context of ours that was current there before is released, on failure too).
// Never throws and never exits: a missing driver is an error string.
ContextResult create_gl_context(BackendKind kind);

// True when a GL_RENDERER string names a software rasterizer (llvmpipe, softpipe, swrast,
// or anything containing "software", case-insensitive).
bool is_software_renderer(std::string_view renderer);

namespace detail {

// One backend attempt each, used by create_gl_context. On success the context is current
// and info() is complete. On failure `context` is null; either way `error` may hold lines
// (here each ending in '\n', prefixed with the backend name: a success can carry notes,
// e.g. skipped devices), which create_gl_context joins. Defined only when the backend is
// built (DFM_HAVE_EGL / DFM_HAVE_OSMESA).
ContextResult create_egl_device_context();
ContextResult create_egl_surfaceless_context();
ContextResult create_osmesa_context();

}  // namespace detail

}  // namespace dfm::render
