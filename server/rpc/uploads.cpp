// Uploads (mesh_jobs.h): the per-client store and the UploadStream call.
#include <chrono>
#include <memory>
#include <mutex>
#include <string>
#include <utility>

#include "rpc/mesh_jobs.h"
#include "rpc/proto_convert.h"

namespace dfm::rpc {

using scene::Result;
using scene::Status;
using Clock = std::chrono::steady_clock;

// -- uploads --------------------------------------------------------------------------

UploadStore::UploadStore() : sweeper_([this] { sweep(); }) {}

UploadStore::~UploadStore() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
  }
  cv_.notify_all();
  sweeper_.join();
}

void UploadStore::sweep() {
  std::unique_lock<std::mutex> lock(mutex_);
  while (!stopping_) {
    cv_.wait_for(lock, std::chrono::seconds(1));
    expire_locked();
  }
}

void UploadStore::expire_locked() {
  const auto now = Clock::now();
  for (auto it = uploads_.begin(); it != uploads_.end();) {
    const Upload& u = it->second;
    const auto lifetime = u.data.size() == u.total
                              ? std::chrono::duration_cast<Clock::duration>(kUploadLifetime)
                              : std::chrono::duration_cast<Clock::duration>(kUploadIdleLifetime);
    it = now - u.touched > lifetime ? uploads_.erase(it) : std::next(it);
  }
}

Result<std::string> UploadStore::begin(const std::string& file_name, uint64_t total_bytes,
                                       const std::string& client) {
  if (file_name.empty() || file_name.size() > 255) return Status::invalid("file_name must be 1..255 bytes");
  if (total_bytes == 0) return Status::invalid("total_bytes is 0: the file is empty");
  if (total_bytes > kMaxUploadBytes) {
    return Status::invalid("uploads are at most " + std::to_string(kMaxUploadBytes >> 20) +
                           " MiB; this one is " + std::to_string(total_bytes) + " bytes");
  }
  std::lock_guard<std::mutex> lock(mutex_);
  expire_locked();
  size_t mine = 0;
  uint64_t claimed = 0;
  for (const auto& [id, u] : uploads_) {
    if (u.client != client) continue;
    ++mine;
    claimed += u.total;
  }
  if (mine >= kMaxUploadsPerClient) {
    return Status::precondition("this client has " + std::to_string(mine) +
                                " uploads in progress, the most one client may have (" +
                                std::to_string(kMaxUploadsPerClient) +
                                "); finish one, or an unfinished one goes 30 s after its last chunk");
  }
  if (claimed + total_bytes > kMaxUploadClaimPerClient) {
    return Status::precondition("this client's uploads would hold " +
                                std::to_string(claimed + total_bytes) + " bytes; one client may hold " +
                                std::to_string(kMaxUploadClaimPerClient >> 20) + " MiB at a time");
  }
  if (uploads_.size() >= kMaxUploads) {
    return Status::precondition("the server holds " + std::to_string(kMaxUploads) +
                                " uploads of all its clients, its limit; try again shortly");
  }
  const std::string id = "upload-" + std::to_string(next_++);
  Upload u;
  u.file_name = file_name;
  u.total = total_bytes;
  u.client = client;
  u.touched = Clock::now();
  uploads_[id] = std::move(u);
  return id;
}

Result<uint64_t> UploadStore::append(const std::string& id, uint64_t offset, const std::string& data) {
  if (data.size() > kMaxUploadChunkBytes) {
    return Status::invalid("a chunk is at most " + std::to_string(kMaxUploadChunkBytes >> 20) + " MiB");
  }
  std::lock_guard<std::mutex> lock(mutex_);
  expire_locked();
  auto it = uploads_.find(id);
  if (it == uploads_.end()) return Status::not_found("no upload '" + id + "' (expired?)");
  Upload& u = it->second;
  if (offset != u.data.size()) {
    return Status::invalid("chunk at offset " + std::to_string(offset) + ", expected " +
                           std::to_string(u.data.size()));
  }
  if (u.data.size() + data.size() > u.total) {
    return Status::invalid("the chunks exceed the upload's total_bytes " + std::to_string(u.total));
  }
  if (!data.empty() && u.data.capacity() < u.total) u.data.reserve(size_t(u.total));
  u.data += data;
  u.touched = Clock::now();
  return uint64_t(u.data.size());
}

