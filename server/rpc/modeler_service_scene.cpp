// ModelerService, the scene: reading it, edits, undo and redo, groups, files, and the
// stream of scene events (modeler_service.h).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>
#include <memory>
#include <string>
#include <mutex>
#include <utility>
#include <vector>

#include <google/protobuf/stubs/logging.h>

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

// Scene files stream in and out in chunks of this size.
constexpr size_t kFileChunkBytes = size_t(1) << 20;
// Loading a file needs about this many times its size at the peak (the text, the parsed
// values and the scene they become).
constexpr uint64_t kLoadMemoryFactor = 3;

// MemAvailable of /proc/meminfo in bytes; 0 when unknown (then nothing is refused for it).
uint64_t available_memory_bytes() {
  std::FILE* f = std::fopen("/proc/meminfo", "r");
  if (!f) return 0;
  char line[256];
  unsigned long long kib = 0;
  while (std::fgets(line, sizeof line, f))
    if (std::sscanf(line, "MemAvailable: %llu kB", &kib) == 1) break;
  std::fclose(f);
  return uint64_t(kib) * 1024;
}

// Refuses a file of `bytes` the server has no memory to load (RESOURCE_EXHAUSTED, naming
// both numbers).
grpc::Status check_file_memory(uint64_t bytes) {
  const uint64_t free = available_memory_bytes();
  if (free == 0 || bytes * kLoadMemoryFactor <= free) return grpc::Status::OK;
  return {grpc::StatusCode::RESOURCE_EXHAUSTED,
          "a scene file of " + std::to_string(bytes) + " bytes needs about " +
              std::to_string(bytes * kLoadMemoryFactor) + " bytes of memory to load; the server has " +
              std::to_string(free) + " bytes available"};
}

// SaveSceneStream: the file, saved once, written in chunks.
class SaveStreamReactor final : public grpc::ServerWriteReactor<v1::SceneFileChunk> {
 public:
  explicit SaveStreamReactor(const SceneHost& host) {
    content_ = host.save(&revision_);  // serialized from a snapshot, outside the host's lock
    next();
  }
  void OnWriteDone(bool ok) override {
    if (!ok) return Finish(grpc::Status(grpc::StatusCode::CANCELLED, "the client went away"));
    next();
  }
  void OnDone() override { delete this; }

 private:
  void next() {
    if (started_ && at_ >= content_.size()) return Finish(grpc::Status::OK);
    message_.Clear();
    if (!started_) {
      started_ = true;
      message_.set_total_bytes(content_.size());
      message_.set_revision(revision_);
    }
    const size_t n = std::min(kFileChunkBytes, content_.size() - at_);
    message_.set_data(content_.data() + at_, n);
    at_ += n;
    message_.set_last(at_ >= content_.size());
    StartWrite(&message_);
  }
  std::string content_;
  uint64_t revision_ = 0;
  size_t at_ = 0;
  bool started_ = false;
  v1::SceneFileChunk message_;
};

// LoadSceneStream: gathers the file, loads it when the client ends the stream; a stream
// that breaks or is cancelled first loads nothing and frees what it held.
class LoadStreamReactor final : public grpc::ServerReadReactor<v1::LoadSceneChunk> {
 public:
  LoadStreamReactor(SceneHost& host, v1::EditResponse* out, std::atomic<int>& streams,
                    std::atomic<size_t>& stream_bytes)
      : host_(host), out_(out), streams_(streams), stream_bytes_(stream_bytes) {
    ++streams_;
    StartRead(&message_);
  }
  void OnReadDone(bool ok) override {
    std::lock_guard<std::mutex> lock(mutex_);
    if (finished_) return;
    if (!ok) return end_locked();
    if (first_) {
      first_ = false;
      origin_ = from_proto(message_.origin());
      total_ = message_.total_bytes();
      if (total_) {
        if (grpc::Status st = check_file_memory(total_); !st.ok()) return finish_locked(st);
        content_.reserve(size_t(total_));
      }
    }
    if (total_ && content_.size() + message_.data().size() > total_) {
      return finish_locked(grpc::Status(grpc::StatusCode::INVALID_ARGUMENT,
                                        "the chunks exceed the announced total_bytes " +
                                            std::to_string(total_)));
    }
    const size_t before = content_.capacity();
    content_ += message_.data();
    // Without a total, the memory check runs as the file grows (every 64 MiB).
    if (!total_ && (content_.size() >> 26) != ((content_.size() - message_.data().size()) >> 26)) {
      if (grpc::Status st = check_file_memory(content_.size()); !st.ok()) return finish_locked(st);
    }
    account(content_.capacity() - before);
    message_.Clear();
    StartRead(&message_);
  }
  void OnCancel() override {
    std::lock_guard<std::mutex> lock(mutex_);
    cancelled_ = true;
  }
  void OnDone() override {
    release();
    --streams_;
    delete this;
  }

