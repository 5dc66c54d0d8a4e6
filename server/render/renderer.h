// The offscreen sphere-tracing renderer: owns one GL context (render/gl_context.h), the
// programs generated for the current scene, the parameter buffer and the three render
// targets of §5.5/§5.6 (colour, object id, depth). Not thread-safe by design: every call
// must come from the thread that created it (the render thread, DESIGN.md "A frame").
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "codegen/shader_generator.h"
#include "render/gl_context.h"
#include "scene/camera.h"
#include "scene/catalogue.h"
#include "scene/overlay.h"
#include "scene/status.h"

namespace dfm::render {

// The largest frame side in pixels.
constexpr int kMaxFrameSide = 8192;

struct Frame {
  int width = 0;
  int height = 0;
  std::vector<uint8_t> rgba;   // width * height * 4, top row first
  std::vector<uint32_t> ids;   // object id per pixel, 0 = background
  std::vector<float> depth;    // window depth in [0, 1] per pixel (eq. 5.1), 1 = background
  double render_ms = 0;        // GPU time of the ray-marching pass (glFinish-bounded)
  // The ray-marching pass ran past the frame budget (set_frame_budget_ms) and was cut
  // short: rows below `abandoned_at_row` (from the top) are black.
  bool abandoned = false;
  int abandoned_at_row = 0;

  uint32_t id_at(int x, int y) const { return ids[size_t(y) * size_t(width) + size_t(x)]; }
  float depth_at(int x, int y) const { return depth[size_t(y) * size_t(width) + size_t(x)]; }
};

// What a frame's colour target shows (raymarch.frag u_view_mode). A uniform: switching
// modes never recompiles. The id and depth targets are the same in every mode.
enum class ViewMode : int {
  kShaded = 0,        // the lit, coloured image
  kWorkImage = 1,     // sphere-tracing steps of each primary ray (Fig. 4.14, work_image.h)
  kShadowsAndAo = 2,  // white surfaces lit only by shadow and AO terms (Fig. 5.6e)
};

// A rectangle of a frame in pixels, rows from the top.
struct PixelRect {
  int x = 0, y = 0, width = 0, height = 0;
};

// Per-frame options of a viewer (dfm.proto ViewerState.view_modes, ViewerQuality.supersample).
struct ViewOptions {
  ViewMode mode = ViewMode::kShaded;
  // Anti-aliasing by supersampling (§5.5): 2 ray-marches at twice the width and height and
  // resolves colour by averaging each 2x2 block; ids and depth take one sample of the block
  // (nearest neighbour), so a pick always names a real object. Four times the cost; 1 = off.
  // Falls back to 1 when twice the size would exceed the largest frame side.
  int supersample = 1;
  // The selected object, outlined in yellow where the id target changes between it and
  // anything else (§5.6), after the overlays; 0 = no outline.
  uint32_t outline = 0;
  // A tile: when `region.width` > 0, only this rectangle of the width x height frame is
  // drawn and read back, and *frame holds just its pixels (frame->width, height are the
  // region's). Each pixel is computed as in the whole frame: the viewport is the whole
  // frame's and a scissor bounds the draw, so gl_FragCoord and every uniform are the same
  // and tiles put together equal the untiled frame bit for bit. Tiles draw into targets of
  // their own (render_region_targets), so frames rendered between two tiles neither
  // resize nor overwrite them. No overlays or outline with a region (they need
  // neighbouring pixels): such a call is refused.
  PixelRect region{};
};

struct ProgramSources {
  std::string vertex;
  std::string raymarch_fragment;
  std::string probe_fragment;  // may be empty: probe() then fails
  uint32_t param_slots = 0;
};

class Renderer {
 public:
  // Creates the context and loads GL; on failure every failed attempt, one per line.
  static scene::Result<std::unique_ptr<Renderer>> create(BackendKind backend);
  ~Renderer();

  const ContextInfo& context_info() const { return context_->info(); }

