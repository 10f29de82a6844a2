#pragma once
/// A camera's pose from fiducial markers with known world poses (the seed's human camera knew
/// its pose from an AR marker).
///
/// Markers are ArUco DICT_4X4_50 squares. A marker's frame (OpenCV's convention): origin at
/// the centre of the black square, x to the right, y up, z out of the marker towards a viewer;
/// its corners, in ArUco order (top-left, top-right, bottom-right, bottom-left), are
/// (∓s/2, ±s/2, 0) with s the side of the black square (`size`).
///
/// The pose: a first guess from the marker seen largest (cv::solvePnP, SOLVEPNP_IPPE_SQUARE, on
/// undistorted normalised corners), then Gauss–Newton over every corner of every known marker
/// seen, in pixels, through the camera's own projection (its distortion model). The 6×6
/// covariance over [δp; δθ] (the pose-error convention of geometry/se3.hpp) is the corner
/// noise propagated through that least-squares problem: Σ = σ² (Σᵢ Jᵢᵀ Jᵢ)⁻¹, Jᵢ = ∂uvᵢ/∂pose.
#include <array>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "parallax/geometry/camera.hpp"
#include "parallax/geometry/se3.hpp"

namespace parallax::vision {

struct MapMarker {
  int id = 0;           ///< DICT_4X4_50 id, 0..49
  double size = 0.0;    ///< side of the black square (m)
  geometry::SE3 T_w_m;  ///< the marker's frame in the world
};

struct MarkerMap {
  std::vector<MapMarker> markers;
  const MapMarker* find(int id) const;
  /// Empty when valid, else one sentence naming the marker: ids unique and in 0..49, sizes
  /// positive and finite, poses finite.
  std::string validate() const;
};

/// The 4 corners of a marker's black square in the world, in ArUco order.
std::array<Vec3, 4> marker_corners_w(const MapMarker& m);

struct MarkerDetection {
  int id = 0;
  std::array<Vec2, 4> corners;  ///< pixels, ArUco order
};

/// Every DICT_4X4_50 marker in a gray image (cv::aruco::detectMarkers, sub-pixel corners).
std::vector<MarkerDetection> detect_markers(const cv::Mat& gray);

struct MarkerPoseOptions {
  double corner_sigma_px = 0.5;  ///< σ of one corner coordinate (px)
  double max_rms_px = 3.0;       ///< a solution whose corner residual RMS exceeds this is refused
  double min_side_px = 12.0;     ///< markers seen smaller than this (shortest side) are ignored
  int iterations = 10;           ///< Gauss–Newton iterations
};

struct MarkerPose {
  geometry::SE3 T_w_c;
  Mat6 cov = Mat6::Zero();  ///< over [δp; δθ]
  int markers = 0;          ///< known markers used
  double rms_px = 0.0;      ///< corner residual RMS at the solution
};

/// The camera pose from the detections of known markers; nullopt when no known marker is
/// usable or the solution is refused (residual, conditioning).
std::optional<MarkerPose> pose_from_markers(const std::vector<MarkerDetection>& detections,
                                            const geometry::Camera& camera, const MarkerMap& map,
                                            const MarkerPoseOptions& options = {});

}  // namespace parallax::vision
