#include "parallax/dds/convert.hpp"

// GCC 12 reports a false -Wrestrict inside std::string operator+ at -O3 (GCC PR 105651).
#if defined(__GNUC__) && !defined(__clang__) && __GNUC__ == 12
#pragma GCC diagnostic ignored "-Wrestrict"
#endif

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "parallax/base/image_header.hpp"
#include "parallax/geometry/se3.hpp"

namespace parallax::dds {
namespace {

// ---------------------------------------------------------------------------------------
// Shared helpers
// ---------------------------------------------------------------------------------------

/// Internal: thrown by the validators, caught by from_msg and turned into a rejection.
struct Rejected {
  std::string reason;
};
[[noreturn]] void reject(std::string reason) {
  throw Rejected{std::move(reason)};
}

/// Path of a field ("features[3].inverse_depth"), built on the stack and formatted only
/// when a sample is rejected (validation of 200 features must not allocate per field).
struct Where {
  const Where* parent = nullptr;
  const char* name = nullptr;  ///< member name, or nullptr for an index step
  long index = -1;
  Where child(const char* n) const { return {this, n, -1}; }
  Where at(long i) const { return {this, nullptr, i}; }
  std::string str() const {
    std::string s = parent ? parent->str() : std::string();
    if (name) {
      if (!s.empty()) s += '.';
      s += name;
    }
    if (index >= 0) s += "[" + std::to_string(index) + "]";
    return s;
  }
};
Where root(const char* name) {
  return {nullptr, name, -1};
}

/// The integer stored in a wire enum. A remote (or buggy) writer can put any 32-bit value
/// there; loading it as the C enum type would be undefined behaviour in C++ for values
/// outside the enumerators' range, so it is read as its bytes.
template <class E>
std::int32_t raw_enum(const E& e) {
  static_assert(std::is_enum_v<E> && sizeof(E) == sizeof(std::int32_t));
  std::int32_t v;
  std::memcpy(&v, &e, sizeof v);
  return v;
}

template <class Seq>
auto* alloc_seq(Seq& seq, std::size_t n) {
  using Elem = std::remove_pointer_t<decltype(seq._buffer)>;
  if (n > std::numeric_limits<uint32_t>::max()) throw std::invalid_argument("sequence too long for DDS");
  seq._maximum = seq._length = static_cast<uint32_t>(n);
  seq._release = true;
  seq._buffer = n ? static_cast<Elem*>(dds_alloc(n * sizeof(Elem))) : nullptr;
  if (n && !seq._buffer) throw std::bad_alloc();
  if (n) std::memset(static_cast<void*>(seq._buffer), 0, n * sizeof(Elem));
  return seq._buffer;
}

template <class Seq>
void check_seq(const Seq& seq, const Where& field) {
  if (seq._length > seq._maximum)
    reject(field.str() + ": length " + std::to_string(seq._length) + " exceeds maximum " +
           std::to_string(seq._maximum));
  if (seq._length > 0 && seq._buffer == nullptr)
    reject(field.str() + ": length " + std::to_string(seq._length) + " but no buffer");
}

/// check_seq, and at most `limit` elements (the wire limits of convert.hpp).
template <class Seq>
void check_seq(const Seq& seq, const Where& field, std::size_t limit) {
  check_seq(seq, field);
  if (seq._length > limit)
    reject(field.str() + ": " + std::to_string(seq._length) + " elements, over the limit of " + std::to_string(limit));
}

void check_finite(const double* a, int n, const Where& field) {
  for (int i = 0; i < n; ++i)
    if (!std::isfinite(a[i]))
      reject(field.str() + "[" + std::to_string(i) + "] is not finite (" + std::to_string(a[i]) + ")");
}

void check_finite(double v, const Where& field) {
  if (!std::isfinite(v)) reject(field.str() + " is not finite (" + std::to_string(v) + ")");
}

template <int N>
void put(const Eigen::Matrix<double, N, N>& m, double* a) {
  for (int r = 0; r < N; ++r)
    for (int c = 0; c < N; ++c) a[r * N + c] = m(r, c);
}
template <int N>
Eigen::Matrix<double, N, N> get_mat(const double* a) {
  Eigen::Matrix<double, N, N> m;
  for (int r = 0; r < N; ++r)
    for (int c = 0; c < N; ++c) m(r, c) = a[r * N + c];
  return m;
}
template <int N>
void put_vec(const Eigen::Matrix<double, N, 1>& v, double* a) {
  for (int i = 0; i < N; ++i) a[i] = v[i];
}
template <int N>
Eigen::Matrix<double, N, 1> get_vec(const double* a) {
  Eigen::Matrix<double, N, 1> v;
  for (int i = 0; i < N; ++i) v[i] = a[i];
  return v;
}

/// Finite, symmetric, non-negative diagonal, |P_ij| ≤ sqrt(P_ii P_jj): necessary PSD
/// conditions, allocation-free.
template <int N>
void check_covariance_cheap(const double* a, const Where& field) {
  check_finite(a, N * N, field);
  const auto P = get_mat<N>(a);
  const double scale = std::max(1.0, P.cwiseAbs().maxCoeff());
  constexpr double tol = 1e-9;
  for (int r = 0; r < N; ++r) {
    if (P(r, r) < -tol * scale)
      reject(field.str() + ": negative variance at (" + std::to_string(r) + "," + std::to_string(r) + ")");
    for (int c = r + 1; c < N; ++c) {
      if (std::abs(P(r, c) - P(c, r)) > tol * scale)
        reject(field.str() + ": not symmetric at (" + std::to_string(r) + "," + std::to_string(c) + ")");
      if (std::abs(P(r, c)) > std::sqrt(std::max(0.0, P(r, r)) * std::max(0.0, P(c, c))) * (1 + 1e-9) + tol * scale)
        reject(field.str() + ": not positive semi-definite (|P(" + std::to_string(r) + "," + std::to_string(c) +
               ")| > sqrt(P_ii P_jj))");
    }
  }
}

// ---- intrinsics ----
parallax_DistortionModel to_wire(geometry::DistortionModel m) {
  switch (m) {
    case geometry::DistortionModel::kNone: return parallax_DISTORTION_NONE;
    case geometry::DistortionModel::kRadTan: return parallax_DISTORTION_RADTAN;
    case geometry::DistortionModel::kCiveraRadial: return parallax_DISTORTION_CIVERA_RADIAL;
  }
  throw std::invalid_argument("unknown distortion model");
}

void put_intrinsics(const geometry::CameraIntrinsics& k, parallax_CameraIntrinsics& m) {
  m.width = k.width;
  m.height = k.height;
  m.fx = k.fx;
  m.fy = k.fy;
  m.cx = k.cx;
  m.cy = k.cy;
  m.model = to_wire(k.model);
  for (int i = 0; i < 5; ++i) m.distortion[i] = k.distortion[static_cast<std::size_t>(i)];
}

geometry::CameraIntrinsics get_intrinsics(const parallax_CameraIntrinsics& m, const Where& field) {
  geometry::CameraIntrinsics k;
  switch (raw_enum(m.model)) {
    case parallax_DISTORTION_NONE: k.model = geometry::DistortionModel::kNone; break;
    case parallax_DISTORTION_RADTAN: k.model = geometry::DistortionModel::kRadTan; break;
    case parallax_DISTORTION_CIVERA_RADIAL: k.model = geometry::DistortionModel::kCiveraRadial; break;
    default: reject(field.str() + ".model: invalid distortion model " + std::to_string(raw_enum(m.model)));
  }
  if (m.width > kMaxImageSide || m.height > kMaxImageSide)
    reject(field.str() + ": image size " + std::to_string(m.width) + "x" + std::to_string(m.height) +
           " over the limit of " + std::to_string(kMaxImageSide) + " px a side");
  k.width = m.width;
  k.height = m.height;
  k.fx = m.fx;
  k.fy = m.fy;
  k.cx = m.cx;
  k.cy = m.cy;
  for (int i = 0; i < 5; ++i) k.distortion[static_cast<std::size_t>(i)] = m.distortion[i];
  if (const std::string err = k.validate(); !err.empty()) reject(field.str() + ": " + err);
  return k;
}

// ---- pose ----
void put_pose(const PoseWithCovariance& p, parallax_PoseWithCovariance& m) {
  put_vec<3>(p.T_w_c.translation(), m.position);
  const Quat& q = p.T_w_c.quaternion();
  m.orientation[0] = q.w();
  m.orientation[1] = q.x();
  m.orientation[2] = q.y();
  m.orientation[3] = q.z();
  put<6>(p.cov, m.cov);
}

PoseWithCovariance get_pose(const parallax_PoseWithCovariance& m, const Where& field) {
  check_finite(m.position, 3, field.child("position"));
  check_finite(m.orientation, 4, field.child("orientation"));
  check_finite(m.cov, 36, field.child("cov"));
  const Quat q(m.orientation[0], m.orientation[1], m.orientation[2], m.orientation[3]);
  if (std::abs(q.norm() - 1.0) > kUnitQuaternionTol)
    reject(field.str() + ".orientation: not a unit quaternion (|q| = " + std::to_string(q.norm()) + ")");
  PoseWithCovariance p;
  p.T_w_c = geometry::SE3::from_unit_quaternion(q, get_vec<3>(m.position));  // |q| checked above
  p.cov = get_mat<6>(m.cov);
  if (!geometry::is_valid_covariance(p.cov))
    reject(field.str() + ".cov: not a symmetric positive semi-definite 6x6 matrix");
  return p;
}

// ---- images ----
void put_image(const cv::Mat& img, const ImageOptions& opt, parallax_Image& m) {
  if (img.empty()) {
    m.width = m.height = 0;
    m.encoding = parallax_ENCODING_RAW;
    alloc_seq(m.data, 0);
    return;
  }
  if (img.type() != CV_8UC1)
    throw std::invalid_argument("image must be CV_8UC1, got type " + std::to_string(img.type()));
  m.width = img.cols;
  m.height = img.rows;
  switch (opt.encoding) {
    case ImageEncoding::kRaw: {
      m.encoding = parallax_ENCODING_RAW;
      auto* dst = alloc_seq(m.data, img.total());
      const auto row = static_cast<std::size_t>(img.cols);
      for (int r = 0; r < img.rows; ++r) std::memcpy(dst + static_cast<std::size_t>(r) * row, img.ptr(r), row);
      return;
    }
    case ImageEncoding::kPng:
    case ImageEncoding::kJpeg: {
      const bool png = opt.encoding == ImageEncoding::kPng;
      m.encoding = png ? parallax_ENCODING_PNG : parallax_ENCODING_JPEG;
      std::vector<uchar> buf;
      const std::vector<int> params = png ? std::vector<int>{cv::IMWRITE_PNG_COMPRESSION, opt.png_compression}
                                          : std::vector<int>{cv::IMWRITE_JPEG_QUALITY, opt.jpeg_quality};
      if (!cv::imencode(png ? ".png" : ".jpg", img, buf, params))
        throw std::invalid_argument(std::string("cv::imencode failed for ") + (png ? "PNG" : "JPEG"));
      auto* dst = alloc_seq(m.data, buf.size());
      if (!buf.empty()) std::memcpy(dst, buf.data(), buf.size());
      return;
    }
  }
  throw std::invalid_argument("unknown image encoding");
}

/// `required_w/h`: the size the image must have (the camera's), or -1 to only check it.
cv::Mat get_image(const parallax_Image& m, bool required, int cam_w, int cam_h, const Where& field) {
  check_seq(m.data, field.child("data"), kMaxImageBytes);
  if (m.width == 0 && m.height == 0 && m.data._length == 0) {
    if (required) reject(field.str() + ": missing (0x0, no data)");
    return {};
  }
  if (m.width != cam_w || m.height != cam_h)
    reject(field.str() + ": size " + std::to_string(m.width) + "x" + std::to_string(m.height) +
           " differs from the camera's " + std::to_string(cam_w) + "x" + std::to_string(cam_h));
  const std::size_t expected = static_cast<std::size_t>(m.width) * static_cast<std::size_t>(m.height);
  switch (raw_enum(m.encoding)) {
    case parallax_ENCODING_RAW: {
      if (m.data._length != expected)
        reject(field.str() + ".data: " + std::to_string(m.data._length) + " bytes for a RAW " +
               std::to_string(m.width) + "x" + std::to_string(m.height) + " image (expected " +
               std::to_string(expected) + ")");
      cv::Mat img(m.height, m.width, CV_8UC1);
      std::memcpy(img.data, m.data._buffer, expected);
      return img;
    }
    case parallax_ENCODING_PNG:
    case parallax_ENCODING_JPEG: {
      const char* name = raw_enum(m.encoding) == parallax_ENCODING_PNG ? "PNG" : "JPEG";
      if (m.data._length == 0) reject(field.str() + ".data: empty " + std::string(name));
      // The header's size first: a small file can declare (and decode to) a huge image.
      const auto declared = raw_enum(m.encoding) == parallax_ENCODING_PNG ? png_size(m.data._buffer, m.data._length)
                                                                          : jpeg_size(m.data._buffer, m.data._length);
      if (!declared) reject(field.str() + ".data: not a " + std::string(name) + " (no image header)");
      if (declared->width != m.width || declared->height != m.height)
        reject(field.str() + ".data: " + name + " header declares " + std::to_string(declared->width) + "x" +
               std::to_string(declared->height) + ", the image says " + std::to_string(m.width) + "x" +
               std::to_string(m.height));
      cv::Mat img;
      try {
        const cv::Mat buf(1, static_cast<int>(m.data._length), CV_8UC1, const_cast<uint8_t*>(m.data._buffer));
        img = cv::imdecode(buf, cv::IMREAD_UNCHANGED);
      } catch (const cv::Exception& e) {
        reject(field.str() + ".data: " + name + " does not decode (" + e.what() + ")");
      }
      if (img.empty()) reject(field.str() + ".data: " + name + " does not decode");
      if (img.type() != CV_8UC1)
        reject(field.str() + ".data: " + name + " decodes to type " + std::to_string(img.type()) +
               ", not 8-bit single channel");
      if (img.cols != m.width || img.rows != m.height)
        reject(field.str() + ".data: " + name + " decodes to " + std::to_string(img.cols) + "x" +
               std::to_string(img.rows) + ", header says " + std::to_string(m.width) + "x" + std::to_string(m.height));
      return img;
    }
    default: reject(field.str() + ".encoding: invalid image encoding " + std::to_string(raw_enum(m.encoding)));
  }
}

// ---- features ----
void put_feature(const KeyframeFeature& f, parallax_KeyframeFeature& m) {
  m.id = f.id;
  put_vec<2>(f.uv, m.uv);
  std::memcpy(m.descriptor, f.descriptor.data(), sizeof(m.descriptor));
  m.has_descriptor_half = f.has_descriptor_half;
  std::memcpy(m.descriptor_half, f.descriptor_half.data(), sizeof(m.descriptor_half));
  m.anchor = f.anchor;
  switch (f.parametrization) {
    case FeatureParametrization::kInverseDepth:
      m.state._d = parallax_PARAM_INVERSE_DEPTH;
      put_vec<6>(f.inverse_depth, m.state._u.inverse_depth.y);
      put<6>(f.inverse_depth_cov, m.state._u.inverse_depth.cov);
      return;
    case FeatureParametrization::kXyz:
      m.state._d = parallax_PARAM_XYZ;
      put_vec<3>(f.p_w, m.state._u.point.p_w);
      put<3>(f.p_w_cov, m.state._u.point.cov);
      return;
  }
  throw std::invalid_argument("unknown feature parametrization");
}

KeyframeFeature get_feature(const parallax_KeyframeFeature& m, const Where& field) {
  KeyframeFeature f;
  f.id = m.id;
  check_finite(m.uv, 2, field.child("uv"));
  f.uv = get_vec<2>(m.uv);
  std::memcpy(f.descriptor.data(), m.descriptor, sizeof(m.descriptor));
  f.has_descriptor_half = m.has_descriptor_half;
  std::memcpy(f.descriptor_half.data(), m.descriptor_half, sizeof(m.descriptor_half));
  f.anchor = m.anchor;
  switch (raw_enum(m.state._d)) {
    case parallax_PARAM_INVERSE_DEPTH:
      f.parametrization = FeatureParametrization::kInverseDepth;
      check_finite(m.state._u.inverse_depth.y, 6, field.child("inverse_depth"));
      check_covariance_cheap<6>(m.state._u.inverse_depth.cov, field.child("inverse_depth_cov"));
      f.inverse_depth = get_vec<6>(m.state._u.inverse_depth.y);
      f.inverse_depth_cov = get_mat<6>(m.state._u.inverse_depth.cov);
      break;
    case parallax_PARAM_XYZ:
      f.parametrization = FeatureParametrization::kXyz;
      check_finite(m.state._u.point.p_w, 3, field.child("p_w"));
      check_covariance_cheap<3>(m.state._u.point.cov, field.child("p_w_cov"));
      f.p_w = get_vec<3>(m.state._u.point.p_w);
      f.p_w_cov = get_mat<3>(m.state._u.point.cov);
      break;
    default: reject(field.str() + ".state: invalid parametrization " + std::to_string(raw_enum(m.state._d)));
  }
  return f;
}

// ---- feature appearance (patches, SIFT) ----
constexpr int kMaxPatchSide = 63;
constexpr std::size_t kSiftBytes = 128;

void put_bytes(const std::vector<std::uint8_t>& v, dds_sequence_octet& seq) {
  auto* b = alloc_seq(seq, v.size());
  if (!v.empty()) std::memcpy(b, v.data(), v.size());
}

std::vector<std::uint8_t> get_bytes(const dds_sequence_octet& seq, std::size_t allowed, const Where& field) {
  check_seq(seq, field);
  if (seq._length != 0 && seq._length != allowed)
    reject(field.str() + ": " + std::to_string(seq._length) + " bytes, expected 0 or " + std::to_string(allowed));
  return std::vector<std::uint8_t>(seq._buffer, seq._buffer + seq._length);
}

void put_appearance(const RobotKeyframe& kf, parallax_RobotKeyframe& m) {
  m.patch_side = kf.patch_side;
  m.sift_size = kf.sift_size;
  bool any = false;
  for (const auto& f : kf.features)
    any = any || !f.patch.empty() || !f.patch_half.empty() || !f.patch_quarter.empty() || !f.sift.empty();
  auto* a = alloc_seq(m.appearance, any ? kf.features.size() : 0);
  if (!any) return;
  for (std::size_t i = 0; i < kf.features.size(); ++i) {
    a[i].feature_id = kf.features[i].id;
    put_bytes(kf.features[i].patch, a[i].patch);
    put_bytes(kf.features[i].patch_half, a[i].patch_half);
    put_bytes(kf.features[i].patch_quarter, a[i].patch_quarter);
    put_bytes(kf.features[i].sift, a[i].sift);
  }
}

void get_appearance(const parallax_RobotKeyframe& m, RobotKeyframe& kf) {
  const Where app = root("appearance");
  check_seq(m.appearance, app);
  if (m.patch_side != 0 && (m.patch_side < 5 || m.patch_side > kMaxPatchSide || m.patch_side % 2 == 0))
    reject("patch_side: " + std::to_string(m.patch_side) + " is not 0 or an odd side in [5, " +
           std::to_string(kMaxPatchSide) + "]");
  check_finite(m.sift_size, root("sift_size"));
  if (m.sift_size < 0.0) reject("sift_size: negative (" + std::to_string(m.sift_size) + ")");
  kf.patch_side = m.patch_side;
  kf.sift_size = m.sift_size;
  if (m.appearance._length == 0) return;
  if (m.appearance._length != kf.features.size())
    reject(app.str() + ": " + std::to_string(m.appearance._length) + " entries for " +
           std::to_string(kf.features.size()) + " features (must be 0 or one per feature)");
  const std::size_t patch_bytes = static_cast<std::size_t>(m.patch_side) * static_cast<std::size_t>(m.patch_side);
  for (uint32_t i = 0; i < m.appearance._length; ++i) {
    const parallax_FeatureAppearance& a = m.appearance._buffer[i];
    const Where at = app.at(i);
    if (a.feature_id != kf.features[i].id)
      reject(at.str() + ".feature_id: " + std::to_string(a.feature_id) + " is not features[" + std::to_string(i) +
             "].id " + std::to_string(kf.features[i].id));
    kf.features[i].patch = get_bytes(a.patch, patch_bytes, at.child("patch"));
    kf.features[i].patch_half = get_bytes(a.patch_half, patch_bytes, at.child("patch_half"));
    kf.features[i].patch_quarter = get_bytes(a.patch_quarter, patch_bytes, at.child("patch_quarter"));
    kf.features[i].sift = get_bytes(a.sift, m.sift_size > 0.0 ? kSiftBytes : 0, at.child("sift"));
  }
}

// ---- landmark update ----
void put_view(const SecondView& v, parallax_SecondView& m) {
  m.agent_id = v.agent_id;
  m.seq = v.seq;
  m.stamp_ns = v.stamp;
  put_intrinsics(v.intrinsics, m.intrinsics);
  put_pose(v.pose, m.pose);
}

SecondView get_view(const parallax_SecondView& m, const Where& field) {
  SecondView v;
  v.agent_id = m.agent_id;
  v.seq = m.seq;
  v.stamp = m.stamp_ns;
  v.intrinsics = get_intrinsics(m.intrinsics, field.child("intrinsics"));
  v.pose = get_pose(m.pose, field.child("pose"));
  return v;
}

parallax_MatchStatus to_wire(MatchStatus s) {
  switch (s) {
    case MatchStatus::kInitialized: return parallax_MATCH_INITIALIZED;
    case MatchStatus::kOutsideCommonRegion: return parallax_MATCH_OUTSIDE_COMMON_REGION;
    case MatchStatus::kOutsideImage2: return parallax_MATCH_OUTSIDE_IMAGE2;
    case MatchStatus::kNoMatch: return parallax_MATCH_NO_MATCH;
    case MatchStatus::kAmbiguous: return parallax_MATCH_AMBIGUOUS;
    case MatchStatus::kLowParallax: return parallax_MATCH_LOW_PARALLAX;
    case MatchStatus::kBehindCamera: return parallax_MATCH_BEHIND_CAMERA;
    case MatchStatus::kInvalidFeature: return parallax_MATCH_INVALID_FEATURE;
    case MatchStatus::kAnchor: return parallax_MATCH_ANCHOR;
    case MatchStatus::kUnverified: return parallax_MATCH_UNVERIFIED;
  }
  throw std::invalid_argument("unknown match status");
}

void put_match(const LandmarkMatch& a, parallax_LandmarkMatch& m) {
  m.feature_id = a.feature_id;
  m.status = to_wire(a.status);
  m.view_index = a.view_index;
  put_vec<2>(a.uv_second, m.uv_second);
  put_vec<3>(a.p_w, m.p_w);
  put<3>(a.p_w_cov, m.p_w_cov);
  m.cost = a.cost;
  m.parallax_rad = a.parallax_rad;
}

LandmarkMatch get_match(const parallax_LandmarkMatch& m, std::size_t n_views, const Where& field) {
  LandmarkMatch a;
  a.feature_id = m.feature_id;
  // Wire enum values equal the domain's (static_asserts below).
  const std::int32_t status = raw_enum(m.status);
  if (status < 0 || status >= kMatchStatusCount)
    reject(field.str() + ".status: invalid match status " + std::to_string(status));
  a.status = static_cast<MatchStatus>(status);
  if (m.view_index < -1 || m.view_index >= static_cast<std::int64_t>(n_views))
    reject(field.str() + ".view_index: " + std::to_string(m.view_index) + " outside [-1, " + std::to_string(n_views) +
           ")");
  if (a.status == MatchStatus::kInitialized && m.view_index < 0)
    reject(field.str() + ": initialized without a second view (view_index -1)");
  a.view_index = m.view_index;
  check_finite(m.uv_second, 2, field.child("uv_second"));
  check_finite(m.p_w, 3, field.child("p_w"));
  check_covariance_cheap<3>(m.p_w_cov, field.child("p_w_cov"));
  check_finite(m.cost, field.child("cost"));
  check_finite(m.parallax_rad, field.child("parallax_rad"));
  a.uv_second = get_vec<2>(m.uv_second);
  a.p_w = get_vec<3>(m.p_w);
  a.p_w_cov = get_mat<3>(m.p_w_cov);
  a.cost = m.cost;
  a.parallax_rad = m.parallax_rad;
  return a;
}

static_assert(static_cast<int>(parallax_MATCH_INITIALIZED) == static_cast<int>(MatchStatus::kInitialized));
static_assert(static_cast<int>(parallax_MATCH_OUTSIDE_COMMON_REGION) ==
              static_cast<int>(MatchStatus::kOutsideCommonRegion));
static_assert(static_cast<int>(parallax_MATCH_OUTSIDE_IMAGE2) == static_cast<int>(MatchStatus::kOutsideImage2));
static_assert(static_cast<int>(parallax_MATCH_NO_MATCH) == static_cast<int>(MatchStatus::kNoMatch));
static_assert(static_cast<int>(parallax_MATCH_AMBIGUOUS) == static_cast<int>(MatchStatus::kAmbiguous));
static_assert(static_cast<int>(parallax_MATCH_LOW_PARALLAX) == static_cast<int>(MatchStatus::kLowParallax));
static_assert(static_cast<int>(parallax_MATCH_BEHIND_CAMERA) == static_cast<int>(MatchStatus::kBehindCamera));
static_assert(static_cast<int>(parallax_MATCH_INVALID_FEATURE) == static_cast<int>(MatchStatus::kInvalidFeature));
static_assert(static_cast<int>(parallax_MATCH_ANCHOR) == static_cast<int>(MatchStatus::kAnchor));
static_assert(static_cast<int>(parallax_MATCH_UNVERIFIED) == static_cast<int>(MatchStatus::kUnverified));
static_assert(kMatchStatusCount == 10);

/// Rejects the first element whose id repeats an earlier one (sort a copy: no set).
template <class Elem, class Id>
void check_unique_ids(const std::vector<Elem>& v, Id id, const char* seq, const char* member) {
  std::vector<FeatureId> ids;
  ids.reserve(v.size());
  for (const auto& e : v) ids.push_back(id(e));
  std::sort(ids.begin(), ids.end());
  const auto dup = std::adjacent_find(ids.begin(), ids.end());
  if (dup == ids.end()) return;
  std::size_t first = v.size(), second = v.size();
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (id(v[i]) != *dup) continue;
    if (first == v.size()) {
      first = i;
    } else {
      second = i;
      break;
    }
  }
  reject(std::string(seq) + "[" + std::to_string(second) + "]." + member + ": " + std::to_string(*dup) +
         " duplicated (first at [" + std::to_string(first) + "])");
}

template <class Fn>
auto decode(Fn&& fn) -> Decoded<decltype(fn())> {
  using T = decltype(fn());
  try {
    return Decoded<T>::accept(fn());
  } catch (const Rejected& r) {
    return Decoded<T>::reject(r.reason);
  }
}

}  // namespace

