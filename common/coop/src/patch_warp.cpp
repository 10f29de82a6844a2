#include "parallax/coop/patch_warp.hpp"

#include <algorithm>
#include <array>
#include <cmath>

#include <Eigen/LU>
#include <Eigen/SVD>
#include <opencv2/imgproc.hpp>

#include "parallax/geometry/rounding.hpp"

namespace parallax::coop {

namespace {

using geometry::round_to_int;

/// Bilinear sample of a side × side uint8 patch at (x, y); false outside [0, side − 1]².
bool sample(const std::uint8_t* p, int side, double x, double y, double& v) {
  if (!(x >= 0.0 && y >= 0.0 && x <= side - 1 && y <= side - 1)) return false;
  const int x0 = std::min(static_cast<int>(x), side - 2), y0 = std::min(static_cast<int>(y), side - 2);
  const double ax = x - x0, ay = y - y0;
  const std::uint8_t* r0 = p + static_cast<std::ptrdiff_t>(y0) * side + x0;
  const std::uint8_t* r1 = r0 + side;
  v = (1 - ay) * ((1 - ax) * r0[0] + ax * r0[1]) + ay * ((1 - ax) * r1[0] + ax * r1[1]);
  return true;
}

/// Bilinear sample of a CV_8UC1 image; false outside.
bool sample_image(const cv::Mat& g, double x, double y, double& v) {
  if (!(x >= 0.0 && y >= 0.0 && x < g.cols - 1 && y < g.rows - 1)) return false;
  const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
  const double ax = x - x0, ay = y - y0;
  const std::uint8_t* r0 = g.ptr<std::uint8_t>(y0) + x0;
  const std::uint8_t* r1 = g.ptr<std::uint8_t>(y0 + 1) + x0;
  v = (1 - ay) * ((1 - ax) * r0[0] + ax * r0[1]) + ay * ((1 - ax) * r1[0] + ax * r1[1]);
  return true;
}

int patch_side_of(const std::vector<std::uint8_t>& p) {
  const int s = static_cast<int>(std::lround(std::sqrt(static_cast<double>(p.size()))));
  return s * s == static_cast<int>(p.size()) ? s : 0;
}

/// The warped patch of level l (0 full, 1 half, 2 quarter resolution) over the box (2·h + 1)²
/// (h = box half-size): value and validity (source inside the patch) per box pixel,
/// row-major; the number of valid pixels.
int warp_level(const KeyframeFeature& f, const Mat2& A, int level, int h, std::vector<double>& v,
               std::vector<char>& ok) {
  const std::vector<std::uint8_t>& p = level == 0 ? f.patch : level == 1 ? f.patch_half : f.patch_quarter;
  const int ps = patch_side_of(p);
  const int n = 2 * h + 1;
  v.assign(static_cast<std::size_t>(n) * static_cast<std::size_t>(n), 0.0);
  ok.assign(v.size(), 0);
  if (ps < 3) return 0;
  const double scale = 1.0 / (1 << level);
  const Vec2 uv = scale * f.uv;
  const Vec2 c(round_to_int(uv.x()), round_to_int(uv.y()));
  const Vec2 origin = Vec2::Constant(ps / 2) + (uv - c);
  const Mat2 Ainv = (A / scale).inverse();
  int count = 0;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      const Vec2 q = origin + Ainv * Vec2(j - h, i - h);
      const auto k = static_cast<std::size_t>(i * n + j);
      if (sample(p.data(), ps, q.x(), q.y(), v[k])) ok[k] = 1, ++count;
    }
  }
  return count;
}

bool map_usable(const Mat2& A) {
  if (!A.allFinite()) return false;
  const Eigen::JacobiSVD<Mat2> svd(A);
  return svd.singularValues()(1) > 1.0 / 8 && svd.singularValues()(0) < 8.0 && A.determinant() > 0;
}

/// The level warp_template chooses (see the header) and its warp; false if none covers.
bool warp_choose(const KeyframeFeature& f, const Mat2& A, int h, int min_pixels, double half_scale_below, int& level,
                 std::vector<double>& v, std::vector<char>& ok) {
  if (!map_usable(A)) return false;
  const double s = std::sqrt(std::abs(A.determinant()));
  const int preferred = s < 0.5 * half_scale_below ? 2 : s < half_scale_below ? 1 : 0;
  std::array<std::vector<double>, 3> vs;
  std::array<std::vector<char>, 3> oks;
  std::array<int, 3> n{};
  int most = 0;
  for (int l = 0; l < 3; ++l) {
    n[static_cast<std::size_t>(l)] =
        warp_level(f, A, l, h, vs[static_cast<std::size_t>(l)], oks[static_cast<std::size_t>(l)]);
    if (n[static_cast<std::size_t>(l)] > n[static_cast<std::size_t>(most)]) most = l;
  }
  level = preferred;
  const int np = n[static_cast<std::size_t>(preferred)], nm = n[static_cast<std::size_t>(most)];
  if (np < min_pixels || 3 * np < 2 * nm) level = most;
  if (n[static_cast<std::size_t>(level)] < min_pixels) return false;
  v.swap(vs[static_cast<std::size_t>(level)]);
  ok.swap(oks[static_cast<std::size_t>(level)]);
  return true;
}

}  // namespace

