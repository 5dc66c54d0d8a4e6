// The sphere-tracing frame (§4.2-§4.6, §5.5, §5.6). Requires, from the generator: the
// parameter block dfm_params, the distance library, dfm_scene() and
// dfm_scene_distance() (its field alone, for the passes that need no leaf), dfm_leaf_id(),
// dfm_leaf_grid_spacing(), the surface colour and background (dfm_surface_albedo,
// dfm_background: sdf/surface.glsl),
// g_displace_bound with DFM_DISPLACEMENT_MAPS (sdf/materials.glsl) and the DFM_* layout
// defines (scene/flatten.h).
//
// Targets: 0 colour (RGBA8), 1 object id (R32UI, 0 = background), and the depth of the
// hit written per eq. 5.1 so rasterized overlays depth-test against the scene.
//
// Call sites. Compilers inline dfm_scene() at every place it is called, so the size of the
// compiled program (and its compile time) is the scene function's size times the number of
// sites. Each pass therefore calls it from one place inside a loop whose trip count is not
// a compile-time constant (compilers unroll those, which would copy the site again): the
// march (twice: with and without deceleration), the normal, ambient occlusion, and the
// shadow ray (all lights and both of its evaluations) and the search that follows a soft
// shadow ray's march: six sites for any number of lights. Every view mode shares the one
// normal, the one AO and the one shadow ray per light.
// bench/frame_code_bench counts the sites and times this code against a hand-written tracer.
//
// Cost on SIMD rasterizers. A GPU's SIMD group runs both sides of a branch its lanes
// disagree on; llvmpipe (Mesa 22) runs both sides of every branch, uniform or not, masking
// lanes off, and every loop as often as its longest lane needs, at least once. So work is
// saved only by not writing it: no pass is computed twice, nothing a view mode throws away
// is computed, and what only one setting needs stays out of the loops. llvmpipe also reads
// each uniform component as a per-lane gather (some 25 instructions) wherever it is read,
// every iteration when read inside a loop (see hoisted()).

uniform vec2 u_resolution;    // pixels
uniform vec3 u_eye;
uniform vec3 u_forward;       // unit view vector v
uniform vec3 u_right;         // unit
uniform vec3 u_up;            // unit
uniform float u_tan_half_fov; // perspective: tan(fov_y / 2)
uniform int u_orthographic;   // 1: orthographic
uniform float u_ortho_height; // orthographic: view height in world units
uniform float u_near;
uniform float u_far;

uniform int u_max_steps;
uniform float u_epsilon;
uniform float u_max_distance;
uniform float u_step_factor;
uniform float u_normal_h;
uniform int u_shadow_steps;
uniform int u_ao_samples;
uniform float u_ao_step;
uniform float u_ao_k1;
uniform float u_ao_k2;
uniform float u_deceleration;  // t of Fig. 4.4; 0 = off
// What the colour target shows (render/renderer.h ViewMode): 0 shaded, 1 the work image of
// Fig. 4.14, 2 shadows and ambient occlusion only (Fig. 5.6e). A uniform, so switching
// never recompiles; ids and depth are the same in every mode, so picking works in all.
uniform int u_view_mode;

layout(location = 0) out vec4 o_color;
layout(location = 1) out uint o_id;

// 1 / L, L the Lipschitz factor of the whole field (§4.2.2, scene/flatten.h): d / L is
// a distance bound even below twists, displacements and blends. A parameter slot, read
// once per pixel in main(): editing a twist rate uploads a number and never recompiles.
float g_inv_lipschitz = 1.0;

// Uniforms a loop reads are read once, before the loop, through these: a plain copy into a
// local is propagated back into the loop by the compiler, and llvmpipe then gathers the
// uniform again on every iteration (hoisting took 50 to 70 instructions out of each step of
// this file's loops, which are 100 to 120 long). The max() is the identity on every valid
// setting (render_setting_specs: none is negative) and keeps the read where it is written.
float hoisted(float uniform_value) { return max(uniform_value, 0.0); }
int hoisted(int uniform_value) { return max(uniform_value, 0); }

// `n` as a trip count the compiler cannot see (u_max_steps >= 1: the render settings never
// allow less). A loop with a constant count may be unrolled, which would copy its
// dfm_scene site once per iteration.
int opaque_count(int n) { return hoisted(u_max_steps) > 0 ? n : 0; }

