// Meshes in and out over gRPC (dfm.proto "Meshes in and out", §5.11): chunked uploads, and
// the import and export jobs that stream their progress. Jobs run on a worker thread of
// their own (the CPU evaluator and CGAL), beside the render thread and the distance
// queries, so other clients keep working; cancelling the call cancels the job. The uploads
// are in uploads.cpp.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <map>
#include <mutex>
#include <string>
#include <thread>

#include "dfm.grpc.pb.h"
#include "rpc/scene_host.h"
#include "rpc/work_queue.h"

namespace dfm::rpc {

constexpr size_t kMaxUploadBytes = size_t(512) << 20;
constexpr size_t kMaxUploadChunkBytes = size_t(4) << 20;
// Per client (UploadStore's client key), so one client cannot exhaust them for others.
constexpr size_t kMaxUploadsPerClient = 4;
constexpr size_t kMaxUploadClaimPerClient = size_t(1) << 30;  // total_bytes of its uploads
constexpr size_t kMaxUploads = 64;                             // all clients together
// An incomplete upload with no chunk for this long is abandoned (its client is gone);
// a complete one waits this long for its job.
constexpr std::chrono::seconds kUploadIdleLifetime{30};
constexpr std::chrono::minutes kUploadLifetime{10};
constexpr size_t kJobChunkBytes = size_t(1) << 20;  // export results, per message

// Files on their way in, by upload id. Each upload belongs to a client (the key the
// service derives from the call: the `dfm-client-id` metadata, else the peer address) and
// counts against that client's limits only. An upload's memory is reserved once, at its
// first chunk, for exactly total_bytes (no growth doubling). A thread of its own sweeps
// expired uploads every second, so an abandoned one goes without any further call.
class UploadStore {
 public:
  UploadStore();
  ~UploadStore();
  UploadStore(const UploadStore&) = delete;
  UploadStore& operator=(const UploadStore&) = delete;

  scene::Result<std::string> begin(const std::string& file_name, uint64_t total_bytes,
                                   const std::string& client = {});
  scene::Result<uint64_t> append(const std::string& id, uint64_t offset, const std::string& data);
  // Drops an upload now (its stream ended unfinished); unknown ids are ignored.
  void abandon(const std::string& id);
  struct Upload {
    std::string file_name;
    uint64_t total = 0;
    std::string data;
    std::string client;
    std::chrono::steady_clock::time_point touched;
  };
  // Removes and returns a complete upload.
  scene::Result<Upload> take(const std::string& id);
  // Uploads held and the memory they hold (GetServerInfo; tests).
  struct Stats {
    size_t count = 0;
    size_t bytes = 0;
  };
  Stats stats();

 private:
  void expire_locked();
  void sweep();
  std::mutex mutex_;
  std::condition_variable cv_;
  bool stopping_ = false;
  std::map<std::string, Upload> uploads_;
  uint64_t next_ = 1;
  std::thread sweeper_;
};

class MeshJobs {
 public:
  explicit MeshJobs(SceneHost& host) : host_(host) {}
  ~MeshJobs() { jobs_.shutdown(); }

  UploadStore& uploads() { return uploads_; }
  grpc::ServerWriteReactor<v1::JobUpdate>* import_mesh(const v1::ImportMeshRequest& req);
  grpc::ServerWriteReactor<v1::JobUpdate>* export_mesh(const v1::ExportMeshRequest& req);
  // UploadStream: one upload in one client-streaming call (dfm.proto), owned by `client`.
  grpc::ServerReadReactor<v1::UploadStreamRequest>* upload_stream(v1::BeginUploadResponse* out,
                                                                  std::string client);

 private:
  SceneHost& host_;
  UploadStore uploads_;
  WorkQueue jobs_{1};  // one job at a time: CGAL and the evaluator use every core
};

}  // namespace dfm::rpc
