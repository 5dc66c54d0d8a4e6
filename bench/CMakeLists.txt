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

# The frame's cost against the scene's size (issue 17), straight-line against templates,
# in process.
add_executable(render_scale_bench render_scale_bench.cpp scale_scene.cpp)
target_link_libraries(render_scale_bench PRIVATE dfm_render dfm_scene dfm_sdf dfm_warnings)

# The same scenes' frame code, generated against variants of it read from files (a lab).
add_executable(frame_lab frame_lab.cpp scale_scene.cpp)
target_link_libraries(frame_lab PRIVATE dfm_render dfm_scene dfm_sdf dfm_warnings)

# Memory and time of edits, undo history and scene files at 10,000 objects (issue 17 item 5).
add_executable(scene_memory_bench scene_memory_bench.cpp)
target_link_libraries(scene_memory_bench PRIVATE dfm_scene dfm_warnings)

# Issue 17's scaling figures (N = 1 ... 10,000 objects): frame, compile, edit-to-frame at a
# second viewer, server RSS, CPU distance queries from C++ and the Python client, printed
# against the issue's targets. Starts a dfm-server per size.
add_executable(scale_bench scale_bench.cpp scale_scene.cpp)
target_link_libraries(scale_bench PRIVATE dfm_server_process dfm_proto gRPC::grpc++ dfm_scene
  dfm_warnings)
target_compile_definitions(scale_bench PRIVATE
  DFM_SERVER_BINARY="$<TARGET_FILE:dfm-server>"
  DFM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  DFM_STUBS_DIR="${PROJECT_BINARY_DIR}/python"
  DFM_SCALE_DISTANCE_PY="${CMAKE_CURRENT_SOURCE_DIR}/scale_distance.py")
add_dependencies(scale_bench dfm-server dfm_python_stubs)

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

# Culling (issue 17): flatten / pack / build_culling / candidate grid times and CPU points/s,
# culled or not.
add_executable(culling_bench culling_bench.cpp)
target_link_libraries(culling_bench PRIVATE dfm_codegen dfm_scene dfm_sdf nlohmann_json::nlohmann_json dfm_warnings)

# A slow consumer beside a fast viewer: the fast one's frame rate alone and beside it, and
# the server's memory while a client lags (behaviour is tested in tests/rpc/server_test).
add_executable(slow_consumer_bench slow_consumer_bench.cpp)
target_link_libraries(slow_consumer_bench PRIVATE dfm_server_process dfm_proto gRPC::grpc++
  dfm_warnings)
target_compile_definitions(slow_consumer_bench PRIVATE DFM_SERVER_BINARY="$<TARGET_FILE:dfm-server>")
add_dependencies(slow_consumer_bench dfm-server)

# Edits per second with and without the journal (issue 14 item 1). Starts its own dfm-server.
add_executable(journal_bench journal_bench.cpp)
target_link_libraries(journal_bench PRIVATE dfm_server_process dfm_proto gRPC::grpc++ dfm_warnings)
target_compile_definitions(journal_bench PRIVATE DFM_SERVER_BINARY="$<TARGET_FILE:dfm-server>")
add_dependencies(journal_bench dfm-server)

# Fair rendering (issue 14 item 2): viewers' frame rate with and without a 4096x4096 still
# beside them, 1x1 render latency, the still's time. Starts its own dfm-server.
add_executable(fair_bench fair_bench.cpp)
target_link_libraries(fair_bench PRIVATE dfm_server_process dfm_proto gRPC::grpc++ dfm_warnings)
target_compile_definitions(fair_bench PRIVATE DFM_SERVER_BINARY="$<TARGET_FILE:dfm-server>")
add_dependencies(fair_bench dfm-server)
