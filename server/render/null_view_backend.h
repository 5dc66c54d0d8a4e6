// A ViewBackend without GL (render/view_backend.h): programs "compile" at once, frames are
// filled with one colour that names the scene revision they show (or a position pattern),
// ids are 0 and depth 1.
// For tests of the render thread's scheduling (rpc/render_engine.h) on any machine. Hooks
// let a test hold a render in flight or refuse a compile, so what happens then is observed
// as an event, never guessed with a sleep. Counters are readable from any thread.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "render/view_backend.h"

namespace dfm::render {

class NullViewBackend : public ViewBackend {
 public:
  struct Hooks {
    // Runs inside render(), on the render thread, before the frame is filled.
    std::function<void(const ViewRequest&)> on_render;
    // A failure (its message: the log) refuses a set_scene or set_raymarch_fragment.
    std::function<scene::Status()> on_compile;
    // Set: every set_scene is prepared off the render thread first (ViewBackend::
    // prepares_off_thread), by a preparer that runs this on the preparing thread.
    std::function<scene::Status()> on_prepare;
    // Fill pixel (x, y) of the whole image with (x & 255, y & 255, revision & 255) instead
    // of one colour, so a still put together from tiles (ViewRequest::region) can be
    // compared with the untiled image.
    bool position_pattern = false;
  };
  NullViewBackend() : NullViewBackend(Hooks()) {}
  explicit NullViewBackend(Hooks hooks);

  // The colour of a frame that shows `revision` (red, green, blue from its low bytes).
  static uint32_t revision_colour(uint64_t revision);

  const ContextInfo& context_info() const override { return info_; }
  int max_param_slots() const override { return 1 << 26; }
  scene::Status set_scene(const scene::FlatScene& flat) override;
  scene::Status upload_parameters(const scene::FlatScene& flat) override;
  scene::Status set_raymarch_fragment(const std::string& fragment) override;
  const std::string& raymarch_fragment_source() const override { return source_; }
  uint64_t program_generation() const override { return generation_; }
  // What the generator would choose for the last scene (no program is generated).
  codegen::SceneEvaluation evaluation() const override { return evaluation_; }
  double last_compile_ms() const override { return 0; }
  size_t grid_memory_bytes() const override { return 0; }
  size_t image_memory_bytes() const override { return 0; }
  void show(std::shared_ptr<const scene::SceneGraph> scene,
            std::shared_ptr<const scene::FlatScene> flat, const scene::RenderSettings& settings,
            uint64_t revision) override;
  scene::Status render(const ViewRequest& request, ViewImage* out) override;
  bool prepares_off_thread(const scene::FlatScene&) const override { return bool(hooks_.on_prepare); }
  std::unique_ptr<ProgramPreparer> make_preparer(std::string* error) const override;

  uint64_t renders() const { return renders_.load(); }
  uint64_t compiles() const { return compiles_.load(); }
  uint64_t uploads() const { return uploads_.load(); }
  uint64_t tiles() const { return tiles_.load(); }  // renders of a region
  uint64_t preparations() const { return preparations_->load(); }  // prepare() calls

 private:
  Hooks hooks_;
  ContextInfo info_;
  std::string source_;
  codegen::SceneEvaluation evaluation_ = codegen::SceneEvaluation::kStraightLine;
  uint64_t generation_ = 0;
  uint64_t revision_ = 0;
  std::atomic<uint64_t> renders_{0}, compiles_{0}, uploads_{0}, tiles_{0};
  // Shared with the preparers, which may outlive a call on another thread.
  std::shared_ptr<std::atomic<uint64_t>> preparations_ = std::make_shared<std::atomic<uint64_t>>(0);
};

}  // namespace dfm::render
