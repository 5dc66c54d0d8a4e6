#include "scene/flatten.h"

#include <algorithm>
#include <climits>
#include <cmath>
#include <unordered_map>

#include "sdf/check.h"
#include "sdf/culling.h"
#include "sdf/evaluator.h"

namespace dfm::scene {
namespace {

using glm::vec3;
using glm::vec4;
using sdf::Instruction;
using sdf::OpCode;

const Lowering& lowering(NodeKind kind) { return kind_spec(kind).lowering; }

// Slots a node owns (flatten.h): its kind's, and a primitive's appearance after them.
uint32_t slot_count(NodeKind kind) {
  const KindSpec& k = kind_spec(kind);
  return k.lowering.slots + (k.category == NodeCategory::kPrimitive ? kAppearanceSlots : 0);
}

// The first appearance slot of a primitive, after its geometry: the second for every
// primitive but the grid, whose three slots of geometry stay contiguous (what its
// instruction reads).
uint32_t color_offset(NodeKind kind) { return lowering(kind).slots; }

vec3 v3(const std::vector<float>& v) { return vec3(v.at(0), v.at(1), v.at(2)); }

// Effects that modify their children's union (§3.7): picks pass through them.
bool is_effect(NodeKind kind) {
  const KindSpec& k = kind_spec(kind);
  return k.category == NodeCategory::kOperator && sdf::is_modifier(k.lowering.op);
}

bool is_grid(NodeKind kind) { return sdf::op_row(lowering(kind).op).form == sdf::OpForm::kGrid; }

// Index of `grid` in program.grids; -1 when absent.
int grid_index(const sdf::Program& program, const std::shared_ptr<const sdf::DistanceGrid>& grid) {
  for (size_t i = 0; i < program.grids.size(); ++i)
    if (program.grids[i] == grid) return int(i);
  return -1;
}

// Index of a material node among the scene's materials, or -1.
int material_index(const std::vector<NodeId>& materials, NodeId id) {
  const auto it = std::find(materials.begin(), materials.end(), id);
  return it == materials.end() ? -1 : int(it - materials.begin());
}

int image_index(const sdf::Program& program, const std::shared_ptr<const sdf::TextureImage>& image) {
  for (size_t i = 0; i < program.images.size(); ++i)
    if (program.images[i] == image) return int(i);
  return -1;
}

// The box a primitive's texture maps are placed by (texturing.glsl): centre and half
// extents in its own frame. A grid's is the box of its samples.
void mapping_box(const SceneGraph& g, const Node& n, vec3* centre, vec3* ext) {
  *centre = vec3(0.0f);
  *ext = vec3(1.0f);
  if (is_grid(n.kind)) {
    const std::shared_ptr<const sdf::DistanceGrid> grid = g.node_grid(n.id);
    *centre = 0.5f * (grid->box_min() + grid->box_max());
    *ext = 0.5f * (grid->box_max() - grid->box_min());
    return;
  }
  const KindSpec& k = kind_spec(n.kind);
  DFM_CHECK(k.lowering.mapping_box != nullptr, "a primitive without a texture box");
  k.lowering.mapping_box(ParamValues(k, n.values.data()), centre, ext);
}

// The kind's own parameterization (§4.5.1) for `mapping` 0.
int resolve_mapping(NodeKind kind, int mapping) {
  if (mapping != int(Mapping::kAuto)) return mapping;
  return int(lowering(kind).mapping);
}

// What a displacement map adds to its primitive's factor: |amount| times the map's
// steepest slope per unit of space. Bilinear filtering changes the height by at most
// max_luminance_step per texel, kLayerSize texels per unit of s or t; the texture scale
// multiplies that, and the parameterization stretches a unit of space into at most
// 1 / (2 min ext) of s or t for the box maps, 1 / (π min ext) for the angular ones on the
// object's surface (nearer the axis they stretch more: the bound is for the surface,
// where the rays that matter end).
float displacement_lipschitz(const SceneGraph& g, const Node& n) {
  const std::vector<float> d = g.param(n.id, "displacement");
  if (d.empty() || d[0] == 0.0f) return 0.0f;
  const std::shared_ptr<const sdf::TextureImage> image = g.material_image(NodeId(d[0]));
  if (!image) return 0.0f;
  vec3 centre, ext;
  mapping_box(g, n, &centre, &ext);
  const int mapping = resolve_mapping(n.kind, int(g.param(n.id, "mapping")[0]));
  const float size = std::max(1e-3f, std::min(std::fabs(ext.x), std::min(std::fabs(ext.y), std::fabs(ext.z))));
  const float stretch = mapping == int(Mapping::kPlanar)  ? 1.0f
                        : (mapping == int(Mapping::kBox) || mapping == int(Mapping::kBoundingBox))
                            ? 1.0f / (2.0f * size)
                            : 1.0f / (3.14159265f * size);
  const vec3 scale = glm::abs(v3(g.param(n.id, "texture_scale")));
  const float slope = image->max_luminance_step * float(sdf::TextureImage::kLayerSize) *
                      std::max(scale.x, scale.y) * stretch;
  return std::fabs(g.param(n.id, "displacement_amount")[0]) * slope;
}

// The factor a displaced primitive's near-surface distance is multiplied by (appearance
// slot 3 .w; sdf::OpCode::kDisplaceMap): L / (L + slope), L the kind's own factor, so the
// displaced distance keeps the kind's factor and the whole scene's step is not slowed
// down for one displaced object (§4.2.2). 1 without a displacement map.
float displacement_scale(const SceneGraph& g, const Node& n) {
  const float l = kind_spec(n.kind).lipschitz;
  return l / (l + displacement_lipschitz(g, n));
}

// A primitive's kAppearanceSlots (flatten.h).
void pack_appearance(const SceneGraph& g, const FlatScene& flat, const Node& n, vec4* s) {
  auto p = [&](const char* name) { return g.param(n.id, name); };
  const int material = material_index(flat.materials, NodeId(p("material")[0]));
  int layer = -1;
  if (const NodeId d = NodeId(p("displacement")[0]); d != kNoNode) layer = image_index(flat.program, g.material_image(d));
  vec3 centre, ext;
  mapping_box(g, n, &centre, &ext);
  s[0] = vec4(v3(p("color")), float(material));
  s[1] = vec4(v3(p("texture_offset")), float(resolve_mapping(n.kind, int(p("mapping")[0]))));
  s[2] = vec4(v3(p("texture_scale")), p("displacement_amount")[0]);
  s[3] = vec4(centre, displacement_scale(g, n));
  s[4] = vec4(ext, float(layer));
}

// Writes the derived values of one node into its slots (see flatten.h): its kind's
// packing (catalogue.h, Lowering), or for a grid where the program holds it.
void pack_node(const SceneGraph& g, const FlatScene& flat, const Node& n, vec4* s) {
  const KindSpec& k = kind_spec(n.kind);
  const Lowering& l = k.lowering;
  if (is_grid(n.kind)) {
    // Only nodes naming a grid have slots (flatten.h); which grid is topology, so it is in
    // program.grids whenever the code is current (pack_parameters checks that).
    const sdf::Program& program = flat.program;
    const std::shared_ptr<const sdf::DistanceGrid> grid = g.node_grid(n.id);
    const int index = grid ? grid_index(program, grid) : -1;
    DFM_CHECK(index >= 0, "a grid node names a grid the program lacks");
    // Integers (sample counts, the index, atlas texels: all below 2^24, see flatten.h) are
    // stored as plain floats, exact; bit-cast integers would be denormals or NaNs, which
    // GPUs may flush and ParamAccess::kLiterals cannot print.
    s[0] = vec4(grid->origin, grid->spacing);
    s[1] = vec4(vec3(grid->size), float(index));
    s[2] = vec4(vec3(program.grid_atlas.offsets.at(size_t(index))), 0.0f);
  } else {
    for (uint32_t i = 0; i < l.slots; ++i) s[i] = vec4(0.0f);
    for (const PackField& f : l.fields)
      for (uint8_t c = 0; c < f.count; ++c) s[f.slot][f.at + c] = n.values[f.offset + c];
    if (l.pack) l.pack(ParamValues(k, n.values.data()), n.children.size(), s);
  }
  if (k.category == NodeCategory::kPrimitive) pack_appearance(g, flat, n, s + color_offset(n.kind));
}

void pack_lighting(const SceneGraph& g, const std::vector<NodeId>& lights, vec4* s) {
  const std::vector<float> ambient = g.param(kLightingId, "ambient");
  const std::vector<float> background = g.param(kLightingId, "background");
  s[0] = vec4(v3(ambient), g.param(kLightingId, "specular_exponent")[0]);
  s[1] = vec4(v3(background), float(lights.size()));
  for (size_t i = 0; i < lights.size(); ++i) {
    vec4* l = s + (kFirstLightSlot - kLightingSlot) + kSlotsPerLight * i;
    const NodeId id = lights[i];
    l[0] = vec4(v3(g.param(id, "position")), g.param(id, "intensity")[0]);
    l[1] = vec4(v3(g.param(id, "color")), g.param(id, "shadow")[0]);
    l[2] = vec4(g.param(id, "penumbra")[0], 0, 0, 0);
  }
}

// The materials table (flatten.h), and Lighting's environment in its third slot.
void pack_materials(const SceneGraph& g, const FlatScene& flat, vec4* s) {
  for (size_t i = 0; i < flat.materials.size(); ++i) {
    const NodeId id = flat.materials[i];
    vec4* m = s + flat.first_material_slot + kSlotsPerMaterial * i;
    const int layer = image_index(flat.program, g.material_image(id));
    m[0] = vec4(v3(g.param(id, "color")), g.param(id, "type")[0]);
    m[1] = vec4(v3(g.param(id, "color2")), g.param(id, "frequency")[0]);
    m[2] = vec4(float(layer), g.param(id, "turbulence")[0], 0.0f, 0.0f);
  }
  const NodeId env = NodeId(g.param(kLightingId, "environment")[0]);
  const int env_layer = env != kNoNode ? image_index(flat.program, g.material_image(env)) : -1;
  const float mode = env_layer >= 0 ? g.param(kLightingId, "background_mode")[0] : 0.0f;
  s[kEnvironmentSlot] = vec4(mode, float(env_layer), 0.0f, 0.0f);
}

struct Flattener {
  const SceneGraph& g;
  FlatScene& flat;
  uint32_t next_slot;
  // Every emitted node's half-open range in program.code, for the object split.
  std::unordered_map<NodeId, std::pair<uint32_t, uint32_t>> ranges = {};

