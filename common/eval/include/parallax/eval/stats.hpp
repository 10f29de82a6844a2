#pragma once
/// Summary statistics of an error sample, and per-topic byte rates.
///
/// Percentiles use linear interpolation between closest ranks (numpy's default,
/// `np.percentile(..., method="linear")`): for sorted x[0..n-1], p ∈ [0, 100],
/// rank r = p/100·(n−1), value = x[⌊r⌋] + (r−⌊r⌋)·(x[⌈r⌉] − x[⌊r⌋]).
/// `std` is the population standard deviation (divides by n), as evo's statistics do.
/// Non-finite samples are skipped and counted in `skipped`.
#include <cstdint>
#include <limits>
#include <map>
#include <span>
#include <string>
#include <vector>

namespace parallax::eval {

struct Stats {
  std::size_t count = 0;    ///< finite samples used
  std::size_t skipped = 0;  ///< non-finite samples ignored
  double mean = 0.0;
  double median = 0.0;
  double std = 0.0;
  double min = 0.0;
  double max = 0.0;
  double rmse = 0.0;  ///< sqrt(mean(x²))
  double p90 = 0.0;
  double p99 = 0.0;
  bool empty() const { return count == 0; }
};

Stats summarize(std::span<const double> samples);

/// Percentile p ∈ [0, 100] of an ascending-sorted, non-empty sample (linear interpolation).
double percentile_sorted(std::span<const double> sorted, double p);

struct TopicRate {
  std::string topic;
  std::uint64_t bytes = 0;
  double bytes_per_s = 0.0;  ///< bytes / duration; 0 when the duration is not positive
};

/// bytes per topic → bytes/s per topic over `duration_s`, sorted by topic name.
std::vector<TopicRate> topic_rates(const std::map<std::string, std::uint64_t>& bytes, double duration_s);

}  // namespace parallax::eval
