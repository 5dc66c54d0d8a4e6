# Mesh layer (DESIGN.md): CGAL mesh export, mesh -> distance grid import, .df files.
# Pure: no GL, no network. CGAL is header-only and slow to compile, so only the .cpp files
# that need it include it (mesh_io, mesh_quality, mesh_export); no header of this layer
# includes CGAL.
find_package(CGAL 5.5 REQUIRED)
add_library(dfm_mesh STATIC
  mesh_io.cpp
  mesh_query.cpp
  mesh_quality.cpp
  mesh_export.cpp
  dual_contouring.cpp
  mesh_import.cpp
  df_file.cpp)
target_include_directories(dfm_mesh PUBLIC "${PROJECT_SOURCE_DIR}/server")
target_link_libraries(dfm_mesh PUBLIC dfm_scene dfm_sdf glm::glm Threads::Threads
  PRIVATE CGAL::CGAL dfm_warnings)
message(STATUS "  CGAL (dfm_mesh)      : ${CGAL_VERSION}")
