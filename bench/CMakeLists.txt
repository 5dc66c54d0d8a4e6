# Benchmarks print numbers; they are not tests.
add_executable(frame_bench frame_bench.cpp)
target_link_libraries(frame_bench PRIVATE dfm_render dfm_scene dfm_sdf dfm_warnings)
target_compile_definitions(frame_bench PRIVATE
  DFM_BENCH_HANDWRITTEN="${CMAKE_CURRENT_SOURCE_DIR}/handwritten_demo.glsl")

# End-to-end figures of dfm-server over loopback gRPC: edit-to-frame latency, frames per
# second to several viewers, JPEG encode cost. Starts its own dfm-server.
add_executable(server_bench server_bench.cpp)
target_link_libraries(server_bench PRIVATE dfm_server_process dfm_proto gRPC::grpc++ dfm_render
  dfm_scene dfm_warnings)
target_compile_definitions(server_bench PRIVATE DFM_SERVER_BINARY="$<TARGET_FILE:dfm-server>")
add_dependencies(server_bench dfm-server)

# Mesh export (Delaunay and dual contouring) and mesh import figures (issue "Meshes").
add_executable(mesh_bench mesh_bench.cpp)
target_link_libraries(mesh_bench PRIVATE dfm_mesh dfm_scene dfm_sdf dfm_warnings)
target_compile_definitions(mesh_bench PRIVATE DFM_MESH_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data/meshes")

# The frame code against a minimal hand-written tracer, one scene, one EGL context (issue 17,
# "The frame code"); reference_raymarch is that tracer on its own (adapted from
# ../shared/bench/reference_raymarch.cpp).
if(DFM_BACKEND_EGL)
  add_executable(frame_code_bench frame_code_bench.cpp reference_raymarch.cpp)
  target_compile_definitions(frame_code_bench PRIVATE DFM_REFERENCE_NO_MAIN=1)
  target_link_libraries(frame_code_bench PRIVATE dfm_render dfm_scene OpenGL::EGL dfm_warnings)
  add_executable(reference_raymarch reference_raymarch.cpp)
  target_link_libraries(reference_raymarch PRIVATE OpenGL::EGL dfm_warnings)
endif()
