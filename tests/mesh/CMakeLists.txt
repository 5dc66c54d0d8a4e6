# Pure tier (CONVENTIONS.md §12): the mesh layer (CGAL, no GL).
# The public test meshes (Stanford bunny, teapot, fandisk, ...) are copied into
# tests/data/meshes, so a clean clone tests with them.
set(DFM_MESH_DATA_DIR "${PROJECT_SOURCE_DIR}/tests/data/meshes" CACHE PATH
    "Folder holding stanford-bunny.obj, teapot.obj, ... for the mesh tests")
set(_dfm_mesh_test_libs dfm_mesh dfm_scene dfm_sdf)
dfm_add_test(mesh_io_test SOURCES mesh_io_test.cpp LIBS ${_dfm_mesh_test_libs} LABELS pure)
dfm_add_test(mesh_query_test SOURCES mesh_query_test.cpp LIBS ${_dfm_mesh_test_libs} LABELS pure)
dfm_add_test(mesh_export_test SOURCES mesh_export_test.cpp LIBS ${_dfm_mesh_test_libs} LABELS pure)
dfm_add_test(mesh_import_test SOURCES mesh_import_test.cpp LIBS ${_dfm_mesh_test_libs} LABELS pure)
dfm_add_test(mesh_df_file_test SOURCES df_file_test.cpp LIBS ${_dfm_mesh_test_libs} LABELS pure)
# CGAL's AABB tree is the reference the distance queries are held against.
find_package(CGAL 5.5 REQUIRED)
target_link_libraries(mesh_query_test PRIVATE CGAL::CGAL)
foreach(t mesh_io_test mesh_query_test mesh_export_test mesh_import_test mesh_df_file_test)
  target_compile_definitions(${t} PRIVATE DFM_MESH_DATA_DIR="${DFM_MESH_DATA_DIR}")
endforeach()
