dfm_add_test(sdf_glsl_test SOURCES glsl_test.cpp LIBS dfm_sdf LABELS pure)
dfm_add_test(sdf_distance_grid_test SOURCES distance_grid_test.cpp LIBS dfm_sdf LABELS pure)