PatchPyramid::PatchPyramid(const cv::Mat& gray) : full(gray) {
  if (gray.empty()) return;
  cv::pyrDown(gray, half);
  cv::pyrDown(half, quarter);
}

void extract_feature_patches(const PatchPyramid& pyr, const Vec2& uv, int side, KeyframeFeature& f) {
  auto cut = [side](const cv::Mat& img, const Vec2& at, std::vector<std::uint8_t>& out) {
    out.clear();
    if (img.empty() || !at.allFinite()) return;
    const int h = side / 2, cx = round_to_int(at.x()), cy = round_to_int(at.y());
    if (cx - h < 0 || cy - h < 0 || cx + h >= img.cols || cy + h >= img.rows) return;
    out.resize(static_cast<std::size_t>(side) * static_cast<std::size_t>(side));
    for (int i = 0; i < side; ++i) {
      const std::uint8_t* row = img.ptr<std::uint8_t>(cy - h + i) + (cx - h);
      std::copy(row, row + side, out.begin() + static_cast<std::ptrdiff_t>(i) * side);
    }
  };
  cut(pyr.full, uv, f.patch);
  cut(pyr.half, 0.5 * uv, f.patch_half);
  cut(pyr.quarter, 0.25 * uv, f.patch_quarter);
}

bool warp_template(const KeyframeFeature& f, const Mat2& A, int window, int min_pixels, double half_scale_below,
                   WarpedTemplate& out) {
  out.valid = false;
  out.half = window / 2;
  out.stride = (window + 7) / 8 * 8;
  out.map = A;
  out.pixels = 0;
  std::vector<double> v;
  std::vector<char> ok;
  if (!warp_choose(f, A, out.half, min_pixels, half_scale_below, out.level, v, ok)) return false;
  const int n = out.side();
  out.values.assign(static_cast<std::size_t>(n) * static_cast<std::size_t>(out.stride), 0);
  out.mask.assign(out.values.size(), 0);
  double s = 0, s2 = 0;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      const auto k = static_cast<std::size_t>(i * n + j);
      if (!ok[k]) continue;
      const auto t = static_cast<std::int16_t>(std::lround(v[k]));
      const auto o = static_cast<std::size_t>(i * out.stride + j);
      out.values[o] = t;
      out.mask[o] = 1;
      s += t;
      s2 += static_cast<double>(t) * t;
      ++out.pixels;
    }
  }
  out.sum = s;
  out.var = s2 - s * s / out.pixels;
  out.valid = out.var > out.pixels;  // a template that varies by less than ±1 grey level is flat
  return out.valid;
}

int ncc_border(int window) {
  const int h = window / 2, stride = (window + 7) / 8 * 8;
  return std::max(h + 1, stride - h);
}

double zncc_at(const WarpedTemplate& t, const cv::Mat& gray, int x, int y) {
  const int n = t.side();
  const int x0 = x - t.half, y0 = y - t.half;
  std::int32_t sti = 0, si = 0, si2 = 0;
  const std::int16_t* tv = t.values.data();
  const std::int16_t* tm = t.mask.data();
  for (int i = 0; i < n; ++i) {
    const std::uint8_t* row = gray.ptr<std::uint8_t>(y0 + i) + x0;
    const std::int16_t* trow = tv + static_cast<std::ptrdiff_t>(i) * t.stride;
    const std::int16_t* mrow = tm + static_cast<std::ptrdiff_t>(i) * t.stride;
    std::int32_t a = 0, b = 0, c = 0;
    for (int j = 0; j < t.stride; ++j) {
      const std::int32_t I = row[j];
      a += static_cast<std::int32_t>(trow[j]) * I;
      const std::int32_t mi = mrow[j] * I;
      b += mi;
      c += mi * I;
    }
    sti += a, si += b, si2 += c;
  }
  const double np = t.pixels;
  const double var_i = si2 - static_cast<double>(si) * si / np;
  if (!(var_i > np)) return -1.0;  // flat window
  return (sti - t.sum * si / np) / std::sqrt(t.var * var_i);
}

cv::Mat lk_template(const KeyframeFeature& f, const Mat2& A, int side, int min_pixels, double half_scale_below) {
  std::vector<double> v;
  std::vector<char> ok;
  int level = 0;
  const int h = side / 2 + 1;
  if (!warp_choose(f, A, h, min_pixels, half_scale_below, level, v, ok)) return {};
  const int n = 2 * h + 1;
  cv::Mat t(n, n, CV_64FC2);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const auto k = static_cast<std::size_t>(i * n + j);
      t.at<cv::Vec2d>(i, j) = cv::Vec2d(v[k], ok[k] ? 1.0 : 0.0);
    }
  return t;
}

