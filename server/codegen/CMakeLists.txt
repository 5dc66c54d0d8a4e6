# Scene -> GLSL source and parameter layout. Strings only: no GL headers.
add_library(dfm_codegen STATIC shader_generator.cpp scene_tables.cpp custom_shader.cpp)
target_include_directories(dfm_codegen PUBLIC "${PROJECT_SOURCE_DIR}/server")
target_link_libraries(dfm_codegen PUBLIC dfm_scene PRIVATE dfm_shader_sources dfm_warnings)
# Switches over kinds (op codes, node kinds, forms, rules) have no default: a kind
# added to an enum and forgotten in a switch is a compile error here (issue 17 item 6).
target_compile_options(dfm_codegen PRIVATE -Werror=switch -Werror=switch-enum)
