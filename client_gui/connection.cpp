#include "connection.h"

#include <algorithm>
#include <cstdio>

namespace dfm::gui {
namespace {

using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

constexpr milliseconds kConnectTimeout{1500};
constexpr milliseconds kPingInterval{1000};
constexpr milliseconds kPingDeadline{3000};
constexpr int kPingFailuresToDrop = 2;  // one lost ping on a busy server is not a dead link
constexpr double kFirstBackoffS = 0.25;
constexpr double kMaxBackoffS = 8.0;

}  // namespace

std::string describe_status(const grpc::Status& st) {
  static const char* const kNames[] = {
      "OK", "CANCELLED", "UNKNOWN", "INVALID_ARGUMENT", "DEADLINE_EXCEEDED", "NOT_FOUND",
      "ALREADY_EXISTS", "PERMISSION_DENIED", "RESOURCE_EXHAUSTED", "FAILED_PRECONDITION",
      "ABORTED", "OUT_OF_RANGE", "UNIMPLEMENTED", "INTERNAL", "UNAVAILABLE", "DATA_LOSS",
      "UNAUTHENTICATED"};
  const int code = int(st.error_code());
  std::string out = code >= 0 && code <= 16 ? kNames[code] : std::to_string(code);
  if (!st.error_message().empty()) out += ": " + st.error_message();
  return out;
}

namespace {
std::string describe(const grpc::Status& st) { return describe_status(st); }
}  // namespace

// ---------------------------------------------------------------------------------------

void UiQueue::post(std::function<void()> fn) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    items_.push_back(std::move(fn));
  }
  if (wake_) wake_();
}

size_t UiQueue::drain() {
  std::vector<std::function<void()>> items;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    items.swap(items_);
  }
  for (auto& fn : items) fn();
  return items.size();
}

bool UiQueue::empty() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return items_.empty();
}

void FrameMailbox::put(DecodedFrame frame) {
  std::lock_guard<std::mutex> lock(mutex_);
  frame_ = std::move(frame);
}

std::optional<DecodedFrame> FrameMailbox::take() {
  std::lock_guard<std::mutex> lock(mutex_);
  std::optional<DecodedFrame> out = std::move(frame_);
  frame_.reset();
  return out;
}

// ---------------------------------------------------------------------------------------

// One connection attempt that got as far as a viewer: its streams and their threads.
struct Connection::Session {
  uint64_t id = 0;
  uint32_t viewer_id = 0;
  grpc::ClientContext frames_ctx, scene_ctx;
  std::thread frames_thread, scene_thread;
  bool ended = false;       // a stream finished (guarded by Connection::mutex_)
  std::string end_reason;
};

std::shared_ptr<grpc::ChannelCredentials> Connection::credentials() const {
  if (options_.ca_cert_pem.empty()) return grpc::InsecureChannelCredentials();
  grpc::SslCredentialsOptions ssl;
  ssl.pem_root_certs = options_.ca_cert_pem;
  return grpc::SslCredentials(ssl);
}

Connection::Connection(ConnectionOptions options)
    : options_(std::move(options)), ui_(options_.wake) {
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(64 << 20);
  // Reconnect quickly once a restarted server listens again; the supervisor adds its own
  // backoff on top for opening sessions.
  args.SetInt(GRPC_ARG_INITIAL_RECONNECT_BACKOFF_MS, 250);
  args.SetInt(GRPC_ARG_MIN_RECONNECT_BACKOFF_MS, 250);
  args.SetInt(GRPC_ARG_MAX_RECONNECT_BACKOFF_MS, 2000);
  args.SetInt(GRPC_ARG_KEEPALIVE_TIME_MS, 10000);
  args.SetInt(GRPC_ARG_KEEPALIVE_TIMEOUT_MS, 5000);
  channel_ = grpc::CreateCustomChannel(options_.address, credentials(), args);
  stub_ = v1::Modeler::NewStub(channel_);
  open_request_.set_client_name(options_.client_name);
}

Connection::~Connection() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
    for (grpc::ClientContext* ctx : running_calls_) ctx->TryCancel();
  }
  cv_.notify_all();
  jobs_cv_.notify_all();
  acks_cv_.notify_all();
  if (supervisor_.joinable()) supervisor_.join();
  if (commands_.joinable()) commands_.join();
  if (acks_.joinable()) acks_.join();
}

void Connection::start() {
  supervisor_ = std::thread([this] { supervise(); });
  commands_ = std::thread([this] { run_commands(); });
  acks_ = std::thread([this] { run_acks(); });
}

