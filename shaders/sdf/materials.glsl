// Image access for materials and displacement maps (§5.9), GLSL only: the scene's images
// are the layers of one texture array (render/image_textures.h), so any number of them
// shares one texture unit (§5.9.1's 8-unit limit never binds). The generator defines
// DFM_IMAGE_COUNT; programs without images declare no sampler.
//
// Sampled at level 0 with GL_LINEAR and GL_REPEAT, as sdf::sample_texture does on the CPU:
// a displacement map displaces the same in both. (No mipmaps: a full-screen ray marcher
// has no reliable derivatives at object silhouettes and texture seams; supersampling
// smooths minified textures instead.)
#if DFM_IMAGE_COUNT > 0
uniform sampler2DArray dfm_images;
vec4 dfm_image(float layer, vec2 st) { return textureLod(dfm_images, vec3(st, layer), 0.0); }
#else
vec4 dfm_image(float layer, vec2 st) { return vec4(1.0); }
#endif

// 1 while marching (rays and shadow rays step safely on the displaced objects' scaled
// bound, sdf/texturing.glsl), 0 while estimating ambient occlusion, which compares the
// field with true distances (eq. 4.3) and would take the scaled bound for an occluder.
float g_displace_bound = 1.0;

// A displacement map's height: luminance of the stored values, as sdf::sample_luminance.
float dfm_image_height(float layer, vec2 st) {
  return dot(dfm_image(layer, st).rgb, vec3(0.2126, 0.7152, 0.0722));
}

// Images hold sRGB-encoded colour; shading is linear.
vec3 dfm_srgb_to_linear(vec3 c) { return pow(c, vec3(2.2)); }

// Solid textures (§4.5.2) at q, the object's own point scaled and offset: `a` and `b` its
// two colours, f the frequency, `turb` the turbulence. noise_fbm is operators.glsl's.
vec3 dfm_checker(vec3 q, vec3 a, vec3 b, float f) {
  vec3 c = floor(q * f);
  return mod(c.x + c.y + c.z, 2.0) < 0.5 ? a : b;
}
// Rings around the y axis, bent by noise, with a little grain along them.
vec3 dfm_wood(vec3 q, vec3 a, vec3 b, float f, float turb) {
  float r = length(q.xz) * f + turb * 0.6 * noise_fbm(q * 1.7, 3);
  float ring = fract(r);
  float t = smoothstep(0.0, 0.25, ring) * (1.0 - smoothstep(0.55, 1.0, ring));
  float grain = 0.08 * noise_fbm(vec3(q.x * 40.0, q.y * 2.0, q.z * 40.0), 2);
  return mix(b, a, clamp(t + grain, 0.0, 1.0));
}
// Veins: a sine along x, its phase turbulent (Perlin's marble).
vec3 dfm_marble(vec3 q, vec3 a, vec3 b, float f, float turb) {
  float v = 0.5 + 0.5 * sin(q.x * f + turb * 5.0 * noise_fbm(q * f * 0.5, 5));
  return mix(b, a, pow(v, 0.35));
}
