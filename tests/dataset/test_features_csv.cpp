// The CSV readers of `parallax match` (dataset/features_csv.hpp): what they accept, and bad
// input found by fuzz/fuzz_features_csv as a ConfigError naming the file and row.

// GCC 12 reports a false -Wrestrict inside std::string operator+ at -O3 (GCC PR 105651).
#if defined(__GNUC__) && !defined(__clang__) && __GNUC__ == 12
#pragma GCC diagnostic ignored "-Wrestrict"
#endif

#include <cmath>
#include <numbers>
#include <sstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "parallax/base/errors.hpp"
#include "parallax/dataset/features_csv.hpp"

namespace parallax::dataset {
namespace {

using ::testing::HasSubstr;

geometry::Camera camera() {
  geometry::CameraIntrinsics k;
  k.width = 640;
  k.height = 480;
  k.fx = k.fy = 500;
  k.cx = 319.5;
  k.cy = 239.5;
  return geometry::Camera(k);
}

std::vector<KeyframeFeature> parse(const std::string& text) {
  std::istringstream in(text);
  return parse_features_csv(in, "f.csv", camera(), geometry::SE3());
}

std::string error_of(const std::string& text) {
  try {
    parse(text);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "(accepted)";
}

TEST(FeaturesCsv, ReadsBothRowForms) {
  const auto f = parse(
      "id,u,v,inverse_depth,sigma_inverse_depth\n# c\n3,319.5,239.5,0.5,0.1\n\n"
      "4,1,2,0.25,0.05,1,2,3,0,0,2\r\n");
  ASSERT_EQ(f.size(), 2u);
  EXPECT_EQ(f[0].id, 3);
  EXPECT_NEAR(f[0].inverse_depth[3], 0.0, 1e-12);  // θ: the optical axis
  EXPECT_DOUBLE_EQ(f[0].inverse_depth_cov(5, 5), 0.01);
  EXPECT_EQ(f[1].inverse_depth.head<3>(), Vec3(1, 2, 3));
  EXPECT_DOUBLE_EQ(f[1].inverse_depth[5], 0.25);
}

TEST(FeaturesCsv, BadRowsNameFileAndRow) {
  EXPECT_THAT(error_of("1,2,3,4\n"), HasSubstr("f.csv: row 1: expected 5 columns"));
  EXPECT_THAT(error_of("1,2,3,4,x\n"), HasSubstr("f.csv: row 1: column sigma_inverse_depth is not a number"));
  EXPECT_THAT(error_of("1,2,3,4,-1\n"), HasSubstr("row 1: sigma_inverse_depth must be >= 0"));
  EXPECT_THAT(error_of("1,2,3,4,1\n1,2,3,4,1\n"), HasSubstr("row 2: duplicate id 1"));
  EXPECT_THAT(error_of("1,2,3,4,1,0,0,0,0,0,0\n"), HasSubstr("row 1: ray direction (dx,dy,dz) is zero"));
  EXPECT_THAT(error_of("# nothing\n"), HasSubstr("f.csv: no features"));
}

// fuzz_features_csv: a finite sigma whose square overflows gave an infinite covariance.
TEST(FeaturesCsv, SigmaWhoseSquareOverflowsIsAnError) {
  EXPECT_THAT(error_of("6,100,2,0.4,0.1\n4,300.5,100.5,0.2,0.021e308\n"),
              HasSubstr("f.csv: row 2: sigma_inverse_depth 0.021e308 is too large (its square is not finite)"));
  EXPECT_NO_THROW(parse("1,2,3,4,1e150\n"));
}

// A ray direction whose plain norm overflows (or underflows) is still a direction: it used to
// be normalised to (0, 0, 0), i.e. θ = φ = 0 whatever the direction.
TEST(FeaturesCsv, HugeAndTinyRayDirectionsKeepTheirDirection) {
  const auto f = parse("1,2,3,4,1,0,0,0,1e200,0,0\n2,2,3,4,1,0,0,0,0,-1e-200,0\n");
  ASSERT_EQ(f.size(), 2u);
  EXPECT_DOUBLE_EQ(f[0].inverse_depth[3], std::numbers::pi / 2);  // θ = atan2(dx, dz)
  EXPECT_DOUBLE_EQ(f[0].inverse_depth[4], 0.0);
  EXPECT_DOUBLE_EQ(f[1].inverse_depth[4], std::numbers::pi / 2);  // φ = atan2(-dy, |(dx, dz)|)
}

TEST(PatchesCsv, ReadsAndChecksSides) {
  RobotKeyframe kf;
  kf.features.emplace_back().id = 5;
  std::string row = "5,full";
  for (int i = 0; i < 81; ++i) row += "," + std::to_string(i);
  std::istringstream in("id,level,values\n" + row + "\n");
  EXPECT_EQ(parse_patches_csv(in, "p.csv", kf), 9);
  ASSERT_EQ(kf.features[0].patch.size(), 81u);
  EXPECT_EQ(kf.features[0].patch[80], 80);
  std::istringstream bad("5,half,1,2,3\n");
  EXPECT_THROW(parse_patches_csv(bad, "p.csv", kf), ConfigError);
}

}  // namespace
}  // namespace parallax::dataset
