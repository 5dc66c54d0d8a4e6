dfm_add_test(sdf_glsl_test SOURCES glsl_test.cpp LIBS dfm_sdf LABELS pure)
