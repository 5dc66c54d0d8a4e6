// Compiles a scene graph into its flat form (sdf::Program) and the parameter layout
// shared by the CPU evaluator and the generated shader (§5.4.2, §5.4.4).
//
// Layout of the parameter buffer (vec4 slots):
//   [0, 3)                      Lighting: (ambient.rgb, specular exponent),
//                               (background.rgb, light count), (environment, below)
//   3                           marching: (L, 1 / L, 0, 0) with L the Lipschitz factor of
//                               the distance field (§4.2.2), a parameter like any other
//   [4, 4 + 3 * lights)         per point light: (position, intensity),
//                               (colour, shadow mode), (penumbra k, 0, 0, 0)
//   then 3 per material (§5.9): (colour, type), (colour2, frequency),
//                               (texture-array layer or -1, turbulence, 0, 0)
//   then the distance field's nodes in depth-first order, each with the slots its
//   kind packs (flatten.cpp). Slots depend only on the topology, so a parameter edit
//   repacks numbers into the same slots and the shader source stays byte for byte.
//
// A primitive's kAppearanceSlots follow its geometry: from the second slot, but for a
// distance_grid node naming a grid, whose geometry takes 3 (sdf::OpCode::kGrid reads them):
//   (origin.xyz, spacing), (samples per axis, index in program.grids),
//   (atlas texel of sample (0, 0, 0), 0).
// The appearance slots (shaders/sdf/texturing.glsl, §4.5.1, §5.9):
//   (colour, material index or -1), (texture offset, resolved mapping 1..6),
//   (texture scale, displacement amount), (mapping-box centre, displacement scale),
//   (mapping-box half extents, displacement map's layer or -1).
// A primitive with a displacement map has an sdf::OpCode::kDisplaceMap after its leaf,
// reading the last four. Lighting's third slot: (background mode, environment layer or -1).
// The integers are exact in floats: sides <= kMaxGridSide, atlas sides well below 2^24.
// One naming grid 0 compiles to the empty field (no slots, no leaf). program.grids holds
// each grid the nodes name once, in asset-id order, and program.grid_atlas their place in
// the renderer's atlas (pack_grid_atlas); both follow from the topology (graph.h counts a
// change of `grid` as one), so parameter edits never move a grid.
#pragma once

#include <cstdint>
#include <vector>

#include "scene/graph.h"
#include "sdf/program.h"

namespace dfm::scene {

constexpr uint32_t kLightingSlot = 0;
constexpr uint32_t kLightingSlots = 3;
constexpr uint32_t kEnvironmentSlot = kLightingSlot + 2;
constexpr uint32_t kSlotsPerMaterial = 3;
constexpr uint32_t kAppearanceSlots = 5;
constexpr uint32_t kMarchSlot = kLightingSlot + kLightingSlots;
constexpr uint32_t kFirstLightSlot = kMarchSlot + 1;
constexpr uint32_t kSlotsPerLight = 3;

struct LeafInfo {
  NodeId node;          // the primitive
  uint32_t color_slot;  // its first appearance slot: rgb its colour, w its material index
};

struct NodeSlots {
  NodeId node;
  uint32_t first;  // first slot
  uint32_t count;  // number of slots (0 for nodes without parameters)
};

// The code of a blend's two children (half-open instruction ranges), evaluated at its
// centre when parameters are packed: its Lipschitz factor depends on their difference.
struct BlendProbe {
  NodeId node;
  uint32_t ranges[2][2];
};

struct FlatScene {
  sdf::Program program;           // instruction stream, packed parameters, leaf pick ids
  std::vector<LeafInfo> leaves;   // by leaf index (the hit's second component)
  std::vector<NodeId> lights;     // in order; light i uses kFirstLightSlot + 3 i
  std::vector<NodeId> materials;  // in order; material i uses first_material_slot + 3 i
  uint32_t first_material_slot = kFirstLightSlot;
  std::vector<NodeSlots> slots;   // every node with parameters, in slot order
  std::vector<BlendProbe> blends; // every blend node, in code order
  uint64_t topology_revision = 0; // of the graph this was flattened from
};

// Flattens the whole scene. Pure function of the graph. Besides program.code it writes
// program.objects (sdf::SceneObject): plain unions and point transforms below the
// Distance Field node are split, each child becoming an object with the transforms
// above it as pushes before and pops after; every other node is one object, its code
// copied from program.code (same slots, same leaves).
FlatScene flatten_scene(const SceneGraph& scene);

// Re-packs the parameters of `scene` into `flat` without touching the code; `flat` must
// come from a graph with the same topology revision (asserted). Rebuilds the culling
// bounds and BVH of flat.program from the new values (sdf::build_culling).
void pack_parameters(const SceneGraph& scene, FlatScene& flat);

// Places grids of these sample counts in one 3D texture (sdf::GridAtlas): each with
// sdf::kGridAtlasPadding texels around it, shelf-packed (rows along x, rows stacked along z,
// layers along y), trying footprints from the widest grid up and keeping the layout whose
// largest side is smallest (GL limits every side), then the one with the fewest texels.
// Deterministic: the same sizes always give the same layout. Empty for no grids.
sdf::GridAtlas pack_grid_atlas(const std::vector<glm::ivec3>& sizes);

// The Lipschitz factor L of the flattened distance field (§4.2.2): every node's factor
// for its current parameters, composed along paths (catalogue.h), the largest over the
// tree. The shader divides each sphere-tracing step by it. Packed into kMarchSlot.
float scene_lipschitz(const FlatScene& flat);

// The object a click on `leaf_node` selects: the outermost Boolean above it (CSG results
// are new objects, §5.4.2, and a union is a group that selects as one, §5.8), else the
// primitive itself. Transforms and the effects (dilate, shell, displace) pass the pick
// through.
NodeId pick_target(const SceneGraph& scene, NodeId leaf_node);

}  // namespace dfm::scene
