// Child processes for the GUI integration test: a real X server (Xvfb, which picks a free
// display itself with -displayfd) and dfm-gui driven line by line through its --script -
// (standard input), answering "ok LINE" on standard output.
#pragma once

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

extern char** environ;

namespace dfm::gui::test {

// A child process with pipes to its stdin and from its stdout; stderr goes to a file.
class ChildProcess {
 public:
  ChildProcess() = default;
  ~ChildProcess() { stop(); }
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  // `extra_fd_out`: when not null, a pipe whose write end is the child's fd 3 (Xvfb's
  // -displayfd); its read end is returned there.
  bool start(const std::vector<std::string>& argv_in, const std::vector<std::string>& env_extra,
             const std::string& stderr_path, std::string* error, int* extra_fd_out = nullptr) {
    int in[2], out[2], extra[2] = {-1, -1};
    if (pipe2(in, O_CLOEXEC) != 0 || pipe2(out, O_CLOEXEC) != 0 ||
        (extra_fd_out && pipe2(extra, O_CLOEXEC) != 0)) {
      *error = std::string("pipe: ") + std::strerror(errno);
      return false;
    }
    const int err = ::open(stderr_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    stderr_path_ = stderr_path;
    // Everything the child needs is prepared before fork: the parent has threads (gRPC),
    // so the child may only make async-signal-safe calls until exec.
    std::vector<std::string> argv_s = argv_in;
    std::vector<char*> argv;
    for (std::string& a : argv_s) argv.push_back(a.data());
    argv.push_back(nullptr);
    std::vector<std::string> env_s;
    for (char** e = environ; *e; ++e) {
      const std::string kv = *e;
      bool replaced = false;
      for (const std::string& x : env_extra) replaced |= kv.rfind(x.substr(0, x.find('=') + 1), 0) == 0;
      if (!replaced) env_s.push_back(kv);
    }
    env_s.insert(env_s.end(), env_extra.begin(), env_extra.end());
    std::vector<char*> envp;
    for (std::string& e : env_s) envp.push_back(e.data());
    envp.push_back(nullptr);
    pid_ = fork();
    if (pid_ == 0) {
      dup2(in[0], STDIN_FILENO);
      dup2(out[1], STDOUT_FILENO);
      if (err >= 0) dup2(err, STDERR_FILENO);
      if (extra_fd_out) dup2(extra[1], 3);
      execve(argv[0], argv.data(), envp.data());
      _exit(127);
    }
    ::close(in[0]);
    ::close(out[1]);
    if (err >= 0) ::close(err);
    if (extra_fd_out) {
      ::close(extra[1]);
      *extra_fd_out = extra[0];
    }
    if (pid_ < 0) {
      *error = std::string("fork: ") + std::strerror(errno);
      return false;
    }
    stdin_ = in[1];
    stdout_ = out[0];
#ifdef SYS_pidfd_open
    // Readable once the child exits, so wait_exit waits on that event (Linux 5.3+; the
    // descriptor is close-on-exec). -1 where the kernel has none.
    pidfd_ = int(::syscall(SYS_pidfd_open, pid_, 0));
#endif
    return true;
  }

  bool send(const std::string& line) {
    const std::string s = line + "\n";
    return stdin_ >= 0 && ::write(stdin_, s.data(), s.size()) == ssize_t(s.size());
  }

  // The next stdout line, or false after `timeout` or at the end of the output.
  bool read_line(std::string* line, std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    for (;;) {
      const size_t nl = buffer_.find('\n');
      if (nl != std::string::npos) {
        *line = buffer_.substr(0, nl);
        buffer_.erase(0, nl + 1);
        transcript_ += *line + "\n";
        return true;
      }
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          deadline - std::chrono::steady_clock::now());
      if (left.count() <= 0 || stdout_ < 0) return false;
      pollfd p{stdout_, POLLIN, 0};
      const int r = ::poll(&p, 1, int(left.count()));
      if (r < 0 && errno == EINTR) continue;
      if (r <= 0) return false;
      char buf[4096];
      const ssize_t n = ::read(stdout_, buf, sizeof buf);
      if (n <= 0) return false;
      buffer_.append(buf, size_t(n));
    }
  }

  // True while the child has not exited; stores its status once it has.
  bool running() {
    if (pid_ <= 0) return false;
    int status = 0;
    const pid_t r = waitpid(pid_, &status, WNOHANG);
    if (r == pid_) {
      exit_status_ = WIFEXITED(status) ? WEXITSTATUS(status) : -WTERMSIG(status);
      pid_ = -1;
      if (pidfd_ >= 0) ::close(pidfd_);
      pidfd_ = -1;
      return false;
    }
    return true;
  }

  // Waits for the child to exit by itself; its status, or -1000 on timeout. Waits on the
  // pidfd becoming readable (the exit itself); where the kernel has no pidfd, polls the
  // child's state with waitpid.
  int wait_exit(std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (running()) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          deadline - std::chrono::steady_clock::now());
      if (left.count() <= 0) return -1000;
      if (pidfd_ >= 0) {
        pollfd p{pidfd_, POLLIN, 0};
        if (::poll(&p, 1, int(left.count())) < 0 && errno != EINTR) return -1000;
      } else {
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
    }
    return exit_status_;
  }

  void stop() {
    if (stdin_ >= 0) ::close(stdin_);
    stdin_ = -1;
    if (running()) {
      ::kill(pid_, SIGTERM);
      if (wait_exit(std::chrono::milliseconds(3000)) == -1000) {
        ::kill(pid_, SIGKILL);
        wait_exit(std::chrono::milliseconds(3000));
      }
    }
    if (stdout_ >= 0) ::close(stdout_);
    stdout_ = -1;
  }

  std::string stderr_text() const {
    std::ifstream f(stderr_path_);
    std::stringstream s;
    s << f.rdbuf();
    return s.str();
  }
  const std::string& transcript() const { return transcript_; }
  pid_t pid() const { return pid_; }

 private:
  pid_t pid_ = -1;
  int pidfd_ = -1;  // -1: no pidfd (or the child was reaped)
  int exit_status_ = 0;
  int stdin_ = -1, stdout_ = -1;
  std::string buffer_, transcript_, stderr_path_;
};

// A private X server for the test: `Xvfb -displayfd` takes the first free display number
// and reports it once it accepts connections, so parallel tests never collide.
class XvfbDisplay {
 public:
  bool start(const std::string& stderr_path, std::string* error) {
    int fd = -1;
    if (!x_.start({DFM_XVFB_BINARY, "-displayfd", "3", "-screen", "0", "1280x800x24", "-nolisten",
                   "tcp", "-noreset"},
                  {}, stderr_path, error, &fd))
      return false;
    std::string number;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    while (number.empty() || number.back() != '\n') {
      pollfd p{fd, POLLIN, 0};
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          deadline - std::chrono::steady_clock::now());
      if (left.count() <= 0 || ::poll(&p, 1, int(left.count())) <= 0) break;
      char buf[32];
      const ssize_t n = ::read(fd, buf, sizeof buf);
      if (n <= 0) break;
      number.append(buf, size_t(n));
    }
    ::close(fd);
    if (number.empty() || number.back() != '\n') {
      *error = "Xvfb did not report a display: " + x_.stderr_text();
      return false;
    }
    number.pop_back();
    display_ = ":" + number;
    return true;
  }
  const std::string& display() const { return display_; }

 private:
  ChildProcess x_;
  std::string display_;
};

}  // namespace dfm::gui::test
