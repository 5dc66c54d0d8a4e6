// Evaluates the generated distance function at points given in a texture, one point per
// fragment: the GPU side of the CPU/GPU agreement tests and of GPU distance queries.
// Requires (from the generator): the parameter block, the library, dfm_scene.

uniform sampler2D u_points;  // RGBA32F; xyz = point

layout(location = 0) out vec4 o_value;  // (distance, leaf index, 0, 1)

void main() {
  dfm_prepare();  // generated: readies the scene function's parameter access
  vec3 p = texelFetch(u_points, ivec2(gl_FragCoord.xy), 0).xyz;
  vec2 hit = dfm_scene(p);
  o_value = vec4(hit.x, hit.y, 0.0, 1.0);
}
