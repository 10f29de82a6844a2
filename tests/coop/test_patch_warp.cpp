// align_lk (the matcher's Lucas–Kanade verification) and its bilinear sampler against the
// straightforward implementation they replaced (per-pixel cv::Mat::at, one pass per sum), on
// random textures, warps and template masks: the same decisions and the same results to
// rounding.
#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/LU>
#include <Eigen/SVD>
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "parallax/coop/patch_warp.hpp"

using namespace parallax;
using namespace parallax::coop;

namespace {

/// Bilinear sample of a CV_8UC1 image; false outside.
bool reference_sample(const cv::Mat& g, double x, double y, double& v) {
  if (!(x >= 0.0 && y >= 0.0 && x < g.cols - 1 && y < g.rows - 1)) return false;
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  const double ax = x - x0, ay = y - y0;
  v = (1 - ax) * (1 - ay) * g.at<std::uint8_t>(y0, x0) + ax * (1 - ay) * g.at<std::uint8_t>(y0, x0 + 1) +
      (1 - ax) * ay * g.at<std::uint8_t>(y0 + 1, x0) + ax * ay * g.at<std::uint8_t>(y0 + 1, x0 + 1);
  return true;
}

/// align_lk as it was before the row-pointer, hoisted and fused version (the reference).
LkResult reference_align_lk(const cv::Mat& templ, const cv::Mat& gray, const Vec2& start, const LkOptions& o) {
  LkResult r;
  r.uv = start;
  if (templ.empty() || templ.type() != CV_64FC2 || templ.rows != templ.cols || templ.rows < 5) return r;
  const int n = templ.rows, h = n / 2 - 1, side = 2 * h + 1;
  std::vector<double> T;
  std::vector<Vec2> X;
  std::vector<Eigen::Matrix<double, 1, 6>> sd;
  Mat6 H = Mat6::Zero();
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
  const Eigen::LDLT<Mat6> Hf(H);
  if (!(tstd > 1.0) || Hf.info() != Eigen::Success) return r;
  Mat3 M = Mat3::Identity();
  std::vector<double> I(m);
  auto sample_patch = [&](double& mean, double& stdev) {
    mean = 0;
    for (std::size_t k = 0; k < m; ++k) {
      const Vec3 q = M * Vec3(X[k].x(), X[k].y(), 1.0);
      if (!reference_sample(gray, start.x() + q.x(), start.y() + q.y(), I[k])) return false;
      mean += I[k];
    }
    mean /= static_cast<double>(m);
    double var = 0;
    for (double v : I) var += (v - mean) * (v - mean);
    stdev = std::sqrt(var / static_cast<double>(m));
    return stdev > 1e-9;
  };
  double last_ncc = -2.0;
  int falling = 0;
  for (r.iterations = 1; r.iterations <= o.max_iterations; ++r.iterations) {
    double imean, istd;
    if (!sample_patch(imean, istd)) return r;
    if (o.falling_iterations > 0) {  // LkOptions::falling_iterations
      double c = 0;
      for (std::size_t k = 0; k < m; ++k) c += (I[k] - imean) * (T[k] - tmean);
      c /= static_cast<double>(m) * istd * tstd;
      falling = c < last_ncc ? falling + 1 : 0;
      last_ncc = c;
      if (falling >= o.falling_iterations && c < 1.0 - (1.0 - o.min_ncc) / o.uniqueness_ratio) return r;
    }
    Vec6 g = Vec6::Zero();
    const double gain = tstd / istd;
    for (std::size_t k = 0; k < m; ++k) g += sd[k].transpose() * ((I[k] - imean) * gain + tmean - T[k]);
    const Vec6 dp = Hf.solve(g);
    Mat3 D;
    D << 1 + dp(0), dp(2), dp(4), dp(1), 1 + dp(3), dp(5), 0, 0, 1;
    const Mat3 Mn = M * D.inverse();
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

/// A smooth random texture: uniform noise blurred over a few pixels.
cv::Mat texture(cv::RNG& rng, int cols, int rows) {
  cv::Mat noise(rows, cols, CV_8UC1);
  rng.fill(noise, cv::RNG::UNIFORM, 0, 256);
  cv::Mat g;
  cv::GaussianBlur(noise, g, cv::Size(0, 0), rng.uniform(1.0, 3.0));
  cv::normalize(g, g, 0, 255, cv::NORM_MINMAX);
  return g;
}

/// A CV_64FC2 (value, validity) template of side n from `g` around c under the linear map L,
/// with a random band of invalid pixels (the part of the box outside the robot's patch).
cv::Mat make_template(cv::RNG& rng, const cv::Mat& g, const Vec2& c, const Mat2& L, int n) {
  cv::Mat t(n, n, CV_64FC2);
  const int h = n / 2;
  const int cut = rng.uniform(0, 3) == 0 ? rng.uniform(0, n / 3) : 0;  // invalid leading columns
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const Vec2 q = c + L * Vec2(j - h, i - h);
      double v = 0;
      const bool ok = reference_sample(g, q.x(), q.y(), v) && j >= cut;
      t.at<cv::Vec2d>(i, j) = cv::Vec2d(ok ? v + rng.gaussian(1.0) : 0.0, ok ? 1.0 : 0.0);
    }
  return t;
}

}  // namespace

TEST(PatchWarp, SampleWarpedIsBilinear) {
  cv::RNG rng(7);
  const cv::Mat g = texture(rng, 64, 48);
  std::vector<double> x, y;
  for (int i = -7; i <= 7; ++i)
    for (int j = -7; j <= 7; ++j) x.push_back(j), y.push_back(i);
  std::vector<double> out(x.size());
  int inside = 0, outside = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    Mat3 M = Mat3::Identity();
    M.topLeftCorner<2, 2>() << rng.uniform(0.5, 1.5), rng.uniform(-0.4, 0.4), rng.uniform(-0.4, 0.4),
        rng.uniform(0.5, 1.5);
    M.block<2, 1>(0, 2) << rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0);
    const Vec2 start(rng.uniform(0.0, 63.0), rng.uniform(0.0, 47.0));
    bool ok_ref = true;
    double sum_ref = 0;
    std::vector<double> ref(x.size());
    for (std::size_t k = 0; k < x.size() && ok_ref; ++k) {
      const Vec3 q = M * Vec3(x[k], y[k], 1.0);
      ok_ref = reference_sample(g, start.x() + q.x(), start.y() + q.y(), ref[k]);
      sum_ref += ref[k];
    }
    double sum = 0;
    const bool ok = detail::sample_warped(g, start, M, x.data(), y.data(), x.size(), 7.0, out.data(), sum);
    ASSERT_EQ(ok, ok_ref) << "trial " << trial;
    if (!ok) {
      ++outside;
      continue;
    }
    ++inside;
    for (std::size_t k = 0; k < x.size(); ++k) ASSERT_NEAR(out[k], ref[k], 1e-9) << "trial " << trial << " k " << k;
    EXPECT_NEAR(sum, sum_ref, 1e-7);
  }
  EXPECT_GT(inside, 200);  // both branches exercised: inside the image, and leaving it
  EXPECT_GT(outside, 200);
  // A warp that is not finite leaves the image.
  Mat3 bad = Mat3::Identity();
  bad(0, 2) = std::numeric_limits<double>::quiet_NaN();
  double sum = 0;
  EXPECT_FALSE(detail::sample_warped(g, Vec2(32, 24), bad, x.data(), y.data(), x.size(), 7.0, out.data(), sum));
}