// Planes along the ray. Sphere tracing approaches a plane it meets at a grazing angle
// in steps that shrink geometrically (by 1 - sin of the angle each): the ground toward the
// horizon takes most of a frame's steps, and at the horizon itself 128 steps end before
// the ground is reached, which showed the background there. The planes and half-spaces
// among the root union's operands (codegen's RootSplit) are affine, so the distance along
// the ray to them is exact: rays and shadow rays step by the smaller of that distance
// (dfm_ray_planes(p, rd).y) and the bound of the rest of the field (g_scene_rest, which
// the scene function leaves), each times the step factor. Neither can cross a surface:
// the rest's sphere is empty of the rest, and the planes lie farther along the ray.
// Without planes the rest is the field and the step is sphere tracing's. The hit test,
// the leaf and the penumbra read the whole field as before.

// Sphere tracing (§4.2): march by the distance divided by the field's Lipschitz factor,
// times the step factor and, with `decelerate`, the deceleration of §4.2.2 (Fig. 4.4):
// 1 - exp(-t d^2) is near 1 far from surfaces and falls to 0 close to them, so steps
// shrink drastically where overshooting would tunnel. Returns the hit {t, leaf}; leaf < 0
// is a miss. `steps` counts iterations. The hit test reads the field itself, so a hit
// means the same with any L.
vec2 march(vec3 ro, vec3 rd, float t_start, bool decelerate, out int steps, out float hit_distance) {
  int max_steps = hoisted(u_max_steps);
  float epsilon = hoisted(u_epsilon), far = hoisted(u_max_distance);
  float deceleration = hoisted(u_deceleration);
  float step_factor = hoisted(u_step_factor);
  float scale = step_factor * g_inv_lipschitz;
  float t = t_start;
  vec2 hit = vec2(t, -1.0);
  steps = 0;
  hit_distance = 0.0;
  // A ray that comes within epsilon of an edge it only grazes (a silhouette seen against a
  // surface behind it) would stop there and be shaded with the edge's blended normal: a
  // grey speck on the seam between a cup's rim and the drink inside it (issue 15). So the
  // first point below epsilon is a candidate: the ray steps on by epsilon while the field
  // stays below it, and the candidate is the hit once the field falls to a tenth of
  // epsilon (a surface being reached) or after kGrazeSteps such steps; a field back
  // above epsilon was a graze, and the march goes on.
  const int kGrazeSteps = 3;
  vec2 candidate = vec2(0.0, -1.0);
  float candidate_distance = 0.0;
  int grazing = 0;  // steps taken since the candidate
  for (int i = 0; i < max_steps; ++i) {
    steps = i + 1;
    vec3 q = ro + rd * t;
    vec2 h = dfm_scene(q);
    if (h.x < epsilon) {
      if (grazing == 0) {
        candidate = vec2(t, h.y);
        candidate_distance = h.x;
      }
      if (h.x < 0.1 * epsilon || grazing == kGrazeSteps) {
        hit = candidate;
        hit_distance = candidate_distance;
        break;
      }
      ++grazing;
      t += epsilon;
      continue;
    }
    grazing = 0;
    float step = min(g_scene_rest * scale, dfm_ray_planes(q, rd).y * step_factor);  // planes along the ray
    if (decelerate) step *= 1.0 - exp(-deceleration * h.x * h.x);
    t += step;
    if (t > far) break;
  }
  if (hit.y < 0.0) hit.x = t;
  return hit;
}

// The branch on deceleration is taken out of the step loop: the exp() would otherwise be
// paid on every step of every ray with deceleration off too (issue 17 measured a quarter
// of a frame on llvmpipe, which runs both sides of every branch). The two calls are two
// loops, the only pass with two dfm_scene sites; on llvmpipe the one not taken runs one
// masked step per pixel block (2% of a frame).
vec2 trace(vec3 ro, vec3 rd, float t_start, out int steps, out float hit_distance) {
  if (u_deceleration > 0.0) return march(ro, rd, t_start, true, steps, hit_distance);
  return march(ro, rd, t_start, false, steps, hit_distance);
}

