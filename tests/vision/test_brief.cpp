// Steered BRIEF: determinism, pair distribution, rotation invariance, Hamming distance.
#include <algorithm>
#include <bit>
#include <cmath>
#include <numbers>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "parallax/vision/brief.hpp"

using parallax::Descriptor;
using parallax::Vec2;
using parallax::vision::Brief;
using parallax::vision::BriefOptions;

namespace {

/// A textured test image: random blobs of random grey levels, smoothed (so it has structure
/// at several scales), fixed seed.
cv::Mat textured(int w, int h, std::uint32_t seed) {
  cv::Mat img(h, w, CV_8UC1, cv::Scalar(128));
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> ux(0, w - 1), uy(0, h - 1), ur(2, 12), ug(0, 255);
  for (int i = 0; i < 1500; ++i)
    cv::circle(img, {ux(rng), uy(rng)}, ur(rng), cv::Scalar(ug(rng)), cv::FILLED, cv::LINE_AA);
  cv::GaussianBlur(img, img, cv::Size(0, 0), 1.0);
  return img;
}

}  // namespace

TEST(Brief, PairsAreDeterministicClippedAndGaussian) {
  BriefOptions o;
  Brief a(o), b(o);
  ASSERT_EQ(a.pairs().size(), 256u);
  double sum = 0, sum2 = 0;
  int n = 0;
  const float half = (o.patch_size - 1) / 2.0f;
  for (std::size_t i = 0; i < a.pairs().size(); ++i) {
    EXPECT_EQ(a.pairs()[i], b.pairs()[i]);
    for (int k = 0; k < 4; ++k) {
      EXPECT_LE(std::abs(a.pairs()[i][k]), half);
      sum += a.pairs()[i][k];
      sum2 += a.pairs()[i][k] * a.pairs()[i][k];
      ++n;
    }
  }
  const double mean = sum / n, var = sum2 / n - mean * mean;
  const double expected_var = o.patch_size * o.patch_size / 25.0;  // 38.4 (clipping at ±15 is 2.4σ)
  EXPECT_NEAR(mean, 0.0, 0.6);                                     // 4σ of the mean of 1024 samples
  EXPECT_NEAR(var, expected_var, 0.15 * expected_var);
  o.seed = 7;
  Brief c(o);
  int differ = 0;
  for (std::size_t i = 0; i < 256; ++i) differ += (c.pairs()[i] != a.pairs()[i]);
  EXPECT_GT(differ, 200);
}

TEST(Brief, HammingDistanceCountsBits) {
  Descriptor a{}, b{};
  EXPECT_EQ(Brief::distance(a, b), 0);
  b[0] = 0xFF;
  b[31] = 0x01;
  b[17] = 0x10;
  EXPECT_EQ(Brief::distance(a, b), 10);
  std::mt19937 rng(3);
  for (int t = 0; t < 20; ++t) {
    int expected = 0;
    for (int i = 0; i < 32; ++i) {
      a[i] = static_cast<std::uint8_t>(rng());
      b[i] = static_cast<std::uint8_t>(rng());
      expected += std::popcount(static_cast<unsigned>(a[i] ^ b[i]));
    }
    EXPECT_EQ(Brief::distance(a, b), expected);
  }
}

TEST(Brief, RejectsPatchesLeavingTheImage) {
  Brief brief;
  const cv::Mat s = brief.smooth(textured(200, 150, 1));
  Descriptor d;
  const int r = brief.radius();
  EXPECT_TRUE(brief.describe(s, Vec2(r, r), 0.3, d));
  EXPECT_FALSE(brief.describe(s, Vec2(r - 1, 75), 0.0, d));
  EXPECT_FALSE(brief.describe(s, Vec2(100, 150 - r), 0.0, d));
  EXPECT_FALSE(brief.describe(s, Vec2(std::nan(""), 75), 0.0, d));
  EXPECT_THROW(brief.smooth(cv::Mat()), std::invalid_argument);
  EXPECT_THROW(brief.smooth(cv::Mat(10, 10, CV_8UC3)), std::invalid_argument);
  EXPECT_THROW(Brief(BriefOptions{30, 2.0, 1u, 0.04, true}), std::invalid_argument);
}

