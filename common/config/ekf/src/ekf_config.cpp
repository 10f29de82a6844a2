#include "parallax/config/ekf_config.hpp"

#include "parallax/config/ekf_config_proto.hpp"
#include "parallax/config/text_proto.hpp"
#include "parallax/config/validate.hpp"

namespace parallax::config {

ekf::EkfOptions ekf_options_from_proto(const proto::EkfConfig& c, const std::string& file) {
  ekf::EkfOptions o;
  o.sigma_a_per_frame = c.sigma_a_per_frame();
  o.sigma_alpha_per_frame = c.sigma_alpha_per_frame();
  o.frame_rate_hz = c.frame_rate_hz();
  o.init_sigma_v = c.init_sigma_v();
  o.init_sigma_w = c.init_sigma_w();
  o.pixel_sigma = c.pixel_sigma();
  o.patch_size = c.patch_size();
  o.ncc_threshold = c.ncc_threshold();
  o.search_chi2 = c.search_chi2();
  o.max_search_half_extent = c.max_search_half_extent();
  o.warp_patches = c.warp_patches();
  o.ransac_p = c.ransac_p();
  o.ransac_threshold_px = c.ransac_threshold_px();
  o.ransac_max_hypotheses = c.ransac_max_hypotheses();
  o.rescue_chi2 = c.rescue_chi2();
  o.seed = c.seed();
  o.min_features_in_view = c.min_features_in_view();
  o.max_new_per_frame = c.max_new_per_frame();
  o.max_features_in_state = c.max_features_in_state();
  o.delete_min_predicted = c.delete_min_predicted();
  o.delete_min_ratio = c.delete_min_ratio();
  o.corner_quality = c.corner_quality();
  o.min_corner_eigen = c.min_corner_eigen();
  o.corner_grid = c.corner_grid();
  o.corner_min_distance = c.corner_min_distance();
  o.image_border = c.image_border();
  o.init_rho = c.init_rho();
  o.init_sigma_rho = c.init_sigma_rho();
  o.linearity_threshold = c.linearity_threshold();
  o.known_point_sigma = c.known_point_sigma();
  o.converged_sigma_ratio = c.converged_sigma_ratio();
  o.keyframe_sigma_ratio = c.keyframe_sigma_ratio();
  o.coop_iterations = c.coop_iterations();
  o.coop_gate_chi2 = c.coop_gate_chi2();
  o.coop_probation_frames = c.coop_probation_frames();
  o.coop_probation_misses = c.coop_probation_misses();
  o.coop_probation_chi2 = c.coop_probation_chi2();
  o.coop_probation_teeth = c.coop_probation_teeth();
  o.coop_min_gain = c.coop_min_gain();
  o.coop_max_reverts = c.coop_max_reverts();
  // EkfOptions::validate() names the field as "ekf.<field>: <rule> (got v)".
  if (const std::string err = o.validate(); !err.empty()) {
    const auto colon = err.find(": ");
    const std::string field = err.substr(4, colon - 4);  // strip "ekf."
    field_error(file, field, err.substr(colon + 2));
  }
  return o;
}

ekf::EkfOptions load_ekf_config(const std::string& path) {
  proto::EkfConfig c;
  load_text_proto(path, c);
  return ekf_options_from_proto(c, path);
}

ekf::EkfOptions parse_ekf_config(const std::string& text, const std::string& source_name) {
  proto::EkfConfig c;
  parse_text_proto(text, source_name, c);
  return ekf_options_from_proto(c, source_name);
}

proto::EkfConfig to_proto(const ekf::EkfOptions& o) {
  proto::EkfConfig c;
  c.set_sigma_a_per_frame(o.sigma_a_per_frame);
  c.set_sigma_alpha_per_frame(o.sigma_alpha_per_frame);
  c.set_frame_rate_hz(o.frame_rate_hz);
  c.set_init_sigma_v(o.init_sigma_v);
  c.set_init_sigma_w(o.init_sigma_w);
  c.set_pixel_sigma(o.pixel_sigma);
  c.set_patch_size(o.patch_size);
  c.set_ncc_threshold(o.ncc_threshold);
  c.set_search_chi2(o.search_chi2);
  c.set_max_search_half_extent(o.max_search_half_extent);
  c.set_warp_patches(o.warp_patches);
  c.set_ransac_p(o.ransac_p);
  c.set_ransac_threshold_px(o.ransac_threshold_px);
  c.set_ransac_max_hypotheses(o.ransac_max_hypotheses);
  c.set_rescue_chi2(o.rescue_chi2);
  c.set_seed(o.seed);
  c.set_min_features_in_view(o.min_features_in_view);
  c.set_max_new_per_frame(o.max_new_per_frame);
  c.set_max_features_in_state(o.max_features_in_state);
  c.set_delete_min_predicted(o.delete_min_predicted);
  c.set_delete_min_ratio(o.delete_min_ratio);
  c.set_corner_quality(o.corner_quality);
  c.set_min_corner_eigen(o.min_corner_eigen);
  c.set_corner_grid(o.corner_grid);
  c.set_corner_min_distance(o.corner_min_distance);
  c.set_image_border(o.image_border);
  c.set_init_rho(o.init_rho);
  c.set_init_sigma_rho(o.init_sigma_rho);
  c.set_linearity_threshold(o.linearity_threshold);
  c.set_known_point_sigma(o.known_point_sigma);
  c.set_converged_sigma_ratio(o.converged_sigma_ratio);
  c.set_keyframe_sigma_ratio(o.keyframe_sigma_ratio);
  c.set_coop_iterations(o.coop_iterations);
  c.set_coop_gate_chi2(o.coop_gate_chi2);
  c.set_coop_probation_frames(o.coop_probation_frames);
  c.set_coop_probation_misses(o.coop_probation_misses);
  c.set_coop_probation_chi2(o.coop_probation_chi2);
  c.set_coop_probation_teeth(o.coop_probation_teeth);
  c.set_coop_min_gain(o.coop_min_gain);
  c.set_coop_max_reverts(o.coop_max_reverts);
  return c;
}

std::string ekf_config_text(const ekf::EkfOptions& o) {
  return to_text(to_proto(o), true);
}

}  // namespace parallax::config
