#pragma once
/// A robot keyframe and a human keyframe from the synthetic world with ground truth, for the
/// accuracy tests and the benchmark. Robot features are Shi–Tomasi corners of the robot
/// image; their true 3-D points come from the renderer's exact depth map; their inverse depth
/// is perturbed by N(0, (rel_sigma·ρ)²) and given σ_ρ = rel_sigma·ρ (an EKF feature whose
/// depth is still uncertain). Ground truth of the match: the true point projected with the
/// human's true pose; seen iff in front, inside image 2 and not occluded (exact depth map
/// agrees within 1 %): a match within the tolerance of it is correct; visible (eligible for
/// recall) iff seen and at ≥ `border` px from the image edge.
#include <memory>
#include <random>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "parallax/config/scenario.hpp"
#include "parallax/coop/initializer.hpp"
#include "parallax/coop/search_space.hpp"
#include "parallax/sim/renderer.hpp"

namespace parallax::test {

struct FeatureTruth {
  Vec3 p_w = Vec3::Zero();      ///< true point
  Vec3 p_est_w = Vec3::Zero();  ///< the perturbed estimate given to the initializer
  bool visible2 = false;        ///< visible in the human image (see file comment): eligible for recall
  /// The true point projects into the human image (at any distance from its edge) and is not
  /// occluded there: a match within the tolerance of uv2 is correct.
  bool seen2 = false;
  /// false: the ground truth does not hold here (a real pair's model is known to fail), the
  /// feature is left out of precision and recall.
  bool judged = true;
  Vec2 uv2 = Vec2::Zero();    ///< true projection in the human image
  double parallax_rad = 0.0;  ///< true parallax angle between the two camera centres
};

struct SimPair {
  RobotKeyframe robot;
  HumanKeyframe human;
  geometry::SE3 T_w_human_true;
  std::vector<FeatureTruth> truth;  ///< parallel to robot.features
};

struct SimPairOptions {
  int robot_frame = 0;
  int human_frame = 0;
  int max_features = 100;
  double rel_sigma = 0.3;            ///< σ_ρ / ρ
  std::uint64_t seed = 1;            ///< depth perturbation
  bool reported_human_pose = false;  ///< true: the human's noisy reported pose + covariance
  int border = 24;                   ///< features and visibility this far from the image edges
  /// Keep only features whose true point satisfies this (e.g. "on the marker wall").
  std::function<bool(const Vec3&)> keep;
};

inline int find_agent(const sim::Scenario& s, AgentRole role) {
  for (std::size_t i = 0; i < s.agents.size(); ++i) {
    if (s.agents[i].role == role) return static_cast<int>(i);
  }
  return -1;
}

/// Robot feature `id` at uv, from camera centre c1, whose true point is P: its inverse-depth
/// prior has the true direction and ρ perturbed by `noise` standard deviations of
/// rel_sigma · ρ (kept above 0.2 ρ); `truth` gets the true and the estimated point and the
/// parallax angle to the second camera centre c2.
inline KeyframeFeature feature_with_prior(FeatureId id, const Vec2& uv, const Vec3& c1, const Vec3& P, const Vec3& c2,
                                          double rel_sigma, double noise, FeatureTruth& truth) {
  const Vec3 m = (P - c1).normalized();
  const double rho = 1.0 / (P - c1).norm();
  const double sigma = rel_sigma * rho;
  const double rho_est = std::max(rho + sigma * noise, 0.2 * rho);
  KeyframeFeature f;
  f.id = id;
  f.uv = uv;
  // Element by element: the comma initializer trips GCC 12's false -Warray-bounds with AVX
  // (PR 106247) in every file that includes this header.
  f.inverse_depth(0) = c1.x();
  f.inverse_depth(1) = c1.y();
  f.inverse_depth(2) = c1.z();
  f.inverse_depth(3) = std::atan2(m.x(), m.z());
  f.inverse_depth(4) = std::atan2(-m.y(), std::hypot(m.x(), m.z()));
  f.inverse_depth(5) = rho_est;
  f.inverse_depth_cov(5, 5) = sigma * sigma;
  truth.p_w = P;
  truth.p_est_w = c1 + m / rho_est;
  truth.parallax_rad = coop::parallax_angle(P, c1, c2);
  return f;
}

inline SimPair make_sim_pair(const sim::Scenario& scenario, const std::shared_ptr<const sim::Renderer>& renderer,
                             const SimPairOptions& o, const coop::DescribeOptions& describe) {
  const int ri = find_agent(scenario, AgentRole::kRobot), hi = find_agent(scenario, AgentRole::kHuman);
  if (ri < 0 || hi < 0) throw std::runtime_error("scenario needs a robot and a human");
  sim::AgentSimulator rsim(scenario, ri, renderer), hsim(scenario, hi, renderer);
  const sim::Frame rf = rsim.frame(o.robot_frame), hf = hsim.frame(o.human_frame);
  SimPair p;
  p.robot.robot_id = scenario.agents[ri].id;
  p.robot.seq = o.robot_frame;
  p.robot.stamp = rf.stamp;
  p.robot.intrinsics = scenario.agents[ri].intrinsics;
  p.robot.pose.T_w_c = rf.T_w_c;
  p.robot.image = rf.gray;
  p.human.human_id = scenario.agents[hi].id;
  p.human.seq = o.human_frame;
  p.human.stamp = hf.stamp;
  p.human.intrinsics = scenario.agents[hi].intrinsics;
  p.human.image = hf.gray;
  p.T_w_human_true = hf.T_w_c;
  if (o.reported_human_pose) {
    p.human.pose = hf.reported;
  } else {
    p.human.pose.T_w_c = hf.T_w_c;
  }
  const geometry::Camera cam1(p.robot.intrinsics), cam2(p.human.intrinsics);
  // Shi–Tomasi corners away from the border (more than needed: some are filtered by `keep`).
  cv::Mat mask(rf.gray.size(), CV_8UC1, cv::Scalar(0));
  mask(cv::Rect(o.border, o.border, rf.gray.cols - 2 * o.border, rf.gray.rows - 2 * o.border)).setTo(255);
  std::vector<cv::Point2f> corners;
  cv::goodFeaturesToTrack(rf.gray, corners, o.keep ? 4 * o.max_features : o.max_features, 0.01, 12, mask);
  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> g(0.0, 1.0);
  const Vec3 c1 = rf.T_w_c.translation();
  const geometry::SE3 T_h_w = hf.T_w_c.inverse();
  for (const auto& c : corners) {
    if (static_cast<int>(p.robot.features.size()) >= o.max_features) break;
    const Vec2 uv(std::round(c.x), std::round(c.y));
    const float z = rf.depth.at<float>(static_cast<int>(uv.y()), static_cast<int>(uv.x()));
    Vec3 r;
    if (!(z > 0) || !cam1.unproject(uv, r)) continue;
    const Vec3 P = rf.T_w_c * Vec3(double(z) * r);
    if (o.keep && !o.keep(P)) continue;
    FeatureTruth t;
    const KeyframeFeature f = feature_with_prior(static_cast<FeatureId>(p.robot.features.size()), uv, c1, P,
                                                 hf.T_w_c.translation(), o.rel_sigma, g(rng), t);
    const Vec3 Pc2 = T_h_w * P;
    if (cam2.project(Pc2, t.uv2) && cam2.in_image(t.uv2, 0.5)) {
      const float z2 =
          hf.depth.at<float>(static_cast<int>(std::round(t.uv2.y())), static_cast<int>(std::round(t.uv2.x())));
      t.seen2 = z2 > 0 && std::abs(z2 - Pc2.z()) < 0.01 * Pc2.z();
      t.visible2 = t.seen2 && cam2.in_image(t.uv2, o.border);
    }
    p.robot.features.push_back(f);
    p.truth.push_back(t);
  }
  coop::describe_features(p.robot, describe);
  return p;
}

/// With BRIEF and the default patches (DescribeOptions), no SIFT.
inline SimPair make_sim_pair(const sim::Scenario& scenario, const std::shared_ptr<const sim::Renderer>& renderer,
                             const SimPairOptions& o, const vision::BriefOptions& brief) {
  coop::DescribeOptions d;
  d.brief = brief;
  return make_sim_pair(scenario, renderer, o, d);
}

/// Precision / recall of one initialize() result against the truth.
struct MatchScore {
  int initialized = 0, correct = 0, eligible = 0, eligible_correct = 0;
  std::array<int, kMatchStatusCount> by_status{};
};

inline MatchScore score(const SimPair& p, const LandmarkUpdate& u, double min_parallax_rad, double tol_px = 2.0) {
  MatchScore s;
  for (std::size_t i = 0; i < u.matches.size(); ++i) {
    const auto& m = u.matches[i];
    const auto& t = p.truth[i];
    s.by_status[static_cast<int>(m.status)]++;
    if (!t.judged) continue;
    const bool eligible = t.visible2 && t.parallax_rad >= min_parallax_rad;
    s.eligible += eligible;
    if (m.status != MatchStatus::kInitialized) continue;
    ++s.initialized;
    const bool ok = t.seen2 && (m.uv_second - t.uv2).norm() <= tol_px;
    s.correct += ok;
    s.eligible_correct += ok && eligible;
  }
  return s;
}

}  // namespace parallax::test
