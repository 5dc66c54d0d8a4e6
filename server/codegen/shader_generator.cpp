#include "codegen/shader_generator.h"

#include <algorithm>
#include <charconv>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <string_view>
#include <vector>

namespace dfm::shader_sources {
std::string_view find(std::string_view path);  // embedded at build time (shaders/)
}

namespace dfm::codegen {
namespace {

using sdf::Instruction;
using sdf::OpCode;

// A sphere alone under a rigid transform needs only its centre: tr_translate in place of
// tr_rigid, one slot fewer to read (a texel fetch per evaluation where parameters are
// data) and no rotation. Texturing (the leaf point) still rotates.
bool translation_only(const std::vector<Instruction>& code, size_t at) {
  return code[at].op == OpCode::kPushRigid && at + 2 < code.size() && code[at + 1].op == OpCode::kSphere &&
         code[at + 2].op == OpCode::kPopPoint;
}

std::string_view embedded(std::string_view path) {
  std::string_view text = shader_sources::find(path);
  if (text.empty()) {
    std::fprintf(stderr, "dfm::codegen: embedded shader %.*s is missing\n", int(path.size()),
                 path.data());
    std::abort();
  }
  return text;
}

// Integers only: slots, leaf indices, counts. Locale-independent by construction.
std::string num(uint64_t v) { return std::to_string(v); }

// How generated code names parameter slots and leaves. The scene function names them
// absolutely ("DFM_P(12)", "3.0"); a template (scene_tables.h) relative to the bases of
// its object ("DFM_P(b.y + 2)", "float(l + 1)"), with `segment` giving each instruction's
// base. `at` is the instruction being emitted.
struct Names {
  const std::vector<uint8_t>* segment = nullptr;
  // Straight-line code with a private copy: rigid pushes (by slot) whose rotation
  // dfm_prepare() turned into the matrix dfm_rot[index] once per invocation.
  const std::map<uint32_t, uint32_t>* rotations = nullptr;
  // Read the parameter buffer itself, not the private copy (which holds only what the
  // distance function reads): for code that runs once per invocation, like texturing.
  bool buffer = false;
  // A hoisted object (scene_tables.h GpuGrid): its slots are the registers hoist[i], the
  // i-th (segment, slot) it reads, recorded here as the code is written.
  std::string hoist;
  std::vector<std::pair<uint8_t, uint32_t>>* hoisted_slots = nullptr;
  mutable size_t at = 0;
  std::string param(uint32_t slot) const {
    if (hoisted_slots) {
      const std::pair<uint8_t, uint32_t> key{(*segment)[at], slot};
      size_t i = 0;
      while (i < hoisted_slots->size() && (*hoisted_slots)[i] != key) ++i;
      if (i == hoisted_slots->size()) hoisted_slots->push_back(key);
      return hoist + "[" + num(i) + "]";
    }
    if (!segment) return (buffer ? "dfm_param(" : "DFM_P(") + num(slot) + ")";
    static const char* const kBase[] = {"b.x", "b.y", "b.z", "b.w"};
    return "DFM_P(" + std::string(kBase[(*segment)[at]]) + " + " + num(slot) + ")";
  }
  std::string leaf(uint32_t index) const {
    return segment ? "float(l + " + num(index) + ")" : num(index) + ".0";
  }
  std::string leaf_test(uint32_t index) const {
    return (segment ? "leaf == " : "leaf == ") + num(index);
  }
};

// The rigid pushes of straight-line code whose rotation the private copy holds as a
// matrix, by slot: a quaternion rotation costs some 15 more operations at every
// evaluation than a matrix, where parameters sit in registers (software rasterizers).
std::map<uint32_t, uint32_t> rotation_matrices(const scene::FlatScene& flat, const GeneratorOptions& o) {
  std::map<uint32_t, uint32_t> out;
  if (o.param_access != ParamAccess::kPrivateCopy || o.evaluation == SceneEvaluation::kTemplates) return out;
  const std::vector<Instruction>& code = flat.program.code;
  for (size_t at = 0; at < code.size(); ++at)
    if (code[at].op == OpCode::kPushRigid && !translation_only(code, at))
      out.emplace(code[at].slot, uint32_t(out.size()));
  return out;
}

void emit_param_access(std::string& out, const scene::FlatScene& flat, const GeneratorOptions& o) {
  const uint32_t slots = uint32_t(flat.program.params.size());
  if (o.evaluation == SceneEvaluation::kTemplates) {
    // Templates index parameters by data (their objects' bases), so they read the buffer;
    // their dfm_prepare() readies the candidate grid (shaders/sdf/scene_grid.glsl).
    out += "#define DFM_P(i) dfm_param(i)\n";
    return;
  }
  // Straight-line code: its dfm_prepare() readies the objects' hull (sdf/hull.glsl) first.
  out += "// ---- shaders/sdf/hull.glsl ----\n";
  out += embedded("sdf/hull.glsl");
  out += "\n";
  if (o.param_access == ParamAccess::kDirect) {
    out += "#define DFM_P(i) dfm_param(i)\n";
    out += "void dfm_prepare() { dfm_prepare_hull(); }\n";
    return;
  }
  out += "#define DFM_P(i) dfm_p[i]\n";
  if (o.param_access == ParamAccess::kLiterals) {
    out += "const vec4 dfm_p[" + num(slots) + "] = vec4[](\n";
    for (uint32_t i = 0; i < slots; ++i) {
      const glm::vec4 v = flat.program.params[i];
      out += "    vec4(" + glsl_float(v.x) + ", " + glsl_float(v.y) + ", " + glsl_float(v.z) + ", " +
             glsl_float(v.w) + ")" + (i + 1 < slots ? ",\n" : ");\n");
    }
    out += "void dfm_prepare() { dfm_prepare_hull(); }\n";
    return;
  }
  // Unrolled, and only the slots the distance function reads (not colours or lights):
  // constant indices let the compiler keep the copy in registers.
  // A rigid push's rotation is held as a matrix instead (rotation_matrices).
  const std::map<uint32_t, uint32_t> rotations = rotation_matrices(flat, o);
  std::vector<bool> used(slots, false);
  const std::vector<Instruction>& code = flat.program.code;
  for (size_t at = 0; at < code.size(); ++at) {
    const bool rotation_elsewhere = translation_only(code, at) || rotations.count(code[at].slot);
    for (uint32_t k = rotation_elsewhere ? 1 : 0; k < sdf::slots_read(code[at].op); ++k)
      used[code[at].slot + k] = true;
  }
  out += "vec4 dfm_p[" + num(slots) + "];  // per-invocation copy of the slots dfm_scene reads\n";
  if (!rotations.empty()) {
    out += "mat3 dfm_rot[" + num(uint32_t(rotations.size())) + "];  // rigid pushes' rotations\n";
    // The rotation matrix of the unit quaternion q (x, y, z, w), by columns.
    out += "mat3 dfm_rotation(vec4 q) {\n"
           "  return mat3(1.0 - 2.0 * (q.y * q.y + q.z * q.z), 2.0 * (q.x * q.y + q.w * q.z), 2.0 * (q.x * q.z - q.w * q.y),\n"
           "              2.0 * (q.x * q.y - q.w * q.z), 1.0 - 2.0 * (q.x * q.x + q.z * q.z), 2.0 * (q.y * q.z + q.w * q.x),\n"
           "              2.0 * (q.x * q.z + q.w * q.y), 2.0 * (q.y * q.z - q.w * q.x), 1.0 - 2.0 * (q.x * q.x + q.y * q.y));\n"
           "}\n";
  }
  out += "void dfm_prepare() {\n  dfm_prepare_hull();\n";
  for (uint32_t i = 0; i < slots; ++i)
    if (used[i]) out += "  dfm_p[" + num(i) + "] = dfm_param(" + num(i) + ");\n";
  for (const auto& [slot, index] : rotations)
    out += "  dfm_rot[" + num(index) + "] = dfm_rotation(dfm_param(" + num(slot) + "));\n";
  out += "}\n";
}

void emit_prolog(std::string& out, uint32_t light_count, TableAccess access) {
  out += access == TableAccess::kImageLoad ? "#version 420 core\n" : "#version 330 core\n";
  out += "// Generated by dfm::codegen::generate_shader(); do not edit.\n";
  out += "#define DFM_LIGHT_COUNT " + num(light_count) + "\n";
  out += "#define DFM_LIGHTING_SLOT " + num(scene::kLightingSlot) + "\n";
  out += "#define DFM_MARCH_SLOT " + num(scene::kMarchSlot) + "\n";
  out += "#define DFM_FIRST_LIGHT_SLOT " + num(scene::kFirstLightSlot) + "\n";
  out += "#define DFM_SLOTS_PER_LIGHT " + num(scene::kSlotsPerLight) + "\n";
  out += "#define DFM_ENVIRONMENT_SLOT " + num(scene::kEnvironmentSlot) + "\n";
  out += "#define DFM_SLOTS_PER_MATERIAL " + num(scene::kSlotsPerMaterial) + "\n";
}

// A read-only buffer of RGBA texels (`kind`: "" float, "u" unsigned), declared for
// `access`, and `type accessor(int i)` that reads texel i of it.
void emit_buffer(std::string& out, TableAccess access, const char* kind, const std::string& name,
                 const std::string& accessor) {
  const std::string type = std::string(kind) + "vec4";
  if (access == TableAccess::kImageLoad) {
    out += std::string("layout(rgba32") + (*kind ? "ui" : "f") + ") readonly uniform " + kind + "imageBuffer " +
           name + ";\n";
    out += type + " " + accessor + "(int i) { return imageLoad(" + name + ", i); }\n";
  } else {
    out += std::string("uniform ") + kind + "samplerBuffer " + name + ";\n";
    out += type + " " + accessor + "(int i) { return texelFetch(" + name + ", i); }\n";
  }
}

// The parameter buffer is a buffer texture (RGBA32F, one texel per slot): no size limit
// but memory (a uniform block held 4,096 slots). Everything reads it through
// dfm_param(slot): the frame code (raymarch.frag, sdf/surface.glsl) for lights, materials
// and colours, and the scene function through DFM_P.
void emit_param_block(std::string& out, TableAccess access) {
  emit_buffer(out, access, "", kParamArrayName, "dfm_param");
}

void emit_library(std::string& out) {
  for (const char* file : {"sdf/primitives.glsl", "sdf/transforms.glsl", "sdf/operators.glsl",
                           "sdf/texturing.glsl"}) {
    out += "// ---- shaders/";
    out += file;
    out += " ----\n";
    out += embedded(file);
    out += "\n";
  }
}

void emit_leaf_tables(std::string& out, const scene::FlatScene& flat) {
  const size_t n = flat.leaves.size();
  const size_t size = n ? n : 1;  // GLSL has no zero-length arrays
  std::string ids, colors;
  for (size_t i = 0; i < size; ++i) {
    ids += (i ? ", " : "") + (i < n ? num(flat.program.leaf_pick_ids[i]) : "0") + "u";
    colors += (i ? ", " : "") + (i < n ? num(flat.leaves[i].color_slot) : "0");
  }
  out += "// Leaf index -> pick id (§5.6) and first appearance slot (scene/flatten.h).\n";
  out += "const uint dfm_leaf_ids[" + num(size) + "] = uint[](" + ids + ");\n";
  out += "const int dfm_leaf_color_slots[" + num(size) + "] = int[](" + colors + ");\n";
  out += "uint dfm_leaf_id(float leaf) { return leaf < 0.0 ? 0u : dfm_leaf_ids[int(leaf)]; }\n";
  out += "int dfm_leaf_color_slot(int leaf) { return dfm_leaf_color_slots[leaf]; }\n";
}

// The arguments of the row's function after the point or hits, as GLSL: the slots it
// reads with their component selections (sdf/ops.h), e.g. "DFM_P(12).xyz, DFM_P(12).w".
std::string call_arguments(const Names& n, const sdf::OpRow& row, uint32_t slot) {
  std::string out;
  for (uint8_t i = 0; i < row.arg_count; ++i) {
    if (i) out += ", ";
    out += n.param(slot + sdf::arg_slot(row.args[i]));
    out += sdf::swizzle_suffix(sdf::arg_swizzle(row.args[i]));
  }
  return out;
}

// `glsl(first, arguments)`, the arguments after `first` only where the row has any.
std::string call(const Names& n, const sdf::OpRow& row, uint32_t slot, const std::string& first) {
  const std::string args = call_arguments(n, row, slot);
  return std::string(row.glsl) + "(" + first + (args.empty() ? "" : ", " + args) + ")";
}

// shaders/sdf/grid.glsl (the atlas sampler and sd_grid), only for scenes with grids: the
// others keep their source, and no sampler that nothing binds.
void emit_grid_library(std::string& out, const scene::FlatScene& flat) {
  if (flat.program.grids.empty()) return;
  out += "// ---- shaders/sdf/grid.glsl ----\n";
  out += embedded("sdf/grid.glsl");
  out += "\n";
}

// shaders/sdf/materials.glsl with the scene's counts: the image sampler (only for scenes
// with images) and the solid textures. Before the scene function, whose displacement maps
// read images.
// The templates' source must not change with the scene's size, so it gets only whether
// there are any (`presence`): the frame code only tests these against zero.
void emit_material_library(std::string& out, const scene::FlatScene& flat, bool presence) {
  auto count = [presence](size_t n) { return num(presence ? (n > 0 ? 1 : 0) : n); };
  out += "#define DFM_IMAGE_COUNT " + count(flat.program.images.size()) + "\n";
  out += "#define DFM_MATERIAL_COUNT " + count(flat.materials.size()) + "\n";
  out += "#define DFM_FIRST_MATERIAL_SLOT " + num(flat.first_material_slot) + "\n";
  size_t maps = 0;
  for (const Instruction& ins : flat.program.code) maps += ins.op == OpCode::kDisplaceMap;
  out += "#define DFM_DISPLACEMENT_MAPS " + count(maps) + "\n";
  out += "// ---- shaders/sdf/materials.glsl ----\n";
  out += embedded("sdf/materials.glsl");
  out += "\n";
}

// A point transform: the expression of the pushed point.
std::string push_expression(const Names& n, const Instruction& ins, const std::string& p) {
  return call(n, sdf::op_row(ins.op), ins.slot, p);
}

// `vec3 <signature>`: the point in the leaf's own frame, through the same transforms as
// the scene function, for texturing the hit (§4.5.1) in object space. `leaf` is the
// function's leaf argument.
void emit_leaf_point_function(std::string& out, const std::string& signature,
                              const std::vector<Instruction>& code, uint32_t max_point_depth,
                              const Names& n) {
  out += "vec3 " + signature + " {\n";
  for (uint32_t i = 1; i < max_point_depth; ++i) out += "  vec3 p" + num(i) + ";\n";
  uint32_t pd = 0;
  for (size_t i = 0; i < code.size(); ++i) {
    const Instruction& ins = code[i];
    n.at = i;
    const std::string p = "p" + num(pd);
    if (is_leaf(ins.op) && ins.op != OpCode::kEmpty) {
      out += "  if (leaf == " + num(ins.arg) + ") return " + p + ";\n";
    } else if (sdf::is_push(ins.op)) {
      out += "  p" + num(pd + 1) + " = " + push_expression(n, ins, p) + ";\n";
      ++pd;
    } else if (ins.op == OpCode::kPopPoint || ins.op == OpCode::kPopScale) {
      --pd;
    }
  }
  out += "  return p0;\n}\n";
}

// The spacing of a grid leaf's samples in world units, or 0 for every other leaf:
// raymarch.frag's normal takes its differences at least one spacing either side on a grid,
// since those of trilinear interpolation over less show every cell as a facet (issue 15).
// The grid's own spacing times the distance factor of every scale around it (kPopScale's,
// the factor by which a scale multiplies distances). Parameter slots, so it reads the
// buffer in straight-line code too (Names::buffer).
void emit_leaf_grid_spacing_function(std::string& out, const std::string& signature,
                                     const std::vector<Instruction>& code, const Names& n) {
  // Each push's pop: the scales open at a leaf are the scaling pushes not yet popped.
  std::vector<size_t> pop_of(code.size(), 0), open;
  for (size_t i = 0; i < code.size(); ++i) {
    if (sdf::is_push(code[i].op)) {
      open.push_back(i);
    } else if (code[i].op == OpCode::kPopPoint || code[i].op == OpCode::kPopScale) {
      pop_of[open.back()] = i;
      open.pop_back();
    }
  }
  out += "float " + signature + " {\n";
  for (size_t i = 0; i < code.size(); ++i) {
    const Instruction& ins = code[i];
    const sdf::OpRow& row = sdf::op_row(ins.op);
    if (sdf::is_push(ins.op)) {
      open.push_back(i);
    } else if (ins.op == OpCode::kPopPoint || ins.op == OpCode::kPopScale) {
      open.pop_back();
    } else if (row.form == sdf::OpForm::kGrid && row.role == sdf::OpRole::kLeaf) {
      n.at = i;
      std::string spacing = n.param(ins.slot) + ".w";
      for (size_t push : open) {
        if (!sdf::is_scaling_push(code[push].op)) continue;
        n.at = pop_of[push];
        spacing += " * " + n.param(code[pop_of[push]].slot) + ".w";
      }
      out += "  if (leaf == " + num(ins.arg) + ") return " + spacing + ";\n";
    }
  }
  out += "  return 0.0;\n}\n";
}

// Planes along the ray (shaders/raymarch.frag): the scene's field is the union of its
// root's operands, and where some of them are planes or half-spaces at the scene's own
// point (a ground), a ray steps by the distance along it to those planes and by the
// field of the rest, so that it reaches a plane in one step instead of a sequence that
// shortens geometrically at grazing angles. The scene function leaves the rest's field
// in g_scene_rest; dfm_ray_planes(p, rd) gives (the planes' field, the step to them).
// `leaves`: by root operand, the index of its plane leaf, or kNotPlane.
constexpr size_t kNotPlane = SIZE_MAX;
struct RootSplit {
  size_t fold = kNotPlane;      // the root union (the last instruction), or kNotPlane
  std::vector<size_t> leaves;   // by operand of the root (the whole scene without a union)
  bool any() const {
    return std::any_of(leaves.begin(), leaves.end(), [](size_t l) { return l != kNotPlane; });
  }
};

bool ray_plane_leaf(const Instruction& ins) {
  const sdf::OpRow& row = sdf::op_row(ins.op);
  return row.role == sdf::OpRole::kLeaf && row.glsl_rate != nullptr;
}

RootSplit root_split(const std::vector<Instruction>& code) {
  RootSplit split;
  std::vector<size_t> stack;  // by hit: the plane leaf that alone produced it, or kNotPlane
  uint32_t pd = 0;
  for (size_t at = 0; at < code.size(); ++at) {
    const Instruction& ins = code[at];
    const sdf::OpRow& row = sdf::op_row(ins.op);
    if (at + 1 == code.size() && ins.op == sdf::OpCode::kUnion && ins.arg == stack.size()) {
      split.fold = at;
      split.leaves = stack;
      return split;
    }
    switch (row.form) {
      case sdf::OpForm::kCall:
      case sdf::OpForm::kGrid:
        switch (row.role) {
          case sdf::OpRole::kLeaf:
            stack.push_back(pd == 0 && ray_plane_leaf(ins) ? at : kNotPlane);
            break;
          case sdf::OpRole::kPush:
            ++pd;
            break;
          case sdf::OpRole::kModifier:
            if (!stack.empty()) stack.back() = kNotPlane;
            break;
          case sdf::OpRole::kFold:
          case sdf::OpRole::kPop:
            stack.resize(stack.size() - std::min<size_t>(stack.size(), ins.arg));
            stack.push_back(kNotPlane);
            break;
        }
        break;
      case sdf::OpForm::kEmpty:
        stack.push_back(kNotPlane);
        break;
      case sdf::OpForm::kPopPoint:
      case sdf::OpForm::kPopScale:
        if (pd) --pd;
        if (row.form == sdf::OpForm::kPopScale && !stack.empty()) stack.back() = kNotPlane;
        break;
      case sdf::OpForm::kDisplaceMap:
        if (!stack.empty()) stack.back() = kNotPlane;
        break;
      case sdf::OpForm::kMorph:
      case sdf::OpForm::kBlend:
        stack.resize(stack.size() - std::min<size_t>(stack.size(), ins.arg));
        stack.push_back(kNotPlane);
        break;
    }
  }
  split.leaves = stack;  // one hit: the whole scene, a plane or not
  return split;
}

// The line that leaves the field of the root's operands other than the planes in
// g_scene_rest, from the hits h<base + k> (before the root union folds them), or from h0
// for a scene without a root union. 1e30 where every operand is a plane.
std::string scene_rest_line(const RootSplit& split, uint32_t base) {
  std::string rest;
  for (size_t k = 0; k < split.leaves.size(); ++k) {
    if (split.leaves[k] != kNotPlane) continue;
    const std::string h = "h" + num(base + k) + ".x";
    rest = rest.empty() ? h : "min(" + rest + ", " + h + ")";
  }
  return "  g_scene_rest = " + (rest.empty() ? std::string("1.0e30") : rest) + ";\n";
}

// The rate along direction `d` of the plane leaf `ins` (OpRow::glsl_rate), named through `n`.
std::string rate_call(const Names& n, const Instruction& ins, const std::string& d) {
  sdf::OpRow rate = sdf::op_row(ins.op);
  rate.glsl = rate.glsl_rate;
  return call(n, rate, ins.slot, d);
}

// The lines of dfm_ray_planes and dfm_shadow_floor for one plane whose field at the
// point is `f` (an expression of p, or of q) and whose rate along the ray is `c`.
//  - dfm_ray_planes(p, rd): the planes' field at p and the distance along the unit
//    direction rd to the nearest plane it meets (0 inside one, 1e30 for none);
//  - dfm_shadow_floor(q, dir, t, end): the least of f(u) / u over [t, end], f linear in u,
//    so at an end (0 where the ray meets the plane).
// `valid`: a condition on the plane (a hoisted slot's), or "" for none.
std::string ray_plane_lines(const std::string& f, const std::string& c, const std::string& valid) {
  const std::string term = "vec2(f, f <= 0.0 ? 0.0 : (c < 0.0 ? f / -c : 1.0e30))";
  return "  { float f = " + f + ", c = " + c + ";\n    r = " +
         (valid.empty() ? "min(r, " + term + ")" : valid + " ? min(r, " + term + ") : r") + "; }\n";
}
std::string shadow_floor_lines(const std::string& f, const std::string& c, const std::string& valid) {
  const std::string term = "(f <= 0.0 || e <= 0.0) ? 0.0 : min(f / t, e / end)";
  return "  { float f = " + f + ", c = " + c + ";\n    float e = f + c * (end - t);\n    r = " +
         (valid.empty() ? "min(r, " + term + ")" : valid + " ? min(r, " + term + ") : r") + "; }\n";
}

// The straight-line program's dfm_ray_planes and dfm_shadow_floor over the root planes
// `leaves` (instructions of `code`; kNotPlane entries skipped), named through `n`. Its
// floor is 0 unless every unbounded object is one of those planes (the renderer counts
// them: u_unbounded_objects); the bounded objects' floor is sdf/hull.glsl's.
void emit_root_plane_functions(std::string& out, const std::vector<Instruction>& code,
                               const std::vector<size_t>& leaves, const Names& n) {
  const size_t planes = size_t(std::count_if(leaves.begin(), leaves.end(), [](size_t l) { return l != kNotPlane; }));
  std::string ray = "vec2 dfm_ray_planes(vec3 p, vec3 rd) {\n  vec2 r = vec2(1.0e30);\n";
  std::string floor = "float dfm_shadow_floor(vec3 q, vec3 dir, float t, float end) {\n";
  floor += "  if (g_unbounded_objects != " + num(planes) + ") return 0.0;\n";
  floor += "  float r = dfm_rest_floor(q, dir, t, end);\n";
  for (size_t leaf : leaves) {
    if (leaf == kNotPlane) continue;
    const Instruction& ins = code[leaf];
    const sdf::OpRow& row = sdf::op_row(ins.op);
    n.at = leaf;
    ray += ray_plane_lines(call(n, row, ins.slot, "p"), rate_call(n, ins, "rd"), "");
    floor += shadow_floor_lines(call(n, row, ins.slot, "q"), rate_call(n, ins, "dir"), "");
  }
  out += ray + "  return r;\n}\n" + floor + "  return r;\n}\n";
}

// Straight-line code over a symbolic stack: hit stack depth d lives in h<d>, point
// stack depth d in p<d>; p0 is the argument.
// `split`: the scene function itself, which also leaves g_scene_rest (RootSplit).
void emit_scene_function(std::string& out, const std::string& signature, const std::vector<Instruction>& code,
                         uint32_t max_point_depth, uint32_t max_hit_depth, const Names& n,
                         const RootSplit* split = nullptr) {
  out += "vec2 " + signature + " {\n";
  for (uint32_t i = 1; i < max_point_depth; ++i) out += "  vec3 p" + num(i) + ";\n";
  for (uint32_t i = 0; i < max_hit_depth; ++i) out += "  vec2 h" + num(i) + ";\n";
  uint32_t pd = 0, hd = 0;  // index of the current point, number of hits
  for (size_t at = 0; at < code.size(); ++at) {
    const Instruction& ins = code[at];
    const sdf::OpRow& row = sdf::op_row(ins.op);
    n.at = at;
    const std::string p = "p" + num(pd);
    const std::string top = "h" + num(hd ? hd - 1 : 0);
    switch (row.form) {
      case sdf::OpForm::kCall:
      case sdf::OpForm::kGrid:  // sd_grid: a call like any leaf's on the GPU
        switch (row.role) {
          case sdf::OpRole::kLeaf:
            out += "  h" + num(hd) + " = vec2(" + call(n, row, ins.slot, p) + ", " + n.leaf(ins.arg) + ");\n";
            ++hd;
            break;
          case sdf::OpRole::kPush:
            if (translation_only(code, at))
              out += "  p" + num(pd + 1) + " = tr_translate(" + p + ", " + n.param(ins.slot + 1) + ".xyz);\n";
            else if (n.rotations && n.rotations->count(ins.slot))
              out += "  p" + num(pd + 1) + " = dfm_rot[" + num(n.rotations->at(ins.slot)) + "] * (" + p + " - " +
                     n.param(ins.slot + 1) + ".xyz);\n";
            else
              out += "  p" + num(pd + 1) + " = " + call(n, row, ins.slot, p) + ";\n";
            ++pd;
            break;
          case sdf::OpRole::kModifier:
            out += "  " + top + " = " + call(n, row, ins.slot, row.reads_point ? top + ", " + p : top) + ";\n";
            break;
          case sdf::OpRole::kFold: {
            hd -= ins.arg;
            if (split && at == split->fold && split->any()) out += scene_rest_line(*split, hd);
            const std::string base = "h" + num(hd);
            for (uint32_t k = 1; k < ins.arg; ++k)
              out += "  " + base + " = " + call(n, row, ins.slot, base + ", h" + num(hd + k)) + ";\n";
            ++hd;
            break;
          }
          case sdf::OpRole::kPop:
            std::fprintf(stderr, "dfm::codegen::emit_scene_function(): %s has no call form\n", row.name);
            std::abort();
        }
        break;
      case sdf::OpForm::kEmpty:
        out += "  h" + num(hd) + " = vec2(1.0e20, -1.0);\n";
        ++hd;
        break;
      case sdf::OpForm::kPopPoint:
        --pd;
        break;
      case sdf::OpForm::kPopScale:
        --pd;
        out += "  " + top + " = tr_scale_distance(" + top + ", " + n.param(ins.slot) + ".w);\n";
        break;
      case sdf::OpForm::kDisplaceMap: {
        // Outside the band the bound; inside, the map (texturing.glsl).
        const std::string amount = n.param(ins.slot + 1) + ".w";
        // Outside the band the bound, without sampling; GPUs branch around the fetch.
        // llvmpipe samples for its whole SIMD group whenever one lane needs it (an if, ?:
        // or a loop of zero or one iteration measured the same): on the demo with one
        // displaced torus a 640x480 frame takes 560 ms there, 176 ms without the fetch.
        out += "  { float far = displace_far(" + top + ".x, " + amount + ");\n";
        out += "    if (far != 0.0) " + top + ".x = far;\n";
        out += "    else " + top + ".x = (" + top + ".x - " + amount + " * dfm_image_height(" +
               n.param(ins.slot + 3) + ".w, displace_coords(" + p + ", " + n.param(ins.slot) + ", " +
               n.param(ins.slot + 1) + ", " + n.param(ins.slot + 2) + ", " + n.param(ins.slot + 3) + "))) * mix(1.0, " +
               n.param(ins.slot + 2) + ".w, g_displace_bound); }\n";
        break;
      }
      case sdf::OpForm::kMorph: {
        hd -= ins.arg;
        const std::string base = "h" + num(hd), second = "h" + num(hd + 1);
        const std::string third = ins.arg > 2 ? "h" + num(hd + 2) : std::string("vec2(0.0)");
        out += "  " + base + " = op_morph(" + base + ", " + second + ", " + third + ", " + n.param(ins.slot) + ");\n";
        ++hd;
        break;
      }
      case sdf::OpForm::kBlend: {
        hd -= ins.arg;
        const std::string base = "h" + num(hd), second = "h" + num(hd + 1);
        out += "  " + base + " = op_blend(" + base + ", " + second + ", " + p + ", " + n.param(ins.slot) +
               ".xyz, " + n.param(ins.slot) + ".w);\n";
        ++hd;
        break;
      }
    }
  }
  // Without planes in a root union the rest is the field itself.
  if (split && (split->fold == kNotPlane || !split->any()))
    out += split->fold == kNotPlane ? scene_rest_line(*split, 0) : std::string("  g_scene_rest = h0.x;\n");
  out += "  return h0;\n}\n";
}

// Templates (scene_tables.h): one straight-line function per object shape, and a scene
// function that walks the point's candidate list with one loop per template (the list is
// sorted by template, scene_tables.h GpuGrid). Every iteration of a loop does the same
// work, so on software rasterizers, which run both sides of a branch under a mask, a
// candidate costs its own template, not the sum of all (a dispatch by template index
// measured 2-3x slower on two templates and a plane).
void emit_template_scene(std::string& out, const SceneTemplates& t, size_t hoisted, const std::vector<bool>& listed,
                         const std::vector<bool>& planes, bool distance_only);

// By plan entry: whether its template is one plane or half-space at the object's point,
// which the scene function keeps out of g_scene_rest (RootSplit).
std::vector<bool> hoisted_planes(const SceneTemplates& t, const std::vector<uint32_t>& plan) {
  std::vector<bool> planes;
  for (uint32_t k : plan) {
    const ObjectTemplate& tp = t.templates.at(k);
    planes.push_back(tp.code.size() == 1 && ray_plane_leaf(tp.code[0]));
  }
  return planes;
}

// The hoisted objects (scene_tables.h GpuGrid): per plan entry j, registers g_hoist<j>
// with the slots its template reads, its first leaf and object, whether entry j holds
// such an object (bit j of u_hoisted), the straight-line function dfm_hoisted_<j>(), and
// dfm_prepare(), which readies the grid (scene_grid.glsl) and fills the registers.
// dfm_ray_planes() and dfm_shadow_floor() too, over the entries `planes` marks
// (ray_plane_lines, shadow_floor_lines).
void emit_hoisted(std::string& out, const SceneTemplates& t, const std::vector<uint32_t>& plan,
                  const std::vector<bool>& planes) {
  std::string prepare = "void dfm_prepare() {\n  dfm_prepare_grid();\n";
  std::string ray_planes = "vec2 dfm_ray_planes(vec3 p, vec3 rd) {\n  vec2 r = vec2(1.0e30);\n";
  // dfm_shadow_floor (raymarch.frag): the bounded objects' floor (sdf/hull.glsl) and each
  // hoisted plane's, f(u) / u being monotone along the ray for a linear f; none where an
  // unbounded object of another kind may be met (one not hoisted, or a hoisted
  // one that is not a plane).
  const bool only_planes = std::all_of(planes.begin(), planes.end(), [](bool b) { return b; });
  std::string shadow_floor = "float dfm_shadow_floor(vec3 q, vec3 dir, float t, float end) {\n";
  shadow_floor += only_planes ? "  if (g_unbounded_objects > 0) return 0.0;\n  float r = dfm_rest_floor(q, dir, t, end);\n"
                              : "  return 0.0;\n";
  for (size_t j = 0; j < plan.size(); ++j) {
    const ObjectTemplate& tp = t.templates.at(plan[j]);
    const std::string g = "g_hoist" + num(j);
    std::vector<std::pair<uint8_t, uint32_t>> slots;
    Names n;
    n.segment = &tp.segment;
    n.hoist = g;
    n.hoisted_slots = &slots;
    std::string function;
    emit_scene_function(function, "dfm_hoisted_" + num(j) + "(vec3 p0, int l)", tp.code, tp.max_point_depth,
                        tp.max_hit_depth, n);
    if (planes[j]) {
      n.at = 0;
      const std::string hoisted = "dfm_hoisted_" + num(j);
      ray_planes += ray_plane_lines(hoisted + "(p, " + g + "_leaf).x", rate_call(n, tp.code[0], "rd"), g + "_valid");
      if (only_planes)
        shadow_floor +=
            shadow_floor_lines(hoisted + "(q, " + g + "_leaf).x", rate_call(n, tp.code[0], "dir"), g + "_valid");
    }
    out += "vec4 " + g + "[" + num(std::max<size_t>(slots.size(), 1)) + "];\n";
    out += "int " + g + "_leaf, " + g + "_object;\n";
    out += "bool " + g + "_valid;\n";
    out += function;
    prepare += "  {\n    uvec4 e = dfm_list_entry(" + num(j) + ");\n";
    prepare += "    " + g + "_valid = (g_hoisted & " + num(1u << j) + ") != 0;\n";
    prepare += "    " + g + "_leaf = int(e.y);\n";
    prepare += "    " + g + "_object = int(e.x & " + num((1u << kTemplateShift) - 1) + "u);\n";
    std::string b2 = "0", b3 = "0";
    if (tp.segments > 2) {
      prepare += "    uvec4 o0 = dfm_object_texel(2 * " + g + "_object);\n";
      b2 = "int(o0.w)";
    }
    if (tp.segments > 3) b3 = "int(dfm_object_texel(2 * " + g + "_object + 1).x)";
    prepare += "    ivec4 b = ivec4(int(e.z), int(e.w), " + b2 + ", " + b3 + ");\n";
    for (size_t i = 0; i < slots.size(); ++i)
      prepare += "    " + g + "[" + num(i) + "] = " + g + "_valid ? dfm_param(b[" + num(slots[i].first) + "] + " +
                 num(slots[i].second) + ") : vec4(0.0);\n";
    prepare += "  }\n";
  }
  out += prepare + "}\n";
  out += ray_planes + "  return r;\n}\n";
  out += shadow_floor + (only_planes ? "  return r;\n}\n" : "}\n");
}

void emit_templates(std::string& out, const scene::FlatScene& flat, const GeneratorOptions& options,
                    std::vector<uint32_t>* hoisting) {
  const SceneTemplates t = find_templates(flat);
  for (size_t i = 0; i < t.templates.size(); ++i) {
    const ObjectTemplate& tp = t.templates[i];
    Names n;
    n.segment = &tp.segment;
    emit_scene_function(out, "dfm_template_" + num(i) + "(vec3 p0, ivec4 b, int l)", tp.code, tp.max_point_depth,
                        tp.max_hit_depth, n);
    emit_leaf_point_function(out, "dfm_template_point_" + num(i) + "(vec3 p0, ivec4 b, int leaf)", tp.code,
                             tp.max_point_depth, n);
    emit_leaf_grid_spacing_function(out, "dfm_template_grid_spacing_" + num(i) + "(ivec4 b, int leaf)",
                                    tp.code, n);
  }
  // Texturing only: once per pixel, so a dispatch is fine.
  out += "vec3 dfm_object_point(vec3 p, int t, ivec4 b, int leaf) {\n";
  for (size_t i = 0; i < t.templates.size(); ++i)
    out += "  if (t == " + num(i) + ") return dfm_template_point_" + num(i) + "(p, b, leaf);\n";
  out += "  return p;\n}\n";
  out += "float dfm_object_grid_spacing(int t, ivec4 b, int leaf) {\n";
  for (size_t i = 0; i < t.templates.size(); ++i)
    out += "  if (t == " + num(i) + ") return dfm_template_grid_spacing_" + num(i) + "(b, leaf);\n";
  out += "  return 0.0;\n}\n";
  emit_buffer(out, options.table_access, "u", "dfm_objects", "dfm_object_texel");
  emit_buffer(out, options.table_access, "u", "dfm_cells", "dfm_cell_texel");
  emit_buffer(out, options.table_access, "u", "dfm_lists", "dfm_list_entry");
  const std::vector<uint32_t> plan = hoisting_plan(flat, t);
  out += "#define DFM_HOIST_SLOTS " + num(plan.size()) + "  // where the list outside the grid starts\n";
  out += "// ---- shaders/sdf/hull.glsl ----\n";
  out += embedded("sdf/hull.glsl");
  out += "\n";
  out += "// ---- shaders/sdf/scene_grid.glsl ----\n";
  out += embedded("sdf/scene_grid.glsl");
  out += "\n";
  out += "float g_scene_rest = 1.0e30;  // the scene function's field without the hoisted planes (RootSplit)\n";
  const std::vector<bool> planes = hoisted_planes(t, plan);
  emit_hoisted(out, t, plan, planes);
  const std::vector<bool> listed = listed_templates(t, plan);
  emit_template_scene(out, t, plan.size(), listed, planes, false);
  emit_template_scene(out, t, plan.size(), listed, planes, true);
  if (hoisting) *hoisting = plan;
}

// The templates' scene function, walking the point's candidate list with one loop per
// template (the list is sorted by template, scene_tables.h GpuGrid). `distance_only`:
// dfm_scene_distance(), the field alone, for the passes that read no leaf (normal,
// shadows, occlusion): a min() per candidate instead of the tie rule's compares and
// selects.
// `planes`: by hoisted entry, whether it is a plane kept out of g_scene_rest: those go to
// `plane` (and `plane_object`), merged into `best` at the end by the same tie rule.
void emit_template_scene(std::string& out, const SceneTemplates& t, size_t hoisted, const std::vector<bool>& listed,
                         const std::vector<bool>& planes, bool distance_only) {
  out += distance_only ? "float dfm_scene_distance(vec3 p) {\n" : "vec2 dfm_scene(vec3 p) {\n";
  out += "  int i, count;\n  float bound;\n  dfm_cell(p, i, count, bound);\n";
  out += "  int end = i + count;\n  float skipped = 1.0e30;\n";
  out += distance_only ? "  float best = bound, plane = 1.0e30;\n"
                       : "  vec2 best = vec2(bound, -1.0), plane = vec2(1.0e30, -1.0);\n"
                         "  int best_object = 0x7fffffff, plane_object = 0x7fffffff;\n";
  // The hoisted objects first (emit_hoisted); the tie rule still compares objects.
  for (size_t j = 0; j < hoisted; ++j) {
    const std::string g = "g_hoist" + num(j);
    const std::string into = planes[j] ? "plane" : "best";
    if (distance_only) {
      out += "  { float h = dfm_hoisted_" + num(j) + "(p, " + g + "_leaf).x;\n";
      out += "    " + into + " = " + g + "_valid ? min(" + into + ", h) : " + into + "; }\n";
    } else {
      out += "  { vec2 h = dfm_hoisted_" + num(j) + "(p, " + g + "_leaf);\n";
      out += "    if (" + g + "_valid && (h.x < " + into + ".x || (h.x == " + into + ".x && " + g + "_object < " +
             into + "_object))) {\n";
      out += "      " + into + " = h;\n      " + into + "_object = " + g + "_object;\n    }\n  }\n";
    }
  }
  out += "  uvec4 e = dfm_list_entry(i);\n";
  // Two passes over the same loops: the near part, then, on the lanes whose field is
  // still at or above the far bound, the far part (GpuGrid). The pass count is opaque so
  // that the compiler does not unroll the loops into two copies.
  out += "  int parts = 2 + min(g_unbounded, 0);\n";
  out += "  for (int part = 0; part < parts; ++part) {\n";
  for (size_t k = 0; k < t.templates.size(); ++k) {
    if (!listed[k]) continue;  // in registers only (listed_templates)
    const uint32_t segments = t.templates[k].segments;
    out += "  while (i < end && (e.x >> " + num(kTemplateShift) + "u) == " + num(k) + "u) {\n";
    out += "    int object = int(e.x & " + num((1u << kTemplateShift) - 1) + "u);\n";
    // Bases 2 and 3 from the object table, only for templates with that many segments.
    std::string b2 = "0", b3 = "0";
    if (segments > 2) {
      out += "    uvec4 o0 = dfm_object_texel(2 * object);\n";
      b2 = "int(o0.w)";
    }
    if (segments > 3) b3 = "int(dfm_object_texel(2 * object + 1).x)";
    out += "    vec2 h = dfm_template_" + num(k) + "(p, ivec4(int(e.z), int(e.w), " + b2 + ", " + b3 + "), int(e.y));\n";
    if (distance_only) {
      out += "    best = min(best, h.x);\n";
    } else {
      out += "    if (h.x < best.x || (h.x == best.x && object < best_object)) {\n";
      out += "      best = h;\n      best_object = object;\n    }\n";
    }
    out += "    e = dfm_list_entry(++i);\n  }\n";
  }
  out += "  // e: the separator after the near part\n";
  const std::string x = distance_only ? "" : ".x";
  // The far part is skipped where the planes are below its bound too: the rest is then
  // only known to be at least that bound (the far part's objects are).
  out += "  float far = uintBitsToFloat(e.y);\n";
  out += "  skipped = part == 0 ? far : skipped;\n";
  out += "  if (part > 0 || min(best" + x + ", plane" + x + ") < far) break;\n";
  out += "  i = end + 1;\n  end = i + int(e.z);\n  e = dfm_list_entry(i);\n";
  out += "  }\n";
  out += "  g_scene_rest = min(best" + x + ", skipped);\n";
  if (distance_only) {
    out += "  return min(best, plane);\n}\n";
  } else {
    out += "  return (plane.x < best.x || (plane.x == best.x && plane_object < best_object)) ? plane : best;\n}\n";
  }
}

}  // namespace

std::string glsl_float(float value) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, value);
  std::string text(buf, r.ptr);
  if (text.find_first_of(".e") == std::string::npos) text += ".0";
  return text;
}