void Connection::set_open_request(const v1::OpenViewerRequest& request) {
  std::lock_guard<std::mutex> lock(mutex_);
  open_request_ = request;
  open_request_.set_client_name(options_.client_name);
}

LinkStatus Connection::status() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return status_;
}

void Connection::ack(uint32_t viewer, uint64_t sequence) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    ack_ = std::make_pair(viewer, sequence);
  }
  acks_cv_.notify_one();
}

void Connection::submit(std::string key, std::function<void(Stub&)> job) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!key.empty()) {
      for (Job& j : jobs_) {
        if (j.key == key) {
          j.run = std::move(job);
          return;
        }
      }
    }
    jobs_.push_back({std::move(key), std::move(job)});
    ++pending_;
  }
  jobs_cv_.notify_one();
}

void Connection::prepare(grpc::ClientContext* ctx, milliseconds deadline) const {
  if (!options_.token.empty()) ctx->AddMetadata("dfm-token", options_.token);
  // gRPC takes deadlines on the system clock only.
  if (deadline.count() > 0) ctx->set_deadline(std::chrono::system_clock::now() + deadline);
}

void Connection::check_link_soon() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    link_check_ = true;
  }
  cv_.notify_all();
}

void Connection::set_status(LinkState state, const std::string& reason, double retry_in_s) {
  std::lock_guard<std::mutex> lock(mutex_);
  status_.state = state;
  status_.reason = reason;
  status_.retry_in_s = retry_in_s;
  if (state != LinkState::kConnected) status_.latency_ms = -1.0;
}

bool Connection::sleep_unless_stopping(milliseconds d) {
  std::unique_lock<std::mutex> lock(mutex_);
  cv_.wait_for(lock, d, [this] { return stopping_; });
  return !stopping_;
}

// ---------------------------------------------------------------------------------------

void Connection::supervise() {
  double backoff = kFirstBackoffS;
  for (;;) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (stopping_) return;
    }
    set_status(LinkState::kConnecting, status().reason, 0.0);
    std::string reason;
    Session session;
    if (open_session(&session, &reason)) {
      backoff = kFirstBackoffS;
      watch_session(&session, &reason);
      close_session(&session);
      post_ui([this, reason] {
        if (on_session_lost) on_session_lost(reason);
      });
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (stopping_) return;
    }
    // Count the retry down in the status bar while waiting.
    const auto retry_at = Clock::now() + milliseconds(int(backoff * 1000));
    while (Clock::now() < retry_at) {
      const double left = std::chrono::duration<double>(retry_at - Clock::now()).count();
      set_status(LinkState::kDisconnected, reason, left);
      if (!sleep_unless_stopping(milliseconds(100))) return;
    }
    backoff = std::min(kMaxBackoffS, backoff * 2.0);
  }
}

bool Connection::open_session(Session* session, std::string* reason) {
  if (!channel_->WaitForConnected(std::chrono::system_clock::now() + kConnectTimeout)) {
    *reason = "cannot reach " + options_.address;
    return false;
  }
  Stub& stub = *stub_;
  SessionInfo info;
  {
    const auto t0 = Clock::now();
    const grpc::Status st = invoke(stub, &Stub::GetServerInfo, v1::GetServerInfoRequest(),
                                   &info.server, kPingDeadline);
    if (!st.ok()) {
      *reason = "GetServerInfo: " + describe(st);
      return false;
    }
    std::lock_guard<std::mutex> lock(mutex_);
    status_.latency_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    status_.server = "dfm-server " + info.server.version() + ", " + info.server.gl_renderer() +
                     " (" + info.server.backend() + ")";
  }
  grpc::Status st = invoke(stub, &Stub::GetCatalogue, v1::GetCatalogueRequest(), &info.catalogue);
  if (!st.ok()) {
    *reason = "GetCatalogue: " + describe(st);
    return false;
  }
  v1::OpenViewerRequest open;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    open = open_request_;
  }
  st = invoke(stub, &Stub::OpenViewer, open, &info.viewer);
  if (!st.ok()) {
    *reason = "OpenViewer: " + describe(st);
    return false;
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    session->id = ++sessions_;
  }
  info.session = session->id;
  session->viewer_id = info.viewer.viewer_id();
  // The UI learns the viewer before the first scene event or frame arrives: closures run
  // in the order they were posted.
  post_ui([this, info] {
    if (on_session_started) on_session_started(info);
  });
  prepare(&session->frames_ctx, milliseconds(0));
  prepare(&session->scene_ctx, milliseconds(0));
  session->scene_thread = std::thread([this, session] { read_scene(session); });
  session->frames_thread = std::thread([this, session] { read_frames(session); });
  set_status(LinkState::kConnected, "", 0.0);
  return true;
}