// ---------------------------------------------------------------------------------------
// RobotKeyframe
// ---------------------------------------------------------------------------------------
Owned<parallax_RobotKeyframe> to_msg(const RobotKeyframe& kf, const ImageOptions& image) {
  Owned<parallax_RobotKeyframe> out;
  auto& m = *out;
  m.robot_id = kf.robot_id;
  m.seq = kf.seq;
  m.stamp_ns = kf.stamp;
  put_intrinsics(kf.intrinsics, m.intrinsics);
  put_pose(kf.pose, m.pose);
  auto* f = alloc_seq(m.features, kf.features.size());
  for (std::size_t i = 0; i < kf.features.size(); ++i) put_feature(kf.features[i], f[i]);
  put_image(kf.image, image, m.image);
  put_appearance(kf, m);
  return out;
}

Decoded<RobotKeyframe> from_msg(const parallax_RobotKeyframe& m) {
  return decode([&] {
    RobotKeyframe kf;
    kf.robot_id = m.robot_id;
    kf.seq = m.seq;
    kf.stamp = m.stamp_ns;
    kf.intrinsics = get_intrinsics(m.intrinsics, root("intrinsics"));
    kf.pose = get_pose(m.pose, root("pose"));
    check_seq(m.features, root("features"), kMaxFeatures);
    kf.features.reserve(m.features._length);
    const Where features = root("features");
    for (uint32_t i = 0; i < m.features._length; ++i)
      kf.features.push_back(get_feature(m.features._buffer[i], features.at(i)));
    check_unique_ids(
        kf.features, [](const KeyframeFeature& f) { return f.id; }, "features", "id");
    kf.image = get_image(m.image, false, kf.intrinsics.width, kf.intrinsics.height, root("image"));
    get_appearance(m, kf);
    return kf;
  });
}

