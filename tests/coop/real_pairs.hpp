#pragma once
/// Real photographs with ground truth, as robot/human keyframe pairs for the matcher's tests
/// and its comparison table (OpenCV's sample data, Debian package opencv-doc, installed by
/// deploy/setup.sh). Three kinds of pair:
///  * aloe: a rectified stereo pair of a textured scene (Middlebury "Aloe", 1282×1110) with its
///    true disparity map (aloeGT.png, disparity = grey level). Rectified cameras share K and
///    differ by a baseline B along x: x2 = x1 − d. The images carry no focal length; f = 500 px
///    and B = 0.2 m are chosen so that the parallax angle B/Z = d/f spans the matcher's φ_min
///    (the geometry — horizontal epipolar lines, x2 = x1 − d — holds for any f).
///  * chessboard: OpenCV's calibrated stereo chessboard set (left/rightNN.jpg, 9×6 inner
///    corners, 25 mm squares): both cameras and their relative pose from cv::stereoCalibrate
///    over all 13 pairs, RadTan distortion; features are the left board corners, the truth
///    the corners found in the right image — a repetitive pattern. The calibration is not
///    exact: its epipolar line misses some detected right corners by 2–4 px, and a matcher
///    held to that line (known pose, band ±ε) is judged against the detected corners anyway.
///  * graffiti: a planar wall under a ~40° viewpoint change (graf1.png → graf3.png, 800×640)
///    with its true homography H (H1to3p.xml). With K assumed (f = 800 px, centred), H is
///    decomposed (cv::decomposeHomographyMat) into the relative pose and the plane (the
///    solution with the plane in front of both cameras, at distance 3 m); the truth of a
///    feature is H·x1, its depth the plane's along its ray. H does not hold over the whole
///    image (graf1 warped by H differs from graf3 along the bottom, v > ~470 in graf3): a
///    feature is judged only where the 15×15 window of warped graf1 at H·x1 correlates with
///    graf3 at ZNCC ≥ 0.8 — a check of the ground truth, made without the matcher.
/// Features (aloe, graffiti) are Shi–Tomasi corners of image 1; every feature gets an inverse
/// depth perturbed by N(0, (0.3ρ)²) with σ_ρ = 0.3ρ, as in sim_pair.hpp.
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "sim_pair.hpp"

