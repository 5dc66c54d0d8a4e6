#include "render/view_backend.h"

#include <utility>

#include "render/renderer.h"

namespace dfm::render {
namespace {

class GlViewBackend : public ViewBackend {
 public:
  explicit GlViewBackend(std::unique_ptr<Renderer> renderer)
      : renderer_(std::move(renderer)), view_(*renderer_) {}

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

 private:
  std::unique_ptr<Renderer> renderer_;
  ViewRenderer view_;
};

}  // namespace

scene::Result<std::unique_ptr<ViewBackend>> create_gl_view_backend(BackendKind kind) {
  scene::Result<std::unique_ptr<Renderer>> renderer = Renderer::create(kind);
  if (!renderer.ok()) return renderer.status();
  return std::unique_ptr<ViewBackend>(std::make_unique<GlViewBackend>(std::move(renderer.value())));
}

}  // namespace dfm::render
