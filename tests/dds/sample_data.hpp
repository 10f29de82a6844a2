#pragma once
/// Deterministic domain samples for the DDS tests, the two-process test and bench/dds
/// (fixed seeds; every field non-trivial so a dropped or swapped field shows).
#include <unistd.h>

#include <cstdint>
#include <random>
#include <string>
#include <type_traits>

#include <opencv2/core.hpp>

#include "parallax/geometry/se3.hpp"
#include "parallax/types/keyframe.hpp"

namespace parallax::test {

/// A domain id and a topic suffix private to this process, so that parallel ctest runs
/// (each gtest case is its own process) never see each other's samples.
inline int isolated_domain_id() {
  return 100 + static_cast<int>(::getpid() % 120);
}
inline std::string isolated_suffix() {
  std::string s("_");  // (not "_" + ...: GCC 12 -Wrestrict false positive)
  s += std::to_string(::getpid());
  return s;
}

inline Mat6 random_spd6(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Mat6 A;
  for (int i = 0; i < 36; ++i) A(i) = n(rng);
  return 1e-3 * (A * A.transpose()) + 1e-6 * Mat6::Identity();
}
inline Mat3 random_spd3(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Mat3 A;
  for (int i = 0; i < 9; ++i) A(i) = n(rng);
  return 1e-2 * (A * A.transpose()) + 1e-6 * Mat3::Identity();
}

inline PoseWithCovariance random_pose(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  PoseWithCovariance p;
  p.T_w_c = geometry::SE3(Quat(n(rng), n(rng), n(rng), n(rng)), Vec3(n(rng), n(rng), n(rng)));
  p.cov = random_spd6(rng);
  return p;
}

inline geometry::CameraIntrinsics random_intrinsics(std::mt19937_64& rng, int w = 640, int h = 480) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  geometry::CameraIntrinsics k;
  k.width = w;
  k.height = h;
  k.fx = 500.0 + 10.0 * u(rng);
  k.fy = 500.0 + 10.0 * u(rng);
  k.cx = (w - 1) / 2.0 + u(rng);
  k.cy = (h - 1) / 2.0 + u(rng);
  k.model = geometry::DistortionModel::kRadTan;
  k.distortion = {0.01 * u(rng), 0.001 * u(rng), 0.0001 * u(rng), 0.0001 * u(rng), 0.0};
  return k;
}

inline RobotKeyframe make_robot_keyframe(std::uint64_t seed, int n_features, AgentId robot = 3, KeyframeSeq seq = 17) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  RobotKeyframe kf;
  kf.robot_id = robot;
  kf.seq = seq;
  kf.stamp = 1'700'000'000'123'456'789LL + seq;
  kf.intrinsics = random_intrinsics(rng);
  kf.pose = random_pose(rng);
  for (int i = 0; i < n_features; ++i) {
    KeyframeFeature f;
    f.id = 1000 + 7 * i;
    f.uv = Vec2(640.0 * u(rng), 480.0 * u(rng));
    for (auto& b : f.descriptor) b = static_cast<std::uint8_t>(rng());
    f.has_descriptor_half = i % 3 != 2;
    f.anchor = i % 7 == 3;
    if (f.has_descriptor_half) {
      for (auto& b : f.descriptor_half) b = static_cast<std::uint8_t>(rng());
    }
    if (i % 5 == 4) {
      f.parametrization = FeatureParametrization::kXyz;
      f.p_w = Vec3(u(rng), u(rng), 2.0 + u(rng));
      f.p_w_cov = random_spd3(rng);
    } else {
      f.parametrization = FeatureParametrization::kInverseDepth;
      f.inverse_depth << u(rng), u(rng), u(rng), u(rng) - 0.5, u(rng) - 0.5, 0.1 + u(rng);
      f.inverse_depth_cov = random_spd6(rng);
    }
    kf.features.push_back(f);
  }
  return kf;
}

/// 8-bit image with structure (gradient + noise) so that PNG and JPEG have work to do.
inline cv::Mat make_image(std::uint64_t seed, int w = 640, int h = 480) {
  cv::Mat img(h, w, CV_8UC1);
  std::mt19937_64 rng(seed);
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; ++c)
      img.at<std::uint8_t>(r, c) = static_cast<std::uint8_t>((r + 2 * c + (rng() & 15)) & 0xff);
  return img;
}

inline HumanKeyframe make_human_keyframe(std::uint64_t seed, AgentId human = 9, KeyframeSeq seq = 4, int w = 640,
                                         int h = 480) {
  std::mt19937_64 rng(seed);
  HumanKeyframe kf;
  kf.human_id = human;
  kf.seq = seq;
  kf.stamp = 1'700'000'000'987'654'321LL + seq;
  kf.intrinsics = random_intrinsics(rng, w, h);
  kf.pose = random_pose(rng);
  kf.image = make_image(seed, w, h);
  return kf;
}