namespace parallax::test {

inline const char* kOpenCvData = "/usr/share/doc/opencv-doc/examples/data";

inline bool real_data_available() {
  return std::filesystem::exists(std::string(kOpenCvData) + "/aloeGT.png") &&
         std::filesystem::exists(std::string(kOpenCvData) + "/graf3.png") &&
         std::filesystem::exists(std::string(kOpenCvData) + "/right14.jpg");
}

struct RealPair {
  std::string name;
  SimPair pair;  ///< robot = image 1, human = image 2 (true pose), truth per feature
};

namespace real_detail {

inline cv::Mat read_gray(const std::string& file) {
  cv::Mat m = cv::imread(std::string(kOpenCvData) + "/" + file, cv::IMREAD_GRAYSCALE);
  if (m.empty()) throw std::runtime_error(std::string(kOpenCvData) + "/" + file + ": cannot read");
  return m;
}

/// A robot feature at uv whose true point is P (robot camera at the world origin), with the
/// perturbed inverse-depth prior of sim_pair.hpp.
inline void add_feature(SimPair& p, const Vec2& uv, const Vec3& P, const Vec2* uv2_true, bool seen2, bool visible2,
                        std::mt19937_64& rng, double rel_sigma = 0.3) {
  std::normal_distribution<double> g(0.0, 1.0);
  FeatureTruth t;
  const KeyframeFeature f =
      feature_with_prior(static_cast<FeatureId>(p.robot.features.size()), uv, p.robot.pose.T_w_c.translation(), P,
                         p.human.pose.T_w_c.translation(), rel_sigma, g(rng), t);
  t.seen2 = seen2;
  t.visible2 = seen2 && visible2;
  if (uv2_true) t.uv2 = *uv2_true;
  p.robot.features.push_back(f);
  p.truth.push_back(t);
}

inline std::vector<Vec2> corners(const cv::Mat& img, int n, int border) {
  cv::Mat mask(img.size(), CV_8UC1, cv::Scalar(0));
  mask(cv::Rect(border, border, img.cols - 2 * border, img.rows - 2 * border)).setTo(255);
  std::vector<cv::Point2f> c;
  cv::goodFeaturesToTrack(img, c, n, 0.01, 12, mask);
  std::vector<Vec2> out;
  for (const auto& q : c) out.emplace_back(std::round(q.x), std::round(q.y));
  return out;
}

inline void set_keyframes(SimPair& p, const cv::Mat& img1, const cv::Mat& img2, const geometry::CameraIntrinsics& k1,
                          const geometry::CameraIntrinsics& k2, const geometry::SE3& T_w_c2) {
  p.robot.robot_id = 1;
  p.robot.intrinsics = k1;
  p.robot.image = img1;
  p.human.human_id = 101;
  p.human.intrinsics = k2;
  p.human.image = img2;
  p.human.pose.T_w_c = T_w_c2;
  p.T_w_human_true = T_w_c2;
}

}  // namespace real_detail

/// The aloe stereo pair (see the file comment).
inline RealPair aloe_pair(const coop::DescribeOptions& describe, int max_features = 150, std::uint64_t seed = 1) {
  using namespace real_detail;
  RealPair r{"aloe (rectified stereo, true disparity)", {}};
  const cv::Mat L = read_gray("aloeL.jpg"), R = read_gray("aloeR.jpg"), D = read_gray("aloeGT.png");
  geometry::CameraIntrinsics k;
  k.width = L.cols, k.height = L.rows, k.fx = k.fy = 500.0, k.cx = 0.5 * (L.cols - 1), k.cy = 0.5 * (L.rows - 1);
  const double B = 0.2;
  set_keyframes(r.pair, L, R, k, k, geometry::SE3(Quat::Identity(), Vec3(B, 0, 0)));
  std::mt19937_64 rng(seed);
  const geometry::Camera cam(k);
  for (const Vec2& uv : corners(L, 3 * max_features, 24)) {
    if (static_cast<int>(r.pair.robot.features.size()) >= max_features) break;
    const int d = D.at<std::uint8_t>(static_cast<int>(uv.y()), static_cast<int>(uv.x()));
    if (d <= 0) continue;  // unknown disparity (occluded in the right image)
    const double Z = k.fx * B / d;
    Vec3 ray;
    cam.unproject(uv, ray);
    const Vec2 uv2(uv.x() - d, uv.y());
    add_feature(r.pair, uv, Z * ray, &uv2, cam.in_image(uv2, 0.5), cam.in_image(uv2, 24), rng);
  }
  coop::describe_features(r.pair.robot, describe);
  return r;
}

/// The graffiti wall (see the file comment).
inline RealPair graffiti_pair(const coop::DescribeOptions& describe, int max_features = 150, std::uint64_t seed = 2) {
  using namespace real_detail;
  RealPair r{"graffiti (planar wall, ~40 deg viewpoint change, true homography)", {}};
  const cv::Mat A = read_gray("graf1.png"), B = read_gray("graf3.png");
  cv::Mat H;
  {
    cv::FileStorage fs(std::string(kOpenCvData) + "/H1to3p.xml", cv::FileStorage::READ);
    fs.getFirstTopLevelNode() >> H;
  }
  H.convertTo(H, CV_64F);
  geometry::CameraIntrinsics k;
  k.width = A.cols, k.height = A.rows, k.fx = k.fy = 800.0, k.cx = 0.5 * (A.cols - 1), k.cy = 0.5 * (A.rows - 1);
  const cv::Mat K = (cv::Mat_<double>(3, 3) << k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1);
  std::vector<cv::Mat> Rs, ts, ns;
  cv::decomposeHomographyMat(H, K, Rs, ts, ns);
  // x2 ~ K (R + t nᵀ / d) K⁻¹ x1 with n, d the plane in camera 1 (nᵀX = d). Pick the solution
  // whose plane faces camera 1 and lies in front of both cameras at the image centre.
  const double dist = 3.0;
  const geometry::Camera cam(k);
  int chosen = -1;
  for (std::size_t i = 0; i < Rs.size(); ++i) {
    const Vec3 n(ns[i].at<double>(0), ns[i].at<double>(1), ns[i].at<double>(2));
    Vec3 ray;
    cam.unproject(Vec2(k.cx, k.cy), ray);
    const double lambda = dist / n.dot(ray);
    if (!(lambda > 0)) continue;
    Mat3 Rm;
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) Rm(a, b) = Rs[i].at<double>(a, b);
    const Vec3 t(ts[i].at<double>(0) * dist, ts[i].at<double>(1) * dist, ts[i].at<double>(2) * dist);
    if ((Rm * (lambda * ray) + t).z() > 0) {
      chosen = static_cast<int>(i);
      break;
    }
  }
  if (chosen < 0) throw std::runtime_error("graffiti: no homography decomposition with the plane in front");
  Mat3 R21;
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) R21(a, b) = Rs[static_cast<std::size_t>(chosen)].at<double>(a, b);
  const Vec3 t21(ts[static_cast<std::size_t>(chosen)].at<double>(0) * dist,
                 ts[static_cast<std::size_t>(chosen)].at<double>(1) * dist,
                 ts[static_cast<std::size_t>(chosen)].at<double>(2) * dist);
  const Vec3 n(ns[static_cast<std::size_t>(chosen)].at<double>(0), ns[static_cast<std::size_t>(chosen)].at<double>(1),
               ns[static_cast<std::size_t>(chosen)].at<double>(2));
  const geometry::SE3 T_c2_c1(R21, t21);
  set_keyframes(r.pair, A, B, k, k, T_c2_c1.inverse());
  std::mt19937_64 rng(seed);
  Mat3 Hm;
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) Hm(a, b) = H.at<double>(a, b);
  cv::Mat warped;
  cv::warpPerspective(A, warped, H, B.size(), cv::INTER_LINEAR);
  auto holds = [&](const Vec2& uv2) {
    const int x = static_cast<int>(std::lround(uv2.x())), y = static_cast<int>(std::lround(uv2.y()));
    if (x < 7 || y < 7 || x + 7 >= B.cols || y + 7 >= B.rows) return false;
    cv::Mat r;
    cv::matchTemplate(B(cv::Rect(x - 7, y - 7, 15, 15)), warped(cv::Rect(x - 7, y - 7, 15, 15)), r,
                      cv::TM_CCOEFF_NORMED);
    return r.at<float>(0) >= 0.8f;
  };
  for (const Vec2& uv : corners(A, 3 * max_features, 24)) {
    if (static_cast<int>(r.pair.robot.features.size()) >= max_features) break;
    Vec3 ray;
    cam.unproject(uv, ray);
    const Vec3 P = dist / n.dot(ray) * ray;
    const Vec3 h = Hm * Vec3(uv.x(), uv.y(), 1.0);
    const Vec2 uv2 = h.head<2>() / h.z();
    add_feature(r.pair, uv, P, &uv2, cam.in_image(uv2, 0.5), cam.in_image(uv2, 24), rng);
    if (cam.in_image(uv2, 0.5)) r.pair.truth.back().judged = holds(uv2);
  }
  coop::describe_features(r.pair.robot, describe);
  return r;
}

