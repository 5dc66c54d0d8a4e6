// ModelerService, viewers: opening, reading, updating and closing them, their frame
// streams and acknowledgements, and framing the selection (modeler_service.h).
#include <algorithm>
#include <limits>
#include <memory>
#include <optional>
#include <utility>
#include <vector>

#include "rpc/modeler_service.h"
#include "scene/manipulator.h"
#include "sdf/evaluator.h"

namespace dfm::rpc {

using scene::Result;
using scene::Status;

namespace {

// A viewer's state as a whole: a camera for every cell of its layout.
Status check_viewer(const ViewerState& s) {
  if (int(s.cameras.size()) < layout_cell_count(s.layout)) {
    return Status::invalid("the layout shows " + std::to_string(layout_cell_count(s.layout)) +
                           " cameras but the viewer has " + std::to_string(s.cameras.size()));
  }
  return {};
}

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

grpc::Status state_reply(const Result<ViewerState>& r, v1::ViewerState* out) {
  return reply(r, [out](const ViewerState& s) { to_proto(s, out); });
}

// Framing the selection: the selected object's size is estimated from the field, as the
// depth of its centre inside it times this factor (at least 0.5 deep, for thin or hollow
// objects, and at most 1000), and the ball of that radius framed (scene::frame_ball).
constexpr float kSelectionSizeFactor = 1.6f;

// The ball around the selection's bounds (sdf::ObjectBounds, in world space): the objects
// of the flattened scene whose leaves all lie in the selected subtree. Nothing when an
// object holds some of its leaves and not all (a primitive inside a difference: the
// object's box is not the node's), when one is unbounded, or when there are none.
std::optional<std::pair<glm::vec3, float>> selection_ball(const scene::SceneGraph& g, const scene::FlatScene& flat,
                                                          scene::NodeId selected) {
  const sdf::Program& p = flat.program;
  if (p.object_bounds.size() != p.objects.size()) return std::nullopt;
  auto inside = [&](scene::NodeId n) {
    for (const scene::Node* at = g.find(n); at; at = g.find(at->parent))
      if (at->id == selected) return true;
    return false;
  };
  std::vector<int8_t> leaf_inside(flat.leaves.size(), -1);  // unknown, no, yes
  glm::vec3 lo(std::numeric_limits<float>::infinity()), hi(-std::numeric_limits<float>::infinity());
  bool any = false;
  for (size_t o = 0; o < p.objects.size(); ++o) {
    size_t in = 0, out = 0;
    for (uint32_t i = p.objects[o].begin; i < p.objects[o].end; ++i) {
      const sdf::Instruction& ins = p.object_code[i];
      if (!sdf::is_leaf(ins.op) || ins.op == sdf::OpCode::kEmpty || ins.arg >= flat.leaves.size()) continue;
      int8_t& known = leaf_inside[ins.arg];
      if (known < 0) known = inside(flat.leaves[ins.arg].node) ? 1 : 0;
      (known ? in : out) += 1;
    }
    if (in == 0) continue;
    const sdf::ObjectBounds& b = p.object_bounds[o];
    if (out > 0 || !b.bounded) return std::nullopt;
    if (glm::any(glm::greaterThan(b.lo, b.hi))) continue;  // empty
    lo = glm::min(lo, b.lo);
    hi = glm::max(hi, b.hi);
    any = true;
  }
  if (!any || !glm::all(glm::lessThan(hi - lo, glm::vec3(1e6f)))) return std::nullopt;
  return std::make_pair(0.5f * (lo + hi), std::max(0.5f * glm::length(hi - lo), 1e-3f));
}

}  // namespace

ModelerService::Unary* ModelerService::OpenViewer(Ctx* ctx, const v1::OpenViewerRequest* req,
                                                  v1::ViewerState* out) {
  return unary(auth_, ctx, [&]() -> Status {
    ViewerState s;
    s.width = req->width() ? int(req->width()) : 640;
    s.height = req->height() ? int(req->height()) : 480;
    if (Status st = check_image_size(uint32_t(s.width), uint32_t(s.height), "viewer"); !st.ok()) {
      return st;
    }
    if (req->client_name().size() > 128) return Status::invalid("client_name longer than 128 bytes");
    s.client_name = req->client_name();
    Result<Layout> layout = layout_from_proto(req->layout());
    if (!layout.ok()) return layout.status();
    s.layout = layout.value();
    if (req->cameras_size() > 0) {
      Result<std::vector<NamedCamera>> cameras = cameras_from_proto(req->cameras());
      if (!cameras.ok()) return cameras.status();
      s.cameras = std::move(cameras.value());
    } else {
      s.cameras = default_cameras();
    }
    if (req->has_quality()) {
      Result<ViewerQuality> q = from_proto(req->quality());
      if (!q.ok()) return q.status();
      s.quality = q.value();
    }
    Result<std::vector<render::ViewMode>> view_modes = view_modes_from_proto(req->view_modes());
    if (!view_modes.ok()) return view_modes.status();
    s.view_modes = view_modes.value();
    if (Status st = overlays_from_proto(req->overlays(), &s); !st.ok()) return st;
    if (Status st = check_viewer(s); !st.ok()) return st;
    to_proto(viewers_.open(std::move(s)), out);
    return {};
  });
}

ModelerService::Unary* ModelerService::CloseViewer(Ctx* ctx, const v1::CloseViewerRequest* req,
                                                   v1::CloseViewerResponse*) {
  return unary(auth_, ctx, [&] { return viewers_.close(req->viewer_id()); });
}

ModelerService::Unary* ModelerService::GetViewer(Ctx* ctx, const v1::GetViewerRequest* req,
                                                 v1::ViewerState* out) {
  return unary(auth_, ctx, [&] { return state_reply(viewers_.get(req->viewer_id()), out); });
}

ModelerService::Unary* ModelerService::UpdateViewer(Ctx* ctx, const v1::UpdateViewerRequest* req,
                                                    v1::ViewerState* out) {
  return unary(auth_, ctx, [&] {
    if (req->set_selected() && req->selected() != 0 && !host_.snapshot()->find(req->selected())) {
      return grpc::Status(grpc::StatusCode::NOT_FOUND, "cannot select node " +
                                                           std::to_string(req->selected()) +
                                                           ": no such node");
    }
    // Applied to a copy: the first field that is refused leaves the viewer as it was.
    auto edit = [req](ViewerState& s) -> Status {
      if (req->set_size()) {
        if (Status st = check_image_size(req->width(), req->height(), "viewer"); !st.ok()) return st;
        s.width = int(req->width());
        s.height = int(req->height());
      }
      if (req->set_layout()) {
        Result<Layout> l = layout_from_proto(req->layout());
        if (!l.ok()) return l.status();
        s.layout = l.value();
      }
      if (req->set_cameras()) {
        Result<std::vector<NamedCamera>> cameras = cameras_from_proto(req->cameras());
        if (!cameras.ok()) return cameras.status();
        s.cameras = std::move(cameras.value());
      }
      if (req->set_mode()) {
        Result<ViewerMode> mode = viewer_mode_from_proto(req->mode());
        if (!mode.ok()) return mode.status();
        s.mode = mode.value();
      }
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
        if (Status st = overlays_from_proto(req->overlays(), &s); !st.ok()) return st;
      }
      if (req->set_selected()) s.selected = req->selected();
      if (req->set_quality()) {
        Result<ViewerQuality> q = from_proto(req->quality());
        if (!q.ok()) return q.status();
        s.quality = q.value();
      }
      if (req->set_view_modes()) {
        Result<std::vector<render::ViewMode>> modes = view_modes_from_proto(req->view_modes());
        if (!modes.ok()) return modes.status();
        s.view_modes = modes.value();
      }
      return check_viewer(s);
    };
    return state_reply(viewers_.update(req->viewer_id(), edit, req->interacting()), out);
  });
}