TEST(PatchWarp, AlignLkMatchesReference) {
  cv::RNG rng(11);
  LkOptions o;
  int converged = 0, rejected = 0;
  for (int trial = 0; trial < 400; ++trial) {
    const cv::Mat g = texture(rng, 80, 60);
    const Vec2 truth(rng.uniform(10.0, 70.0), rng.uniform(10.0, 50.0));
    Mat2 L;
    L << rng.uniform(0.85, 1.15), rng.uniform(-0.15, 0.15), rng.uniform(-0.15, 0.15), rng.uniform(0.85, 1.15);
    const cv::Mat templ = make_template(rng, g, truth, L, o.window + 2);
    // Starting points near the truth (most converge), farther (some drift off), and at the
    // border (the warp leaves the image).
    const double spread = trial % 4 == 3 ? 4.0 : 1.5;
    Vec2 start = truth + Vec2(rng.uniform(-spread, spread), rng.uniform(-spread, spread));
    if (trial % 10 == 9) start.x() = rng.uniform(0.0, 8.0);
    o.affine_damping = trial % 3 == 0 ? 0.0 : 1.0;
    o.falling_iterations = trial % 5 == 4 ? 0 : LkOptions{}.falling_iterations;
    const LkResult a = align_lk(templ, g, start, o);
    const LkResult b = reference_align_lk(templ, g, start, o);
    ASSERT_EQ(a.converged, b.converged) << "trial " << trial;
    ASSERT_EQ(a.iterations, b.iterations) << "trial " << trial;
    EXPECT_NEAR((a.uv - b.uv).norm(), 0.0, 1e-9) << "trial " << trial;
    EXPECT_NEAR((a.linear - b.linear).norm(), 0.0, 1e-9) << "trial " << trial;
    EXPECT_NEAR(a.ncc, b.ncc, 1e-9) << "trial " << trial;
    (a.converged ? converged : rejected) += 1;
  }
  EXPECT_GT(converged, 100);
  EXPECT_GT(rejected, 40);
  // Malformed templates: nothing to align.
  const cv::Mat g = texture(rng, 80, 60);
  EXPECT_FALSE(align_lk(cv::Mat(), g, Vec2(40, 30), o).converged);
  EXPECT_FALSE(align_lk(cv::Mat(17, 17, CV_64FC1, cv::Scalar(1.0)), g, Vec2(40, 30), o).converged);
  EXPECT_FALSE(align_lk(cv::Mat(17, 17, CV_64FC2, cv::Scalar(100.0, 0.0)), g, Vec2(40, 30), o).converged);
}

