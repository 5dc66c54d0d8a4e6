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
// depends on parameter values. The interpreter always reads directly (its indices are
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
//     instruction. Fastest per evaluation for small scenes, but its source (and compile
//     time) grows with the scene, and every topology edit compiles a new program.
//   kInterpreter: one fixed program (shaders/sdf/interpreter.glsl) that reads the scene's
//     objects, BVH and parameters from buffer textures (interpreter_tables) and evaluates
//     only the objects whose bounds a point is near. Its source depends only on the light
//     count, whether there are grids, images, materials and displacement maps, and the
//     deepest object's stack size, so adding or deleting nodes is an upload.
//   kAuto: choose_evaluation.
enum class SceneEvaluation { kAuto, kStraightLine, kInterpreter };

struct GeneratorOptions {
  ParamAccess param_access = ParamAccess::kDirect;
  SceneEvaluation evaluation = SceneEvaluation::kStraightLine;
};

// The scenes the straight-line program serves under kAuto: at most this many
// instructions (a few objects). Measured on llvmpipe (bench/scale_bench, README).
constexpr size_t kStraightLineMaxInstructions = 96;
// The interpreter's stacks are local arrays; deeper objects go to the straight-line code.
constexpr uint32_t kInterpreterMaxPointDepth = 16;
constexpr uint32_t kInterpreterMaxHitDepth = 64;

// kAuto resolved for `flat`: the straight-line program for small scenes, the interpreter
// for the rest (and for every scene whose objects fit its stacks but whose straight-line
// code would be large).
SceneEvaluation choose_evaluation(const scene::FlatScene& flat);

// The buffer-texture contents the interpreter reads (shaders/sdf/interpreter.glsl gives
// the layout). `code` follows the topology; `bvh` the parameters, so a parameter edit
// rebuilds only it.
struct InterpreterTables {
  std::vector<glm::uvec4> code;
  int object_table = 0;
  int leaf_table = 0;
};
struct InterpreterBvh {
  std::vector<glm::vec4> texels;
  int unbounded = 0;
  int nodes = 0;
};
InterpreterTables interpreter_code(const scene::FlatScene& flat);
InterpreterBvh interpreter_bvh(const sdf::Program& program);

struct GeneratedShader {
  std::string vertex_source;
  std::string fragment_source;
  uint32_t param_slots = 0;        // size of the parameter buffer in vec4 slots
  uint32_t light_count = 0;
  uint64_t topology_revision = 0;  // of the scene it was generated from
  SceneEvaluation evaluation = SceneEvaluation::kStraightLine;  // resolved (never kAuto)
};

// The samplerBuffer (RGBA32F, one texel per slot) the parameters live in.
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
// the parameter access), for inspection and for tests.
std::string generate_scene_function(const scene::FlatScene& flat,
                                    const GeneratorOptions& options = {});

// Assembles a complete fragment shader around a given scene-function source (used by
// generate_shader, and by bench/ to time a hand-written scene in the same frame code).
// A float as a GLSL literal that reads back bit for bit ("1.0", "0.1", "-2.5e-07").
std::string glsl_float(float value);

std::string assemble_fragment_shader(const std::string& scene_function, uint32_t param_slots,
                                     uint32_t light_count, ShaderVariant variant);

}  // namespace dfm::codegen
