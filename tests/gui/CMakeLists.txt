# dfm-gui: its pure parts (camera math, viewport mapping, scene mirror, script parser) and
# the whole client under Xvfb against a real dfm-server.
dfm_add_test(gui_core_test SOURCES gui_core_test.cpp LIBS dfm_gui_core LABELS pure)

find_program(DFM_XVFB Xvfb PATHS /usr/bin REQUIRED)
dfm_add_test(gui_test SOURCES gui_test.cpp
  LIBS dfm_server_process dfm_scene dfm_mesh dfm_proto gRPC::grpc++ PkgConfig::STB
  LABELS "gl;integration;gui")
target_compile_definitions(gui_test PRIVATE
  DFM_SERVER_BINARY="$<TARGET_FILE:dfm-server>"
  DFM_GUI_BINARY="$<TARGET_FILE:dfm-gui>"
  DFM_XVFB_BINARY="${DFM_XVFB}")
add_dependencies(gui_test dfm-server dfm-gui)
set_tests_properties(gui_test PROPERTIES TIMEOUT 600)