std::string generate_scene_function(const scene::FlatScene& flat, const GeneratorOptions& given,
                                    std::vector<uint32_t>* hoisting) {
  std::string out;
  GeneratorOptions options = given;
  if (options.evaluation == SceneEvaluation::kAuto) options.evaluation = choose_evaluation(flat);
  const bool interpret = options.evaluation == SceneEvaluation::kTemplates;
  emit_param_access(out, flat, options);
  emit_grid_library(out, flat);
  emit_material_library(out, flat, interpret);
  if (interpret) {
    emit_templates(out, flat, options, hoisting);
  } else {
    const sdf::Program& prog = flat.program;
    emit_leaf_tables(out, flat);
    const std::map<uint32_t, uint32_t> rotations = rotation_matrices(flat, options);
    Names names;
    names.rotations = &rotations;
    const RootSplit split = root_split(prog.code);
    out += "float g_scene_rest = 1.0e30;  // dfm_scene's field without the planes (RootSplit)\n";
    emit_scene_function(out, "dfm_scene(vec3 p0)", prog.code, prog.max_point_depth, prog.max_hit_depth, names,
                        &split);
    emit_root_plane_functions(out, prog.code, split.leaves, names);
    // The field alone: the compiler drops the leaf's selects where only .x is read.
    out += "float dfm_scene_distance(vec3 p) { return dfm_scene(p).x; }\n";
    // Once per pixel, through every transform in full (rotation included): from the
    // buffer, since the private copy leaves out what only texturing reads.
    Names texturing;
    texturing.buffer = true;
    emit_leaf_point_function(out, "dfm_leaf_point(vec3 p0, int leaf)", prog.code, prog.max_point_depth, texturing);
    emit_leaf_grid_spacing_function(out, "dfm_leaf_grid_spacing(int leaf)", prog.code, texturing);
  }
  out += "// ---- shaders/sdf/surface.glsl ----\n";
  out += embedded("sdf/surface.glsl");
  out += "\n";
  return out;
}

