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

// eq. 3.18 morph, for two or three operands: the weighted mean of the distances. The
// weights arrive normalized (sum 1, scene/flatten.cpp), so for two operands w = (alpha,
// 1 - alpha) is eq. 3.18 as printed; a missing third operand has weight 0. The hit keeps
// the leaf of the operand with the largest weight, whose index the flattener puts in w.w
// (so the colour is the dominant shape's). A convex combination of bounds is a bound.
vec2 op_morph(vec2 a, vec2 b, vec2 c, vec4 w) {
  float leaf = w.w < 0.5f ? a.y : (w.w < 1.5f ? b.y : c.y);
  return vec2(w.x * a.x + w.y * b.x + w.z * c.x, leaf);
}

// eq. 3.19 blend by the distance to a point: beta = smoothstep(0, k, |p - center|) is 0 at
// the centre and 1 from k on; d = beta * dA + (1 - beta) * dB, so B shows near the centre
// and A away from it. The leaf is that of the operand with the larger share. It can
// overestimate (§3.8.3); flatten.cpp derives its Lipschitz factor.
vec2 op_blend(vec2 a, vec2 b, vec3 p, vec3 center, float k) {
  float beta = smoothstep(0.0f, k, length(p - center));
  return vec2(beta * a.x + (1.0f - beta) * b.x, beta >= 0.5f ? a.y : b.y);
}

// ---- procedural noise for displacement (§3.7.3) ----
// Value noise on the integer lattice with a cubic (smoothstep) fade, summed into
// fractional Brownian motion. The lattice values come from an integer hash, so the CPU
// and the GPU compute bit-identical lattice values and differ only in float rounding of
// the interpolation.

// A 32-bit integer mix (the "lowbias32" constants of Wellons' hash prospector).
uint noise_hash(uint x) {
  x = x ^ (x >> 16u);
  x = x * 0x7feb352du;
  x = x ^ (x >> 15u);
  x = x * 0x846ca68bu;
  x = x ^ (x >> 16u);
  return x;
}

// The value at lattice point (x, y, z) of octave `seed`, in [-1, 1): the coordinates
// spread by odd constants (Teschner-style spatial hashing), then one full mix. One mix per
// lattice point keeps the generated shader small; it inlines into every dfm_scene call.
float noise_lattice(int x, int y, int z, int seed) {
  uint h = noise_hash((uint(x) * 0x8da6b343u) ^ (uint(y) * 0xd8163841u) ^ (uint(z) * 0xcb1ab31fu) ^
                      (uint(seed) * 0x165667b1u));
  return float(h >> 8u) * (2.0f / 16777216.0f) - 1.0f;
}

// Value noise in [-1, 1]. Each partial derivative is at most 1.5 (the fade's slope) times
// 2 (the largest lattice difference), so its gradient is at most 3 * sqrt(3).
float noise_value(vec3 p, int seed) {
  vec3 i = floor(p);
  vec3 f = p - i;
  vec3 u = f * f * (3.0f - 2.0f * f);
  int x = int(i.x);
  int y = int(i.y);
  int z = int(i.z);
  float v000 = noise_lattice(x, y, z, seed);
  float v100 = noise_lattice(x + 1, y, z, seed);
  float v010 = noise_lattice(x, y + 1, z, seed);
  float v110 = noise_lattice(x + 1, y + 1, z, seed);
  float v001 = noise_lattice(x, y, z + 1, seed);
  float v101 = noise_lattice(x + 1, y, z + 1, seed);
  float v011 = noise_lattice(x, y + 1, z + 1, seed);
  float v111 = noise_lattice(x + 1, y + 1, z + 1, seed);
  return mix(mix(mix(v000, v100, u.x), mix(v010, v110, u.x), u.y),
             mix(mix(v001, v101, u.x), mix(v011, v111, u.x), u.y), u.z);
}

// Fractional Brownian motion: `octaves` octaves of value noise, each at twice the
// frequency and half the amplitude of the one before (lacunarity 2, gain 1/2), divided by
// the sum of the amplitudes so the result stays in [-1, 1]. Every octave contributes at
// most 3 sqrt(3) * frequency to the gradient (amplitude and frequency factors cancel), so
// the gradient is at most 3 sqrt(3) * frequency * octaves / (2 - 2^(1 - octaves)).
float noise_fbm(vec3 p, int octaves) {
  float sum = 0.0f;
  float amplitude = 1.0f;
  float total = 0.0f;
  vec3 q = p;
  for (int i = 0; i < octaves; ++i) {
    sum += amplitude * noise_value(q, i);
    total += amplitude;
    amplitude *= 0.5f;
    q = q * 2.0f;
  }
  return sum / total;
}

// §3.7.3 displacement: the child's distance plus amplitude * fBm(frequency * p). A bound
// only after dividing by its Lipschitz factor (flatten.cpp), like the shear.
vec2 op_displace(vec2 hit, vec3 p, float amplitude, float frequency, float octaves) {
  return vec2(hit.x + amplitude * noise_fbm(p * frequency, int(octaves)), hit.y);
}
