#pragma once
/// proto ↔ domain converters for the generic messages (idl/common.proto, idl/camera.proto),
/// with semantic validation. Every check throws ConfigError("<file>: <field>: <problem>");
/// `field` is the path of the message in its file (e.g. "robots[0].camera").
/// For use by config's own converters (scenario, EKF, coop configs); other libraries use the
/// protobuf-free headers (camera_file.hpp, scenario.hpp).
#include <string>

#include "parallax/config/camera_file.hpp"
#include "parallax/geometry/camera.hpp"
#include "parallax/geometry/se3.hpp"
#include "parallax/proto/camera.pb.h"
#include "parallax/proto/common.pb.h"

namespace parallax::config {

Vec3 from_proto(const proto::Vector3& v);
void to_proto(const Vec3& v, proto::Vector3& out);

/// Pose: translation finite; rotation a unit quaternion (|‖q‖ − 1| ≤ 1e-6) or an
/// orthonormal matrix with det +1 (tolerance 1e-6). Missing orientation = identity.
geometry::SE3 pose_from_proto(const proto::Pose& p, const std::string& file, const std::string& field);
void to_proto(const geometry::SE3& T, proto::Pose& out);

/// Covariance: exactly one of sigma (6 values ≥ 0) / matrix (36 values, symmetric PSD).
Mat6 covariance_from_proto(const proto::PoseCovariance& c, const std::string& file, const std::string& field);
/// Written as sigma when diagonal, otherwise as the full matrix.
void to_proto(const Mat6& cov, proto::PoseCovariance& out);

/// Intrinsics (fx, fy, cx, cy required; fx, fy > 0; size > 0) and distortion (coefficients
/// allowed by the model; invertible over the whole image). `distortion_field` names the
/// distortion message's path.
geometry::CameraIntrinsics intrinsics_from_proto(const proto::Intrinsics& k, const proto::Distortion* d,
                                                 const std::string& file, const std::string& intrinsics_field,
                                                 const std::string& distortion_field);
void to_proto(const geometry::CameraIntrinsics& k, proto::Intrinsics& out_k, proto::Distortion& out_d);

CameraSpec camera_from_proto(const proto::CameraFile& c, const std::string& file);
proto::CameraFile camera_to_proto(const CameraSpec& spec, const std::filesystem::path& file_dir);

}  // namespace parallax::config
