dfm_add_test(sdf_glsl_test SOURCES glsl_test.cpp LIBS dfm_sdf LABELS pure)
dfm_add_test(sdf_distance_grid_test SOURCES distance_grid_test.cpp LIBS dfm_sdf LABELS pure)
# Culling (issue 17) on scenes built through the graph: links the scene layer, and stb
# for the image asset of its displacement maps.
dfm_add_test(sdf_culling_test SOURCES culling_test.cpp LIBS dfm_scene PkgConfig::STB LABELS pure)
