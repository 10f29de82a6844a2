#pragma once
/// Live progress display of `parallax run`: one line per agent, redrawn in place on a terminal
/// (ANSI cursor-up + erase-line), plain timestamped lines (at most one per agent per interval,
/// only when something changed) when the output is not a terminal.
#include <chrono>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace parallax::cli {

class ProgressDisplay {
 public:
  /// `out` is where the display goes (stderr by default); `tty` forces the mode when set.
  explicit ProgressDisplay(std::FILE* out = stderr, int tty = -1);

  /// Registers an agent line in display order.
  void add_agent(const std::string& name);
  /// Updates an agent from a status line (the JSON object agents print on stdout).
  void update(const std::string& name, const nlohmann::json& status);
  /// Marks an agent as ended with its exit code.
  void finished(const std::string& name, int exit_code);
  /// Marks an agent the run ended without starting (its line says "not run").
  void not_started(const std::string& name);
  /// Redraws (terminal) or prints changed lines (plain) — call periodically.
  void render(bool force = false);

  /// One formatted line for an agent (exposed for tests).
  std::string line(const std::string& name) const;
  bool is_tty() const { return tty_; }

 private:
  struct Entry {
    nlohmann::json status = nlohmann::json::object();
    std::string printed;  ///< last plain line printed
    int exit_code = -1;
    bool ended = false;
    bool never_started = false;
  };
  std::FILE* out_;
  bool tty_;
  std::vector<std::string> order_;
  std::map<std::string, Entry> entries_;
  int drawn_lines_ = 0;
  std::chrono::steady_clock::time_point last_plain_{};
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

}  // namespace parallax::cli
