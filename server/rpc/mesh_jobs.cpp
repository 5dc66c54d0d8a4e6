#include "rpc/mesh_jobs.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>
#include <utility>
#include <memory>

#include "mesh/df_file.h"
#include "mesh/mesh_export.h"
#include "mesh/mesh_import.h"
#include "mesh/mesh_io.h"
#include "rpc/proto_convert.h"
#include "scene/flatten.h"

namespace dfm::rpc {
namespace {

using scene::Result;
using scene::Status;
using Clock = std::chrono::steady_clock;

grpc::Status status_of(const Status& st) {
  if (st.message() == "export cancelled" || st.message() == "import cancelled") {
    return {grpc::StatusCode::CANCELLED, st.message()};
  }
  switch (st.code()) {
    case scene::ErrorCode::kNotFound: return {grpc::StatusCode::NOT_FOUND, st.message()};
    case scene::ErrorCode::kFailedPrecondition:
      return {grpc::StatusCode::FAILED_PRECONDITION, st.message()};
    default: break;
  }
  return {grpc::StatusCode::INVALID_ARGUMENT, st.message()};
}

// The stream of one job. The job thread pushes updates; the reactor writes them one at a
// time. Shared, because the job may outlive the call (a cancelled client) and the call the
// job (a queued one).
class JobChannel : public std::enable_shared_from_this<JobChannel> {
 public:
  class Reactor final : public grpc::ServerWriteReactor<v1::JobUpdate> {
   public:
    explicit Reactor(std::shared_ptr<JobChannel> ch) : ch_(std::move(ch)) {}
    void OnWriteDone(bool ok) override { ch_->write_done(ok); }
    void OnCancel() override { ch_->cancel.store(true); }
    void OnDone() override {
      ch_->detach();
      delete this;
    }
    std::shared_ptr<JobChannel> ch_;
  };

  std::atomic<bool> cancel{false};

  Reactor* start() {
    reactor_ = new Reactor(shared_from_this());
    return reactor_;
  }
  // A progress update; skipped when the previous one is still waiting to be written.
  void progress(float fraction, const std::string& stage) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!reactor_ || finishing_) return;
    const bool news = stage != last_stage_ || fraction >= last_fraction_ + 0.01f;
    if (!news) return;
    last_stage_ = stage;
    last_fraction_ = fraction;
    v1::JobUpdate u;
    u.set_progress(std::clamp(fraction, 0.0f, 1.0f));
    u.set_stage(stage);
    if (writing_ && queue_.size() > 1 && !queue_.back().done()) {
      queue_.back() = std::move(u);  // the newest progress wins
      return;
    }
    push_locked(std::move(u));
  }
  // The result (one or more updates, the first with done set), then OK.
  void finish(std::vector<v1::JobUpdate> updates) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!reactor_ || finishing_) return;
    finishing_ = true;
    for (auto& u : updates) push_locked(std::move(u));
    if (!writing_) reactor_->Finish(grpc::Status::OK);
  }
  void fail(const grpc::Status& status) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!reactor_ || finishing_) return;
    finishing_ = true;
    // Drop what waits, but not the message being written (gRPC still reads it).
    while (queue_.size() > (writing_ ? 1u : 0u)) queue_.pop_back();
    if (!writing_) {
      reactor_->Finish(status);
    } else {
      final_status_ = status;
    }
  }

 private:
  void push_locked(v1::JobUpdate u) {
    queue_.push_back(std::move(u));
    if (!writing_) {
      writing_ = true;
      reactor_->StartWrite(&queue_.front());
    }
  }
  void write_done(bool ok) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!queue_.empty()) queue_.pop_front();
    writing_ = false;
    if (!reactor_) return;
    if (!ok) {
      cancel.store(true);
      if (!finished_) {
        finished_ = true;
        reactor_->Finish(grpc::Status::CANCELLED);
      }
      return;
    }
    if (!queue_.empty()) {
      writing_ = true;
      reactor_->StartWrite(&queue_.front());
    } else if (finishing_ && !finished_) {
      finished_ = true;
      reactor_->Finish(final_status_);
    }
  }
  void detach() {
    std::lock_guard<std::mutex> lock(mutex_);
    reactor_ = nullptr;
    cancel.store(true);
  }

  std::mutex mutex_;
  Reactor* reactor_ = nullptr;
  std::deque<v1::JobUpdate> queue_;
  bool writing_ = false;
  bool finishing_ = false;
  bool finished_ = false;
  grpc::Status final_status_ = grpc::Status::OK;
  std::string last_stage_;
  float last_fraction_ = -1.0f;
};

grpc::ServerWriteReactor<v1::JobUpdate>* refuse(const grpc::Status& status) {
  auto ch = std::make_shared<JobChannel>();
  auto* r = ch->start();
  r->Finish(status);
  return r;
}

