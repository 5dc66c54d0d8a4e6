// EGL backends: EGL_EXT_platform_device (a GPU, or Mesa's software device) and
// EGL_MESA_platform_surfaceless. Both create an OpenGL core context with no surface at all:
// the renderer draws into its own FBOs, so no pbuffer or window is ever needed.
//
// Core EGL 1.4 entry points come from libEGL (glvnd on Linux, which routes each call to the
// vendor that owns the display); the platform and device extensions are resolved with
// eglGetProcAddress because glvnd and the drivers only export them that way.
#if DFM_HAVE_EGL

#include <EGL/egl.h>
#include <EGL/eglext.h>

#include <cstdio>
#include <map>
#include <mutex>
#include <string_view>
#include <utility>
#include <vector>

#include "render/gl_context.h"

#ifndef EGL_PLATFORM_SURFACELESS_MESA
#define EGL_PLATFORM_SURFACELESS_MESA 0x31DD
#endif
#ifndef EGL_DRM_RENDER_NODE_FILE_EXT
#define EGL_DRM_RENDER_NODE_FILE_EXT 0x3377
#endif

namespace dfm::render {
namespace {

// True when the space-separated extension list holds `name` as a whole token (a plain
// substring test would take "EGL_EXT_device_drm" from "EGL_EXT_device_drm_render_node").
bool has_extension(const char* list, std::string_view name) {
  if (list == nullptr) return false;
  std::string_view rest(list);
  while (!rest.empty()) {
    const size_t space = rest.find(' ');
    const std::string_view token = rest.substr(0, space);
    if (token == name) return true;
    if (space == std::string_view::npos) break;
    rest.remove_prefix(space + 1);
  }
  return false;
}

const char* egl_error_name(EGLint code) {
  switch (code) {
    case EGL_SUCCESS: return "EGL_SUCCESS";
    case EGL_NOT_INITIALIZED: return "EGL_NOT_INITIALIZED";
    case EGL_BAD_ACCESS: return "EGL_BAD_ACCESS";
    case EGL_BAD_ALLOC: return "EGL_BAD_ALLOC";
    case EGL_BAD_ATTRIBUTE: return "EGL_BAD_ATTRIBUTE";
    case EGL_BAD_CONFIG: return "EGL_BAD_CONFIG";
    case EGL_BAD_CONTEXT: return "EGL_BAD_CONTEXT";
    case EGL_BAD_CURRENT_SURFACE: return "EGL_BAD_CURRENT_SURFACE";
    case EGL_BAD_DISPLAY: return "EGL_BAD_DISPLAY";
    case EGL_BAD_MATCH: return "EGL_BAD_MATCH";
    case EGL_BAD_NATIVE_PIXMAP: return "EGL_BAD_NATIVE_PIXMAP";
    case EGL_BAD_NATIVE_WINDOW: return "EGL_BAD_NATIVE_WINDOW";
    case EGL_BAD_PARAMETER: return "EGL_BAD_PARAMETER";
    case EGL_BAD_SURFACE: return "EGL_BAD_SURFACE";
    case EGL_CONTEXT_LOST: return "EGL_CONTEXT_LOST";
    default: return "unknown";
  }
}

// "EGL error 0x3009 (EGL_BAD_MATCH)" for the calling thread's last error (which it clears).
std::string last_egl_error() {
  const EGLint code = eglGetError();
  char text[64];
  std::snprintf(text, sizeof text, "EGL error 0x%04X (%s)", static_cast<unsigned>(code),
                egl_error_name(code));
  return text;
}

// The client extensions and the extension entry points, resolved once per process.
struct EglClient {
  std::string extensions;  // eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS), "" if none
  PFNEGLQUERYDEVICESEXTPROC query_devices = nullptr;
  PFNEGLQUERYDEVICESTRINGEXTPROC query_device_string = nullptr;
  PFNEGLGETPLATFORMDISPLAYEXTPROC get_platform_display = nullptr;

