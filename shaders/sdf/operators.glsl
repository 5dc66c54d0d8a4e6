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
