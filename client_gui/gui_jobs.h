// Mesh import and export jobs from the GUI (§5.11): each runs on a thread of its own with
// its own channel, so a long export never holds up the command thread; progress and the
// result come back to the UI thread through the connection's UI queue.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "connection.h"

namespace dfm::gui {

struct JobState {
  bool running = false;
  float progress = 0.0f;
  std::string stage;
  std::string result;  // a sentence for the page once done (or the error)
  bool error = false;
  uint32_t imported_node = 0;  // a finished import's new node
};

class MeshJob {
 public:
  explicit MeshJob(Connection& connection) : connection_(connection) {}
  ~MeshJob();
  MeshJob(const MeshJob&) = delete;
  MeshJob& operator=(const MeshJob&) = delete;

  // Exports into `path` (written on the job thread).
  void start_export(v1::ExportMeshRequest request, std::string path);
  // Uploads `path` in chunks, then imports it.
  void start_import(std::string path, v1::ImportMeshRequest request);
  void cancel();
  const JobState& state() const { return state_; }  // UI thread

 private:
  void launch(std::function<void(v1::Modeler::Stub&, grpc::ClientContext&)> body);
  void post(std::function<void(JobState&)> change);
  // Reads a job's stream to its end: progress goes to the page, the result to *done.
  grpc::Status read_job(std::unique_ptr<grpc::ClientReader<v1::JobUpdate>> reader,
                        v1::JobUpdate* done, bool* have_done, std::string* data);

  Connection& connection_;
  JobState state_;
  std::thread thread_;
  std::mutex mutex_;
  grpc::ClientContext* ctx_ = nullptr;  // of the running job's stream, under mutex_
  std::atomic<bool> cancelled_{false};
};

}  // namespace dfm::gui
