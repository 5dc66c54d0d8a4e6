// The GUI's link to dfm-server. Nothing here runs on the UI thread except the small
// accessors: every RPC runs on a worker thread, frames are read and decoded on a reader
// thread, and results come back to the UI thread as closures (UiQueue) or through a
// newest-frame-wins mailbox, so the window never waits on the network (issue 4).
//
// Threads: a supervisor (connect, open the viewer, start the streams, ping once a second
// for the round-trip time, reconnect with backoff), a command thread (unary RPCs in
// submission order), an acknowledgement thread (AckFrames pacing) and, per session, a
// frame reader and a scene-event reader.
#pragma once

#include <grpcpp/grpcpp.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "dfm.grpc.pb.h"
#include "frame_decoder.h"

namespace dfm::gui {

using Stub = v1::Modeler::Stub;

// "FAILED_PRECONDITION: nothing to undo": a status in words for the status bar.
std::string describe_status(const grpc::Status& status);

// Closures for the UI thread, run by drain() once per UI frame. `wake` interrupts the UI
// loop's wait (glfwPostEmptyEvent) so a result is shown without waiting for input.
class UiQueue {
 public:
  explicit UiQueue(std::function<void()> wake) : wake_(std::move(wake)) {}
  void post(std::function<void()> fn);
  size_t drain();
  bool empty() const;

 private:
  std::function<void()> wake_;
  mutable std::mutex mutex_;
  std::vector<std::function<void()>> items_;
};

// The newest decoded frame not yet shown; an older one still waiting is dropped (its
// acknowledgement is implied by the newer one's: AckFrames acknowledges "up to").
class FrameMailbox {
 public:
  void put(DecodedFrame frame);
  std::optional<DecodedFrame> take();

 private:
  std::mutex mutex_;
  std::optional<DecodedFrame> frame_;
};

enum class LinkState { kConnecting, kConnected, kDisconnected };

struct LinkStatus {
  LinkState state = LinkState::kConnecting;
  std::string reason;       // why the last attempt failed or the session ended
  double retry_in_s = 0.0;  // while disconnected: time to the next attempt
  double latency_ms = -1.0; // round trip of the last GetServerInfo; -1 unknown
  std::string server;       // "dfm-server 0.1.0, llvmpipe (egl-surfaceless)"
};

// What a new session knows, handed to the UI thread once per (re)connection.
struct SessionInfo {
  uint64_t session = 0;
  v1::ViewerState viewer;
  v1::Catalogue catalogue;
  v1::ServerInfo server;
};

// "HOST:PORT" with a port in 1..65535 (a bracketed IPv6 host is fine): empty when it is
// one, else what is wrong with it, in words for the connect dialog.
std::string check_address(const std::string& address);

struct ConnectionOptions {
  std::string address;
  std::string token;                // sent as `dfm-token` metadata when not empty
  // PEM file with the server's certificate or its CA: TLS with it as the root; empty:
  // plaintext (loopback, or a tunnel).
  std::string certificate;
  std::string client_name = "dfm-gui";
  std::function<void()> wake;       // from any thread: wake the UI loop
};

class Connection {
 public:
  explicit Connection(ConnectionOptions options);
  ~Connection();
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;

  // Handlers, run on the UI thread; install them before start().
  std::function<void(const SessionInfo&)> on_session_started;
  std::function<void(const std::string& reason)> on_session_lost;
  std::function<void(const v1::SceneEvent&)> on_scene_event;

  void start();

  // What the next OpenViewer asks for (size, cameras, layout); the UI keeps it current so
  // a reconnect restores the view.
  void set_open_request(const v1::OpenViewerRequest& request);

  LinkStatus status() const;
  // The server now aimed at (retarget changes it, from the UI thread).
  std::string address() const;
  std::string token() const;
  std::string certificate() const;
  // A channel to the current server with the connection's credentials (mesh jobs open
  // their own).
  std::shared_ptr<grpc::Channel> make_channel() const;
  // Switches to another server: ends the current session (its viewer closes with its
  // streams), and the supervisor connects to `options`' address with its token and
  // certificate at once, without backoff. The client name and wake stay. False, with
  // why, when the certificate cannot be read (nothing changes then).
  bool retarget(const std::string& address, const std::string& token, const std::string& certificate,
                std::string* error);
  std::optional<DecodedFrame> take_frame() { return frames_.take(); }
  // The frame `sequence` of `viewer` was shown: acknowledged on the ack thread.
  void ack(uint32_t viewer, uint64_t sequence);

  // Runs `job` on the command thread after every job submitted before it. A job with the
  // same non-empty `key` still waiting in the queue is replaced in place, newest wins:
  // a drag that outruns the network sends its latest position, not a backlog.
  void submit(std::string key, std::function<void(Stub&)> job);
  // Jobs queued or running.
  size_t pending() const { return pending_.load(); }

