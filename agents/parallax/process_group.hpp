#pragma once
/// A group of child processes started and reaped together (the launcher's supervisor).
///
/// Guarantees "no orphans, ever":
///  * each child is started with PR_SET_PDEATHSIG = SIGTERM, so it is told to stop if the
///    launcher dies for any reason (even SIGKILL);
///  * terminate_all() sends SIGTERM, waits up to a grace period, then SIGKILLs stragglers;
///  * the destructor calls terminate_all() and reaps every child.
/// Each child's stdout is a pipe read line by line (status lines); stderr goes to a log file.
#include <chrono>
#include <functional>
#include <string>
#include <vector>

#include <sys/types.h>

namespace parallax::cli {

struct ChildSpec {
  std::string name;               ///< e.g. "robot-1"
  std::vector<std::string> argv;  ///< argv[0] is the executable path
  std::string log_path;           ///< stderr (and nothing else) is appended here
};

class ProcessGroup {
 public:
  ProcessGroup() = default;
  ProcessGroup(const ProcessGroup&) = delete;
  ProcessGroup& operator=(const ProcessGroup&) = delete;
  ~ProcessGroup();

  /// Starts a child; throws std::runtime_error if fork/exec setup fails. Returns its index.
  std::size_t spawn(const ChildSpec& spec);

  /// Waits up to `timeout` for output or exits; calls on_line(index, line) for each complete
  /// stdout line and on_exit(index, exit_code) once per child that ended (exit code, or
  /// 128 + signal number). Returns false when no child is running and all output is drained.
  bool poll(std::chrono::milliseconds timeout, const std::function<void(std::size_t, const std::string&)>& on_line,
            const std::function<void(std::size_t, int)>& on_exit);

  /// SIGTERM to every running child, SIGKILL after `grace`; reaps all. Idempotent.
  void terminate_all(std::chrono::milliseconds grace = std::chrono::milliseconds(3000));
  /// SIGTERM to one child (no wait).
  void terminate(std::size_t index);

  bool running(std::size_t index) const;
  std::size_t size() const { return children_.size(); }
  const std::string& name(std::size_t index) const { return children_.at(index).spec.name; }
  pid_t pid(std::size_t index) const { return children_.at(index).pid; }

 private:
  struct Child {
    ChildSpec spec;
    pid_t pid = -1;
    int out_fd = -1;
    std::string buffer;
    bool exited = false;
    int exit_code = -1;
  };
  void reap(const std::function<void(std::size_t, int)>& on_exit);
  std::vector<Child> children_;
};

}  // namespace parallax::cli
