dfm_add_test(shader_generator_test SOURCES shader_generator_test.cpp LIBS dfm_codegen LABELS pure)
dfm_add_test(custom_shader_test SOURCES custom_shader_test.cpp LIBS dfm_codegen LABELS pure)
# The instruction table (sdf/ops.h) against the embedded GLSL, the generator and the CPU.
dfm_add_test(op_table_test SOURCES op_table_test.cpp LIBS dfm_codegen dfm_shader_sources LABELS pure)
# The candidate grid walked as the shader walks it, against the full field (issue 17).
dfm_add_test(scene_tables_test SOURCES scene_tables_test.cpp LIBS dfm_codegen LABELS pure)
