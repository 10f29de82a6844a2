#include "progress.hpp"

#include <unistd.h>

#include <iomanip>
#include <sstream>

namespace parallax::cli {

ProgressDisplay::ProgressDisplay(std::FILE* out, int tty) : out_(out) {
  tty_ = tty >= 0 ? tty != 0 : isatty(fileno(out)) != 0;
}

void ProgressDisplay::add_agent(const std::string& name) {
  if (!entries_.count(name)) order_.push_back(name);
  entries_[name];
}

void ProgressDisplay::update(const std::string& name, const nlohmann::json& status) {
  auto& e = entries_[name];
  for (auto it = status.begin(); it != status.end(); ++it) e.status[it.key()] = it.value();
}

void ProgressDisplay::finished(const std::string& name, int exit_code) {
  auto& e = entries_[name];
  e.ended = true;
  e.exit_code = exit_code;
}

void ProgressDisplay::not_started(const std::string& name) {
  entries_[name].never_started = true;
}

std::string ProgressDisplay::line(const std::string& name) const {
  const auto& e = entries_.at(name);
  const auto& s = e.status;
  auto num = [&](const char* key) -> long long {
    return s.contains(key) && s[key].is_number() ? s[key].get<long long>() : 0;
  };
  std::ostringstream os;
  os << std::left << std::setw(18) << name << " ";
  const std::string state = e.never_started ? "not run"
                            : e.ended       ? (e.exit_code == 0 ? "done" : "exit " + std::to_string(e.exit_code))
                                            : (s.contains("state") ? s["state"].get<std::string>() : "starting");
  os << std::setw(9) << state;
  const std::string role = s.contains("role") ? s["role"].get<std::string>() : "";
  if (role == "robot") {
    const long long frames = num("frames"), total = num("total_frames");
    os << std::right << " frame " << std::setw(5) << frames;
    if (total > 0) os << "/" << std::setw(5) << std::left << total << std::right;
    os << "  features " << std::setw(3) << num("features") << "  keyframes sent " << std::setw(4)
       << num("keyframes_sent") << "  updates applied " << std::setw(4) << num("updates_applied");
    if (s.contains("fps") && s["fps"].is_number())
      os << "  " << std::fixed << std::setprecision(1) << s["fps"].get<double>() << " fps";
  } else if (role == "human") {
    os << std::right << " frame " << std::setw(5) << num("frames") << "  keyframes sent " << std::setw(4)
       << num("keyframes_sent") << "  " << std::fixed << std::setprecision(1) << (num("bytes_sent") / 1e6)
       << " MB sent";
  } else if (role == "initializer") {
    os << std::right << " robot keyframes " << std::setw(4) << num("keyframes_received") << "  human keyframes "
       << std::setw(4) << num("human_keyframes") << "  updates sent " << std::setw(4) << num("updates_sent")
       << "  matched " << std::setw(5) << num("features_matched") << "  rejected msgs " << num("messages_rejected");
  }
  return os.str();
}

void ProgressDisplay::render(bool force) {
  if (tty_) {
    if (drawn_lines_ > 0) std::fprintf(out_, "\033[%dA", drawn_lines_);
    for (const auto& name : order_) std::fprintf(out_, "\033[2K%s\n", line(name).c_str());
    drawn_lines_ = static_cast<int>(order_.size());
    std::fflush(out_);
    return;
  }
  const auto now = std::chrono::steady_clock::now();
  if (!force && now - last_plain_ < std::chrono::seconds(2)) return;
  last_plain_ = now;
  const double t = std::chrono::duration<double>(now - start_).count();
  for (const auto& name : order_) {
    auto& e = entries_[name];
    const std::string l = line(name);
    if (l == e.printed) continue;
    e.printed = l;
    std::fprintf(out_, "[%7.1fs] %s\n", t, l.c_str());
  }
  std::fflush(out_);
}

}  // namespace parallax::cli