  // The grids of the scene in asset-id order, each once (two assets may share data), so
  // the list and the atlas layout do not depend on the order of nodes: moving a node never
  // re-uploads the atlas.
  void collect_grids() {
    std::vector<AssetId> used;
    for (const auto& [id, n] : g.nodes())
      if (n.kind == NodeKind::kDistanceGrid) used.push_back(AssetId(g.param(id, "grid").at(0)));
    std::sort(used.begin(), used.end());
    for (AssetId a : used) {
      const Asset* asset = g.find_asset(a);
      if (asset && asset->grid && grid_index(flat.program, asset->grid) < 0) flat.program.grids.push_back(asset->grid);
    }
    std::vector<glm::ivec3> sizes;
    for (const auto& grid : flat.program.grids) sizes.push_back(grid->size);
    flat.program.grid_atlas = pack_grid_atlas(sizes);
  }

  // The images materials name, in asset-id order, each once: a texture-array layer each.
  void collect_images() {
    std::vector<std::pair<AssetId, NodeId>> used;
    for (NodeId m : flat.materials) used.push_back({AssetId(g.param(m, "image").at(0)), m});
    std::sort(used.begin(), used.end());
    for (const auto& [a, m] : used) {
      const std::shared_ptr<const sdf::TextureImage> image = g.material_image(m);
      if (image && image_index(flat.program, image) < 0) flat.program.images.push_back(image);
    }
  }

