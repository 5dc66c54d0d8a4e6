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

# Culling (issue 17): flatten / pack / build_culling times and CPU points/s, culled or not.
add_executable(culling_bench culling_bench.cpp)
target_link_libraries(culling_bench PRIVATE dfm_scene dfm_sdf nlohmann_json::nlohmann_json dfm_warnings)
