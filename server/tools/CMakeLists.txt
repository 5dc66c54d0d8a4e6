add_executable(dfm-render dfm_render.cpp)
target_link_libraries(dfm-render PRIVATE dfm_render dfm_scene dfm_warnings)

add_executable(dfm-server dfm_server.cpp)
target_link_libraries(dfm-server PRIVATE dfm_rpc gRPC::grpc++_reflection dfm_warnings)