// ---------------------------------------------------------------------------------------
// HumanKeyframe
// ---------------------------------------------------------------------------------------
Owned<parallax_HumanKeyframe> to_msg(const HumanKeyframe& kf, const ImageOptions& image) {
  Owned<parallax_HumanKeyframe> out;
  auto& m = *out;
  m.human_id = kf.human_id;
  m.seq = kf.seq;
  m.stamp_ns = kf.stamp;
  put_intrinsics(kf.intrinsics, m.intrinsics);
  put_pose(kf.pose, m.pose);
  put_image(kf.image, image, m.image);
  return out;
}

Decoded<HumanKeyframe> from_msg(const parallax_HumanKeyframe& m) {
  return decode([&] {
    HumanKeyframe kf;
    kf.human_id = m.human_id;
    kf.seq = m.seq;
    kf.stamp = m.stamp_ns;
    kf.intrinsics = get_intrinsics(m.intrinsics, root("intrinsics"));
    kf.pose = get_pose(m.pose, root("pose"));
    kf.image = get_image(m.image, true, kf.intrinsics.width, kf.intrinsics.height, root("image"));
    return kf;
  });
}

// ---------------------------------------------------------------------------------------
// LandmarkUpdate
// ---------------------------------------------------------------------------------------
Owned<parallax_LandmarkUpdate> to_msg(const LandmarkUpdate& u) {
  Owned<parallax_LandmarkUpdate> out;
  auto& m = *out;
  m.robot_id = u.robot_id;
  m.keyframe_seq = u.keyframe_seq;
  m.stamp_ns = u.stamp;
  auto* v = alloc_seq(m.views, u.views.size());
  for (std::size_t i = 0; i < u.views.size(); ++i) put_view(u.views[i], v[i]);
  auto* a = alloc_seq(m.matches, u.matches.size());
  for (std::size_t i = 0; i < u.matches.size(); ++i) put_match(u.matches[i], a[i]);
  // All or none: a view without one reports its own pose.
  const bool any_reported =
      std::any_of(u.views.begin(), u.views.end(), [](const SecondView& sv) { return sv.reported.has_value(); });
  auto* rp = alloc_seq(m.reported_poses, any_reported ? u.views.size() : 0);
  if (any_reported) {
    for (std::size_t i = 0; i < u.views.size(); ++i) put_pose(u.views[i].reported.value_or(u.views[i].pose), rp[i]);
  }
  return out;
}

