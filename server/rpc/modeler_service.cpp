#include "rpc/modeler_service.h"

#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <mutex>
#include <utility>
#include <vector>

#include "rpc/proto_convert.h"
#include "render/image_io.h"
#include "scene/demo_scene.h"
#include "scene/distance_slice.h"
#include "scene/image_asset.h"
#include "scene/manipulator.h"
#include "sdf/evaluator.h"

#ifndef DFM_VERSION
#define DFM_VERSION "0.0.0"
#endif

namespace dfm::rpc {

using scene::Result;
using scene::Status;

namespace {

grpc::Status unauthenticated() {
  return {grpc::StatusCode::UNAUTHENTICATED,
          "this server requires a token: send it as call metadata 'dfm-token'"};
}

grpc::Status invalid(const std::string& message) {
  return {grpc::StatusCode::INVALID_ARGUMENT, message};
}

grpc::ServerUnaryReactor* finish(grpc::CallbackServerContext* ctx, const grpc::Status& status) {
  grpc::ServerUnaryReactor* r = ctx->DefaultReactor();
  r->Finish(status);
  return r;
}

Status check_size(uint32_t width, uint32_t height, const char* what) {
  if (width < 1 || height < 1 || width > uint32_t(kMaxImageSide) ||
      height > uint32_t(kMaxImageSide)) {
    return Status::invalid(std::string(what) + " size " + std::to_string(width) + "x" +
                           std::to_string(height) + " is outside [1, " +
                           std::to_string(kMaxImageSide) + "]");
  }
  return {};
}

// Applies the camera list, checking that the layout has a camera for every cell.
Status set_cameras(ViewerState& s, const google::protobuf::RepeatedPtrField<v1::Camera>& cameras) {
  if (cameras.size() > 16) return Status::invalid("a viewer holds at most 16 cameras");
  std::vector<NamedCamera> out;
  for (const v1::Camera& c : cameras) {
    Result<NamedCamera> cam = from_proto(c);
    if (!cam.ok()) return cam.status();
    out.push_back(cam.value());
  }
  s.cameras = std::move(out);
  return {};
}

struct ProcessMemory {
  uint64_t rss_bytes = 0;       // 0: unknown
  uint64_t peak_rss_bytes = 0;
};

// The server process's resident set now (/proc/self/statm, in pages) and its peak
// (getrusage, KiB on Linux). Linux only, like the rest of the daemon; 0 where unreadable.
ProcessMemory process_memory() {
  ProcessMemory m;
  if (std::FILE* f = std::fopen("/proc/self/statm", "r")) {
    unsigned long long size_pages = 0, resident_pages = 0;
    if (std::fscanf(f, "%llu %llu", &size_pages, &resident_pages) == 2) {
      const long page = sysconf(_SC_PAGESIZE);
      m.rss_bytes = resident_pages * uint64_t(page > 0 ? page : 4096);
    }
    std::fclose(f);
  }
  rusage usage{};
  if (getrusage(RUSAGE_SELF, &usage) == 0) m.peak_rss_bytes = uint64_t(usage.ru_maxrss) * 1024u;
  // The kernel updates its high-water mark lazily: it can lag the resident set just read.
  m.peak_rss_bytes = std::max(m.peak_rss_bytes, m.rss_bytes);
  return m;
}

template <typename T>
uint64_t vector_bytes(const std::vector<T>& v) {
  return uint64_t(v.capacity()) * sizeof(T);
}

// What the flattened scene holds in server memory, besides the grids and images it shares
// with the scene's assets (counted in asset_bytes).
uint64_t flat_scene_bytes(const scene::FlatScene& flat) {
  const sdf::Program& p = flat.program;
  return vector_bytes(p.code) + vector_bytes(p.params) + vector_bytes(p.leaf_pick_ids) +
         vector_bytes(p.object_code) + vector_bytes(p.objects) + vector_bytes(p.object_bounds) +
         vector_bytes(p.unbounded_objects) + vector_bytes(p.bvh) + vector_bytes(p.bvh_objects) +
         vector_bytes(flat.leaves) + vector_bytes(flat.lights) + vector_bytes(flat.materials) +
         vector_bytes(flat.slots) + vector_bytes(flat.blends);
}

Status check_viewer(const ViewerState& s) {
  if (int(s.cameras.size()) < layout_cells(s.layout)) {
    return Status::invalid("the layout shows " + std::to_string(layout_cells(s.layout)) +
                           " cameras but the viewer has " + std::to_string(s.cameras.size()));
  }
  if (s.mode < v1::ViewerMode_MIN || s.mode > v1::ViewerMode_MAX) {
    return Status::invalid("unknown viewer mode " + std::to_string(s.mode));
  }
  return {};
}

// Writes scene events to one subscriber: a snapshot first, then the log from there.
class SceneEventReactor final : public grpc::ServerWriteReactor<v1::SceneEvent> {
 public:
  SceneEventReactor(SceneHost& host, std::atomic<int>& subscribers)
      : host_(host), subscribers_(subscribers) {
    ++subscribers_;
    link_ = std::make_shared<Link>();
    link_->reactor = this;
    host_.add_listener(link_);
    pump();
  }
  void OnWriteDone(bool ok) override {
    std::lock_guard<std::recursive_mutex> lock(mutex_);
    writing_ = false;
    if (!ok) return finish_locked();
    pump_locked();
  }
  void OnCancel() override {
    std::lock_guard<std::recursive_mutex> lock(mutex_);
    finish_locked();
  }
  void OnDone() override {
    {
      std::lock_guard<std::mutex> lock(link_->mutex);
      link_->reactor = nullptr;
    }
    --subscribers_;
    delete this;
  }
  void pump() {
    std::lock_guard<std::recursive_mutex> lock(mutex_);
    pump_locked();
  }

