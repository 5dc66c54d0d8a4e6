# Hand-written GLSL, embedded into the binary at build time (CONVENTIONS.md §4-5).
set(DFM_SHADER_FILES
  "${CMAKE_CURRENT_SOURCE_DIR}/sdf/primitives.glsl"
  "${CMAKE_CURRENT_SOURCE_DIR}/sdf/transforms.glsl"
  "${CMAKE_CURRENT_SOURCE_DIR}/sdf/operators.glsl"
  "${CMAKE_CURRENT_SOURCE_DIR}/sdf/grid.glsl"
  "${CMAKE_CURRENT_SOURCE_DIR}/sdf/texturing.glsl"
  "${CMAKE_CURRENT_SOURCE_DIR}/sdf/materials.glsl"
  "${CMAKE_CURRENT_SOURCE_DIR}/sdf/surface.glsl"
  "${CMAKE_CURRENT_SOURCE_DIR}/sdf/hull.glsl"
  "${CMAKE_CURRENT_SOURCE_DIR}/sdf/scene_grid.glsl"
  "${CMAKE_CURRENT_SOURCE_DIR}/raymarch.frag"
  "${CMAKE_CURRENT_SOURCE_DIR}/fullscreen.vert"
  "${CMAKE_CURRENT_SOURCE_DIR}/probe.frag"
  "${CMAKE_CURRENT_SOURCE_DIR}/overlay.vert"
  "${CMAKE_CURRENT_SOURCE_DIR}/overlay.frag"
  "${CMAKE_CURRENT_SOURCE_DIR}/outline.frag")
dfm_embed_files(TARGET dfm_shader_sources NAMESPACE dfm::shader_sources
  BASE "${CMAKE_CURRENT_SOURCE_DIR}" FILES ${DFM_SHADER_FILES})

# The distance library is also compiled as C++ by server/sdf (GLSL/C++ common subset).
add_library(dfm_sdf_glsl INTERFACE)
target_include_directories(dfm_sdf_glsl INTERFACE "${CMAKE_CURRENT_SOURCE_DIR}")
