// Meshes in and out over gRPC (dfm.proto "Meshes in and out", §5.11): chunked uploads, and
// the import and export jobs that stream their progress. Jobs run on a worker thread of
// their own (the CPU evaluator and CGAL), beside the render thread and the distance
// queries, so other clients keep working; cancelling the call cancels the job.
#pragma once

#include <atomic>
#include <chrono>
#include <map>
#include <mutex>
#include <string>

#include "dfm.grpc.pb.h"
#include "rpc/scene_host.h"
#include "rpc/work_queue.h"

namespace dfm::rpc {

constexpr size_t kMaxUploadBytes = size_t(512) << 20;
constexpr size_t kMaxUploadChunkBytes = size_t(4) << 20;
constexpr size_t kMaxUploads = 8;
constexpr std::chrono::minutes kUploadLifetime{10};
constexpr size_t kJobChunkBytes = size_t(1) << 20;  // export results, per message

// Files on their way in, by upload id.
class UploadStore {
 public:
  scene::Result<std::string> begin(const std::string& file_name, uint64_t total_bytes);
  scene::Result<uint64_t> append(const std::string& id, uint64_t offset, const std::string& data);
  struct Upload {
    std::string file_name;
    uint64_t total = 0;
    std::string data;
    std::chrono::steady_clock::time_point touched;
  };
  // Removes and returns a complete upload.
  scene::Result<Upload> take(const std::string& id);

 private:
  void expire_locked();
  std::mutex mutex_;
  std::map<std::string, Upload> uploads_;
  uint64_t next_ = 1;
};

class MeshJobs {
 public:
  explicit MeshJobs(SceneHost& host) : host_(host) {}
  ~MeshJobs() { jobs_.shutdown(); }

  UploadStore& uploads() { return uploads_; }
  grpc::ServerWriteReactor<v1::JobUpdate>* import_mesh(const v1::ImportMeshRequest& req);
  grpc::ServerWriteReactor<v1::JobUpdate>* export_mesh(const v1::ExportMeshRequest& req);

 private:
  SceneHost& host_;
  UploadStore uploads_;
  WorkQueue jobs_{1};  // one job at a time: CGAL and the evaluator use every core
};

}  // namespace dfm::rpc