  // Compiles and links new programs. On failure the message is the compiler's or linker's
  // log in full (codegen::parse_compile_log reads it), and the previous programs keep
  // serving (DESIGN.md).
  scene::Status set_programs(const ProgramSources& sources);
  // Generator options suited to this context (private parameter copy on software
  // rasterizers, see codegen::ParamAccess).
  codegen::GeneratorOptions generator_options() const;
  // Whether set_scene(flat) would compile: false where the programs serving, or ones
  // linked before (templates of the same shapes), already fit its topology.
  bool needs_compile(const scene::FlatScene& flat) const;
  // Generates and compiles both variants for `flat`, then uploads its parameters.
  scene::Status set_scene(const scene::FlatScene& flat);
  // The same with explicit generator options (e.g. ParamAccess::kLiterals for a one-shot
  // render).
  scene::Status set_scene(const scene::FlatScene& flat, const codegen::GeneratorOptions& options);
  // The programs of set_scene(flat), with its parameters, grids and images, but object
  // tables and a candidate grid of one empty texel each in place of the scene's (the
  // same formats bound, so a driver that generates code per binding state generates the
  // same): what a ProgramPreparer compiles and draws with, at the cost of the shader and
  // not of the scene's size. Frames drawn then show the unbounded objects at most.
  scene::Status set_scene_programs(const scene::FlatScene& flat);
  // Replaces only the ray-marching fragment shader (a custom shader, §5.2.4), keeping the
  // vertex and probe programs and the parameter layout. On failure the message is the
  // compiler's log, and the previous program keeps serving.
  scene::Status set_raymarch_fragment(const std::string& fragment);
  // The fragment source of the ray-marching program now serving (generated or custom).
  const std::string& raymarch_fragment_source() const;
  // A time budget for the ray-marching pass, 0 = none. With a budget the pass is drawn
  // in horizontal bands, each finished before the next starts; once the budget is spent
  // the remaining bands are skipped and the frame comes back marked `abandoned`. Meant
  // for custom shaders, whose cost the server cannot know; one band is the most a frame
  // overruns by.
  void set_frame_budget_ms(double ms) { frame_budget_ms_ = ms; }
  double frame_budget_ms() const { return frame_budget_ms_; }
  // Tiles (ViewOptions::region) keep their targets between calls (at the largest frame
  // asked for; the supersampled one at the last frame's size), so a still drawn tile by
  // tile allocates once; this frees them (after the last tile).
  void release_region_targets();

  // Uploads the parameters of `flat` (a parameter edit: no compile), and for the
  // interpreter the bounding volume hierarchy built from them. `flat` must have the
  // topology of the last set_scene (or the straight-line program's slot count).
  scene::Status upload_parameters(const scene::FlatScene& flat);
  // Which scene function serves (codegen::SceneEvaluation; never kAuto).
  codegen::SceneEvaluation evaluation() const;

  // Renders one frame into *frame (its buffers are reused). Fails if no program is loaded
  // or the size is bad.
  // `overlays` (grid, manipulators, axes) are rasterized over the ray-marched image.
  // Overlays are drawn at the frame's size after any supersampling resolve.
  scene::Status render(const scene::Camera& camera, const scene::RenderSettings& settings,
                       int width, int height, Frame* frame,
                       const std::vector<scene::OverlayDraw>* overlays = nullptr,
                       const ViewOptions& view = {});

  // Evaluates the loaded scene's distance function on the GPU at `points`: out[i] =
  // (distance, leaf index). For CPU/GPU agreement tests and GPU distance queries.
  scene::Status probe(const std::vector<glm::vec3>& points, std::vector<glm::vec2>* out);

  // Grows by one with every successful set_programs: parameter edits never change it.
  uint64_t program_generation() const { return program_generation_; }
  // GPU memory held by the scene's distance-grid atlas (render/grid_textures.h), in bytes;
  // 0 for scenes without grids. What the server reports as grid memory.
  size_t grid_memory_bytes() const;
  // Grows by one with every atlas upload: only when the set of grids changes.
  uint64_t grid_uploads() const;
  // The same for the images' texture array (image_textures.h).
  size_t image_memory_bytes() const;
  uint64_t image_uploads() const;
  double last_compile_ms() const { return last_compile_ms_; }
  // The most parameter slots a scene may have: the buffer texture's texel limit.
  int max_param_slots() const { return max_param_slots_; }
  // Whether the context has GL 4.2's image loads for the scene's buffers
  // (codegen::TableAccess::kImageLoad); generator_options() picks them on software
  // rasterizers.
  bool image_loads() const;

 private:
  struct Impl;
  Renderer(std::unique_ptr<GlContext> context, std::unique_ptr<Impl> impl);

  // set_scene, with the scene's object tables and candidate grid or (`tables` false) empty ones.
  scene::Status load_scene(const scene::FlatScene& flat, const codegen::GeneratorOptions& options, bool tables);

  std::unique_ptr<GlContext> context_;
  std::unique_ptr<Impl> impl_;
  uint64_t program_generation_ = 0;
  double last_compile_ms_ = 0;
  double frame_budget_ms_ = 0;
  int max_param_slots_ = 0;
};

}  // namespace dfm::render
