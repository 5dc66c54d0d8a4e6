# GL context backends and the GL function table. Nothing above this layer sees GL headers.
add_library(dfm_gl STATIC
  gl_api.cpp
  gl_context.cpp
  egl_context.cpp
  osmesa_context.cpp)
target_include_directories(dfm_gl PUBLIC "${PROJECT_SOURCE_DIR}/server")
target_link_libraries(dfm_gl PRIVATE dfm_warnings ${CMAKE_DL_LIBS})
if(DFM_BACKEND_EGL)
  target_link_libraries(dfm_gl PUBLIC OpenGL::EGL)
  target_compile_definitions(dfm_gl PUBLIC DFM_HAVE_EGL=1)
endif()
if(DFM_BACKEND_OSMESA)
  target_include_directories(dfm_gl PRIVATE "${OSMESA_INCLUDE_DIR}")
  target_compile_definitions(dfm_gl PUBLIC DFM_HAVE_OSMESA=1)
endif()

# The renderer: programs, render targets, sphere tracing passes, readback, encoding.
add_library(dfm_render STATIC
  renderer.cpp
  view_renderer.cpp
  view_backend.cpp
  null_view_backend.cpp
  grid_textures.cpp
  image_textures.cpp
  image_io.cpp)
target_include_directories(dfm_render PUBLIC "${PROJECT_SOURCE_DIR}/server")
target_link_libraries(dfm_render PUBLIC dfm_gl dfm_codegen PRIVATE dfm_warnings PkgConfig::STB PkgConfig::TURBOJPEG dfm_shader_sources)