std::string stem_of(const std::string& file_name) {
  std::string s = file_name.substr(file_name.find_last_of('/') + 1);
  const size_t dot = s.find_last_of('.');
  if (dot != std::string::npos && dot > 0) s.resize(dot);
  return s.empty() ? "Mesh" : s.substr(0, scene::kMaxAssetNameLength);
}

bool ends_with(const std::string& s, const std::string& suffix) {
  if (s.size() < suffix.size()) return false;
  return std::equal(suffix.rbegin(), suffix.rend(), s.rbegin(),
                    [](char a, char b) { return std::tolower(a) == std::tolower(b); });
}

// The scene reduced to one node's subtree and the transforms above it, so the node comes
// out where it is. An operator above the node cannot be reduced (it needs its other
// operands): then the error says to export the operator instead.
Result<scene::SceneGraph> subtree_scene(const scene::SceneGraph& full, scene::NodeId id) {
  const scene::Node* node = full.find(id);
  if (!node || !full.is_ancestor(scene::kDistanceFieldId, id) || id == scene::kDistanceFieldId) {
    return Status::not_found("node_id " + std::to_string(id) + " is not an object of the scene");
  }
  scene::SceneGraph g = full;
  scene::NodeId keep = id;
  for (scene::NodeId up = node->parent; up != scene::kNoNode; up = g.node(up).parent) {
    const scene::Node& parent = g.node(up);
    const scene::KindSpec& spec = scene::kind_spec(parent.kind);
    const std::vector<scene::NodeId> children = parent.children;
    for (scene::NodeId c : children) {
      if (c == keep) continue;
      if (up != scene::kRootId && up != scene::kDistanceFieldId &&
          spec.category == scene::NodeCategory::kOperator) {
        return Status::invalid("node " + std::to_string(id) + " lies under the operator '" +
                               parent.name + "': export that node instead");
      }
      if (up == scene::kRootId) continue;  // keep Lighting
      if (Status st = g.delete_node(c, true); !st.ok()) return st;
    }
    keep = up;
  }
  return g;
}

v1::MeshReport to_proto(const mesh::ExportReport& r) {
  v1::MeshReport out;
  out.set_vertices(r.vertices);
  out.set_faces(r.faces);
  out.set_components(r.components);
  out.set_closed(r.closed);
  out.set_manifold(r.manifold);
  out.set_oriented(r.oriented);
  out.set_self_intersecting(r.self_intersecting);
  out.set_max_vertex_error(r.max_vertex_error);
  out.set_max_face_center_error(r.max_face_center_error);
  out.set_seconds(r.seconds);
  out.set_volume(r.volume);
  return out;
}

}  // namespace

// -- import ---------------------------------------------------------------------------

