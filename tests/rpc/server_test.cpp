// Integration tests against a real dfm-server process: real gRPC over loopback, real GL
// (llvmpipe here, a GPU where there is one), real JPEG/PNG encoding.
#include <grpcpp/generic/generic_stub.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstring>

#include <glm/glm.hpp>

#include "render/image_io.h"
#include "rpc/server_process.h"
#include "scene/demo_scene.h"
#include "scene/manipulator.h"
#include "rpc_test_util.h"

namespace dfm::rpc {
namespace {

using namespace test_util;
using namespace std::chrono_literals;

constexpr uint32_t kMove = 4;  // the rigid transform of one_sphere_scene
constexpr uint32_t kBall = 5;

render::Image decode(const v1::Frame& f) {
  render::Image img;
  auto take = [&img](scene::Result<render::Image> read) {
    EXPECT_TRUE(read.ok()) << (read.ok() ? "" : read.status().message());
    if (read.ok()) img = std::move(read.value());
  };
  if (f.encoding() == v1::ENCODING_PNG) {
    const std::string path = std::string(DFM_TEST_OUTPUT_DIR) + "/decode_tmp.png";
    FILE* out = std::fopen(path.c_str(), "wb");
    std::fwrite(f.data().data(), 1, f.data().size(), out);
    std::fclose(out);
    take(render::read_image_rgb(path));
  } else if (f.encoding() == v1::ENCODING_JPEG) {
    std::vector<uint8_t> bytes(f.data().begin(), f.data().end());
    take(render::decode_jpeg(bytes));
  } else {
    img.width = int(f.width());
    img.height = int(f.height());
    img.channels = 3;
    img.pixels.assign(f.data().begin(), f.data().end());
  }
  return img;
}

// Pixels of a and b (same size) that differ by more than `tol` in any channel, within a
// column range.
int changed_pixels(const render::Image& a, const render::Image& b, int x0, int x1, int tol = 24) {
  int n = 0;
  for (int y = 0; y < a.height; ++y) {
    for (int x = x0; x < x1; ++x) {
      const size_t i = (size_t(y) * size_t(a.width) + size_t(x)) * 3;
      for (int c = 0; c < 3; ++c) {
        if (std::abs(int(a.pixels[i + size_t(c)]) - int(b.pixels[i + size_t(c)])) > tol) {
          ++n;
          break;
        }
      }
    }
  }
  return n;
}

std::string without_next_id(std::string s) {
  const size_t at = s.find("\"next_id\"");
  return at == std::string::npos ? s : s.erase(at, s.find('\n', at) - at);
}

class ServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    server_ = start_server();
    ASSERT_TRUE(server_);
    a_ = connect(server_->address());
    b_ = connect(server_->address());
    load(*a_, one_sphere_scene(-1.5f));
  }
  std::unique_ptr<ServerProcess> server_;
  std::unique_ptr<Stub> a_, b_;
};

// Two viewers on one scene: A moves the ball; B receives a frame of the new revision whose
// pixels changed where the ball left and where it arrived, and B's event stream reports
// the edit.
TEST_F(ServerTest, EditByOneClientReachesTheOtherViewerAndEventStream) {
  const v1::ViewerState va = open_viewer(*a_, 160, 120);
  const v1::ViewerState vb = open_viewer(*b_, 160, 120, v1::ENCODING_PNG);
  auto frames_a = read_frames(*a_, va.viewer_id());
  auto frames_b = read_frames(*b_, vb.viewer_id());
  auto events_b = read_events(*b_);
  auto first = frames_b->wait_for([](const v1::Frame&) { return true; });
  ASSERT_TRUE(first);
  ASSERT_TRUE(events_b->wait_for([](const v1::SceneEvent& e) { return e.kind() == v1::SceneEvent::SNAPSHOT; }));

  const uint64_t rev = set_translation(*a_, kMove, 1.5f, 0.8f, 0.0f, va.viewer_id());
  auto moved = frames_b->wait_for([rev](const v1::Frame& f) { return f.scene_revision() == rev; });
  ASSERT_TRUE(moved) << "viewer B never received a frame of revision " << rev;
  EXPECT_GT(moved->sequence(), first->sequence());
  EXPECT_EQ(moved->width(), 160u);
  EXPECT_FALSE(moved->reduced());  // B did not interact
  const render::Image before = decode(*first), after = decode(*moved);
  ASSERT_EQ(before.width, 160);
  ASSERT_EQ(after.width, 160);
  // The ball moved from x = -1.5 (left half) to x = +1.5 (right half): many pixels change
  // on both sides; the middle columns between the two positions barely change.
  EXPECT_GT(changed_pixels(before, after, 0, 70), 150);
  EXPECT_GT(changed_pixels(before, after, 90, 160), 150);
  EXPECT_LT(changed_pixels(before, after, 78, 82), 20);

  auto event = events_b->wait_for([rev](const v1::SceneEvent& e) {
    return e.kind() == v1::SceneEvent::PARAMS_CHANGED && e.revision() == rev;
  });
  ASSERT_TRUE(event);
  ASSERT_EQ(event->nodes_size(), 1);
  EXPECT_EQ(event->nodes(0).id(), kMove);
  EXPECT_EQ(event->origin_viewer(), va.viewer_id());
  EXPECT_FLOAT_EQ(event->nodes(0).params(0).value(0), 1.5f);
  // A sees its own edit too.
  EXPECT_TRUE(frames_a->wait_for([rev](const v1::Frame& f) { return f.scene_revision() == rev; }));
}

v1::ViewerState update_camera(Stub& stub, uint32_t viewer, const v1::Camera& camera) {
  grpc::ClientContext ctx;
  v1::UpdateViewerRequest req;
  req.set_viewer_id(viewer);
  req.set_set_cameras(true);
  *req.add_cameras() = camera;
  v1::ViewerState s;
  const grpc::Status st = stub.UpdateViewer(&ctx, req, &s);
  EXPECT_TRUE(st.ok()) << st.error_message();
  return s;
}