Decoded<LandmarkUpdate> from_msg(const parallax_LandmarkUpdate& m) {
  return decode([&] {
    LandmarkUpdate u;
    u.robot_id = m.robot_id;
    u.keyframe_seq = m.keyframe_seq;
    u.stamp = m.stamp_ns;
    check_seq(m.views, root("views"), kMaxViews);
    check_seq(m.matches, root("matches"), kMaxFeatures);
    u.views.reserve(m.views._length);
    const Where views = root("views");
    for (uint32_t i = 0; i < m.views._length; ++i) u.views.push_back(get_view(m.views._buffer[i], views.at(i)));
    // reported_poses: absent (an older writer) = reported as aligned, i.e. no `reported`.
    const Where reported = root("reported_poses");
    check_seq(m.reported_poses, reported, kMaxViews);
    if (m.reported_poses._length != 0 && m.reported_poses._length != m.views._length)
      reject(reported.str() + ": " + std::to_string(m.reported_poses._length) + " entries for " +
             std::to_string(m.views._length) + " views (must be 0 or one per view)");
    for (uint32_t i = 0; i < m.reported_poses._length; ++i)
      u.views[i].reported = get_pose(m.reported_poses._buffer[i], reported.at(i));
    u.matches.reserve(m.matches._length);
    const Where matches = root("matches");
    for (uint32_t i = 0; i < m.matches._length; ++i)
      u.matches.push_back(get_match(m.matches._buffer[i], u.views.size(), matches.at(i)));
    check_unique_ids(
        u.matches, [](const LandmarkMatch& a) { return a.feature_id; }, "matches", "feature_id");
    return u;
  });
}

