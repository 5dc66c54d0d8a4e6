// Boolean operators (thesis §3.6) on hits: x is the distance, y the index of the leaf
// that produced it (carried along "piggyback" for picking and colour, §5.6). Ties keep
// the first operand so both evaluators agree bit for bit on which leaf wins.

// eq. 3.15 union: min.
vec2 op_union(vec2 a, vec2 b) {
  return (b.x < a.x) ? b : a;
}

// eq. 3.16 intersection: max.
vec2 op_intersection(vec2 a, vec2 b) {
  return (b.x > a.x) ? b : a;
}

// eq. 3.17 difference a - b = max(a, -b). The cut surface belongs to b's leaf.
vec2 op_difference(vec2 a, vec2 b) {
  return (-b.x > a.x) ? vec2(-b.x, b.y) : a;
}

// Smooth Booleans with blend radius k > 0 (the polynomial smooth minimum): equal to the
// sharp operator where |a - b| >= k, a smooth fillet of size about k/4 in between. The
// leaf is the nearer (union) or farther (intersection) operand. Bounds.
vec2 op_smooth_union(vec2 a, vec2 b, float k) {
  float h = max(k - abs(a.x - b.x), 0.0f) / k;
  return vec2(min(a.x, b.x) - 0.25f * k * h * h, (b.x < a.x) ? b.y : a.y);
}

vec2 op_smooth_intersection(vec2 a, vec2 b, float k) {
  float h = max(k - abs(a.x - b.x), 0.0f) / k;
  return vec2(max(a.x, b.x) + 0.25f * k * h * h, (b.x > a.x) ? b.y : a.y);
}

vec2 op_smooth_difference(vec2 a, vec2 b, float k) {
  return op_smooth_intersection(a, vec2(-b.x, b.y), k);
}

// Chamfered Booleans: a 45-degree bevel of width r where the operands meet. Bounds.
vec2 op_chamfer_union(vec2 a, vec2 b, float r) {
  vec2 m = op_union(a, b);
  return vec2(min(m.x, (a.x + b.x - r) * 0.70710678f), m.y);
}

vec2 op_chamfer_intersection(vec2 a, vec2 b, float r) {
  vec2 m = op_intersection(a, b);
  return vec2(max(m.x, (a.x + b.x + r) * 0.70710678f), m.y);
}

vec2 op_chamfer_difference(vec2 a, vec2 b, float r) {
  return op_chamfer_intersection(a, vec2(-b.x, b.y), r);
}

// §3.7.5 dilation (r > 0) and erosion (r < 0) by a sphere: an offset of the distance.
// Exact outside for an exact child.
vec2 op_dilate(vec2 hit, float r) {
  return vec2(hit.x - r, hit.y);
}

// Shell (onion): a hollow skin of `thickness` centred on the child's surface.
vec2 op_shell(vec2 hit, float thickness) {
  return vec2(abs(hit.x) - 0.5f * thickness, hit.y);
}