void Connection::watch_session(Session* session, std::string* reason) {
  int failures = 0;
  auto next_ping = Clock::now();
  for (;;) {
    {
      std::unique_lock<std::mutex> lock(mutex_);
      cv_.wait_until(lock, next_ping,
                     [&] { return stopping_ || session->ended || link_check_; });
      if (stopping_) {
        *reason = "closing";
        return;
      }
      if (session->ended) {
        *reason = session->end_reason;
        return;
      }
      link_check_ = false;
    }
    v1::ServerInfo server;
    const auto t0 = Clock::now();
    grpc::ClientContext ctx;
    prepare(&ctx, kPingDeadline);
    // Not through invoke(): pings must not wait behind a slow command, and an
    // UNAVAILABLE here is the verdict, not a reason to check again.
    const grpc::Status st = stub_->GetServerInfo(&ctx, v1::GetServerInfoRequest(), &server);
    const auto t1 = Clock::now();
    next_ping = t1 + kPingInterval;
    if (st.ok()) {
      failures = 0;
      std::lock_guard<std::mutex> lock(mutex_);
      status_.latency_ms = std::chrono::duration<double, std::milli>(t1 - t0).count();
      continue;
    }
    if (++failures >= kPingFailuresToDrop || st.error_code() == grpc::StatusCode::UNAVAILABLE) {
      *reason = "lost the server: " + describe(st);
      return;
    }
  }
}

void Connection::close_session(Session* session) {
  session->frames_ctx.TryCancel();
  session->scene_ctx.TryCancel();
  if (session->frames_thread.joinable()) session->frames_thread.join();
  if (session->scene_thread.joinable()) session->scene_thread.join();
}

void Connection::read_frames(Session* session) {
  v1::SubscribeFramesRequest req;
  req.set_viewer_id(session->viewer_id);
  req.set_max_unacked(2);  // pacing (dfm.proto SubscribeFramesRequest)
  std::unique_ptr<grpc::ClientReader<v1::Frame>> reader =
      stub_->SubscribeFrames(&session->frames_ctx, req);
  FrameDecoder decoder;
  v1::Frame frame;
  while (reader->Read(&frame)) {
    DecodedFrame decoded;
    std::string error;
    if (!decoder.decode(frame, &decoded, &error)) {
      // Acknowledge it anyway: pacing must not stall on a frame we cannot show.
      std::fprintf(stderr, "dfm-gui: frame %llu: %s\n",
                   static_cast<unsigned long long>(frame.sequence()), error.c_str());
      ack(session->viewer_id, frame.sequence());
      continue;
    }
    frames_.put(std::move(decoded));
    if (options_.wake) options_.wake();
  }
  const grpc::Status st = reader->Finish();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    session->ended = true;
    if (session->end_reason.empty()) session->end_reason = "frame stream ended: " + describe(st);
  }
  cv_.notify_all();
}

void Connection::read_scene(Session* session) {
  std::unique_ptr<grpc::ClientReader<v1::SceneEvent>> reader =
      stub_->SubscribeScene(&session->scene_ctx, v1::SubscribeSceneRequest());
  v1::SceneEvent event;
  while (reader->Read(&event)) {
    post_ui([this, event] {
      if (on_scene_event) on_scene_event(event);
    });
  }
  const grpc::Status st = reader->Finish();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    session->ended = true;
    if (session->end_reason.empty()) session->end_reason = "scene stream ended: " + describe(st);
  }
  cv_.notify_all();
}

void Connection::run_commands() {
  for (;;) {
    Job job;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      jobs_cv_.wait(lock, [this] { return stopping_ || !jobs_.empty(); });
      if (stopping_) return;
      job = std::move(jobs_.front());
      jobs_.pop_front();
    }
    job.run(*stub_);
    --pending_;
    // The job's result closure (if any) is already posted; wake the UI so an idle check
    // sees pending() drop.
    if (options_.wake) options_.wake();
  }
}

void Connection::run_acks() {
  for (;;) {
    std::pair<uint32_t, uint64_t> ack;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      acks_cv_.wait(lock, [this] { return stopping_ || ack_.has_value(); });
      if (stopping_) return;
      ack = *ack_;
      ack_.reset();
    }
    v1::AckFramesRequest req;
    req.set_viewer_id(ack.first);
    req.set_sequence(ack.second);
    v1::AckFramesResponse resp;
    grpc::ClientContext ctx;
    prepare(&ctx, milliseconds(3000));
    (void)stub_->AckFrames(&ctx, req, &resp);  // a lost ack ends with the session anyway
  }
}

}  // namespace dfm::gui
