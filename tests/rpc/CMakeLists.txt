# The gRPC layer: SceneHost and conversions (no server process), then integration tests
# against a real dfm-server process on a free loopback port.
dfm_add_test(scene_host_test SOURCES scene_host_test.cpp LIBS dfm_rpc LABELS pure)
dfm_add_test(proto_convert_test SOURCES proto_convert_test.cpp LIBS dfm_rpc LABELS pure)
# The journal's record format, and recovery + replay through SceneHost (no server process).
dfm_add_test(journal_format_test SOURCES journal_format_test.cpp LIBS dfm_rpc dfm_scene LABELS pure)
# The render thread on the null backend: scheduling without GL.
dfm_add_test(render_engine_test SOURCES render_engine_test.cpp LIBS dfm_rpc LABELS pure)

add_executable(dfm-test-viewer test_viewer_client.cpp)
target_link_libraries(dfm-test-viewer PRIVATE dfm_proto gRPC::grpc++ dfm_warnings)

dfm_add_test(server_test SOURCES server_test.cpp
  LIBS dfm_server_process dfm_proto gRPC::grpc++ dfm_render LABELS "gl;integration")
target_compile_definitions(server_test PRIVATE
  DFM_SERVER_BINARY="$<TARGET_FILE:dfm-server>"
  DFM_TEST_VIEWER_BINARY="$<TARGET_FILE:dfm-test-viewer>")
add_dependencies(server_test dfm-server dfm-test-viewer)

dfm_add_test(shader_panel_test SOURCES shader_panel_test.cpp
  LIBS dfm_server_process dfm_proto gRPC::grpc++ LABELS "gl;integration")
target_compile_definitions(shader_panel_test PRIVATE DFM_SERVER_BINARY="$<TARGET_FILE:dfm-server>")
add_dependencies(shader_panel_test dfm-server)

# The service's shared glue (token check on every method, enum refusals, FrameSelection).
dfm_add_test(service_glue_test SOURCES service_glue_test.cpp
  LIBS dfm_server_process dfm_proto gRPC::grpc++ dfm_scene LABELS "gl;integration")
target_compile_definitions(service_glue_test PRIVATE DFM_SERVER_BINARY="$<TARGET_FILE:dfm-server>")
add_dependencies(service_glue_test dfm-server)

# The state directory (journal, snapshots, recovery) against real processes: kill -9,
# damaged files, SIGTERM, --no-state and the per-user default.
dfm_add_test(journal_test SOURCES journal_test.cpp
  LIBS dfm_server_process dfm_proto gRPC::grpc++ dfm_scene LABELS "gl;integration")
target_compile_definitions(journal_test PRIVATE DFM_SERVER_BINARY="$<TARGET_FILE:dfm-server>")
add_dependencies(journal_test dfm-server)

# Fair, cancellable rendering (issue 14 item 2): a 4096x4096 still beside live viewers,
# cancelled and late stills, the step budget.
dfm_add_test(fair_render_test SOURCES fair_render_test.cpp
  LIBS dfm_server_process dfm_proto gRPC::grpc++ LABELS "gl;integration")
target_compile_definitions(fair_render_test PRIVATE DFM_SERVER_BINARY="$<TARGET_FILE:dfm-server>")
add_dependencies(fair_render_test dfm-server)
