dfm_add_test(shader_generator_test SOURCES shader_generator_test.cpp LIBS dfm_codegen LABELS pure)
dfm_add_test(custom_shader_test SOURCES custom_shader_test.cpp LIBS dfm_codegen LABELS pure)
