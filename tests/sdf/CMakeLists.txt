dfm_add_test(sdf_glsl_test SOURCES glsl_test.cpp LIBS dfm_sdf LABELS pure)
dfm_add_test(sdf_distance_grid_test SOURCES distance_grid_test.cpp LIBS dfm_sdf LABELS pure)
# Culling (issue 17) on scenes built through the graph: links the scene layer, stb for the
# image asset of its displacement maps, nlohmann_json to write a 10,000-object scene file.
dfm_add_test(sdf_culling_test SOURCES culling_test.cpp
             LIBS dfm_scene PkgConfig::STB nlohmann_json::nlohmann_json LABELS pure)
