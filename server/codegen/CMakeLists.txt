# Scene -> GLSL source and parameter layout. Strings only: no GL headers.
add_library(dfm_codegen STATIC shader_generator.cpp scene_tables.cpp custom_shader.cpp)
target_include_directories(dfm_codegen PUBLIC "${PROJECT_SOURCE_DIR}/server")
target_link_libraries(dfm_codegen PUBLIC dfm_scene PRIVATE dfm_shader_sources dfm_warnings)