// eq. 4.2: central differences with spacing h, normalized: six evaluations, at p -+ h/2
// along x, y and z in that order, from one call site. On a sampled grid (§3.9) the spacing
// is at least two of the grid's: trilinear interpolation's gradient jumps from cell to
// cell, and differences over a smaller spacing show every cell as a facet (grid_spacing:
// dfm_leaf_grid_spacing of the hit's leaf, in world units, 0 off grids).
vec3 estimate_normal(vec3 p, float grid_spacing) {
  float e = max(0.5 * u_normal_h, grid_spacing);
  vec3 n = vec3(0.0);
  int taps = opaque_count(6);
  for (int i = 0; i < taps; ++i) {
    vec3 axis = vec3(i < 2 ? 1.0 : 0.0, (i == 2 || i == 3) ? 1.0 : 0.0, i >= 4 ? 1.0 : 0.0);
    float sign = (i & 1) == 0 ? 1.0 : -1.0;
    // n.x = d(p + e x) - d(p - e x), bit for bit as written out: the other components add 0.
    n += axis * (sign * dfm_scene_distance(p + axis * (sign * e)));
  }
  float len = length(n);
  return len > 0.0 ? n / len : vec3(0.0, 1.0, 0.0);
}

// Shadow ray toward a light at distance `dist` (§4.6.1), which like every ray ends at
// u_max_distance (a far light, a sun, would otherwise cost a dozen steps more per ray on
// the way out of the scene). mode 1: hard, 1 or 0.
// mode 2: soft (§4.6.2): the smallest k * d / t along the ray, smoothstepped. Sampled only
// where sphere tracing steps, that minimum falls between samples by an amount that changes
// from pixel to pixel with where the samples land: streaks and bands wherever a penumbra's
// occluder is an edge or a rim the ray passes at some distance (on the demo's ground beside
// the box, in the penumbra of the cylinder's rim, and along the sphere's shadow on the box;
// view_modes_test ASoftShadowPenumbraHasNoStreaks). Two measures against them:
//  - each sample's d is corrected to the closest approach between it and the previous
//    sample, where their two spheres' boundaries meet (after Quilez's improved soft
//    shadows, but with the step actually taken, and that point kept between the two
//    samples: his y = d^2 / (2 d_prev) lies behind the previous sample wherever the ray
//    moves away from a surface, d > 1.41 d_prev, and there reads a closest approach that
//    no longer lies on this part of the ray);
//  - where the smallest sample lies in or near the penumbra (below kRefineBelow: between
//    samples the true value can be lower), a golden-section search of k * d / t over a
//    sample's distance either side of it (kRefineEvaluations evaluations) finds the
//    minimum itself. On the demo this costs about 10% of the frame (bench/frame_bench);
//    capping the step length instead takes a cap of about 0.01 scene units, hundreds of
//    steps per ray.
//
// The steps march on the field's bound; the penumbra reads the distance itself, since
// displaced objects' marching bound is scaled down near them (sdf/texturing.glsl) and would
// darken them all over. With displacement maps a soft shadow step therefore evaluates the
// field twice, bound then distance (g_displace_bound 1, then 0), as two iterations of the
// one loop, so the site is not doubled; the search evaluates the distance.
const int kRefineEvaluations = 8;
const float kRefineBelow = 1.5;
float shadow_factor(vec3 p, vec3 dir, float dist, int mode, float k) {
  float epsilon = hoisted(u_epsilon), step_factor = hoisted(u_step_factor);
  float inv_lipschitz = g_inv_lipschitz;
  int steps = hoisted(u_shadow_steps);
  float t = 20.0 * epsilon;  // start off the surface, or every point shadows itself
  float lit = 1.0;
  float previous = 0.0, taken = 1e-20;  // no previous sample: y = 0
  bool blocked = false;
#if DFM_DISPLACEMENT_MAPS > 0
  int evaluations = mode == 2 ? 2 : 1;  // per step
#else
  const int evaluations = 1;
#endif
  float end = min(dist, hoisted(u_max_distance));
  float d = 0.0;  // the step's bound
  float step = 0.0;  // what the step may take: the rest's bound or the planes' distance
  float floor_d = 0.0;  // the step's dfm_shadow_floor
  float best = 1e20, best_t = t, best_w = 0.0;  // the smallest sample, its t and its d
  for (int i = 0; i < steps * evaluations; ++i) {
    // lit only decreases, and smoothstep(0, 1, 1e-3) is 3e-6: the ray is dark. Tested here,
    // a step late, rather than where lit is updated: there the loop's exit (and every
    // next t) would wait on the penumbra's two divisions and square root each step.
    if (lit < 1e-3) {
      blocked = true;
      break;
    }
    bool bound = evaluations == 1 || (i & 1) == 0;  // the step's first evaluation
    if (bound && t >= end) break;
#if DFM_DISPLACEMENT_MAPS > 0
    g_displace_bound = bound ? 1.0 : 0.0;
#endif
    vec3 q = p + dir * t;
    float f = dfm_scene_distance(q) * inv_lipschitz;  // a bound (§4.2.2)
    float rest = g_scene_rest * inv_lipschitz;
    vec2 planes = dfm_ray_planes(q, dir);  // planes along the ray (march())
    if (bound) {
      d = f;
      step = min(rest, planes.y);
      if (d < epsilon) {
        blocked = true;
        break;
      }
      // Beyond every object: dfm_shadow_floor (generated) bounds the field along the rest
      // of the ray by floor * u, so no later sample can block the ray or lower lit (a
      // penumbra sample is k * d / u). Both programs know the objects' hull (sdf/hull.glsl):
      // a shadow ray above a large scene stops a step or two after leaving it, instead of
      // stepping on toward the light at the pace of its distance from the scene. This
      // sample's penumbra still counts (its closest approach lies behind it).
      floor_d = dfm_shadow_floor(q, dir, t, end) * inv_lipschitz;
    }
    if (bound && evaluations == 2) continue;  // the distance comes next
    if (mode == 2) {
      // The closest approach is the rest's, between samples as far apart as the rest
      // allows; a plane's distance is linear along the ray, so its samples are its own.
      float e = rest;
      // y: how far back from this sample the two spheres' boundaries meet.
      float y = clamp((e * e - previous * previous + taken * taken) / (2.0 * taken), 0.0, taken);
      float closest = sqrt(max(e * e - y * y, 0.0));
      float v = min(k * closest / max(t - y, 1e-6), k * planes.x * inv_lipschitz / t);
      lit = min(lit, v);
      bool smaller = v < best;
      best = min(best, v);
      best_t = smaller ? t : best_t;
      best_w = smaller ? e : best_w;
      previous = e;
    }
    if (floor_d * t > epsilon && (mode != 2 || k * floor_d >= lit)) break;  // beyond every object
    taken = max(step * step_factor, epsilon);
    t += taken;
  }
  // A plane's penumbra k d / u only falls along a ray that leaves it (d is linear in u),
  // so its least value is at the ray's end, short of which steps by the rest's bound may
  // stop well before sphere tracing's would: the planes' value there is taken too (a plane
  // the ray would have met before the end makes it negative: blocked).
  if (!blocked && mode == 2 && end > 0.0)
    lit = min(lit, k * dfm_ray_planes(p + dir * end, dir).x * inv_lipschitz / end);
  // The search: lo < x1 < x2 < hi, f1 and f2 the values at x1 and x2; each evaluation
  // drops the outer third on the side of the larger one.
  if (!blocked && mode == 2 && best < kRefineBelow && lit >= 1e-3) {
    float lo = max(best_t - best_w, 20.0 * epsilon), hi = min(best_t + best_w, end);
    const float golden = 0.618034;
    float x1 = hi - golden * (hi - lo), x2 = lo + golden * (hi - lo), f1 = 0.0, f2 = 0.0;
    bool at_x1 = true;
#if DFM_DISPLACEMENT_MAPS > 0
    g_displace_bound = 0.0;
#endif
    for (int r = 0; r < kRefineEvaluations; ++r) {
      float probe = at_x1 ? x1 : x2;
      float v = k * dfm_scene_distance(p + dir * probe) * inv_lipschitz / probe;
      lit = min(lit, v);
      if (at_x1) f1 = v; else f2 = v;
      if (r == 0) {
        at_x1 = false;
      } else if (f1 < f2) {
        hi = x2; x2 = x1; f2 = f1; x1 = hi - golden * (hi - lo); at_x1 = true;
      } else {
        lo = x1; x1 = x2; f1 = f2; x2 = lo + golden * (hi - lo); at_x1 = false;
      }
    }
  }
#if DFM_DISPLACEMENT_MAPS > 0
  g_displace_bound = 1.0;
#endif
  if (blocked || lit < 1e-3) return 0.0;
  return mode == 2 ? smoothstep(0.0, 1.0, lit) : 1.0;
}

