// The data-driven scene function (issue 17): one fixed program for every scene, reading
// the flattened scene from buffer textures instead of being generated from it, so adding
// or deleting a node uploads data and never compiles, and the program's size does not
// grow with the scene. GLSL only. The generator prepends the DFM_OP_* opcodes (from
// sdf::OpCode), DFM_MAX_POINTS / DFM_MAX_HITS (the deepest object's stacks, rounded up),
// DFM_P(slot) (the parameter buffer) and DFM_HAS_GRIDS.
//
// dfm_code (RGBA32UI, topology; codegen::interpreter_tables):
//   [0, u_object_table)                      Program::object_code: (op, slot, arg, 0)
//   [u_object_table, + objects)              per object: (code begin, code end, 0, 0)
//   [u_leaf_table, + leaves)                 per leaf: (pick id, colour slot, its object's
//                                            code begin, the leaf's instruction)
// dfm_bvh (RGBA32F, parameters; rebuilt with every parameter upload):
//   [0, u_unbounded)                         objects evaluated everywhere: (index, 0, 0, 0)
//   [u_unbounded, + 2 nodes)                 BVH nodes: (lo, kappa), (hi, w); w < 0: an
//                                            internal node whose children are -w - 1 and
//                                            -w; w >= 0: a leaf of the entries
//                                            [w / 8, w / 8 + w % 8)
//   [u_unbounded + 2 nodes, + 2 entries)     leaf entries: (lo, kappa), (hi, object index)
// The field is the union of the objects (sdf::SceneObject); a node or object is skipped
// when kappa * distance(p, box), a lower bound on every field below it, exceeds the best
// distance found so far, so the result equals the unculled union exactly, ties included
// (the lower object index wins, as op_union keeps its first operand).

uniform usamplerBuffer dfm_code;
uniform samplerBuffer dfm_bvh;
uniform int u_object_table;
uniform int u_leaf_table;
uniform int u_unbounded;
uniform int u_bvh_nodes;

uint dfm_leaf_id(float leaf) {
  return leaf < 0.0 ? 0u : texelFetch(dfm_code, u_leaf_table + int(leaf)).x;
}
int dfm_leaf_color_slot(int leaf) { return int(texelFetch(dfm_code, u_leaf_table + leaf).y); }

// A point transform's pushed point (sdf::OpCode kPush*); p itself for other opcodes.
vec3 dfm_push_point(uint op, int k, vec3 p) {
  if (op == DFM_OP_PUSH_RIGID || op == DFM_OP_PUSH_AFFINE)
    return tr_rigid_inverse(p, DFM_P(k), DFM_P(k + 1), DFM_P(k + 2));
  if (op == DFM_OP_PUSH_SCALE) return tr_scale_point(p, DFM_P(k).xyz);
  if (op == DFM_OP_PUSH_REPEAT) return tr_repeat(p, DFM_P(k).xyz);
  if (op == DFM_OP_PUSH_REPEAT_FINITE) return tr_repeat_finite(p, DFM_P(k).xyz, DFM_P(k + 1).xyz);
  if (op == DFM_OP_PUSH_MIRROR) return tr_mirror(p, DFM_P(k).xyz);
  if (op == DFM_OP_PUSH_TWIST) return tr_twist(p, DFM_P(k).x);
  if (op == DFM_OP_PUSH_BEND) return tr_bend(p, DFM_P(k).x);
  if (op == DFM_OP_PUSH_HYPERIZE) return tr_hyperize(p, DFM_P(k).xyz, DFM_P(k + 1).x, DFM_P(k).w);
  return p;
}

// A leaf primitive's distance at p (its parameters from slot k).
float dfm_leaf_distance(uint op, int k, vec3 p) {
  vec4 a = DFM_P(k);
  if (op == DFM_OP_SPHERE) return sd_sphere(p, a.x);
  if (op == DFM_OP_BOX) return sd_box(p, a.xyz, a.w);
  if (op == DFM_OP_PLANE) return sd_plane(p, a.xyz, a.w);
  if (op == DFM_OP_CYLINDER) return sd_cylinder(p, a.x, a.y);
  if (op == DFM_OP_CONE) return sd_cone(p, a.x, a.y);
  if (op == DFM_OP_TORUS) return sd_torus(p, a.x, a.y);
  if (op == DFM_OP_CAPSULE) return sd_capsule(p, a.x, a.y);
  if (op == DFM_OP_ROUNDED_BOX) return sd_rounded_box(p, a.xyz, a.w);
  if (op == DFM_OP_HEX_PRISM) return sd_hex_prism(p, a.x, a.y);
  if (op == DFM_OP_ELLIPSOID) return sd_ellipsoid(p, a.xyz);
  if (op == DFM_OP_HALF_SPACE) return sd_half_space(p, a.x, a.y, a.z);
#if DFM_HAS_GRIDS
  if (op == DFM_OP_GRID) return sd_grid(p, a, DFM_P(k + 1), DFM_P(k + 2));
#endif
  return 1.0e20;  // DFM_OP_EMPTY
}