 private:
  void end_locked() {
    if (cancelled_) return finish_locked(grpc::Status::CANCELLED);
    if (total_ && content_.size() != total_) {
      return finish_locked(grpc::Status(grpc::StatusCode::INVALID_ARGUMENT,
                                        "the stream ended after " + std::to_string(content_.size()) +
                                            " of the " + std::to_string(total_) +
                                            " bytes announced; nothing was loaded"));
    }
    const Result<uint64_t> r = host_.load(content_, origin_);
    release();
    finish_locked(reply(r, [this](uint64_t revision) { out_->set_revision(revision); }));
  }
  void finish_locked(const grpc::Status& status) {
    if (finished_) return;
    finished_ = true;
    release();
    Finish(status);
  }
  void account(size_t more) {
    held_ += more;
    stream_bytes_ += more;
  }
  void release() {
    stream_bytes_ -= held_;
    held_ = 0;
    std::string().swap(content_);
  }
  SceneHost& host_;
  v1::EditResponse* out_;
  std::atomic<int>& streams_;
  std::atomic<size_t>& stream_bytes_;
  std::mutex mutex_;
  v1::LoadSceneChunk message_;
  std::string content_;
  size_t held_ = 0;
  EditOrigin origin_;
  uint64_t total_ = 0;
  bool first_ = true;
  bool cancelled_ = false;
  bool finished_ = false;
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

// protobuf's log handler, rate-limited: a request that does not parse (invalid UTF-8 in a
// LoadScene's content, say) makes protobuf log one line each, so a client could fill the
// log at its request rate. Each message site prints at most once a second, and the next
// line it prints says how many were left out. protobuf takes a plain function, so the
// counters must live in a static: the one piece of process-wide mutable state here, and
// protobuf's own hook is process-wide too.
void limited_protobuf_log(google::protobuf::LogLevel level, const char* filename, int line,
                          const std::string& message) {
  struct Site {
    std::chrono::steady_clock::time_point last{};
    uint64_t dropped = 0;
  };
  static std::mutex mutex;
  static std::map<std::pair<std::string, int>, Site> sites;
  const auto now = std::chrono::steady_clock::now();
  uint64_t dropped = 0;
  {
    std::lock_guard<std::mutex> lock(mutex);
    if (sites.size() > 1024) sites.clear();  // bounded whatever logs
    Site& site = sites[{filename ? filename : "", line}];
    if (site.last != std::chrono::steady_clock::time_point{} &&
        now - site.last < std::chrono::seconds(1)) {
      ++site.dropped;
      return;
    }
    site.last = now;
    dropped = site.dropped;
    site.dropped = 0;
  }
  static const char* const kLevels[] = {"INFO", "WARNING", "ERROR", "FATAL"};
  std::fprintf(stderr, "[libprotobuf %s %s:%d] %s%s\n", kLevels[std::clamp(int(level), 0, 3)],
               filename ? filename : "?", line, message.c_str(),
               dropped ? (" (" + std::to_string(dropped) + " more like it in the last second(s) not shown)").c_str()
                       : "");
}

}  // namespace

void limit_protobuf_logs() { google::protobuf::SetLogHandler(&limited_protobuf_log); }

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
      if (!spec) {
        // The echo is cut: a long name would make the status too big for its header and
        // turn INVALID_ARGUMENT into RESOURCE_EXHAUSTED.
        const std::string& name = req->kind_name();
        return invalid("unknown node kind '" + name.substr(0, 64) +
                       (name.size() > 64 ? "...' (" + std::to_string(name.size()) + " bytes)" : "'"));
      }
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

grpc::ServerWriteReactor<v1::SceneFileChunk>* ModelerService::SaveSceneStream(
    Ctx* ctx, const v1::SaveSceneRequest*) {
  return stream<v1::SceneFileChunk>(auth_, ctx, [&] { return new SaveStreamReactor(host_); });
}

grpc::ServerReadReactor<v1::LoadSceneChunk>* ModelerService::LoadSceneStream(
    Ctx* ctx, v1::EditResponse* out) {
  return read_stream<v1::LoadSceneChunk>(
      auth_, ctx, [&] { return new LoadStreamReactor(host_, out, file_streams_, file_stream_bytes_); });
}

ModelerService::Unary* ModelerService::ClearScene(Ctx* ctx, const v1::ClearSceneRequest* req,
                                                  v1::EditResponse* out) {
  return unary(auth_, ctx, [&] {
    return edit_reply(host_.clear(req->lights(), from_proto(req->origin())), out);
  });
}

grpc::ServerWriteReactor<v1::SceneEvent>* ModelerService::SubscribeScene(
    Ctx* ctx, const v1::SubscribeSceneRequest*) {
  return stream<v1::SceneEvent>(auth_, ctx,
                                [&] { return new SceneEventReactor(host_, scene_subscribers_); });
}

}  // namespace dfm::rpc
