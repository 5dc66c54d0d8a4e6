# Scene graph, node catalogue, validation, (de)serialization, flattening. No GL, no gRPC.
add_library(dfm_scene STATIC
  assets.cpp
  image_asset.cpp
  catalogue.cpp
  graph.cpp
  serialization.cpp
  camera.cpp
  flatten.cpp
  demo_scene.cpp
  history.cpp
  overlay.cpp
  manipulator.cpp
  distance_slice.cpp)
target_include_directories(dfm_scene PUBLIC "${PROJECT_SOURCE_DIR}/server")
target_link_libraries(dfm_scene PUBLIC dfm_sdf glm::glm PRIVATE dfm_warnings nlohmann_json::nlohmann_json PkgConfig::STB PkgConfig::TURBOJPEG)
# Switches over kinds (op codes, node kinds, forms, rules) have no default: a kind
# added to an enum and forgotten in a switch is a compile error here (issue 17 item 6).
target_compile_options(dfm_scene PRIVATE -Werror=switch -Werror=switch-enum)
