// ModelerService, the scene: reading it, edits, undo and redo, groups, files, and the
// stream of scene events (modeler_service.h).
#include <memory>
#include <mutex>
#include <utility>
#include <vector>

#include "rpc/modeler_service.h"

namespace dfm::rpc {

using scene::Result;

namespace {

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

// The reply to an edit: its revision.
grpc::Status edit_reply(const Result<uint64_t>& r, v1::EditResponse* out) {
  return reply(r, [out](uint64_t revision) { out->set_revision(revision); });
}

grpc::Status undo_reply(const Result<UndoResult>& r, v1::UndoResponse* out) {
  return reply(r, [out](const UndoResult& u) {
    out->set_revision(u.revision);
    out->set_label(u.label);
  });
}

}  // namespace

grpc::Status ModelerService::add_reply(const Result<AddResult>& r, EditOrigin origin,
                                       v1::AddNodeResponse* out) {
  return reply(r, [&](const AddResult& a) {
    note_origin(origin);
    out->set_revision(a.revision);
    out->set_id(a.id);
    to_proto(a.node, out->mutable_node());
  });
}

ModelerService::Unary* ModelerService::GetScene(Ctx* ctx, const v1::GetSceneRequest*,
                                                v1::Scene* out) {
  return unary(auth_, ctx, [&] {
    to_proto(*host_.snapshot(), out);
    out->set_undo_label(host_.undo_label());
    out->set_redo_label(host_.redo_label());
    return grpc::Status::OK;
  });
}

ModelerService::Unary* ModelerService::GetNode(Ctx* ctx, const v1::GetNodeRequest* req,
                                               v1::Node* out) {
  return unary(auth_, ctx, [&] {
    auto snap = host_.snapshot();
    const scene::Node* n = snap->find(req->id());
    if (!n) return grpc::Status(grpc::StatusCode::NOT_FOUND, "no node with id " + std::to_string(req->id()));
    to_proto(*n, out);
    return grpc::Status::OK;
  });
}

ModelerService::Unary* ModelerService::AddNode(Ctx* ctx, const v1::AddNodeRequest* req,
                                               v1::AddNodeResponse* out) {
  return unary(auth_, ctx, [&] {
    const scene::KindSpec* spec = nullptr;
    if (req->kind_of_case() == v1::AddNodeRequest::kKindName) {
      spec = scene::find_kind(req->kind_name());
      if (!spec) return invalid("unknown node kind '" + req->kind_name() + "'");
    } else if (req->kind_of_case() == v1::AddNodeRequest::kKind) {
      spec = scene::find_kind(scene::NodeKind(uint32_t(req->kind())));
      if (!spec) return invalid("unknown node kind " + std::to_string(int(req->kind())));
    } else {
      return invalid("AddNode needs a kind or a kind_name");
    }
    scene::AddNodeRequest add;
    add.kind = spec->kind;
    add.parent = req->parent();
    add.index = req->index();
    add.name = req->name();
    add.params = from_proto(req->params());
    add.adopt.assign(req->adopt().begin(), req->adopt().end());
    const EditOrigin origin = from_proto(req->origin());
    return add_reply(host_.add_node(add, origin), origin, out);
  });
}

ModelerService::Unary* ModelerService::DeleteNode(Ctx* ctx, const v1::DeleteNodeRequest* req,
                                                  v1::EditResponse* out) {
  return unary(auth_, ctx, [&] {
    return edit_reply(host_.delete_node(req->id(), req->subtree(), from_proto(req->origin())), out);
  });
}

ModelerService::Unary* ModelerService::SetParams(Ctx* ctx, const v1::SetParamsRequest* req,
                                                 v1::EditResponse* out) {
  return unary(auth_, ctx, [&] {
    const EditOrigin origin = from_proto(req->origin());
    Result<uint64_t> r = host_.set_params(req->id(), from_proto(req->params()), origin);
    if (r.ok()) note_origin(origin);
    return edit_reply(r, out);
  });
}

ModelerService::Unary* ModelerService::RenameNode(Ctx* ctx, const v1::RenameNodeRequest* req,
                                                  v1::EditResponse* out) {
  return unary(auth_, ctx, [&] {
    return edit_reply(host_.rename(req->id(), req->name(), from_proto(req->origin())), out);
  });
}

ModelerService::Unary* ModelerService::MoveNode(Ctx* ctx, const v1::MoveNodeRequest* req,
                                                v1::EditResponse* out) {
  return unary(auth_, ctx, [&] {
    return edit_reply(host_.move_node(req->id(), req->new_parent(), req->index(),
                                      from_proto(req->origin())),
                      out);
  });
}

ModelerService::Unary* ModelerService::SetRenderSettings(Ctx* ctx,
                                                         const v1::SetRenderSettingsRequest* req,
                                                         v1::EditResponse* out) {
  return unary(auth_, ctx, [&] {
    return edit_reply(
        host_.set_render_settings(from_proto(req->settings()), from_proto(req->origin())), out);
  });
}

ModelerService::Unary* ModelerService::Undo(Ctx* ctx, const v1::UndoRequest* req,
                                            v1::UndoResponse* out) {
  return unary(auth_, ctx, [&] { return undo_reply(host_.undo(from_proto(req->origin())), out); });
}

ModelerService::Unary* ModelerService::Redo(Ctx* ctx, const v1::RedoRequest* req,
                                            v1::UndoResponse* out) {
  return unary(auth_, ctx, [&] { return undo_reply(host_.redo(from_proto(req->origin())), out); });
}

ModelerService::Unary* ModelerService::BeginGroup(Ctx* ctx, const v1::BeginGroupRequest* req,
                                                  v1::GroupResponse* out) {
  return unary(auth_, ctx, [&] {
    if (req->label().size() > 256) return invalid("group label longer than 256 bytes");
    out->set_revision(host_.begin_group(req->label(), from_proto(req->origin())));
    return grpc::Status::OK;
  });
}

ModelerService::Unary* ModelerService::EndGroup(Ctx* ctx, const v1::EndGroupRequest* req,
                                                v1::GroupResponse* out) {
  return unary(auth_, ctx, [&] {
    out->set_revision(host_.end_group(from_proto(req->origin())));
    return grpc::Status::OK;
  });
}

ModelerService::Unary* ModelerService::SaveScene(Ctx* ctx, const v1::SaveSceneRequest*,
                                                 v1::SaveSceneResponse* out) {
  return unary(auth_, ctx, [&] {
    uint64_t revision = 0;
    out->set_content(host_.save(&revision));
    out->set_revision(revision);
    return grpc::Status::OK;
  });
}

ModelerService::Unary* ModelerService::LoadScene(Ctx* ctx, const v1::LoadSceneRequest* req,
                                                 v1::EditResponse* out) {
  return unary(auth_, ctx, [&] {
    return edit_reply(host_.load(req->content(), from_proto(req->origin())), out);
  });
}

grpc::ServerWriteReactor<v1::SceneEvent>* ModelerService::SubscribeScene(
    Ctx* ctx, const v1::SubscribeSceneRequest*) {
  return stream<v1::SceneEvent>(auth_, ctx,
                                [&] { return new SceneEventReactor(host_, scene_subscribers_); });
}

}  // namespace dfm::rpc
