#include "parallax/ekf/options.hpp"

#include <cmath>
#include <sstream>

namespace parallax::ekf {

namespace {
template <typename T>
std::string bad(const char* field, const char* rule, T v) {
  std::ostringstream os;
  os << "ekf." << field << ": " << rule << " (got " << v << ")";
  return os.str();
}
}  // namespace

std::string EkfOptions::validate() const {
  auto pos = [](double v) { return std::isfinite(v) && v > 0; };
  auto nonneg = [](double v) { return std::isfinite(v) && v >= 0; };
  if (!nonneg(sigma_a_per_frame)) return bad("sigma_a_per_frame", "must be finite and >= 0", sigma_a_per_frame);
  if (!nonneg(sigma_alpha_per_frame))
    return bad("sigma_alpha_per_frame", "must be finite and >= 0", sigma_alpha_per_frame);
  if (!pos(frame_rate_hz)) return bad("frame_rate_hz", "must be > 0", frame_rate_hz);
  if (!nonneg(init_sigma_v)) return bad("init_sigma_v", "must be >= 0", init_sigma_v);
  if (!nonneg(init_sigma_w)) return bad("init_sigma_w", "must be >= 0", init_sigma_w);
  if (!pos(pixel_sigma)) return bad("pixel_sigma", "must be > 0", pixel_sigma);
  if (patch_size < 5 || patch_size % 2 == 0) return bad("patch_size", "must be odd and >= 5", patch_size);
  if (!(ncc_threshold > -1 && ncc_threshold <= 1)) return bad("ncc_threshold", "must be in (-1, 1]", ncc_threshold);
  if (!pos(search_chi2)) return bad("search_chi2", "must be > 0", search_chi2);
  if (max_search_half_extent < 1) return bad("max_search_half_extent", "must be >= 1", max_search_half_extent);
  if (!(ransac_p > 0 && ransac_p < 1)) return bad("ransac_p", "must be in (0, 1)", ransac_p);
  if (!pos(ransac_threshold_px)) return bad("ransac_threshold_px", "must be > 0", ransac_threshold_px);
  if (ransac_max_hypotheses < 1) return bad("ransac_max_hypotheses", "must be >= 1", ransac_max_hypotheses);
  if (!pos(rescue_chi2)) return bad("rescue_chi2", "must be > 0", rescue_chi2);
  if (min_features_in_view < 0) return bad("min_features_in_view", "must be >= 0", min_features_in_view);
  if (max_features_in_state < 0) return bad("max_features_in_state", "must be >= 0", max_features_in_state);
  if (max_new_per_frame < 0) return bad("max_new_per_frame", "must be >= 0", max_new_per_frame);
  if (delete_min_predicted < 0) return bad("delete_min_predicted", "must be >= 0", delete_min_predicted);
  if (!(delete_min_ratio >= 0 && delete_min_ratio <= 1))
    return bad("delete_min_ratio", "must be in [0, 1]", delete_min_ratio);
  if (!(corner_quality > 0 && corner_quality < 1)) return bad("corner_quality", "must be in (0, 1)", corner_quality);
  if (!nonneg(min_corner_eigen)) return bad("min_corner_eigen", "must be >= 0", min_corner_eigen);
  if (corner_grid < 1) return bad("corner_grid", "must be >= 1", corner_grid);
  if (!nonneg(corner_min_distance)) return bad("corner_min_distance", "must be >= 0", corner_min_distance);
  if (image_border < 0) return bad("image_border", "must be >= 0", image_border);
  if (!pos(init_rho)) return bad("init_rho", "must be > 0", init_rho);
  if (!pos(init_sigma_rho)) return bad("init_sigma_rho", "must be > 0", init_sigma_rho);
  if (!pos(linearity_threshold)) return bad("linearity_threshold", "must be > 0", linearity_threshold);
  if (!pos(known_point_sigma)) return bad("known_point_sigma", "must be > 0", known_point_sigma);
  if (!pos(converged_sigma_ratio)) return bad("converged_sigma_ratio", "must be > 0", converged_sigma_ratio);
  if (!nonneg(keyframe_sigma_ratio)) return bad("keyframe_sigma_ratio", "must be >= 0", keyframe_sigma_ratio);
  if (coop_iterations < 1) return bad("coop_iterations", "must be >= 1", coop_iterations);
  if (!pos(coop_gate_chi2)) return bad("coop_gate_chi2", "must be > 0", coop_gate_chi2);
  if (coop_probation_frames < 0) return bad("coop_probation_frames", "must be >= 0", coop_probation_frames);
  if (coop_probation_misses < 1) return bad("coop_probation_misses", "must be >= 1", coop_probation_misses);
  if (coop_max_reverts < 0) return bad("coop_max_reverts", "must be >= 0", coop_max_reverts);
  if (!pos(coop_probation_chi2)) return bad("coop_probation_chi2", "must be > 0", coop_probation_chi2);
  if (!pos(coop_probation_teeth)) return bad("coop_probation_teeth", "must be > 0", coop_probation_teeth);
  if (!(coop_min_gain >= 0) || !std::isfinite(coop_min_gain))
    return bad("coop_min_gain", "must be >= 0", coop_min_gain);
  return "";
}

}  // namespace parallax::ekf
