#include "render/null_view_backend.h"

#include <utility>

namespace dfm::render {

NullViewBackend::NullViewBackend(Hooks hooks) : hooks_(std::move(hooks)) {
  info_.backend = "null";
  info_.gl_renderer = "none (null backend: no pixels are drawn)";
  info_.software = true;
}

uint32_t NullViewBackend::revision_colour(uint64_t revision) {
  return uint32_t(revision * 2654435761u) & 0xFFFFFFu;
}

scene::Status NullViewBackend::set_scene(const scene::FlatScene& flat) {
  if (hooks_.on_compile) {
    if (scene::Status s = hooks_.on_compile(); !s.ok()) return s;
  }
  source_ = "// null backend: " + std::to_string(flat.program.code.size()) + " instructions\n";
  evaluation_ = codegen::choose_evaluation(flat);
  ++generation_;
  compiles_.fetch_add(1);
  uploads_.fetch_add(1);
  return {};
}

std::unique_ptr<ProgramPreparer> NullViewBackend::make_preparer(std::string* error) const {
  class Preparer : public ProgramPreparer {
   public:
    Preparer(std::function<scene::Status()> hook, std::shared_ptr<std::atomic<uint64_t>> count)
        : hook_(std::move(hook)), count_(std::move(count)) {}
    scene::Status prepare(const scene::FlatScene&) override {
      count_->fetch_add(1);
      return hook_ ? hook_() : scene::Status();
    }

   private:
    std::function<scene::Status()> hook_;
    std::shared_ptr<std::atomic<uint64_t>> count_;
  };
  if (!hooks_.on_prepare) return ViewBackend::make_preparer(error);
  return std::make_unique<Preparer>(hooks_.on_prepare, preparations_);
}

scene::Status NullViewBackend::upload_parameters(const scene::FlatScene&) {
  uploads_.fetch_add(1);
  return {};
}

scene::Status NullViewBackend::set_raymarch_fragment(const std::string& fragment) {
  if (hooks_.on_compile) {
    if (scene::Status s = hooks_.on_compile(); !s.ok()) return s;
  }
  source_ = fragment;
  ++generation_;
  compiles_.fetch_add(1);
  return {};
}

void NullViewBackend::show(std::shared_ptr<const scene::SceneGraph>,
                           std::shared_ptr<const scene::FlatScene>, const scene::RenderSettings&,
                           uint64_t revision) {
  revision_ = revision;
}

scene::Status NullViewBackend::render(const ViewRequest& request, ViewImage* out) {
  if (scene::Status s = check_request(request); !s.ok()) return s;
  if (hooks_.on_render) hooks_.on_render(request);
  const bool tile = request.region.width > 0;
  const PixelRect part =
      tile ? request.region : PixelRect{0, 0, request.width, request.height};
  const size_t n = size_t(part.width) * size_t(part.height);
  const uint32_t c = revision_colour(revision_);
  out->width = part.width;
  out->height = part.height;
  out->x0 = part.x;
  out->y0 = part.y;
  out->rgba.resize(n * 4);
  for (int y = 0; y < part.height; ++y) {
    for (int x = 0; x < part.width; ++x) {
      uint8_t* p = &out->rgba[(size_t(y) * size_t(part.width) + size_t(x)) * 4];
      if (hooks_.position_pattern) {
        p[0] = uint8_t(part.x + x);
        p[1] = uint8_t(part.y + y);
        p[2] = uint8_t(revision_);
      } else {
        p[0] = uint8_t(c >> 16);
        p[1] = uint8_t(c >> 8);
        p[2] = uint8_t(c);
      }
      p[3] = 255;
    }
  }
  out->ids.assign(n, 0);
  out->depth.assign(n, 1.0f);
  out->cells = request.cells;
  out->render_ms = 0;
  out->abandoned = false;
  out->abandoned_at_row = 0;
  renders_.fetch_add(1);
  if (tile) tiles_.fetch_add(1);
  return {};
}

}  // namespace dfm::render
