# dfm-gui: the thin desktop client (DESIGN.md). It depends on proto/ only, never on the
# server's libraries: all scene state lives in dfm-server, the client draws the frames it
# streams and sends commands.
find_package(glfw3 3.3 REQUIRED)
# GL 1.1 entry points (textures, glReadPixels) come from libGL; the ImGui OpenGL3 backend
# loads everything newer itself (through dlopen, hence CMAKE_DL_LIBS).
find_package(OpenGL REQUIRED COMPONENTS OpenGL)
# Debian's libimgui-dev: a static libimgui.a with the GLFW and OpenGL3 backends compiled
# in; its .pc file brings in stb (stb_truetype, stb_rect_pack live in libstb).
pkg_check_modules(IMGUI REQUIRED IMPORTED_TARGET imgui)
list(GET IMGUI_LINK_LIBRARIES 0 _dfm_imgui_library)
# For the dependency summary of the top-level CMakeLists.txt.
set(DFM_IMGUI_VERSION "${IMGUI_VERSION}" PARENT_SCOPE)
set(DFM_IMGUI_LIBRARY "${_dfm_imgui_library}" PARENT_SCOPE)
set(DFM_GLFW_VERSION "${glfw3_VERSION}" PARENT_SCOPE)

# The parts without GL or a window: camera math, viewport mapping, the scene mirror and
# the viewer model and the script parser. Unit-tested on their own (tests/gui/gui_core_test.cpp).
add_library(dfm_gui_core STATIC
  camera_math.cpp
  viewport.cpp
  scene_mirror.cpp
  viewer_model.cpp
  script.cpp
  file_list.cpp)
target_include_directories(dfm_gui_core PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}")
target_link_libraries(dfm_gui_core PUBLIC dfm_proto glm::glm PRIVATE dfm_warnings)

add_executable(dfm-gui
  main.cpp
  app.cpp
  connection.cpp
  frame_decoder.cpp
  commands.cpp
  view_controller.cpp
  panels.cpp
  analysis_pages.cpp
  mesh_page.cpp
  materials_page.cpp
  gui_jobs.cpp
  scene_panel.cpp
  script_runner.cpp
  dialogs.cpp
  file_dialog.cpp
  view_overlays.cpp)
target_link_libraries(dfm-gui PRIVATE
  dfm_gui_core dfm_proto gRPC::grpc++
  PkgConfig::IMGUI glfw OpenGL::GL PkgConfig::TURBOJPEG PkgConfig::STB
  Threads::Threads ${CMAKE_DL_LIBS} dfm_warnings)
# Dear ImGui's headers are not warning-clean under -Wpedantic; they are system headers here.
target_include_directories(dfm-gui SYSTEM PRIVATE ${IMGUI_INCLUDE_DIRS})