// ---------------------------------------------------------------------------------------
// AgentStatus
// ---------------------------------------------------------------------------------------
Owned<parallax_AgentStatus> to_msg(const AgentStatus& s) {
  Owned<parallax_AgentStatus> out;
  auto& m = *out;
  m.agent_id = s.agent_id;
  switch (s.role) {
    case AgentRole::kRobot: m.role = parallax_ROLE_ROBOT; break;
    case AgentRole::kHuman: m.role = parallax_ROLE_HUMAN; break;
    case AgentRole::kInitializer: m.role = parallax_ROLE_INITIALIZER; break;
    default: throw std::invalid_argument("AgentStatus.role: unknown role");
  }
  m.seq = s.seq;
  m.stamp_ns = s.stamp;
  if (s.state.size() > static_cast<std::size_t>(parallax_STATE_CHARS))
    throw std::invalid_argument("AgentStatus.state: '" + s.state + "' longer than " +
                                std::to_string(parallax_STATE_CHARS) + " characters");
  std::memset(m.state, 0, sizeof(m.state));
  std::memcpy(m.state, s.state.data(), s.state.size());
  m.frames = s.frames;
  m.features = s.features;
  m.keyframes_sent = s.keyframes_sent;
  m.updates_applied = s.updates_applied;
  m.messages_rejected = s.messages_rejected;
  m.bytes_sent = s.bytes_sent;
  m.has_pose = s.pose.has_value();
  if (s.pose) put_pose(*s.pose, m.pose);
  m.has_true_pose = s.true_pose.has_value();
  if (s.true_pose) put_pose(PoseWithCovariance{*s.true_pose, Mat6::Zero()}, m.true_pose);
  if (s.camera) put_intrinsics(*s.camera, m.camera);
  if (!s.true_path.empty() && s.true_path.size() != s.path.size())
    throw std::invalid_argument("AgentStatus.true_path: " + std::to_string(s.true_path.size()) + " points for " +
                                std::to_string(s.path.size()) + " in path");
  auto put_path = [](const std::vector<Eigen::Vector3f>& path, auto& seq) {
    auto* dst = alloc_seq(seq, path.size());
    for (std::size_t i = 0; i < path.size(); ++i)
      for (int k = 0; k < 3; ++k) dst[i].p[k] = path[i][k];
  };
  put_path(s.path, m.path);
  put_path(s.true_path, m.true_path);
  auto* lm = alloc_seq(m.landmarks, s.landmarks.size());
  for (std::size_t i = 0; i < s.landmarks.size(); ++i) {
    lm[i].id = s.landmarks[i].id;
    for (int k = 0; k < 3; ++k) lm[i].p_w[k] = s.landmarks[i].p_w[k];
    lm[i].cooperative = s.landmarks[i].cooperative;
  }
  return out;
}

