#include "process_group.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <thread>

#include <sys/prctl.h>
#include <sys/wait.h>

namespace parallax::cli {

ProcessGroup::~ProcessGroup() {
  terminate_all();
}

std::size_t ProcessGroup::spawn(const ChildSpec& spec) {
  if (spec.argv.empty()) throw std::runtime_error("spawn " + spec.name + ": empty argv");
  int pipefd[2];
  if (pipe2(pipefd, O_CLOEXEC) != 0) throw std::runtime_error("pipe: " + std::string(std::strerror(errno)));
  const int log_fd = ::open(spec.log_path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (log_fd < 0) {
    ::close(pipefd[0]);
    ::close(pipefd[1]);
    throw std::runtime_error("cannot open log file " + spec.log_path + ": " + std::strerror(errno));
  }
  std::vector<char*> args;
  for (const auto& a : spec.argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid < 0) {
    ::close(pipefd[0]);
    ::close(pipefd[1]);
    ::close(log_fd);
    throw std::runtime_error("fork: " + std::string(std::strerror(errno)));
  }
  if (pid == 0) {
    // Child: die with the parent, stdout → pipe, stderr → log, stdin ← /dev/null.
    prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (getppid() != parent) _exit(127);  // parent already gone
    setpgid(0, 0);                        // own process group: a terminal Ctrl-C reaches only the launcher
    dup2(pipefd[1], STDOUT_FILENO);
    dup2(log_fd, STDERR_FILENO);
    const int devnull = ::open("/dev/null", O_RDONLY);
    if (devnull >= 0) dup2(devnull, STDIN_FILENO);
    signal(SIGINT, SIG_DFL);
    signal(SIGTERM, SIG_DFL);
    execv(args[0], args.data());
    dprintf(STDERR_FILENO, "exec %s failed: %s\n", args[0], std::strerror(errno));
    _exit(127);
  }
  ::close(pipefd[1]);
  ::close(log_fd);
  fcntl(pipefd[0], F_SETFL, O_NONBLOCK);
  children_.push_back(Child{spec, pid, pipefd[0], {}, false, -1});
  return children_.size() - 1;
}

void ProcessGroup::reap(const std::function<void(std::size_t, int)>& on_exit) {
  for (std::size_t i = 0; i < children_.size(); ++i) {
    Child& c = children_[i];
    if (c.exited || c.pid <= 0) continue;
    int status = 0;
    const pid_t r = waitpid(c.pid, &status, WNOHANG);
    if (r == c.pid) {
      c.exited = true;
      c.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      if (on_exit) on_exit(i, c.exit_code);
    }
  }
}

bool ProcessGroup::poll(std::chrono::milliseconds timeout,
                        const std::function<void(std::size_t, const std::string&)>& on_line,
                        const std::function<void(std::size_t, int)>& on_exit) {
  std::vector<pollfd> fds;
  std::vector<std::size_t> idx;
  for (std::size_t i = 0; i < children_.size(); ++i) {
    if (children_[i].out_fd >= 0) {
      fds.push_back({children_[i].out_fd, POLLIN, 0});
      idx.push_back(i);
    }
  }
  if (!fds.empty()) {
    const int n = ::poll(fds.data(), fds.size(), static_cast<int>(timeout.count()));
    if (n > 0) {
      for (std::size_t k = 0; k < fds.size(); ++k) {
        if (!(fds[k].revents & (POLLIN | POLLHUP | POLLERR))) continue;
        Child& c = children_[idx[k]];
        char buf[4096];
        while (true) {
          const ssize_t got = ::read(c.out_fd, buf, sizeof buf);
          if (got > 0) {
            c.buffer.append(buf, static_cast<std::size_t>(got));
            continue;
          }
          if (got == 0 || (got < 0 && errno != EAGAIN && errno != EINTR)) {
            ::close(c.out_fd);
            c.out_fd = -1;
          }
          break;
        }
        std::size_t pos;
        while ((pos = c.buffer.find('\n')) != std::string::npos) {
          if (on_line) on_line(idx[k], c.buffer.substr(0, pos));
          c.buffer.erase(0, pos + 1);
        }
        if (c.out_fd < 0 && !c.buffer.empty()) {
          if (on_line) on_line(idx[k], c.buffer);
          c.buffer.clear();
        }
      }
    }
  } else {
    std::this_thread::sleep_for(timeout);
  }
  reap(on_exit);
  for (const auto& c : children_) {
    if (!c.exited || c.out_fd >= 0) return true;
  }
  return false;
}

void ProcessGroup::terminate(std::size_t index) {
  Child& c = children_.at(index);
  if (!c.exited && c.pid > 0) kill(c.pid, SIGTERM);
}

void ProcessGroup::terminate_all(std::chrono::milliseconds grace) {
  for (auto& c : children_) {
    if (!c.exited && c.pid > 0) kill(c.pid, SIGTERM);
  }
  const auto deadline = std::chrono::steady_clock::now() + grace;
  while (std::chrono::steady_clock::now() < deadline) {
    reap(nullptr);
    bool any = false;
    for (const auto& c : children_) any = any || !c.exited;
    if (!any) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  for (auto& c : children_) {
    if (!c.exited && c.pid > 0) {
      kill(c.pid, SIGKILL);
      int status = 0;
      waitpid(c.pid, &status, 0);
      c.exited = true;
      c.exit_code = 128 + SIGKILL;
    }
    if (c.out_fd >= 0) {
      ::close(c.out_fd);
      c.out_fd = -1;
    }
  }
}

bool ProcessGroup::running(std::size_t index) const {
  return !children_.at(index).exited;
}

}  // namespace parallax::cli
