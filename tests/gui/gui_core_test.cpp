// The GUI's parts without a window: camera control (§5.2.1, §5.3.1), the layout cells and
// letterbox mapping, the scene mirror fed by scene events, the viewer model's cameras and
// the script parser, the file dialog's listing.
#include <GLFW/glfw3.h>
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "camera_math.h"
#include "file_list.h"
#include "scene_mirror.h"
#include "script.h"
#include "viewer_model.h"
#include "viewport.h"

namespace dfm::gui {
namespace {

v1::Camera perspective(glm::vec3 eye, glm::vec3 target) {
  v1::Camera c;
  c.set_name("Main Perspective");
  set_vec3(c.mutable_eye(), eye);
  set_vec3(c.mutable_target(), target);
  set_vec3(c.mutable_up(), glm::vec3(0, 1, 0));
  c.set_fov_y(45.0f);
  return c;
}

v1::Camera front() {
  v1::Camera c;
  c.set_name("Front");
  set_vec3(c.mutable_eye(), glm::vec3(0, 1, 30));
  set_vec3(c.mutable_target(), glm::vec3(0, 1, 0));
  set_vec3(c.mutable_up(), glm::vec3(0, 1, 0));
  c.set_projection(v1::Camera::ORTHOGRAPHIC);
  c.set_ortho_height(8.0f);
  return c;
}

TEST(CameraMath, OrbitKeepsTargetAndDistance) {
  v1::Camera c = perspective({0, 2, 8}, {0, 0.5f, 0});
  const float d0 = glm::length(to_glm(c.eye()) - to_glm(c.target()));
  ASSERT_TRUE(orbit(&c, 120.0f, -40.0f));
  EXPECT_NEAR(glm::length(to_glm(c.eye()) - to_glm(c.target())), d0, 1e-4f);
  EXPECT_EQ(to_glm(c.target()), glm::vec3(0, 0.5f, 0));
  EXPECT_GT(std::fabs(c.eye().x()), 0.5f) << "a horizontal drag turns the eye around y";
}

TEST(CameraMath, OrbitStopsShortOfThePole) {
  v1::Camera c = perspective({0, 2, 8}, {0, 0, 0});
  orbit(&c, 0.0f, 100000.0f);  // far past straight up
  const glm::vec3 dir = glm::normalize(to_glm(c.eye()) - to_glm(c.target()));
  EXPECT_LT(dir.y, std::sin(glm::radians(89.5f)));
  EXPECT_GT(dir.y, std::sin(glm::radians(88.0f)));
  const CameraBasis b = camera_basis(c);
  EXPECT_NEAR(glm::length(b.right), 1.0f, 1e-4f) << "the basis stays defined";
}

TEST(CameraMath, FixedCamerasDoNotOrbitButPanAndZoom) {
  v1::Camera c = front();
  const v1::Camera before = c;
  EXPECT_FALSE(orbit(&c, 50.0f, 50.0f));
  EXPECT_EQ(c.SerializeAsString(), before.SerializeAsString());
  pan(&c, 100.0f, 0.0f, 400);  // 100 px of a 400 px cell with 8 units of height = 2 units
  EXPECT_NEAR(c.target().x(), -2.0f, 1e-4f);
  EXPECT_NEAR(c.eye().x(), -2.0f, 1e-4f);
  EXPECT_NEAR(c.eye().z(), 30.0f, 1e-4f) << "the direction stays";
  zoom(&c, 1.0f);
  EXPECT_NEAR(c.ortho_height(), 8.0f * 0.85f, 1e-4f);
  EXPECT_NEAR(c.eye().z(), 30.0f, 1e-4f);
}

TEST(CameraMath, PanFollowsTheCursorAtTheTargetDepth) {
  v1::Camera c = perspective({0, 0, 10}, {0, 0, 0});
  const float s = world_per_pixel(c, 500);
  EXPECT_NEAR(s, 2.0f * 10.0f * std::tan(glm::radians(22.5f)) / 500.0f, 1e-6f);
  pan(&c, 0.0f, 50.0f, 500);  // dragging down: the camera moves up
  EXPECT_NEAR(c.target().y(), 50.0f * s, 1e-5f);
  EXPECT_NEAR(c.eye().y(), 50.0f * s, 1e-5f);
}

TEST(CameraMath, ZoomMovesTowardTheTargetAndStopsBeforeIt) {
  v1::Camera c = perspective({0, 0, 10}, {0, 0, 0});
  zoom(&c, 1.0f);
  EXPECT_NEAR(c.eye().z(), 8.5f, 1e-4f);
  zoom(&c, -1.0f);
  EXPECT_NEAR(c.eye().z(), 10.0f, 1e-3f);
  zoom(&c, 500.0f);
  EXPECT_NEAR(c.eye().z(), 0.05f, 1e-5f);
}

TEST(Viewport, LayoutRectsSplitLikeTheServer) {
  const std::vector<CellRect> quad = layout_rects(v1::LAYOUT_QUAD, 641, 481);
  ASSERT_EQ(quad.size(), 4u);
  EXPECT_EQ(quad[0].w, 320);
  EXPECT_EQ(quad[1].x, 320);
  EXPECT_EQ(quad[1].w, 321);
  EXPECT_EQ(quad[2].y, 240);
  EXPECT_EQ(quad[3].h, 241);
  EXPECT_EQ(cell_at(quad, {319.5f, 10}), 0);
  EXPECT_EQ(cell_at(quad, {320.0f, 10}), 1);
  EXPECT_EQ(cell_at(quad, {10, 470}), 2);
  EXPECT_EQ(cell_at(quad, {641, 10}), -1);
  EXPECT_EQ(layout_rects(v1::LAYOUT_DUAL, 100, 50).size(), 2u);
  EXPECT_EQ(layout_cell_count(v1::LAYOUT_SINGLE), 1);
}

TEST(Viewport, LetterboxKeepsTheAspectAndMapsBothWays) {
  const Rect view{10, 20, 800, 400};
  const Rect img = letterbox(view, 400, 400);  // square frame in a wide view
  EXPECT_FLOAT_EQ(img.w, 400.0f);
  EXPECT_FLOAT_EQ(img.h, 400.0f);
  EXPECT_FLOAT_EQ(img.x, 210.0f);
  EXPECT_FLOAT_EQ(img.y, 20.0f);
  FrameMapping m{img, 200, 200};  // shown at twice its size
  const glm::vec2 f = m.to_frame({310.0f, 120.0f});
  EXPECT_FLOAT_EQ(f.x, 50.0f);
  EXPECT_FLOAT_EQ(f.y, 50.0f);
  const glm::vec2 back = m.to_window(f);
  EXPECT_FLOAT_EQ(back.x, 310.0f);
  EXPECT_FLOAT_EQ(back.y, 120.0f);
}

v1::Node node(uint32_t id, v1::NodeKind kind, const std::string& name, uint32_t parent,
              std::vector<uint32_t> children) {
  v1::Node n;
  n.set_id(id);
  n.set_kind(kind);
  n.set_name(name);
  n.set_parent(parent);
  for (uint32_t c : children) n.add_children(c);
  return n;
}

TEST(SceneMirror, SnapshotThenIncrementalEvents) {
  SceneMirror m;
  v1::SceneEvent add;
  add.set_kind(v1::SceneEvent::NODE_ADDED);
  add.set_revision(3);
  EXPECT_FALSE(m.apply(add)) << "an edit before the snapshot does not fit";

  v1::SceneEvent snap;
  snap.set_kind(v1::SceneEvent::SNAPSHOT);
  v1::Scene* s = snap.mutable_scene();
  s->set_revision(2);
  *s->add_nodes() = node(1, v1::NODE_KIND_ROOT, "Scene", 0, {2, 3});
  *s->add_nodes() = node(2, v1::NODE_KIND_DISTANCE_FIELD, "Distance Field", 1, {4});
  *s->add_nodes() = node(3, v1::NODE_KIND_LIGHTING, "Lighting", 1, {});
  v1::Node move = node(4, v1::NODE_KIND_RIGID_TRANSFORM, "Move", 2, {5});
  v1::Param* t = move.add_params();
  t->set_name("translation");
  for (float v : {1.0f, 2.0f, 3.0f}) t->add_value(v);
  *s->add_nodes() = move;
  *s->add_nodes() = node(5, v1::NODE_KIND_SPHERE, "Ball", 4, {});
  ASSERT_TRUE(m.apply(snap));
  EXPECT_EQ(m.revision(), 2u);
  EXPECT_TRUE(m.is_ancestor_or_self(2, 5));
  EXPECT_FALSE(m.is_ancestor_or_self(5, 2));
  EXPECT_EQ(describe_selection(m, 5), "Ball  T (1.000, 2.000, 3.000)  [Move]");

  *add.add_nodes() = node(6, v1::NODE_KIND_BOX, "Box 1", 2, {});
  *add.add_nodes() = node(2, v1::NODE_KIND_DISTANCE_FIELD, "Distance Field", 1, {4, 6});
  ASSERT_TRUE(m.apply(add));
  ASSERT_TRUE(m.find(6));
  EXPECT_EQ(m.find(2)->children_size(), 2);
  EXPECT_EQ(m.revision(), 3u);

  v1::SceneEvent del;
  del.set_kind(v1::SceneEvent::NODE_DELETED);
  del.set_revision(4);
  del.add_removed_ids(4);
  del.add_removed_ids(5);
  *del.add_nodes() = node(2, v1::NODE_KIND_DISTANCE_FIELD, "Distance Field", 1, {6});
  ASSERT_TRUE(m.apply(del));
  EXPECT_FALSE(m.find(5));
  EXPECT_FALSE(m.find(4));
  EXPECT_EQ(m.find(2)->children(0), 6u);

  v1::SceneEvent failed;
  failed.set_kind(v1::SceneEvent::COMPILE_FAILED);
  failed.set_revision(5);
  failed.set_message("0:12: syntax error");
  ASSERT_TRUE(m.apply(failed));
  EXPECT_EQ(m.compile_error(), "0:12: syntax error");
  EXPECT_EQ(m.revision(), 4u) << "a failed compile is no scene revision of its own";
}

TEST(SceneMirror, QuaternionEulerRoundTrip) {
  const std::vector<float> q = euler_degrees_to_quat({30.0f, -20.0f, 45.0f});
  const glm::vec3 e = quat_to_euler_degrees(q);
  EXPECT_NEAR(e.x, 30.0f, 1e-3f);
  EXPECT_NEAR(e.y, -20.0f, 1e-3f);
  EXPECT_NEAR(e.z, 45.0f, 1e-3f);
  EXPECT_EQ(quat_to_euler_degrees({0, 0, 0, 1}), glm::vec3(0.0f));
}

TEST(ViewerModel, CellsShareCamerasAndDefaultsStay) {
  ViewerModel m;
  v1::ViewerState s;
  s.set_viewer_id(7);
  *s.add_cameras() = perspective({0, 2, 8}, {0, 0.5f, 0});
  *s.add_cameras() = front();
  *s.add_cameras() = front();
  *s.add_cameras() = front();
  s.set_selected(5);
  m.adopt(s, false);
  EXPECT_EQ(m.viewer_id, 7u);
  EXPECT_EQ(m.selected, 5u);
  EXPECT_EQ(m.cell_cameras().size(), 4u);
  m.active_cell = 1;
  EXPECT_FALSE(m.remove_camera(1)) << "the default cameras stay";
  const int added = m.add_camera();
  EXPECT_EQ(added, 4);
  EXPECT_EQ(m.cameras[4].name(), "Camera 1");
  EXPECT_EQ(m.cameras[4].projection(), v1::Camera::PERSPECTIVE) << "an added camera is free";
  m.cell_camera = {4, 4, 2, 3};  // two cells on one camera (§5.3.2)
  m.cell_camera_ptr(0)->set_fov_y(30.0f);
  EXPECT_EQ(m.cell_cameras()[1].fov_y(), 30.0f);
  EXPECT_TRUE(m.remove_camera(4));
  EXPECT_EQ(m.cell_camera[0], 0) << "cells of a removed camera fall back to the main one";
  EXPECT_EQ(m.cell_camera[1], 0);
}

// §5.3.2: the view mode is a setting of each viewport; the server's list has one entry per
// cell, the last covering the cells after it.
TEST(ViewerModel, AdoptsViewModesPerCellAndQuality) {
  ViewerModel m;
  v1::ViewerState s;
  s.set_viewer_id(3);
  *s.add_cameras() = perspective({0, 2, 8}, {0, 0.5f, 0});
  s.add_view_modes(v1::VIEW_SHADED);
  s.add_view_modes(v1::VIEW_WORK_IMAGE);
  s.mutable_quality()->set_supersample(2);
  m.adopt(s, false);
  EXPECT_EQ(m.cell_view_mode[0], v1::VIEW_SHADED);
  EXPECT_EQ(m.cell_view_mode[1], v1::VIEW_WORK_IMAGE);
  EXPECT_EQ(m.cell_view_mode[3], v1::VIEW_WORK_IMAGE);
  EXPECT_EQ(m.quality.supersample(), 2);
  // A reconnect keeps the client's own choice.
  m.cell_view_mode[0] = v1::VIEW_SHADOWS_AO;
  m.adopt(v1::ViewerState(), true);
  EXPECT_EQ(m.cell_view_mode[0], v1::VIEW_SHADOWS_AO);
  ViewerModel fresh;
  fresh.adopt(v1::ViewerState(), false);
  EXPECT_EQ(fresh.cell_view_mode[2], v1::VIEW_SHADED) << "no list: every cell shaded";
}

TEST(Script, ParsesEveryCommand) {
  ScriptCommand c;
  std::string error;
  ASSERT_TRUE(parse_script_line("drag 10 20.5 30 40 8 right", &c, &error)) << error;
  EXPECT_EQ(c.op, ScriptOp::kDrag);
  ASSERT_EQ(c.numbers.size(), 5u);
  EXPECT_FLOAT_EQ(c.numbers[1], 20.5f);
  EXPECT_EQ(c.button, MouseButton::kRight);
  ASSERT_TRUE(parse_script_line("key ctrl+shift+z", &c, &error)) << error;
  EXPECT_EQ(c.chord.key, GLFW_KEY_Z);
  EXPECT_EQ(c.chord.mods, GLFW_MOD_CONTROL | GLFW_MOD_SHIFT);
  ASSERT_TRUE(parse_script_line("key Delete", &c, &error));
  EXPECT_EQ(c.chord.key, GLFW_KEY_DELETE);
  ASSERT_TRUE(parse_script_line("screenshot /tmp/a b.png", &c, &error) == false);
  ASSERT_TRUE(parse_script_line("  # a comment", &c, &error));
  EXPECT_EQ(c.op, ScriptOp::kNone);
  ASSERT_TRUE(parse_script_line("wait_idle 5000\r", &c, &error));
  EXPECT_EQ(c.op, ScriptOp::kWaitIdle);
  EXPECT_EQ(c.line, "wait_idle 5000");
  EXPECT_FALSE(parse_script_line("click 10", &c, &error));
  EXPECT_FALSE(parse_script_line("click 10 20 sideways", &c, &error));
  EXPECT_FALSE(parse_script_line("drag 0 0 1 1 0", &c, &error));
  EXPECT_FALSE(parse_script_line("key hyper+q", &c, &error));
  ASSERT_TRUE(parse_script_line("ui_drag 710 180 300 320", &c, &error)) << error;
  EXPECT_EQ(c.op, ScriptOp::kUiDrag);
  EXPECT_EQ(c.numbers.size(), 4u);
  ASSERT_TRUE(parse_script_line("ui_drag 710 180 300 320 12", &c, &error)) << error;
  EXPECT_FLOAT_EQ(c.numbers[4], 12.0f);
  EXPECT_FALSE(parse_script_line("ui_drag 710 180 300", &c, &error));
  EXPECT_FALSE(parse_script_line("ui_drag 1 2 3 4 0", &c, &error));
  ASSERT_TRUE(parse_script_line("page materials", &c, &error)) << error;
  EXPECT_EQ(c.op, ScriptOp::kPage);
  EXPECT_FALSE(parse_script_line("page textures", &c, &error));
  EXPECT_FALSE(parse_script_line("teleport 1 2", &c, &error));
  EXPECT_NE(error.find("teleport"), std::string::npos);
}

// The waits a test synchronises on: a word naming what to wait for, then an optional
// timeout in milliseconds.
TEST(Script, ParsesTheWaits) {
  ScriptCommand c;
  std::string error;
  ASSERT_TRUE(parse_script_line("wait_link disconnected", &c, &error)) << error;
  EXPECT_EQ(c.op, ScriptOp::kWaitLink);
  EXPECT_EQ(c.text, "disconnected");
  EXPECT_TRUE(c.numbers.empty());
  ASSERT_TRUE(parse_script_line("wait_link connected 2500", &c, &error)) << error;
  ASSERT_EQ(c.numbers.size(), 1u);
  EXPECT_FLOAT_EQ(c.numbers[0], 2500.0f);
  EXPECT_FALSE(parse_script_line("wait_link up", &c, &error));
  EXPECT_FALSE(parse_script_line("wait_link connected soon", &c, &error));
  EXPECT_FALSE(parse_script_line("wait_link connected 1 2", &c, &error));
  EXPECT_FALSE(parse_script_line("wait_link", &c, &error));

  // A revision past float's 24 bits comes through exactly.
  ASSERT_TRUE(parse_script_line("wait_scene 9007199254740993 1000", &c, &error)) << error;
  EXPECT_EQ(c.op, ScriptOp::kWaitScene);
  EXPECT_EQ(c.revision, 9007199254740993ull);
  EXPECT_FLOAT_EQ(c.numbers.at(0), 1000.0f);
  EXPECT_FALSE(parse_script_line("wait_scene -3", &c, &error));
  EXPECT_FALSE(parse_script_line("wait_scene 12x", &c, &error));
  EXPECT_FALSE(parse_script_line("wait_scene 99999999999999999999999", &c, &error));

  ASSERT_TRUE(parse_script_line("wait_shader custom", &c, &error)) << error;
  EXPECT_EQ(c.op, ScriptOp::kWaitShader);
  EXPECT_FALSE(parse_script_line("wait_shader mine", &c, &error));
  ASSERT_TRUE(parse_script_line("wait_warning 500", &c, &error)) << error;
  EXPECT_EQ(c.op, ScriptOp::kWaitWarning);
  ASSERT_TRUE(parse_script_line("wait_job", &c, &error)) << error;
  EXPECT_EQ(c.op, ScriptOp::kWaitJob);
  EXPECT_FALSE(parse_script_line("wait_job 1 2", &c, &error));
  // Commands with a word take no timeout unless they wait.
  EXPECT_FALSE(parse_script_line("page shader 100", &c, &error));

  for (ScriptOp op : {ScriptOp::kWaitFrame, ScriptOp::kWaitIdle, ScriptOp::kWaitLink, ScriptOp::kWaitScene,
                      ScriptOp::kWaitShader, ScriptOp::kWaitWarning, ScriptOp::kWaitJob})
    EXPECT_TRUE(is_wait(op));
  EXPECT_FALSE(is_wait(ScriptOp::kSleep)) << "a sleep's number is its length, not a timeout";
  EXPECT_FALSE(is_wait(ScriptOp::kPage));
}

TEST(CameraMath, ProjectsAsTheRayMarcherCastsAndMovesInTheViewPlane) {
  const v1::Camera cam = perspective({0, 2, 8}, {0, 1, 0});
  glm::vec2 px;
  // The centre of interest is the middle of the cell (between the two middle pixels).
  ASSERT_TRUE(project_to_cell(cam, {0, 1, 0}, 640, 480, &px));
  EXPECT_NEAR(px.x, 319.5f, 1e-3f);
  EXPECT_NEAR(px.y, 239.5f, 1e-3f);
  // A point moved 30 pixels right and 20 down at the target's depth projects there.
  const glm::vec3 moved = move_in_view_plane(cam, {0, 1, 0}, {30, 20}, 480);
  ASSERT_TRUE(project_to_cell(cam, moved, 640, 480, &px));
  EXPECT_NEAR(px.x, 349.5f, 1e-2f);
  EXPECT_NEAR(px.y, 259.5f, 1e-2f);
  EXPECT_NEAR(glm::length(moved - glm::vec3(0, 1, 0)), world_per_pixel(cam, 480) * std::sqrt(1300.0f), 1e-4f);
  // Behind the eye: not shown.
  EXPECT_FALSE(project_to_cell(cam, {0, 2, 10}, 640, 480, &px));
  // Orthographic: a view height of 6 over 480 pixels.
  v1::Camera ortho = cam;
  ortho.set_projection(v1::Camera::ORTHOGRAPHIC);
  ortho.set_ortho_height(6.0f);
  set_vec3(ortho.mutable_eye(), {0, 1, 20});
  set_vec3(ortho.mutable_target(), {0, 1, 0});
  ASSERT_TRUE(project_to_cell(ortho, {1.5f, 1, -3}, 640, 480, &px));
  EXPECT_NEAR(px.x, 319.5f + 1.5f * 80.0f, 1e-2f);
  EXPECT_NEAR(px.y, 239.5f, 1e-2f);
}

TEST(Script, ParsesTheWidgetCommands) {
  ScriptCommand c;
  std::string error;
  ASSERT_TRUE(parse_script_line("ui_press Connect...", &c, &error)) << error;
  EXPECT_EQ(c.op, ScriptOp::kUiPress);
  EXPECT_EQ(c.text, "Connect...");
  ASSERT_TRUE(parse_script_line("ui_where page:Lighting", &c, &error)) << error;
  EXPECT_EQ(c.op, ScriptOp::kUiWhere);
  EXPECT_EQ(c.text, "page:Lighting");
  // ui_set keeps the rest of the line as written, spaces inside included.
  ASSERT_TRUE(parse_script_line("ui_set file:name  my scene.json ", &c, &error)) << error;
  EXPECT_EQ(c.op, ScriptOp::kUiSet);
  EXPECT_EQ(c.text, "file:name");
  ASSERT_EQ(c.words.size(), 1u);
  EXPECT_EQ(c.words[0], "my scene.json");
  ASSERT_TRUE(parse_script_line("ui_set connect:token", &c, &error)) << error;
  EXPECT_EQ(c.words[0], "");
  EXPECT_FALSE(parse_script_line("ui_set", &c, &error));
  ASSERT_TRUE(parse_script_line("wait_activity idle 5000", &c, &error)) << error;
  EXPECT_EQ(c.op, ScriptOp::kWaitActivity);
  EXPECT_EQ(c.text, "idle");
  EXPECT_TRUE(is_wait(c.op));
  EXPECT_FALSE(parse_script_line("ui_press", &c, &error));
}

// A scratch folder with two folders, two meshes, a scene and a hidden file.
struct ScratchDir {
  std::filesystem::path root;
  ScratchDir() {
    root = std::filesystem::temp_directory_path() / ("dfm_file_list_" + std::to_string(::getpid()));
    std::filesystem::remove_all(root);
    std::filesystem::create_directories(root / "meshes");
    std::filesystem::create_directories(root / "b_folder");
    for (const char* f : {"bunny.OBJ", "cube.off", "scene.json", ".hidden.obj", "notes.txt"})
      std::ofstream(root / f) << "12345";
  }
  ~ScratchDir() { std::filesystem::remove_all(root); }
};

TEST(FileList, FoldersFirstThenMatchingFilesSortedWithoutHiddenOnes) {
  ScratchDir d;
  std::vector<DirEntry> entries;
  std::string error;
  ASSERT_TRUE(list_directory(d.root.string(), {".obj", ".off"}, &entries, &error)) << error;
  ASSERT_EQ(entries.size(), 4u);
  EXPECT_EQ(entries[0].name, "b_folder");
  EXPECT_TRUE(entries[0].directory);
  EXPECT_EQ(entries[1].name, "meshes");
  EXPECT_TRUE(entries[1].directory);
  EXPECT_EQ(entries[2].name, "bunny.OBJ");  // extensions match without regard to case
  EXPECT_FALSE(entries[2].directory);
  EXPECT_EQ(entries[2].size, 5u);
  EXPECT_EQ(entries[3].name, "cube.off");
  // No filter: every file.
  ASSERT_TRUE(list_directory(d.root.string(), {}, &entries, &error));
  EXPECT_EQ(entries.size(), 6u);
  // A folder that is not there: false with the reason, nothing listed.
  EXPECT_FALSE(list_directory((d.root / "missing").string(), {}, &entries, &error));
  EXPECT_TRUE(entries.empty());
  EXPECT_NE(error.find("missing"), std::string::npos);
}

TEST(FileList, PathsForTheDialog) {
  ScratchDir d;
  const std::string root = d.root.lexically_normal().string();
  EXPECT_EQ(starting_directory(root), root);
  EXPECT_EQ(starting_directory((d.root / "cube.off").string()), root);       // a file: its folder
  EXPECT_EQ(starting_directory((d.root / "new.json").string()), root);       // not there yet: its folder
  EXPECT_EQ(starting_directory(""), std::filesystem::current_path().string());
  EXPECT_EQ(parent_directory((d.root / "meshes").string()), root);
  EXPECT_EQ(parent_directory((d.root / "meshes/").string()), root);
  EXPECT_EQ(parent_directory("/"), "/");
  EXPECT_EQ(join_path(root, "cube.off"), (d.root / "cube.off").string());
  EXPECT_TRUE(has_extension("a.PLY", {".ply"}));
  EXPECT_FALSE(has_extension(".ply", {".ply"}));  // a name that is only the extension
  EXPECT_FALSE(has_extension("a.plyx", {".ply"}));
}

}  // namespace
}  // namespace dfm::gui
