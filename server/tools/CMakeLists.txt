add_executable(dfm-render dfm_render.cpp)
target_link_libraries(dfm-render PRIVATE dfm_render dfm_scene dfm_warnings)