// Render on demand: an unchanged viewer gets no frame after its first, however busy the
// render thread is with others. Frame.sequence counts every frame rendered for a viewer,
// delivered or not, so the frame of A's next change numbering 2 proves none came between.
TEST_F(ServerTest, IdleSceneSendsNoFrames) {
  const v1::ViewerState va = open_viewer(*a_, 96, 72);
  auto frames = read_frames(*a_, va.viewer_id());
  auto first = frames->wait_for([](const v1::Frame&) { return true; });
  ASSERT_TRUE(first);
  // Work for the render thread that changes nothing A sees: another viewer's frames as
  // its camera moves, a one-off render, picks.
  const v1::ViewerState vb = open_viewer(*b_, 96, 72);
  auto frames_b = read_frames(*b_, vb.viewer_id());
  ASSERT_TRUE(frames_b->wait_for([](const v1::Frame&) { return true; }));
  v1::Camera cam = vb.cameras(0);
  for (int i = 0; i < 3; ++i) {
    cam.mutable_eye()->set_x(cam.eye().x() + 0.5f);
    const uint64_t rev = update_camera(*b_, vb.viewer_id(), cam).state_revision();
    ASSERT_TRUE(frames_b->wait_for([rev](const v1::Frame& f) { return f.state_revision() == rev; }));
    grpc::ClientContext ctx;
    v1::PickRequest pick;
    pick.set_viewer_id(vb.viewer_id());
    pick.set_x(48);
    pick.set_y(36);
    v1::PickResponse picked;
    ASSERT_TRUE(b_->Pick(&ctx, pick, &picked).ok());
  }
  {
    grpc::ClientContext ctx;
    v1::RenderImageRequest req;
    req.set_width(32);
    req.set_height(24);
    v1::Frame image;
    ASSERT_TRUE(b_->RenderImage(&ctx, req, &image).ok());
  }
  EXPECT_EQ(frames->count(), 1u);
  // Now A changes: its next frame is the second ever rendered for it.
  v1::Camera cam_a = va.cameras(0);
  cam_a.mutable_eye()->set_y(cam_a.eye().y() + 0.5f);
  const uint64_t rev = update_camera(*a_, va.viewer_id(), cam_a).state_revision();
  auto second = frames->wait_for([rev](const v1::Frame& f) { return f.state_revision() == rev; });
  ASSERT_TRUE(second);
  EXPECT_EQ(second->sequence(), first->sequence() + 1) << "frames were rendered for an unchanged viewer";
  EXPECT_EQ(frames->count(), 2u);
}

// §5.4.2: parameter edits upload numbers; only topology edits compile a new program.
TEST_F(ServerTest, ParameterEditsNeverRecompileTopologyEditsDo) {
  const v1::ViewerState v = open_viewer(*a_, 96, 72);
  auto frames = read_frames(*a_, v.viewer_id());
  ASSERT_TRUE(frames->wait_for([](const v1::Frame&) { return true; }));
  const uint64_t generation = info(*a_).program_generation();
  for (int i = 0; i < 5; ++i) {
    const uint64_t rev = set_translation(*a_, kMove, -1.0f + 0.4f * float(i), 0.8f, 0.0f);
    ASSERT_TRUE(frames->wait_for([rev](const v1::Frame& f) { return f.scene_revision() == rev; }));
  }
  EXPECT_EQ(info(*a_).program_generation(), generation);

  grpc::ClientContext ctx;
  v1::AddNodeRequest add;
  add.set_kind_name("box");
  add.set_index(-1);
  v1::AddNodeResponse added;
  ASSERT_TRUE(a_->AddNode(&ctx, add, &added).ok());
  const uint64_t rev = added.revision();
  auto f = frames->wait_for([rev](const v1::Frame& f) { return f.scene_revision() == rev; });
  ASSERT_TRUE(f);
  EXPECT_TRUE(f->program_error().empty());
  EXPECT_EQ(info(*a_).program_generation(), generation + 1);
}

// A consumer that stopped reading, next to one that reads: the reader gets a frame of
// every edit while the stalled one holds its single unacknowledged frame, and once it
// reads again it gets the newest revision, not a backlog (newest-frame-wins mailbox, so
// memory stays bounded; bench/slow_consumer_bench prints the frame rates and memory figures).
TEST_F(ServerTest, StalledConsumerDoesNotHoldUpOthers) {
  const v1::ViewerState fast = open_viewer(*a_, 160, 120);
  const v1::ViewerState slow = open_viewer(*b_, 160, 120);
  auto fast_frames = read_frames(*a_, fast.viewer_id());
  auto slow_frames = read_frames(*b_, slow.viewer_id(), 1, /*held=*/true);
  ASSERT_TRUE(fast_frames->wait_for([](const v1::Frame&) { return true; }));
  ASSERT_TRUE(slow_frames->wait_for([](const v1::Frame&) { return true; }));
  constexpr int kEdits = 12;
  uint64_t rev = 0;
  for (int i = 0; i < kEdits; ++i) {
    rev = set_translation(*a_, kMove, -1.5f + 0.2f * float(i), 0.8f, 0.0f);
    ASSERT_TRUE(fast_frames->wait_for([rev](const v1::Frame& f) { return f.scene_revision() == rev; }))
        << "the reading viewer got no frame of edit " << i << " beside a stalled one";
  }
  slow_frames->release();
  auto newest = slow_frames->wait_for([rev](const v1::Frame& f) { return f.scene_revision() == rev; });
  ASSERT_TRUE(newest) << "the stalled viewer never caught up with revision " << rev;
  // Its first frame, at most one rendered while it stalled, then the newest.
  EXPECT_LE(slow_frames->count(), 3u) << "a backlog of frames was kept for the stalled viewer";
}

