// The colour of surfaces and of the background (§4.5, §5.9, §3.6.3), GLSL only, emitted
// after the scene function: it needs the leaf tables, dfm_leaf_point() and the material
// library (sdf/materials.glsl). shaders/raymarch.frag calls these two.

// The diffuse colour of the hit (§4.5, §5.9): the leaf's own colour, or its material's
// (scene/flatten.h lays out the slots). Image textures are looked up through the leaf's
// parameterization at its own point (shaders/sdf/texturing.glsl); solid textures at that
// point scaled and offset. Every choice here is a parameter, so assigning a material or
// editing one never recompiles.
vec3 dfm_surface_albedo(vec3 p, float leaf) {
  if (leaf < 0.0) return vec3(0.0);
  int s = dfm_leaf_color_slot(int(leaf));
  vec4 own = dfm_param(s);
  if (own.w < 0.0 || DFM_MATERIAL_COUNT == 0) return own.rgb;
  int m = DFM_FIRST_MATERIAL_SLOT + DFM_SLOTS_PER_MATERIAL * int(own.w + 0.5);
  vec4 m0 = dfm_param(m);
  vec4 m1 = dfm_param(m + 1);
  vec4 m2 = dfm_param(m + 2);
  int type = int(m0.w + 0.5);
  if (type == 0) return m0.rgb;
  vec4 placement = dfm_param(s + 1);  // (offset, mapping)
  vec4 scale = dfm_param(s + 2);
  vec3 q = dfm_leaf_point(p, int(leaf));
  if (type == 1) {
    if (m2.x < 0.0) return m0.rgb;
    vec2 st = tex_coords(int(placement.w + 0.5), q - dfm_param(s + 3).xyz, dfm_param(s + 4).xyz,
                         placement.xyz, scale.xyz);
    return m0.rgb * dfm_srgb_to_linear(dfm_image(m2.x, st).rgb);
  }
  vec3 solid = q * scale.xyz + placement.xyz;
  if (type == 2) return dfm_checker(solid, m0.rgb, m1.rgb, m1.w);
  if (type == 3) return dfm_wood(solid, m0.rgb, m1.rgb, m1.w, m2.y);
  return dfm_marble(solid, m0.rgb, m1.rgb, m1.w, m2.y);
}

// The background (§3.6.3): Lighting's colour as a gentle vertical gradient, or an
// environment image on an inside-out sphere (longitude and latitude of the ray) or box
// (planar per face), seen from inside, so s runs mirrored against texturing.glsl's.
vec3 dfm_background(vec3 rd) {
  vec4 env = dfm_param(DFM_ENVIRONMENT_SLOT);
  if (env.x > 0.5 && env.y >= 0.0) {
    vec3 d = vec3(-rd.x, rd.y, rd.z);
    vec2 st = env.x < 1.5 ? tex_sphere(d) : tex_box(d, vec3(1.0));
    return dfm_srgb_to_linear(dfm_image(env.y, st).rgb);
  }
  vec4 bg_slot = dfm_param(DFM_LIGHTING_SLOT + 1);
  return mix(bg_slot.rgb * 1.08, bg_slot.rgb * 0.72, 0.5 + 0.5 * rd.y);
}

