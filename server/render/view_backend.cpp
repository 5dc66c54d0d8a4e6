#include "render/view_backend.h"

#include <cstdlib>
#include <cstring>
#include <utility>

#include "render/renderer.h"
#include "scene/camera.h"
#include "scene/demo_scene.h"

namespace dfm::render {
namespace {

// The kind that makes another context of the same driver as `info` (its backend name).
BackendKind same_kind(const ContextInfo& info) {
  if (info.backend == "egl-device") return BackendKind::kEglDevice;
  if (info.backend == "egl-surfaceless") return BackendKind::kEglSurfaceless;
  if (info.backend == "osmesa") return BackendKind::kOsMesa;
  return BackendKind::kAuto;
}

// Mesa keeps compiled shaders, llvmpipe's machine code included, in a disk cache that
// every context of the process reads, unless MESA_SHADER_CACHE_DISABLE says otherwise.
// Without it, compiling elsewhere first would only compile twice.
bool driver_cache_enabled(const ContextInfo& info) {
  if (!info.software) return true;  // GPU drivers keep caches of their own
  const char* off = std::getenv("MESA_SHADER_CACHE_DISABLE");
  return off == nullptr || !(std::strcmp(off, "true") == 0 || std::strcmp(off, "1") == 0 ||
                             std::strcmp(off, "yes") == 0);
}

// Compiles a topology's programs in a context of its own and draws one small frame with
// them, which is where llvmpipe generates machine code: the driver's disk cache then
// holds both, and the render thread's set_scene of the same topology finds them there.
class GlPreparer : public ProgramPreparer {
 public:
  explicit GlPreparer(std::unique_ptr<Renderer> renderer) : renderer_(std::move(renderer)) {}
  scene::Status prepare(const scene::FlatScene& flat) override {
    // The programs without the scene's tables: the compile and the code generation are
    // what the render thread is spared, and a copy of a large scene's candidate grid
    // would only cost memory and time here.
    if (scene::Status s = renderer_->set_scene_programs(flat); !s.ok()) return s;
    Frame frame;
    scene::RenderSettings settings;
    // Not the probe program's code: the server reads no distances through it, and the
    // edit waits on this.
    return renderer_->render(scene::demo_camera(), settings, 16, 16, &frame);
  }

 private:
  std::unique_ptr<Renderer> renderer_;
};

class GlViewBackend : public ViewBackend {
 public:
  explicit GlViewBackend(std::unique_ptr<Renderer> renderer)
      : renderer_(std::move(renderer)),
        view_(*renderer_),
        kind_(same_kind(renderer_->context_info())),
        cache_(driver_cache_enabled(renderer_->context_info())) {}

  const ContextInfo& context_info() const override { return renderer_->context_info(); }
  int max_param_slots() const override { return renderer_->max_param_slots(); }
  scene::Status set_scene(const scene::FlatScene& flat) override {
    return renderer_->set_scene(flat);
  }
  scene::Status upload_parameters(const scene::FlatScene& flat) override {
    return renderer_->upload_parameters(flat);
  }
  scene::Status set_raymarch_fragment(const std::string& fragment) override {
    return renderer_->set_raymarch_fragment(fragment);
  }
  const std::string& raymarch_fragment_source() const override {
    return renderer_->raymarch_fragment_source();
  }
  uint64_t program_generation() const override { return renderer_->program_generation(); }
  codegen::SceneEvaluation evaluation() const override { return renderer_->evaluation(); }
  double last_compile_ms() const override { return renderer_->last_compile_ms(); }
  size_t grid_memory_bytes() const override { return renderer_->grid_memory_bytes(); }
  size_t image_memory_bytes() const override { return renderer_->image_memory_bytes(); }
  void show(std::shared_ptr<const scene::SceneGraph> scene,
            std::shared_ptr<const scene::FlatScene> flat, const scene::RenderSettings& settings,
            uint64_t revision) override {
    view_.set_scene(std::move(scene), std::move(flat), settings, revision);
  }
  scene::Status render(const ViewRequest& request, ViewImage* out) override {
    return view_.render(request, out);
  }
  void release_tile_memory() override { renderer_->release_region_targets(); }
  bool prepares_off_thread(const scene::FlatScene& flat) const override {
    return cache_ && renderer_->needs_compile(flat);
  }
  std::unique_ptr<ProgramPreparer> make_preparer(std::string* error) const override {
    scene::Result<std::unique_ptr<Renderer>> r = Renderer::create(kind_);
    if (!r.ok()) {
      if (error) *error = r.status().message();
      return nullptr;
    }
    return std::make_unique<GlPreparer>(std::move(r.value()));
  }

 private:
  std::unique_ptr<Renderer> renderer_;
  ViewRenderer view_;
  const BackendKind kind_;  // a preparer's context: the same driver as renderer_'s
  const bool cache_;        // whether the driver caches what a preparer compiles
};

}  // namespace

scene::Result<std::unique_ptr<ViewBackend>> create_gl_view_backend(BackendKind kind) {
  scene::Result<std::unique_ptr<Renderer>> renderer = Renderer::create(kind);
  if (!renderer.ok()) return renderer.status();
  return std::unique_ptr<ViewBackend>(std::make_unique<GlViewBackend>(std::move(renderer.value())));
}

}  // namespace dfm::render
