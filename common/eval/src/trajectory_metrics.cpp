#include "parallax/eval/trajectory_metrics.hpp"

#include <cmath>
#include <numbers>

#include "parallax/geometry/so3.hpp"

namespace parallax::eval {
namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;

double rotation_angle_deg(const Mat3& R) {
  return geometry::so3_log(R).norm() * kRadToDeg;
}

struct Aligned {
  bool valid = false;
  std::string reason;
  Sim3 S;
  Association assoc;
};

Aligned associate_and_align(const Trajectory& gt, const Trajectory& est, Alignment alignment,
                            const AssociationOptions& association, int n_to_align) {
  Aligned a;
  a.assoc = associate(gt, est, association);
  if (a.assoc.size() == 0) {
    a.reason = "no associated poses (max_diff " + std::to_string(association.max_diff_s) + " s, offset " +
               std::to_string(association.offset_s) + " s)";
    return a;
  }
  switch (alignment) {
    case Alignment::kNone: break;
    case Alignment::kOrigin: {
      const geometry::SE3 T = gt.poses[a.assoc.ref[0]] * est.poses[a.assoc.est[0]].inverse();
      a.S.R = T.rotation();
      a.S.t = T.translation();
      break;
    }
    case Alignment::kSE3:
    case Alignment::kSim3: {
      std::size_t n = a.assoc.size();
      if (n_to_align > 0) n = std::min<std::size_t>(n, static_cast<std::size_t>(n_to_align));
      std::vector<Vec3> src, dst;
      for (std::size_t k = 0; k < n; ++k) {
        src.push_back(est.poses[a.assoc.est[k]].translation());
        dst.push_back(gt.poses[a.assoc.ref[k]].translation());
      }
      if (!umeyama(src, dst, alignment == Alignment::kSim3, &a.S)) {
        a.reason =
            "alignment degenerate (" + std::to_string(n) + " pairs; Umeyama needs >= 3 positions spanning a plane)";
        return a;
      }
      break;
    }
  }
  a.valid = true;
  return a;
}

}  // namespace

AteResult compute_ate(const Trajectory& gt, const Trajectory& est, const AteOptions& options) {
  AteResult r;
  r.alignment = options.alignment;
  const Aligned a = associate_and_align(gt, est, options.alignment, options.association, options.n_to_align);
  r.pairs = a.assoc.size();
  if (!a.valid) {
    r.reason = a.reason;
    return r;
  }
  r.transform = a.S;
  r.scale_error = std::abs(a.S.s - 1.0);
  std::vector<double> rot;
  for (std::size_t k = 0; k < a.assoc.size(); ++k) {
    const auto& G = gt.poses[a.assoc.ref[k]];
    const geometry::SE3 E = a.S.apply(est.poses[a.assoc.est[k]]);
    r.t_s.push_back(to_seconds(gt.stamps[a.assoc.ref[k]]));
    r.gt_positions.push_back(G.translation());
    r.est_aligned.push_back(E.translation());
    r.error_m.push_back((G.translation() - E.translation()).norm());
    rot.push_back(rotation_angle_deg(G.rotation().transpose() * E.rotation()));
  }
  r.translation_m = summarize(r.error_m);
  r.rotation_deg = summarize(rot);
  r.valid = true;
  return r;
}

RpeResult compute_rpe(const Trajectory& gt, const Trajectory& est, const RpeOptions& options) {
  RpeResult r;
  if (!(options.delta > 0.0)) {
    r.reason = "delta must be positive";
    return r;
  }
  const Aligned a = associate_and_align(gt, est, options.alignment, options.association, -1);
  if (!a.valid) {
    r.reason = a.reason;
    return r;
  }
  const std::size_t n = a.assoc.size();
  std::vector<geometry::SE3> Q, P;
  for (std::size_t k = 0; k < n; ++k) {
    Q.push_back(gt.poses[a.assoc.ref[k]]);
    P.push_back(a.S.apply(est.poses[a.assoc.est[k]]));
  }
  std::vector<std::pair<std::size_t, std::size_t>> segments;
  if (options.unit == DeltaUnit::kFrames) {
    const auto d = static_cast<std::size_t>(std::llround(options.delta));
    if (d == 0) {
      r.reason = "delta in frames must be >= 1";
      return r;
    }
    for (std::size_t i = 0; i + d < n; i += d) segments.emplace_back(i, i + d);
  } else {
    std::size_t i = 0;
    double path = 0.0;
    for (std::size_t j = 1; j < n; ++j) {
      path += (Q[j].translation() - Q[j - 1].translation()).norm();
      if (path >= options.delta) {
        segments.emplace_back(i, j);
        i = j;
        path = 0.0;
      }
    }
  }
  if (segments.empty()) {
    r.reason = "delta " + std::to_string(options.delta) + (options.unit == DeltaUnit::kFrames ? " frames" : " m") +
               " produced no pose pairs among " + std::to_string(n);
    return r;
  }
  std::vector<double> tr, rot;
  for (const auto& [i, j] : segments) {
    const geometry::SE3 E = (Q[i].inverse() * Q[j]).inverse() * (P[i].inverse() * P[j]);
    tr.push_back(E.translation().norm());
    rot.push_back(rotation_angle_deg(E.rotation()));
  }
  r.pairs = segments.size();
  r.translation_m = summarize(tr);
  r.rotation_deg = summarize(rot);
  r.valid = true;
  return r;
}

}  // namespace parallax::eval