// Describe an image and the same image rotated by a about a point: with the matching angle
// the descriptors agree (few bits differ); unsteered they do not.
TEST(Brief, SteeringMakesItRotationInvariant) {
  Brief brief;
  const cv::Mat img = textured(400, 400, 11);
  const cv::Mat s1 = brief.smooth(img);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> uc(150, 250);
  double steered_sum = 0, unsteered_sum = 0, random_sum = 0;
  int n = 0;
  for (double deg : {15.0, 40.0, 90.0, 135.0, -60.0, 170.0}) {
    const cv::Point2f centre(200, 200);
    // getRotationMatrix2D rotates counter-clockwise on screen for positive angles; in our
    // convention (x towards y, y down) that is a rotation by −angle.
    const cv::Mat M = cv::getRotationMatrix2D(centre, deg, 1.0);
    cv::Mat rotated;
    cv::warpAffine(img, rotated, M, img.size(), cv::INTER_LINEAR, cv::BORDER_REFLECT_101);
    const cv::Mat s2 = brief.smooth(rotated);
    const double a = -deg * std::numbers::pi / 180.0;
    for (int k = 0; k < 10; ++k) {
      const Vec2 p1(uc(rng), uc(rng));
      const Vec2 p2(M.at<double>(0, 0) * p1.x() + M.at<double>(0, 1) * p1.y() + M.at<double>(0, 2),
                    M.at<double>(1, 0) * p1.x() + M.at<double>(1, 1) * p1.y() + M.at<double>(1, 2));
      Descriptor d1, d2, d2u, dr;
      ASSERT_TRUE(brief.describe(s1, p1, 0.0, d1));
      ASSERT_TRUE(brief.describe(s2, p2, a, d2));
      ASSERT_TRUE(brief.describe(s2, p2, 0.0, d2u));
      ASSERT_TRUE(brief.describe(s1, Vec2(uc(rng), uc(rng)), 0.0, dr));
      steered_sum += Brief::distance(d1, d2);
      unsteered_sum += Brief::distance(d1, d2u);
      random_sum += Brief::distance(d1, dr);
      ++n;
    }
  }
  const double steered = steered_sum / n, unsteered = unsteered_sum / n, random = random_sum / n;
  // Matching-angle descriptors: a few percent of the bits (interpolation of the warped image).
  EXPECT_LT(steered, 20.0) << "unsteered " << unsteered << " random " << random;
  EXPECT_GT(unsteered, 3 * steered);
  EXPECT_GT(random, 80.0);
}

TEST(Brief, BatchEqualsSingle) {
  BriefOptions bo;
  bo.nearest_on_integer_pixels = false;
  Brief brief(bo);
  const cv::Mat s = brief.smooth(textured(300, 200, 2));
  std::vector<Vec2> uvs{{50, 60}, {51, 60}, {120.25, 80.5}, {5, 5}, {200, 100}};
  std::vector<Descriptor> out;
  std::vector<std::uint8_t> ok;
  brief.describe_many(s, uvs, 0.7, out, ok);
  ASSERT_EQ(out.size(), uvs.size());
  for (std::size_t i = 0; i < uvs.size(); ++i) {
    Descriptor d;
    const bool single = brief.describe(s, uvs[i], 0.7, d);
    EXPECT_EQ(single, ok[i] != 0);
    if (single) {
      EXPECT_EQ(Brief::distance(d, out[i]), 0);
    }
  }
  EXPECT_FALSE(ok[3]);
}

// Nearest-pixel sampling at integer pixels: identical for the unmapped pattern, a few bits
// off for a rotated one.
TEST(Brief, NearestSamplingAtIntegerPixels) {
  Brief nearest, bilinear(BriefOptions{31, 2.0, 0x9E3779B9u, 1.0 / 25.0, false});
  const cv::Mat s = nearest.smooth(textured(300, 200, 4));
  std::vector<Vec2> uvs;
  for (int i = 0; i < 40; ++i) uvs.emplace_back(60 + 4 * i, 100);
  std::vector<Descriptor> a, b;
  std::vector<std::uint8_t> oka, okb;
  nearest.describe_many(s, uvs, 0.0, a, oka);
  bilinear.describe_many(s, uvs, 0.0, b, okb);
  for (std::size_t i = 0; i < uvs.size(); ++i) EXPECT_EQ(Brief::distance(a[i], b[i]), 0);
  nearest.describe_many(s, uvs, 0.6, a, oka);
  bilinear.describe_many(s, uvs, 0.6, b, okb);
  double mean = 0;
  for (std::size_t i = 0; i < uvs.size(); ++i) mean += Brief::distance(a[i], b[i]);
  mean /= uvs.size();
  EXPECT_LT(mean, 16.0);
}

