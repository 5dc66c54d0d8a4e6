#include "render/gl_context.h"

#include <algorithm>
#include <atomic>
#include <cctype>
#include <mutex>
#include <unordered_map>
#include <utility>
#include <vector>

#include "render/gl_api.h"

namespace dfm::render {
namespace {

struct KindName {
  BackendKind kind;
  const char* name;
};

constexpr KindName kKindNames[] = {
    {BackendKind::kAuto, "auto"},
    {BackendKind::kEgl, "egl"},
    {BackendKind::kEglDevice, "egl-device"},
    {BackendKind::kEglSurfaceless, "egl-surfaceless"},
    {BackendKind::kOsMesa, "osmesa"},
};

using Factory = ContextResult (*)();

struct Attempt {
  const char* name;    // the backend name the error lines start with
  Factory factory;     // null when that backend was not built
  const char* option;  // the CMake option that builds it, for the "not built" line
};

#if DFM_HAVE_EGL
constexpr Factory kEglDeviceFactory = &detail::create_egl_device_context;
constexpr Factory kEglSurfacelessFactory = &detail::create_egl_surfaceless_context;
#else
constexpr Factory kEglDeviceFactory = nullptr;
constexpr Factory kEglSurfacelessFactory = nullptr;
#endif
#if DFM_HAVE_OSMESA
constexpr Factory kOsMesaFactory = &detail::create_osmesa_context;
#else
constexpr Factory kOsMesaFactory = nullptr;
#endif

constexpr Attempt kEglDevice{"egl-device", kEglDeviceFactory, "DFM_BACKEND_EGL"};
constexpr Attempt kEglSurfaceless{"egl-surfaceless", kEglSurfacelessFactory, "DFM_BACKEND_EGL"};
constexpr Attempt kOsMesa{"osmesa", kOsMesaFactory, "DFM_BACKEND_OSMESA"};

std::string to_lower(std::string_view text) {
  std::string out(text);
  std::transform(out.begin(), out.end(), out.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return out;
}

// Live contexts, by address, with their serial: a thread's record of what it last bound
// may outlive the context, and a new context may reuse the address.
struct LiveContexts {
  std::mutex mutex;
  std::unordered_map<const GlContext*, uint64_t> serials;
};

LiveContexts& live_contexts() {
  static LiveContexts* live = new LiveContexts();  // never destroyed: contexts may outlive
  return *live;                                     // static destruction
}

std::atomic<uint64_t> g_next_serial{1};

struct Bound {
  GlContext* context = nullptr;
  uint64_t serial = 0;
};

// The context of ours that the calling thread last made current, if it is still bound.
thread_local Bound t_bound;

}  // namespace

GlContext::GlContext() : serial_(g_next_serial.fetch_add(1)) {
  LiveContexts& live = live_contexts();
  std::lock_guard<std::mutex> lock(live.mutex);
  live.serials[this] = serial_;
}

GlContext::~GlContext() {
  // Normally teardown() has already done this; it is idempotent.
  {
    LiveContexts& live = live_contexts();
    std::lock_guard<std::mutex> lock(live.mutex);
    live.serials.erase(this);
  }
  if (t_bound.context == this) t_bound = {};
}

GlContext* GlContext::release_other_bound(uint64_t* serial) {
  const Bound bound = t_bound;
  if (bound.context == nullptr || bound.context == this) return nullptr;
  t_bound = {};
  LiveContexts& live = live_contexts();
  // Held across release_current, so the other context cannot be retired meanwhile.
  std::lock_guard<std::mutex> lock(live.mutex);
  auto it = live.serials.find(bound.context);
  if (it == live.serials.end() || it->second != bound.serial) return nullptr;
  bound.context->release_current();
  *serial = bound.serial;
  return bound.context;
}

void GlContext::begin_make_current() {
  uint64_t serial = 0;
  release_other_bound(&serial);
}

void GlContext::end_make_current() { t_bound = {this, serial_}; }

void GlContext::teardown(const std::function<void()>& destroy) {
  // Retire first, so no other thread releases this context while it is being destroyed.
  {
    LiveContexts& live = live_contexts();
    std::lock_guard<std::mutex> lock(live.mutex);
    live.serials.erase(this);
  }
  GlContext* other = nullptr;
  uint64_t other_serial = 0;
  if (t_bound.context == this) {
    t_bound = {};
    release_current();
  } else {
    other = release_other_bound(&other_serial);
  }
  destroy();
  if (other != nullptr) {
    bool alive = false;
    {
      LiveContexts& live = live_contexts();
      std::lock_guard<std::mutex> lock(live.mutex);
      auto it = live.serials.find(other);
      alive = it != live.serials.end() && it->second == other_serial;
    }
    // Best effort: the caller had it current and expects it still to be.
    if (alive) (void)other->make_current();
  }
}

std::optional<BackendKind> parse_backend_kind(std::string_view text) {
  for (const KindName& entry : kKindNames) {
    if (text == entry.name) return entry.kind;
  }
  return std::nullopt;
}

const char* backend_kind_name(BackendKind kind) {
  for (const KindName& entry : kKindNames) {
    if (entry.kind == kind) return entry.name;
  }
  return "unknown";
}

bool is_software_renderer(std::string_view renderer) {
  const std::string lower = to_lower(renderer);
  for (const char* marker : {"llvmpipe", "softpipe", "swrast", "software"}) {
    if (lower.find(marker) != std::string::npos) return true;
  }
  return false;
}

scene::Status GlContext::query_gl_strings() {
  // Only glGetString is needed here, so resolve it alone rather than the whole GlApi.
  auto get_string = reinterpret_cast<PFNGLGETSTRINGPROC>(get_proc_address("glGetString"));
  if (get_string == nullptr) return scene::Status::precondition("glGetString could not be resolved");
  const std::pair<GLenum, const char*> names[] = {
      {GL_VENDOR, "GL_VENDOR"}, {GL_RENDERER, "GL_RENDERER"}, {GL_VERSION, "GL_VERSION"}};
  std::string* const outs[] = {&info_.gl_vendor, &info_.gl_renderer, &info_.gl_version};
  for (size_t i = 0; i < 3; ++i) {
    const GLubyte* text = get_string(names[i].first);
    if (text == nullptr) {
      return scene::Status::precondition(std::string("glGetString(") + names[i].second +
                                         ") returned null (context not current?)");
    }
    *outs[i] = reinterpret_cast<const char*>(text);
  }
  info_.software = is_software_renderer(info_.gl_renderer);
  return {};
}

ContextResult create_gl_context(BackendKind kind) {
  // The order is the contract of BackendKind: hardware before software, EGL before OSMesa.
  const std::vector<Attempt> plan = [kind]() -> std::vector<Attempt> {
    switch (kind) {
      case BackendKind::kAuto: return {kEglDevice, kEglSurfaceless, kOsMesa};
      case BackendKind::kEgl: return {kEglDevice, kEglSurfaceless};
      case BackendKind::kEglDevice: return {kEglDevice};
      case BackendKind::kEglSurfaceless: return {kEglSurfaceless};
      case BackendKind::kOsMesa: return {kOsMesa};
    }
    return {};
  }();

  ContextResult result;
  std::string log;  // lines each ending in '\n'; the trailing one is dropped at the end
  for (const Attempt& attempt : plan) {
    if (attempt.factory == nullptr) {
      log += std::string(attempt.name) + ": not built (configure with " + attempt.option +
             "=ON)\n";
      continue;
    }
    ContextResult tried = attempt.factory();
    log += tried.error;
    result.context = std::move(tried.context);
    if (result.context) break;
  }
  if (plan.empty()) log = "unknown backend kind\n";
  if (!log.empty() && log.back() == '\n') log.pop_back();
  result.error = std::move(log);
  return result;
}

}  // namespace dfm::render