  // One unary call on the command thread; `done(status, response)` runs on the UI thread.
  template <typename Request, typename Response, typename Done>
  void call(std::string key,
            grpc::Status (Stub::*method)(grpc::ClientContext*, const Request&, Response*),
            Request request, Done done,
            std::chrono::milliseconds deadline = kCallDeadline) {
    submit(std::move(key), [this, method, request = std::move(request), done = std::move(done),
                            deadline](Stub& stub) {
      Response response;
      const grpc::Status status = invoke(stub, method, request, &response, deadline);
      post_ui([done, status, response = std::move(response)] { done(status, response); });
    });
  }

  // For jobs: a blocking call with the token, a deadline, and cancellation at shutdown.
  template <typename Request, typename Response>
  grpc::Status invoke(Stub& stub,
                      grpc::Status (Stub::*method)(grpc::ClientContext*, const Request&, Response*),
                      const Request& request, Response* response,
                      std::chrono::milliseconds deadline = kCallDeadline) {
    return with_context(deadline, [&](grpc::ClientContext* ctx) { return (stub.*method)(ctx, request, response); });
  }

  // For jobs with a streaming call: runs `call(ctx)` on a context with the token and the
  // deadline, cancelled at shutdown, and returns its status.
  template <typename Call>
  grpc::Status with_context(std::chrono::milliseconds deadline, Call call) {
    grpc::ClientContext ctx;
    prepare(&ctx, deadline);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (stopping_) return grpc::Status(grpc::StatusCode::CANCELLED, "shutting down");
      running_calls_.push_back(&ctx);
    }
    const grpc::Status status = call(&ctx);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      running_calls_.erase(std::find(running_calls_.begin(), running_calls_.end(), &ctx));
    }
    if (status.error_code() == grpc::StatusCode::UNAVAILABLE) check_link_soon();
    return status;
  }

  void post_ui(std::function<void()> fn) { ui_.post(std::move(fn)); }
  size_t drain_ui() { return ui_.drain(); }
  bool ui_empty() const { return ui_.empty(); }

  // Longer than any render the server does for a pick on a software GL (llvmpipe).
  static constexpr std::chrono::milliseconds kCallDeadline{15000};
  // Scene files stream in chunks (SaveSceneStream, LoadSceneStream): a large one over a
  // slow link takes minutes, not seconds.
  static constexpr std::chrono::milliseconds kFileDeadline{600000};

 private:
  struct Job {
    std::string key;
    std::function<void(Stub&)> run;
  };
  struct Session;

  void prepare(grpc::ClientContext* ctx, std::chrono::milliseconds deadline) const;
  void supervise();
  bool open_session(Session* session, std::string* reason);
  void watch_session(Session* session, std::string* reason);
  void close_session(Session* session);
  void read_frames(Session* session);
  void read_scene(Session* session);
  void run_commands();
  void run_acks();
  void check_link_soon();
  void set_status(LinkState state, const std::string& reason, double retry_in_s);
  bool sleep_unless_stopping(std::chrono::milliseconds d);

  // The stub of the current server, for a worker thread (kept alive by the caller).
  std::shared_ptr<Stub> current_stub() const;
  // Builds channel_ and stub_ for options_ (the supervisor, between sessions).
  void build_channel();

  ConnectionOptions options_;       // address, token, certificate under mutex_ once started
  std::string root_pem_;            // the certificate file's contents, under mutex_
  std::shared_ptr<grpc::Channel> channel_;  // replaced only by the supervisor between
  std::shared_ptr<Stub> stub_;              // sessions; read through current_stub()
  std::optional<ConnectionOptions> retarget_;  // a switch the supervisor has yet to make
  std::string root_pem_next_;                  // its certificate's contents
  UiQueue ui_;
  FrameMailbox frames_;

  mutable std::mutex mutex_;
  std::condition_variable cv_;         // supervisor: stop, stream ended, link check
  std::condition_variable jobs_cv_;
  std::condition_variable acks_cv_;
  bool stopping_ = false;
  bool link_check_ = false;
  std::deque<Job> jobs_;
  std::atomic<size_t> pending_{0};
  std::vector<grpc::ClientContext*> running_calls_;  // cancelled at shutdown
  std::optional<std::pair<uint32_t, uint64_t>> ack_;  // newest (viewer, sequence) to send
  v1::OpenViewerRequest open_request_;
  LinkStatus status_;
  uint64_t sessions_ = 0;

  std::thread supervisor_, commands_, acks_;
};

}  // namespace dfm::gui