  bool has(std::string_view name) const { return has_extension(extensions.c_str(), name); }
};

const EglClient& egl_client() {
  static const EglClient client = [] {
    EglClient c;
    // Null (with EGL_BAD_DISPLAY) when the library has no client extensions at all.
    const char* extensions = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
    if (extensions == nullptr) {
      eglGetError();  // clear it, so it is not reported by a later, unrelated call
    } else {
      c.extensions = extensions;
    }
    c.query_devices =
        reinterpret_cast<PFNEGLQUERYDEVICESEXTPROC>(eglGetProcAddress("eglQueryDevicesEXT"));
    c.query_device_string = reinterpret_cast<PFNEGLQUERYDEVICESTRINGEXTPROC>(
        eglGetProcAddress("eglQueryDeviceStringEXT"));
    c.get_platform_display = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(
        eglGetProcAddress("eglGetPlatformDisplayEXT"));
    return c;
  }();
  return client;
}

// eglGetPlatformDisplay hands every caller the same EGLDisplay for the same device, and
// eglTerminate is not reference counted, so two live contexts on one display would lose
// each other's resources when the first is destroyed. Count the references here instead:
// eglInitialize on the first, eglTerminate after the last.
std::mutex g_display_mutex;
std::map<EGLDisplay, int> g_display_refs;

scene::Status acquire_display(EGLDisplay display) {
  std::lock_guard<std::mutex> lock(g_display_mutex);
  int& refs = g_display_refs[display];
  if (refs == 0) {
    EGLint major = 0;
    EGLint minor = 0;
    if (eglInitialize(display, &major, &minor) != EGL_TRUE) {
      const std::string error = "eglInitialize failed: " + last_egl_error();
      g_display_refs.erase(display);
      return scene::Status::precondition(error);
    }
  }
  ++refs;
  return {};
}

void release_display(EGLDisplay display) {
  std::lock_guard<std::mutex> lock(g_display_mutex);
  auto it = g_display_refs.find(display);
  if (it == g_display_refs.end()) return;
  if (--it->second == 0) {
    eglTerminate(display);
    g_display_refs.erase(it);
  }
}

std::string egl_vendor(EGLDisplay display) {
  const char* vendor = eglQueryString(display, EGL_VENDOR);
  return vendor == nullptr ? std::string("unknown") : std::string(vendor);
}

class EglContext final : public GlContext {
 public:
  // Takes over one reference to `display`, already acquired with acquire_display.
  EglContext(EGLDisplay display, const char* backend, std::string device)
      : display_(display) {
    info_.backend = backend;
    info_.device = std::move(device);
  }

  ~EglContext() override {
    teardown([this] {
      if (context_ != EGL_NO_CONTEXT) {
        release_current();  // in case EGL has it bound here but our bookkeeping does not
        eglDestroyContext(display_, context_);
      }
      release_display(display_);
    });
  }

  scene::Status make_current() override {
    begin_make_current();
    // The bound API is per-thread state, so a thread that never created a context has
    // EGL_OPENGL_ES_API bound; binding here makes make_current work from any thread.
    if (eglBindAPI(EGL_OPENGL_API) != EGL_TRUE) {
      return scene::Status::precondition("eglBindAPI(EGL_OPENGL_API) failed: " + last_egl_error());
    }
    if (eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, context_) != EGL_TRUE) {
      return scene::Status::precondition("eglMakeCurrent failed: " + last_egl_error());
    }
    end_make_current();
    return {};
  }

  void* get_proc_address(const char* name) override {
    return reinterpret_cast<void*>(eglGetProcAddress(name));
  }

