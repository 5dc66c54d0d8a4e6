add_executable(gl_context_test gl_context_test.cpp)
target_link_libraries(gl_context_test PRIVATE dfm_gl GTest::gtest_main dfm_warnings)
add_test(NAME gl_context_test COMMAND gl_context_test)
set_tests_properties(gl_context_test PROPERTIES LABELS gl)