std::string assemble_fragment_shader(const std::string& scene_function, uint32_t param_slots,
                                     uint32_t light_count, ShaderVariant variant, TableAccess access) {
  std::string out;
  emit_prolog(out, light_count, access);
  // The straight-line code reads fixed slots: the count says which scene it was made for
  // (Renderer::set_raymarch_fragment refuses a custom shader whose count is not the
  // scene's). Templates read slots from data and fit any scene of their shapes.
  if (param_slots) out += std::string(kParamSlotsDefine) + num(param_slots) + "\n";
  emit_param_block(out, access);
  emit_library(out);
  out += "// ---- scene ----\n";
  out += scene_function;
  out += "// ---- shaders/";
  const char* body = variant == ShaderVariant::kRaymarch ? "raymarch.frag" : "probe.frag";
  out += body;
  out += " ----\n";
  out += embedded(body);
  return out;
}

GeneratedShader generate_shader(const scene::FlatScene& flat, ShaderVariant variant,
                                const GeneratorOptions& options) {
  GeneratedShader g;
  g.param_slots = uint32_t(flat.program.params.size());
  g.light_count = uint32_t(flat.lights.size());
  g.topology_revision = flat.topology_revision;
  g.evaluation = options.evaluation == SceneEvaluation::kAuto ? choose_evaluation(flat) : options.evaluation;
  g.vertex_source = std::string(embedded("fullscreen.vert"));
  g.fragment_source = assemble_fragment_shader(
      generate_scene_function(flat, options, &g.hoisting),
      g.evaluation == SceneEvaluation::kStraightLine ? g.param_slots : 0, g.light_count, variant,
      options.table_access);
  return g;
}

SceneEvaluation choose_evaluation(const scene::FlatScene& flat) {
  if (flat.program.code.size() <= kStraightLineMaxInstructions) return SceneEvaluation::kStraightLine;
  return find_templates(flat).fits ? SceneEvaluation::kTemplates : SceneEvaluation::kStraightLine;
}

}  // namespace dfm::codegen
