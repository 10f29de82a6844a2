#include "parallax/coop/draw.hpp"

#include <cmath>
#include <stdexcept>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "parallax/geometry/camera.hpp"

namespace parallax::coop {
namespace {

const cv::Scalar kRegion(255, 160, 0);   // BGR orange-blue: common region outline
const cv::Scalar kSegment(0, 200, 255);  // yellow: search segment in image 2
const cv::Scalar kMatched(0, 255, 0);
const cv::Scalar kRejected(0, 0, 255);
// A rejected feature's best candidate in image 2, by the reason it was not accepted.
const cv::Scalar kNoMatchCand(255, 0, 255);     // magenta: best above the threshold
const cv::Scalar kAmbiguousCand(0, 140, 255);   // orange: a second candidate too close
const cv::Scalar kUnverifiedCand(255, 255, 0);  // cyan: failed the alignment or the back-match

bool drawable(const Vec2& p) {
  return p.allFinite() && p.cwiseAbs().maxCoeff() < 1e5;
}

cv::Point pt(const Vec2& p, int x_off) {
  return {static_cast<int>(std::lround(p.x())) + x_off, static_cast<int>(std::lround(p.y()))};
}

/// The polytope's edges projected into a camera, sampled so that the distortion bends them
/// and split where a sample falls behind the camera.
void draw_region(cv::Mat& canvas, int x_off, const geometry::Camera& cam, const geometry::SE3& T_w_c,
                 const ViewDiagnostics& v) {
  const geometry::SE3 T_c_w = T_w_c.inverse();
  for (const auto& [a, b] : v.edges) {
    std::vector<cv::Point> pts;
    auto flush = [&] {
      if (pts.size() > 1) cv::polylines(canvas, pts, false, kRegion, 1, cv::LINE_AA);
      pts.clear();
    };
    for (int k = 0; k <= 40; ++k) {
      const Vec3 p = v.vertices[static_cast<std::size_t>(a)] +
                     (v.vertices[static_cast<std::size_t>(b)] - v.vertices[static_cast<std::size_t>(a)]) * (k / 40.0);
      Vec2 uv;
      if (cam.project(T_c_w * p, uv) && drawable(uv)) {
        pts.push_back(pt(uv, x_off));
      } else {
        flush();
      }
    }
    flush();
  }
}

void check_image(const cv::Mat& img, const geometry::CameraIntrinsics& k, const char* what) {
  if (img.empty()) throw std::invalid_argument(std::string(what) + " keyframe carries no image");
  if (img.type() != CV_8UC1 || img.cols != k.width || img.rows != k.height) {
    throw std::invalid_argument(std::string(what) + " image must be CV_8UC1 of " + std::to_string(k.width) + "x" +
                                std::to_string(k.height));
  }
}

}  // namespace

int best_view(const LandmarkUpdate& update) {
  std::vector<int> count(update.views.size(), 0);
  for (const auto& m : update.matches) {
    if (m.status == MatchStatus::kInitialized && m.view_index >= 0 && m.view_index < static_cast<int>(count.size())) {
      ++count[static_cast<std::size_t>(m.view_index)];
    }
  }
  int best = -1;
  for (std::size_t i = 0; i < count.size(); ++i) {
    if (count[i] > 0 && (best < 0 || count[i] > count[static_cast<std::size_t>(best)])) best = static_cast<int>(i);
  }
  return best;
}

cv::Mat draw_match(const RobotKeyframe& robot, const HumanKeyframe& second, int view, const LandmarkUpdate& update,
                   const CoopDiagnostics& d, const std::string& caption) {
  check_image(robot.image, robot.intrinsics, "robot");
  check_image(second.image, second.intrinsics, "second-view");
  if (update.matches.size() != robot.features.size()) {
    throw std::invalid_argument("draw_match: the update does not answer this keyframe (feature counts differ)");
  }
  const int w1 = robot.image.cols, w2 = second.image.cols;
  const int h = std::max(robot.image.rows, second.image.rows);
  const int band = caption.empty() ? 0 : 20;
  cv::Mat canvas(h + band, w1 + w2, CV_8UC3, cv::Scalar(0, 0, 0));
  cv::Mat left, right;
  cv::cvtColor(robot.image, left, cv::COLOR_GRAY2BGR);
  cv::cvtColor(second.image, right, cv::COLOR_GRAY2BGR);
  left.copyTo(canvas(cv::Rect(0, 0, w1, left.rows)));
  right.copyTo(canvas(cv::Rect(w1, 0, w2, right.rows)));

  const geometry::Camera cam1(robot.intrinsics), cam2(second.intrinsics);
  if (view >= 0 && static_cast<std::size_t>(view) < d.views.size() && !d.views[static_cast<std::size_t>(view)].empty) {
    const ViewDiagnostics& v = d.views[static_cast<std::size_t>(view)];
    draw_region(canvas, 0, cam1, robot.pose.T_w_c, v);
    draw_region(canvas, w1, cam2, second.pose.T_w_c, v);
  }
  for (std::size_t i = 0; i < update.matches.size(); ++i) {
    const LandmarkMatch& m = update.matches[i];
    const Vec2& uv1 = robot.features[i].uv;
    if (!drawable(uv1)) continue;
    if (i < d.features.size()) {
      const FeatureDiagnostics& fd = d.features[i];
      if (fd.view_index == view && fd.has_segment && drawable(fd.uv_near) && drawable(fd.uv_far)) {
        cv::line(canvas, pt(fd.uv_near, w1), pt(fd.uv_far, w1), kSegment, 1, cv::LINE_AA);
      }
    }
    if (m.status == MatchStatus::kInitialized && m.view_index == view && drawable(m.uv_second)) {
      cv::circle(canvas, pt(uv1, 0), 3, kMatched, 1, cv::LINE_AA);
      cv::circle(canvas, pt(m.uv_second, w1), 3, kMatched, 1, cv::LINE_AA);
      cv::line(canvas, pt(uv1, 0), pt(m.uv_second, w1), kMatched, 1, cv::LINE_AA);
    } else {
      cv::circle(canvas, pt(uv1, 0), 3, kRejected, 1, cv::LINE_AA);
      // The rejected feature's best candidate, coloured by why it was rejected.
      if (i < d.features.size() && d.features[i].view_index == view && d.features[i].best_cost >= 0 &&
          drawable(d.features[i].best_px)) {
        const MatchStatus s = d.features[i].status;
        const cv::Scalar* c = s == MatchStatus::kNoMatch      ? &kNoMatchCand
                              : s == MatchStatus::kAmbiguous  ? &kAmbiguousCand
                              : s == MatchStatus::kUnverified ? &kUnverifiedCand
                                                              : nullptr;
        if (c) cv::drawMarker(canvas, pt(d.features[i].best_px, w1), *c, cv::MARKER_TILTED_CROSS, 7, 1, cv::LINE_AA);
      }
    }
  }
  {  // legend of the rejected candidates
    int x = w1 + 6;
    for (const auto& [label, c] : {std::pair{"no match", kNoMatchCand}, std::pair{"ambiguous", kAmbiguousCand},
                                   std::pair{"unverified", kUnverifiedCand}}) {
      cv::drawMarker(canvas, cv::Point(x + 4, 10), c, cv::MARKER_TILTED_CROSS, 7, 1, cv::LINE_AA);
      cv::putText(canvas, label, cv::Point(x + 12, 14), cv::FONT_HERSHEY_SIMPLEX, 0.4, c, 1, cv::LINE_AA);
      x += 90;
    }
  }
  if (band > 0) {
    cv::putText(canvas, caption, cv::Point(4, h + 15), cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(230, 230, 230), 1,
                cv::LINE_AA);
  }
  return canvas;
}

}  // namespace parallax::coop
