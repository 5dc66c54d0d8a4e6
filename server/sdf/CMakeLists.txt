# Distance-function library (shared GLSL compiled as C++) and the CPU evaluator. GLM only.
add_library(dfm_sdf STATIC ops.cpp evaluator.cpp culling.cpp distance_grid.cpp texture_image.cpp)
target_include_directories(dfm_sdf PUBLIC "${PROJECT_SOURCE_DIR}/server")
target_link_libraries(dfm_sdf PUBLIC glm::glm dfm_sdf_glsl Threads::Threads PRIVATE dfm_warnings)
# GLM's configuration changes the layout and calling convention of glm::vec3 (the swizzle
# union, the SIMD paths), so every translation unit that sees an sdf type must see the
# same one, whatever it includes first (sdf/glsl.h sets these only if glm is not in yet).
target_compile_definitions(dfm_sdf PUBLIC GLM_FORCE_SWIZZLE GLM_FORCE_INTRINSICS)
# Switches over kinds (op codes, node kinds, forms, rules) have no default: a kind
# added to an enum and forgotten in a switch is a compile error here (issue 17 item 6).
target_compile_options(dfm_sdf PRIVATE -Werror=switch -Werror=switch-enum)
