#include "parallax/eval/trajectory.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "parallax/base/errors.hpp"
#include "parallax/base/out_file.hpp"

namespace parallax::eval {

std::vector<Vec3> Trajectory::positions() const {
  std::vector<Vec3> p;
  p.reserve(poses.size());
  for (const auto& T : poses) p.push_back(T.translation());
  return p;
}

std::optional<TimestampNs> parse_seconds(std::string_view s) {
  if (s.empty()) return std::nullopt;
  if (s.find_first_of("eEnNiI") != std::string_view::npos) {
    const auto d = parse_double(s);
    if (!d || !std::isfinite(*d) || std::abs(*d) > 9.2e9) return std::nullopt;
    return from_seconds(*d);
  }
  bool negative = false;
  if (s.front() == '-' || s.front() == '+') {
    negative = s.front() == '-';
    s.remove_prefix(1);
  }
  const auto dot = s.find('.');
  const std::string_view int_part = s.substr(0, dot);
  const std::string_view frac_part = dot == std::string_view::npos ? std::string_view() : s.substr(dot + 1);
  if (int_part.empty() && frac_part.empty()) return std::nullopt;
  if (int_part.size() > 10) return std::nullopt;  // beyond int64 nanoseconds
  long long secs = 0;
  for (char c : int_part) {
    if (c < '0' || c > '9') return std::nullopt;
    secs = secs * 10 + (c - '0');
  }
  long long frac_ns = 0;
  int digits = 0;
  bool round_up = false;
  for (char c : frac_part) {
    if (c < '0' || c > '9') return std::nullopt;
    if (digits < 9) {
      frac_ns = frac_ns * 10 + (c - '0');
    } else if (digits == 9) {
      round_up = c >= '5';
    }
    ++digits;
  }
  for (int d = std::min(digits, 9); d < 9; ++d) frac_ns *= 10;
  TimestampNs ns = secs * 1'000'000'000LL + frac_ns + (round_up ? 1 : 0);
  return negative ? -ns : ns;
}

namespace {

/// Splits on spaces, tabs and commas.
std::vector<std::string_view> tokens(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == ',' || line[i] == '\r')) ++i;
    const std::size_t start = i;
    while (i < line.size() && !(line[i] == ' ' || line[i] == '\t' || line[i] == ',' || line[i] == '\r')) ++i;
    if (i > start) out.push_back(line.substr(start, i - start));
  }
  return out;
}

}  // namespace

TumFile read_tum(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ConfigError(path, "cannot open TUM trajectory file");
  TumFile out;
  std::string line;
  std::size_t line_no = 0;
  static const char* kNames[] = {"timestamp", "tx", "ty", "tz", "qx", "qy", "qz", "qw"};
  while (std::getline(in, line)) {
    ++line_no;
    const auto tok = tokens(line);
    if (tok.empty() || tok.front().front() == '#') continue;
    auto reject = [&](std::string why) { out.rejected.push_back({line_no, std::move(why)}); };
    if (tok.size() != 8) {
      reject("expected 8 fields (timestamp tx ty tz qx qy qz qw), found " + std::to_string(tok.size()) +
             (in.eof() ? " (truncated last line?)" : ""));
      continue;
    }
    const auto stamp = parse_seconds(tok[0]);
    if (!stamp) {
      reject("timestamp '" + std::string(tok[0]) + "' is not a number");
      continue;
    }
    double v[7];
    bool ok = true;
    for (int k = 0; k < 7 && ok; ++k) {
      const auto d = parse_double(tok[k + 1]);
      if (!d || !std::isfinite(*d)) {
        reject(std::string(kNames[k + 1]) + " '" + std::string(tok[k + 1]) + "' is not a finite number");
        ok = false;
      } else {
        v[k] = *d;
      }
    }
    if (!ok) continue;
    const Quat q(v[6], v[3], v[4], v[5]);
    if (q.norm() < 1e-6) {
      reject("quaternion has zero norm");
      continue;
    }
    if (!out.trajectory.stamps.empty() && *stamp <= out.trajectory.stamps.back()) {
      reject("timestamp " + std::string(tok[0]) + " is not after the previous one");
      continue;
    }
    out.trajectory.push_back(*stamp, geometry::SE3(q, Vec3(v[0], v[1], v[2])));
  }
  return out;
}

Trajectory read_tum_strict(const std::string& path) {
  TumFile f = read_tum(path);
  if (!f.rejected.empty()) {
    throw ConfigError(path + ":" + std::to_string(f.rejected.front().line) + ": " + f.rejected.front().reason);
  }
  return std::move(f.trajectory);
}

void write_tum(const std::string& path, const Trajectory& trajectory) {
  OutFile out = OutFile::atomic(path);
  char buf[256];
  for (std::size_t i = 0; i < trajectory.size(); ++i) {
    const TimestampNs t = trajectory.stamps[i];
    const TimestampNs a = t < 0 ? -t : t;
    const auto& p = trajectory.poses[i].translation();
    const auto& q = trajectory.poses[i].quaternion();
    std::snprintf(buf, sizeof buf, "%s%lld.%09lld %.9f %.9f %.9f %.9f %.9f %.9f %.9f\n", t < 0 ? "-" : "",
                  static_cast<long long>(a / 1'000'000'000LL), static_cast<long long>(a % 1'000'000'000LL), p.x(),
                  p.y(), p.z(), q.x(), q.y(), q.z(), q.w());
    out << buf;
  }
  out.commit();
}

Association associate(const Trajectory& ref, const Trajectory& est, const AssociationOptions& options) {
  const auto offset = from_seconds(options.offset_s);
  const auto max_diff = from_seconds(options.max_diff_s);
  // Shifted estimate stamps; iterate over the shorter trajectory as evo does.
  std::vector<TimestampNs> est_t(est.stamps);
  for (auto& t : est_t) t += offset;
  const bool ref_shorter = ref.size() <= est.size();
  const std::vector<TimestampNs>& shortv = ref_shorter ? ref.stamps : est_t;
  const std::vector<TimestampNs>& longv = ref_shorter ? est_t : ref.stamps;

  // best[j] = (index in short, |Δt|) for each long index taken.
  std::vector<std::pair<std::size_t, TimestampNs>> best(longv.size(), {SIZE_MAX, 0});
  for (std::size_t i = 0; i < shortv.size(); ++i) {
    const auto it = std::lower_bound(longv.begin(), longv.end(), shortv[i]);
    std::size_t j = SIZE_MAX;
    TimestampNs d = 0;
    if (it != longv.end()) {
      j = static_cast<std::size_t>(it - longv.begin());
      d = *it - shortv[i];
    }
    if (it != longv.begin()) {
      const auto jp = static_cast<std::size_t>(it - longv.begin()) - 1;
      const TimestampNs dp = shortv[i] - longv[jp];
      if (j == SIZE_MAX || dp <= d) {
        j = jp;
        d = dp;
      }
    }
    if (j == SIZE_MAX || d > max_diff) continue;
    if (best[j].first == SIZE_MAX || d < best[j].second) best[j] = {i, d};
  }
  Association a;
  for (std::size_t j = 0; j < longv.size(); ++j) {
    if (best[j].first == SIZE_MAX) continue;
    a.ref.push_back(ref_shorter ? best[j].first : j);
    a.est.push_back(ref_shorter ? j : best[j].first);
  }
  return a;
}

}  // namespace parallax::eval