 private:
  struct Link : SceneListener {
    std::mutex mutex;
    SceneEventReactor* reactor = nullptr;
    void scene_changed() override {
      std::lock_guard<std::mutex> lock(mutex);
      if (reactor) reactor->pump();
    }
  };
  void pump_locked() {
    if (writing_ || finished_) return;
    std::vector<SceneEvent> events;
    if (!started_ || !host_.events_after(sequence_, 1, &events)) {
      events = {host_.snapshot_event()};  // first message, or fell out of the log
      started_ = true;
    }
    if (events.empty()) return;
    sequence_ = events.front().sequence;
    message_.Clear();
    to_proto(events.front(), &message_);
    writing_ = true;
    StartWrite(&message_);
  }
  void finish_locked() {
    if (finished_) return;
    finished_ = true;
    Finish(grpc::Status::OK);
  }
  SceneHost& host_;
  std::atomic<int>& subscribers_;
  std::shared_ptr<Link> link_;
  std::recursive_mutex mutex_;
  bool started_ = false;
  bool writing_ = false;
  bool finished_ = false;
  uint64_t sequence_ = 0;
  v1::SceneEvent message_;
};

// Writes the frames of one viewer; the FrameSink decides when (newest wins).
class FrameStreamReactor final : public grpc::ServerWriteReactor<v1::Frame>,
                                 public FrameSink::Writer {
 public:
  FrameStreamReactor(ViewerRegistry& viewers, RenderEngine& engine, uint32_t viewer, bool keep,
                     uint32_t max_unacked)
      : viewers_(viewers), viewer_(viewer), keep_(keep) {
    if (max_unacked > 16) {
      finished_ = true;
      Finish({grpc::StatusCode::INVALID_ARGUMENT, "max_unacked must be in [0, 16]"});
      return;
    }
    Result<std::shared_ptr<FrameSink>> sink =
        viewers_.attach_stream(viewer, [&engine] { engine.wake(); });
    if (!sink.ok()) {
      finished_ = true;
      Finish(to_grpc(sink.status()));
      return;
    }
    sink_ = sink.value();
    sink_->set_window(max_unacked);
    sink_->set_writer(this);
  }
  void write_frame(const v1::Frame* frame) override { StartWrite(frame); }
  // Called with the sink's lock held, by finish() below or by a newer subscription of the
  // same viewer taking over.
  void sink_closed() override {
    if (finished_.exchange(true)) return;
    Finish(grpc::Status::OK);
  }
  void OnWriteDone(bool ok) override {
    if (!ok) return finish();
    sink_->write_done();
  }
  void OnCancel() override { finish(); }
  void OnDone() override {
    if (sink_) viewers_.detach_stream(viewer_, sink_, keep_);
    delete this;
  }

 private:
  void finish() {
    sink_->close();  // no write starts after this; calls sink_closed(), which finishes
    sink_closed();   // (when the sink was already closed by a takeover)
  }
  ViewerRegistry& viewers_;
  uint32_t viewer_;
  bool keep_;
  std::shared_ptr<FrameSink> sink_;
  std::atomic<bool> finished_{false};
};

}  // namespace

ModelerService::ModelerService(SceneHost& host, ViewerRegistry& viewers, RenderEngine& engine,
                               std::string token)
    : host_(host), viewers_(viewers), engine_(engine), token_(std::move(token)) {}

ModelerService::~ModelerService() { compute_.shutdown(); }

bool ModelerService::authorized(Ctx* ctx) const {
  if (token_.empty()) return true;
  const auto& md = ctx->client_metadata();
  auto it = md.find(kTokenMetadataKey);
  if (it == md.end()) return false;
  const std::string given(it->second.data(), it->second.size());
  // Constant-time comparison: the token's prefix must not leak through timing.
  if (given.size() != token_.size()) return false;
  unsigned char diff = 0;
  for (size_t i = 0; i < given.size(); ++i) diff |= uint8_t(given[i]) ^ uint8_t(token_[i]);
  return diff == 0;
}

void ModelerService::note_origin(const EditOrigin& origin) {
  if (origin.interactive && origin.viewer) viewers_.mark_interacting(origin.viewer);
}

#define DFM_REQUIRE_TOKEN(ctx) \
  if (!authorized(ctx)) return finish(ctx, unauthenticated())

ModelerService::Unary* ModelerService::GetCatalogue(Ctx* ctx, const v1::GetCatalogueRequest*,
                                                    v1::Catalogue* out) {
  DFM_REQUIRE_TOKEN(ctx);
  catalogue_to_proto(out);
  return finish(ctx, grpc::Status::OK);
}

ModelerService::Unary* ModelerService::GetScene(Ctx* ctx, const v1::GetSceneRequest*,
                                                v1::Scene* out) {
  DFM_REQUIRE_TOKEN(ctx);
  to_proto(*host_.snapshot(), out);
  out->set_undo_label(host_.undo_label());
  out->set_redo_label(host_.redo_label());
  return finish(ctx, grpc::Status::OK);
}

ModelerService::Unary* ModelerService::GetNode(Ctx* ctx, const v1::GetNodeRequest* req,
                                               v1::Node* out) {
  DFM_REQUIRE_TOKEN(ctx);
  auto snap = host_.snapshot();
  const scene::Node* n = snap->find(req->id());
  if (!n) return finish(ctx, {grpc::StatusCode::NOT_FOUND, "no node with id " + std::to_string(req->id())});
  to_proto(*n, out);
  return finish(ctx, grpc::Status::OK);
}

// The reply to an accepted add (AddNode, AddImage): the revision, the id and the node.
ModelerService::Unary* ModelerService::finish_add(Ctx* ctx, const Result<AddResult>& r, EditOrigin origin,
                                                  v1::AddNodeResponse* out) {
  if (!r.ok()) return finish(ctx, to_grpc(r.status()));
  note_origin(origin);
  out->set_revision(r.value().revision);
  out->set_id(r.value().id);
  to_proto(r.value().node, out->mutable_node());
  return finish(ctx, grpc::Status::OK);
}

ModelerService::Unary* ModelerService::AddNode(Ctx* ctx, const v1::AddNodeRequest* req,
                                               v1::AddNodeResponse* out) {
  DFM_REQUIRE_TOKEN(ctx);
  scene::AddNodeRequest add;
  const scene::KindSpec* spec = nullptr;
  if (req->kind_of_case() == v1::AddNodeRequest::kKindName) {
    spec = scene::find_kind(req->kind_name());
    if (!spec) return finish(ctx, invalid("unknown node kind '" + req->kind_name() + "'"));
  } else if (req->kind_of_case() == v1::AddNodeRequest::kKind) {
    spec = scene::find_kind(scene::NodeKind(uint32_t(req->kind())));
    if (!spec) return finish(ctx, invalid("unknown node kind " + std::to_string(int(req->kind()))));
  } else {
    return finish(ctx, invalid("AddNode needs a kind or a kind_name"));
  }
  add.kind = spec->kind;
  add.parent = req->parent();
  add.index = req->index();
  add.name = req->name();
  add.params = from_proto(req->params());
  add.adopt.assign(req->adopt().begin(), req->adopt().end());
  const EditOrigin origin = from_proto(req->origin());
  return finish_add(ctx, host_.add_node(add, origin), origin, out);
}

namespace {
grpc::ServerUnaryReactor* finish_edit(grpc::CallbackServerContext* ctx, const Result<uint64_t>& r,
                                      v1::EditResponse* out) {
  if (!r.ok()) return finish(ctx, to_grpc(r.status()));
  out->set_revision(r.value());
  return finish(ctx, grpc::Status::OK);
}
}  // namespace

ModelerService::Unary* ModelerService::DeleteNode(Ctx* ctx, const v1::DeleteNodeRequest* req,
                                                  v1::EditResponse* out) {
  DFM_REQUIRE_TOKEN(ctx);
  const EditOrigin origin = from_proto(req->origin());
  return finish_edit(ctx, host_.delete_node(req->id(), req->subtree(), origin), out);
}

ModelerService::Unary* ModelerService::SetParams(Ctx* ctx, const v1::SetParamsRequest* req,
                                                 v1::EditResponse* out) {
  DFM_REQUIRE_TOKEN(ctx);
  const EditOrigin origin = from_proto(req->origin());
  Result<uint64_t> r = host_.set_params(req->id(), from_proto(req->params()), origin);
  if (r.ok()) note_origin(origin);
  return finish_edit(ctx, r, out);
}

ModelerService::Unary* ModelerService::RenameNode(Ctx* ctx, const v1::RenameNodeRequest* req,
                                                  v1::EditResponse* out) {
  DFM_REQUIRE_TOKEN(ctx);
  return finish_edit(ctx, host_.rename(req->id(), req->name(), from_proto(req->origin())), out);
}

ModelerService::Unary* ModelerService::MoveNode(Ctx* ctx, const v1::MoveNodeRequest* req,
                                                v1::EditResponse* out) {
  DFM_REQUIRE_TOKEN(ctx);
  return finish_edit(
      ctx, host_.move_node(req->id(), req->new_parent(), req->index(), from_proto(req->origin())),
      out);
}

ModelerService::Unary* ModelerService::SetRenderSettings(Ctx* ctx,
                                                         const v1::SetRenderSettingsRequest* req,
                                                         v1::EditResponse* out) {
  DFM_REQUIRE_TOKEN(ctx);
  return finish_edit(
      ctx, host_.set_render_settings(from_proto(req->settings()), from_proto(req->origin())), out);
}

namespace {
grpc::ServerUnaryReactor* finish_undo(grpc::CallbackServerContext* ctx,
                                      const Result<UndoResult>& r, v1::UndoResponse* out) {
  if (!r.ok()) return finish(ctx, to_grpc(r.status()));
  out->set_revision(r.value().revision);
  out->set_label(r.value().label);
  return finish(ctx, grpc::Status::OK);
}
}  // namespace

ModelerService::Unary* ModelerService::Undo(Ctx* ctx, const v1::UndoRequest* req,
                                            v1::UndoResponse* out) {
  DFM_REQUIRE_TOKEN(ctx);
  return finish_undo(ctx, host_.undo(from_proto(req->origin())), out);
}

ModelerService::Unary* ModelerService::Redo(Ctx* ctx, const v1::RedoRequest* req,
                                            v1::UndoResponse* out) {
  DFM_REQUIRE_TOKEN(ctx);
  return finish_undo(ctx, host_.redo(from_proto(req->origin())), out);
}

ModelerService::Unary* ModelerService::BeginGroup(Ctx* ctx, const v1::BeginGroupRequest* req,
                                                  v1::GroupResponse* out) {
  DFM_REQUIRE_TOKEN(ctx);
  if (req->label().size() > 256) return finish(ctx, invalid("group label longer than 256 bytes"));
  out->set_revision(host_.begin_group(req->label(), from_proto(req->origin())));
  return finish(ctx, grpc::Status::OK);
}

ModelerService::Unary* ModelerService::EndGroup(Ctx* ctx, const v1::EndGroupRequest* req,
                                                v1::GroupResponse* out) {
  DFM_REQUIRE_TOKEN(ctx);
  out->set_revision(host_.end_group(from_proto(req->origin())));
  return finish(ctx, grpc::Status::OK);
}

ModelerService::Unary* ModelerService::SaveScene(Ctx* ctx, const v1::SaveSceneRequest*,
                                                 v1::SaveSceneResponse* out) {
  DFM_REQUIRE_TOKEN(ctx);
  uint64_t revision = 0;
  out->set_content(host_.save(&revision));
  out->set_revision(revision);
  return finish(ctx, grpc::Status::OK);
}

ModelerService::Unary* ModelerService::LoadScene(Ctx* ctx, const v1::LoadSceneRequest* req,
                                                 v1::EditResponse* out) {
  DFM_REQUIRE_TOKEN(ctx);
  return finish_edit(ctx, host_.load(req->content(), from_proto(req->origin())), out);
}

grpc::ServerWriteReactor<v1::SceneEvent>* ModelerService::SubscribeScene(
    Ctx* ctx, const v1::SubscribeSceneRequest*) {
  if (!authorized(ctx)) {
    auto* r = new grpc::internal::FinishOnlyReactor<grpc::ServerWriteReactor<v1::SceneEvent>>(
        unauthenticated());
    return r;
  }
  return new SceneEventReactor(host_, scene_subscribers_);
}

// -- viewers --------------------------------------------------------------------------

ModelerService::Unary* ModelerService::OpenViewer(Ctx* ctx, const v1::OpenViewerRequest* req,
                                                  v1::ViewerState* out) {
  DFM_REQUIRE_TOKEN(ctx);
  ViewerState s;
  s.width = req->width() ? int(req->width()) : 640;
  s.height = req->height() ? int(req->height()) : 480;
  if (Status st = check_size(uint32_t(s.width), uint32_t(s.height), "viewer"); !st.ok()) {
    return finish(ctx, to_grpc(st));
  }
  if (req->client_name().size() > 128) return finish(ctx, invalid("client_name longer than 128 bytes"));
  s.client_name = req->client_name();
  Result<Layout> layout = layout_from_proto(req->layout());
  if (!layout.ok()) return finish(ctx, to_grpc(layout.status()));
  s.layout = layout.value();
  if (req->cameras_size() > 0) {
    if (Status st = set_cameras(s, req->cameras()); !st.ok()) return finish(ctx, to_grpc(st));
  } else {
    s.cameras = default_cameras();
  }
  if (req->has_quality()) {
    Result<ViewerQuality> q = from_proto(req->quality());
    if (!q.ok()) return finish(ctx, to_grpc(q.status()));
    s.quality = q.value();
  }
  Result<std::vector<int>> view_modes = view_modes_from_proto(req->view_modes());
  if (!view_modes.ok()) return finish(ctx, to_grpc(view_modes.status()));
  s.view_modes = view_modes.value();
  s.hide_grid = req->overlays().hide_grid();
  s.hide_axes = req->overlays().hide_axes();
  s.hide_manipulators = req->overlays().hide_manipulators();
  s.show_slice = req->overlays().show_slice_plane();
  if (s.show_slice) {
    Result<scene::SliceSpec> slice = slice_from_proto(req->overlays().slice_plane(), false);
    if (!slice.ok()) return finish(ctx, to_grpc(slice.status()));
    s.slice = slice.value();
  }
  if (Status st = check_viewer(s); !st.ok()) return finish(ctx, to_grpc(st));
  to_proto(viewers_.open(std::move(s)), out);
  return finish(ctx, grpc::Status::OK);
}

ModelerService::Unary* ModelerService::CloseViewer(Ctx* ctx, const v1::CloseViewerRequest* req,
                                                   v1::CloseViewerResponse*) {
  DFM_REQUIRE_TOKEN(ctx);
  return finish(ctx, to_grpc(viewers_.close(req->viewer_id())));
}

ModelerService::Unary* ModelerService::GetViewer(Ctx* ctx, const v1::GetViewerRequest* req,
                                                 v1::ViewerState* out) {
  DFM_REQUIRE_TOKEN(ctx);
  Result<ViewerState> s = viewers_.get(req->viewer_id());
  if (!s.ok()) return finish(ctx, to_grpc(s.status()));
  to_proto(s.value(), out);
  return finish(ctx, grpc::Status::OK);
}

ModelerService::Unary* ModelerService::UpdateViewer(Ctx* ctx, const v1::UpdateViewerRequest* req,
                                                    v1::ViewerState* out) {
  DFM_REQUIRE_TOKEN(ctx);
  if (req->set_selected() && req->selected() != 0 && !host_.snapshot()->find(req->selected())) {
    return finish(ctx, {grpc::StatusCode::NOT_FOUND,
                        "cannot select node " + std::to_string(req->selected()) + ": no such node"});
  }
  Result<ViewerState> s = viewers_.update(
      req->viewer_id(),
      [req](ViewerState& s) -> Status {
        if (req->set_size()) {
          if (Status st = check_size(req->width(), req->height(), "viewer"); !st.ok()) return st;
          s.width = int(req->width());
          s.height = int(req->height());
        }
        if (req->set_layout()) {
          Result<Layout> l = layout_from_proto(req->layout());
          if (!l.ok()) return l.status();
          s.layout = l.value();
        }
        if (req->set_cameras()) {
          if (Status st = set_cameras(s, req->cameras()); !st.ok()) return st;
        }
        if (req->set_mode()) s.mode = int(req->mode());
        if (req->set_split()) {
          const float sx = req->split_x() == 0.0f ? 0.5f : req->split_x();
          const float sy = req->split_y() == 0.0f ? 0.5f : req->split_y();
          if (!(sx >= 0.1f && sx <= 0.9f) || !(sy >= 0.1f && sy <= 0.9f)) {
            return Status::invalid("split_x and split_y must be in [0.1, 0.9]");
          }
          s.split_x = sx;
          s.split_y = sy;
        }
        if (req->set_overlays()) {
          s.hide_grid = req->overlays().hide_grid();
          s.hide_axes = req->overlays().hide_axes();
          s.hide_manipulators = req->overlays().hide_manipulators();
          s.show_slice = req->overlays().show_slice_plane();
          if (s.show_slice) {
            Result<scene::SliceSpec> slice = slice_from_proto(req->overlays().slice_plane(), false);
            if (!slice.ok()) return slice.status();
            s.slice = slice.value();
          }
        }
        if (req->set_selected()) s.selected = req->selected();
        if (req->set_quality()) {
          Result<ViewerQuality> q = from_proto(req->quality());
          if (!q.ok()) return q.status();
          s.quality = q.value();
        }
        if (req->set_view_modes()) {
          Result<std::vector<int>> modes = view_modes_from_proto(req->view_modes());
          if (!modes.ok()) return modes.status();
          s.view_modes = modes.value();
        }
        return check_viewer(s);
      },
      req->interacting());
  if (!s.ok()) return finish(ctx, to_grpc(s.status()));
  to_proto(s.value(), out);
  return finish(ctx, grpc::Status::OK);
}

grpc::ServerWriteReactor<v1::Frame>* ModelerService::SubscribeFrames(
    Ctx* ctx, const v1::SubscribeFramesRequest* req) {
  if (!authorized(ctx)) {
    return new grpc::internal::FinishOnlyReactor<grpc::ServerWriteReactor<v1::Frame>>(
        unauthenticated());
  }
  return new FrameStreamReactor(viewers_, engine_, req->viewer_id(), req->keep_viewer(),
                                req->max_unacked());
}

ModelerService::Unary* ModelerService::AckFrames(Ctx* ctx, const v1::AckFramesRequest* req,
                                                 v1::AckFramesResponse*) {
  DFM_REQUIRE_TOKEN(ctx);
  return finish(ctx, to_grpc(viewers_.ack(req->viewer_id(), req->sequence())));
}

ModelerService::Unary* ModelerService::RenderImage(Ctx* ctx, const v1::RenderImageRequest* req,
                                                   v1::Frame* out) {
  DFM_REQUIRE_TOKEN(ctx);
  if (Status st = check_size(req->width(), req->height(), "image"); !st.ok()) {
    return finish(ctx, to_grpc(st));
  }
  scene::Camera camera = scene::demo_camera();
  if (req->has_camera()) {
    Result<NamedCamera> c = from_proto(req->camera());
    if (!c.ok()) return finish(ctx, to_grpc(c.status()));
    camera = c.value().camera;
  }
  Result<Encoding> enc = encoding_from_proto(req->encoding());
  if (!enc.ok()) return finish(ctx, to_grpc(enc.status()));
  const int quality = req->jpeg_quality() == 0 ? 90 : req->jpeg_quality();
  if (quality < 1 || quality > 100) return finish(ctx, invalid("jpeg_quality must be in [1, 100]"));
  grpc::ServerUnaryReactor* reactor = ctx->DefaultReactor();
  engine_.render_image(camera, int(req->width()), int(req->height()), enc.value(), quality,
                       [reactor, out](Result<std::shared_ptr<v1::Frame>> r) {
                         if (!r.ok()) return reactor->Finish(to_grpc(r.status()));
                         out->Swap(r.value().get());
                         reactor->Finish(grpc::Status::OK);
                       });
  return reactor;
}

ModelerService::Unary* ModelerService::Pick(Ctx* ctx, const v1::PickRequest* req,
                                            v1::PickResponse* out) {
  DFM_REQUIRE_TOKEN(ctx);
  grpc::ServerUnaryReactor* reactor = ctx->DefaultReactor();
  auto done = [reactor, out](Result<PickResult> r) {
    if (!r.ok()) return reactor->Finish(to_grpc(r.status()));
    const PickResult& p = r.value();
    out->set_node_id(p.node);
    out->mutable_position()->set_x(p.position.x);
    out->mutable_position()->set_y(p.position.y);
    out->mutable_position()->set_z(p.position.z);
    out->set_depth(p.depth);
    out->set_scene_revision(p.scene_revision);
    out->set_camera_index(p.cell);
    reactor->Finish(grpc::Status::OK);
  };
  if (req->viewer_id() != 0) {
    engine_.pick_viewer(req->viewer_id(), int(req->x()), int(req->y()), req->select(),
                        std::move(done));
    return reactor;
  }
  if (Status st = check_size(req->width(), req->height(), "pick image"); !st.ok()) {
    reactor->Finish(to_grpc(st));
    return reactor;
  }
  scene::Camera camera = scene::demo_camera();
  if (req->has_camera()) {
    Result<NamedCamera> c = from_proto(req->camera());
    if (!c.ok()) {
      reactor->Finish(to_grpc(c.status()));
      return reactor;
    }
    camera = c.value().camera;
  }
  if (req->x() >= req->width() || req->y() >= req->height()) {
    reactor->Finish(invalid("pixel (" + std::to_string(req->x()) + ", " + std::to_string(req->y()) +
                            ") is outside the " + std::to_string(req->width()) + "x" +
                            std::to_string(req->height()) + " image"));
    return reactor;
  }
  engine_.pick_camera(camera, int(req->width()), int(req->height()), int(req->x()), int(req->y()),
                      std::move(done));
  return reactor;
}

ModelerService::Unary* ModelerService::Manipulate(Ctx* ctx, const v1::ManipulateRequest* req,
                                                  v1::ManipulateResponse* out) {
  DFM_REQUIRE_TOKEN(ctx);
  using Phase = RenderEngine::Phase;
  Phase phase;
  switch (req->phase()) {
    case v1::ManipulateRequest::HOVER: phase = Phase::kHover; break;
    case v1::ManipulateRequest::BEGIN: phase = Phase::kBegin; break;
    case v1::ManipulateRequest::DRAG: phase = Phase::kDrag; break;
    case v1::ManipulateRequest::END: phase = Phase::kEnd; break;
    case v1::ManipulateRequest::CANCEL: phase = Phase::kCancel; break;
    default: return finish(ctx, invalid("unknown manipulate phase " + std::to_string(int(req->phase()))));
  }
  grpc::ServerUnaryReactor* reactor = ctx->DefaultReactor();
  engine_.manipulate(req->viewer_id(), phase, req->x(), req->y(), uint32_t(req->handle()),
                     [reactor, out](Result<RenderEngine::ManipulateResult> r) {
    if (!r.ok()) return reactor->Finish(to_grpc(r.status()));
    const RenderEngine::ManipulateResult& m = r.value();
    out->set_handle(v1::ManipulatorHandle(m.handle));
    out->set_node_id(m.node);
    out->set_revision(m.revision);
    auto vec = [](glm::vec3 v, v1::Vec3* o) {
      o->set_x(v.x);
      o->set_y(v.y);
      o->set_z(v.z);
    };
    vec(m.translation, out->mutable_translation());
    for (int i = 0; i < 4; ++i) out->add_rotation(m.rotation[i]);
    vec(m.scale, out->mutable_scale());
    out->set_angle_degrees(m.angle_degrees);
    out->set_factor(m.factor);
    vec(m.center, out->mutable_center());
    reactor->Finish(grpc::Status::OK);
  });
  return reactor;
}

ModelerService::Unary* ModelerService::FrameSelection(Ctx* ctx,
                                                      const v1::FrameSelectionRequest* req,
                                                      v1::ViewerState* out) {
  DFM_REQUIRE_TOKEN(ctx);
  Result<ViewerState> current = viewers_.get(req->viewer_id());
  if (!current.ok()) return finish(ctx, to_grpc(current.status()));
  const uint32_t selected = current.value().selected;
  if (!selected) return finish(ctx, {grpc::StatusCode::FAILED_PRECONDITION, "nothing is selected"});
  if (req->camera_index() >= current.value().cameras.size()) {
    return finish(ctx, invalid("camera_index " + std::to_string(req->camera_index()) +
                               " is beyond the viewer's " +
                               std::to_string(current.value().cameras.size()) + " cameras"));
  }
  FlatSnapshot snap = host_.flat_snapshot();
  if (!snap.scene->find(selected)) {
    return finish(ctx, {grpc::StatusCode::NOT_FOUND, "the selected node no longer exists"});
  }
  const glm::vec3 center = scene::manipulator_center(*snap.scene, selected);
  // The object's size from the field: how deep the centre lies inside it (at least a
  // little, for thin or hollow objects).
  const float depth = -sdf::evaluate_distance(snap.flat->program, center).distance;
  const float radius = std::clamp(depth, 0.5f, 1000.0f) * 1.6f;
  const uint32_t index = req->camera_index();
  Result<ViewerState> s = viewers_.update(req->viewer_id(), [&](ViewerState& st) {
    if (index >= st.cameras.size()) return Status::invalid("the viewer's cameras changed");
    scene::Camera& c = st.cameras[index].camera;
    const glm::vec3 forward = scene::camera_basis(c).forward;
    if (c.projection == scene::Projection::kOrthographic) {
      c.eye = center - forward * glm::length(c.target - c.eye);
      c.ortho_height = 2.5f * radius;
    } else {
      const float dist = radius / std::tan(glm::radians(c.fov_y_degrees) * 0.5f) * 1.2f;
      c.eye = center - forward * dist;
    }
    c.target = center;
    return Status();
  }, false);
  if (!s.ok()) return finish(ctx, to_grpc(s.status()));
  to_proto(s.value(), out);
  return finish(ctx, grpc::Status::OK);
}

// Validation and the copy out of the request run on the gRPC thread, so a refused query
// answers at once and queues nothing; evaluation runs on the compute thread. The packed
// form computes node ids only when asked (they cost evaluator work and 4 bytes a point).
ModelerService::Unary* ModelerService::QueryDistance(Ctx* ctx, const v1::DistanceRequest* req,
                                                     v1::DistanceResponse* out) {
  DFM_REQUIRE_TOKEN(ctx);
  Result<std::vector<glm::vec3>> parsed = distance_points_from_proto(*req, kMaxDistancePoints);
  if (!parsed.ok()) return finish(ctx, to_grpc(parsed.status()));
  const bool packed = distance_reply_packed(*req);
  const bool want_ids = !packed || req->want_node_ids();
  auto points = std::make_shared<std::vector<glm::vec3>>(std::move(parsed.value()));
  grpc::ServerUnaryReactor* reactor = ctx->DefaultReactor();
  FlatSnapshot snap = host_.flat_snapshot();
  compute_.post([reactor, out, points, packed, want_ids, snap = std::move(snap)] {
    const size_t n = points->size();
    if (packed) {
      std::vector<float> d(n);
      std::vector<uint32_t> ids(want_ids ? n : 0);
      sdf::evaluate_distances(snap.flat->program, points->data(), n, d.data(),
                              want_ids ? ids.data() : nullptr);
      words_to_le_bytes(d.data(), n, out->mutable_distances_f32());
      if (want_ids) words_to_le_bytes(ids.data(), n, out->mutable_node_ids_u32());
    } else {
      out->mutable_distances()->Resize(int(n), 0.0f);
      out->mutable_node_ids()->Resize(int(n), 0u);
      sdf::evaluate_distances(snap.flat->program, points->data(), n,
                              out->mutable_distances()->mutable_data(),
                              out->mutable_node_ids()->mutable_data());
    }
    out->set_scene_revision(snap.revision);
    reactor->Finish(grpc::Status::OK);
  });
  return reactor;
}

ModelerService::Unary* ModelerService::Slice(Ctx* ctx, const v1::SliceRequest* req,
                                             v1::SliceResponse* out) {
  DFM_REQUIRE_TOKEN(ctx);
  Result<scene::SliceSpec> parsed = slice_from_proto(*req, true);
  if (!parsed.ok()) return finish(ctx, to_grpc(parsed.status()));
  const scene::SliceSpec spec = parsed.value();
  grpc::ServerUnaryReactor* reactor = ctx->DefaultReactor();
  FlatSnapshot snap = host_.flat_snapshot();
  compute_.post([reactor, out, spec, snap = std::move(snap)] {
    const std::vector<glm::vec3> points = scene::slice_points(spec);
    std::vector<float> d(points.size());
    sdf::evaluate_distances(snap.flat->program, points.data(), points.size(), d.data(), nullptr);
    out->set_width(uint32_t(spec.width));
    out->set_height(uint32_t(spec.height));
    out->mutable_distances()->Add(d.begin(), d.end());
    if (spec.transfer != scene::SliceTransfer::kNone) {
      const std::vector<uint8_t> png =
          render::encode_png(render::Image{spec.width, spec.height, 3, scene::slice_image(spec, d)});
      out->set_png(png.data(), png.size());
    }
    out->set_scene_revision(snap.revision);
    reactor->Finish(grpc::Status::OK);
  });
  return reactor;
}

ModelerService::Unary* ModelerService::GetServerInfo(Ctx* ctx, const v1::GetServerInfoRequest*,
                                                     v1::ServerInfo* out) {
  DFM_REQUIRE_TOKEN(ctx);
  const EngineStats s = engine_.stats();
  out->set_version(DFM_VERSION);
  out->set_gl_renderer(s.gl_renderer);
  out->set_backend(s.backend);
  out->set_software(s.software);
  out->set_viewer_count(uint32_t(viewers_.viewer_count()));
  out->set_frame_stream_count(uint32_t(viewers_.stream_count()));
  out->set_scene_subscriber_count(uint32_t(scene_subscribers_.load()));
  out->set_program_generation(s.program_generation);
  out->set_scene_revision(host_.revision());
  out->set_frames_rendered(s.frames_rendered);
  out->set_last_compile_error(s.last_compile_error);
  out->set_last_compile_ms(s.last_compile_ms);
  out->set_grid_gpu_bytes(s.grid_gpu_bytes);
  const std::shared_ptr<const scene::SceneGraph> scene = host_.snapshot();
  out->set_asset_bytes(scene->asset_bytes());
  out->set_grid_count(uint32_t(scene->assets().size() - scene->image_count()));
  out->set_image_gpu_bytes(s.image_gpu_bytes);
  out->set_image_count(uint32_t(scene->image_count()));
  const ProcessMemory mem = process_memory();
  out->set_process_rss_bytes(mem.rss_bytes);
  out->set_process_peak_rss_bytes(mem.peak_rss_bytes);
  // The flattened scene of the current revision: the one the renderer and distance
  // queries use, flattened once per revision and shared, so asking for it costs nothing
  // more than the next frame would. Node count and slots come from the same revision.
  const FlatSnapshot flat = host_.flat_snapshot();
  out->set_node_count(uint32_t(flat.scene->nodes().size()));
  out->set_max_nodes(uint32_t(host_.limits().max_nodes));
  out->set_param_slots(uint32_t(flat.flat->program.params.size()));
  out->set_max_param_slots(host_.limits().max_param_slots);
  out->set_program_bytes(flat_scene_bytes(*flat.flat));
  out->set_history_bytes(host_.history_bytes());
  out->set_event_log_bytes(host_.event_log_bytes());
  return finish(ctx, grpc::Status::OK);
}

// Decoding (at most 8 MiB of file) runs before the scene lock is taken; nothing is stored
// unless the file decodes and the edit is accepted.
ModelerService::Unary* ModelerService::AddImage(Ctx* ctx, const v1::AddImageRequest* req,
                                                v1::AddNodeResponse* out) {
  DFM_REQUIRE_TOKEN(ctx);
  Result<scene::Asset> asset = scene::decode_image_asset(req->data(), req->name());
  if (!asset.ok()) return finish(ctx, to_grpc(asset.status()));
  scene::AddNodeRequest add;
  add.parent = req->parent();
  add.name = req->name();
  add.params = from_proto(req->params());
  const EditOrigin origin = from_proto(req->origin());
  return finish_add(ctx, host_.add_image(std::move(asset.value()), std::move(add), origin), origin, out);
}

ModelerService::Unary* ModelerService::GetImage(Ctx* ctx, const v1::GetImageRequest* req, v1::ImageData* out) {
  DFM_REQUIRE_TOKEN(ctx);
  const std::shared_ptr<const scene::SceneGraph> scene = host_.snapshot();
  const scene::Asset* a = scene->find_asset(req->asset_id());
  if (!a || a->kind != scene::AssetKind::kImage)
    return finish(ctx, {grpc::StatusCode::NOT_FOUND, "no image asset with id " + std::to_string(req->asset_id())});
  render::Image image;
  int side = 0;
  image.pixels = scene::image_thumbnail(*a->image, int(std::min<uint32_t>(req->max_size(), 1u << 16)), &side);
  image.width = side;
  image.height = side;
  image.channels = 4;
  const std::vector<uint8_t> png = render::encode_png(image);
  out->set_width(uint32_t(side));
  out->set_height(uint32_t(side));
  out->set_png(png.data(), png.size());
  return finish(ctx, grpc::Status::OK);
}

namespace {

void to_proto(const RenderEngine& engine, v1::ShaderInfo* out) {
  const RenderEngine::ShaderState st = engine.shader_state();
  out->set_generated_source(st.generated_source);
  out->set_custom_source(st.custom_source);
  out->set_custom_active(st.custom_active);
  out->set_custom_allowed(engine.options().allow_custom_shaders);
  out->set_topology_revision(st.topology_revision);
  out->set_program_generation(st.program_generation);
  out->set_frame_budget_ms(engine.options().frame_budget_ms);
  out->set_loop_cap(codegen::kCustomLoopCap);
}

}  // namespace

ModelerService::Unary* ModelerService::GetShader(Ctx* ctx, const v1::GetShaderRequest*,
                                                 v1::ShaderInfo* out) {
  DFM_REQUIRE_TOKEN(ctx);
  to_proto(engine_, out);
  return finish(ctx, grpc::Status::OK);
}

ModelerService::Unary* ModelerService::SetCustomShader(Ctx* ctx,
                                                       const v1::SetCustomShaderRequest* req,
                                                       v1::SetCustomShaderResponse* out) {
  DFM_REQUIRE_TOKEN(ctx);
  if (!engine_.options().allow_custom_shaders) {
    return finish(ctx, grpc::Status(grpc::StatusCode::PERMISSION_DENIED,
                                    "custom shaders are off: start dfm-server with "
                                    "--allow-custom-shaders to allow them"));
  }
  if (req->source().empty()) return finish(ctx, invalid("source is empty"));
  if (req->source().size() > codegen::kMaxCustomShaderBytes) {
    return finish(ctx, invalid("source is " + std::to_string(req->source().size()) +
                               " bytes; the limit is " +
                               std::to_string(codegen::kMaxCustomShaderBytes)));
  }
  grpc::ServerUnaryReactor* reactor = ctx->DefaultReactor();
  engine_.set_custom_shader(req->source(), req->topology_revision(),
                            [this, reactor, out](RenderEngine::CustomShaderResult r) {
    if (!r.status.ok()) return reactor->Finish(to_grpc(r.status));
    out->set_ok(r.ok);
    out->set_log(r.log);
    for (const codegen::ShaderDiagnostic& d : r.diagnostics) {
      v1::ShaderDiagnostic* p = out->add_diagnostics();
      p->set_line(uint32_t(std::max(d.line, 0)));
      p->set_column(uint32_t(std::max(d.column, 0)));
      p->set_severity(d.severity);
      p->set_message(d.message);
    }
    to_proto(engine_, out->mutable_shader());
    reactor->Finish(grpc::Status::OK);
  });
  return reactor;
}

ModelerService::Unary* ModelerService::RegenerateShader(Ctx* ctx,
                                                        const v1::RegenerateShaderRequest*,
                                                        v1::ShaderInfo* out) {
  DFM_REQUIRE_TOKEN(ctx);
  grpc::ServerUnaryReactor* reactor = ctx->DefaultReactor();
  engine_.regenerate_shader([this, reactor, out] {
    to_proto(engine_, out);
    reactor->Finish(grpc::Status::OK);
  });
  return reactor;
}

ModelerService::Unary* ModelerService::BeginUpload(Ctx* ctx, const v1::BeginUploadRequest* req,
                                                   v1::BeginUploadResponse* out) {
  DFM_REQUIRE_TOKEN(ctx);
  Result<std::string> id = mesh_jobs_.uploads().begin(req->file_name(), req->total_bytes());
  if (!id.ok()) return finish(ctx, to_grpc(id.status()));
  out->set_upload_id(id.value());
  return finish(ctx, grpc::Status::OK);
}

ModelerService::Unary* ModelerService::UploadChunk(Ctx* ctx, const v1::UploadChunkRequest* req,
                                                   v1::UploadChunkResponse* out) {
  DFM_REQUIRE_TOKEN(ctx);
  Result<uint64_t> got = mesh_jobs_.uploads().append(req->upload_id(), req->offset(), req->data());
  if (!got.ok()) return finish(ctx, to_grpc(got.status()));
  out->set_received(got.value());
  return finish(ctx, grpc::Status::OK);
}

grpc::ServerWriteReactor<v1::JobUpdate>* ModelerService::ImportMesh(Ctx* ctx,
                                                                   const v1::ImportMeshRequest* req) {
  if (!authorized(ctx)) {
    return new grpc::internal::FinishOnlyReactor<grpc::ServerWriteReactor<v1::JobUpdate>>(
        unauthenticated());
  }
  return mesh_jobs_.import_mesh(*req);
}

grpc::ServerWriteReactor<v1::JobUpdate>* ModelerService::ExportMesh(Ctx* ctx,
                                                                   const v1::ExportMeshRequest* req) {
  if (!authorized(ctx)) {
    return new grpc::internal::FinishOnlyReactor<grpc::ServerWriteReactor<v1::JobUpdate>>(
        unauthenticated());
  }
  return mesh_jobs_.export_mesh(*req);
}

}  // namespace dfm::rpc
