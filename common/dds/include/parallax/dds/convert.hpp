#pragma once
/// The one place where wire types (idl/parallax.idl) and domain types
/// (parallax/types/keyframe.hpp) meet.
///
/// to_msg(domain) builds a wire sample that owns its buffers. It throws
/// std::invalid_argument for a domain value that cannot be put on the wire (image not
/// CV_8UC1, status text longer than STATE_CHARS, image encoder failure).
///
/// from_msg(wire) validates everything a remote process could get wrong and returns either
/// the domain value or the reason for rejecting the sample (naming the field and index):
///  * sequences: _length > _maximum, or a null buffer with _length > 0;
///  * enums out of range (role, distortion model, parametrization, encoding, match status);
///  * NaN/Inf anywhere in poses, covariances, pixels, feature states, points, costs;
///  * a non-unit pose quaternion (| |q| − 1 | > kUnitQuaternionTol);
///  * a pose covariance that is not symmetric positive semi-definite; feature/point
///    covariances that are not symmetric with a non-negative diagonal and
///    |P_ij| ≤ sqrt(P_ii P_jj) (necessary PSD conditions, cheap enough for 200 features);
///  * invalid intrinsics (CameraIntrinsics::validate());
///  * images: size ≠ the intrinsics' width × height, RAW bytes ≠ width × height, PNG/JPEG
///    that does not decode to an 8-bit single-channel image of the declared size;
///  * AgentStatus (viewer members): a true path that is neither empty nor as long as the path;
///    NaN/Inf in a path point or landmark; duplicated landmark ids; a camera with only one
///    of width and height 0;
///  * anything over the limits below (kMaxImageSide, kMaxImageBytes, kMaxFeatures (also the
///    landmarks of an AgentStatus), kMaxViews, kMaxPathPoints),
///    an encoded image's header checked before it is decoded;
///  * duplicated feature ids; a landmark match whose view_index is outside [-1, views) or
///    that is initialized without a view.
/// Round trip: from_msg(to_msg(x)) == x bit for bit for every field (RAW and PNG images
/// too; JPEG is lossy). Only the active state of a feature's parametrization is sent, so
/// the inactive one comes back zero.
#include <cstddef>
#include <optional>
#include <string>
#include <utility>

#include "parallax/dds/wire.hpp"
#include "parallax/types/keyframe.hpp"

namespace parallax::dds {

inline constexpr double kUnitQuaternionTol = 1e-6;

/// Bounds on what one sample from a remote process can make a receiver allocate
/// (docs/formats.md, "Limits"); a sample over one is rejected with the limit in the reason.
inline constexpr int kMaxImageSide = 4096;                ///< intrinsics width and height, px
inline constexpr std::size_t kMaxImageBytes = 32u << 20;  ///< an image's data, encoded or RAW
inline constexpr std::size_t kMaxFeatures = 4096;         ///< per keyframe, matches per update
inline constexpr std::size_t kMaxViews = 64;              ///< second views per landmark update
inline constexpr std::size_t kMaxPathPoints = 4096;       ///< AgentStatus path and true_path

/// A decoded domain value, or the reason the wire sample was rejected.
template <class T>
class Decoded {
 public:
  static Decoded accept(T v) {
    Decoded d;
    d.value_.emplace(std::move(v));
    return d;
  }
  static Decoded reject(std::string reason) {
    Decoded d;
    d.reason_ = std::move(reason);
    return d;
  }
  bool ok() const { return value_.has_value(); }
  explicit operator bool() const { return ok(); }
  T& value() { return *value_; }
  const T& value() const { return *value_; }
  /// Empty when ok().
  const std::string& reason() const { return reason_; }

 private:
  std::optional<T> value_;
  std::string reason_;
};

struct ImageOptions {
  ImageEncoding encoding = ImageEncoding::kRaw;
  int jpeg_quality = 90;    ///< 0..100
  int png_compression = 1;  ///< 0..9 (1: fast, still lossless)
};

Owned<parallax_RobotKeyframe> to_msg(const RobotKeyframe& kf, const ImageOptions& image = {});
Owned<parallax_HumanKeyframe> to_msg(const HumanKeyframe& kf, const ImageOptions& image = {});
Owned<parallax_LandmarkUpdate> to_msg(const LandmarkUpdate& update);
Owned<parallax_AgentStatus> to_msg(const AgentStatus& status);

Decoded<RobotKeyframe> from_msg(const parallax_RobotKeyframe& msg);
Decoded<HumanKeyframe> from_msg(const parallax_HumanKeyframe& msg);
Decoded<LandmarkUpdate> from_msg(const parallax_LandmarkUpdate& msg);
Decoded<AgentStatus> from_msg(const parallax_AgentStatus& msg);

}  // namespace parallax::dds