Decoded<AgentStatus> from_msg(const parallax_AgentStatus& m) {
  return decode([&] {
    AgentStatus s;
    s.agent_id = m.agent_id;
    switch (raw_enum(m.role)) {
      case parallax_ROLE_ROBOT: s.role = AgentRole::kRobot; break;
      case parallax_ROLE_HUMAN: s.role = AgentRole::kHuman; break;
      case parallax_ROLE_INITIALIZER: s.role = AgentRole::kInitializer; break;
      default: reject("role: invalid agent role " + std::to_string(raw_enum(m.role)));
    }
    s.seq = m.seq;
    s.stamp = m.stamp_ns;
    const void* nul = std::memchr(m.state, '\0', sizeof(m.state));
    if (!nul) reject("state: not NUL-terminated within " + std::to_string(sizeof(m.state)) + " bytes");
    s.state.assign(m.state, static_cast<const char*>(nul));
    s.frames = m.frames;
    s.features = m.features;
    s.keyframes_sent = m.keyframes_sent;
    s.updates_applied = m.updates_applied;
    s.messages_rejected = m.messages_rejected;
    s.bytes_sent = m.bytes_sent;
    if (m.has_pose) s.pose = get_pose(m.pose, root("pose"));
    if (m.has_true_pose) s.true_pose = get_pose(m.true_pose, root("true_pose")).T_w_c;
    if (m.camera.width != 0 || m.camera.height != 0) s.camera = get_intrinsics(m.camera, root("camera"));
    auto get_path = [](const auto& seq, const Where& field) {
      check_seq(seq, field, kMaxPathPoints);
      std::vector<Eigen::Vector3f> path;
      path.reserve(seq._length);
      for (uint32_t i = 0; i < seq._length; ++i) {
        const float* p = seq._buffer[i].p;
        for (int k = 0; k < 3; ++k)
          if (!std::isfinite(p[k]))
            reject(field.at(i).str() + ".p[" + std::to_string(k) + "] is not finite (" + std::to_string(p[k]) + ")");
        path.emplace_back(p[0], p[1], p[2]);
      }
      return path;
    };
    s.path = get_path(m.path, root("path"));
    s.true_path = get_path(m.true_path, root("true_path"));
    if (!s.true_path.empty() && s.true_path.size() != s.path.size())
      reject("true_path: " + std::to_string(s.true_path.size()) + " points for " + std::to_string(s.path.size()) +
             " in path (expected 0 or as many)");
    const Where landmarks = root("landmarks");
    check_seq(m.landmarks, landmarks, kMaxFeatures);
    s.landmarks.reserve(m.landmarks._length);
    std::vector<FeatureId> ids;
    ids.reserve(m.landmarks._length);
    for (uint32_t i = 0; i < m.landmarks._length; ++i) {
      const parallax_LandmarkSummary& l = m.landmarks._buffer[i];
      for (int k = 0; k < 3; ++k)
        if (!std::isfinite(l.p_w[k]))
          reject(landmarks.at(i).str() + ".p_w[" + std::to_string(k) + "] is not finite (" + std::to_string(l.p_w[k]) +
                 ")");
      s.landmarks.push_back(LandmarkSummary{l.id, Eigen::Vector3f(l.p_w[0], l.p_w[1], l.p_w[2]), l.cooperative});
      ids.push_back(l.id);
    }
    std::sort(ids.begin(), ids.end());
    if (const auto dup = std::adjacent_find(ids.begin(), ids.end()); dup != ids.end())
      reject("landmarks: duplicated id " + std::to_string(*dup));
    return s;
  });
}

}  // namespace parallax::dds