void UploadStore::abandon(const std::string& id) {
  Upload gone;  // freed outside the lock
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = uploads_.find(id);
  if (it == uploads_.end()) return;
  gone = std::move(it->second);
  uploads_.erase(it);
}

UploadStore::Stats UploadStore::stats() {
  std::lock_guard<std::mutex> lock(mutex_);
  expire_locked();
  Stats out;
  out.count = uploads_.size();
  for (const auto& [id, u] : uploads_) out.bytes += u.data.capacity();
  return out;
}

Result<UploadStore::Upload> UploadStore::take(const std::string& id) {
  std::lock_guard<std::mutex> lock(mutex_);
  expire_locked();
  auto it = uploads_.find(id);
  if (it == uploads_.end()) return Status::not_found("no upload '" + id + "' (expired?)");
  if (it->second.data.size() != it->second.total) {
    return Status::invalid("upload '" + id + "' has " + std::to_string(it->second.data.size()) +
                           " of " + std::to_string(it->second.total) + " bytes");
  }
  Upload u = std::move(it->second);
  uploads_.erase(it);
  return u;
}

namespace {

// UploadStream: reads messages into one upload; the stream's end decides its fate.
class UploadReactor final : public grpc::ServerReadReactor<v1::UploadStreamRequest> {
 public:
  UploadReactor(UploadStore& store, v1::BeginUploadResponse* out, std::string client)
      : store_(store), out_(out), client_(std::move(client)) {
    StartRead(&message_);
  }
  void OnReadDone(bool ok) override {
    std::lock_guard<std::mutex> lock(mutex_);
    if (finished_) return;
    if (!ok) return end_locked();
    if (id_.empty()) {
      Result<std::string> id = store_.begin(message_.file_name(), message_.total_bytes(), client_);
      if (!id.ok()) return finish_locked(to_grpc(id.status()));
      id_ = id.value();
      claimed_ = message_.total_bytes();
    } else if (!message_.file_name().empty() || message_.total_bytes() != 0) {
      return finish_locked({grpc::StatusCode::INVALID_ARGUMENT,
                            "only the first UploadStream message names the file and its size"});
    }
    if (!message_.data().empty()) {
      Result<uint64_t> r = store_.append(id_, received_, message_.data());
      if (!r.ok()) return finish_locked(to_grpc(r.status()));
      received_ = r.value();
    }
    message_.Clear();
    StartRead(&message_);
  }
  void OnCancel() override {
    std::lock_guard<std::mutex> lock(mutex_);
    cancelled_ = true;
    if (!id_.empty() && !complete_) store_.abandon(id_);
  }
  void OnDone() override {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!id_.empty() && !complete_) store_.abandon(id_);
    }
    delete this;
  }

 private:
  // The client ended its side (or the call broke): complete, or released now.
  void end_locked() {
    if (id_.empty()) {
      return finish_locked({grpc::StatusCode::INVALID_ARGUMENT,
                            "the upload stream ended before its first message"});
    }
    if (cancelled_) return finish_locked(grpc::Status::CANCELLED);
    if (received_ != claimed_) {
      return finish_locked({grpc::StatusCode::INVALID_ARGUMENT,
                            "the upload stream ended after " + std::to_string(received_) +
                                " bytes of the " + std::to_string(claimed_) +
                                " it announced; nothing was kept"});
    }
    complete_ = true;
    out_->set_upload_id(id_);
    finish_locked(grpc::Status::OK);
  }
  void finish_locked(const grpc::Status& status) {
    if (finished_) return;
    finished_ = true;
    if (!status.ok() && !id_.empty() && !complete_) store_.abandon(id_);
    Finish(status);
  }

  UploadStore& store_;
  v1::BeginUploadResponse* out_;
  std::string client_;
  std::mutex mutex_;
  v1::UploadStreamRequest message_;
  std::string id_;
  uint64_t received_ = 0;
  uint64_t claimed_ = 0;
  bool complete_ = false;
  bool cancelled_ = false;
  bool finished_ = false;
};

}  // namespace

grpc::ServerReadReactor<v1::UploadStreamRequest>* MeshJobs::upload_stream(
    v1::BeginUploadResponse* out, std::string client) {
  return new UploadReactor(uploads_, out, std::move(client));
}

}  // namespace dfm::rpc