// A binary fold step of a Boolean (sdf::OpCode kUnion .. kChamferDifference).
vec2 dfm_fold(uint op, vec2 a, vec2 b, float r) {
  if (op == DFM_OP_UNION) return op_union(a, b);
  if (op == DFM_OP_INTERSECTION) return op_intersection(a, b);
  if (op == DFM_OP_DIFFERENCE) return op_difference(a, b);
  if (op == DFM_OP_SMOOTH_UNION) return op_smooth_union(a, b, r);
  if (op == DFM_OP_SMOOTH_INTERSECTION) return op_smooth_intersection(a, b, r);
  if (op == DFM_OP_SMOOTH_DIFFERENCE) return op_smooth_difference(a, b, r);
  if (op == DFM_OP_CHAMFER_UNION) return op_chamfer_union(a, b, r);
  if (op == DFM_OP_CHAMFER_INTERSECTION) return op_chamfer_intersection(a, b, r);
  return op_chamfer_difference(a, b, r);
}

// Runs one object's code [begin, end) at p0: the same stack machine as the CPU evaluator
// (server/sdf/evaluator.cpp), one point at a time.
vec2 dfm_eval_object(vec3 p0, int begin, int end) {
  vec3 ps[DFM_MAX_POINTS];
  vec2 hs[DFM_MAX_HITS];
  int pd = 0;
  int hd = 0;
  ps[0] = p0;
  for (int pc = begin; pc < end; ++pc) {
    uvec4 ins = texelFetch(dfm_code, pc);
    uint op = ins.x;
    int k = int(ins.y);
    vec3 p = ps[pd];
    if (op <= DFM_OP_EMPTY) {
      hs[hd] = vec2(dfm_leaf_distance(op, k, p), op == DFM_OP_EMPTY ? -1.0 : float(ins.z));
      ++hd;
    } else if (op <= DFM_OP_PUSH_AFFINE) {
      ps[pd + 1] = dfm_push_point(op, k, p);
      ++pd;
    } else if (op == DFM_OP_POP_POINT) {
      --pd;
    } else if (op == DFM_OP_POP_SCALE) {
      --pd;
      hs[hd - 1] = tr_scale_distance(hs[hd - 1], DFM_P(k).w);
    } else if (op == DFM_OP_DILATE) {
      hs[hd - 1] = op_dilate(hs[hd - 1], DFM_P(k).x);
    } else if (op == DFM_OP_SHELL) {
      hs[hd - 1] = op_shell(hs[hd - 1], DFM_P(k).x);
    } else if (op == DFM_OP_DISPLACE) {
      vec4 a = DFM_P(k);
      hs[hd - 1] = op_displace(hs[hd - 1], p, a.x, a.y, a.z);
    } else if (op == DFM_OP_DISPLACE_MAP) {
      // As the generated code (shader_generator.cpp): the bound outside the band, the map
      // inside it.
      vec4 s1 = DFM_P(k), s2 = DFM_P(k + 1), s3 = DFM_P(k + 2), s4 = DFM_P(k + 3);
      float d = hs[hd - 1].x;
      float far = displace_far(d, s2.w);
      hs[hd - 1].x = far != 0.0 ? far
          : (d - s2.w * dfm_image_height(s4.w, displace_coords(p, s1, s2, s3, s4))) *
                mix(1.0, s3.w, g_displace_bound);
    } else {
      int n = int(ins.z);
      hd -= n;
      vec2 base = hs[hd];
      if (op == DFM_OP_MORPH) {
        base = op_morph(base, hs[hd + 1], n > 2 ? hs[hd + 2] : vec2(0.0), DFM_P(k));
      } else if (op == DFM_OP_BLEND) {
        vec4 a = DFM_P(k);
        base = op_blend(base, hs[hd + 1], p, a.xyz, a.w);
      } else {
        float r = DFM_P(k).x;  // read by the smooth and chamfered ones only
        for (int j = 1; j < n; ++j) base = dfm_fold(op, base, hs[hd + j], r);
      }
      hs[hd] = base;
      ++hd;
    }
  }
  return hs[0];
}