grpc::ServerWriteReactor<v1::JobUpdate>* MeshJobs::import_mesh(const v1::ImportMeshRequest& req) {
  const int resolution = req.resolution() == 0 ? 128 : int(req.resolution());
  if (resolution < 8 || resolution > 512) return refuse({grpc::StatusCode::INVALID_ARGUMENT, "resolution must be in [8, 512]"});
  const float margin = req.margin() == 0.0f ? 0.1f : req.margin();
  if (!(margin > 0.0f && margin <= 1.0f)) return refuse({grpc::StatusCode::INVALID_ARGUMENT, "margin must be in (0, 1]"});
  if (req.name().size() > scene::kMaxAssetNameLength) {
    return refuse({grpc::StatusCode::INVALID_ARGUMENT, "name is longer than 128 bytes"});
  }
  const mesh::Placement placement{req.fit(), req.scale()};
  if (Status st = mesh::check_placement(placement); !st.ok()) return refuse(status_of(st));
  Result<UploadStore::Upload> upload = uploads_.take(req.upload_id());
  if (!upload.ok()) return refuse(status_of(upload.status()));
  auto ch = std::make_shared<JobChannel>();
  auto* reactor = ch->start();
  ch->progress(0.0f, "queued");
  jobs_.post([this, ch, req, resolution, margin, placement, up = std::move(upload.value())]() mutable {
    if (ch->cancel.load()) return ch->fail(grpc::Status::CANCELLED);  // gone while queued
    auto progress = [&ch](float f, const std::string& stage) { ch->progress(f, stage); };
    const auto start = Clock::now();
    Result<sdf::DistanceGrid> grid = Status::invalid("unread");
    if (ends_with(up.file_name, ".df")) {
      grid = mesh::read_df(up.data);
      if (grid.ok()) {
        if (Status st = mesh::place_grid(&grid.value(), placement); !st.ok()) return ch->fail(status_of(st));
      }
    } else {
      Result<mesh::MeshFormat> format = mesh::format_from_name(up.file_name);
      if (!format.ok()) return ch->fail(status_of(format.status()));
      ch->progress(0.0f, "reading");
      Result<mesh::TriangleMesh> m = mesh::read_mesh(up.data, format.value());
      up.data.clear();
      up.data.shrink_to_fit();
      if (!m.ok()) return ch->fail(status_of(m.status()));
      if (Status st = mesh::place_mesh(&m.value(), placement); !st.ok()) return ch->fail(status_of(st));
      mesh::ImportOptions options;
      options.resolution = resolution;
      options.margin_fraction = margin;
      grid = mesh::grid_from_mesh(m.value(), options, progress, &ch->cancel);
    }
    if (!grid.ok()) return ch->fail(status_of(grid.status()));
    scene::Asset asset;
    asset.name = req.name().empty() ? stem_of(up.file_name) : req.name();
    asset.kind = scene::AssetKind::kGrid;
    asset.grid = std::make_shared<const sdf::DistanceGrid>(std::move(grid.value()));
    scene::AddNodeRequest add;
    add.parent = req.parent();
    add.name = asset.name;
    const auto grid_ptr = asset.grid;
    Result<AddResult> added = host_.add_grid(std::move(asset), std::move(add), from_proto(req.origin()));
    if (!added.ok()) return ch->fail(status_of(added.status()));
    v1::JobUpdate done;
    done.set_done(true);
    done.set_progress(1.0f);
    done.set_stage("done");
    done.set_node_id(added.value().id);
    done.set_revision(added.value().revision);
    done.set_asset_id(uint32_t(std::lround(added.value().node.values.at(0))));
    done.set_grid_bytes(grid_ptr->byte_size());
    for (int k = 0; k < 3; ++k) done.add_grid_size(uint32_t(grid_ptr->size[k]));
    done.mutable_report()->set_seconds(std::chrono::duration<double>(Clock::now() - start).count());
    ch->finish({std::move(done)});
  });
  return reactor;
}

// -- export ---------------------------------------------------------------------------

namespace {

// The box of everything `program` draws, padded by a tenth of its size on every side (the
// mesher needs the surface strictly inside): dfm.proto's "both zero: the scene's bounds".
Result<std::pair<glm::vec3, glm::vec3>> scene_bounds(const sdf::Program& program) {
  if (!program.unbounded_objects.empty()) {
    return Status::invalid("the scene holds an object without bounds (a plane, a half-space, an "
                           "infinite repetition): give box_min and box_max");
  }
  glm::vec3 lo(std::numeric_limits<float>::max()), hi(-std::numeric_limits<float>::max());
  for (const sdf::ObjectBounds& b : program.object_bounds) {
    if (!b.bounded || b.lo.x > b.hi.x || b.lo.y > b.hi.y || b.lo.z > b.hi.z) continue;
    lo = glm::min(lo, b.lo);
    hi = glm::max(hi, b.hi);
  }
  if (!(lo.x <= hi.x)) return Status::invalid("the scene is empty: there is nothing to export");
  const glm::vec3 pad = glm::max(0.1f * (hi - lo), glm::vec3(1.0e-3f));
  return std::make_pair(lo - pad, hi + pad);
}

}  // namespace

