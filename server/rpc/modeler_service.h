// The gRPC service of proto/dfm.proto: a thin adapter (CONVENTIONS.md §6). Each handler
// checks the token, converts the request, calls the scene host, the viewer registry or the
// render engine, and converts the answer; nothing here blocks a gRPC thread on GL or on a
// lock held across callbacks. Streaming reactors own themselves and delete themselves in
// OnDone, releasing what their client held (its viewer, its open group).
//
// One class, its handlers in one file per concern: modeler_service.cpp (catalogue, server
// info), modeler_service_scene.cpp (the scene, edits, history, scene events),
// modeler_service_viewers.cpp (viewers, frame streams, framing), modeler_service_render.cpp
// (one-off renders, picking, manipulators, the shader panel), modeler_service_data.cpp
// (distance queries, slices, images, uploads, meshes). The glue they share (token check,
// reply tail) is modeler_service_call.h.
#pragma once

#include <atomic>
#include <string>

#include "dfm.grpc.pb.h"
#include "rpc/mesh_jobs.h"
#include "rpc/modeler_service_call.h"
#include "rpc/render_engine.h"
#include "rpc/scene_host.h"
#include "rpc/viewer_session.h"
#include "rpc/work_queue.h"

namespace dfm::rpc {

constexpr size_t kMaxMessageBytes = 16u << 20;
constexpr size_t kMaxDistancePoints = 1u << 20;
constexpr const char* kTokenMetadataKey = "dfm-token";

// Rate-limits protobuf's own log lines (one per request that does not parse); the
// service's constructor calls it (modeler_service_scene.cpp).
void limit_protobuf_logs();

class ModelerService final : public v1::Modeler::CallbackService {
 public:
  // An empty token: no authentication (loopback only; dfm_server.cpp enforces that).
  ModelerService(SceneHost& host, ViewerRegistry& viewers, RenderEngine& engine,
                 std::string token);
  ~ModelerService() override;

  using Ctx = grpc::CallbackServerContext;
  using Unary = grpc::ServerUnaryReactor;

  Unary* GetCatalogue(Ctx*, const v1::GetCatalogueRequest*, v1::Catalogue*) override;
  Unary* GetScene(Ctx*, const v1::GetSceneRequest*, v1::Scene*) override;
  Unary* GetNode(Ctx*, const v1::GetNodeRequest*, v1::Node*) override;
  Unary* AddNode(Ctx*, const v1::AddNodeRequest*, v1::AddNodeResponse*) override;
  Unary* DeleteNode(Ctx*, const v1::DeleteNodeRequest*, v1::EditResponse*) override;
  Unary* SetParams(Ctx*, const v1::SetParamsRequest*, v1::EditResponse*) override;
  Unary* RenameNode(Ctx*, const v1::RenameNodeRequest*, v1::EditResponse*) override;
  Unary* MoveNode(Ctx*, const v1::MoveNodeRequest*, v1::EditResponse*) override;
  Unary* SetRenderSettings(Ctx*, const v1::SetRenderSettingsRequest*, v1::EditResponse*) override;
  Unary* Undo(Ctx*, const v1::UndoRequest*, v1::UndoResponse*) override;
  Unary* Redo(Ctx*, const v1::RedoRequest*, v1::UndoResponse*) override;
  Unary* BeginGroup(Ctx*, const v1::BeginGroupRequest*, v1::GroupResponse*) override;
  Unary* EndGroup(Ctx*, const v1::EndGroupRequest*, v1::GroupResponse*) override;
  Unary* SaveScene(Ctx*, const v1::SaveSceneRequest*, v1::SaveSceneResponse*) override;
  Unary* LoadScene(Ctx*, const v1::LoadSceneRequest*, v1::EditResponse*) override;
  grpc::ServerWriteReactor<v1::SceneFileChunk>* SaveSceneStream(Ctx*,
                                                                const v1::SaveSceneRequest*) override;
  grpc::ServerReadReactor<v1::LoadSceneChunk>* LoadSceneStream(Ctx*, v1::EditResponse*) override;
  Unary* ClearScene(Ctx*, const v1::ClearSceneRequest*, v1::EditResponse*) override;
  grpc::ServerWriteReactor<v1::SceneEvent>* SubscribeScene(
      Ctx*, const v1::SubscribeSceneRequest*) override;

