#pragma once
/// The starting target's points a filter can use: a known target (e.g. a marker's corners)
/// projected into the first image, for MonoSlam's constructor. The one place that decides
/// which target points are seen (the robot agent and `parallax slam` both call it).
#include <vector>

#include "parallax/ekf/options.hpp"
#include "parallax/geometry/camera.hpp"
#include "parallax/geometry/se3.hpp"
#include "parallax/slam/mono_slam.hpp"

namespace parallax::slam {

/// The points of `points_w` in front of the camera at T_w_c whose pixel lies at least
/// options.patch_size pixels inside the image, with that pixel, in the order given.
/// Why patch_size: MonoSlam takes, around each known point, its patch_size patch and the
/// (2·patch_size + 1) source patch it warps the prediction from; nearer to the edge the
/// source is missing (the point is then tracked unwarped) or the patch itself (the point is
/// dropped with a warning), so such a point is not a full member of the target.
std::vector<KnownPoint> known_points_in_view(const geometry::Camera& camera, const geometry::SE3& T_w_c,
                                             const std::vector<Vec3>& points_w, const EkfOptions& options);

}  // namespace parallax::slam
