// Scene -> GLSL (§5.4.4). Returns source strings and the parameter layout; never touches
// GL. One emitter per section (prolog, parameter block, distance library, scene
// function, leaf tables, body), in the manner of Filament's shader generator.
//
// The scene function is emitted from the flat instruction stream (scene/flatten.h), the
// same stream the CPU evaluator interprets, so the two agree in structure; every number
// it uses is read from the parameter buffer by slot, so parameter edits leave the
// source byte for byte and only topology edits change it.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "codegen/scene_tables.h"
#include "scene/flatten.h"

namespace dfm::codegen {

enum class ShaderVariant {
  kRaymarch,  // shaders/raymarch.frag: colour, id and depth targets (§5.5, §5.6)
  kProbe,     // shaders/probe.frag: evaluates the field at points from a texture
};

// How the scene function reads the parameter buffer (a buffer texture, dfm_params).
// kDirect fetches each slot where it is used; the private copy loads the distance
// field's slots into a function-local array once per invocation. On llvmpipe that
// measured 3.5x faster than reading the parameters inside the marching loop
// (bench/frame_bench); GPUs read them at cache speed, where a large private array would
// only spill. The renderer picks by the context's software flag; the choice never
// depends on parameter values. Templates always read directly (their indices are
// data).
//
// kLiterals is the exception to "parameters never reach the source": a specialization
// that prints the current values as constants (locale-independent, shortest round-trip
// form, so the numbers are bit-exact) and lets the compiler fold them — identity
// rotations vanish, for one. Every parameter edit then needs a new program, so it is for
// one-shot renders (dfm-render) and for refining an idle view, never for interaction.
enum class ParamAccess { kDirect, kPrivateCopy, kLiterals };

// How the scene function evaluates the field (issue 17).
//   kStraightLine: code generated from the scene's instruction stream, one statement per
//     instruction. Fastest for small scenes, but its source (and compile time) grows with
//     the scene, and every topology edit compiles a new program.
//   kTemplates: one generated function per object shape, fed by data: the objects'
//     placements and a candidate grid in buffer textures (codegen/scene_tables.h,
//     shaders/sdf/scene_grid.glsl), so a point evaluates only the objects that can be
//     nearest to it and the source follows the scene's shapes, not its size: adding or
//     deleting an object of a shape already present is an upload.
//   kAuto: choose_evaluation.
enum class SceneEvaluation { kAuto, kStraightLine, kTemplates };

// How the shader reads its buffers (the parameters, and for templates the object tables
// and the candidate grid): the same buffer textures either way, bound both as textures and
// as images (render/renderer.cpp).
//   kTexelFetch: texelFetch on samplerBuffers (GLSL 3.30).
//   kImageLoad: imageLoad on readonly imageBuffers (GLSL 4.20). llvmpipe builds a texel
//     fetch of a 32-bit format as a called function, so every fetch spills the caller's
//     vector registers; an image load is inlined. The templates frame at 1,000 objects
//     measured 16-20% faster so (bench/frame_lab, alternating), with an equal image.
// The renderer picks kImageLoad on software rasterizers with GL 4.2, kTexelFetch elsewhere.
enum class TableAccess { kTexelFetch, kImageLoad };

struct GeneratorOptions {
  ParamAccess param_access = ParamAccess::kDirect;
  SceneEvaluation evaluation = SceneEvaluation::kStraightLine;
  TableAccess table_access = TableAccess::kTexelFetch;
};

// The scenes the straight-line program serves under kAuto: at most this many
// instructions (a few objects). Measured on llvmpipe (bench/render_scale_bench, README).
constexpr size_t kStraightLineMaxInstructions = 96;

// kAuto resolved for `flat`: the straight-line program for small scenes and for scenes
// of more shapes than codegen::kMaxTemplates, templates for the rest.
SceneEvaluation choose_evaluation(const scene::FlatScene& flat);

struct GeneratedShader {
  std::string vertex_source;
  std::string fragment_source;
  uint32_t param_slots = 0;        // size of the parameter buffer in vec4 slots
  uint32_t light_count = 0;
  uint64_t topology_revision = 0;  // of the scene it was generated from
  SceneEvaluation evaluation = SceneEvaluation::kStraightLine;  // resolved (never kAuto)
  // Templates: the program's hoisting plan (scene_tables.h GpuGrid), which pack_grid
  // needs for the grids it draws with.
  std::vector<uint32_t> hoisting;
};

// Straight-line shaders say how many parameter slots they were generated for.
constexpr const char* kParamSlotsDefine = "#define DFM_PARAM_SLOTS ";
// The samplerBuffer or imageBuffer (RGBA32F, one texel per slot) the parameters live in.
constexpr const char* kParamArrayName = "dfm_params";
// The sampler3D of the grid atlas (shaders/sdf/grid.glsl), declared only by programs with
// grids; the renderer binds the atlas to it (render/grid_textures.h).
constexpr const char* kGridAtlasName = "dfm_grid_atlas";
// The sampler2DArray of the scene's images (shaders/sdf/materials.glsl), declared only by
// programs with images; the renderer binds the texture array to it.
constexpr const char* kImageArrayName = "dfm_images";

GeneratedShader generate_shader(const scene::FlatScene& flat, ShaderVariant variant,
                                const GeneratorOptions& options = {});

// Only the scene distance function `vec2 dfm_scene(vec3 p)` (with the leaf tables and
// the parameter access), for inspection and for tests. `hoisting`, where given, receives
// a templates program's hoisting plan (GeneratedShader::hoisting).
std::string generate_scene_function(const scene::FlatScene& flat,
                                    const GeneratorOptions& options = {},
                                    std::vector<uint32_t>* hoisting = nullptr);

// Assembles a complete fragment shader around a given scene-function source (used by
// generate_shader, and by bench/ to time a hand-written scene in the same frame code).
// A float as a GLSL literal that reads back bit for bit ("1.0", "0.1", "-2.5e-07").
std::string glsl_float(float value);

// `param_slots` 0 writes no kParamSlotsDefine (templates). `access` must be the one the
// scene function was generated with.
std::string assemble_fragment_shader(const std::string& scene_function, uint32_t param_slots,
                                     uint32_t light_count, ShaderVariant variant,
                                     TableAccess access = TableAccess::kTexelFetch);

}  // namespace dfm::codegen
