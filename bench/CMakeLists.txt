# Benchmarks print numbers; they are not tests.
add_executable(frame_bench frame_bench.cpp)
target_link_libraries(frame_bench PRIVATE dfm_render dfm_scene dfm_sdf dfm_warnings)
target_compile_definitions(frame_bench PRIVATE
  DFM_BENCH_HANDWRITTEN="${CMAKE_CURRENT_SOURCE_DIR}/handwritten_demo.glsl")
