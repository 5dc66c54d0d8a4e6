dfm_add_test(sdf_library_test SOURCES library_test.cpp LIBS dfm_sdf LABELS pure)