float dfm_box_distance(vec3 p, vec3 lo, vec3 hi) {
  return length(max(max(lo - p, p - hi), vec3(0.0)));
}

vec2 dfm_scene(vec3 p) {
  vec2 best = vec2(1.0e20, -1.0);
  int best_object = 0x7fffffff;
  int stack[32];
  int sp = 0;
  if (u_bvh_nodes > 0) {
    stack[0] = 0;
    sp = 1;
  }
  int unbounded = 0;
  int entry = 0;
  int entry_end = 0;
  int nodes = u_unbounded;
  int entries = u_unbounded + 2 * u_bvh_nodes;
  for (;;) {
    int object = -1;
    if (unbounded < u_unbounded) {
      object = int(texelFetch(dfm_bvh, unbounded).x);
      ++unbounded;
    } else if (entry < entry_end) {
      vec4 e0 = texelFetch(dfm_bvh, entries + 2 * entry);
      vec4 e1 = texelFetch(dfm_bvh, entries + 2 * entry + 1);
      ++entry;
      if (e0.w * dfm_box_distance(p, e0.xyz, e1.xyz) > best.x) continue;
      object = int(e1.w);
    } else if (sp > 0) {
      --sp;
      int n = stack[sp];
      vec4 n0 = texelFetch(dfm_bvh, nodes + 2 * n);
      vec4 n1 = texelFetch(dfm_bvh, nodes + 2 * n + 1);
      if (n0.w * dfm_box_distance(p, n0.xyz, n1.xyz) > best.x) continue;
      if (n1.w >= 0.0) {
        int w = int(n1.w);
        entry = w / 8;
        entry_end = entry + w % 8;
        continue;
      }
      // Children nearest last, so the nearer is searched first and prunes the other.
      int c = int(-n1.w) - 1;
      vec4 a0 = texelFetch(dfm_bvh, nodes + 2 * c), a1 = texelFetch(dfm_bvh, nodes + 2 * c + 1);
      vec4 b0 = texelFetch(dfm_bvh, nodes + 2 * c + 2), b1 = texelFetch(dfm_bvh, nodes + 2 * c + 3);
      float la = a0.w * dfm_box_distance(p, a0.xyz, a1.xyz);
      float lb = b0.w * dfm_box_distance(p, b0.xyz, b1.xyz);
      int near = la <= lb ? c : c + 1;
      int far_child = la <= lb ? c + 1 : c;
      if (max(la, lb) <= best.x && sp < 31) stack[sp++] = far_child;
      if (min(la, lb) <= best.x && sp < 32) stack[sp++] = near;
      continue;
    } else {
      break;
    }
    uvec4 range = texelFetch(dfm_code, u_object_table + object);
    vec2 h = dfm_eval_object(p, int(range.x), int(range.y));
    if (h.x < best.x || (h.x == best.x && object < best_object)) {
      best = h;
      best_object = object;
    }
  }
  return best;
}

// The point in the leaf's own frame (texturing, §4.5.1): its object's point transforms
// replayed up to the leaf's instruction.
vec3 dfm_leaf_point(vec3 p0, int leaf) {
  uvec4 l = texelFetch(dfm_code, u_leaf_table + leaf);
  vec3 ps[DFM_MAX_POINTS];
  int pd = 0;
  ps[0] = p0;
  for (int pc = int(l.z); pc < int(l.w); ++pc) {
    uvec4 ins = texelFetch(dfm_code, pc);
    if (ins.x > DFM_OP_EMPTY && ins.x <= DFM_OP_PUSH_AFFINE) {
      ps[pd + 1] = dfm_push_point(ins.x, int(ins.y), ps[pd]);
      ++pd;
    } else if (ins.x == DFM_OP_POP_POINT || ins.x == DFM_OP_POP_SCALE) {
      --pd;
    }
  }
  return ps[pd];
}