// eq. 4.3: n samples along the normal, each weighted by 1 / 2^i. On the displaced
// distance itself, not its marching bound (g_displace_bound, sdf/materials.glsl).
float ambient_occlusion(vec3 p, vec3 n) {
  float occlusion = 0.0;
  float weight = 0.5;
  int samples = hoisted(u_ao_samples);
  float step = hoisted(u_ao_step), k2 = hoisted(u_ao_k2);
  g_displace_bound = 0.0;
  for (int i = 1; i <= samples; ++i) {
    float s = float(i) * step;
    occlusion += weight * (s - dfm_scene_distance(p + n * (k2 * s)));
    weight *= 0.5;
  }
  g_displace_bound = 1.0;
  return clamp(1.0 - u_ao_k1 * occlusion, 0.0, 1.0);
}

// The work image (Fig. 4.14, §5.3.2): f = steps / max_steps, linear, through black, blue,
// cyan, green, yellow and red at f = 0, 0.2, 0.4, 0.6, 0.8, 1, each channel a ramp between
// neighbouring stops. Written without the display gamma, so a pixel's 8-bit colour maps
// back to its step count exactly (render/work_image.h holds the same map for the CPU).
vec3 work_image_color(int steps) {
  float f = clamp(float(steps) / float(max(u_max_steps, 1)), 0.0, 1.0) * 5.0;
  if (f < 1.0) return vec3(0.0, 0.0, f);
  if (f < 2.0) return vec3(0.0, f - 1.0, 1.0);
  if (f < 3.0) return vec3(0.0, 1.0, 3.0 - f);
  if (f < 4.0) return vec3(f - 3.0, 1.0, 0.0);
  return vec3(1.0, 5.0 - f, 0.0);
}

