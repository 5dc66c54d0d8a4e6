// The service's shared glue against a real dfm-server (modeler_service_call.h): the token
// check guards every method of the service, streaming ones included, before its handler
// runs; enum values off the wire that name nothing are INVALID_ARGUMENT and change
// nothing; FrameSelection frames the selected object (scene::frame_ball, tested on its own
// in tests/scene/camera_test.cpp) in the camera it names.
#include <grpcpp/generic/generic_stub.h>
#include <gtest/gtest.h>

#include <glm/glm.hpp>

#include "rpc_test_util.h"
#include "scene/camera.h"

namespace dfm::rpc {
namespace {

using namespace test_util;

// Calls `method` (a full name, "/dfm.v1.Modeler/GetScene") with `request`'s bytes as its
// one message, through a generic call so that every method, unary or streaming, is
// called the same way; returns its status (reading and dropping any messages).
grpc::Status call_raw(const std::shared_ptr<grpc::Channel>& channel, const std::string& method,
                      const std::string& request, const char* token) {
  grpc::GenericStub generic(channel);
  grpc::CompletionQueue cq;
  grpc::ClientContext ctx;
  if (token) ctx.AddMetadata("dfm-token", token);
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(20));
  auto call = generic.PrepareCall(&ctx, method, &cq);
  void* tag;
  bool ok;
  call->StartCall(reinterpret_cast<void*>(1));
  EXPECT_TRUE(cq.Next(&tag, &ok));
  grpc::Slice slice(request);
  grpc::ByteBuffer message(&slice, 1);
  call->WriteLast(message, grpc::WriteOptions(), reinterpret_cast<void*>(2));
  EXPECT_TRUE(cq.Next(&tag, &ok));
  for (;;) {
    grpc::ByteBuffer response;
    call->Read(&response, reinterpret_cast<void*>(3));
    if (!cq.Next(&tag, &ok) || !ok) break;
  }
  grpc::Status status;
  call->Finish(&status, reinterpret_cast<void*>(4));
  EXPECT_TRUE(cq.Next(&tag, &ok));
  return status;
}

std::shared_ptr<grpc::Channel> channel_to(const ServerProcess& server) {
  return grpc::CreateChannel(server.address(), grpc::InsecureChannelCredentials());
}

TEST(ServiceGlueTest, EveryMethodChecksTheTokenBeforeItsHandlerRuns) {
  auto server = start_server({"--token", "s3cret"});
  ASSERT_TRUE(server);
  auto channel = channel_to(*server);
  const google::protobuf::ServiceDescriptor* service =
      google::protobuf::DescriptorPool::generated_pool()->FindServiceByName(
          v1::Modeler::service_full_name());
  ASSERT_NE(service, nullptr);
  ASSERT_GT(service->method_count(), 30);
  for (int i = 0; i < service->method_count(); ++i) {
    const std::string method =
        "/" + service->full_name() + "/" + service->method(i)->name();
    for (const char* token : {static_cast<const char*>(nullptr), "s3cre", "wrong!"}) {
      const grpc::Status st = call_raw(channel, method, "", token);
      EXPECT_EQ(st.error_code(), grpc::StatusCode::UNAUTHENTICATED)
          << method << " with token " << (token ? token : "(none)") << ": " << st.error_message();
    }
  }
  // A refused edit is not applied; the same edit with the token is.
  auto stub = connect(server->address());
  auto spheres = [&] {
    grpc::ClientContext ctx;
    ctx.AddMetadata("dfm-token", "s3cret");
    v1::Scene scene;
    EXPECT_TRUE(stub->GetScene(&ctx, v1::GetSceneRequest(), &scene).ok());
    int n = 0;
    for (const v1::Node& node : scene.nodes()) n += node.kind_name() == "sphere";
    return n;
  };
  const int before = spheres();
  v1::AddNodeRequest add;
  add.set_kind_name("sphere");
  EXPECT_EQ(call_raw(channel, "/dfm.v1.Modeler/AddNode", add.SerializeAsString(), nullptr)
                .error_code(),
            grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(spheres(), before);
  const grpc::Status added =
      call_raw(channel, "/dfm.v1.Modeler/AddNode", add.SerializeAsString(), "s3cret");
  ASSERT_TRUE(added.ok()) << added.error_message();
  EXPECT_EQ(spheres(), before + 1);
}

class ServiceGlueViewerTest : public testing::Test {
 protected:
  void SetUp() override {
    server_ = start_server();
    ASSERT_TRUE(server_);
    stub_ = connect(server_->address());
    load(*stub_, one_sphere_scene(2.0f));  // the ball (id 5) at (2, 0.8, 0)
    viewer_ = open_viewer(*stub_, 200, 100, v1::ENCODING_PNG, v1::LAYOUT_QUAD);
  }
  grpc::Status update(const v1::UpdateViewerRequest& req, v1::ViewerState* out) {
    grpc::ClientContext ctx;
    return stub_->UpdateViewer(&ctx, req, out);
  }
  v1::ViewerState state() {
    grpc::ClientContext ctx;
    v1::GetViewerRequest req;
    req.set_viewer_id(viewer_.viewer_id());
    v1::ViewerState out;
    EXPECT_TRUE(stub_->GetViewer(&ctx, req, &out).ok());
    return out;
  }
  std::unique_ptr<ServerProcess> server_;
  std::unique_ptr<Stub> stub_;
  v1::ViewerState viewer_;
};

TEST_F(ServiceGlueViewerTest, UnknownEnumValuesAreRefusedAndChangeNothing) {
  const v1::ViewerState before = state();
  auto refused = [&](v1::UpdateViewerRequest req, const std::string& why) {
    req.set_viewer_id(viewer_.viewer_id());
    req.set_set_split(true);  // a valid change in the same request is not applied either
    req.set_split_x(0.3f);
    v1::ViewerState out;
    const grpc::Status st = update(req, &out);
    EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << why;
    EXPECT_NE(st.error_message().find(why), std::string::npos) << st.error_message();
  };
  v1::UpdateViewerRequest req;
  req.set_set_mode(true);
  req.set_mode(v1::ViewerMode(99));
  refused(req, "viewer mode 99");
  req = v1::UpdateViewerRequest();
  req.set_set_view_modes(true);
  req.add_view_modes(v1::VIEW_WORK_IMAGE);
  req.add_view_modes(v1::ViewMode(7));
  refused(req, "view mode 7");
  req = v1::UpdateViewerRequest();
  req.set_set_layout(true);
  req.set_layout(v1::Layout(-3));
  refused(req, "layout -3");
  req = v1::UpdateViewerRequest();
  req.set_set_quality(true);
  req.mutable_quality()->set_encoding(v1::Encoding(12));
  refused(req, "encoding 12");
  const v1::ViewerState after = state();
  EXPECT_EQ(after.state_revision(), before.state_revision());
  EXPECT_EQ(after.SerializeAsString(), before.SerializeAsString());

  grpc::ClientContext ctx;
  v1::OpenViewerRequest open;
  open.add_view_modes(v1::ViewMode(3));
  v1::ViewerState opened;
  EXPECT_EQ(stub_->OpenViewer(&ctx, open, &opened).error_code(), grpc::StatusCode::INVALID_ARGUMENT);

  grpc::ClientContext mctx;
  v1::ManipulateRequest m;
  m.set_viewer_id(viewer_.viewer_id());
  m.set_phase(v1::ManipulateRequest::BEGIN);
  m.set_handle(v1::ManipulatorHandle(42));
  v1::ManipulateResponse mr;
  const grpc::Status ms = stub_->Manipulate(&mctx, m, &mr);
  EXPECT_EQ(ms.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(ms.error_message().find("manipulator handle 42"), std::string::npos) << ms.error_message();

  // Known values go through and come back as sent.
  req = v1::UpdateViewerRequest();
  req.set_viewer_id(viewer_.viewer_id());
  req.set_set_mode(true);
  req.set_mode(v1::MODE_ROTATE);
  req.set_set_view_modes(true);
  req.add_view_modes(v1::VIEW_SHADOWS_AO);
  v1::ViewerState out;
  ASSERT_TRUE(update(req, &out).ok());
  EXPECT_EQ(out.mode(), v1::MODE_ROTATE);
  ASSERT_EQ(out.view_modes_size(), 1);
  EXPECT_EQ(out.view_modes(0), v1::VIEW_SHADOWS_AO);
}

TEST_F(ServiceGlueViewerTest, FrameSelectionLooksAtTheSelectedObjectInTheNamedCamera) {
  auto frame = [&](uint32_t camera, v1::ViewerState* out) {
    grpc::ClientContext ctx;
    v1::FrameSelectionRequest req;
    req.set_viewer_id(viewer_.viewer_id());
    req.set_camera_index(camera);
    return stub_->FrameSelection(&ctx, req, out);
  };
  v1::ViewerState out;
  EXPECT_EQ(frame(0, &out).error_code(), grpc::StatusCode::FAILED_PRECONDITION);  // no selection
  v1::UpdateViewerRequest select;
  select.set_viewer_id(viewer_.viewer_id());
  select.set_set_selected(true);
  select.set_selected(5);
  ASSERT_TRUE(update(select, &out).ok());
  EXPECT_EQ(frame(4, &out).error_code(), grpc::StatusCode::INVALID_ARGUMENT);  // 4 cameras

  const glm::vec3 ball(2.0f, 0.8f, 0.0f);
  for (uint32_t camera : {0u, 1u}) {  // Main Perspective, Front (orthographic)
    const v1::ViewerState before = state();
    ASSERT_TRUE(frame(camera, &out).ok());
    const v1::Camera& c = out.cameras(int(camera));
    const glm::vec3 target(c.target().x(), c.target().y(), c.target().z());
    const glm::vec3 eye(c.eye().x(), c.eye().y(), c.eye().z());
    EXPECT_LT(glm::length(target - ball), 1e-3f) << "camera " << camera;
    // The view direction is kept; only where the camera stands changed.
    const v1::Camera& old = before.cameras(int(camera));
    const glm::vec3 old_dir = glm::normalize(
        glm::vec3(old.target().x() - old.eye().x(), old.target().y() - old.eye().y(),
                  old.target().z() - old.eye().z()));
    EXPECT_GT(glm::dot(glm::normalize(target - eye), old_dir), 0.9999f);
    // The other cameras did not move.
    const int other = camera == 0 ? 1 : 0;
    EXPECT_EQ(out.cameras(other).SerializeAsString(), before.cameras(other).SerializeAsString());
    // The ball (radius 0.8) is inside the framed view of its quad cell (100 x 50).
    scene::Camera sc;
    sc.eye = eye;
    sc.target = target;
    sc.fov_y_degrees = c.fov_y();
    sc.projection = c.projection() == v1::Camera::ORTHOGRAPHIC ? scene::Projection::kOrthographic
                                                               : scene::Projection::kPerspective;
    sc.ortho_height = c.ortho_height();
    const glm::mat4 m = scene::projection_matrix(sc, 2.0f) * scene::view_matrix(sc);
    for (glm::vec3 d : {glm::vec3(1, 0, 0), glm::vec3(-1, 0, 0), glm::vec3(0, 1, 0),
                        glm::vec3(0, -1, 0), glm::vec3(0, 0, 1), glm::vec3(0, 0, -1)}) {
      const glm::vec4 clip = m * glm::vec4(ball + 0.8f * d, 1.0f);
      EXPECT_LT(std::abs(clip.x / clip.w), 1.0f) << "camera " << camera;
      EXPECT_LT(std::abs(clip.y / clip.w), 1.0f) << "camera " << camera;
      EXPECT_GT(clip.w, 0.0f);
    }
  }
}

}  // namespace
}  // namespace dfm::rpc