  uint32_t allocate(const Node& n) {
    const uint32_t count = slot_count(n.kind);
    const uint32_t first = next_slot;
    if (count) flat.slots.push_back({n.id, first, count});
    next_slot += count;
    return first;
  }

  void fold(OpCode op, size_t operands, uint32_t slot = 0) {
    if (operands > 1) flat.program.code.push_back({op, slot, uint32_t(operands)});
  }

  void emit(NodeId id) {
    const uint32_t begin = uint32_t(flat.program.code.size());
    emit_node(id);
    ranges[id] = {begin, uint32_t(flat.program.code.size())};
  }

  // The objects of the distance field (sdf::SceneObject): plain unions and point
  // transforms below the Distance Field node are split, their children becoming objects
  // with the transforms' pushes before and their pops after (innermost last); anything
  // else is one object whose code is its range of program.code, same slots and leaves.
  // A point transform commutes with min (its distance factor is positive), so the fold
  // of the objects equals program.code's result bit for bit but for which of two equal
  // distances wins.
  void split_objects() {
    std::vector<std::pair<uint32_t, uint32_t>> open;  // enclosing transforms: push, pop (code indices)
    for (NodeId c : g.node(kDistanceFieldId).children) split(c, open);
  }

  void split(NodeId id, std::vector<std::pair<uint32_t, uint32_t>>& open) {
    const Node& n = g.node(id);
    const auto [begin, end] = ranges.at(id);
    const auto& code = flat.program.code;
    if (n.kind == NodeKind::kUnion) {
      for (NodeId c : n.children) split(c, open);
      return;
    }
    if (kind_spec(n.kind).category == NodeCategory::kTransform) {
      open.push_back({begin, end - 1});  // its push is its first instruction, its pop its last
      for (NodeId c : n.children) split(c, open);
      open.pop_back();
      return;
    }
    auto& out = flat.program.object_code;
    sdf::SceneObject object{uint32_t(out.size()), 0};
    for (const auto& t : open) out.push_back(code[t.first]);
    out.insert(out.end(), code.begin() + long(begin), code.begin() + long(end));
    for (size_t i = open.size(); i-- > 0;) out.push_back(code[open[i].second]);
    object.end = uint32_t(out.size());
    flat.program.objects.push_back(object);
  }

