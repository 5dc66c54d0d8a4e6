// What the server's render thread needs of a renderer (rpc/render_engine.h): keep a
// scene's program and parameters loaded, serve a custom fragment shader, and draw view
// requests. Two implementations: the GL one (render::Renderer + render::ViewRenderer, on
// EGL or OSMesa) and a null one (render/null_view_backend.h) that draws no pixels, so the
// engine's scheduling, mailboxes, takeover, cancellation and expiry are tested without a
// GPU or a software rasterizer. Not thread-safe: one thread calls every method.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "codegen/shader_generator.h"
#include "render/gl_context.h"
#include "render/view_renderer.h"
#include "scene/flatten.h"
#include "scene/graph.h"
#include "scene/status.h"

namespace dfm::render {

// Prepares a topology's programs on a thread of its own (issue 17: "built off the render
// thread ... never blocking frames"), so that the render thread's set_scene that follows
// finds them in the driver's shader cache instead of compiling. Made, used and destroyed
// on that one thread (ViewBackend::make_preparer).
class ProgramPreparer {
 public:
  virtual ~ProgramPreparer() = default;
  // Compiles `flat`'s programs and draws with them once. A failure is the compiler's log;
  // the render thread's own set_scene then reports it.
  virtual scene::Status prepare(const scene::FlatScene& flat) = 0;
};

class ViewBackend {
 public:
  virtual ~ViewBackend() = default;

  virtual const ContextInfo& context_info() const = 0;
  // The most parameter slots a scene may have (Renderer::max_param_slots).
  virtual int max_param_slots() const = 0;
  // Loads `flat`'s programs (compiling when its topology needs it) and parameters. On
  // failure the message is the compiler's log in full, and the previous programs keep
  // serving.
  virtual scene::Status set_scene(const scene::FlatScene& flat) = 0;
  // A parameter edit: `flat` has the topology of the last set_scene.
  virtual scene::Status upload_parameters(const scene::FlatScene& flat) = 0;
  // A custom ray-marching fragment (§5.2.4); a failure (message: the compiler's log) keeps
  // the previous one.
  virtual scene::Status set_raymarch_fragment(const std::string& fragment) = 0;
  virtual const std::string& raymarch_fragment_source() const = 0;
  // Grows by one with every program change (never with a parameter upload).
  virtual uint64_t program_generation() const = 0;
  // The serving program's evaluation (straight-line or templates).
  virtual codegen::SceneEvaluation evaluation() const = 0;
  virtual double last_compile_ms() const = 0;
  virtual size_t grid_memory_bytes() const = 0;
  virtual size_t image_memory_bytes() const = 0;
  // The snapshot the next frames show (ViewRenderer::set_scene).
  virtual void show(std::shared_ptr<const scene::SceneGraph> scene,
                    std::shared_ptr<const scene::FlatScene> flat,
                    const scene::RenderSettings& settings, uint64_t revision) = 0;
  // Draws `request` (ViewRenderer::render).
  virtual scene::Status render(const ViewRequest& request, ViewImage* out) = 0;
  // Frees what tiles (ViewRequest::region) keep between calls (Renderer::
  // release_region_targets): called once no still is being drawn.
  virtual void release_tile_memory() {}

  // Whether set_scene(flat) would compile, and a ProgramPreparer would spare the render
  // thread that compile (false where nothing can be prepared elsewhere).
  virtual bool prepares_off_thread(const scene::FlatScene& flat) const {
    (void)flat;
    return false;
  }
  // A preparer for this backend's programs, or null with the reason in *error. Called on
  // the thread that will use it; thread-safe (reads only what construction fixed).
  virtual std::unique_ptr<ProgramPreparer> make_preparer(std::string* error) const {
    if (error) *error = "this backend prepares nothing off the render thread";
    return nullptr;
  }
};

// The GL backend on `kind`; on failure every failed attempt (Renderer::create).
scene::Result<std::unique_ptr<ViewBackend>> create_gl_view_backend(BackendKind kind);

}  // namespace dfm::render
