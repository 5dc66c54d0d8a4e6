#include "scene/flatten.h"

#include <algorithm>
#include <cassert>
#include <cstdio>
#include <cmath>
#include <cstdlib>

#include <glm/gtc/quaternion.hpp>

namespace dfm::scene {
namespace {

using glm::vec3;
using glm::vec4;
using sdf::Instruction;
using sdf::OpCode;

uint32_t slot_count(NodeKind kind) {
  switch (kind) {
    case NodeKind::kRigidTransform: return 3;
    case NodeKind::kShear: return 4;  // inverse rows, then the distance factor in .w
    case NodeKind::kRepeatFinite: return 2;
    case NodeKind::kUniformScale: case NodeKind::kScale: case NodeKind::kRepeat:
    case NodeKind::kMirror: case NodeKind::kSmoothUnion: case NodeKind::kSmoothIntersection:
    case NodeKind::kSmoothDifference: case NodeKind::kChamferUnion:
    case NodeKind::kChamferIntersection: case NodeKind::kChamferDifference:
    case NodeKind::kDilate: case NodeKind::kShell:
      return 1;
    default:
      return kind_spec(kind).category == NodeCategory::kPrimitive ? 2 : 0;  // geometry, colour
  }
}

OpCode leaf_op(NodeKind kind) {
  switch (kind) {
    case NodeKind::kSphere: return OpCode::kSphere;
    case NodeKind::kPlane: return OpCode::kPlane;
    case NodeKind::kBox: return OpCode::kBox;
    case NodeKind::kCylinder: return OpCode::kCylinder;
    case NodeKind::kCone: return OpCode::kCone;
    case NodeKind::kTorus: return OpCode::kTorus;
    case NodeKind::kCapsule: return OpCode::kCapsule;
    case NodeKind::kRoundedBox: return OpCode::kRoundedBox;
    case NodeKind::kHexPrism: return OpCode::kHexPrism;
    case NodeKind::kEllipsoid: return OpCode::kEllipsoid;
    default:
      std::fprintf(stderr, "dfm::scene::leaf_op(): kind %u is not a primitive\n", unsigned(kind));
      std::abort();
  }
}

OpCode push_op(NodeKind kind) {
  switch (kind) {
    case NodeKind::kRigidTransform: return OpCode::kPushRigid;
    case NodeKind::kUniformScale: case NodeKind::kScale: return OpCode::kPushScale;
    case NodeKind::kRepeat: return OpCode::kPushRepeat;
    case NodeKind::kRepeatFinite: return OpCode::kPushRepeatFinite;
    case NodeKind::kMirror: return OpCode::kPushMirror;
    case NodeKind::kShear: return OpCode::kPushAffine;
    default:
      std::fprintf(stderr, "dfm::scene::push_op(): kind %u is not a transform\n", unsigned(kind));
      std::abort();
  }
}

OpCode fold_op(NodeKind kind) {
  switch (kind) {
    case NodeKind::kUnion: return OpCode::kUnion;
    case NodeKind::kIntersection: return OpCode::kIntersection;
    case NodeKind::kDifference: return OpCode::kDifference;
    case NodeKind::kSmoothUnion: return OpCode::kSmoothUnion;
    case NodeKind::kSmoothIntersection: return OpCode::kSmoothIntersection;
    case NodeKind::kSmoothDifference: return OpCode::kSmoothDifference;
    case NodeKind::kChamferUnion: return OpCode::kChamferUnion;
    case NodeKind::kChamferIntersection: return OpCode::kChamferIntersection;
    case NodeKind::kChamferDifference: return OpCode::kChamferDifference;
    default:
      std::fprintf(stderr, "dfm::scene::fold_op(): kind %u is not a Boolean\n", unsigned(kind));
      std::abort();
  }
}

vec3 v3(const std::vector<float>& v) { return vec3(v.at(0), v.at(1), v.at(2)); }

// Writes the derived values of one node into its slots (see flatten.h).
void pack_node(const SceneGraph& g, const Node& n, vec4* s) {
  auto p = [&](const char* name) { return g.param(n.id, name); };
  switch (n.kind) {
    case NodeKind::kSphere:
      s[0] = vec4(p("radius")[0], 0, 0, 0);
      break;
    case NodeKind::kPlane:
      s[0] = vec4(glm::normalize(v3(p("normal"))), p("offset")[0]);
      break;
    case NodeKind::kBox:
      s[0] = vec4(v3(p("size")), p("exact")[0]);
      break;
    case NodeKind::kCylinder: case NodeKind::kCone: case NodeKind::kCapsule:
    case NodeKind::kHexPrism:
      s[0] = vec4(p("radius")[0], p("height")[0], 0, 0);
      break;
    case NodeKind::kRoundedBox:
      s[0] = vec4(v3(p("size")), p("radius")[0]);
      break;
    case NodeKind::kEllipsoid:
      s[0] = vec4(v3(p("radii")), 0);
      break;
    case NodeKind::kRepeat:
      s[0] = vec4(v3(p("period")), 0);
      break;
    case NodeKind::kRepeatFinite:
      s[0] = vec4(v3(p("period")), 0);
      s[1] = vec4(v3(p("count")), 0);
      break;
    case NodeKind::kMirror:
      s[0] = vec4(v3(p("axes")), 0);
      break;
    case NodeKind::kShear: {
      // eq. 3.14: S moves coordinate `axis` by lambda times coordinate `by`; the domain
      // gets S^-1 (the same with -lambda). sigma = 1 / ||S^-1||_2, the largest singular
      // value of a shear: sqrt(1 + l^2/4) + |l|/2. d(S^-1 p) * sigma never overestimates,
      // since d is 1-Lipschitz and S^-1 stretches no distance by more than ||S^-1||.
      const float l = p("factor")[0];
      const int axis = int(p("axis")[0]), by = int(p("by")[0]);
      glm::mat3 inv(1.0f);
      inv[by][axis] = -l;  // column `by`, row `axis`
      for (int i = 0; i < 3; ++i) s[i] = vec4(inv[0][i], inv[1][i], inv[2][i], 0.0f);
      const float norm = std::sqrt(1.0f + 0.25f * l * l) + 0.5f * std::fabs(l);
      s[3] = vec4(0, 0, 0, 1.0f / norm);
      break;
    }
    case NodeKind::kSmoothUnion: case NodeKind::kSmoothIntersection:
    case NodeKind::kSmoothDifference: case NodeKind::kChamferUnion:
    case NodeKind::kChamferIntersection: case NodeKind::kChamferDifference:
    case NodeKind::kDilate:
      s[0] = vec4(p("radius")[0], 0, 0, 0);
      break;
    case NodeKind::kShell:
      s[0] = vec4(p("thickness")[0], 0, 0, 0);
      break;
    case NodeKind::kTorus:
      s[0] = vec4(p("outer_radius")[0], p("inner_radius")[0], 0, 0);
      break;
    case NodeKind::kRigidTransform: {
      const vec3 t = v3(p("translation"));
      const std::vector<float> q = p("rotation");  // x, y, z, w
      const glm::mat3 r = glm::mat3_cast(glm::quat(q[3], q[0], q[1], q[2]));
      const glm::mat3 rt = glm::transpose(r);  // R^-1 for a rotation
      const vec3 off = -(rt * t);
      // Rows of [R^T | -R^T t]; glm matrices are column-major, so row i is rt[.][i].
      for (int i = 0; i < 3; ++i) s[i] = vec4(rt[0][i], rt[1][i], rt[2][i], off[i]);
      break;
    }
    case NodeKind::kUniformScale: {
      const float f = p("factor")[0];
      s[0] = vec4(1.0f / f, 1.0f / f, 1.0f / f, f);  // eq. 3.11
      break;
    }
    case NodeKind::kScale: {
      const vec3 f = v3(p("factors"));
      s[0] = vec4(1.0f / f.x, 1.0f / f.y, 1.0f / f.z, std::min(f.x, std::min(f.y, f.z)));  // eq. 3.13
      break;
    }
    default:
      break;
  }
  if (kind_spec(n.kind).category == NodeCategory::kPrimitive) s[1] = vec4(v3(p("color")), 0);
}

void pack_lighting(const SceneGraph& g, const std::vector<NodeId>& lights, vec4* s) {
  const std::vector<float> ambient = g.param(kLightingId, "ambient");
  const std::vector<float> background = g.param(kLightingId, "background");
  s[0] = vec4(v3(ambient), g.param(kLightingId, "specular_exponent")[0]);
  s[1] = vec4(v3(background), float(lights.size()));
  for (size_t i = 0; i < lights.size(); ++i) {
    vec4* l = s + kLightingSlots + kSlotsPerLight * i;
    const NodeId id = lights[i];
    l[0] = vec4(v3(g.param(id, "position")), g.param(id, "intensity")[0]);
    l[1] = vec4(v3(g.param(id, "color")), g.param(id, "shadow")[0]);
    l[2] = vec4(g.param(id, "penumbra")[0], 0, 0, 0);
  }
}

struct Flattener {
  const SceneGraph& g;
  FlatScene& flat;
  uint32_t next_slot;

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
    const Node& n = g.node(id);
    const KindSpec& k = kind_spec(n.kind);
    auto& code = flat.program.code;
    switch (k.category) {
      case NodeCategory::kPrimitive: {
        const uint32_t slot = allocate(n);
        const uint32_t leaf = uint32_t(flat.leaves.size());
        flat.leaves.push_back({id, slot + 1});
        flat.program.leaf_pick_ids.push_back(pick_target(g, id));
        code.push_back({leaf_op(n.kind), slot, leaf});
        break;
      }
      case NodeCategory::kTransform: {
        const uint32_t slot = allocate(n);
        const OpCode push = push_op(n.kind);
        code.push_back({push, slot, 0});
        for (NodeId c : n.children) emit(c);
        fold(OpCode::kUnion, n.children.size());
        // kPopScale reads its factor from .w of its slot: a shear keeps it in its 4th slot.
        const uint32_t factor_slot = push == OpCode::kPushAffine ? slot + 3 : slot;
        code.push_back({sdf::is_scaling_push(push) ? OpCode::kPopScale : OpCode::kPopPoint, factor_slot, 0});
        break;
      }
      case NodeCategory::kOperator: {
        const uint32_t slot = allocate(n);
        for (NodeId c : n.children) emit(c);
        if (n.kind == NodeKind::kDilate || n.kind == NodeKind::kShell) {
          fold(OpCode::kUnion, n.children.size());
          code.push_back({n.kind == NodeKind::kDilate ? OpCode::kDilate : OpCode::kShell, slot, 0});
        } else {
          fold(fold_op(n.kind), n.children.size(), slot);
        }
        break;
      }
      case NodeCategory::kDistanceField: {
        if (n.children.empty()) code.push_back({OpCode::kEmpty, 0, 0});
        for (NodeId c : n.children) emit(c);
        fold(OpCode::kUnion, n.children.size());
        break;
      }
      default:
        std::fprintf(stderr, "dfm::scene::Flattener::emit(): %s in the distance field\n", k.name);
        std::abort();
    }
  }
};

}  // namespace

