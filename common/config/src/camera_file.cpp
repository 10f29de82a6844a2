#include "parallax/config/camera_file.hpp"

#include <cmath>
#include <filesystem>
#include <numbers>
#include <sstream>

#include <Eigen/Eigenvalues>

#include "parallax/config/proto_convert.hpp"
#include "parallax/config/text_proto.hpp"
#include "parallax/config/validate.hpp"
#include "parallax/geometry/so3.hpp"

namespace parallax::config {
namespace {

namespace fs = std::filesystem;
using F = std::string;

void require_finite(double v, const F& file, const F& field) {
  if (!std::isfinite(v)) field_error(file, field, "must be finite (got " + fmt_value(v) + ")");
}

}  // namespace

Vec3 from_proto(const proto::Vector3& v) {
  return {v.x(), v.y(), v.z()};
}

void to_proto(const Vec3& v, proto::Vector3& out) {
  out.set_x(v.x());
  out.set_y(v.y());
  out.set_z(v.z());
}

geometry::SE3 pose_from_proto(const proto::Pose& p, const F& file, const F& field) {
  const Vec3 t = from_proto(p.translation());
  for (int i = 0; i < 3; ++i) require_finite(t[i], file, path_field(field, "translation." + F(1, "xyz"[i])));
  if (p.has_matrix()) {
    const F mf = path_field(field, "matrix.rows");
    if (p.matrix().rows_size() != 9) {
      field_error(file, mf, "must have 9 values (row-major 3x3), got " + std::to_string(p.matrix().rows_size()));
    }
    Mat3 R;
    for (int i = 0; i < 9; ++i) {
      require_finite(p.matrix().rows(i), file, mf);
      R(i / 3, i % 3) = p.matrix().rows(i);
    }
    const double ortho = (R.transpose() * R - Mat3::Identity()).cwiseAbs().maxCoeff();
    if (ortho > 1e-6) {
      field_error(file, path_field(field, "matrix"),
                  "is not orthonormal (max |R^T R - I| = " + fmt_value(ortho) + ", tolerance 1e-6)");
    }
    if (R.determinant() < 0)
      field_error(file, path_field(field, "matrix"), "has determinant -1 (a reflection, not a rotation)");
    return {R, t};
  }
  const proto::Quaternion& q = p.rotation();  // default instance = identity
  const F qf = path_field(field, "rotation");
  for (double c : {q.w(), q.x(), q.y(), q.z()}) require_finite(c, file, qf);
  const double n = std::sqrt(q.w() * q.w() + q.x() * q.x() + q.y() * q.y() + q.z() * q.z());
  if (std::abs(n - 1.0) > 1e-6) {
    field_error(file, qf, "is not a unit quaternion (norm " + fmt_value(n) + ", tolerance 1e-6)");
  }
  return {Quat(q.w(), q.x(), q.y(), q.z()), t};
}

void to_proto(const geometry::SE3& T, proto::Pose& out) {
  to_proto(T.translation(), *out.mutable_translation());
  const Quat& q = T.quaternion();
  auto* r = out.mutable_rotation();
  r->set_w(q.w());
  r->set_x(q.x());
  r->set_y(q.y());
  r->set_z(q.z());
}

/// The largest standard deviations a pose covariance may claim: 10 km of position, π of
/// rotation. Beyond them the variance says nothing a filter can use, and its square (or a
/// product with it) overflows to inf.
constexpr double kMaxPositionSigmaM = 1e4, kMaxRotationSigmaRad = std::numbers::pi;

Mat6 covariance_from_proto(const proto::PoseCovariance& c, const F& file, const F& field) {
  const bool has_sigma = c.sigma_size() > 0;
  const bool has_matrix = c.matrix_size() > 0;
  if (has_sigma == has_matrix)
    field_error(file, field, "needs exactly one of 'sigma' (6 values) or 'matrix' (36 values)");
  Mat6 P = Mat6::Zero();
  if (has_sigma) {
    const F sf = path_field(field, "sigma");
    if (c.sigma_size() != 6)
      field_error(file, sf, "must have 6 values (x y z, rx ry rz), got " + std::to_string(c.sigma_size()));
    for (int i = 0; i < 6; ++i) {
      const double s = c.sigma(i);
      if (!(std::isfinite(s) && s >= 0))
        field_error(file, path_index(sf, i), "must be a finite standard deviation >= 0 (got " + fmt_value(s) + ")");
      const double max = i < 3 ? kMaxPositionSigmaM : kMaxRotationSigmaRad;
      if (s > max) {
        field_error(file, path_index(sf, i),
                    "must be at most " + fmt_value(max) + (i < 3 ? " m" : " rad") + " (got " + fmt_value(s) + ")");
      }
      P(i, i) = s * s;
    }
    return P;
  }
  const F mf = path_field(field, "matrix");
  if (c.matrix_size() != 36)
    field_error(file, mf, "must have 36 values (row-major 6x6), got " + std::to_string(c.matrix_size()));
  for (int i = 0; i < 36; ++i) {
    require_finite(c.matrix(i), file, path_index(mf, i));
    P(i / 6, i % 6) = c.matrix(i);
  }
  for (int i = 0; i < 6; ++i) {
    const double max = i < 3 ? kMaxPositionSigmaM : kMaxRotationSigmaRad;
    if (P(i, i) > max * max) {
      field_error(file, path_index(mf, 7 * i),
                  "variance must be at most " + fmt_value(max * max) + (i < 3 ? " m²" : " rad²") + " (got " +
                      fmt_value(P(i, i)) + ")");
    }
  }
  const double asym = (P - P.transpose()).cwiseAbs().maxCoeff();
  if (asym > 1e-9 * std::max(1.0, P.cwiseAbs().maxCoeff()))
    field_error(file, mf, "is not symmetric (max |P - P^T| = " + fmt_value(asym) + ")");
  Eigen::SelfAdjointEigenSolver<Mat6> es(P);
  const double min_ev = es.eigenvalues().minCoeff();
  if (min_ev < -1e-12 * std::max(1.0, es.eigenvalues().maxCoeff())) {
    field_error(file, mf, "is not positive semi-definite (smallest eigenvalue " + fmt_value(min_ev) + ")");
  }
  return P;
}

void to_proto(const Mat6& cov, proto::PoseCovariance& out) {
  out.Clear();
  const bool diagonal = (cov - Mat6(cov.diagonal().asDiagonal())).cwiseAbs().maxCoeff() == 0.0;
  if (diagonal && (cov.diagonal().array() >= 0).all()) {
    for (int i = 0; i < 6; ++i) out.add_sigma(std::sqrt(cov(i, i)));
  } else {
    for (int i = 0; i < 36; ++i) out.add_matrix(cov(i / 6, i % 6));
  }
}

geometry::CameraIntrinsics intrinsics_from_proto(const proto::Intrinsics& k, const proto::Distortion* d, const F& file,
                                                 const F& kf, const F& df) {
  geometry::CameraIntrinsics out;
  out.width = k.width();
  out.height = k.height();
  if (out.width <= 0) field_error(file, path_field(kf, "width"), "must be > 0 (got " + std::to_string(out.width) + ")");
  if (out.height <= 0)
    field_error(file, path_field(kf, "height"), "must be > 0 (got " + std::to_string(out.height) + ")");
  const struct {
    const char* name;
    bool has;
    double value;
    bool positive;
  } fields[] = {{"fx", k.has_fx(), k.fx(), true},
                {"fy", k.has_fy(), k.fy(), true},
                {"cx", k.has_cx(), k.cx(), false},
                {"cy", k.has_cy(), k.cy(), false}};
  for (const auto& f : fields) {
    const F path = path_field(kf, f.name);
    if (!f.has) field_error(file, path, "is required");
    require_finite(f.value, file, path);
    if (f.positive && !(f.value > 0)) field_error(file, path, "must be > 0 (got " + fmt_value(f.value) + ")");
  }
  out.fx = k.fx();
  out.fy = k.fy();
  out.cx = k.cx();
  out.cy = k.cy();
  if (d != nullptr) {
    const double coeffs[5] = {d->k1(), d->k2(), d->p1(), d->p2(), d->k3()};
    static const char* names[5] = {"k1", "k2", "p1", "p2", "k3"};
    for (int i = 0; i < 5; ++i) {
      require_finite(coeffs[i], file, path_field(df, names[i]));
      out.distortion[static_cast<std::size_t>(i)] = coeffs[i];
    }
    switch (d->model()) {
      case proto::Distortion::NONE:
        out.model = geometry::DistortionModel::kNone;
        for (int i = 0; i < 5; ++i) {
          if (coeffs[i] != 0) field_error(file, path_field(df, names[i]), "is set but distortion model is NONE");
        }
        break;
      case proto::Distortion::RADTAN: out.model = geometry::DistortionModel::kRadTan; break;
      case proto::Distortion::CIVERA_RADIAL:
        out.model = geometry::DistortionModel::kCiveraRadial;
        for (int i = 2; i < 5; ++i) {
          if (coeffs[i] != 0)
            field_error(file, path_field(df, names[i]), "is not a coefficient of CIVERA_RADIAL (it takes only k1, k2)");
        }
        break;
    }
  }
  try {
    geometry::Camera check(out);  // also checks that the distortion is invertible over the image
  } catch (const std::invalid_argument& e) {
    field_error(file, d != nullptr ? df : kf, std::string("is unusable: ") + e.what());
  }
  return out;
}

void to_proto(const geometry::CameraIntrinsics& k, proto::Intrinsics& ok, proto::Distortion& od) {
  ok.set_width(k.width);
  ok.set_height(k.height);
  ok.set_fx(k.fx);
  ok.set_fy(k.fy);
  ok.set_cx(k.cx);
  ok.set_cy(k.cy);
  od.Clear();
  switch (k.model) {
    case geometry::DistortionModel::kNone: od.set_model(proto::Distortion::NONE); return;
    case geometry::DistortionModel::kRadTan: od.set_model(proto::Distortion::RADTAN); break;
    case geometry::DistortionModel::kCiveraRadial: od.set_model(proto::Distortion::CIVERA_RADIAL); break;
  }
  od.set_k1(k.distortion[0]);
  od.set_k2(k.distortion[1]);
  if (k.model == geometry::DistortionModel::kRadTan) {
    od.set_p1(k.distortion[2]);
    od.set_p2(k.distortion[3]);
    od.set_k3(k.distortion[4]);
  }
}

CameraSpec camera_from_proto(const proto::CameraFile& c, const F& file) {
  CameraSpec spec;
  spec.name = c.name();
  if (!c.has_intrinsics()) field_error(file, "intrinsics", "is required");
  spec.intrinsics = intrinsics_from_proto(c.intrinsics(), c.has_distortion() ? &c.distortion() : nullptr, file,
                                          "intrinsics", "distortion");
  if (c.has_known_pose()) {
    const proto::KnownPose& kp = c.known_pose();
    KnownPoseSpec k;
    switch (kp.source_case()) {
      case proto::KnownPose::kFixed:
        k.source = KnownPoseSpec::Source::kFixed;
        k.T_w_c = pose_from_proto(kp.fixed(), file, "known_pose.fixed");
        break;
      case proto::KnownPose::kGroundtruth: {
        k.source = KnownPoseSpec::Source::kGroundtruth;
        if (kp.groundtruth().empty()) field_error(file, "known_pose.groundtruth", "is empty");
        k.groundtruth = resolve_relative(file, kp.groundtruth());
        std::error_code ec;
        if (!fs::is_regular_file(k.groundtruth, ec)) {
          field_error(file, "known_pose.groundtruth", "names a file that does not exist: " + k.groundtruth.string());
        }
        break;
      }
      case proto::KnownPose::SOURCE_NOT_SET:
        field_error(file, "known_pose", "needs a pose source: 'fixed' or 'groundtruth'");
    }
    if (!kp.has_covariance()) field_error(file, "known_pose.covariance", "is required");
    k.cov = covariance_from_proto(kp.covariance(), file, "known_pose.covariance");
    k.max_time_offset_s = kp.max_time_offset();
    k.max_gap_s = kp.max_gap();
    if (!(std::isfinite(k.max_time_offset_s) && k.max_time_offset_s >= 0)) {
      field_error(file, "known_pose.max_time_offset", "must be >= 0 (got " + fmt_value(k.max_time_offset_s) + ")");
    }
    if (!(std::isfinite(k.max_gap_s) && k.max_gap_s >= 0)) {
      field_error(file, "known_pose.max_gap", "must be >= 0 (got " + fmt_value(k.max_gap_s) + ")");
    }
    spec.known_pose = k;
  }
  return spec;
}

proto::CameraFile camera_to_proto(const CameraSpec& spec, const fs::path& file_dir) {
  proto::CameraFile c;
  if (!spec.name.empty()) c.set_name(spec.name);
  to_proto(spec.intrinsics, *c.mutable_intrinsics(), *c.mutable_distortion());
  if (spec.known_pose) {
    const KnownPoseSpec& k = *spec.known_pose;
    auto* kp = c.mutable_known_pose();
    if (k.source == KnownPoseSpec::Source::kFixed) {
      to_proto(k.T_w_c, *kp->mutable_fixed());
    } else {
      fs::path gt = k.groundtruth;
      std::error_code ec;
      const fs::path rel = fs::relative(gt, file_dir.empty() ? fs::path(".") : file_dir, ec);
      if (!ec && !rel.empty() && *rel.begin() != "..") gt = rel;
      kp->set_groundtruth(gt.string());
    }
    to_proto(k.cov, *kp->mutable_covariance());
    kp->set_max_time_offset(k.max_time_offset_s);
    kp->set_max_gap(k.max_gap_s);
  }
  return c;
}

CameraSpec load_camera_file(const std::string& path) {
  proto::CameraFile c;
  load_text_proto(path, c);
  return camera_from_proto(c, path);
}

void save_camera_file(const std::string& path, const CameraSpec& spec) {
  const proto::CameraFile c = camera_to_proto(spec, fs::path(path).parent_path());
  save_text_proto(path, c, "Parallax camera file (idl/camera.proto, docs/formats.md)");
}

}  // namespace parallax::config
