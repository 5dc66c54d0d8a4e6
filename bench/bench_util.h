// Small helpers for the benchmark programs that talk to a real dfm-server over gRPC:
// statistics, channels, a frame-stream recorder and /proc readings. Header-only; bench
// code only (it throws BenchError where a test would fail).
#pragma once

#include <grpcpp/grpcpp.h>
#include <sys/types.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <fstream>
#include <functional>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "dfm.grpc.pb.h"
#include "dfm.pb.h"

namespace dfm::bench {

namespace v1 = dfm::v1;
using Clock = std::chrono::steady_clock;

// A failed call or a wait that timed out; the benchmark reports it and goes on.
class BenchError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

inline double ms_between(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

inline Clock::duration seconds(double s) {
  return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
}

// NaN for an empty sample, so a missing figure prints as "nan", never as 0.
inline double median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

inline double max_of(const std::vector<double>& v) {
  return v.empty() ? std::nan("") : *std::max_element(v.begin(), v.end());
}

// Nearest-rank percentile.
inline double percentile(std::vector<double> v, double p) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  size_t rank = size_t(std::ceil(p / 100.0 * double(v.size())));
  rank = std::clamp<size_t>(rank, 1, v.size());
  return v[rank - 1];
}

inline void check(const grpc::Status& st, const std::string& call) {
  if (st.ok()) return;
  throw BenchError(call + " failed: gRPC status " + std::to_string(int(st.error_code())) + ": " +
                   st.error_message());
}

// Every client gets its own channel and its own TCP connection (a local subchannel pool,
// so gRPC does not share one connection between channels to the same address), and no
// limit on what it receives (frames and distance replies pass 4 MiB).
inline std::shared_ptr<grpc::Channel> make_channel(const std::string& address) {
  grpc::ChannelArguments args;
  args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);
  args.SetMaxReceiveMessageSize(-1);
  args.SetMaxSendMessageSize(-1);
  auto channel = grpc::CreateCustomChannel(address, grpc::InsecureChannelCredentials(), args);
  if (!channel->WaitForConnected(std::chrono::system_clock::now() + std::chrono::seconds(10))) {
    throw BenchError("cannot connect to dfm-server at " + address);
  }
  return channel;
}

inline void set_deadline(grpc::ClientContext* ctx, double timeout_s) {
  ctx->set_deadline(std::chrono::system_clock::now() +
                    std::chrono::duration_cast<std::chrono::system_clock::duration>(
                        std::chrono::duration<double>(timeout_s)));
}

// A field of /proc/PID/status in KiB ("VmRSS", "VmHWM"), or -1.
inline long proc_status_kib(pid_t pid, const std::string& field) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.compare(0, field.size() + 1, field + ":") == 0) {
      return std::strtol(line.c_str() + field.size() + 1, nullptr, 10);
    }
  }
  return -1;
}

struct FrameRecord {
  Clock::time_point arrived;
  uint64_t sequence = 0;
  uint64_t scene_revision = 0;
  bool reduced = false;
  double render_ms = 0, encode_ms = 0;
  size_t bytes = 0;
  std::string program_error;
  std::string notice;
};

// One viewer's frame stream, read on its own thread; every frame is timestamped on arrival
// (the image itself is dropped). The stream ends (closing the viewer) when this goes away.
class FrameStream {
 public:
  FrameStream(v1::Modeler::Stub* stub, uint32_t viewer_id) : viewer_id_(viewer_id) {
    v1::SubscribeFramesRequest sub;
    sub.set_viewer_id(viewer_id);
    reader_ = stub->SubscribeFrames(&ctx_, sub);
    thread_ = std::thread([this] { read_loop(); });
  }
  ~FrameStream() { stop(); }
  FrameStream(const FrameStream&) = delete;
  FrameStream& operator=(const FrameStream&) = delete;

  // Cancels the stream and joins the reader (works even when the server hangs).
  void stop() {
    if (!thread_.joinable()) return;
    ctx_.TryCancel();
    thread_.join();
  }

