# dfm_embed_files(TARGET <name> NAMESPACE <ns> FILES <abs paths...> BASE <dir>)
# Produces a static library whose single source (in the build tree) defines
#   std::string_view <ns>::find(std::string_view relative_path)
# returning the embedded text of each file (empty view when unknown). Generated
# files never land in the source tree.
function(dfm_embed_files)
  cmake_parse_arguments(EMB "" "TARGET;NAMESPACE;BASE" "FILES" ${ARGN})
  set(out_cpp "${CMAKE_CURRENT_BINARY_DIR}/${EMB_TARGET}_embedded.cpp")
  add_custom_command(
    OUTPUT "${out_cpp}"
    COMMAND ${CMAKE_COMMAND} -DOUT=${out_cpp} -DNS=${EMB_NAMESPACE} -DBASE=${EMB_BASE}
            "-DFILES=${EMB_FILES}" -P "${PROJECT_SOURCE_DIR}/cmake/EmbedScript.cmake"
    DEPENDS ${EMB_FILES} "${PROJECT_SOURCE_DIR}/cmake/EmbedScript.cmake"
    COMMENT "Embedding ${EMB_TARGET} sources"
    VERBATIM)
  add_library(${EMB_TARGET} STATIC "${out_cpp}")
  set_target_properties(${EMB_TARGET} PROPERTIES POSITION_INDEPENDENT_CODE ON)
endfunction()
