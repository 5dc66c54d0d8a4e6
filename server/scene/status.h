// Returned errors for bad input (CONVENTIONS.md §10). The codes map one-to-one onto the
// gRPC status codes the service layer uses, without this layer depending on gRPC.
#pragma once

#include <optional>
#include <string>
#include <utility>

namespace dfm::scene {

enum class ErrorCode {
  kInvalidArgument,     // malformed input: NaN, out of range, unknown kind or parameter
  kNotFound,            // an id that names no node
  kFailedPrecondition,  // valid input that would break a scene rule (cycles, children rules)
};

struct Error {
  ErrorCode code;
  std::string message;
};

// ok() or an Error. [[nodiscard]] so an ignored failure is a compiler warning.
class [[nodiscard]] Status {
 public:
  Status() = default;
  Status(Error e) : error_(std::move(e)) {}
  static Status invalid(std::string m) { return Error{ErrorCode::kInvalidArgument, std::move(m)}; }
  static Status not_found(std::string m) { return Error{ErrorCode::kNotFound, std::move(m)}; }
  static Status precondition(std::string m) {
    return Error{ErrorCode::kFailedPrecondition, std::move(m)};
  }
  bool ok() const { return !error_; }
  const Error& error() const { return *error_; }
  const std::string& message() const { return error_->message; }
  ErrorCode code() const { return error_->code; }

 private:
  std::optional<Error> error_;
};

// A value or an Error.
template <typename T>
class [[nodiscard]] Result {
 public:
  Result(T value) : value_(std::move(value)) {}
  Result(Status status) : status_(std::move(status)) {}
  bool ok() const { return status_.ok(); }
  const Status& status() const { return status_; }
  const T& value() const { return *value_; }
  T& value() { return *value_; }

 private:
  Status status_;
  std::optional<T> value_;
};

}  // namespace dfm::scene
