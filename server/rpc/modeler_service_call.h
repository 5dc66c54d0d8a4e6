// The glue every ModelerService handler shares, written once (modeler_service*.cpp): the
// token check, the reply tail (a refused Result finishes the call with its status, an
// accepted one fills the reply), and the finishing of calls answered later on another
// thread. A gRPC server interceptor cannot do the token check in gRPC 1.51: server-side
// interceptors observe a call but cannot refuse it before its handler runs (Hijack is for
// clients only), so a refused edit would still be applied. Internal to server/rpc.
#pragma once

#include <grpcpp/grpcpp.h>

#include <memory>
#include <mutex>
#include <string>
#include <type_traits>
#include <utility>

#include "rpc/proto_convert.h"

namespace dfm::rpc {

// The token of dfm.proto's "dfm-token" call metadata. An empty token admits every call
// (loopback only: dfm_server.cpp refuses to listen elsewhere without one).
class TokenCheck {
 public:
  explicit TokenCheck(std::string token) : token_(std::move(token)) {}
  // Compares in time that depends on the lengths only: a prefix does not leak.
  bool admits(const grpc::CallbackServerContext* ctx) const;
  // The refusal of a call that admits() turned away: a missing and a wrong token get
  // different messages (both UNAUTHENTICATED).
  grpc::Status refusal(const grpc::CallbackServerContext* ctx) const;

 private:
  std::string token_;
};

// A handler's outcome as the call's status.
inline grpc::Status call_status(grpc::Status status) { return status; }
inline grpc::Status call_status(const scene::Status& status) { return to_grpc(status); }

// The reply tail: `r`'s error, or OK after `fill(r.value())` wrote the reply.
template <typename T, typename Fill>
grpc::Status reply(const scene::Result<T>& r, Fill&& fill) {
  if (!r.ok()) return to_grpc(r.status());
  fill(r.value());
  return grpc::Status::OK;
}

// A unary call answered on the gRPC thread: the token check, then `handle()` (returning
// grpc::Status or scene::Status) gives the status the call finishes with.
template <typename Handle>
grpc::ServerUnaryReactor* unary(const TokenCheck& auth, grpc::CallbackServerContext* ctx,
                                Handle&& handle) {
  grpc::ServerUnaryReactor* reactor = ctx->DefaultReactor();
  reactor->Finish(auth.admits(ctx) ? call_status(handle()) : auth.refusal(ctx));
  return reactor;
}

// The finishing end of a unary call answered later (the render, compute or encoder
// thread). Copyable, so it rides in std::function callbacks. The first finish() wins; a
// call whose last Reply goes away unfinished (a callback dropped without being called)
// finishes UNAVAILABLE instead of hanging its client.
class Reply {
 public:
  explicit Reply(grpc::ServerUnaryReactor* reactor)
      : state_(std::make_shared<State>(reactor)) {}
  template <typename S>
  void finish(const S& status) const {
    state_->finish(call_status(status));
  }
  // finish(reply(r, fill)).
  template <typename T, typename Fill>
  void finish(const scene::Result<T>& r, Fill&& fill) const {
    finish(reply(r, std::forward<Fill>(fill)));
  }

 private:
  struct State {
    explicit State(grpc::ServerUnaryReactor* r) : reactor(r) {}
    ~State() {
      finish({grpc::StatusCode::UNAVAILABLE, "the server dropped the call (shutting down?)"});
    }
    void finish(const grpc::Status& status) {
      {
        std::lock_guard<std::mutex> lock(mutex);
        if (finished) return;
        finished = true;
      }
      reactor->Finish(status);
    }
    grpc::ServerUnaryReactor* reactor;
    std::mutex mutex;
    bool finished = false;
  };
  std::shared_ptr<State> state_;
};

// A unary call answered later: after the token check, `start(reply)` validates and hands
// `reply` on to whatever finishes the call; the status it returns (grpc::Status or
// scene::Status) finishes the call at once when it is an error (a refusal queues nothing).
template <typename Start>
grpc::ServerUnaryReactor* deferred(const TokenCheck& auth, grpc::CallbackServerContext* ctx,
                                   Start&& start) {
  grpc::ServerUnaryReactor* reactor = ctx->DefaultReactor();
  if (!auth.admits(ctx)) {
    reactor->Finish(auth.refusal(ctx));
    return reactor;
  }
  const Reply r(reactor);
  const grpc::Status status = call_status(start(r));
  if (!status.ok()) r.finish(status);
  return reactor;
}

// A stream refused before it starts: finishes with `status` and frees itself when gRPC is
// done with it. (gRPC's internal FinishOnlyReactor only runs its destructor in OnDone, as
// it expects arena memory: allocated with new it leaked once per refused stream, which
// LeakSanitizer found.)
template <typename Message>
class RefusedStream : public grpc::ServerWriteReactor<Message> {
 public:
  explicit RefusedStream(grpc::Status status) { this->Finish(std::move(status)); }
  void OnDone() override { delete this; }
};

// The same for a client-streaming call (uploads, scene files in chunks).
template <typename Message>
class RefusedReadStream : public grpc::ServerReadReactor<Message> {
 public:
  explicit RefusedReadStream(grpc::Status status) { this->Finish(std::move(status)); }
  void OnDone() override { delete this; }
};

// A client-streaming call: the token check, then the reactor `make()` returns.
template <typename Message, typename Make>
grpc::ServerReadReactor<Message>* read_stream(const TokenCheck& auth,
                                              grpc::CallbackServerContext* ctx, Make&& make) {
  if (!auth.admits(ctx)) return new RefusedReadStream<Message>(auth.refusal(ctx));
  return make();
}

// A server-streaming call: the token check, then the reactor `make()` returns.
template <typename Message, typename Make>
grpc::ServerWriteReactor<Message>* stream(const TokenCheck& auth,
                                          grpc::CallbackServerContext* ctx, Make&& make) {
  if (!auth.admits(ctx)) return new RefusedStream<Message>(auth.refusal(ctx));
  return make();
}

inline grpc::Status invalid(const std::string& message) {
  return {grpc::StatusCode::INVALID_ARGUMENT, message};
}

}  // namespace dfm::rpc