  void emit_node(NodeId id) {
    const Node& n = g.node(id);
    const KindSpec& k = kind_spec(n.kind);
    auto& code = flat.program.code;
    switch (k.category) {
      case NodeCategory::kPrimitive: {
        if (is_grid(n.kind) && !g.node_grid(id)) {
          // grid 0: the empty field, with no slots and no leaf (nothing to colour or pick).
          code.push_back({OpCode::kEmpty, 0, 0});
          break;
        }
        const uint32_t slot = allocate(n);
        const uint32_t leaf = uint32_t(flat.leaves.size());
        flat.leaves.push_back({id, slot + color_offset(n.kind)});
        flat.program.leaf_pick_ids.push_back(pick_target(g, id));
        code.push_back({k.lowering.op, slot, leaf});
        // A displacement map (§5.9.3) modifies the leaf's own distance, in its own frame.
        if (g.param(id, "displacement").at(0) != 0.0f && g.material_image(NodeId(g.param(id, "displacement")[0])))
          code.push_back({OpCode::kDisplaceMap, slot + color_offset(n.kind) + 1, 0});
        break;
      }
      case NodeCategory::kTransform: {
        const uint32_t slot = allocate(n);
        const OpCode push = k.lowering.op;
        code.push_back({push, slot, 0});
        for (NodeId c : n.children) emit(c);
        fold(OpCode::kUnion, n.children.size());
        // kPopScale reads its factor from .w of the kind's factor slot (a shear's 4th).
        const uint32_t factor_slot = slot + k.lowering.factor_slot;
        code.push_back({sdf::is_scaling_push(push) ? OpCode::kPopScale : OpCode::kPopPoint, factor_slot, 0});
        break;
      }
      case NodeCategory::kOperator: {
        const uint32_t slot = allocate(n);
        const OpCode op = k.lowering.op;
        const bool blend = sdf::op_row(op).form == sdf::OpForm::kBlend;
        if (!blend)
          for (NodeId c : n.children) emit(c);
        if (is_effect(n.kind)) {
          fold(OpCode::kUnion, n.children.size());
          code.push_back({op, slot, 0});
        } else if (blend) {
          // The children's code ranges let pack_parameters evaluate them at the centre
          // for the blend's Lipschitz factor.
          BlendProbe probe{id, {}};
          for (size_t i = 0; i < 2; ++i) {
            probe.ranges[i][0] = uint32_t(code.size());
            emit(n.children[i]);
            probe.ranges[i][1] = uint32_t(code.size());
          }
          flat.blends.push_back(probe);
          fold(op, 2, slot);
        } else {
          fold(op, n.children.size(), slot);
        }
        break;
      }
      case NodeCategory::kDistanceField: {
        if (n.children.empty()) code.push_back({OpCode::kEmpty, 0, 0});
        for (NodeId c : n.children) emit(c);
        fold(OpCode::kUnion, n.children.size());
        break;
      }
      case NodeCategory::kRoot:
      case NodeCategory::kLighting:
      case NodeCategory::kLight:
      case NodeCategory::kMaterial:
        // graph.cpp's children rules keep these out of the distance field.
        DFM_UNREACHABLE("a node that is not part of the distance field below it");
    }
  }
};

// The distance of one of a blend's children at the blend's centre: its code range run as
// a program of its own over the packed parameters.
float probe_child(const FlatScene& flat, const uint32_t range[2], glm::vec3 point) {
  sdf::Program sub;
  sub.code.assign(flat.program.code.begin() + long(range[0]), flat.program.code.begin() + long(range[1]));
  sub.params = flat.program.params;
  sub.grids = flat.program.grids;  // pointers: the samples are shared, not copied
  sub.images = flat.program.images;
  DFM_CHECK(sdf::compute_stack_depths(sub), "a blend child's code is not self-contained");
  return sdf::evaluate_distance(sub, point).distance;
}

// §4.2.2: the Lipschitz factor of the field below `id`, so that the renderer's step
// d / L never passes a surface. Children of a transform or operator are combined by
// their largest factor (a union is as steep as its steepest part); the node's own
// factor multiplies it (a domain map) or adds to it (a displacement).
float node_lipschitz(const SceneGraph& g, const FlatScene& flat, NodeId id) {
  const Node& n = g.node(id);
  const KindSpec& k = kind_spec(n.kind);
  // A displacement map scales its own near-surface distance (displacement_scale), so a
  // primitive keeps its kind's factor with or without one.
  if (k.category == NodeCategory::kPrimitive) return k.lipschitz;
  std::vector<float> child(n.children.size());
  float largest = 1.0f;
  for (size_t i = 0; i < n.children.size(); ++i) {
    child[i] = node_lipschitz(g, flat, n.children[i]);
    largest = std::max(largest, child[i]);
  }
  auto p = [&](const char* name) { return g.param(id, name)[0]; };
  switch (k.lowering.lipschitz_rule) {
    case LipschitzRule::kFactor:
      return k.lipschitz * largest;
    case LipschitzRule::kLargest:
      return largest;
    case LipschitzRule::kTwist:
      return twist_lipschitz(p("rate"), p("radius")) * largest;
    case LipschitzRule::kHyperize:
      return hyperize_lipschitz(p("exponent")) * largest;
    case LipschitzRule::kDisplace:
      return largest + std::fabs(p("amplitude")) * fbm_gradient_bound(p("frequency"), int(p("octaves")));
    case LipschitzRule::kMorph: {
      // A convex combination: at most the weighted mean of the children's factors.
      const vec4 w = morph_weights(v3(g.param(id, "weights")), n.children.size());
      float sum = 0.0f;
      for (size_t i = 0; i < child.size(); ++i) sum += w[int(i)] * child[i];
      return std::max(1.0f, sum);
    }
    case LipschitzRule::kBlend: {
      const auto probe = std::find_if(flat.blends.begin(), flat.blends.end(),
                                      [&](const BlendProbe& b) { return b.node == id; });
      DFM_CHECK(probe != flat.blends.end(), "a blend without a probe");
      const vec3 center = v3(g.param(id, "center"));
      const float gap = std::fabs(probe_child(flat, probe->ranges[0], center) -
                                  probe_child(flat, probe->ranges[1], center));
      return blend_lipschitz(child[0], child[1], gap, p("radius"));
    }
  }
  DFM_UNREACHABLE("not a LipschitzRule");
}

}  // namespace

float scene_lipschitz(const FlatScene& flat) { return flat.program.params.at(kMarchSlot).x; }

namespace {

// Shelf packing for one footprint limit: rows along x up to `limit`, rows stacked along z
// up to `limit` into a layer, layers stacked along y; blocks sorted tallest first, so each
// layer is as tall as its first block.
sdf::GridAtlas shelf_pack(const std::vector<glm::ivec3>& blocks, const std::vector<size_t>& order, int limit) {
  sdf::GridAtlas atlas;
  atlas.offsets.assign(blocks.size(), glm::ivec3(0));
  int x = 0, z0 = 0, y0 = 0, row_depth = 0, layer_height = 0;
  for (size_t i : order) {
    const glm::ivec3 b = blocks[i];
    if (x > 0 && x + b.x > limit) {  // next row
      z0 += row_depth;
      x = 0;
      row_depth = 0;
    }
    if (z0 > 0 && z0 + std::max(row_depth, b.z) > limit) {  // next layer
      y0 += layer_height;
      z0 = 0;
      x = 0;
      row_depth = 0;
      layer_height = 0;
    }
    atlas.offsets[i] = glm::ivec3(x, y0, z0) + sdf::kGridAtlasPadding;
    x += b.x;
    row_depth = std::max(row_depth, b.z);
    layer_height = std::max(layer_height, b.y);
    atlas.size = glm::max(atlas.size, glm::ivec3(x, y0 + b.y, z0 + b.z));
  }
  return atlas;
}

}  // namespace

sdf::GridAtlas pack_grid_atlas(const std::vector<glm::ivec3>& sizes) {
  if (sizes.empty()) return {};
  std::vector<glm::ivec3> blocks;
  int lo = 1;
  for (glm::ivec3 s : sizes) {
    blocks.push_back(s + 2 * sdf::kGridAtlasPadding);
    lo = std::max(lo, std::max(blocks.back().x, blocks.back().z));
  }
  std::vector<size_t> order(blocks.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    if (blocks[a].y != blocks[b].y) return blocks[a].y > blocks[b].y;
    if (blocks[a].z != blocks[b].z) return blocks[a].z > blocks[b].z;
    return blocks[a].x > blocks[b].x;
  });
  // Footprints from the widest block up, 25% apart: the smallest largest side wins (GL
  // limits each side, GL_MAX_3D_TEXTURE_SIZE), then the fewest texels.
  sdf::GridAtlas best;
  auto side = [](const sdf::GridAtlas& a) { return std::max(a.size.x, std::max(a.size.y, a.size.z)); };
  for (double limit = lo;; limit *= 1.25) {
    const int l = int(std::min(limit, double(INT_MAX / 2)));
    sdf::GridAtlas a = shelf_pack(blocks, order, l);
    const bool one_layer = a.size.y == blocks[order[0]].y;  // wider footprints only add waste
    if (best.offsets.empty() || side(a) < side(best) ||
        (side(a) == side(best) && a.texel_count() < best.texel_count()))
      best = std::move(a);
    if (one_layer) break;
  }
  return best;
}