float window_depth(float z) {
  float n = u_near, f = u_far;
  float ndc = (u_orthographic == 1) ? (2.0 * z - f - n) / (f - n)
                                    : (f + n) / (f - n) + (1.0 / z) * (-2.0 * f * n / (f - n));  // eq. 5.1
  return clamp(0.5 * ndc + 0.5, 0.0, 1.0);
}

// The colour of the hit at p in view mode 0 (shaded) or 2 (shadows and AO), from one
// normal, one AO estimate and one shadow ray per light.
//  - Shaded: the albedo lit by ambient light (times AO) and each light's Blinn-Phong
//    diffuse and specular terms (§4.4.2), shadowed (§4.6).
//  - Shadows and AO (Fig. 5.6e): white surfaces lit only by the shadow and AO terms, no
//    albedo, no diffuse falloff, no specular. Each light contributes its shadow factor
//    weighted by its intensity (a surface facing away from it is in its shadow; a light
//    without shadows lights every surface facing it); a quarter of the light stays where
//    every light is blocked, and eq. 4.3's AO scales the whole. A grey level, linear.
vec3 surface_color(vec3 p, vec3 rd, float leaf) {
  vec3 n = estimate_normal(p, leaf < 0.0 ? 0.0 : dfm_leaf_grid_spacing(int(leaf)));
  float ao = u_ao_samples > 0 ? ambient_occlusion(p, n) : 1.0;
  bool shaded = u_view_mode != 2;
  vec3 albedo = shaded ? dfm_surface_albedo(p, leaf) : vec3(1.0);
  vec4 lighting = dfm_param(DFM_LIGHTING_SLOT);
  vec3 ambient = lighting.rgb;
  float shininess = lighting.a;
  vec3 color = albedo * ambient * ao;
  float lit_sum = 0.0;
  float weight = 0.0;
  vec3 v = -rd;
  vec3 offset_p = p + n * (2.0 * u_epsilon);
  int lights = opaque_count(DFM_LIGHT_COUNT);
  for (int i = 0; i < lights; ++i) {
    int slot = DFM_FIRST_LIGHT_SLOT + DFM_SLOTS_PER_LIGHT * i;
    vec4 pos_intensity = dfm_param(slot);
    vec4 color_shadow = dfm_param(slot + 1);
    float penumbra = dfm_param(slot + 2).x;
    vec3 to_light = pos_intensity.xyz - p;
    float dist = length(to_light);
    vec3 l = to_light / max(dist, 1e-6);
    float diffuse = max(dot(n, l), 0.0);
    int mode = int(color_shadow.w + 0.5);
    float lit = (mode > 0 && diffuse > 0.0) ? shadow_factor(offset_p, l, dist, mode, penumbra) : 1.0;
    // Blinn-Phong (§4.4.2); no specular highlight where any shadow falls (§4.6.1).
    vec3 halfway = normalize(l + v);
    float specular = diffuse > 0.0 ? pow(max(dot(n, halfway), 0.0), shininess) : 0.0;
    specular *= smoothstep(0.95, 1.0, lit);
    vec3 light = color_shadow.rgb * pos_intensity.w;
    color += light * (albedo * diffuse * mix(0.15, 1.0, lit) * mix(0.5, 1.0, ao) * lit +
                      vec3(0.35) * specular);
    float w = max(pos_intensity.w, 0.0);
    lit_sum += w * (diffuse > 0.0 ? lit : 0.0);
    weight += w;
  }
  if (shaded) return color;
  float shadow = weight > 0.0 ? lit_sum / weight : 1.0;
  return vec3(ao * mix(0.25, 1.0, shadow));
}

