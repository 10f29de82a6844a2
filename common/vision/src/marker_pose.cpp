#include "parallax/vision/marker_pose.hpp"

#include <algorithm>
#include <cmath>
#include <set>

#include <Eigen/Cholesky>
#include <opencv2/aruco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include "parallax/geometry/so3.hpp"

namespace parallax::vision {

const MapMarker* MarkerMap::find(int id) const {
  for (const auto& m : markers)
    if (m.id == id) return &m;
  return nullptr;
}

std::string MarkerMap::validate() const {
  std::set<int> seen;
  for (std::size_t i = 0; i < markers.size(); ++i) {
    const auto& m = markers[i];
    const std::string at = "markers[" + std::to_string(i) + "] (id " + std::to_string(m.id) + ")";
    if (m.id < 0 || m.id > 49) return at + ".id: must be in [0, 49] (DICT_4X4_50)";
    if (!seen.insert(m.id).second) return at + ".id: duplicate id (each marker id once)";
    if (!(std::isfinite(m.size) && m.size > 0)) return at + ".size: must be > 0 (got " + std::to_string(m.size) + ")";
    if (!m.T_w_m.is_finite()) return at + ".pose: not finite";
  }
  return {};
}

std::array<Vec3, 4> marker_corners_w(const MapMarker& m) {
  const double h = 0.5 * m.size;
  return {m.T_w_m * Vec3(-h, h, 0), m.T_w_m * Vec3(h, h, 0), m.T_w_m * Vec3(h, -h, 0), m.T_w_m * Vec3(-h, -h, 0)};
}

std::vector<MarkerDetection> detect_markers(const cv::Mat& gray) {
  static const cv::Ptr<cv::aruco::Dictionary> dict = cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_50);
  cv::Ptr<cv::aruco::DetectorParameters> params = cv::aruco::DetectorParameters::create();
  params->cornerRefinementMethod = cv::aruco::CORNER_REFINE_SUBPIX;
  std::vector<std::vector<cv::Point2f>> corners;
  std::vector<int> ids;
  cv::aruco::detectMarkers(gray, dict, corners, ids, params);
  std::vector<MarkerDetection> out;
  for (std::size_t i = 0; i < ids.size(); ++i) {
    MarkerDetection d;
    d.id = ids[i];
    for (int k = 0; k < 4; ++k) d.corners[static_cast<std::size_t>(k)] = Vec2(corners[i][k].x, corners[i][k].y);
    out.push_back(d);
  }
  return out;
}

namespace {

struct Correspondence {
  Vec3 p_w;
  Vec2 uv;
};

double shortest_side(const MarkerDetection& d) {
  double s = std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < 4; ++k) s = std::min(s, (d.corners[k] - d.corners[(k + 1) % 4]).norm());
  return s;
}

/// First guess from one marker: IPPE on its undistorted normalised corners.
std::optional<geometry::SE3> ippe_guess(const MarkerDetection& d, const MapMarker& m, const geometry::Camera& camera) {
  const float h = static_cast<float>(0.5 * m.size);
  const std::vector<cv::Point3f> object{{-h, h, 0}, {h, h, 0}, {h, -h, 0}, {-h, -h, 0}};
  std::vector<cv::Point2f> image;
  for (const Vec2& uv : d.corners) {
    Vec3 ray;
    if (!camera.unproject(uv, ray)) return std::nullopt;
    image.emplace_back(static_cast<float>(ray.x()), static_cast<float>(ray.y()));
  }
  cv::Mat rvec, tvec;
  if (!cv::solvePnP(object, image, cv::Mat::eye(3, 3, CV_64F), cv::noArray(), rvec, tvec, false,
                    cv::SOLVEPNP_IPPE_SQUARE))
    return std::nullopt;
  cv::Mat Rcv;
  cv::Rodrigues(rvec, Rcv);
  Mat3 R_c_m;
  Vec3 t_c_m;
  cv::cv2eigen(Rcv, R_c_m);
  cv::cv2eigen(tvec, t_c_m);
  const geometry::SE3 T_c_m(R_c_m, t_c_m);
  return m.T_w_m * T_c_m.inverse();
}

