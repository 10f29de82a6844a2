#include "parallax/dataset/tum.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "parallax/base/errors.hpp"
#include "parallax/base/out_file.hpp"

namespace parallax::dataset {
namespace {

namespace fs = std::filesystem;

[[noreturn]] void line_error(const fs::path& file, int line, const std::string& what) {
  throw ConfigError(file.string() + ":" + std::to_string(line), what);
}

std::vector<std::string_view> split_fields(std::string_view s) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < s.size()) {
    while (i < s.size() && (s[i] == ' ' || s[i] == '\t' || s[i] == '\r')) ++i;
    if (i >= s.size()) break;
    std::size_t j = i;
    while (j < s.size() && s[j] != ' ' && s[j] != '\t' && s[j] != '\r') ++j;
    out.push_back(s.substr(i, j - i));
    i = j;
  }
  return out;
}

/// Calls fn(fields, line_number) for every non-comment, non-blank line.
template <class Fn>
void for_each_record(const fs::path& path, Fn&& fn) {
  std::ifstream in(path);
  if (!in) throw ConfigError(path.string(), "cannot open file (missing or unreadable)");
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    const auto fields = split_fields(line);
    if (fields.empty() || fields[0].front() == '#') continue;
    fn(fields, n);
  }
  if (in.bad()) throw ConfigError(path.string(), "read error");
}

bool parse_double(std::string_view s, double& v) {
  const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  return ec == std::errc() && p == s.data() + s.size() && std::isfinite(v);
}

std::string shortest(double v) {
  char buf[64];
  const auto [p, ec] = std::to_chars(buf, buf + sizeof buf, v);
  return ec == std::errc() ? std::string(buf, p) : std::to_string(v);
}

OutFile open_out(const fs::path& path, const std::string& header) {
  OutFile out = OutFile::atomic(path);
  std::istringstream lines(header);
  for (std::string l; std::getline(lines, l);) out << "# " << l << "\n";
  return out;
}

}  // namespace

std::optional<TimestampNs> parse_stamp(std::string_view s) {
  bool negative = false;
  if (!s.empty() && (s.front() == '-' || s.front() == '+')) {
    negative = s.front() == '-';
    s.remove_prefix(1);
  }
  const std::size_t dot = s.find('.');
  const std::string_view ip = s.substr(0, dot);
  const std::string_view fp = dot == std::string_view::npos ? std::string_view() : s.substr(dot + 1);
  if (ip.empty() && fp.empty()) return std::nullopt;
  if (fp.size() > 9 || ip.size() > 10) return std::nullopt;
  std::int64_t secs = 0;
  for (char c : ip) {
    if (c < '0' || c > '9') return std::nullopt;
    secs = secs * 10 + (c - '0');
  }
  std::int64_t frac = 0;
  for (char c : fp) {
    if (c < '0' || c > '9') return std::nullopt;
    frac = frac * 10 + (c - '0');
  }
  for (std::size_t k = fp.size(); k < 9; ++k) frac *= 10;
  if (secs >= kMaxStampSeconds) return std::nullopt;  // 10 digits would overflow int64 ns
  const std::int64_t ns = secs * 1'000'000'000 + frac;
  return negative ? -ns : ns;
}