/// Chessboard stereo: the calibration of the set, then one pair (index 1…14, not 10).
struct ChessboardRig {
  geometry::CameraIntrinsics left, right;
  geometry::SE3 T_c2_c1;
  double rms_px = 0.0;  ///< cv::stereoCalibrate's RMS reprojection error
  bool ok = false;
};

inline std::vector<cv::Point2f> board_corners(const cv::Mat& img) {
  std::vector<cv::Point2f> c;
  if (!cv::findChessboardCorners(img, cv::Size(9, 6), c, cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE))
    return {};
  cv::cornerSubPix(img, c, cv::Size(11, 11), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 30, 0.01));
  return c;
}

inline const ChessboardRig& chessboard_rig() {
  static const ChessboardRig rig = [] {
    using namespace real_detail;
    ChessboardRig rg;
    std::vector<std::vector<cv::Point3f>> obj;
    std::vector<std::vector<cv::Point2f>> pl, pr;
    std::vector<cv::Point3f> board;
    for (int y = 0; y < 6; ++y)
      for (int x = 0; x < 9; ++x) board.emplace_back(0.025f * x, 0.025f * y, 0.f);
    cv::Size size;
    for (int i : {1, 2, 3, 4, 5, 6, 7, 8, 9, 11, 12, 13, 14}) {
      char l[32], r[32];
      std::snprintf(l, sizeof l, "left%02d.jpg", i);
      std::snprintf(r, sizeof r, "right%02d.jpg", i);
      const cv::Mat L = read_gray(l), R = read_gray(r);
      size = L.size();
      auto cl = board_corners(L), cr = board_corners(R);
      if (cl.size() != 54 || cr.size() != 54) continue;
      obj.push_back(board);
      pl.push_back(cl);
      pr.push_back(cr);
    }
    if (obj.size() < 8) return rg;
    cv::Mat K1, D1, K2, D2, R, T, E, F;
    std::vector<cv::Mat> rv, tv;
    cv::calibrateCamera(obj, pl, size, K1, D1, rv, tv);
    cv::calibrateCamera(obj, pr, size, K2, D2, rv, tv);
    rg.rms_px = cv::stereoCalibrate(obj, pl, pr, K1, D1, K2, D2, size, R, T, E, F, cv::CALIB_FIX_INTRINSIC);
    auto intr = [&](const cv::Mat& K, const cv::Mat& D) {
      geometry::CameraIntrinsics k;
      k.width = size.width, k.height = size.height;
      k.fx = K.at<double>(0, 0), k.fy = K.at<double>(1, 1), k.cx = K.at<double>(0, 2), k.cy = K.at<double>(1, 2);
      k.model = geometry::DistortionModel::kRadTan;
      for (int j = 0; j < 5; ++j) k.distortion[static_cast<std::size_t>(j)] = D.at<double>(j);
      return k;
    };
    rg.left = intr(K1, D1);
    rg.right = intr(K2, D2);
    Mat3 Rm;
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) Rm(a, b) = R.at<double>(a, b);
    rg.T_c2_c1 = geometry::SE3(Rm, Vec3(T.at<double>(0), T.at<double>(1), T.at<double>(2)));
    rg.ok = true;
    return rg;
  }();
  return rig;
}