grpc::ServerWriteReactor<v1::JobUpdate>* MeshJobs::export_mesh(const v1::ExportMeshRequest& req) {
  std::shared_ptr<const scene::FlatScene> flat;
  if (req.node_id() != 0) {
    std::shared_ptr<const scene::SceneGraph> scene = host_.snapshot();
    Result<scene::SceneGraph> part = subtree_scene(*scene, req.node_id());
    if (!part.ok()) return refuse(status_of(part.status()));
    flat = std::make_shared<const scene::FlatScene>(scene::flatten_scene(part.value()));
  } else {
    flat = host_.flat_snapshot().flat;
  }
  glm::vec3 lo(req.box_min().x(), req.box_min().y(), req.box_min().z());
  glm::vec3 hi(req.box_max().x(), req.box_max().y(), req.box_max().z());
  if (lo == glm::vec3(0.0f) && hi == glm::vec3(0.0f)) {
    Result<std::pair<glm::vec3, glm::vec3>> bounds = scene_bounds(flat->program);
    if (!bounds.ok()) return refuse(status_of(bounds.status()));
    lo = bounds.value().first;
    hi = bounds.value().second;
  }
  for (int k = 0; k < 3; ++k) {
    if (!std::isfinite(lo[k]) || !std::isfinite(hi[k]) || !(lo[k] < hi[k])) {
      return refuse({grpc::StatusCode::INVALID_ARGUMENT,
                     "box_min must be below box_max on every axis (the region to mesh; both "
                     "zero: the scene's bounds)"});
    }
  }
  if (glm::length(hi - lo) > 1.0e5f) return refuse({grpc::StatusCode::INVALID_ARGUMENT, "the box is too large"});
  if (req.facet_angle() < 0 || req.facet_angle() > 30.0 + 1e-9 || req.facet_size() < 0 ||
      req.facet_distance() < 0 || !std::isfinite(req.facet_size()) || !std::isfinite(req.facet_distance())) {
    return refuse({grpc::StatusCode::INVALID_ARGUMENT,
                   "facet_angle must be in [0, 30] degrees (CGAL's bound for termination), "
                   "facet_size and facet_distance non-negative"});
  }
  const double diagonal = double(glm::length(hi - lo));
  if (req.facet_size() > 0 && req.facet_size() < diagonal * 1e-4) {
    return refuse({grpc::StatusCode::INVALID_ARGUMENT, "facet_size is below 1/10000 of the box diagonal"});
  }
  if (req.preview_resolution() > 1024) return refuse({grpc::StatusCode::INVALID_ARGUMENT, "preview_resolution is at most 1024"});
  if (req.samples_per_unit() > 1024) return refuse({grpc::StatusCode::INVALID_ARGUMENT, "samples_per_unit is at most 1024"});
  const int format = int(req.format());
  if (format < 0 || format > 6) return refuse({grpc::StatusCode::INVALID_ARGUMENT, "unknown format"});
  auto ch = std::make_shared<JobChannel>();
  auto* reactor = ch->start();
  ch->progress(0.0f, "queued");
  jobs_.post([ch, req, lo, hi, flat, format] {
    if (ch->cancel.load()) return ch->fail(grpc::Status::CANCELLED);  // gone while queued
    auto progress = [&ch](float f, const std::string& stage) { ch->progress(f, stage); };
    std::string bytes;
    v1::JobUpdate done;
    done.set_done(true);
    done.set_progress(1.0f);
    done.set_stage("done");
    if (format == v1::ExportMeshRequest::FORMAT_DF) {
      const int spu = req.samples_per_unit() == 0 ? 32 : int(req.samples_per_unit());
      const auto start = Clock::now();
      Result<sdf::DistanceGrid> grid = mesh::sample_program_grid(flat->program, lo, hi, spu, progress, &ch->cancel);
      if (!grid.ok()) return ch->fail(status_of(grid.status()));
      Result<std::string> df = mesh::write_df(grid.value());
      if (!df.ok()) return ch->fail(status_of(df.status()));
      bytes = std::move(df.value());
      done.mutable_report()->set_seconds(std::chrono::duration<double>(Clock::now() - start).count());
      for (int k = 0; k < 3; ++k) done.add_grid_size(uint32_t(grid.value().size[k]));
      done.set_grid_bytes(grid.value().byte_size());
    } else {
      mesh::ExportOptions options;
      options.box_min = lo;
      options.box_max = hi;
      options.facet_angle = req.facet_angle() == 0 ? 30.0 : req.facet_angle();
      options.facet_size = req.facet_size();
      options.facet_distance = req.facet_distance();
      options.mode = req.mode() == v1::ExportMeshRequest::PREVIEW ? mesh::ExportMode::kPreview
                                                                 : mesh::ExportMode::kDelaunay;
      options.preview_resolution = req.preview_resolution() == 0 ? 128 : int(req.preview_resolution());
      Result<mesh::ExportResult> r = mesh::export_mesh(flat->program, options, progress, &ch->cancel);
      if (!r.ok()) return ch->fail(status_of(r.status()));
      static constexpr mesh::MeshFormat kFormats[] = {
          mesh::MeshFormat::kOff, mesh::MeshFormat::kPlyBinary, mesh::MeshFormat::kObj,
          mesh::MeshFormat::kStlBinary, mesh::MeshFormat::kPlyAscii, mesh::MeshFormat::kStlAscii};
      Result<std::string> file = mesh::write_mesh(r.value().mesh, kFormats[format]);
      if (!file.ok()) return ch->fail(status_of(file.status()));
      bytes = std::move(file.value());
      *done.mutable_report() = to_proto(r.value().report);
    }
    done.set_total_bytes(bytes.size());
    std::vector<v1::JobUpdate> updates{std::move(done)};
    for (size_t at = 0; at < bytes.size() || updates.size() == 1; at += kJobChunkBytes) {
      v1::JobUpdate chunk;
      chunk.set_done(true);
      chunk.set_data(bytes.substr(at, kJobChunkBytes));
      chunk.set_last_chunk(at + kJobChunkBytes >= bytes.size());
      updates.push_back(std::move(chunk));
    }
    ch->finish(std::move(updates));
  });
  return reactor;
}

}  // namespace dfm::rpc