inline LandmarkUpdate make_landmark_update(std::uint64_t seed, int n_matches, AgentId robot = 3) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  LandmarkUpdate up;
  up.robot_id = robot;
  up.keyframe_seq = 17;
  up.stamp = 1'700'000'001'000'000'000LL;
  for (int v = 0; v < 2; ++v) {
    SecondView sv;
    sv.agent_id = 9 + v;
    sv.seq = 4 + v;
    sv.stamp = 1'700'000'000'500'000'000LL + v;
    sv.intrinsics = random_intrinsics(rng);
    sv.pose = random_pose(rng);
    sv.reported = random_pose(rng);
    up.views.push_back(sv);
  }
  for (int i = 0; i < n_matches; ++i) {
    LandmarkMatch m;
    m.feature_id = 1000 + 7 * i;
    m.status = static_cast<MatchStatus>(i % kMatchStatusCount);
    m.view_index = m.status == MatchStatus::kInitialized ? i % 2 : (i % 3 == 0 ? -1 : 1);
    m.uv_second = Vec2(640.0 * u(rng), 480.0 * u(rng));
    m.p_w = Vec3(u(rng), u(rng), 3.0 * u(rng));
    m.p_w_cov = random_spd3(rng);
    m.cost = std::floor(64.0 * u(rng));
    m.parallax_rad = 0.3 * u(rng);
    up.matches.push_back(m);
  }
  return up;
}

inline AgentStatus make_status() {
  AgentStatus s;
  s.agent_id = 5;
  s.role = AgentRole::kHuman;
  s.state = "running";
  s.stamp = 1'700'000'002'000'000'000LL;
  s.seq = 12;
  s.frames = 1234;
  s.features = 56;
  s.keyframes_sent = 78;
  s.updates_applied = 9;
  s.messages_rejected = 2;
  s.bytes_sent = 987654321;
  return s;
}

/// FNV-1a over every field of a sample (bit patterns of doubles, image bytes).
class Checksum {
 public:
  template <class T>
  Checksum& add(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    const auto* p = reinterpret_cast<const unsigned char*>(&v);
    for (std::size_t i = 0; i < sizeof(T); ++i) bytes(p[i]);
    return *this;
  }
  template <class Derived>
  Checksum& add_eigen(const Eigen::MatrixBase<Derived>& m) {
    for (Eigen::Index i = 0; i < m.size(); ++i) add(m(i));
    return *this;
  }
  Checksum& add_image(const cv::Mat& img) {
    add(img.rows).add(img.cols).add(img.type());
    for (int r = 0; r < img.rows; ++r)
      for (int c = 0; c < img.cols * static_cast<int>(img.elemSize()); ++c) bytes(img.ptr(r)[c]);
    return *this;
  }
  Checksum& add_pose(const PoseWithCovariance& p) {
    return add_eigen(p.T_w_c.quaternion().coeffs()).add_eigen(p.T_w_c.translation()).add_eigen(p.cov);
  }
  Checksum& add_intrinsics(const geometry::CameraIntrinsics& k) {
    return add(k.width).add(k.height).add(k.fx).add(k.fy).add(k.cx).add(k.cy).add(k.model).add(k.distortion);
  }
  std::uint64_t value() const { return h_; }

 private:
  void bytes(unsigned char b) { h_ = (h_ ^ b) * 0x100000001b3ULL; }
  std::uint64_t h_ = 0xcbf29ce484222325ULL;
};

inline std::uint64_t checksum(const RobotKeyframe& kf) {
  Checksum c;
  c.add(kf.robot_id).add(kf.seq).add(kf.stamp).add_intrinsics(kf.intrinsics).add_pose(kf.pose);
  for (const auto& f : kf.features) {
    c.add(f.id)
        .add_eigen(f.uv)
        .add(f.descriptor)
        .add(f.has_descriptor_half)
        .add(f.descriptor_half)
        .add(f.anchor)
        .add(f.parametrization);
    if (f.parametrization == FeatureParametrization::kInverseDepth)
      c.add_eigen(f.inverse_depth).add_eigen(f.inverse_depth_cov);
    else
      c.add_eigen(f.p_w).add_eigen(f.p_w_cov);
  }
  return c.add_image(kf.image).value();
}

inline std::uint64_t checksum(const HumanKeyframe& kf) {
  Checksum c;
  c.add(kf.human_id).add(kf.seq).add(kf.stamp).add_intrinsics(kf.intrinsics).add_pose(kf.pose);
  return c.add_image(kf.image).value();
}

}  // namespace parallax::test