// zncc_at (16-bit pairwise products for stride-16 rows, a scalar loop otherwise) against the
// textbook ZNCC over the mask, for the default window and two others.
TEST(PatchWarp, ZnccAtMatchesReference) {
  cv::RNG rng(13);
  int scored = 0;
  for (const int window : {15, 11, 17}) {
    for (int trial = 0; trial < 300; ++trial) {
      const cv::Mat g = texture(rng, 64, 48);
      WarpedTemplate t;
      t.half = window / 2;
      t.stride = (window + 7) / 8 * 8;
      t.values.assign(static_cast<std::size_t>(window) * static_cast<std::size_t>(t.stride), 0);
      t.mask = t.values;
      const int cut = rng.uniform(0, 2) == 0 ? rng.uniform(0, window / 2) : 0;  // masked leading columns
      double s = 0, s2 = 0;
      for (int i = 0; i < window; ++i)
        for (int j = cut; j < window; ++j) {
          const auto k = static_cast<std::size_t>(i * t.stride + j);
          t.values[k] = static_cast<std::int16_t>(rng.uniform(0, 256));
          t.mask[k] = 1;
          s += t.values[k];
          s2 += static_cast<double>(t.values[k]) * t.values[k];
          ++t.pixels;
        }
      t.sum = s;
      t.var = s2 - s * s / t.pixels;
      t.valid = true;
      const int b = ncc_border(window);
      const int x = rng.uniform(b, g.cols - b), y = rng.uniform(b, g.rows - b);
      double tm = 0, im = 0;
      for (int i = 0; i < window; ++i)
        for (int j = cut; j < window; ++j) {
          tm += t.values[static_cast<std::size_t>(i * t.stride + j)];
          im += g.at<std::uint8_t>(y - t.half + i, x - t.half + j);
        }
      tm /= t.pixels, im /= t.pixels;
      double c = 0, vt = 0, vi = 0;
      for (int i = 0; i < window; ++i)
        for (int j = cut; j < window; ++j) {
          const double a = t.values[static_cast<std::size_t>(i * t.stride + j)] - tm;
          const double v = g.at<std::uint8_t>(y - t.half + i, x - t.half + j) - im;
          c += a * v, vt += a * a, vi += v * v;
        }
      const double ref = vi > t.pixels ? c / std::sqrt(vt * vi) : -1.0;
      ASSERT_NEAR(zncc_at(t, g, x, y), ref, 1e-9) << "window " << window << " trial " << trial;
      scored += vi > t.pixels;
    }
  }
  EXPECT_GT(scored, 800);
}