/// Gauss–Newton in pixels; returns the normal matrix JᵀJ at the solution (unscaled) and the
/// residual sum of squares.
bool refine(const std::vector<Correspondence>& cs, const geometry::Camera& camera, int iterations, geometry::SE3& T_w_c,
            Mat6& JtJ, double& rss) {
  for (int it = 0; it <= iterations; ++it) {
    JtJ.setZero();
    Vec6 Jtr = Vec6::Zero();
    rss = 0.0;
    const geometry::SE3 T_c_w = T_w_c.inverse();
    for (const auto& c : cs) {
      Vec2 uv;
      Mat23 J_p;
      if (!camera.project(T_c_w * c.p_w, uv, &J_p)) return false;
      const Vec2 r = c.uv - uv;
      const Eigen::Matrix<double, 2, 6> J =
          J_p * geometry::point_in_camera_pose_jacobian(T_w_c, c.p_w - T_w_c.translation());
      JtJ += J.transpose() * J;
      Jtr += J.transpose() * r;
      rss += r.squaredNorm();
    }
    if (it == iterations) break;
    const Eigen::LDLT<Mat6> ldlt(JtJ);
    if (ldlt.info() != Eigen::Success) return false;
    const Vec6 dx = ldlt.solve(Jtr);
    if (!dx.allFinite()) return false;
    // c = ĉ + δp, R_w_c = exp(δθ) R̂_w_c
    T_w_c = geometry::SE3(Mat3(geometry::so3_exp(dx.tail<3>()) * T_w_c.rotation()),
                          Vec3(T_w_c.translation() + dx.head<3>()));
    if (dx.norm() < 1e-12) {
      iterations = it + 1;  // one more pass for JᵀJ and the residual at the solution
    }
  }
  return true;
}

}  // namespace

std::optional<MarkerPose> pose_from_markers(const std::vector<MarkerDetection>& detections,
                                            const geometry::Camera& camera, const MarkerMap& map,
                                            const MarkerPoseOptions& options) {
  std::vector<Correspondence> cs;
  const MarkerDetection* largest = nullptr;
  const MapMarker* largest_map = nullptr;
  double largest_side = 0.0;
  std::set<int> used;
  for (const auto& d : detections) {
    const MapMarker* m = map.find(d.id);
    const double side = shortest_side(d);
    // A known marker seen once and big enough (an id seen twice is ambiguous: both ignored).
    if (m == nullptr || side < options.min_side_px) continue;
    if (std::count_if(detections.begin(), detections.end(), [&](const MarkerDetection& o) { return o.id == d.id; }) > 1)
      continue;
    const auto corners = marker_corners_w(*m);
    for (std::size_t k = 0; k < 4; ++k) cs.push_back({corners[k], d.corners[k]});
    used.insert(d.id);
    if (side > largest_side) largest_side = side, largest = &d, largest_map = m;
  }
  if (largest == nullptr) return std::nullopt;
  auto guess = ippe_guess(*largest, *largest_map, camera);
  if (!guess) return std::nullopt;
  MarkerPose out;
  out.T_w_c = *guess;
  Mat6 JtJ;
  double rss = 0.0;
  if (!refine(cs, camera, options.iterations, out.T_w_c, JtJ, rss)) return std::nullopt;
  out.rms_px = std::sqrt(rss / static_cast<double>(2 * cs.size()));
  if (!(out.rms_px <= options.max_rms_px)) return std::nullopt;
  const Eigen::LDLT<Mat6> ldlt(JtJ);
  if (ldlt.info() != Eigen::Success || ldlt.vectorD().minCoeff() <= 0) return std::nullopt;
  out.cov = options.corner_sigma_px * options.corner_sigma_px * ldlt.solve(Mat6::Identity());
  out.cov = 0.5 * (out.cov + out.cov.transpose()).eval();
  if (!out.cov.allFinite()) return std::nullopt;
  out.markers = static_cast<int>(used.size());
  return out;
}

}  // namespace parallax::vision