std::string format_stamp(TimestampNs t) {
  const bool negative = t < 0;
  const std::uint64_t a = negative ? static_cast<std::uint64_t>(-(t + 1)) + 1 : static_cast<std::uint64_t>(t);
  char buf[40];
  std::snprintf(buf, sizeof buf, "%s%llu.%09llu", negative ? "-" : "",
                static_cast<unsigned long long>(a / 1'000'000'000ULL),
                static_cast<unsigned long long>(a % 1'000'000'000ULL));
  return buf;
}

std::vector<ListEntry> read_file_list(const fs::path& path) {
  std::vector<ListEntry> out;
  for_each_record(path, [&](const std::vector<std::string_view>& f, int line) {
    if (f.size() != 2) {
      line_error(path, line, "expected 'timestamp path' (2 fields), got " + std::to_string(f.size()) + " fields");
    }
    const auto t = parse_stamp(f[0]);
    if (!t)
      line_error(path, line,
                 "bad timestamp '" + std::string(f[0]) + "' (seconds, at most 9 decimals, |t| < 4611686018)");
    if (!out.empty() && *t <= out.back().stamp) {
      line_error(path, line,
                 "timestamp " + std::string(f[0]) + " is not after the previous one (line " +
                     std::to_string(out.back().line) + ")");
    }
    out.push_back({*t, std::string(f[1]), line});
  });
  return out;
}

void write_file_list(const fs::path& path, const std::vector<ListEntry>& entries, const std::string& header) {
  OutFile out = open_out(path, header);
  for (const auto& e : entries) out << format_stamp(e.stamp) << ' ' << e.path << '\n';
  out.commit();
}

std::vector<StampedPose> read_trajectory(const fs::path& path) {
  std::vector<StampedPose> out;
  int prev_line = 0;
  for_each_record(path, [&](const std::vector<std::string_view>& f, int line) {
    if (f.size() != 8) {
      line_error(path, line,
                 "expected 'timestamp tx ty tz qx qy qz qw' (8 fields), got " + std::to_string(f.size()) + " fields");
    }
    const auto t = parse_stamp(f[0]);
    if (!t)
      line_error(path, line,
                 "bad timestamp '" + std::string(f[0]) + "' (seconds, at most 9 decimals, |t| < 4611686018)");
    double v[7];
    static const char* names[7] = {"tx", "ty", "tz", "qx", "qy", "qz", "qw"};
    for (int i = 0; i < 7; ++i) {
      if (!parse_double(f[static_cast<std::size_t>(i) + 1], v[i])) {
        line_error(path, line,
                   std::string("bad ") + names[i] + " '" + std::string(f[static_cast<std::size_t>(i) + 1]) +
                       "' (not a finite number)");
      }
    }
    const Quat q(v[6], v[3], v[4], v[5]);
    const double n = q.norm();
    if (!(n > 0.99 && n < 1.01)) {
      line_error(path, line, "quaternion (qx qy qz qw) has norm " + shortest(n) + ", not a unit quaternion");
    }
    if (!out.empty() && *t <= out.back().stamp) {
      line_error(
          path, line,
          "timestamp " + std::string(f[0]) + " is not after the previous one (line " + std::to_string(prev_line) + ")");
    }
    prev_line = line;
    out.push_back({*t, geometry::SE3(q, Vec3(v[0], v[1], v[2]))});
  });
  return out;
}

std::string format_pose_line(const StampedPose& p) {
  const Vec3& t = p.T_w_c.translation();
  const Quat& q = p.T_w_c.quaternion();
  std::string s = format_stamp(p.stamp);
  for (double v : {t.x(), t.y(), t.z(), q.x(), q.y(), q.z(), q.w()}) {
    s += ' ';
    s += shortest(v);
  }
  return s;
}

void write_trajectory(const fs::path& path, const std::vector<StampedPose>& poses, const std::string& header) {
  OutFile out = open_out(path, header);
  for (const auto& p : poses) out << format_pose_line(p) << '\n';
  out.commit();
}

Trajectory::Trajectory(std::vector<StampedPose> poses) : poses_(std::move(poses)) {
  for (std::size_t i = 1; i < poses_.size(); ++i) {
    if (poses_[i].stamp <= poses_[i - 1].stamp)
      throw std::invalid_argument("Trajectory: stamps must be strictly increasing");
  }
}

std::optional<geometry::SE3> Trajectory::lookup(TimestampNs t, const LookupOptions& opt) const {
  if (poses_.empty()) return std::nullopt;
  const auto it = std::lower_bound(poses_.begin(), poses_.end(), t,
                                   [](const StampedPose& p, TimestampNs s) { return p.stamp < s; });
  if (it != poses_.end() && it->stamp == t) return it->T_w_c;
  if (it != poses_.begin() && it != poses_.end()) {
    const StampedPose& a = *(it - 1);
    const StampedPose& b = *it;
    if (to_seconds(b.stamp - a.stamp) <= opt.max_gap_s) {
      const double s = static_cast<double>(t - a.stamp) / static_cast<double>(b.stamp - a.stamp);
      const Vec3 p = (1 - s) * a.T_w_c.translation() + s * b.T_w_c.translation();
      return geometry::SE3(a.T_w_c.quaternion().slerp(s, b.T_w_c.quaternion()), p);
    }
  }
  const StampedPose* best = nullptr;
  if (it != poses_.end()) best = &*it;
  if (it != poses_.begin() && (best == nullptr || t - (it - 1)->stamp < best->stamp - t)) best = &*(it - 1);
  if (std::abs(to_seconds(best->stamp - t)) <= opt.max_time_offset_s) return best->T_w_c;
  return std::nullopt;
}

}  // namespace parallax::dataset
