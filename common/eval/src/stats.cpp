#include "parallax/eval/stats.hpp"

#include <algorithm>
#include <cmath>

namespace parallax::eval {

double percentile_sorted(std::span<const double> sorted, double p) {
  if (sorted.empty()) return std::numeric_limits<double>::quiet_NaN();
  const double rank = std::clamp(p, 0.0, 100.0) / 100.0 * static_cast<double>(sorted.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(rank));
  const auto hi = static_cast<std::size_t>(std::ceil(rank));
  return sorted[lo] + (rank - static_cast<double>(lo)) * (sorted[hi] - sorted[lo]);
}

Stats summarize(std::span<const double> samples) {
  Stats s;
  std::vector<double> v;
  v.reserve(samples.size());
  for (double x : samples) {
    if (std::isfinite(x)) {
      v.push_back(x);
    } else {
      ++s.skipped;
    }
  }
  s.count = v.size();
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  double sum = 0.0, sum_sq = 0.0;
  for (double x : v) {
    sum += x;
    sum_sq += x * x;
  }
  const double n = static_cast<double>(v.size());
  s.mean = sum / n;
  double var = 0.0;
  for (double x : v) var += (x - s.mean) * (x - s.mean);
  s.std = std::sqrt(var / n);
  s.rmse = std::sqrt(sum_sq / n);
  s.min = v.front();
  s.max = v.back();
  s.median = percentile_sorted(v, 50.0);
  s.p90 = percentile_sorted(v, 90.0);
  s.p99 = percentile_sorted(v, 99.0);
  return s;
}

std::vector<TopicRate> topic_rates(const std::map<std::string, std::uint64_t>& bytes, double duration_s) {
  std::vector<TopicRate> out;
  for (const auto& [topic, b] : bytes) {
    out.push_back({topic, b, duration_s > 0.0 ? static_cast<double>(b) / duration_s : 0.0});
  }
  return out;
}

}  // namespace parallax::eval
