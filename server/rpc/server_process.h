// Starts a dfm-server child process and waits for the line it prints once it is ready
// ("dfm-server: listening on HOST:PORT"), for integration tests, benchmarks and clients
// that want a private local server. The process is killed (SIGTERM, then SIGKILL) when
// the object goes away.
#pragma once

#include <sys/types.h>

#include <string>
#include <vector>

namespace dfm::rpc {

class ServerProcess {
 public:
  ServerProcess() = default;
  ~ServerProcess();
  ServerProcess(const ServerProcess&) = delete;
  ServerProcess& operator=(const ServerProcess&) = delete;

  // Runs `binary` with `args` (add "--listen 127.0.0.1:0" for a free port). False with the
  // reason (and the server's stderr so far) when it exits or is not ready in time.
  bool start(const std::string& binary, const std::vector<std::string>& args,
             std::string* error, int timeout_ms = 60000);
  // "127.0.0.1:PORT"
  const std::string& address() const { return address_; }
  pid_t pid() const { return pid_; }
  bool running();
  // SIGTERM, wait up to timeout_ms, then SIGKILL; returns the exit status (or -signal).
  int stop(int timeout_ms = 5000);
  // Resident memory of the process in KiB (from /proc), or -1.
  long rss_kib() const;
  // What the server wrote to stderr (kept in a file beside the build).
  std::string stderr_text() const;

 private:
  pid_t pid_ = -1;
  int status_ = 0;
  std::string address_;
  std::string stderr_path_;
};

}  // namespace dfm::rpc