  size_t count() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return records_.size();
  }

  // The index of the first frame at index >= `from` that satisfies `accept`, waiting up
  // to `timeout_s`; -1 on timeout. Throws when the stream ended first.
  long wait_for(size_t from, const std::function<bool(const FrameRecord&)>& accept,
                double timeout_s, FrameRecord* out) {
    std::unique_lock<std::mutex> lock(mutex_);
    const auto deadline = Clock::now() + seconds(timeout_s);
    for (;;) {
      for (size_t i = from; i < records_.size(); ++i) {
        if (accept(records_[i])) {
          if (out) *out = records_[i];
          return long(i);
        }
      }
      from = std::max(from, records_.size());
      if (ended_) {
        throw BenchError("the frame stream of viewer " + std::to_string(viewer_id_) +
                         " ended: gRPC status " + std::to_string(int(end_status_.error_code())) +
                         ": " + end_status_.error_message());
      }
      if (Clock::now() >= deadline) return -1;
      cv_.wait_until(lock, deadline);
    }
  }

  // The first frame at index >= `from` that shows scene revision >= `revision` or says the
  // scene did not compile (program_error), waiting up to `timeout_s`; -1 on timeout.
  long wait_for_revision(size_t from, uint64_t revision, double timeout_s, FrameRecord* out) {
    return wait_for(
        from,
        [revision](const FrameRecord& r) {
          return r.scene_revision >= revision || !r.program_error.empty();
        },
        timeout_s, out);
  }

  // Waits until no frame arrived for `quiet_ms` (the viewer caught up), at most timeout_s.
  // Polling is fine here: this bounds a measurement window, it synchronises nothing.
  void wait_quiet(double quiet_ms, double timeout_s) {
    const auto deadline = Clock::now() + seconds(timeout_s);
    size_t seen = count();
    auto last_change = Clock::now();
    while (Clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
      const size_t n = count();
      if (n != seen) {
        seen = n;
        last_change = Clock::now();
      } else if (ms_between(last_change, Clock::now()) >= quiet_ms) {
        return;
      }
    }
  }

 private:
  void read_loop() {
    v1::Frame frame;
    while (reader_->Read(&frame)) {
      FrameRecord r;
      r.arrived = Clock::now();
      r.sequence = frame.sequence();
      r.scene_revision = frame.scene_revision();
      r.reduced = frame.reduced();
      r.render_ms = frame.render_ms();
      r.encode_ms = frame.encode_ms();
      r.bytes = frame.data().size();
      r.program_error = frame.program_error();
      r.notice = frame.notice();
      {
        std::lock_guard<std::mutex> lock(mutex_);
        records_.push_back(std::move(r));
      }
      cv_.notify_all();
    }
    const grpc::Status st = reader_->Finish();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      ended_ = true;
      end_status_ = st;
    }
    cv_.notify_all();
  }

  uint32_t viewer_id_;
  grpc::ClientContext ctx_;
  std::unique_ptr<grpc::ClientReader<v1::Frame>> reader_;
  std::thread thread_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::vector<FrameRecord> records_;
  bool ended_ = false;
  grpc::Status end_status_;
};

// Moves node `id` (a rigid transform) as fast as SetParams returns, on its own channel,
// until stopped: the load of an editing user beside the viewers being measured.
class Animator {
 public:
  Animator(const std::string& address, uint32_t id) : stub_(v1::Modeler::NewStub(make_channel(address))) {
    thread_ = std::thread([this, id] {
      for (int i = 0; running_; ++i) {
        v1::SetParamsRequest req;
        req.set_id(id);
        v1::Param* p = req.add_params();
        p->set_name("translation");
        p->add_value(-1.5f + 0.01f * float(i % 300));
        p->add_value(0.8f);
        p->add_value(0.0f);
        grpc::ClientContext ctx;
        set_deadline(&ctx, 30);
        v1::EditResponse out;
        (void)stub_->SetParams(&ctx, req, &out);
      }
    });
  }
  ~Animator() { stop(); }
  void stop() {
    running_ = false;
    if (thread_.joinable()) thread_.join();
  }

 private:
  std::unique_ptr<v1::Modeler::Stub> stub_;
  std::atomic<bool> running_{true};
  std::thread thread_;
};

}  // namespace dfm::bench
