#include "parallax/eval/map_metrics.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <tuple>

#include <Eigen/Eigenvalues>

namespace parallax::eval {
namespace {

std::size_t col(const CsvTable& t, const char* name) {
  return *t.column(name);
}

}  // namespace

MapFile read_map_csv(const std::string& path) {
  const CsvTable t = CsvTable::read(path, {"id", "x", "y", "z", "cxx", "cxy", "cxz", "cyy", "cyz", "czz",
                                           "parametrization", "birth_frame", "coop_updates", "gt_x", "gt_y", "gt_z"});
  MapFile out;
  out.rejected = t.rejected();
  for (std::size_t r = 0; r < t.rows(); ++r) {
    RowReader row(t, r);
    MapLandmark l;
    l.id = row.integer(col(t, "id"));
    l.p_w = {row.num(col(t, "x")), row.num(col(t, "y")), row.num(col(t, "z"))};
    const double cxx = row.num(col(t, "cxx")), cxy = row.num(col(t, "cxy")), cxz = row.num(col(t, "cxz"));
    const double cyy = row.num(col(t, "cyy")), cyz = row.num(col(t, "cyz")), czz = row.num(col(t, "czz"));
    l.cov << cxx, cxy, cxz, cxy, cyy, cyz, cxz, cyz, czz;
    l.parametrization = row.str(col(t, "parametrization"));
    l.birth_frame = row.integer(col(t, "birth_frame"));
    l.coop_updates = row.integer(col(t, "coop_updates"));
    l.p_gt = {row.num(col(t, "gt_x")), row.num(col(t, "gt_y")), row.num(col(t, "gt_z"))};
    if (!row.ok()) {
      out.rejected.push_back({t.line(r), row.error()});
      continue;
    }
    if (!l.p_w.allFinite()) {
      out.rejected.push_back({t.line(r), "landmark " + std::to_string(l.id) + ": non-finite position"});
      continue;
    }
    if (!l.cov.allFinite() || Eigen::SelfAdjointEigenSolver<Mat3>(l.cov).eigenvalues().minCoeff() < -1e-12) {
      out.rejected.push_back(
          {t.line(r), "landmark " + std::to_string(l.id) + ": covariance not positive semi-definite"});
      continue;
    }
    out.landmarks.push_back(l);
  }
  return out;
}

LandmarkFile read_landmarks_csv(const std::string& path) {
  const CsvTable t = CsvTable::read(path, {"id", "birth_frame", "birth_u", "birth_v", "deleted_frame",
                                           "frames_to_converge", "coop_frame", "depth", "depth_sigma", "gt_depth"});
  const auto gx = t.column("gt_x"), gy = t.column("gt_y"), gz = t.column("gt_z");
  const auto reverts = t.column("coop_reverts");
  LandmarkFile out;
  out.rejected = t.rejected();
  for (std::size_t r = 0; r < t.rows(); ++r) {
    RowReader row(t, r);
    LandmarkRecord l;
    l.id = row.integer(col(t, "id"));
    l.birth_frame = row.integer(col(t, "birth_frame"));
    l.birth_u = row.num(col(t, "birth_u"));
    l.birth_v = row.num(col(t, "birth_v"));
    l.deleted_frame = row.num(col(t, "deleted_frame"));
    l.frames_to_converge = row.num(col(t, "frames_to_converge"));
    l.coop_frame = row.num(col(t, "coop_frame"));
    l.depth = row.num(col(t, "depth"));
    l.depth_sigma = row.num(col(t, "depth_sigma"));
    l.gt_depth = row.num(col(t, "gt_depth"));
    l.p_gt = {row.num_or_nan(gx), row.num_or_nan(gy), row.num_or_nan(gz)};
    if (reverts) l.coop_reverts = row.integer(*reverts);
    if (!row.ok()) {
      out.rejected.push_back({t.line(r), row.error()});
      continue;
    }
    out.landmarks.push_back(l);
  }
  return out;
}

ConvergenceFile read_convergence_csv(const std::string& path) {
  const CsvTable t = CsvTable::read(path, {"id", "age", "depth_sigma", "depth_error"});
  ConvergenceFile out;
  out.rejected = t.rejected();
  for (std::size_t r = 0; r < t.rows(); ++r) {
    RowReader row(t, r);
    ConvergenceSample s;
    s.id = row.integer(col(t, "id"));
    const long long age = row.integer(col(t, "age"));
    s.depth_sigma = row.num(col(t, "depth_sigma"));
    s.depth_error = row.num(col(t, "depth_error"));
    if (!row.ok()) {
      out.rejected.push_back({t.line(r), row.error()});
      continue;
    }
    if (age < 0 || age > 1'000'000) {
      out.rejected.push_back({t.line(r), "column age: " + std::to_string(age) + " out of range"});
      continue;
    }
    s.age = static_cast<int>(age);
    out.samples.push_back(s);
  }
  return out;
}

PositionErrors landmark_position_errors(const std::vector<MapLandmark>& map, const Sim3& alignment) {
  PositionErrors e;
  e.landmarks = map.size();
  std::vector<double> raw, aligned;
  for (const auto& l : map) {
    if (!l.p_gt.allFinite()) continue;
    ++e.with_truth;
    raw.push_back((l.p_w - l.p_gt).norm());
    aligned.push_back((alignment.apply(l.p_w) - l.p_gt).norm());
  }
  e.raw_m = summarize(raw);
  e.aligned_m = summarize(aligned);
  return e;
}

DepthErrors landmark_depth_errors(const std::vector<LandmarkRecord>& landmarks, double scale) {
  DepthErrors e;
  e.created = landmarks.size();
  std::vector<double> abs, scaled, rel, ftc, ftc_coop;
  for (const auto& l : landmarks) {
    if (std::isfinite(l.depth) && std::isfinite(l.gt_depth) && l.gt_depth > 0.0) {
      ++e.with_truth;
      abs.push_back(std::abs(l.depth - l.gt_depth));
      scaled.push_back(std::abs(scale * l.depth - l.gt_depth));
      rel.push_back(std::abs(l.depth - l.gt_depth) / l.gt_depth);
    }
    if (std::isfinite(l.frames_to_converge)) {
      ++e.converged;
      ftc.push_back(l.frames_to_converge);
    }
    if (std::isfinite(l.coop_frame)) {
      ++e.with_coop;
      if (std::isfinite(l.frames_to_converge)) ftc_coop.push_back(l.frames_to_converge);
    }
  }
  e.abs_m = summarize(abs);
  e.scaled_abs_m = summarize(scaled);
  e.relative = summarize(rel);
  e.frames_to_converge = summarize(ftc);
  e.frames_to_converge_coop = summarize(ftc_coop);
  return e;
}

PairedDepthErrors paired_depth_errors(const std::vector<LandmarkRecord>& a, const std::vector<LandmarkRecord>& b) {
  auto scored = [](const LandmarkRecord& l) {
    return std::isfinite(l.depth) && std::isfinite(l.gt_depth) && l.gt_depth > 0.0 && std::isfinite(l.birth_u) &&
           std::isfinite(l.birth_v) && std::abs(l.birth_u) < 1e9 && std::abs(l.birth_v) < 1e9;
  };
  using Key = std::tuple<long long, long long, long long>;
  auto key = [](const LandmarkRecord& l) {
    return Key{l.birth_frame, std::llround(l.birth_u * 1000.0), std::llround(l.birth_v * 1000.0)};
  };
  std::multimap<Key, const LandmarkRecord*> in_b;
  for (const auto& l : b) {
    if (scored(l)) in_b.emplace(key(l), &l);
  }
  PairedDepthErrors out;
  double sa = 0.0, sb = 0.0;
  for (const auto& l : a) {
    if (!scored(l)) continue;
    const auto it = in_b.find(key(l));
    if (it == in_b.end()) continue;
    sa += std::abs(l.depth - l.gt_depth);
    sb += std::abs(it->second->depth - it->second->gt_depth);
    ++out.pairs;
    in_b.erase(it);  // each landmark of b pairs once
  }
  if (out.pairs > 0) {
    out.a_mean_m = sa / static_cast<double>(out.pairs);
    out.b_mean_m = sb / static_cast<double>(out.pairs);
  }
  return out;
}

ConvergenceCurve convergence_curve(const std::vector<ConvergenceSample>& samples, std::size_t min_count) {
  std::map<int, std::pair<std::vector<double>, std::vector<double>>> by_age;
  for (const auto& s : samples) {
    auto& [sig, err] = by_age[s.age];
    if (std::isfinite(s.depth_sigma)) sig.push_back(s.depth_sigma);
    if (std::isfinite(s.depth_error)) err.push_back(std::abs(s.depth_error));
  }
  ConvergenceCurve c;
  for (auto& [age, v] : by_age) {
    auto& [sig, err] = v;
    if (sig.size() < std::max<std::size_t>(min_count, 1)) continue;
    std::sort(sig.begin(), sig.end());
    std::sort(err.begin(), err.end());
    c.age.push_back(age);
    c.median_sigma.push_back(percentile_sorted(sig, 50.0));
    c.median_abs_error.push_back(err.empty() ? std::numeric_limits<double>::quiet_NaN() : percentile_sorted(err, 50.0));
    c.count.push_back(sig.size());
  }
  return c;
}

}  // namespace parallax::eval