  // Creates a GL 4.5, 4.3 or 3.3 core context (the first the driver gives), makes it
  // current with no surface and fills info(). Fails with one reason.
  scene::Status init() {
    if (eglBindAPI(EGL_OPENGL_API) != EGL_TRUE) {
      return scene::Status::precondition("eglBindAPI(EGL_OPENGL_API) failed (no desktop OpenGL?): " +
                                         last_egl_error());
    }
    const char* extensions = eglQueryString(display_, EGL_EXTENSIONS);

    // Configs only matter for surfaces, and this context never gets one. Prefer one that
    // could back a pbuffer, accept any OpenGL config, and last go configless.
    std::vector<EGLConfig> configs;
    for (EGLint surface_type : {EGLint{EGL_PBUFFER_BIT}, EGLint{0}}) {
      const EGLint attribs[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT,
                                EGL_SURFACE_TYPE, surface_type, EGL_NONE};
      EGLConfig config = nullptr;
      EGLint count = 0;
      if (eglChooseConfig(display_, attribs, &config, 1, &count) == EGL_TRUE && count > 0 &&
          (configs.empty() || configs.front() != config)) {
        configs.push_back(config);
      }
    }
    if (has_extension(extensions, "EGL_KHR_no_config_context") ||
        has_extension(extensions, "EGL_MESA_configless_context")) {
      configs.push_back(EGL_NO_CONFIG_KHR);
    }
    if (configs.empty()) {
      return scene::Status::precondition(
          "no EGL config with EGL_OPENGL_BIT, and no EGL_KHR_no_config_context");
    }

    std::string last_failure;
    for (EGLConfig config : configs) {
      for (const auto& [major, minor] : {std::pair<EGLint, EGLint>{4, 5}, {4, 3}, {3, 3}}) {
        const EGLint attribs[] = {EGL_CONTEXT_MAJOR_VERSION, major,
                                  EGL_CONTEXT_MINOR_VERSION, minor,
                                  EGL_CONTEXT_OPENGL_PROFILE_MASK,
                                  EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT,
                                  EGL_NONE};
        context_ = eglCreateContext(display_, config, EGL_NO_CONTEXT, attribs);
        if (context_ != EGL_NO_CONTEXT) break;
        last_failure = last_egl_error();
      }
      if (context_ != EGL_NO_CONTEXT) break;
    }
    if (context_ == EGL_NO_CONTEXT) {
      return scene::Status::precondition(
          "eglCreateContext failed for OpenGL 4.5, 4.3 and 3.3 core: " + last_failure);
    }

    if (scene::Status current = make_current(); !current.ok()) {
      std::string error = current.message();
      if (!has_extension(extensions, "EGL_KHR_surfaceless_context")) {
        error += " (display lacks EGL_KHR_surfaceless_context)";
      }
      return scene::Status::precondition(error);
    }
    return query_gl_strings();
  }

 protected:
  void release_current() override {
    // Only when it is ours that EGL has bound: releasing unconditionally would unbind
    // another live EGL context from this thread. eglGetCurrentContext answers for the
    // bound API, hence the eglBindAPI.
    eglBindAPI(EGL_OPENGL_API);
    if (eglGetCurrentContext() == context_) {
      eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    }
  }

 private:
  EGLDisplay display_;
  EGLContext context_ = EGL_NO_CONTEXT;
};

struct DeviceCandidate {
  int index = 0;
  EGLDeviceEXT device = EGL_NO_DEVICE_EXT;
  bool software = false;
  std::string drm_file;  // "" when the device has no DRM node (or says nothing)
};

// "EGL device 1 of 2 (hardware): /dev/dri/card1, EGL vendor NVIDIA".
std::string describe_device(const DeviceCandidate& candidate, int count,
                            const std::string& vendor) {
  std::string text = "EGL device " + std::to_string(candidate.index) + " of " +
                     std::to_string(count) +
                     (candidate.software ? " (software)" : " (hardware)");
  if (!candidate.drm_file.empty()) text += ": " + candidate.drm_file;
  text += ", EGL vendor " + vendor;
  return text;
}

}  // namespace

