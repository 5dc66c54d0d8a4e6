// Sampled distance fields (§3.9) on the GPU. GLSL only, unlike the rest of shaders/sdf/:
// it reads a texture, which C++ cannot. Its CPU twin is sdf::sample_grid
// (server/sdf/distance_grid.cpp), and the two are held together by the GPU/CPU agreement
// tests. Emitted by the shader generator only for scenes that hold a grid.
//
// Every grid of the scene lives in one R32F 3D texture, the atlas (render/grid_textures.h),
// filtered with GL_LINEAR: the hardware does the trilinear interpolation, with its weights
// in fixed point (8 bits of sub-texel precision on common GPUs), which is why the agreement
// tests allow a few 1/256 of a grid spacing.

uniform sampler3D dfm_grid_atlas;

// The grid's field at p (the grid's own coordinates):
//   g0 = (origin, spacing), g1 = (samples per axis, grid index), g2 = (atlas texel of
//   sample (0, 0, 0), 0); see scene/flatten.h.
// Inside the box: trilinear between the samples. Outside: |p - q| + field(q), q the
// nearest point of the box, so the surface is never penetrated from outside (§3.9).
float sd_grid(vec3 p, vec4 g0, vec4 g1, vec4 g2) {
  vec3 lo = g0.xyz;
  vec3 hi = lo + (g1.xyz - 1.0) * g0.w;
  vec3 q = clamp(p, lo, hi);
  // Sample i's texel centre is at g2 + i + 0.5. Clamping to the centres of the grid's own
  // first and last samples keeps rounding from reaching beyond its padding.
  vec3 t = g2.xyz + (q - lo) / g0.w + 0.5;
  t = clamp(t, g2.xyz + 0.5, g2.xyz + g1.xyz - 0.5);
  // textureLod, not texture(): the field is sampled in loops with divergent control flow,
  // where implicit derivatives are undefined; the atlas has one level anyway.
  float inside = textureLod(dfm_grid_atlas, t / vec3(textureSize(dfm_grid_atlas, 0)), 0.0).r;
  return length(p - q) + inside;
}
