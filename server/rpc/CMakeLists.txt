# The gRPC layer: proto <-> scene at the boundary, viewer sessions, the render thread and
# frame streams (DESIGN.md "Frames over the wire").
add_library(dfm_rpc STATIC
  scene_host.cpp
  scene_host_journal.cpp
  scene_host_assets.cpp
  uploads.cpp
  journal.cpp
  journal_format.cpp
  journal_replay.cpp
  viewer_session.cpp
  render_engine.cpp
  manipulate.cpp
  proto_convert.cpp
  mesh_jobs.cpp
  modeler_service.cpp
  modeler_service_scene.cpp
  modeler_service_viewers.cpp
  modeler_service_render.cpp
  modeler_service_data.cpp)
target_include_directories(dfm_rpc PUBLIC "${PROJECT_SOURCE_DIR}/server")
target_link_libraries(dfm_rpc PUBLIC dfm_render dfm_mesh dfm_scene dfm_sdf dfm_proto gRPC::grpc++
  PRIVATE dfm_warnings)
target_compile_definitions(dfm_rpc PRIVATE DFM_VERSION="${PROJECT_VERSION}")

# Launching a dfm-server child process (integration tests, bench/, local clients).
add_library(dfm_server_process STATIC server_process.cpp)
target_include_directories(dfm_server_process PUBLIC "${PROJECT_SOURCE_DIR}/server")
target_link_libraries(dfm_server_process PRIVATE dfm_warnings Threads::Threads)
