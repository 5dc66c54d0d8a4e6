# dfm_add_test(NAME SOURCES ... LIBS ... [LABELS ...]): one GoogleTest binary, one ctest.
function(dfm_add_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest_main dfm_warnings)
  target_include_directories(${name} PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/..")
  target_compile_definitions(${name} PRIVATE
    DFM_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data"
    DFM_TEST_OUTPUT_DIR="${PROJECT_BINARY_DIR}/test_output")
  add_test(NAME ${name} COMMAND ${name})
  if(T_LABELS)
    set_tests_properties(${name} PROPERTIES LABELS "${T_LABELS}")
  endif()
endfunction()

file(MAKE_DIRECTORY "${PROJECT_BINARY_DIR}/test_output")

add_subdirectory(sdf)
add_subdirectory(scene)
add_subdirectory(mesh)
add_subdirectory(codegen)
add_subdirectory(render)
add_subdirectory(rpc)
if(DFM_BUILD_GUI)
  add_subdirectory(gui)
endif()

# The Python client's pytest suite, against a real dfm-server (Debian's interpreter,
# which has python3-grpcio; the stubs come from the build tree).
find_program(DFM_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH REQUIRED)
add_test(NAME python_client_test
  COMMAND "${DFM_PYTHON3}" -m pytest -q -p no:cacheprovider "${PROJECT_SOURCE_DIR}/tests/python")
set_tests_properties(python_client_test PROPERTIES
  LABELS "python;integration"
  ENVIRONMENT "DFM_SERVER=$<TARGET_FILE:dfm-server>;DFM_STUBS_DIR=${PROJECT_BINARY_DIR}/python;PYTHONPATH=${PROJECT_SOURCE_DIR}/python_client")