// A client killed mid-stream: the server goes on serving the others, and its viewer and
// stream counts return to what they were.
TEST_F(ServerTest, KilledClientReleasesItsViewer) {
  const v1::ViewerState v = open_viewer(*a_, 96, 72);
  auto frames = read_frames(*a_, v.viewer_id());
  ASSERT_TRUE(frames->wait_for([](const v1::Frame&) { return true; }));
  ASSERT_TRUE(eventually([&] { return info(*a_).frame_stream_count() == 1; }));

  int out[2];
  ASSERT_EQ(pipe(out), 0);
  const pid_t pid = fork();
  if (pid == 0) {
    dup2(out[1], STDOUT_FILENO);
    close(out[0]);
    execl(DFM_TEST_VIEWER_BINARY, DFM_TEST_VIEWER_BINARY, server_->address().c_str(), nullptr);
    _exit(127);
  }
  close(out[1]);
  char buf[128] = {0};
  ASSERT_GT(read(out[0], buf, sizeof buf - 1), 0) << "dfm-test-viewer printed nothing";
  close(out[0]);
  EXPECT_NE(std::strstr(buf, "streaming"), nullptr) << buf;
  EXPECT_EQ(info(*a_).viewer_count(), 2u);
  EXPECT_EQ(info(*a_).frame_stream_count(), 2u);

  kill(pid, SIGKILL);
  waitpid(pid, nullptr, 0);
  EXPECT_TRUE(eventually([&] { return info(*a_).viewer_count() == 1; }))
      << "viewer count stayed at " << info(*a_).viewer_count();
  EXPECT_EQ(info(*a_).frame_stream_count(), 1u);
  // The surviving viewer still gets frames.
  const uint64_t rev = set_translation(*b_, kMove, 0.5f, 0.8f, 0.0f);
  EXPECT_TRUE(frames->wait_for([rev](const v1::Frame& f) { return f.scene_revision() == rev; }));
}

// Undo and redo across two clients restore the exact scene (serialized forms equal).
TEST_F(ServerTest, UndoRedoAcrossClientsRestoreTheExactScene) {
  const std::string s0 = save(*a_);
  {
    grpc::ClientContext ctx;
    v1::AddNodeRequest add;
    add.set_kind_name("torus");
    add.set_index(-1);
    add.set_name("Ring");
    v1::AddNodeResponse r;
    ASSERT_TRUE(a_->AddNode(&ctx, add, &r).ok());
  }
  set_translation(*a_, kMove, 0.25f, 1.0f, -0.5f);
  const std::string s2 = save(*a_);
  ASSERT_NE(s0, s2);

  for (int i = 0; i < 2; ++i) {  // B undoes both of A's edits
    grpc::ClientContext ctx;
    v1::UndoResponse r;
    ASSERT_TRUE(b_->Undo(&ctx, v1::UndoRequest(), &r).ok());
    EXPECT_FALSE(r.label().empty());
  }
  // Equal but for next_id: undo never hands the undone nodes' ids out again.
  EXPECT_EQ(without_next_id(save(*b_)), without_next_id(s0));
  for (int i = 0; i < 2; ++i) {  // A redoes them
    grpc::ClientContext ctx;
    v1::UndoResponse r;
    ASSERT_TRUE(a_->Redo(&ctx, v1::RedoRequest(), &r).ok());
  }
  EXPECT_EQ(save(*a_), s2);
  grpc::ClientContext ctx;
  v1::UndoResponse r;
  const grpc::Status st = a_->Redo(&ctx, v1::RedoRequest(), &r);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
}

// A drag (begin, many interactive edits, end) is one undo step, and the dragging viewer
// gets reduced frames that refine to full size once input stops.
TEST_F(ServerTest, DragIsOneUndoStepAndRefinesAfterwards) {
  const v1::ViewerState v = open_viewer(*a_, 160, 120);
  auto frames = read_frames(*a_, v.viewer_id());
  ASSERT_TRUE(frames->wait_for([](const v1::Frame&) { return true; }));
  const std::string before = save(*a_);
  {
    grpc::ClientContext ctx;
    v1::BeginGroupRequest req;
    req.set_label("Translate Ball");
    req.mutable_origin()->set_viewer_id(v.viewer_id());
    v1::GroupResponse r;
    ASSERT_TRUE(a_->BeginGroup(&ctx, req, &r).ok());
  }
  // Drag until a reduced frame arrives (under load the render thread may take a while;
  // every interactive edit extends the interaction).
  uint64_t rev = 0;
  std::optional<v1::Frame> reduced;
  for (int i = 0; i < 400 && !reduced; ++i) {
    rev = set_translation(*a_, kMove, -1.5f + 0.005f * float(i), 0.8f, 0.0f, v.viewer_id(), true);
    reduced = frames->wait_for([](const v1::Frame& f) { return f.reduced(); }, 20ms);
  }
  ASSERT_TRUE(reduced) << "no reduced frame while dragging";
  EXPECT_EQ(reduced->width(), 80u);
  EXPECT_EQ(reduced->full_width(), 160u);
  {
    grpc::ClientContext ctx;
    v1::EndGroupRequest req;
    v1::GroupResponse r;
    ASSERT_TRUE(a_->EndGroup(&ctx, req, &r).ok());
  }
  auto refined = frames->wait_for(
      [rev](const v1::Frame& f) { return f.scene_revision() == rev && !f.reduced(); });
  ASSERT_TRUE(refined) << "no full-size frame after the drag";
  EXPECT_EQ(refined->width(), 160u);

  grpc::ClientContext ctx;
  v1::UndoResponse r;
  ASSERT_TRUE(b_->Undo(&ctx, v1::UndoRequest(), &r).ok());
  EXPECT_EQ(r.label(), "Translate Ball");
  EXPECT_EQ(save(*a_), before);  // parameter edits only: next_id unchanged too
}

