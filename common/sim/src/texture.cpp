// Procedural and marker textures.
#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include <opencv2/aruco.hpp>
#include <opencv2/imgproc.hpp>

#include "parallax/sim/renderer.hpp"

namespace parallax::sim {
namespace {

/// Portable uniform doubles in [0, 1) from mt19937_64 (std distributions are not portable).
class Uniform {
 public:
  explicit Uniform(std::uint64_t seed) : g_(seed) {}
  double operator()() { return static_cast<double>(g_() >> 11) * 0x1.0p-53; }
  double in(double a, double b) { return a + (b - a) * (*this)(); }

 private:
  std::mt19937_64 g_;
};

/// Fill a convex polygon on a tileable canvas: the shape is drawn at every wrapped offset
/// it overlaps. Coordinates in 1/16 texel (shift 4) for sub-texel anti-aliased edges.
void fill_wrapped(cv::Mat& img, const std::vector<cv::Point2d>& pts, int gray, int line_type) {
  constexpr int kShift = 4;
  double xmin = 1e300, xmax = -1e300, ymin = 1e300, ymax = -1e300;
  for (const auto& p : pts) {
    xmin = std::min(xmin, p.x), xmax = std::max(xmax, p.x);
    ymin = std::min(ymin, p.y), ymax = std::max(ymax, p.y);
  }
  const int w = img.cols, h = img.rows;
  std::vector<cv::Point> ip(pts.size());
  for (int oy = -1; oy <= 1; ++oy) {
    for (int ox = -1; ox <= 1; ++ox) {
      const double dx = ox * w, dy = oy * h;
      if (xmax + dx < -1 || xmin + dx > w + 1 || ymax + dy < -1 || ymin + dy > h + 1) continue;
      for (std::size_t i = 0; i < pts.size(); ++i)
        ip[i] = cv::Point(static_cast<int>(std::lround((pts[i].x + dx) * (1 << kShift))),
                          static_cast<int>(std::lround((pts[i].y + dy) * (1 << kShift))));
      cv::fillConvexPoly(img, ip, cv::Scalar(gray), line_type, kShift);
    }
  }
}

}  // namespace

cv::Mat procedural_texture(std::uint64_t seed, int width, int height, double contrast) {
  Uniform rnd(seed * 0x9E3779B97F4A7C15ULL + 0x632BE59BD9B4E019ULL);
  // One layer per octave, from a quarter of the texture down to 8 texels; each layer covers
  // its area about once with random gray shapes on a mid-gray background. The texture is
  // the sum of the layers, so the coarse structure stays visible under the fine one and every
  // neighbourhood has corners at several scales and orientations.
  cv::Mat acc(height, width, CV_32FC1, cv::Scalar(0));
  cv::Mat layer(height, width, CV_8UC1);
  double size = std::max(4.0, std::min(width, height) / 4.0);
  std::vector<cv::Point2d> pts;
  while (true) {
    layer.setTo(cv::Scalar(128));
    const double area = static_cast<double>(width) * height;
    const int count = std::max(2, static_cast<int>(area / (size * size)));
    const int line_type = size > 8.0 ? cv::LINE_AA : cv::LINE_8;  // AA is costly and moot for tiny shapes
    for (int i = 0; i < count; ++i) {
      const double cx = rnd.in(0, width), cy = rnd.in(0, height);
      const double a = size * rnd.in(0.4, 1.0), b = size * rnd.in(0.25, 1.0);
      const double ang = rnd.in(0, std::numbers::pi);
      const double ca = std::cos(ang), sa = std::sin(ang);
      const int gray = static_cast<int>(std::lround(rnd.in(10.0, 245.0)));
      const double kind = rnd();
      pts.clear();
      if (kind < 0.65) {  // rotated rectangle
        for (const auto& [u, v] : std::array<std::pair<double, double>, 4>{{{-1, -1}, {1, -1}, {1, 1}, {-1, 1}}})
          pts.emplace_back(cx + 0.5 * (ca * u * a - sa * v * b), cy + 0.5 * (sa * u * a + ca * v * b));
      } else if (kind < 0.85) {  // triangle
        for (int k = 0; k < 3; ++k) {
          const double t = ang + k * 2.0 * std::numbers::pi / 3.0 + rnd.in(-0.5, 0.5);
          pts.emplace_back(cx + 0.5 * a * std::cos(t), cy + 0.5 * b * std::sin(t));
        }
      } else {  // ellipse (blob) as a 12-gon
        for (int k = 0; k < 12; ++k) {
          const double t = k * 2.0 * std::numbers::pi / 12.0;
          const double u = 0.5 * a * std::cos(t), v = 0.5 * b * std::sin(t);
          pts.emplace_back(cx + ca * u - sa * v, cy + sa * u + ca * v);
        }
      }
      fill_wrapped(layer, pts, gray, line_type);
    }
    cv::add(acc, layer, acc, cv::noArray(), CV_32FC1);
    if (size <= 8.0) break;
    size = std::max(8.0, size / 2.0);
  }
  // Finest scales: random gray cells of 4, 2 and 1 texels (axis-aligned; corners at every cell
  // vertex), so a close-up view still has corners inside every small patch.
  cv::RNG cells(seed ^ 0xCE115EEDULL);  // deterministic, platform-independent generator
  for (int cell : {4, 2, 1}) {
    cv::Mat small(std::max(1, height / cell), std::max(1, width / cell), CV_8UC1);
    cells.fill(small, cv::RNG::UNIFORM, 10, 246);
    cv::resize(small, layer, cv::Size(width, height), 0, 0, cv::INTER_NEAREST);
    cv::add(acc, layer, acc, cv::noArray(), CV_32FC1);
  }
  // Normalise: mean 128, standard deviation 45·contrast (±2.7σ spans [6, 250]).
  cv::Scalar mean, stddev;
  cv::meanStdDev(acc, mean, stddev);
  cv::Mat out;
  const double gain = 45.0 * contrast / std::max(1e-6, stddev[0]);
  acc.convertTo(out, CV_8UC1, gain, 128.0 - gain * mean[0]);
  return out;
}

/// ArUco DICT_4X4_50 marker `id`, `texels` per side including a one-cell white quiet zone
/// (8 cells per side: quiet, border, 4 bits, border, quiet).
cv::Mat marker_texture(int id, int texels) {
  const int cell = texels / 8;
  cv::Mat inner;
  const cv::Ptr<cv::aruco::Dictionary> dict = cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_50);
  cv::aruco::drawMarker(dict, id, 6 * cell, inner, 1);
  cv::Mat out(texels, texels, CV_8UC1, cv::Scalar(255));
  inner.copyTo(out(cv::Rect(cell, cell, 6 * cell, 6 * cell)));
  return out;
}

}  // namespace parallax::sim