namespace detail {

ContextResult create_egl_device_context() {
  const EglClient& client = egl_client();
  auto fail = [&](const std::string& reason) {
    return ContextResult{nullptr, "egl-device: " + reason + "\n"};
  };
  if (!client.has("EGL_EXT_platform_device") || client.get_platform_display == nullptr) {
    return fail("EGL_EXT_platform_device not supported by libEGL");
  }
  if (client.query_devices == nullptr || client.query_device_string == nullptr) {
    return fail("EGL_EXT_device_enumeration/EGL_EXT_device_query not supported by libEGL");
  }

  EGLint count = 0;
  if (client.query_devices(0, nullptr, &count) != EGL_TRUE) {
    return fail("eglQueryDevicesEXT failed: " + last_egl_error());
  }
  if (count <= 0) return fail("no EGL devices");
  std::vector<EGLDeviceEXT> devices(static_cast<size_t>(count));
  if (client.query_devices(count, devices.data(), &count) != EGL_TRUE) {
    return fail("eglQueryDevicesEXT failed: " + last_egl_error());
  }
  devices.resize(static_cast<size_t>(count));

  // Hardware first, in enumeration order, then software ones. Only Mesa's software device
  // says what it is (EGL_MESA_device_software); anything else, e.g. an NVIDIA device with
  // its EGL_NV_device_cuda and EGL_EXT_device_drm, counts as hardware. If a "hardware"
  // device turns out to be a software rasterizer anyway, info().software still says so.
  std::vector<DeviceCandidate> hardware;
  std::vector<DeviceCandidate> software;
  for (int i = 0; i < count; ++i) {
    DeviceCandidate candidate;
    candidate.index = i;
    candidate.device = devices[static_cast<size_t>(i)];
    const char* extensions = client.query_device_string(candidate.device, EGL_EXTENSIONS);
    if (extensions == nullptr) eglGetError();  // a device without a list: treat as empty
    candidate.software = has_extension(extensions, "EGL_MESA_device_software");
    // Querying EGL_DRM_DEVICE_FILE_EXT without EGL_EXT_device_drm is an EGL error.
    if (has_extension(extensions, "EGL_EXT_device_drm")) {
      const char* file = client.query_device_string(candidate.device, EGL_DRM_DEVICE_FILE_EXT);
      if (file != nullptr) {
        candidate.drm_file = file;
      } else {
        eglGetError();
      }
    }
    if (candidate.drm_file.empty() &&
        has_extension(extensions, "EGL_EXT_device_drm_render_node")) {
      const char* node =
          client.query_device_string(candidate.device, EGL_DRM_RENDER_NODE_FILE_EXT);
      if (node != nullptr) {
        candidate.drm_file = node;
      } else {
        eglGetError();
      }
    }
    (candidate.software ? software : hardware).push_back(std::move(candidate));
  }
  std::vector<DeviceCandidate> order = std::move(hardware);
  order.insert(order.end(), software.begin(), software.end());

  std::vector<std::string> failures;
  for (const DeviceCandidate& candidate : order) {
    const std::string label = "EGL device " + std::to_string(candidate.index) +
                              (candidate.software ? " (software)" : " (hardware)") +
                              (candidate.drm_file.empty() ? "" : " " + candidate.drm_file);
    EGLDisplay display =
        client.get_platform_display(EGL_PLATFORM_DEVICE_EXT, candidate.device, nullptr);
    if (display == EGL_NO_DISPLAY) {
      failures.push_back(label + ": eglGetPlatformDisplayEXT failed: " + last_egl_error());
      continue;
    }
    if (scene::Status acquired = acquire_display(display); !acquired.ok()) {
      failures.push_back(label + ": " + acquired.message());
      continue;
    }
    auto context = std::make_unique<EglContext>(
        display, "egl-device", describe_device(candidate, count, egl_vendor(display)));
    if (scene::Status ready = context->init(); !ready.ok()) {
      failures.push_back(label + ": " + ready.message());
      continue;  // the context's destructor releases the display
    }
    // Success, possibly after skipping devices: say which, so a fallback is never silent.
    ContextResult result;
    result.context = std::move(context);
    for (const std::string& failure : failures) result.error += "egl-device: skipped " + failure + "\n";
    return result;
  }

  std::string reasons;
  for (const std::string& failure : failures) {
    if (!reasons.empty()) reasons += "; ";
    reasons += failure;
  }
  return fail(reasons);
}

ContextResult create_egl_surfaceless_context() {
  const EglClient& client = egl_client();
  auto fail = [&](const std::string& reason) {
    return ContextResult{nullptr, "egl-surfaceless: " + reason + "\n"};
  };
  if (!client.has("EGL_MESA_platform_surfaceless") || client.get_platform_display == nullptr) {
    return fail("EGL_MESA_platform_surfaceless not supported by libEGL");
  }
  EGLDisplay display =
      client.get_platform_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
  if (display == EGL_NO_DISPLAY) {
    return fail("eglGetPlatformDisplayEXT failed: " + last_egl_error());
  }
  if (scene::Status acquired = acquire_display(display); !acquired.ok()) {
    return fail(acquired.message());
  }
  auto context = std::make_unique<EglContext>(
      display, "egl-surfaceless", "surfaceless display, EGL vendor " + egl_vendor(display));
  if (scene::Status ready = context->init(); !ready.ok()) return fail(ready.message());
  return ContextResult{std::move(context), ""};
}

}  // namespace detail
}  // namespace dfm::render

#endif  // DFM_HAVE_EGL