// Picking through a viewer: the ball under the centre of its cell, nothing in the sky,
// in a quad layout (cell 0 is the main perspective camera).
TEST_F(ServerTest, PickInQuadLayout) {
  load(*a_, one_sphere_scene(0.0f));
  const v1::ViewerState v = open_viewer(*a_, 320, 240, v1::ENCODING_JPEG, v1::LAYOUT_QUAD);
  ASSERT_EQ(v.cameras_size(), 4);
  auto pick = [&](uint32_t x, uint32_t y, bool select = false) {
    grpc::ClientContext ctx;
    v1::PickRequest req;
    req.set_viewer_id(v.viewer_id());
    req.set_x(x);
    req.set_y(y);
    req.set_select(select);
    v1::PickResponse r;
    const grpc::Status st = a_->Pick(&ctx, req, &r);
    EXPECT_TRUE(st.ok()) << st.error_message();
    return r;
  };
  // Demo camera: eye (0, 2, 8), target (0, 0.5, 0); the ball centre (0, 0.8, 0) projects a
  // little above the cell's centre.
  const v1::PickResponse hit = pick(80, 55, true);
  EXPECT_EQ(hit.node_id(), kBall);
  EXPECT_EQ(hit.camera_index(), 0u);
  EXPECT_NEAR(glm::length(glm::vec3(hit.position().x(), hit.position().y() - 0.8f, hit.position().z())),
              0.8f, 0.05f) << "the hit point is not on the ball's surface";
  EXPECT_EQ(pick(80, 2).node_id(), 0u);  // sky
  const v1::PickResponse top = pick(240, 180);  // Top camera, looking down at the ball
  EXPECT_EQ(top.camera_index(), 3u);
  EXPECT_EQ(top.node_id(), kBall);
  grpc::ClientContext ctx;
  v1::GetViewerRequest req;
  req.set_viewer_id(v.viewer_id());
  v1::ViewerState state;
  ASSERT_TRUE(a_->GetViewer(&ctx, req, &state).ok());
  EXPECT_EQ(state.selected(), kBall);  // select = true made it the selection
  EXPECT_FLOAT_EQ(state.split_x(), 0.5f);

  // Cell sizes are adjustable: with the left column at 0.75 of the width, x = 200 (the
  // Front cell at 0.5) lies in the main perspective cell.
  v1::UpdateViewerRequest up;
  up.set_viewer_id(v.viewer_id());
  up.set_set_split(true);
  up.set_split_x(0.75f);
  up.set_split_y(0.5f);
  {
    grpc::ClientContext c;
    v1::ViewerState s;
    ASSERT_TRUE(a_->UpdateViewer(&c, up, &s).ok());
    EXPECT_FLOAT_EQ(s.split_x(), 0.75f);
  }
  EXPECT_EQ(pick(200, 60).camera_index(), 0u);
  EXPECT_EQ(pick(250, 60).camera_index(), 1u);
  up.set_split_x(0.95f);
  grpc::ClientContext c;
  v1::ViewerState s;
  EXPECT_EQ(a_->UpdateViewer(&c, up, &s).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
}

glm::vec2 project_px(const scene::Camera& camera, glm::vec3 p, int width, int height) {
  const glm::vec4 clip = scene::projection_matrix(camera, float(width) / float(height)) *
                         scene::view_matrix(camera) * glm::vec4(p, 1.0f);
  const glm::vec2 ndc = glm::vec2(clip) / clip.w;
  return {(ndc.x * 0.5f + 0.5f) * float(width) - 0.5f, (0.5f - ndc.y * 0.5f) * float(height) - 0.5f};
}

v1::ManipulateResponse manipulate(Stub& stub, uint32_t viewer, v1::ManipulateRequest::Phase phase,
                                  glm::vec2 px, v1::ManipulatorHandle handle = v1::HANDLE_NONE) {
  grpc::ClientContext ctx;
  v1::ManipulateRequest req;
  req.set_viewer_id(viewer);
  req.set_phase(phase);
  req.set_x(px.x);
  req.set_y(px.y);
  req.set_handle(handle);
  v1::ManipulateResponse r;
  const grpc::Status st = stub.Manipulate(&ctx, req, &r);
  EXPECT_TRUE(st.ok()) << st.error_message();
  return r;
}

void update(Stub& stub, v1::UpdateViewerRequest req) {
  grpc::ClientContext ctx;
  v1::ViewerState s;
  const grpc::Status st = stub.UpdateViewer(&ctx, req, &s);
  ASSERT_TRUE(st.ok()) << st.error_message();
}

// §5.7 through the server: grabbing the x arrow and dragging it one unit along its screen
// line moves the node by one unit along x, as one undo step; a click off the handles is
// not a drag.
TEST_F(ServerTest, TranslateDragMovesAlongTheArrow) {
  constexpr int W = 320, H = 240;
  const v1::ViewerState v = open_viewer(*a_, W, H);
  v1::UpdateViewerRequest up;
  up.set_viewer_id(v.viewer_id());
  up.set_set_mode(true);
  up.set_mode(v1::MODE_TRANSLATE);
  up.set_set_selected(true);
  up.set_selected(kBall);
  update(*a_, up);
  const std::string before = save(*a_);
  const scene::Camera cam = scene::demo_camera();  // the viewer's Main Perspective
  const glm::vec3 center(-1.5f, 0.8f, 0.0f);
  const float size = scene::manipulator_size(cam, center, H);
  const glm::vec2 grab = project_px(cam, center + glm::vec3(0.6f * size, 0, 0), W, H);
  EXPECT_EQ(manipulate(*a_, v.viewer_id(), v1::ManipulateRequest::HOVER, grab).handle(),
            v1::HANDLE_TRANSLATE_X);
  EXPECT_EQ(manipulate(*a_, v.viewer_id(), v1::ManipulateRequest::BEGIN, {5, 5}).handle(),
            v1::HANDLE_NONE);  // the sky: a pick, not a drag
  const v1::ManipulateResponse begun = manipulate(*a_, v.viewer_id(), v1::ManipulateRequest::BEGIN, grab);
  ASSERT_EQ(begun.handle(), v1::HANDLE_TRANSLATE_X);
  EXPECT_EQ(begun.node_id(), kMove);  // the transform above the ball, no new one
  EXPECT_NEAR(begun.center().x(), -1.5f, 1e-4f);
  v1::ManipulateResponse dragged;
  for (int i = 1; i <= 10; ++i) {
    const glm::vec2 px = project_px(cam, center + glm::vec3(0.6f * size + 0.1f * float(i), 0, 0), W, H);
    dragged = manipulate(*a_, v.viewer_id(), v1::ManipulateRequest::DRAG, px);
  }
  EXPECT_NEAR(dragged.translation().x(), -0.5f, 0.03f);  // moved by one unit along x
  EXPECT_NEAR(dragged.translation().y(), 0.8f, 1e-5f);
  EXPECT_NEAR(dragged.translation().z(), 0.0f, 1e-5f);
  manipulate(*a_, v.viewer_id(), v1::ManipulateRequest::END, grab);
  grpc::ClientContext ctx;
  v1::UndoResponse r;
  ASSERT_TRUE(b_->Undo(&ctx, v1::UndoRequest(), &r).ok());
  EXPECT_EQ(r.label(), "Translate Ball");
  EXPECT_EQ(save(*a_), before);  // ten drag steps, one undo
}

// Scaling an object that has no scale node inserts one (inside the drag's undo step); the
// uniform handle scales by the ratio of screen distances from the centre.
TEST_F(ServerTest, UniformScaleDragInsertsAScaleNode) {
  constexpr int W = 320, H = 240;
  grpc::ClientContext ctx;
  v1::AddNodeRequest add;
  add.set_kind_name("box");
  add.set_index(-1);
  v1::AddNodeResponse box;
  ASSERT_TRUE(a_->AddNode(&ctx, add, &box).ok());
  const std::string before = save(*a_);
  const v1::ViewerState v = open_viewer(*a_, W, H);
  v1::UpdateViewerRequest up;
  up.set_viewer_id(v.viewer_id());
  up.set_set_mode(true);
  up.set_mode(v1::MODE_SCALE);
  up.set_set_selected(true);
  up.set_selected(box.id());
  update(*a_, up);
  const scene::Camera cam = scene::demo_camera();
  const glm::vec2 c = project_px(cam, glm::vec3(0.0f), W, H);
  const glm::vec2 grab = c + glm::vec2(20, 0);
  const v1::ManipulateResponse begun =
      manipulate(*a_, v.viewer_id(), v1::ManipulateRequest::BEGIN, grab, v1::HANDLE_SCALE_UNIFORM);
  ASSERT_EQ(begun.handle(), v1::HANDLE_SCALE_UNIFORM);
  EXPECT_NE(begun.node_id(), box.id());
  const v1::ManipulateResponse dragged =
      manipulate(*a_, v.viewer_id(), v1::ManipulateRequest::DRAG, c + glm::vec2(50, 0));
  EXPECT_NEAR(dragged.factor(), 2.5f, 0.1f);
  EXPECT_NEAR(dragged.scale().x(), 2.5f, 0.1f);
  EXPECT_NEAR(dragged.scale().y(), dragged.scale().x(), 1e-5f);
  manipulate(*a_, v.viewer_id(), v1::ManipulateRequest::END, c);
  {
    grpc::ClientContext g;
    v1::GetNodeRequest req;
    req.set_id(box.id());
    v1::Node n;
    ASSERT_TRUE(a_->GetNode(&g, req, &n).ok());
    EXPECT_EQ(n.parent(), begun.node_id());  // the box now sits in the new scale node
  }
  grpc::ClientContext u;
  v1::UndoResponse r;
  ASSERT_TRUE(a_->Undo(&u, v1::UndoRequest(), &r).ok());
  EXPECT_EQ(without_next_id(save(*a_)), without_next_id(before));  // insertion and drag, one step
}

// Bad input gets a clear error and changes nothing.
TEST_F(ServerTest, BadInputIsRefusedAndChangesNothing) {
  const std::string s0 = save(*a_);
  const uint64_t rev0 = info(*a_).scene_revision();
  {
    grpc::ClientContext ctx;
    v1::LoadSceneRequest req;
    req.set_content("{\"format\": \"dfm-scene\", \"version\": 1, \"root\": ");
    v1::EditResponse r;
    const grpc::Status st = a_->LoadScene(&ctx, req, &r);
    EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_FALSE(st.error_message().empty());
  }
  {
    grpc::ClientContext ctx;
    v1::LoadSceneRequest req;
    req.set_content(std::string(17u << 20, ' '));  // over the 16 MiB message limit
    v1::EditResponse r;
    EXPECT_EQ(a_->LoadScene(&ctx, req, &r).error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  }
  {
    grpc::ClientContext ctx;
    v1::SetParamsRequest req;
    req.set_id(kBall);
    v1::Param* p = req.add_params();
    p->set_name("radius");
    p->add_value(-2.0f);
    v1::EditResponse r;
    const grpc::Status st = a_->SetParams(&ctx, req, &r);
    EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_NE(st.error_message().find("radius"), std::string::npos) << st.error_message();
  }
  {
    grpc::ClientContext ctx;
    v1::DeleteNodeRequest req;
    req.set_id(999);
    v1::EditResponse r;
    EXPECT_EQ(a_->DeleteNode(&ctx, req, &r).error_code(), grpc::StatusCode::NOT_FOUND);
  }
  {
    grpc::ClientContext ctx;
    v1::AddNodeRequest req;
    req.set_kind_name("teapot");
    v1::AddNodeResponse r;
    const grpc::Status st = a_->AddNode(&ctx, req, &r);
    EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_NE(st.error_message().find("teapot"), std::string::npos);
  }
  {
    grpc::ClientContext ctx;
    v1::DistanceRequest req;
    req.add_points(1.0f);
    req.add_points(2.0f);
    v1::DistanceResponse r;
    EXPECT_EQ(a_->QueryDistance(&ctx, req, &r).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  }
  {
    grpc::ClientContext ctx;
    v1::RenderImageRequest req;
    req.set_width(0);
    req.set_height(10);
    v1::Frame r;
    EXPECT_EQ(a_->RenderImage(&ctx, req, &r).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  }
  {
    grpc::ClientContext ctx;
    v1::OpenViewerRequest req;
    req.set_layout(v1::LAYOUT_QUAD);
    req.add_cameras()->mutable_eye()->set_z(5);  // one camera for four cells
    v1::ViewerState r;
    EXPECT_EQ(a_->OpenViewer(&ctx, req, &r).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  }
  {
    // A second frame stream on one viewer takes over (the first ends, the viewer stays);
    // a stream on no viewer is NOT_FOUND.
    const v1::ViewerState v = open_viewer(*a_, 64, 48);
    auto first = read_frames(*a_, v.viewer_id(), 0);
    ASSERT_TRUE(first->wait_for([](const v1::Frame&) { return true; }));
    auto second = read_frames(*b_, v.viewer_id());
    ASSERT_TRUE(first->wait_done()) << "the first stream did not end";
    EXPECT_TRUE(first->status().ok()) << first->status().error_message();
    ASSERT_TRUE(second->wait_for([](const v1::Frame& f) { return f.sequence() > 1; }))
        << "the new stream got no frame, or the sequence started over";
    EXPECT_EQ(info(*a_).frame_stream_count(), 1u);
    auto none = read_frames(*b_, 12345);
    ASSERT_TRUE(none->wait_done());
    EXPECT_EQ(none->status().error_code(), grpc::StatusCode::NOT_FOUND);
  }
  EXPECT_EQ(save(*a_), s0);
  EXPECT_EQ(info(*a_).scene_revision(), rev0);
}

// The CPU distance query is the reference: a sphere of radius 0.8 at (-1.5, 0.8, 0).
TEST_F(ServerTest, DistanceQueryMatchesTheScene) {
  grpc::ClientContext ctx;
  v1::DistanceRequest req;
  for (float v : {-1.5f, 3.8f, 0.0f, /**/ -1.5f, 0.8f, 0.0f, /**/ 3.0f, 5.0f, 0.0f}) req.add_points(v);
  v1::DistanceResponse r;
  ASSERT_TRUE(a_->QueryDistance(&ctx, req, &r).ok());
  ASSERT_EQ(r.distances_size(), 3);
  EXPECT_NEAR(r.distances(0), 2.2f, 1e-4f);   // 3 above the centre, minus the radius
  EXPECT_NEAR(r.distances(1), -0.8f, 1e-4f);  // at the centre
  EXPECT_NEAR(r.distances(2), 5.0f, 1e-4f);   // nearest is the ground plane
  EXPECT_EQ(r.node_ids(0), kBall);
  EXPECT_EQ(r.node_ids(2), 7u);
}

// The packed form (points_f32) answers the same distances in distances_f32, node ids only
// when asked; a byte count that is not whole points is refused and changes nothing.
TEST_F(ServerTest, PackedDistanceQueryMatchesTheRepeatedForm) {
  const std::vector<float> coords = {-1.5f, 3.8f, 0.0f, /**/ -1.5f, 0.8f, 0.0f, /**/ 3.0f, 5.0f, 0.0f};
  std::string bytes(coords.size() * 4, '\0');
  for (size_t i = 0; i < coords.size(); ++i) {
    uint32_t w;
    std::memcpy(&w, &coords[i], 4);
    for (int b = 0; b < 4; ++b) bytes[4 * i + size_t(b)] = char((w >> (8 * b)) & 0xffu);
  }
  auto query = [&](bool ids, v1::DistanceResponse* r) {
    grpc::ClientContext ctx;
    v1::DistanceRequest req;
    req.set_points_f32(bytes);
    req.set_want_node_ids(ids);
    return a_->QueryDistance(&ctx, req, r);
  };
  auto le_word = [](const std::string& s, size_t i) {
    uint32_t w = 0;
    for (int b = 0; b < 4; ++b) w |= uint32_t(uint8_t(s[4 * i + size_t(b)])) << (8 * b);
    return w;
  };
  auto le_float = [&](const std::string& s, size_t i) {
    const uint32_t w = le_word(s, i);
    float f;
    std::memcpy(&f, &w, 4);
    return f;
  };
  v1::DistanceResponse plain, with_ids;
  ASSERT_TRUE(query(false, &plain).ok());
  ASSERT_TRUE(query(true, &with_ids).ok());
  ASSERT_EQ(plain.distances_f32().size(), 12u);
  EXPECT_TRUE(plain.node_ids_u32().empty());
  EXPECT_EQ(plain.distances_size(), 0);
  EXPECT_EQ(plain.node_ids_size(), 0);
  EXPECT_NEAR(le_float(plain.distances_f32(), 0), 2.2f, 1e-4f);
  EXPECT_NEAR(le_float(plain.distances_f32(), 1), -0.8f, 1e-4f);
  EXPECT_NEAR(le_float(plain.distances_f32(), 2), 5.0f, 1e-4f);
  EXPECT_EQ(with_ids.distances_f32(), plain.distances_f32());
  ASSERT_EQ(with_ids.node_ids_u32().size(), 12u);
  EXPECT_EQ(le_word(with_ids.node_ids_u32(), 0), kBall);
  EXPECT_EQ(le_word(with_ids.node_ids_u32(), 2), 7u);

  const uint64_t rev = info(*a_).scene_revision();
  bytes.pop_back();  // 35 bytes
  v1::DistanceResponse refused;
  const grpc::Status st = query(false, &refused);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(st.error_message().find("35 bytes, not a multiple of 12"), std::string::npos)
      << st.error_message();
  EXPECT_EQ(info(*a_).scene_revision(), rev);
}

// GetServerInfo's memory fields describe this scene and this process.
TEST_F(ServerTest, ServerInfoReportsMemory) {
  const v1::ServerInfo before = info(*a_);
  EXPECT_EQ(before.node_count(), 7u);  // one_sphere_scene: root, field, lighting, 4 more
  EXPECT_GE(before.max_nodes(), before.node_count());
  EXPECT_GT(before.param_slots(), 0u);
  EXPECT_GT(before.program_bytes(), 0u);
  EXPECT_GT(before.process_rss_bytes(), 4u << 20);
  EXPECT_GE(before.process_peak_rss_bytes(), before.process_rss_bytes());
  if (before.max_param_slots()) {
    EXPECT_LE(before.param_slots(), before.max_param_slots());
  }
  {
    grpc::ClientContext ctx;
    v1::AddNodeRequest req;
    req.set_kind_name("sphere");
    v1::AddNodeResponse r;
    ASSERT_TRUE(a_->AddNode(&ctx, req, &r).ok());
  }
  const v1::ServerInfo after = info(*b_);
  EXPECT_EQ(after.node_count(), 8u);
  EXPECT_GT(after.param_slots(), before.param_slots());
  EXPECT_GT(after.program_bytes(), before.program_bytes());
}

TEST_F(ServerTest, IdleViewerWithoutStreamExpires) {
  auto server = start_server({"--viewer-timeout", "1"});
  ASSERT_TRUE(server);
  auto c = connect(server->address());
  open_viewer(*c, 64, 48);
  EXPECT_EQ(info(*c).viewer_count(), 1u);
  EXPECT_TRUE(eventually([&] { return info(*c).viewer_count() == 0; }));
}

// gRPC health checking and reflection are served (generic calls: no generated stubs).
// §5.3.2: each layout cell has its own view mode (a uniform: switching never recompiles),
// and 2x2 supersampling keeps picks exact. A dual layout with one camera in both cells:
// shaded left, the work image right.
TEST_F(ServerTest, ViewModesPerCellNeverRecompile) {
  load(*a_, one_sphere_scene(0.0f));
  const v1::ViewerState v = open_viewer(*a_, 320, 120, v1::ENCODING_PNG, v1::LAYOUT_DUAL);
  auto frames = read_frames(*a_, v.viewer_id());
  ASSERT_TRUE(frames->wait_for([](const v1::Frame&) { return true; }));
  const uint64_t generation = info(*a_).program_generation();
  auto state_of = [&](const v1::UpdateViewerRequest& req) {
    grpc::ClientContext ctx;
    v1::ViewerState s;
    const grpc::Status st = a_->UpdateViewer(&ctx, req, &s);
    EXPECT_TRUE(st.ok()) << st.error_message();
    return s;
  };
  v1::UpdateViewerRequest req;
  req.set_viewer_id(v.viewer_id());
  req.set_set_cameras(true);
  *req.add_cameras() = v.cameras(0);
  *req.add_cameras() = v.cameras(0);
  req.set_set_overlays(true);
  req.mutable_overlays()->set_hide_grid(true);
  req.mutable_overlays()->set_hide_axes(true);
  req.mutable_overlays()->set_hide_manipulators(true);
  req.set_set_view_modes(true);
  req.add_view_modes(v1::VIEW_SHADED);
  req.add_view_modes(v1::VIEW_WORK_IMAGE);
  const v1::ViewerState work = state_of(req);
  ASSERT_EQ(work.view_modes_size(), 2);
  EXPECT_EQ(work.view_modes(1), v1::VIEW_WORK_IMAGE);
  const uint64_t rev = work.state_revision();
  auto f = frames->wait_for([rev](const v1::Frame& f) { return f.state_revision() == rev; });
  ASSERT_TRUE(f);
  render::Image img = decode(*f);
  ASSERT_EQ(img.width, 320);
  // A work-image pixel has one channel at 0 and, past the first fifth, one at 255
  // (work_image.h); the shaded sky and ball never do.
  auto on_map = [&](int x, int y) {
    const uint8_t* p = &img.pixels[(size_t(y) * size_t(img.width) + size_t(x)) * 3];
    const uint8_t lo = std::min({p[0], p[1], p[2]}), hi = std::max({p[0], p[1], p[2]});
    return lo <= 1 && (hi >= 254 || (p[0] <= 1 && p[1] <= 1));
  };
  int left_on = 0, right_on = 0, right_n = 0, left_n = 0;
  for (int y = 0; y < 120; ++y) {
    for (int x = 0; x < 158; ++x) left_on += on_map(x, y), ++left_n;
    for (int x = 162; x < 320; ++x) right_on += on_map(x, y), ++right_n;
  }
  EXPECT_EQ(right_on, right_n) << "the work image cell has pixels off the map";
  EXPECT_LT(left_on, left_n / 20) << "the shaded cell looks like a work image";
  EXPECT_EQ(info(*a_).program_generation(), generation);

  // One entry sets every cell: both grey in the shadows-and-AO view.
  v1::UpdateViewerRequest ao;
  ao.set_viewer_id(v.viewer_id());
  ao.set_set_view_modes(true);
  ao.add_view_modes(v1::VIEW_SHADOWS_AO);
  const uint64_t ao_rev = state_of(ao).state_revision();
  f = frames->wait_for([ao_rev](const v1::Frame& f) { return f.state_revision() == ao_rev; });
  ASSERT_TRUE(f);
  img = decode(*f);
  int coloured = 0;
  for (size_t i = 0; i + 2 < img.pixels.size(); i += 3) {
    coloured += img.pixels[i] != img.pixels[i + 1] || img.pixels[i] != img.pixels[i + 2];
  }
  EXPECT_EQ(coloured, 0);
  EXPECT_EQ(info(*a_).program_generation(), generation);

  // Supersampling: picks across the ball's edge name the ball or what lies around it,
  // never a blend of ids.
  v1::UpdateViewerRequest ss;
  ss.set_viewer_id(v.viewer_id());
  ss.set_set_quality(true);
  ss.mutable_quality()->set_encoding(v1::ENCODING_PNG);
  ss.mutable_quality()->set_supersample(2);
  const v1::ViewerState sst = state_of(ss);
  EXPECT_EQ(sst.quality().supersample(), 2);
  int ball = 0;
  for (uint32_t x = 40; x < 120; ++x) {
    grpc::ClientContext ctx;
    v1::PickRequest pick;
    pick.set_viewer_id(v.viewer_id());
    pick.set_x(x);
    pick.set_y(55);
    v1::PickResponse r;
    ASSERT_TRUE(a_->Pick(&ctx, pick, &r).ok());
    EXPECT_TRUE(r.node_id() == 0 || r.node_id() == kBall || r.node_id() == 7u) << r.node_id();
    ball += r.node_id() == kBall;
  }
  EXPECT_GT(ball, 10);
  EXPECT_EQ(info(*a_).program_generation(), generation);

  // Bad values are refused and change nothing.
  v1::UpdateViewerRequest bad;
  bad.set_viewer_id(v.viewer_id());
  bad.set_set_view_modes(true);
  bad.add_view_modes(v1::ViewMode(7));
  {
    grpc::ClientContext ctx;
    v1::ViewerState s;
    EXPECT_EQ(a_->UpdateViewer(&ctx, bad, &s).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  }
  ss.mutable_quality()->set_supersample(3);
  {
    grpc::ClientContext ctx;
    v1::ViewerState s;
    EXPECT_EQ(a_->UpdateViewer(&ctx, ss, &s).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  }
  grpc::ClientContext ctx;
  v1::GetViewerRequest get;
  get.set_viewer_id(v.viewer_id());
  v1::ViewerState now;
  ASSERT_TRUE(a_->GetViewer(&ctx, get, &now).ok());
  ASSERT_EQ(now.view_modes_size(), 1);
  EXPECT_EQ(now.view_modes(0), v1::VIEW_SHADOWS_AO);
  EXPECT_EQ(now.quality().supersample(), 2);
}

TEST_F(ServerTest, HealthAndReflectionServices) {
  auto channel = grpc::CreateChannel(server_->address(), grpc::InsecureChannelCredentials());
  grpc::GenericStub generic(channel);
  grpc::CompletionQueue cq;
  {
    grpc::ClientContext ctx;
    grpc::ByteBuffer request, response;  // HealthCheckRequest{service: ""} is empty
    grpc::Slice empty;
    request = grpc::ByteBuffer(&empty, 1);
    auto call = generic.PrepareUnaryCall(&ctx, "/grpc.health.v1.Health/Check", request, &cq);
    call->StartCall();
    grpc::Status status;
    call->Finish(&response, &status, reinterpret_cast<void*>(1));
    void* tag;
    bool ok;
    ASSERT_TRUE(cq.Next(&tag, &ok));
    ASSERT_TRUE(status.ok()) << status.error_message();
    std::vector<grpc::Slice> slices;
    ASSERT_TRUE(response.Dump(&slices).ok());
    std::string bytes;
    for (auto& s : slices) bytes.append(reinterpret_cast<const char*>(s.begin()), s.size());
    EXPECT_EQ(bytes, std::string("\x08\x01", 2));  // status: SERVING
  }
  {
    grpc::ClientContext ctx;
    auto call = generic.PrepareCall(&ctx, "/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo", &cq);
    void* tag;
    bool ok;
    call->StartCall(reinterpret_cast<void*>(2));
    ASSERT_TRUE(cq.Next(&tag, &ok) && ok);
    grpc::Slice list(std::string("\x3a\x00", 2));  // ServerReflectionRequest{list_services: ""}
    grpc::ByteBuffer request(&list, 1);
    call->Write(request, reinterpret_cast<void*>(3));
    ASSERT_TRUE(cq.Next(&tag, &ok) && ok);
    grpc::ByteBuffer response;
    call->Read(&response, reinterpret_cast<void*>(4));
    ASSERT_TRUE(cq.Next(&tag, &ok) && ok);
    std::vector<grpc::Slice> slices;
    ASSERT_TRUE(response.Dump(&slices).ok());
    std::string bytes;
    for (auto& s : slices) bytes.append(reinterpret_cast<const char*>(s.begin()), s.size());
    EXPECT_NE(bytes.find("dfm.v1.Modeler"), std::string::npos);
    ctx.TryCancel();
    grpc::Status status;
    call->Finish(&status, reinterpret_cast<void*>(5));
    while (cq.Next(&tag, &ok) && tag != reinterpret_cast<void*>(5)) {
    }
  }
  cq.Shutdown();
  void* tag;
  bool ok;
  while (cq.Next(&tag, &ok)) {
  }
}

// Off loopback a token is required: the server refuses to start without one, and calls
// without it (or with a wrong one) are UNAUTHENTICATED.
TEST(ServerTokenTest, TokenRequiredOffLoopback) {
  {
    ServerProcess refused;
    std::string error;
    EXPECT_FALSE(refused.start(DFM_SERVER_BINARY, {"--listen", "0.0.0.0:0"}, &error, 20000));
    EXPECT_NE(error.find("--token"), std::string::npos) << error;
  }
  // Plaintext off loopback needs --insecure as well (TLS is tests/python/test_tls.py's).
  auto server = start_server({"--listen", "0.0.0.0:0", "--token", "s3cret", "--insecure"});
  ASSERT_TRUE(server);
  const std::string port = server->address().substr(server->address().rfind(':') + 1);
  auto stub = connect("127.0.0.1:" + port);
  auto call = [&](const char* token) {
    grpc::ClientContext ctx;
    if (token) ctx.AddMetadata("dfm-token", token);
    v1::Scene scene;
    return stub->GetScene(&ctx, v1::GetSceneRequest(), &scene).error_code();
  };
  EXPECT_EQ(call(nullptr), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(call("wrong"), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(call("s3cret"), grpc::StatusCode::OK);
  // Streams too.
  grpc::ClientContext ctx;
  auto reader = stub->SubscribeScene(&ctx, v1::SubscribeSceneRequest());
  v1::SceneEvent e;
  EXPECT_FALSE(reader->Read(&e));
  EXPECT_EQ(reader->Finish().error_code(), grpc::StatusCode::UNAUTHENTICATED);
}

}  // namespace
}  // namespace dfm::rpc