  Unary* OpenViewer(Ctx*, const v1::OpenViewerRequest*, v1::ViewerState*) override;
  Unary* CloseViewer(Ctx*, const v1::CloseViewerRequest*, v1::CloseViewerResponse*) override;
  Unary* GetViewer(Ctx*, const v1::GetViewerRequest*, v1::ViewerState*) override;
  Unary* UpdateViewer(Ctx*, const v1::UpdateViewerRequest*, v1::ViewerState*) override;
  grpc::ServerWriteReactor<v1::Frame>* SubscribeFrames(Ctx*,
                                                       const v1::SubscribeFramesRequest*) override;
  Unary* AckFrames(Ctx*, const v1::AckFramesRequest*, v1::AckFramesResponse*) override;
  Unary* RenderImage(Ctx*, const v1::RenderImageRequest*, v1::Frame*) override;
  Unary* Pick(Ctx*, const v1::PickRequest*, v1::PickResponse*) override;
  Unary* Manipulate(Ctx*, const v1::ManipulateRequest*, v1::ManipulateResponse*) override;
  Unary* FrameSelection(Ctx*, const v1::FrameSelectionRequest*, v1::ViewerState*) override;

  Unary* QueryDistance(Ctx*, const v1::DistanceRequest*, v1::DistanceResponse*) override;
  Unary* Slice(Ctx*, const v1::SliceRequest*, v1::SliceResponse*) override;
  Unary* GetServerInfo(Ctx*, const v1::GetServerInfoRequest*, v1::ServerInfo*) override;

  Unary* GetShader(Ctx*, const v1::GetShaderRequest*, v1::ShaderInfo*) override;
  Unary* SetCustomShader(Ctx*, const v1::SetCustomShaderRequest*,
                         v1::SetCustomShaderResponse*) override;
  Unary* RegenerateShader(Ctx*, const v1::RegenerateShaderRequest*, v1::ShaderInfo*) override;

  Unary* AddImage(Ctx*, const v1::AddImageRequest*, v1::AddNodeResponse*) override;
  Unary* GetImage(Ctx*, const v1::GetImageRequest*, v1::ImageData*) override;
  Unary* BeginUpload(Ctx*, const v1::BeginUploadRequest*, v1::BeginUploadResponse*) override;
  Unary* UploadChunk(Ctx*, const v1::UploadChunkRequest*, v1::UploadChunkResponse*) override;
  grpc::ServerReadReactor<v1::UploadStreamRequest>* UploadStream(
      Ctx*, v1::BeginUploadResponse*) override;
  grpc::ServerWriteReactor<v1::JobUpdate>* ImportMesh(Ctx*, const v1::ImportMeshRequest*) override;
  grpc::ServerWriteReactor<v1::JobUpdate>* ExportMesh(Ctx*, const v1::ExportMeshRequest*) override;

  std::atomic<int>& scene_subscribers() { return scene_subscribers_; }

 private:
  // Marks the origin's viewer interacting when the edit is interactive.
  void note_origin(const EditOrigin& origin);
  // The reply to an accepted add (AddNode, AddImage): the revision, the id and the node.
  grpc::Status add_reply(const scene::Result<AddResult>& r, EditOrigin origin,
                         v1::AddNodeResponse* out);

  SceneHost& host_;
  ViewerRegistry& viewers_;
  RenderEngine& engine_;
  TokenCheck auth_;
  WorkQueue compute_{1};  // CPU distance queries (the evaluator itself uses every core)
  std::atomic<int> scene_subscribers_{0};
  // LoadSceneStream calls receiving, and the bytes they hold (GetServerInfo).
  std::atomic<int> file_streams_{0};
  std::atomic<size_t> file_stream_bytes_{0};
  MeshJobs mesh_jobs_{host_};
};

}  // namespace dfm::rpc
