// Converters wire <-> domain: bit-exact round trips and every malformed case rejected with
// a reason naming the field.
#include <cmath>
#include <cstring>
#include <limits>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "sample_data.hpp"

#include "parallax/base/image_header.hpp"
#include "parallax/dds/convert.hpp"

namespace parallax::dds {
namespace {

using ::testing::HasSubstr;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

template <class A, class B>
bool same(const A& a, const B& b) {
  return (a.array() == b.array()).all();
}

void expect_same_intrinsics(const geometry::CameraIntrinsics& a, const geometry::CameraIntrinsics& b) {
  EXPECT_EQ(a.width, b.width);
  EXPECT_EQ(a.height, b.height);
  EXPECT_EQ(a.fx, b.fx);
  EXPECT_EQ(a.fy, b.fy);
  EXPECT_EQ(a.cx, b.cx);
  EXPECT_EQ(a.cy, b.cy);
  EXPECT_EQ(a.model, b.model);
  EXPECT_EQ(a.distortion, b.distortion);
}

void expect_same_pose(const PoseWithCovariance& a, const PoseWithCovariance& b) {
  EXPECT_TRUE(same(a.T_w_c.quaternion().coeffs(), b.T_w_c.quaternion().coeffs()))
      << a.T_w_c.quaternion().coeffs().transpose() << " vs " << b.T_w_c.quaternion().coeffs().transpose();
  EXPECT_TRUE(same(a.T_w_c.translation(), b.T_w_c.translation()));
  EXPECT_TRUE(same(a.cov, b.cov));
}

bool same_image(const cv::Mat& a, const cv::Mat& b) {
  if (a.size() != b.size() || a.type() != b.type()) return false;
  return a.empty() || cv::countNonZero(a != b) == 0;
}

TEST(Convert, RobotKeyframeRoundTripIsBitExact) {
  auto kf = test::make_robot_keyframe(1, 200);
  kf.image = test::make_image(2);
  const auto msg = to_msg(kf);
  EXPECT_EQ(msg->features._length, 200u);
  const auto back = from_msg(*msg);
  ASSERT_TRUE(back.ok()) << back.reason();
  const RobotKeyframe& r = back.value();
  EXPECT_EQ(r.robot_id, kf.robot_id);
  EXPECT_EQ(r.seq, kf.seq);
  EXPECT_EQ(r.stamp, kf.stamp);
  expect_same_intrinsics(r.intrinsics, kf.intrinsics);
  expect_same_pose(r.pose, kf.pose);
  ASSERT_EQ(r.features.size(), kf.features.size());
  int n_xyz = 0;
  for (std::size_t i = 0; i < kf.features.size(); ++i) {
    const auto& a = kf.features[i];
    const auto& b = r.features[i];
    EXPECT_EQ(a.id, b.id);
    EXPECT_TRUE(same(a.uv, b.uv));
    EXPECT_EQ(a.descriptor, b.descriptor);
    EXPECT_EQ(a.has_descriptor_half, b.has_descriptor_half);
    EXPECT_EQ(a.descriptor_half, b.descriptor_half);
    EXPECT_EQ(a.anchor, b.anchor);
    ASSERT_EQ(a.parametrization, b.parametrization);
    if (a.parametrization == FeatureParametrization::kInverseDepth) {
      EXPECT_TRUE(same(a.inverse_depth, b.inverse_depth));
      EXPECT_TRUE(same(a.inverse_depth_cov, b.inverse_depth_cov));
    } else {
      ++n_xyz;
      EXPECT_TRUE(same(a.p_w, b.p_w));
      EXPECT_TRUE(same(a.p_w_cov, b.p_w_cov));
    }
  }
  EXPECT_EQ(n_xyz, 40);  // both union branches exercised
  EXPECT_TRUE(same_image(r.image, kf.image));
}

TEST(Convert, RobotKeyframeWithoutImage) {
  const auto kf = test::make_robot_keyframe(3, 10);
  const auto msg = to_msg(kf);
  EXPECT_EQ(msg->image.data._length, 0u);
  const auto back = from_msg(*msg);
  ASSERT_TRUE(back.ok()) << back.reason();
  EXPECT_TRUE(back.value().image.empty());
}

TEST(Convert, HumanKeyframeRawAndPngAreBitExact) {
  const auto kf = test::make_human_keyframe(4);
  for (const auto enc : {ImageEncoding::kRaw, ImageEncoding::kPng}) {
    const auto msg = to_msg(kf, ImageOptions{enc});
    if (enc == ImageEncoding::kRaw) {
      EXPECT_EQ(msg->image.data._length, 640u * 480u);
    } else {
      EXPECT_LT(msg->image.data._length, 640u * 480u);
    }
    const auto back = from_msg(*msg);
    ASSERT_TRUE(back.ok()) << back.reason();
    const HumanKeyframe& r = back.value();
    EXPECT_EQ(r.human_id, kf.human_id);
    EXPECT_EQ(r.seq, kf.seq);
    EXPECT_EQ(r.stamp, kf.stamp);
    expect_same_intrinsics(r.intrinsics, kf.intrinsics);
    expect_same_pose(r.pose, kf.pose);
    EXPECT_TRUE(same_image(r.image, kf.image)) << "encoding " << static_cast<int>(enc);
  }
}

TEST(Convert, HumanKeyframeJpegIsCloseAndSmaller) {
  const auto kf = test::make_human_keyframe(5);
  const auto msg = to_msg(kf, ImageOptions{ImageEncoding::kJpeg, 95});
  EXPECT_LT(msg->image.data._length, 640u * 480u / 2);
  const auto back = from_msg(*msg);
  ASSERT_TRUE(back.ok()) << back.reason();
  cv::Mat diff;
  cv::absdiff(back.value().image, kf.image, diff);
  EXPECT_LT(cv::mean(diff)[0], 4.0);  // lossy, but the same picture (noise amplitude is 15)
}

TEST(Convert, LandmarkUpdateRoundTripIsBitExact) {
  const auto up = test::make_landmark_update(6, 100);
  const auto msg = to_msg(up);
  const auto back = from_msg(*msg);
  ASSERT_TRUE(back.ok()) << back.reason();
  const LandmarkUpdate& r = back.value();
  EXPECT_EQ(r.robot_id, up.robot_id);
  EXPECT_EQ(r.keyframe_seq, up.keyframe_seq);
  EXPECT_EQ(r.stamp, up.stamp);
  ASSERT_EQ(r.views.size(), up.views.size());
  for (std::size_t i = 0; i < up.views.size(); ++i) {
    EXPECT_EQ(r.views[i].agent_id, up.views[i].agent_id);
    EXPECT_EQ(r.views[i].seq, up.views[i].seq);
    EXPECT_EQ(r.views[i].stamp, up.views[i].stamp);
    expect_same_intrinsics(r.views[i].intrinsics, up.views[i].intrinsics);
    expect_same_pose(r.views[i].pose, up.views[i].pose);
    ASSERT_TRUE(r.views[i].reported.has_value());
    expect_same_pose(*r.views[i].reported, *up.views[i].reported);
  }
  ASSERT_EQ(r.matches.size(), up.matches.size());
  for (std::size_t i = 0; i < up.matches.size(); ++i) {
    const auto& a = up.matches[i];
    const auto& b = r.matches[i];
    EXPECT_EQ(a.feature_id, b.feature_id);
    EXPECT_EQ(a.status, b.status);
    EXPECT_EQ(a.view_index, b.view_index);
    EXPECT_TRUE(same(a.uv_second, b.uv_second));
    EXPECT_TRUE(same(a.p_w, b.p_w));
    EXPECT_TRUE(same(a.p_w_cov, b.p_w_cov));
    EXPECT_EQ(a.cost, b.cost);
    EXPECT_EQ(a.parallax_rad, b.parallax_rad);
  }
}

TEST(Convert, AgentStatusRoundTrip) {
  const auto s = test::make_status();
  const auto back = from_msg(*to_msg(s));
  ASSERT_TRUE(back.ok()) << back.reason();
  const AgentStatus& r = back.value();
  EXPECT_EQ(r.agent_id, s.agent_id);
  EXPECT_EQ(r.role, s.role);
  EXPECT_EQ(r.state, s.state);
  EXPECT_EQ(r.stamp, s.stamp);
  EXPECT_EQ(r.seq, s.seq);
  EXPECT_EQ(r.frames, s.frames);
  EXPECT_EQ(r.features, s.features);
  EXPECT_EQ(r.keyframes_sent, s.keyframes_sent);
  EXPECT_EQ(r.updates_applied, s.updates_applied);
  EXPECT_EQ(r.messages_rejected, s.messages_rejected);
  EXPECT_EQ(r.bytes_sent, s.bytes_sent);
}

/// A status with the live viewer's members filled (pose, truth, camera, paths, landmarks).
AgentStatus viewer_status() {
  AgentStatus s = test::make_status();
  s.role = AgentRole::kRobot;
  s.pose = test::make_robot_keyframe(3, 4).pose;
  s.true_pose = geometry::SE3(Quat(Eigen::AngleAxisd(0.3, Vec3::UnitZ())), Vec3(1.0, -2.0, 0.25));
  s.camera = test::make_robot_keyframe(3, 4).intrinsics;
  for (int i = 0; i < 5; ++i) {
    s.path.emplace_back(0.1f * static_cast<float>(i), 1.0f, 0.3f);
    s.true_path.emplace_back(0.1f * static_cast<float>(i), 1.01f, 0.3f);
  }
  s.landmarks = {LandmarkSummary{11, Eigen::Vector3f(1.5f, 2.5f, 0.125f), true},
                 LandmarkSummary{12, Eigen::Vector3f(-1.0f, 0.5f, 2.0f), false}};
  return s;
}

TEST(Convert, AgentStatusViewerMembersRoundTrip) {
  const AgentStatus s = viewer_status();
  const auto back = from_msg(*to_msg(s));
  ASSERT_TRUE(back.ok()) << back.reason();
  const AgentStatus& r = back.value();
  ASSERT_TRUE(r.pose && r.true_pose && r.camera);
  EXPECT_TRUE(r.pose->T_w_c.matrix() == s.pose->T_w_c.matrix());
  EXPECT_TRUE(r.pose->cov == s.pose->cov);
  EXPECT_TRUE(r.true_pose->matrix() == s.true_pose->matrix());
  EXPECT_EQ(r.camera->width, s.camera->width);
  EXPECT_EQ(r.camera->fx, s.camera->fx);
  EXPECT_EQ(r.path, s.path);
  EXPECT_EQ(r.true_path, s.true_path);
  ASSERT_EQ(r.landmarks.size(), 2u);
  EXPECT_EQ(r.landmarks[0].id, 11);
  EXPECT_EQ(r.landmarks[0].p_w, s.landmarks[0].p_w);
  EXPECT_TRUE(r.landmarks[0].cooperative);
  EXPECT_FALSE(r.landmarks[1].cooperative);
  // An agent that sends none of them (an older writer, the initializer): all empty.
  const auto plain = from_msg(*to_msg(test::make_status()));
  ASSERT_TRUE(plain.ok());
  EXPECT_FALSE(plain.value().pose || plain.value().true_pose || plain.value().camera);
  EXPECT_TRUE(plain.value().path.empty() && plain.value().landmarks.empty());
}

TEST(MalformedAgentStatus, ViewerMembers) {
  {
    auto msg = to_msg(viewer_status());
    msg->path._buffer[3].p[1] = std::numeric_limits<float>::quiet_NaN();
    EXPECT_THAT(from_msg(*msg).reason(), HasSubstr("path[3].p[1] is not finite"));
  }
  {
    auto msg = to_msg(viewer_status());
    msg->landmarks._buffer[1].id = msg->landmarks._buffer[0].id;
    EXPECT_THAT(from_msg(*msg).reason(), HasSubstr("landmarks: duplicated id 11"));
  }
  {
    auto msg = to_msg(viewer_status());
    msg->landmarks._buffer[0].p_w[2] = std::numeric_limits<float>::infinity();
    EXPECT_THAT(from_msg(*msg).reason(), HasSubstr("landmarks[0].p_w[2] is not finite"));
  }
  {
    auto msg = to_msg(viewer_status());
    msg->true_path._length = 2;
    EXPECT_THAT(from_msg(*msg).reason(), HasSubstr("true_path: 2 points for 5 in path"));
  }
  {
    auto msg = to_msg(viewer_status());
    msg->pose.orientation[0] = 2.0;
    EXPECT_THAT(from_msg(*msg).reason(), HasSubstr("pose.orientation: not a unit quaternion"));
  }
  {
    auto msg = to_msg(viewer_status());
    msg->camera.fx = -1.0;
    EXPECT_THAT(from_msg(*msg).reason(), HasSubstr("camera"));
  }
  {
    auto msg = to_msg(viewer_status());
    msg->path._length = static_cast<uint32_t>(kMaxPathPoints + 1);
    msg->path._maximum = msg->path._length;  // claims more than it holds: the limit comes first
    EXPECT_THAT(from_msg(*msg).reason(), HasSubstr("over the limit of 4096"));
    msg->path._length = msg->path._maximum = 5;
  }
  auto s = viewer_status();
  s.true_path.pop_back();
  EXPECT_THROW(to_msg(s), std::invalid_argument);
}

TEST(Convert, ToMsgRefusesWhatCannotGoOnTheWire) {
  auto kf = test::make_human_keyframe(7);
  kf.image = cv::Mat(480, 640, CV_8UC3, cv::Scalar(1, 2, 3));
  EXPECT_THROW(to_msg(kf), std::invalid_argument);
  auto s = test::make_status();
  s.state = std::string(40, 'x');
  EXPECT_THROW(to_msg(s), std::invalid_argument);
}

// ---- malformed samples -----------------------------------------------------------------

/// Stores an arbitrary integer in a wire enum (as a remote writer could), without the
/// undefined behaviour of a static_cast to an out-of-range C enum value.
template <class E>
void set_raw(E& e, std::int32_t v) {
  static_assert(sizeof(E) == sizeof v);
  std::memcpy(&e, &v, sizeof v);
}

template <class Msg>
std::string rejection(const Msg& m) {
  const auto d = from_msg(m);
  EXPECT_FALSE(d.ok());
  return d.reason();
}

class MalformedRobotKeyframe : public ::testing::Test {
 protected:
  Owned<parallax_RobotKeyframe> msg = to_msg(test::make_robot_keyframe(8, 10));
};

TEST_F(MalformedRobotKeyframe, SequenceLengthExceedsMaximum) {
  msg->features._length = msg->features._maximum + 1;
  EXPECT_THAT(rejection(*msg), HasSubstr("features: length 11 exceeds maximum 10"));
  msg->features._length = msg->features._maximum;
}

TEST(Convert, MoreFeaturesThanTheLimitAreRefused) {
  auto msg = to_msg(test::make_robot_keyframe(8, static_cast<int>(kMaxFeatures) + 1));
  EXPECT_THAT(rejection(*msg), HasSubstr("features: 4097 elements, over the limit of 4096"));
  EXPECT_TRUE(from_msg(*to_msg(test::make_robot_keyframe(8, static_cast<int>(kMaxFeatures)))).ok());
}

TEST_F(MalformedRobotKeyframe, SequenceWithoutBuffer) {
  auto* buf = msg->features._buffer;
  msg->features._buffer = nullptr;
  EXPECT_THAT(rejection(*msg), HasSubstr("features: length 10 but no buffer"));
  msg->features._buffer = buf;
}

TEST_F(MalformedRobotKeyframe, NaNInPosePosition) {
  msg->pose.position[1] = kNaN;
  EXPECT_THAT(rejection(*msg), HasSubstr("pose.position[1] is not finite"));
}

TEST_F(MalformedRobotKeyframe, InfInPoseCovariance) {
  msg->pose.cov[7] = kInf;
  EXPECT_THAT(rejection(*msg), HasSubstr("pose.cov[7] is not finite"));
}

TEST_F(MalformedRobotKeyframe, NonUnitQuaternion) {
  msg->pose.orientation[0] *= 1.01;
  EXPECT_THAT(rejection(*msg), HasSubstr("pose.orientation: not a unit quaternion"));
}

TEST_F(MalformedRobotKeyframe, AsymmetricPoseCovariance) {
  msg->pose.cov[1] += 1.0;
  EXPECT_THAT(rejection(*msg), HasSubstr("pose.cov: not a symmetric positive semi-definite"));
}

TEST_F(MalformedRobotKeyframe, IndefinitePoseCovariance) {
  for (int i = 0; i < 36; ++i) msg->pose.cov[i] = 0.0;
  msg->pose.cov[0] = 1.0;
  msg->pose.cov[7] = -1.0;
  EXPECT_THAT(rejection(*msg), HasSubstr("pose.cov: not a symmetric positive semi-definite"));
}

TEST_F(MalformedRobotKeyframe, NaNInFeatureState) {
  msg->features._buffer[3].state._u.inverse_depth.y[5] = kNaN;
  EXPECT_THAT(rejection(*msg), HasSubstr("features[3].inverse_depth[5] is not finite"));
}

TEST_F(MalformedRobotKeyframe, NaNInPointOfXyzFeature) {
  ASSERT_EQ(msg->features._buffer[4].state._d, parallax_PARAM_XYZ);
  msg->features._buffer[4].state._u.point.p_w[2] = kNaN;
  EXPECT_THAT(rejection(*msg), HasSubstr("features[4].p_w[2] is not finite"));
}

TEST_F(MalformedRobotKeyframe, FeatureCovarianceNotPsd) {
  auto& c = msg->features._buffer[0].state._u.inverse_depth.cov;
  c[1] = c[6] = 10.0 * std::sqrt(c[0] * c[7]) + 1.0;
  EXPECT_THAT(rejection(*msg), HasSubstr("features[0].inverse_depth_cov: not positive semi-definite"));
}

TEST_F(MalformedRobotKeyframe, NaNInPixel) {
  msg->features._buffer[2].uv[0] = kNaN;
  EXPECT_THAT(rejection(*msg), HasSubstr("features[2].uv[0] is not finite"));
}

TEST_F(MalformedRobotKeyframe, InvalidIntrinsics) {
  msg->intrinsics.fx = -1.0;
  const std::string r = rejection(*msg);
  EXPECT_THAT(r, HasSubstr("intrinsics: "));
  geometry::CameraIntrinsics k;
  k.fx = -1.0;
  EXPECT_THAT(r, HasSubstr(k.validate()));
}

TEST_F(MalformedRobotKeyframe, InvalidDistortionModel) {
  set_raw(msg->intrinsics.model, 7);
  EXPECT_THAT(rejection(*msg), HasSubstr("intrinsics.model: invalid distortion model 7"));
}

TEST_F(MalformedRobotKeyframe, InvalidParametrization) {
  set_raw(msg->features._buffer[2].state._d, 5);
  EXPECT_THAT(rejection(*msg), HasSubstr("features[2].state: invalid parametrization 5"));
}

TEST_F(MalformedRobotKeyframe, DuplicatedFeatureId) {
  msg->features._buffer[6].id = msg->features._buffer[1].id;
  EXPECT_THAT(rejection(*msg), HasSubstr("features[6].id: 1007 duplicated"));
}

TEST_F(MalformedRobotKeyframe, ImageOfWrongSize) {
  auto kf = test::make_robot_keyframe(8, 3);
  kf.image = test::make_image(1, 320, 240);
  const auto m = to_msg(kf);
  EXPECT_THAT(rejection(*m), HasSubstr("image: size 320x240 differs from the camera's 640x480"));
}

class MalformedHumanKeyframe : public ::testing::Test {
 protected:
  HumanKeyframe kf = test::make_human_keyframe(9);
};

TEST_F(MalformedHumanKeyframe, RawBytesDisagreeWithSize) {
  auto msg = to_msg(kf);
  msg->image.data._length = 1000;
  EXPECT_THAT(rejection(*msg), HasSubstr("image.data: 1000 bytes for a RAW 640x480 image (expected 307200)"));
  msg->image.data._length = msg->image.data._maximum;
}

TEST_F(MalformedHumanKeyframe, ImageSizeDisagreesWithIntrinsics) {
  auto msg = to_msg(kf);
  msg->intrinsics.width = 800;
  msg->intrinsics.cx = 399.5;
  EXPECT_THAT(rejection(*msg), HasSubstr("image: size 640x480 differs from the camera's 800x480"));
}

TEST_F(MalformedHumanKeyframe, MissingImage) {
  kf.image = cv::Mat();
  EXPECT_THAT(rejection(*to_msg(kf)), HasSubstr("image: missing"));
}

TEST_F(MalformedHumanKeyframe, PngThatDoesNotDecode) {
  auto msg = to_msg(kf, ImageOptions{ImageEncoding::kPng});
  // The signature and IHDR (33 bytes) intact, the rest garbage.
  for (uint32_t i = 33; i < msg->image.data._length; ++i) msg->image.data._buffer[i] = static_cast<uint8_t>(i * 31);
  EXPECT_THAT(rejection(*msg), HasSubstr("image.data: PNG does not decode"));
}

TEST_F(MalformedHumanKeyframe, PngWithoutHeader) {
  auto msg = to_msg(kf, ImageOptions{ImageEncoding::kPng});
  for (uint32_t i = 0; i < msg->image.data._length; ++i) msg->image.data._buffer[i] = static_cast<uint8_t>(i * 31);
  EXPECT_THAT(rejection(*msg), HasSubstr("image.data: not a PNG (no image header)"));
}

TEST_F(MalformedHumanKeyframe, JpegThatDoesNotDecode) {
  auto msg = to_msg(kf, ImageOptions{ImageEncoding::kJpeg});
  for (uint32_t i = 0; i < msg->image.data._length; ++i) msg->image.data._buffer[i] = static_cast<uint8_t>(i * 17);
  EXPECT_THAT(rejection(*msg), HasSubstr("image.data: not a JPEG (no image header)"));
}

// A small PNG can declare a huge image: the header is read before anything is decoded.
TEST_F(MalformedHumanKeyframe, PngDeclaringAHugeImageIsRefusedBeforeDecoding) {
  auto msg = to_msg(kf, ImageOptions{ImageEncoding::kPng});
  ASSERT_EQ(png_size(msg->image.data._buffer, msg->image.data._length)->width, 640);
  // IHDR width and height (big-endian at bytes 16 and 20) set to 20000 x 20000.
  for (int off : {16, 20}) {
    msg->image.data._buffer[off] = 0;
    msg->image.data._buffer[off + 1] = 0;
    msg->image.data._buffer[off + 2] = 20000 >> 8;
    msg->image.data._buffer[off + 3] = 20000 & 0xff;
  }
  EXPECT_THAT(rejection(*msg), HasSubstr("PNG header declares 20000x20000, the image says 640x480"));
}

TEST_F(MalformedHumanKeyframe, ImageOverTheSizeLimit) {
  auto msg = to_msg(kf);
  msg->intrinsics.width = 20000;
  msg->intrinsics.height = 20000;
  EXPECT_THAT(rejection(*msg), HasSubstr("intrinsics: image size 20000x20000 over the limit of 4096 px a side"));
}

TEST(ImageHeader, SizesOfRealEncodings) {
  for (const auto& [w, h] : {std::pair{640, 480}, std::pair{1, 4096}, std::pair{333, 17}}) {
    const cv::Mat img = test::make_image(3, w, h);
    std::vector<uchar> png, jpg;
    ASSERT_TRUE(cv::imencode(".png", img, png));
    ASSERT_TRUE(cv::imencode(".jpg", img, jpg));
    const auto a = png_size(png.data(), png.size()), b = jpeg_size(jpg.data(), jpg.size());
    ASSERT_TRUE(a && b) << w << "x" << h;
    EXPECT_EQ(a->width, w);
    EXPECT_EQ(a->height, h);
    EXPECT_EQ(b->width, w);
    EXPECT_EQ(b->height, h);
    // Cut inside the header, or not an image: no size, and no read past the end (ASan).
    EXPECT_FALSE(png_size(png.data(), 20));
    EXPECT_FALSE(jpeg_size(jpg.data(), 10));
    EXPECT_FALSE(png_size(jpg.data(), jpg.size()));
    EXPECT_FALSE(jpeg_size(png.data(), png.size()));
  }
}

TEST_F(MalformedHumanKeyframe, PngOfAnotherSize) {
  auto msg = to_msg(kf, ImageOptions{ImageEncoding::kPng});
  std::vector<uchar> small;
  ASSERT_TRUE(cv::imencode(".png", test::make_image(1, 320, 240), small));
  ASSERT_LE(small.size(), msg->image.data._maximum);
  std::memcpy(msg->image.data._buffer, small.data(), small.size());
  msg->image.data._length = static_cast<uint32_t>(small.size());
  EXPECT_THAT(rejection(*msg), HasSubstr("PNG header declares 320x240, the image says 640x480"));
  msg->image.data._length = msg->image.data._maximum;
}

TEST_F(MalformedHumanKeyframe, ColourPng) {
  auto msg = to_msg(kf, ImageOptions{ImageEncoding::kPng});
  std::vector<uchar> colour;
  ASSERT_TRUE(cv::imencode(".png", cv::Mat(480, 640, CV_8UC3, cv::Scalar(0, 0, 0)), colour));
  ASSERT_LE(colour.size(), msg->image.data._maximum);
  std::memcpy(msg->image.data._buffer, colour.data(), colour.size());
  msg->image.data._length = static_cast<uint32_t>(colour.size());
  EXPECT_THAT(rejection(*msg), HasSubstr("not 8-bit single channel"));
  msg->image.data._length = msg->image.data._maximum;
}

TEST_F(MalformedHumanKeyframe, InvalidEncoding) {
  auto msg = to_msg(kf);
  set_raw(msg->image.encoding, 9);
  EXPECT_THAT(rejection(*msg), HasSubstr("image.encoding: invalid image encoding 9"));
}

class MalformedLandmarkUpdate : public ::testing::Test {
 protected:
  Owned<parallax_LandmarkUpdate> msg = to_msg(test::make_landmark_update(10, 16));
};

TEST_F(MalformedLandmarkUpdate, ViewIndexOutOfRange) {
  msg->matches._buffer[3].view_index = 5;
  EXPECT_THAT(rejection(*msg), HasSubstr("matches[3].view_index: 5 outside [-1, 2)"));
}

TEST_F(MalformedLandmarkUpdate, InitializedWithoutView) {
  ASSERT_EQ(msg->matches._buffer[0].status, parallax_MATCH_INITIALIZED);
  msg->matches._buffer[0].view_index = -1;
  EXPECT_THAT(rejection(*msg), HasSubstr("matches[0]: initialized without a second view"));
}

TEST_F(MalformedLandmarkUpdate, NaNInTriangulatedPoint) {
  msg->matches._buffer[8].p_w[2] = kNaN;
  EXPECT_THAT(rejection(*msg), HasSubstr("matches[8].p_w[2] is not finite"));
}

TEST_F(MalformedLandmarkUpdate, NaNInViewPose) {
  msg->views._buffer[1].pose.position[0] = kNaN;
  EXPECT_THAT(rejection(*msg), HasSubstr("views[1].pose.position[0] is not finite"));
}

TEST_F(MalformedLandmarkUpdate, NaNInReportedViewPose) {
  msg->reported_poses._buffer[1].cov[7] = kNaN;
  EXPECT_THAT(rejection(*msg), HasSubstr("reported_poses[1].cov[7] is not finite"));
}

TEST_F(MalformedLandmarkUpdate, ReportedPosesNotOnePerView) {
  ASSERT_EQ(msg->reported_poses._length, 2u);
  msg->reported_poses._length = 1;
  EXPECT_THAT(rejection(*msg), HasSubstr("reported_poses: 1 entries for 2 views"));
}

// An older writer (no reported_poses): read, the views without a report (= as aligned).
TEST(Convert, LandmarkUpdateWithoutReportedPosesIsRead) {
  auto up = test::make_landmark_update(8, 20);
  for (auto& v : up.views) v.reported.reset();
  const auto msg = to_msg(up);
  EXPECT_EQ(msg->reported_poses._length, 0u);
  const auto back = from_msg(*msg);
  ASSERT_TRUE(back.ok()) << back.reason();
  ASSERT_EQ(back.value().views.size(), up.views.size());
  for (const auto& v : back.value().views) EXPECT_FALSE(v.reported.has_value());
  // one view with a report: all are sent, the others as their own pose
  up.views[1].reported = up.views[0].pose;
  const auto one = from_msg(*to_msg(up));
  ASSERT_TRUE(one.ok()) << one.reason();
  ASSERT_TRUE(one.value().views[0].reported.has_value());
  expect_same_pose(*one.value().views[0].reported, up.views[0].pose);
  expect_same_pose(*one.value().views[1].reported, up.views[0].pose);
}

TEST_F(MalformedLandmarkUpdate, InvalidStatus) {
  set_raw(msg->matches._buffer[2].status, kMatchStatusCount);
  EXPECT_THAT(rejection(*msg),
              HasSubstr("matches[2].status: invalid match status " + std::to_string(kMatchStatusCount)));
}

TEST_F(MalformedLandmarkUpdate, MatchesLengthExceedsMaximum) {
  msg->matches._length = 17;
  EXPECT_THAT(rejection(*msg), HasSubstr("matches: length 17 exceeds maximum 16"));
  msg->matches._length = 16;
}

TEST(MalformedAgentStatus, StateNotTerminated) {
  auto msg = to_msg(test::make_status());
  std::memset(msg->state, 'a', sizeof(msg->state));
  EXPECT_THAT(rejection(*msg), HasSubstr("state: not NUL-terminated within 32 bytes"));
}

TEST(MalformedAgentStatus, InvalidRole) {
  auto msg = to_msg(test::make_status());
  set_raw(msg->role, 3);
  EXPECT_THAT(rejection(*msg), HasSubstr("role: invalid agent role 3"));
}

}  // namespace
}  // namespace parallax::dds