NodeId pick_target(const SceneGraph& scene, NodeId leaf_node) {
  NodeId target = leaf_node;
  for (const Node* n = scene.find(scene.node(leaf_node).parent); n && n->id != kDistanceFieldId;
       n = scene.find(n->parent))
    if (kind_spec(n->kind).category == NodeCategory::kOperator && !is_effect(n->kind))
      target = n->id;
  return target;
}

FlatScene flatten_scene(const SceneGraph& scene) {
  FlatScene flat;
  flat.topology_revision = scene.topology_revision();
  for (NodeId c : scene.node(kLightingId).children)
    (scene.node(c).kind == NodeKind::kMaterial ? flat.materials : flat.lights).push_back(c);
  flat.first_material_slot = kFirstLightSlot + kSlotsPerLight * uint32_t(flat.lights.size());
  Flattener f{scene, flat, flat.first_material_slot + kSlotsPerMaterial * uint32_t(flat.materials.size())};
  f.collect_grids();
  f.collect_images();
  f.emit(kDistanceFieldId);
  f.split_objects();
  flat.program.params.assign(std::max<uint32_t>(f.next_slot, 1), vec4(0.0f));
  pack_parameters(scene, flat);
  DFM_CHECK(sdf::compute_stack_depths(flat.program) && sdf::compute_object_stack_depths(flat.program),
            "generated an unbalanced program");
  return flat;
}

void pack_parameters(const SceneGraph& scene, FlatScene& flat) {
  DFM_CHECK(flat.topology_revision == scene.topology_revision(), "topology changed; flatten again");
  vec4* s = flat.program.params.data();
  pack_lighting(scene, flat.lights, s);
  for (const NodeSlots& ns : flat.slots) pack_node(scene, flat, scene.node(ns.node), s + ns.first);
  pack_materials(scene, flat, s);
  // Last: the blend probes read the packed parameters.
  const float lipschitz = node_lipschitz(scene, flat, kDistanceFieldId);
  s[kMarchSlot] = vec4(lipschitz, 1.0f / lipschitz, 0.0f, 0.0f);
  // The culling bounds follow the parameters (sdf/culling.h).
  sdf::build_culling(flat.program);
}

}  // namespace dfm::scene
