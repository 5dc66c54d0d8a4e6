# GL tier (CONVENTIONS.md §12): run on Mesa's llvmpipe here, on a GPU where one exists.
dfm_add_test(gl_context_test SOURCES gl_context_test.cpp LIBS dfm_gl LABELS gl)
dfm_add_test(renderer_test SOURCES renderer_test.cpp LIBS dfm_render dfm_scene LABELS gl)
dfm_add_test(gpu_cpu_agreement_test SOURCES gpu_cpu_agreement_test.cpp LIBS dfm_render dfm_scene LABELS gl)
dfm_add_test(golden_image_test SOURCES golden_image_test.cpp LIBS dfm_render dfm_scene LABELS gl)
dfm_add_test(dfm_render_cli_test SOURCES dfm_render_cli_test.cpp LIBS dfm_render dfm_scene LABELS gl)
target_compile_definitions(dfm_render_cli_test PRIVATE DFM_RENDER_BINARY="$<TARGET_FILE:dfm-render>")
add_dependencies(dfm_render_cli_test dfm-render)
dfm_add_test(image_io_test SOURCES image_io_test.cpp LIBS dfm_render LABELS pure)