// The batch path describes up to eight neighbouring pixels of a row in one pass (AVX2): it must
// give exactly the descriptors of one pixel at a time, for dense runs, sparse windows, repeated
// pixels, unsorted input, windows at the right edge and pixels too close to the border.
TEST(Brief, BatchOfRowNeighboursEqualsOnePixelAtATime) {
  Brief brief;
  const cv::Mat s = brief.smooth(textured(320, 240, 9));
  std::mt19937 rng(3);
  std::vector<Vec2> uvs;
  for (int x = 40; x < 90; ++x) uvs.emplace_back(x, 120);     // a dense run
  for (int x = 40; x < 120; x += 2) uvs.emplace_back(x, 60);  // every other pixel
  for (int x = 100; x < 140; x += 3) uvs.emplace_back(x, 61);
  uvs.emplace_back(55, 120);  // repeated pixel
  uvs.emplace_back(55, 120);
  for (int x = 320 - 40; x < 320; ++x) uvs.emplace_back(x, 150);  // runs into the border
  for (int y = 0; y < 240; y += 7) uvs.emplace_back(30, y);       // a column, both borders
  std::uniform_int_distribution<int> ux(0, 319), uy(0, 239);
  for (int i = 0; i < 300; ++i) uvs.emplace_back(ux(rng), uy(rng));
  std::shuffle(uvs.begin(), uvs.end(), rng);
  Eigen::Matrix2d A;
  A << 0.9, -0.35, 0.2, 1.15;  // an affine steering, as the matcher uses
  for (const Eigen::Matrix2d& M : {Eigen::Matrix2d(Eigen::Matrix2d::Identity()), A}) {
    std::vector<Descriptor> batch;
    std::vector<std::uint8_t> ok;
    brief.describe_many_affine(s, uvs, M, batch, ok);
    ASSERT_EQ(batch.size(), uvs.size());
    int valid = 0;
    for (std::size_t i = 0; i < uvs.size(); ++i) {
      std::vector<Descriptor> one;
      std::vector<std::uint8_t> ok1;
      brief.describe_many_affine(s, {uvs[i]}, M, one, ok1);
      ASSERT_EQ(ok[i], ok1[0]) << "pixel " << uvs[i].transpose();
      if (!ok[i]) continue;
      ++valid;
      EXPECT_EQ(Brief::distance(batch[i], one[0]), 0) << "pixel " << uvs[i].transpose();
    }
    EXPECT_GT(valid, 200);
    EXPECT_LT(valid, static_cast<int>(uvs.size()));  // some were too close to the border
  }
}

// describe_many_affine() keeps the last resolved tables per thread, keyed by the Brief
// instance, the map and the image's row step. Interleaving two pair sets, two image widths and
// more maps than the cache holds must give what a Brief that never described anything gives.
TEST(Brief, TableCacheIsPerInstanceMapAndImage) {
  BriefOptions other;
  other.seed = 12345u;
  const Brief a, b(other);
  const cv::Mat s1 = a.smooth(textured(300, 200, 5)), s2 = a.smooth(textured(320, 200, 6));
  std::vector<Vec2> uvs;
  for (int i = 0; i < 24; ++i) uvs.emplace_back(100 + i, 90 + (i % 3));
  std::vector<parallax::Mat2> maps;
  for (int k = 0; k < 11; ++k) {
    const double t = 0.15 * k, sc = 0.8 + 0.05 * k;
    parallax::Mat2 A;
    A << sc * std::cos(t), -std::sin(t), std::sin(t), 1.1 * std::cos(t);
    maps.push_back(A);
  }
  std::vector<Descriptor> got, want;
  std::vector<std::uint8_t> ok_got, ok_want;
  int compared = 0;
  for (int pass = 0; pass < 2; ++pass) {
    for (const auto& A : maps) {
      for (const Brief* brief : {&a, &b}) {
        for (const cv::Mat* s : {&s1, &s2}) {
          brief->describe_many_affine(*s, uvs, A, got, ok_got);
          const Brief fresh(brief->options());  // a new instance: nothing cached for it
          fresh.describe_many_affine(*s, uvs, A, want, ok_want);
          ASSERT_EQ(ok_got, ok_want);
          for (std::size_t i = 0; i < uvs.size(); ++i) {
            ASSERT_TRUE(ok_got[i]);
            ASSERT_EQ(Brief::distance(got[i], want[i]), 0) << "pass " << pass << " pixel " << i;
            ++compared;
          }
        }
      }
    }
  }
  EXPECT_EQ(compared, 2 * 11 * 2 * 2 * 24);
  // The two pair sets really differ (otherwise the instance key would go untested).
  a.describe_many_affine(s1, uvs, maps[0], got, ok_got);
  b.describe_many_affine(s1, uvs, maps[0], want, ok_want);
  EXPECT_GT(Brief::distance(got[0], want[0]), 40);
}