LkResult align_lk(const cv::Mat& templ, const cv::Mat& gray, const Vec2& start, const LkOptions& o) {
  LkResult r;
  r.uv = start;
  if (templ.empty() || templ.type() != CV_64FC2 || templ.rows != templ.cols || templ.rows < 5) return r;
  const int n = templ.rows, h = n / 2 - 1, side = 2 * h + 1;
  // Template pixels whose value and four neighbours are valid: values, gradients and
  // steepest-descent images (fixed: inverse compositional).
  std::vector<double> T;
  std::vector<Vec2> X;
  std::vector<Eigen::Matrix<double, 1, 6>> sd;
  Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
  double tmean = 0;
  auto at = [&](int i, int j) { return templ.at<cv::Vec2d>(i, j); };
  for (int i = 0; i < side; ++i) {
    for (int j = 0; j < side; ++j) {
      const int ti = i + 1, tj = j + 1;
      if (at(ti, tj)[1] == 0 || at(ti, tj + 1)[1] == 0 || at(ti, tj - 1)[1] == 0 || at(ti + 1, tj)[1] == 0 ||
          at(ti - 1, tj)[1] == 0) {
        continue;
      }
      const double gx = 0.5 * (at(ti, tj + 1)[0] - at(ti, tj - 1)[0]);
      const double gy = 0.5 * (at(ti + 1, tj)[0] - at(ti - 1, tj)[0]);
      const double x = j - h, y = i - h;
      T.push_back(at(ti, tj)[0]);
      X.emplace_back(x, y);
      tmean += T.back();
      // W(x; p) = [(1 + p0) x + p2 y + p4; p1 x + (1 + p3) y + p5]
      Eigen::Matrix<double, 1, 6> row;
      row << gx * x, gy * x, gx * y, gy * y, gx, gy;
      sd.push_back(row);
      H += row.transpose() * row;
    }
  }
  const std::size_t m = T.size();
  if (m < 25) return r;
  tmean /= static_cast<double>(m);
  double tvar = 0;
  for (double v : T) tvar += (v - tmean) * (v - tmean);
  const double tstd = std::sqrt(tvar / static_cast<double>(m));
  for (int i = 0; i < 4; ++i) H(i, i) *= 1.0 + o.affine_damping;
  const Eigen::LDLT<Eigen::Matrix<double, 6, 6>> Hf(H);
  if (!(tstd > 1.0) || Hf.info() != Eigen::Success) return r;

  Eigen::Matrix3d M = Eigen::Matrix3d::Identity();  // warp, template coords → image offsets from start
  std::vector<double> I(m);
  auto sample_patch = [&](double& mean, double& stdev) {
    mean = 0;
    for (std::size_t k = 0; k < m; ++k) {
      const Eigen::Vector3d q = M * Eigen::Vector3d(X[k].x(), X[k].y(), 1.0);
      if (!sample_image(gray, start.x() + q.x(), start.y() + q.y(), I[k])) return false;
      mean += I[k];
    }
    mean /= static_cast<double>(m);
    double var = 0;
    for (double v : I) var += (v - mean) * (v - mean);
    stdev = std::sqrt(var / static_cast<double>(m));
    return stdev > 1e-9;
  };
  for (r.iterations = 1; r.iterations <= o.max_iterations; ++r.iterations) {
    double imean, istd;
    if (!sample_patch(imean, istd)) return r;
    Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
    const double gain = tstd / istd;
    for (std::size_t k = 0; k < m; ++k) g += sd[k].transpose() * ((I[k] - imean) * gain + tmean - T[k]);
    const Eigen::Matrix<double, 6, 1> dp = Hf.solve(g);
    Eigen::Matrix3d D;
    D << 1 + dp(0), dp(2), dp(4), dp(1), 1 + dp(3), dp(5), 0, 0, 1;
    const Eigen::Matrix3d Mn = M * D.inverse();
    const double moved = (Mn.block<2, 1>(0, 2) - M.block<2, 1>(0, 2)).norm();
    M = Mn;
    if (!M.allFinite() || M.block<2, 1>(0, 2).norm() > o.max_shift_px) return r;
    if (moved < o.converge_px) {
      r.converged = true;
      break;
    }
  }
  if (!r.converged) return r;
  const Mat2 L = M.topLeftCorner<2, 2>();
  const Eigen::JacobiSVD<Mat2> svd(L);
  r.linear = L;
  r.uv = start + M.block<2, 1>(0, 2);
  if (!(svd.singularValues()(1) > 0.5 && svd.singularValues()(0) < 2.0)) {
    r.converged = false;
    return r;
  }
  double imean, istd;
  if (!sample_patch(imean, istd)) {
    r.converged = false;
    return r;
  }
  double c = 0;
  for (std::size_t k = 0; k < m; ++k) c += (I[k] - imean) * (T[k] - tmean);
  r.ncc = c / (static_cast<double>(m) * istd * tstd);
  return r;
}

}  // namespace parallax::coop
