#include "parallax/vision/patch.hpp"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

namespace parallax::vision {

bool extract_patch(const cv::Mat& gray, const Vec2& uv, int size, cv::Mat& patch) {
  if (gray.empty() || gray.type() != CV_8UC1 || size < 1 || size % 2 == 0 || !uv.allFinite()) return false;
  const int h = size / 2;
  const int u = static_cast<int>(std::lround(uv.x())), v = static_cast<int>(std::lround(uv.y()));
  if (u - h < 0 || v - h < 0 || u + h >= gray.cols || v + h >= gray.rows) return false;
  gray(cv::Rect(u - h, v - h, size, size)).copyTo(patch);
  return true;
}

bool warp_patch(const cv::Mat& source, const Mat2& A, int size, cv::Mat& out) {
  if (source.empty() || source.type() != CV_8UC1 || !A.allFinite() || size < 1 || size % 2 == 0) return false;
  const int h = size / 2;
  const double cu = (source.cols - 1) / 2.0, cv_ = (source.rows - 1) / 2.0;
  // extreme corners of the sampled region must stay inside (with the bilinear neighbour)
  for (int sx : {-h, h}) {
    for (int sy : {-h, h}) {
      const Vec2 p = A * Vec2(sx, sy) + Vec2(cu, cv_);
      if (p.x() < 0 || p.y() < 0 || p.x() > source.cols - 1.001 || p.y() > source.rows - 1.001) return false;
    }
  }
  out.create(size, size, CV_8UC1);
  for (int i = 0; i < size; ++i) {
    for (int j = 0; j < size; ++j) {
      const Vec2 p = A * Vec2(j - h, i - h) + Vec2(cu, cv_);
      const int x0 = static_cast<int>(std::floor(p.x())), y0 = static_cast<int>(std::floor(p.y()));
      const double fx = p.x() - x0, fy = p.y() - y0;
      const int x1 = std::min(x0 + 1, source.cols - 1), y1 = std::min(y0 + 1, source.rows - 1);
      const double val = (1 - fy) * ((1 - fx) * source.at<uchar>(y0, x0) + fx * source.at<uchar>(y0, x1)) +
                         fy * ((1 - fx) * source.at<uchar>(y1, x0) + fx * source.at<uchar>(y1, x1));
      out.at<uchar>(i, j) = cv::saturate_cast<uchar>(val);
    }
  }
  return true;
}

double ncc(const cv::Mat& a, const cv::Mat& b) {
  if (a.empty() || a.size() != b.size() || a.type() != CV_8UC1 || b.type() != CV_8UC1) return -1.0;
  const int n = a.rows * a.cols;
  double sa = 0, sb = 0;
  for (int i = 0; i < a.rows; ++i) {
    for (int j = 0; j < a.cols; ++j) {
      sa += a.at<uchar>(i, j);
      sb += b.at<uchar>(i, j);
    }
  }
  const double ma = sa / n, mb = sb / n;
  double sab = 0, saa = 0, sbb = 0;
  for (int i = 0; i < a.rows; ++i) {
    for (int j = 0; j < a.cols; ++j) {
      const double da = a.at<uchar>(i, j) - ma, db = b.at<uchar>(i, j) - mb;
      sab += da * db;
      saa += da * da;
      sbb += db * db;
    }
  }
  if (saa < 1e-9 || sbb < 1e-9) return -1.0;
  return sab / std::sqrt(saa * sbb);
}

SearchResult search_ellipse(const cv::Mat& gray, const cv::Mat& templ, const Vec2& centre, const Mat2& S,
                            double chi2, double min_score, int max_half_extent) {
  SearchResult res;
  if (gray.empty() || gray.type() != CV_8UC1 || templ.empty() || templ.type() != CV_8UC1 || templ.rows != templ.cols ||
      templ.rows % 2 == 0 || !centre.allFinite() || !S.allFinite() || !(S.determinant() > 0) || !(chi2 > 0)) {
    return res;
  }
  const int size = templ.rows, h = size / 2;
  const double hu = std::min<double>(max_half_extent, std::sqrt(chi2 * S(0, 0)));
  const double hv = std::min<double>(max_half_extent, std::sqrt(chi2 * S(1, 1)));
  const int u0 = std::max(h, static_cast<int>(std::ceil(centre.x() - hu)));
  const int u1 = std::min(gray.cols - 1 - h, static_cast<int>(std::floor(centre.x() + hu)));
  const int v0 = std::max(h, static_cast<int>(std::ceil(centre.y() - hv)));
  const int v1 = std::min(gray.rows - 1 - h, static_cast<int>(std::floor(centre.y() + hv)));
  if (u1 < u0 || v1 < v0) return res;
  const cv::Mat roi = gray(cv::Rect(u0 - h, v0 - h, u1 - u0 + size, v1 - v0 + size));
  cv::Mat score;
  cv::matchTemplate(roi, templ, score, cv::TM_CCOEFF_NORMED);  // (v1−v0+1) × (u1−u0+1)
  const Mat2 S_inv = S.inverse();
  double best = -2.0;
  int bi = -1, bj = -1;
  for (int i = 0; i < score.rows; ++i) {
    const double dv = v0 + i - centre.y();
    for (int j = 0; j < score.cols; ++j) {
      const double du = u0 + j - centre.x();
      const double m2 = du * du * S_inv(0, 0) + 2 * du * dv * S_inv(0, 1) + dv * dv * S_inv(1, 1);
      if (m2 > chi2) continue;
      ++res.candidates;
      const float s = score.at<float>(i, j);
      if (std::isfinite(s) && s > best) {
        best = s;
        bi = i;
        bj = j;
      }
    }
  }
  if (bi < 0) return res;
  res.score = best;
  res.uv = Vec2(u0 + bj, v0 + bi);
  // sub-pixel: 1-D parabola through the neighbours along each axis
  auto refine = [](double l, double c, double r) {
    const double den = l - 2 * c + r;
    if (!(std::abs(den) > 1e-12)) return 0.0;
    const double d = 0.5 * (l - r) / den;
    return std::clamp(d, -0.5, 0.5);
  };
  if (bj > 0 && bj + 1 < score.cols) {
    res.uv.x() += refine(score.at<float>(bi, bj - 1), best, score.at<float>(bi, bj + 1));
  }
  if (bi > 0 && bi + 1 < score.rows) {
    res.uv.y() += refine(score.at<float>(bi - 1, bj), best, score.at<float>(bi + 1, bj));
  }
  res.found = best >= min_score;
  return res;
}

}  // namespace parallax::vision