/// One chessboard pair: features are the 54 left corners (true point from the board's pose,
/// solvePnP), truth the right corners.
inline RealPair chessboard_pair(int index, const coop::DescribeOptions& describe, std::uint64_t seed = 3) {
  using namespace real_detail;
  const ChessboardRig& rig = chessboard_rig();
  if (!rig.ok) throw std::runtime_error("chessboard: stereo calibration failed");
  char l[32], rr[32];
  std::snprintf(l, sizeof l, "left%02d.jpg", index);
  std::snprintf(rr, sizeof rr, "right%02d.jpg", index);
  RealPair r{"chessboard (calibrated stereo, repetitive pattern)", {}};
  const cv::Mat L = read_gray(l), R = read_gray(rr);
  set_keyframes(r.pair, L, R, rig.left, rig.right, rig.T_c2_c1.inverse());
  const auto cl = board_corners(L), cr = board_corners(R);
  if (cl.size() != 54 || cr.size() != 54) throw std::runtime_error(std::string(l) + ": board not found in both images");
  std::vector<cv::Point3f> board;
  for (int y = 0; y < 6; ++y)
    for (int x = 0; x < 9; ++x) board.emplace_back(0.025f * x, 0.025f * y, 0.f);
  const cv::Mat K1 = (cv::Mat_<double>(3, 3) << rig.left.fx, 0, rig.left.cx, 0, rig.left.fy, rig.left.cy, 0, 0, 1);
  const cv::Mat D1(1, 5, CV_64F, const_cast<double*>(rig.left.distortion.data()));
  cv::Mat rvec, tvec;
  cv::solvePnP(board, cl, K1, D1, rvec, tvec);
  cv::Mat Rb;
  cv::Rodrigues(rvec, Rb);
  // findChessboardCorners may order a board's corners from either end: the right image's
  // order is the one whose corners lie where the calibration projects the left ones.
  const geometry::Camera cam2(rig.right);
  std::vector<Vec3> points;
  double err_same = 0, err_reversed = 0;
  for (std::size_t i = 0; i < cl.size(); ++i) {
    const cv::Mat Pc = Rb * (cv::Mat_<double>(3, 1) << board[i].x, board[i].y, board[i].z) + tvec;
    points.emplace_back(Pc.at<double>(0), Pc.at<double>(1), Pc.at<double>(2));
    Vec2 q;
    cam2.project(rig.T_c2_c1 * points.back(), q);
    err_same += (q - Vec2(cr[i].x, cr[i].y)).norm();
    err_reversed += (q - Vec2(cr[cr.size() - 1 - i].x, cr[cr.size() - 1 - i].y)).norm();
  }
  const bool reversed = err_reversed < err_same;
  std::mt19937_64 rng(seed);
  for (std::size_t i = 0; i < cl.size(); ++i) {
    const cv::Point2f& c2 = reversed ? cr[cr.size() - 1 - i] : cr[i];
    const Vec2 uv(cl[i].x, cl[i].y), uv2(c2.x, c2.y);
    add_feature(r.pair, uv, points[i], &uv2, true, true, rng);
  }
  coop::describe_features(r.pair.robot, describe);
  return r;
}

}  // namespace parallax::test
