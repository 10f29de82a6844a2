// Patch extraction, warping and NCC search inside an innovation ellipse.
#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "parallax/vision/patch.hpp"

namespace parallax::vision {
namespace {

cv::Mat random_texture(int w, int h, unsigned seed) {
  cv::Mat img(h, w, CV_8UC1);
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> d(0, 255);
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) img.at<uchar>(v, u) = static_cast<uchar>(d(rng));
  }
  cv::GaussianBlur(img, img, cv::Size(0, 0), 1.5);
  return img;
}

TEST(Patch, NccIsOneForAffineIntensityChangeAndLowForOthers) {
  const cv::Mat img = random_texture(200, 200, 3);
  cv::Mat a, b, c;
  ASSERT_TRUE(extract_patch(img, Vec2(100, 100), 11, a));
  a.convertTo(b, CV_8UC1, 0.5, 40);  // gain and offset
  EXPECT_NEAR(ncc(a, b), 1.0, 0.02);
  ASSERT_TRUE(extract_patch(img, Vec2(150, 40), 11, c));
  EXPECT_LT(ncc(a, c), 0.6);
  const cv::Mat flat(11, 11, CV_8UC1, cv::Scalar(7));
  EXPECT_EQ(ncc(a, flat), -1.0);
  EXPECT_FALSE(extract_patch(img, Vec2(3, 100), 11, c));  // leaves the image
}

TEST(Patch, SearchFindsShiftedPatchInsideEllipseOnly) {
  const cv::Mat img = random_texture(320, 240, 5);
  cv::Mat templ;
  const Vec2 truth(163, 118);
  ASSERT_TRUE(extract_patch(img, truth, 11, templ));
  const Mat2 S = Mat2::Identity() * 16.0;  // σ = 4 px
  // predicted 5 px away: inside the 95 % ellipse (radius √(5.99·16) ≈ 9.8 px)
  SearchResult r = search_ellipse(img, templ, truth + Vec2(3, -4), S, 5.99, 0.8);
  ASSERT_TRUE(r.found);
  EXPECT_NEAR((r.uv - truth).norm(), 0.0, 0.3);
  EXPECT_GT(r.score, 0.99);
  EXPECT_GT(r.candidates, 250);  // ≈ π·9.8² integer positions
  EXPECT_LT(r.candidates, 350);
  // predicted 15 px away: the true position is outside the ellipse
  r = search_ellipse(img, templ, truth + Vec2(15, 0), S, 5.99, 0.8);
  EXPECT_FALSE(r.found);
}

// The search evaluates TM_CCOEFF_NORMED itself (exact integer sums, only inside the ellipse):
// its best position, score and sub-pixel refinement must agree with OpenCV's matchTemplate
// over the same box (float FFT, so scores agree to ~1e-5, not bit for bit).
TEST(Patch, SearchMatchesOpenCvMatchTemplate) {
  const cv::Mat img = random_texture(320, 240, 21);
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> pu(40, 280), pv(40, 200), off(-3, 3), sig(1.5, 6);
  // 11×11 runs the int16 path, 17×17 the double one
  for (const int size : {11, 17}) {
    int compared = 0;
    for (int trial = 0; trial < 40; ++trial) {
      const Vec2 truth(std::round(pu(rng)), std::round(pv(rng)));
      cv::Mat templ;
      ASSERT_TRUE(extract_patch(img, truth, size, templ));
      cv::Mat noise(img.size(), CV_16SC1), noisy;
      cv::randn(noise, 0, 2);
      img.convertTo(noisy, CV_16SC1);
      noisy += noise;
      noisy.convertTo(noisy, CV_8UC1);  // saturating
      const double su = sig(rng), sv = sig(rng);
      Mat2 S;
      S << su * su, 0.3 * su * sv, 0.3 * su * sv, sv * sv;
      const Vec2 centre = truth + Vec2(off(rng), off(rng));
      const SearchResult r = search_ellipse(noisy, templ, centre, S, 5.99, 0.5, 40);
      // reference: matchTemplate over the same bounding box, best inside the ellipse
      const int h = size / 2;
      const double hu = std::sqrt(5.99 * S(0, 0)), hv = std::sqrt(5.99 * S(1, 1));
      const int u0 = static_cast<int>(std::ceil(centre.x() - hu)), u1 = static_cast<int>(std::floor(centre.x() + hu));
      const int v0 = static_cast<int>(std::ceil(centre.y() - hv)), v1 = static_cast<int>(std::floor(centre.y() + hv));
      cv::Mat score;
      cv::matchTemplate(noisy(cv::Rect(u0 - h, v0 - h, u1 - u0 + size, v1 - v0 + size)), templ, score,
                        cv::TM_CCOEFF_NORMED);
      const Mat2 Si = S.inverse();
      double best = -2;
      int bi = -1, bj = -1, candidates = 0;
      for (int i = 0; i < score.rows; ++i) {
        for (int j = 0; j < score.cols; ++j) {
          const Vec2 d(u0 + j - centre.x(), v0 + i - centre.y());
          if (d.dot(Si * d) > 5.99) continue;
          ++candidates;
          if (score.at<float>(i, j) > best) {
            best = score.at<float>(i, j);
            bi = i;
            bj = j;
          }
        }
      }
      ASSERT_GE(bi, 0);
      EXPECT_EQ(r.candidates, candidates);
      EXPECT_NEAR(r.score, best, 1e-4);
      if (best < 0.9) continue;  // near-ties between positions could flip the arg max
      ++compared;
      Vec2 uv(u0 + bj, v0 + bi);
      auto refine = [](double l, double c, double rr) {
        const double den = l - 2 * c + rr;
        return std::abs(den) > 1e-12 ? std::clamp(0.5 * (l - rr) / den, -0.5, 0.5) : 0.0;
      };
      if (bj > 0 && bj + 1 < score.cols)
        uv.x() += refine(score.at<float>(bi, bj - 1), best, score.at<float>(bi, bj + 1));
      if (bi > 0 && bi + 1 < score.rows)
        uv.y() += refine(score.at<float>(bi - 1, bj), best, score.at<float>(bi + 1, bj));
      EXPECT_NEAR((r.uv - uv).norm(), 0.0, 1e-3) << "size " << size << " trial " << trial;
      EXPECT_TRUE(r.found);
    }
    EXPECT_GT(compared, 20) << "size " << size;
  }
}

