# Distance-function library (shared GLSL compiled as C++) and the CPU evaluator. GLM only.
add_library(dfm_sdf STATIC evaluator.cpp)
target_include_directories(dfm_sdf PUBLIC "${PROJECT_SOURCE_DIR}/server")
target_link_libraries(dfm_sdf PUBLIC glm::glm dfm_sdf_glsl Threads::Threads PRIVATE dfm_warnings)