NodeId pick_target(const SceneGraph& scene, NodeId leaf_node) {
  NodeId target = leaf_node;
  for (const Node* n = scene.find(scene.node(leaf_node).parent); n && n->id != kDistanceFieldId;
       n = scene.find(n->parent))
    if (kind_spec(n->kind).category == NodeCategory::kOperator && n->kind != NodeKind::kDilate &&
        n->kind != NodeKind::kShell)
      target = n->id;
  return target;
}

FlatScene flatten_scene(const SceneGraph& scene) {
  FlatScene flat;
  flat.topology_revision = scene.topology_revision();
  flat.lights = scene.node(kLightingId).children;
  Flattener f{scene, flat, kFirstLightSlot + kSlotsPerLight * uint32_t(flat.lights.size())};
  f.emit(kDistanceFieldId);
  flat.program.params.assign(std::max<uint32_t>(f.next_slot, 1), vec4(0.0f));
  pack_parameters(scene, flat);
  if (!sdf::compute_stack_depths(flat.program)) {
    std::fprintf(stderr, "dfm::scene::flatten_scene(): generated an unbalanced program\n");
    std::abort();
  }
  return flat;
}

void pack_parameters(const SceneGraph& scene, FlatScene& flat) {
  assert(flat.topology_revision == scene.topology_revision() &&
         "pack_parameters(): topology changed; flatten again");
  vec4* s = flat.program.params.data();
  pack_lighting(scene, flat.lights, s);
  for (const NodeSlots& ns : flat.slots) pack_node(scene, scene.node(ns.node), s + ns.first);
}

}  // namespace dfm::scene
