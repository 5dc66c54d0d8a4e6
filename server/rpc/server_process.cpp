#include "rpc/server_process.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <thread>

namespace dfm::rpc {

ServerProcess::~ServerProcess() {
  if (pid_ > 0) stop(2000);
  if (!stderr_path_.empty()) std::remove(stderr_path_.c_str());
}

bool ServerProcess::start(const std::string& binary, const std::vector<std::string>& args,
                          std::string* error, int timeout_ms) {
  int out[2];
  if (pipe(out) != 0) {
    *error = std::string("pipe: ") + std::strerror(errno);
    return false;
  }
  char path[] = "/tmp/dfm-server-stderr-XXXXXX";
  const int err_fd = mkstemp(path);
  if (err_fd < 0) {
    *error = std::string("mkstemp: ") + std::strerror(errno);
    return false;
  }
  stderr_path_ = path;
  std::vector<std::string> argv_s{binary};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_ = fork();
  if (pid_ == 0) {
    dup2(out[1], STDOUT_FILENO);
    dup2(err_fd, STDERR_FILENO);
    close(out[0]);
    close(out[1]);
    close(err_fd);
    execv(binary.c_str(), argv.data());
    std::fprintf(stderr, "exec %s: %s\n", binary.c_str(), std::strerror(errno));
    _exit(127);
  }
  close(out[1]);
  close(err_fd);
  if (pid_ < 0) {
    close(out[0]);
    *error = std::string("fork: ") + std::strerror(errno);
    return false;
  }
  // Read stdout until the listening line.
  std::string text;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  const std::string marker = "listening on ";
  for (;;) {
    const size_t at = text.find(marker);
    const size_t nl = at == std::string::npos ? at : text.find('\n', at);
    if (nl != std::string::npos) {
      address_ = text.substr(at + marker.size(), nl - at - marker.size());
      break;
    }
    const int left = int(std::chrono::duration_cast<std::chrono::milliseconds>(
                             deadline - std::chrono::steady_clock::now())
                             .count());
    pollfd p{out[0], POLLIN, 0};
    if (left <= 0 || poll(&p, 1, left) <= 0) {
      *error = "dfm-server was not ready within " + std::to_string(timeout_ms) + " ms; stderr:\n" +
               stderr_text();
      close(out[0]);
      stop(1000);
      return false;
    }
    char buf[512];
    const ssize_t n = read(out[0], buf, sizeof buf);
    if (n <= 0) {
      close(out[0]);
      waitpid(pid_, &status_, 0);
      pid_ = -1;
      *error = "dfm-server exited before it was ready; stderr:\n" + stderr_text();
      return false;
    }
    text.append(buf, size_t(n));
  }
  // Keep draining stdout in the background so the child never blocks on a full pipe.
  std::thread([fd = out[0]] {
    char buf[512];
    while (read(fd, buf, sizeof buf) > 0) {
    }
    close(fd);
  }).detach();
  return true;
}

bool ServerProcess::running() {
  if (pid_ <= 0) return false;
  return waitpid(pid_, &status_, WNOHANG) == 0;
}

int ServerProcess::stop(int timeout_ms) {
  if (pid_ <= 0) return status_;
  kill(pid_, SIGTERM);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  int status = 0;
  for (;;) {
    const pid_t r = waitpid(pid_, &status, WNOHANG);
    if (r == pid_) break;
    if (std::chrono::steady_clock::now() > deadline) {
      kill(pid_, SIGKILL);
      waitpid(pid_, &status, 0);
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  pid_ = -1;
  status_ = WIFEXITED(status) ? WEXITSTATUS(status) : -WTERMSIG(status);
  return status_;
}

long ServerProcess::rss_kib() const {
  if (pid_ <= 0) return -1;
  std::ifstream f("/proc/" + std::to_string(pid_) + "/status");
  for (std::string line; std::getline(f, line);) {
    if (line.rfind("VmRSS:", 0) == 0) return std::atol(line.c_str() + 6);
  }
  return -1;
}

std::string ServerProcess::stderr_text() const {
  std::ifstream f(stderr_path_);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

}  // namespace dfm::rpc
