#pragma once
/// Basic fixed-size Eigen aliases and named scalar types shared by every Parallax library.
#include <cstdint>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace parallax {

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;
using Vec4 = Eigen::Vector4d;
using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat2 = Eigen::Matrix2d;
using Mat3 = Eigen::Matrix3d;
using Mat4 = Eigen::Matrix4d;
using Mat6 = Eigen::Matrix<double, 6, 6>;
using Mat23 = Eigen::Matrix<double, 2, 3>;
using Mat32 = Eigen::Matrix<double, 3, 2>;
using Mat26 = Eigen::Matrix<double, 2, 6>;
using Quat = Eigen::Quaterniond;  ///< Hamilton convention (Eigen's), q = [w, x, y, z].

/// Time in integer nanoseconds (since an arbitrary epoch, e.g. the start of a sequence).
using TimestampNs = std::int64_t;
/// Agent identifier (robot, human or initializer), unique on a DDS domain.
using AgentId = std::int32_t;
/// Keyframe sequence number, strictly increasing per agent.
using KeyframeSeq = std::int64_t;
/// Feature identifier, unique per robot for the robot's lifetime.
using FeatureId = std::int64_t;

inline constexpr double kNsPerSecond = 1e9;
inline double to_seconds(TimestampNs t) {
  return static_cast<double>(t) / kNsPerSecond;
}
inline TimestampNs from_seconds(double s) {
  return static_cast<TimestampNs>(s * kNsPerSecond + (s >= 0 ? 0.5 : -0.5));
}

}  // namespace parallax