void main() {
  dfm_prepare();  // generated: readies the scene function's parameter access
  g_inv_lipschitz = dfm_param(DFM_MARCH_SLOT).y;
  vec2 ndc = (2.0 * gl_FragCoord.xy) / u_resolution - 1.0;
  float aspect = u_resolution.x / u_resolution.y;
  vec3 ro, rd;
  float t_start;
  if (u_orthographic == 1) {
    float half_h = 0.5 * u_ortho_height;
    ro = u_eye + u_right * (ndc.x * aspect * half_h) + u_up * (ndc.y * half_h);
    rd = u_forward;
    t_start = u_near;
  } else {
    ro = u_eye;
    rd = normalize(u_forward + u_right * (ndc.x * aspect * u_tan_half_fov) +
                   u_up * (ndc.y * u_tan_half_fov));
    t_start = u_near / dot(rd, u_forward);  // start on the near plane
  }
  int steps;
  float hit_distance;
  vec2 hit = trace(ro, rd, t_start, steps, hit_distance);
  vec3 p = ro + rd * hit.x;
  // A ray that starts inside a solid (an orthographic view of the ground from the side,
  // or a near plane inside an object) shows the cut: the albedo under ambient and a flat
  // key light, since its normal, occlusion and shadows would all say "buried" and paint
  // it black.
  bool cut = steps == 1 && hit_distance < -hoisted(u_epsilon);
  // Shaded first, the background after, so that it is not held through the shading's loops.
  vec3 color = vec3(0.0);
  if (hit.y >= 0.0 && u_view_mode != 1) {
    if (cut) {
      vec3 albedo = u_view_mode == 2 ? vec3(1.0) : dfm_surface_albedo(p, hit.y);
      color = albedo * (dfm_param(DFM_LIGHTING_SLOT).rgb + vec3(0.45));
    } else {
      color = surface_color(p, rd, hit.y);
    }
  }
  vec3 background = dfm_background(rd);
  // The shadows-and-AO view is grey throughout: its background is the gradient's luminance.
  if (u_view_mode == 2) background = vec3(dot(background, vec3(0.2126, 0.7152, 0.0722)));
  if (hit.y < 0.0) {
    o_color = vec4(pow(background, vec3(1.0 / 2.2)), 1.0);
    if (u_view_mode == 1) o_color = vec4(work_image_color(steps), 1.0);  // misses too
    o_id = 0u;
    gl_FragDepth = 1.0;
    return;
  }
  o_id = dfm_leaf_id(hit.y);
  gl_FragDepth = window_depth(dot(p - u_eye, u_forward));
  if (u_view_mode == 1) {
    o_color = vec4(work_image_color(steps), 1.0);
    return;
  }
  // Distance haze toward the background hides the ground plane's aliasing at the horizon.
  float haze = 1.0 - exp(-0.00012 * hit.x * hit.x);
  color = mix(color, background, haze);
  o_color = vec4(pow(clamp(color, 0.0, 1.0), vec3(1.0 / 2.2)), 1.0);
}
