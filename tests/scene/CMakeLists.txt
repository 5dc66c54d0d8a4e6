# Pure tier (CONVENTIONS.md §12): the scene layer without GL.
dfm_add_test(scene_catalogue_test SOURCES catalogue_test.cpp LIBS dfm_scene LABELS pure)
dfm_add_test(scene_graph_test SOURCES graph_test.cpp LIBS dfm_scene LABELS pure)
# nlohmann_json: the damaged-file tests edit valid files as JSON.
dfm_add_test(scene_serialization_test SOURCES serialization_test.cpp
             LIBS dfm_scene nlohmann_json::nlohmann_json PkgConfig::STB LABELS pure)
dfm_add_test(scene_flatten_test SOURCES flatten_test.cpp LIBS dfm_scene LABELS pure)
dfm_add_test(scene_graph_fuzz_test SOURCES graph_fuzz_test.cpp LIBS dfm_scene LABELS pure)
dfm_add_test(scene_history_test SOURCES history_test.cpp LIBS dfm_scene LABELS pure)
dfm_add_test(scene_manipulator_test SOURCES manipulator_test.cpp LIBS dfm_scene LABELS pure)
dfm_add_test(scene_distance_slice_test SOURCES distance_slice_test.cpp LIBS dfm_scene LABELS pure)
dfm_add_test(scene_assets_test SOURCES assets_test.cpp LIBS dfm_scene LABELS pure)
dfm_add_test(scene_materials_test SOURCES materials_test.cpp LIBS dfm_scene PkgConfig::STB LABELS pure)
dfm_add_test(scene_camera_test SOURCES camera_test.cpp LIBS dfm_scene LABELS pure)