// lk_template (the warped box sampled four points at a time) against the plain per-pixel
// bilinear sample of the robot's patch at h + δ + A⁻¹·d, for random maps and sub-pixel
// feature positions (full-resolution patch only, so its level is the one sampled).
TEST(PatchWarp, LkTemplateMatchesReference) {
  cv::RNG rng(17);
  const int side = 21, window = 15, h = window / 2 + 1, n = 2 * h + 1;
  int partial = 0;
  for (int trial = 0; trial < 500; ++trial) {
    const cv::Mat g = texture(rng, side, side);
    KeyframeFeature f;
    f.uv = Vec2(100.0 + rng.uniform(-0.5, 0.5), 80.0 + rng.uniform(-0.5, 0.5));
    f.patch.assign(g.datastart, g.dataend);
    const double a = rng.uniform(-3.2, 3.2), s = rng.uniform(0.7, 1.6), shear = rng.uniform(-0.3, 0.3);
    Mat2 A;
    A << s * std::cos(a), -s * std::sin(a) + shear, s * std::sin(a), s * std::cos(a);
    const cv::Mat t = lk_template(f, A, window, 64, 0.6);
    ASSERT_FALSE(t.empty()) << "trial " << trial;
    ASSERT_EQ(t.rows, n);
    const Vec2 origin = Vec2::Constant(side / 2) + (f.uv - Vec2(std::round(f.uv.x()), std::round(f.uv.y())));
    const Mat2 Ainv = A.inverse();
    int invalid = 0;
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) {
        const Vec2 q = origin + Ainv * Vec2(j - h, i - h);
        const cv::Vec2d got = t.at<cv::Vec2d>(i, j);
        const bool inside = q.x() >= 0 && q.y() >= 0 && q.x() <= side - 1 && q.y() <= side - 1;
        // points within rounding of the patch's border may fall either way
        const bool near_edge = std::min({q.x(), q.y(), side - 1 - q.x(), side - 1 - q.y()}) > -1e-9 &&
                               std::min({q.x(), q.y(), side - 1 - q.x(), side - 1 - q.y()}) < 1e-9;
        if (near_edge) continue;
        ASSERT_EQ(got[1], inside ? 1.0 : 0.0) << "trial " << trial << " (" << i << ", " << j << ")";
        if (!inside) {
          ++invalid;
          EXPECT_EQ(got[0], 0.0);
          continue;
        }
        const int x0 = std::min(static_cast<int>(q.x()), side - 2), y0 = std::min(static_cast<int>(q.y()), side - 2);
        const double ax = q.x() - x0, ay = q.y() - y0;
        const double ref =
            (1 - ax) * (1 - ay) * g.at<std::uint8_t>(y0, x0) + ax * (1 - ay) * g.at<std::uint8_t>(y0, x0 + 1) +
            (1 - ax) * ay * g.at<std::uint8_t>(y0 + 1, x0) + ax * ay * g.at<std::uint8_t>(y0 + 1, x0 + 1);
        ASSERT_NEAR(got[0], ref, 1e-9) << "trial " << trial << " (" << i << ", " << j << ")";
      }
    partial += invalid > 0;
  }
  EXPECT_GT(partial, 50);  // boxes reaching outside the patch exercised
}