grpc::ServerWriteReactor<v1::Frame>* ModelerService::SubscribeFrames(
    Ctx* ctx, const v1::SubscribeFramesRequest* req) {
  return stream<v1::Frame>(auth_, ctx, [&] {
    return new FrameStreamReactor(viewers_, engine_, req->viewer_id(), req->keep_viewer(),
                                  req->max_unacked());
  });
}

ModelerService::Unary* ModelerService::AckFrames(Ctx* ctx, const v1::AckFramesRequest* req,
                                                 v1::AckFramesResponse*) {
  return unary(auth_, ctx, [&] { return viewers_.ack(req->viewer_id(), req->sequence()); });
}

ModelerService::Unary* ModelerService::FrameSelection(Ctx* ctx,
                                                      const v1::FrameSelectionRequest* req,
                                                      v1::ViewerState* out) {
  return unary(auth_, ctx, [&] {
    Result<ViewerState> current = viewers_.get(req->viewer_id());
    if (!current.ok()) return to_grpc(current.status());
    const uint32_t selected = current.value().selected;
    if (!selected) return grpc::Status(grpc::StatusCode::FAILED_PRECONDITION, "nothing is selected");
    const uint32_t index = req->camera_index();
    if (index >= current.value().cameras.size()) {
      return invalid("camera_index " + std::to_string(index) + " is beyond the viewer's " +
                     std::to_string(current.value().cameras.size()) + " cameras");
    }
    FlatSnapshot snap = host_.flat_snapshot();
    if (!snap.scene->find(selected)) {
      return grpc::Status(grpc::StatusCode::NOT_FOUND, "the selected node no longer exists");
    }
    // The ball around the selection's box where the flattened scene bounds it (an
    // imported grid's box, a group of objects); else around its origin, sized by the
    // field there.
    glm::vec3 center = scene::manipulator_center(*snap.scene, selected);
    float radius = 0;
    if (const auto ball = selection_ball(*snap.scene, *snap.flat, selected)) {
      center = ball->first;
      radius = ball->second;
    } else {
      const float depth = -sdf::evaluate_distance(snap.flat->program, center).distance;
      radius = std::clamp(depth, 0.5f, 1000.0f) * kSelectionSizeFactor;
    }
    auto frame = [&](ViewerState& st) -> Status {
      if (index >= st.cameras.size()) return Status::invalid("the viewer's cameras changed");
      // The cell that shows this camera sets the aspect; a camera beyond the layout's
      // cells is framed for the whole viewer.
      const std::vector<CellRect> cells =
          layout_rects(st.layout, st.width, st.height, st.split_x, st.split_y);
      const CellRect cell = index < cells.size() ? cells[index] : CellRect{0, 0, st.width, st.height};
      scene::Camera& c = st.cameras[index].camera;
      c = scene::frame_ball(c, center, radius, float(cell.width) / float(cell.height));
      return {};
    };
    return state_reply(viewers_.update(req->viewer_id(), frame, false), out);
  });
}

}  // namespace dfm::rpc
