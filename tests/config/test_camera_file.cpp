// Camera file: round trip, and every semantic error names its field.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "test_support.hpp"

#include "parallax/base/errors.hpp"
#include "parallax/config/camera_file.hpp"
#include "parallax/geometry/so3.hpp"

namespace parallax::config {
namespace {

using test::error_of;
using test::fresh_dir;
using test::write_file;
using ::testing::HasSubstr;
using ::testing::StartsWith;

const char* kValid = R"(
name: "head"
intrinsics { width: 640 height: 480 fx: 520.9 fy: 521.0 cx: 325.1 cy: 249.7 }
distortion { model: RADTAN k1: 0.2624 k2: -0.9531 p1: -0.0054 p2: 0.0026 k3: 1.1633 }
known_pose {
  fixed {
    translation { x: 1 y: -2 z: 1.6 }
    rotation { w: 0.5 x: -0.5 y: 0.5 z: -0.5 }
  }
  covariance { sigma: [0.01, 0.01, 0.02, 0.001, 0.001, 0.002] }
}
)";

TEST(CameraFile, LoadsAllFields) {
  const auto dir = fresh_dir();
  const CameraSpec c = load_camera_file(write_file(dir / "camera.pbtxt", kValid));
  EXPECT_EQ(c.name, "head");
  EXPECT_EQ(c.intrinsics.width, 640);
  EXPECT_DOUBLE_EQ(c.intrinsics.fx, 520.9);
  EXPECT_DOUBLE_EQ(c.intrinsics.cy, 249.7);
  EXPECT_EQ(c.intrinsics.model, geometry::DistortionModel::kRadTan);
  EXPECT_DOUBLE_EQ(c.intrinsics.distortion[1], -0.9531);
  EXPECT_DOUBLE_EQ(c.intrinsics.distortion[4], 1.1633);
  ASSERT_TRUE(c.known_pose.has_value());
  EXPECT_EQ(c.known_pose->source, KnownPoseSpec::Source::kFixed);
  EXPECT_TRUE(c.known_pose->T_w_c.translation().isApprox(Vec3(1, -2, 1.6)));
  EXPECT_DOUBLE_EQ(c.known_pose->T_w_c.quaternion().w(), 0.5);
  EXPECT_DOUBLE_EQ(c.known_pose->cov(2, 2), 0.02 * 0.02);
  EXPECT_DOUBLE_EQ(c.known_pose->cov(5, 5), 0.002 * 0.002);
  EXPECT_EQ(c.known_pose->cov(0, 1), 0.0);
}

TEST(CameraFile, RoundTripFixedPoseFullCovariance) {
  const auto dir = fresh_dir();
  CameraSpec c;
  c.name = "robot";
  c.intrinsics.width = 320;
  c.intrinsics.height = 240;
  c.intrinsics.fx = 262.123456789012;
  c.intrinsics.fy = 261.5;
  c.intrinsics.cx = 160.25;
  c.intrinsics.cy = 119.75;
  c.intrinsics.model = geometry::DistortionModel::kCiveraRadial;
  c.intrinsics.distortion = {0.0312, 0.0041, 0, 0, 0};
  KnownPoseSpec k;
  k.T_w_c = geometry::SE3(geometry::quat_exp(Vec3(0.3, -1.2, 0.7)), Vec3(0.1, 0.2, 0.3));
  Eigen::Matrix<double, 6, 6> A = Eigen::Matrix<double, 6, 6>::Random();
  k.cov = A * A.transpose() * 1e-3;
  k.max_time_offset_s = 0.005;
  c.known_pose = k;
  const std::string f = (dir / "camera.pbtxt").string();
  save_camera_file(f, c);
  const CameraSpec back = load_camera_file(f);
  EXPECT_EQ(back.name, c.name);
  EXPECT_EQ(back.intrinsics.width, 320);
  EXPECT_EQ(back.intrinsics.fx, c.intrinsics.fx);  // exact: text round-trips doubles
  EXPECT_EQ(back.intrinsics.model, geometry::DistortionModel::kCiveraRadial);
  EXPECT_EQ(back.intrinsics.distortion, c.intrinsics.distortion);
  ASSERT_TRUE(back.known_pose);
  EXPECT_EQ(back.known_pose->source, KnownPoseSpec::Source::kFixed);
  EXPECT_LT((back.known_pose->T_w_c.translation() - k.T_w_c.translation()).norm(), 1e-15);
  EXPECT_LT(back.known_pose->T_w_c.quaternion().angularDistance(k.T_w_c.quaternion()), 1e-12);
  EXPECT_EQ(back.known_pose->cov, k.cov);
  EXPECT_EQ(back.known_pose->max_time_offset_s, 0.005);
}

TEST(CameraFile, RoundTripGroundtruthSourceWrittenRelative) {
  const auto dir = fresh_dir();
  write_file(dir / "pose.txt", "# empty trajectory\n");
  CameraSpec c;
  c.intrinsics.fx = c.intrinsics.fy = 500;
  KnownPoseSpec k;
  k.source = KnownPoseSpec::Source::kGroundtruth;
  k.groundtruth = dir / "pose.txt";
  k.cov = Mat6::Identity() * 1e-4;
  c.known_pose = k;
  save_camera_file((dir / "camera.pbtxt").string(), c);
  std::ifstream in(dir / "camera.pbtxt");
  const std::string text((std::istreambuf_iterator<char>(in)), {});
  EXPECT_THAT(text, HasSubstr("groundtruth: \"pose.txt\""));
  const CameraSpec back = load_camera_file((dir / "camera.pbtxt").string());
  ASSERT_TRUE(back.known_pose);
  EXPECT_EQ(back.known_pose->source, KnownPoseSpec::Source::kGroundtruth);
  EXPECT_TRUE(std::filesystem::equivalent(back.known_pose->groundtruth, dir / "pose.txt"));
  EXPECT_EQ(back.known_pose->cov, k.cov);
}

struct BadCase {
  const char* what;
  const char* text;
  const char* field;  ///< must appear in the message, right after "<file>: "
};

class CameraFileErrors : public ::testing::TestWithParam<BadCase> {};

TEST_P(CameraFileErrors, NamesTheField) {
  const auto dir = fresh_dir();
  const std::string f = write_file(dir / "camera.pbtxt", GetParam().text);
  const std::string msg = error_of<ConfigError>([&] { load_camera_file(f); });
  EXPECT_THAT(msg, StartsWith(f + ": " + GetParam().field)) << msg;
}

INSTANTIATE_TEST_SUITE_P(
    All, CameraFileErrors,
    ::testing::Values(
        BadCase{"no intrinsics", "name: \"x\"", "intrinsics: is required"},
        BadCase{"fx zero", "intrinsics { fx: 0 fy: 500 cx: 1 cy: 1 }", "intrinsics.fx: must be > 0"},
        BadCase{"fy negative", "intrinsics { fx: 500 fy: -1 cx: 1 cy: 1 }", "intrinsics.fy: must be > 0"},
        BadCase{"cx missing", "intrinsics { fx: 500 fy: 500 cy: 1 }", "intrinsics.cx: is required"},
        BadCase{"fx nan", "intrinsics { fx: nan fy: 500 cx: 1 cy: 1 }", "intrinsics.fx: must be finite"},
        BadCase{"width zero", "intrinsics { width: 0 fx: 500 fy: 500 cx: 1 cy: 1 }", "intrinsics.width: must be > 0"},
        BadCase{"civera with p1",
                "intrinsics { fx: 500 fy: 500 cx: 1 cy: 1 }\ndistortion { model: CIVERA_RADIAL k1: 0.1 p1: 0.01 }",
                "distortion.p1"},
        BadCase{"none with k1", "intrinsics { fx: 500 fy: 500 cx: 1 cy: 1 }\ndistortion { k1: 0.1 }", "distortion.k1"},
        BadCase{"distortion not invertible",
                "intrinsics { fx: 300 fy: 300 cx: 319.5 cy: 239.5 }\ndistortion { model: RADTAN k1: -2 }",
                "distortion: is unusable"},
        BadCase{"pose without source",
                "intrinsics { fx: 500 fy: 500 cx: 1 cy: 1 }\nknown_pose { covariance { sigma: [1,1,1,1,1,1] } }",
                "known_pose: needs a pose source"},
        BadCase{"non-unit quaternion",
                "intrinsics { fx: 500 fy: 500 cx: 1 cy: 1 }\nknown_pose { fixed { rotation { w: 1 x: 0.1 } } "
                "covariance { sigma: [1,1,1,1,1,1] } }",
                "known_pose.fixed.rotation: is not a unit quaternion"},
        BadCase{"non-orthonormal matrix",
                "intrinsics { fx: 500 fy: 500 cx: 1 cy: 1 }\nknown_pose { fixed { matrix { rows: [1,0,0, 0,1,0.01, "
                "0,0,1] } } covariance { sigma: [1,1,1,1,1,1] } }",
                "known_pose.fixed.matrix: is not orthonormal"},
        BadCase{"reflection matrix",
                "intrinsics { fx: 500 fy: 500 cx: 1 cy: 1 }\nknown_pose { fixed { matrix { rows: [1,0,0, 0,1,0, "
                "0,0,-1] } } covariance { sigma: [1,1,1,1,1,1] } }",
                "known_pose.fixed.matrix: has determinant -1"},
        BadCase{"matrix wrong size",
                "intrinsics { fx: 500 fy: 500 cx: 1 cy: 1 }\nknown_pose { fixed { matrix { rows: [1,0,0] } } "
                "covariance { sigma: [1,1,1,1,1,1] } }",
                "known_pose.fixed.matrix.rows: must have 9 values"},
        BadCase{"translation inf",
                "intrinsics { fx: 500 fy: 500 cx: 1 cy: 1 }\nknown_pose { fixed { translation { y: inf } } covariance "
                "{ sigma: [1,1,1,1,1,1] } }",
                "known_pose.fixed.translation.y: must be finite"},
        BadCase{"no covariance", "intrinsics { fx: 500 fy: 500 cx: 1 cy: 1 }\nknown_pose { fixed { } }",
                "known_pose.covariance: is required"},
        BadCase{"sigma count",
                "intrinsics { fx: 500 fy: 500 cx: 1 cy: 1 }\nknown_pose { fixed { } covariance { sigma: [1,1,1] } }",
                "known_pose.covariance.sigma: must have 6 values"},
        BadCase{
            "negative sigma",
            "intrinsics { fx: 500 fy: 500 cx: 1 cy: 1 }\nknown_pose { fixed { } covariance { sigma: [1,1,1,1,-1,1] } }",
            "known_pose.covariance.sigma[4]: must be a finite standard deviation"},
        BadCase{"huge sigma",  // 1e200 squared is inf: every covariance downstream would be null
                "intrinsics { fx: 500 fy: 500 cx: 1 cy: 1 }\nknown_pose { fixed { } covariance { sigma: "
                "[1e200,1,1,1,1,1] } }",
                "known_pose.covariance.sigma[0]: must be at most 10000 m"},
        BadCase{
            "rotation sigma over pi",
            "intrinsics { fx: 500 fy: 500 cx: 1 cy: 1 }\nknown_pose { fixed { } covariance { sigma: [1,1,1,1,1,4] } }",
            "known_pose.covariance.sigma[5]: must be at most 3.14"},
        BadCase{
            "huge variance",
            "intrinsics { fx: 500 fy: 500 cx: 1 cy: 1 }\nknown_pose { fixed { } covariance { matrix: [1e300,0,0,0,0,0, "
            "0,1,0,0,0,0, 0,0,1,0,0,0, 0,0,0,1,0,0, 0,0,0,0,1,0, 0,0,0,0,0,1] } }",
            "known_pose.covariance.matrix[0]: variance must be at most"},
        BadCase{"both sigma and matrix",
                "intrinsics { fx: 500 fy: 500 cx: 1 cy: 1 }\nknown_pose { fixed { } covariance { sigma: [1,1,1,1,1,1] "
                "matrix: [1] } }",
                "known_pose.covariance: needs exactly one"},
        BadCase{"matrix not PSD",
                "intrinsics { fx: 500 fy: 500 cx: 1 cy: 1 }\nknown_pose { fixed { } covariance { matrix: [1,0,0,0,0,0, "
                "0,1,0,0,0,0, 0,0,1,0,0,0, "
                "0,0,0,1,0,0, 0,0,0,0,1,2, 0,0,0,0,2,1] } }",
                "known_pose.covariance.matrix: is not positive semi-definite"},
        BadCase{"matrix asymmetric",
                "intrinsics { fx: 500 fy: 500 cx: 1 cy: 1 }\nknown_pose { fixed { } covariance { matrix: "
                "[1,0.5,0,0,0,0, 0,1,0,0,0,0, 0,0,1,0,0,0, "
                "0,0,0,1,0,0, 0,0,0,0,1,0, 0,0,0,0,0,1] } }",
                "known_pose.covariance.matrix: is not symmetric"},
        BadCase{"groundtruth missing",
                "intrinsics { fx: 500 fy: 500 cx: 1 cy: 1 }\nknown_pose { groundtruth: \"nope.txt\" covariance { "
                "sigma: [1,1,1,1,1,1] } }",
                "known_pose.groundtruth: names a file that does not exist"},
        BadCase{"negative offset",
                "intrinsics { fx: 500 fy: 500 cx: 1 cy: 1 }\nknown_pose { fixed { } covariance { sigma: [1,1,1,1,1,1] "
                "} max_time_offset: -1 }",
                "known_pose.max_time_offset: must be >= 0"}),
    [](const ::testing::TestParamInfo<BadCase>& i) {
      std::string n = i.param.what;
      for (char& ch : n) {
        if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
      }
      return n;
    });

}  // namespace
}  // namespace parallax::config