TEST(Patch, SubPixelShiftIsRecovered) {
  const cv::Mat big = random_texture(640, 480, 9);
  cv::Mat img;
  // shift the whole image by (0.4, -0.3) px
  const cv::Mat M = (cv::Mat_<double>(2, 3) << 1, 0, 0.4, 0, 1, -0.3);
  cv::warpAffine(big, img, M, big.size(), cv::INTER_LINEAR);
  cv::Mat templ;
  ASSERT_TRUE(extract_patch(big, Vec2(300, 200), 11, templ));
  const SearchResult r = search_ellipse(img, templ, Vec2(300, 200), Mat2::Identity() * 9.0, 5.99, 0.8);
  ASSERT_TRUE(r.found);
  EXPECT_NEAR(r.uv.x(), 300.4, 0.2);
  EXPECT_NEAR(r.uv.y(), 199.7, 0.2);
}

TEST(Patch, WarpReproducesARotatedScaledView) {
  const cv::Mat img = random_texture(200, 200, 11);
  cv::Mat source;
  ASSERT_TRUE(extract_patch(img, Vec2(100, 100), 23, source));
  // identity warp = plain patch
  cv::Mat w, plain;
  ASSERT_TRUE(warp_patch(source, Mat2::Identity(), 11, w));
  ASSERT_TRUE(extract_patch(img, Vec2(100, 100), 11, plain));
  EXPECT_EQ(cv::norm(w, plain, cv::NORM_INF), 0.0);
  // the image rotated by 30° and scaled by 1.25 about (100, 100): the warped source predicts it
  const double a = 30.0 * std::numbers::pi / 180.0, s = 1.25;
  const cv::Mat M = cv::getRotationMatrix2D(cv::Point2f(100, 100), 30.0, s);
  cv::Mat rotated;
  cv::warpAffine(img, rotated, M, img.size(), cv::INTER_LINEAR);
  cv::Mat observed;
  ASSERT_TRUE(extract_patch(rotated, Vec2(100, 100), 11, observed));
  // current offset d ↦ source offset A d, A = (s R)⁻¹ with OpenCV's rotation (counter-clockwise on screen)
  Mat2 Rm;
  Rm << std::cos(a), std::sin(a), -std::sin(a), std::cos(a);
  const Mat2 A = (s * Rm).inverse();
  ASSERT_TRUE(warp_patch(source, A, 11, w));
  EXPECT_GT(ncc(w, observed), 0.95);
  EXPECT_LT(ncc(plain, observed), 0.8);
  // a warp that needs samples outside the source fails
  EXPECT_FALSE(warp_patch(source, Mat2::Identity() * 3.0, 11, w));
}

}  // namespace
}  // namespace parallax::vision
