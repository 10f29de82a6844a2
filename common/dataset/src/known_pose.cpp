#include "parallax/dataset/known_pose.hpp"

namespace parallax::dataset {

KnownPoseLookup::KnownPoseLookup(const config::KnownPoseSpec& spec) : spec_(spec) {
  if (spec_.source == config::KnownPoseSpec::Source::kGroundtruth) trajectory_ = Trajectory::load(spec_.groundtruth);
}

std::optional<PoseWithCovariance> KnownPoseLookup::at(TimestampNs t) const {
  PoseWithCovariance out;
  out.cov = spec_.cov;
  if (spec_.source == config::KnownPoseSpec::Source::kFixed) {
    out.T_w_c = spec_.T_w_c;
    return out;
  }
  const auto T = trajectory_.lookup(t, {spec_.max_time_offset_s, spec_.max_gap_s});
  if (!T) return std::nullopt;
  out.T_w_c = *T;
  return out;
}

}  // namespace parallax::dataset
