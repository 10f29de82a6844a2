#include "parallax/config/coop_config.hpp"

#include <cmath>
#include <numbers>

#include "parallax/config/coop_config_proto.hpp"
#include "parallax/config/text_proto.hpp"
#include "parallax/config/validate.hpp"

namespace parallax::config {

namespace {
constexpr double kDeg = std::numbers::pi / 180.0;
}  // namespace

coop::CoopOptions coop_options_from_proto(const proto::CoopConfig& c, const std::string& file) {
  coop::CoopOptions o;
  if (!(c.min_parallax_deg() > 0.0 && c.min_parallax_deg() < 180.0)) {
    field_error(file, "min_parallax_deg", "must be in (0, 180) (got " + fmt_value(c.min_parallax_deg()) + ")");
  }
  o.min_parallax_rad = c.min_parallax_deg() * kDeg;
  switch (c.search_mode()) {
    case proto::CoopConfig::POLYTOPE: o.search_mode = coop::SearchMode::kPolytope; break;
    case proto::CoopConfig::COVARIANCE: o.search_mode = coop::SearchMode::kCovariance; break;
    default: o.search_mode = coop::SearchMode::kFinal; break;
  }
  auto positive = [&](double v, const char* field) {
    if (!(v > 0.0) || !std::isfinite(v)) field_error(file, field, "must be > 0 (got " + fmt_value(v) + ")");
    return v;
  };
  o.k_sigma = positive(c.k_sigma(), "k_sigma");
  o.epsilon_px = positive(c.epsilon_px(), "epsilon_px");
  o.clip_to_parallax_region = c.clip_to_parallax_region();
  const auto& b = c.brief();
  if (b.patch_size() < 5 || b.patch_size() % 2 == 0) {
    field_error(file, "brief.patch_size", "must be odd and >= 5 (got " + std::to_string(b.patch_size()) + ")");
  }
  o.brief.patch_size = b.patch_size();
  if (!(b.smoothing_sigma() >= 0.0) || !std::isfinite(b.smoothing_sigma())) {
    field_error(file, "brief.smoothing_sigma", "must be >= 0 (got " + fmt_value(b.smoothing_sigma()) + ")");
  }
  o.brief.smoothing_sigma = b.smoothing_sigma();
  o.brief.seed = b.seed();
  o.brief.pair_variance_factor = positive(b.pair_variance_factor(), "brief.pair_variance_factor");
  if (c.max_cost() < 0 || c.max_cost() > 256) {
    field_error(file, "max_cost", "must be in [0, 256] (got " + std::to_string(c.max_cost()) + ")");
  }
  o.max_cost = c.max_cost();
  if (!(c.uniqueness_ratio() > 0.0 && c.uniqueness_ratio() <= 1.0)) {
    field_error(file, "uniqueness_ratio", "must be in (0, 1] (got " + fmt_value(c.uniqueness_ratio()) + ")");
  }
  o.uniqueness_ratio = c.uniqueness_ratio();
  if (c.uniqueness_radius_px() < 0) field_error(file, "uniqueness_radius_px", "must be >= 0");
  o.uniqueness_radius_px = c.uniqueness_radius_px();
  o.subpixel = c.subpixel();
  o.pixel_sigma = positive(c.pixel_sigma(), "pixel_sigma");
  o.include_robot_pose_covariance = c.include_robot_pose_covariance();
  if (c.max_pixels_per_feature() < 1) field_error(file, "max_pixels_per_feature", "must be >= 1");
  o.max_pixels_per_feature = c.max_pixels_per_feature();
  if (c.coarse_stride() < 1 || c.coarse_stride() > 4) field_error(file, "coarse_stride", "must be in [1, 4]");
  o.coarse_stride = c.coarse_stride();
  if (c.coarse_margin_bits() < 0) field_error(file, "coarse_margin_bits", "must be >= 0");
  o.coarse_margin_bits = c.coarse_margin_bits();
  o.align_views = c.align_views();
  if (c.align_features() < 1) field_error(file, "align_features", "must be >= 1");
  o.align_features = c.align_features();
  if (c.align_min_matches() < 3) field_error(file, "align_min_matches", "must be >= 3");
  o.align_min_matches = c.align_min_matches();
  if (!(c.half_scale_below() >= 0.0 && c.half_scale_below() <= 1.0)) {
    field_error(file, "half_scale_below", "must be in [0, 1] (got " + fmt_value(c.half_scale_below()) + ")");
  }
  o.half_scale_below = c.half_scale_below();
  if (c.threads() < 0 || c.threads() > 64) {
    field_error(file, "threads", "must be in [0, 64] (got " + std::to_string(c.threads()) + ")");
  }
  o.threads = c.threads();
  switch (c.scorer()) {
    case proto::CoopConfig::PATCH_NCC: o.scorer = coop::ScorerKind::kPatchNcc; break;
    case proto::CoopConfig::SIFT: o.scorer = coop::ScorerKind::kSift; break;
    default: o.scorer = coop::ScorerKind::kBrief; break;
  }
  o.ncc.window = c.ncc().window();
  o.ncc.min_pixels = c.ncc().min_pixels();
  o.ncc.min_ncc = c.ncc().min_ncc();
  o.ncc.uniqueness_ratio = c.ncc().uniqueness_ratio();
  o.ncc.half_scale_below = c.ncc().half_scale_below();
  o.ncc.coarse_margin = c.ncc().coarse_margin();
  o.ncc.ray_surface = c.ncc().ray_surface();
  o.sift.keypoint_size = c.sift().keypoint_size();
  o.sift.max_distance = c.sift().max_distance();
  o.sift.uniqueness_ratio = c.sift().uniqueness_ratio();
  o.sift.coarse_margin = c.sift().coarse_margin();
  o.lk.enabled = c.lk().enabled();
  o.lk.window = c.lk().window();
  o.lk.max_iterations = c.lk().max_iterations();
  o.lk.converge_px = c.lk().converge_px();
  o.lk.affine_damping = c.lk().affine_damping();
  o.lk.max_shift_px = c.lk().max_shift_px();
  o.lk.min_ncc = c.lk().min_ncc();
  o.lk.candidates = c.lk().candidates();
  o.lk.uniqueness_ratio = c.lk().uniqueness_ratio();
  o.lk.falling_iterations = c.lk().falling_iterations();
  o.uniqueness_basin_px = c.uniqueness_basin_px();
  o.back_match = c.back_match();
  o.back_match_px = c.back_match_px();
  o.patch_side = c.patch_side();
  o.steering = c.steering() == proto::CoopConfig::ROTATION ? coop::Steering::kRotation : coop::Steering::kAffine;
  o.pose_band_k = c.pose_band_k();
  o.snap_to_segment = c.snap_to_segment();
  o.robot_pose_band = c.robot_pose_band();
  if (auto err = o.validate(); !err.empty()) {
    // validate() names the field first ("ncc.window must be ..."): report it under that name.
    const auto space = err.find(' ');
    if (space == std::string::npos) field_error(file, "coop", err);
    field_error(file, err.substr(0, space), err.substr(space + 1));
  }
  return o;
}

coop::CoopOptions load_coop_config(const std::string& path) {
  proto::CoopConfig c;
  load_text_proto(path, c);
  return coop_options_from_proto(c, path);
}

coop::CoopOptions parse_coop_config(const std::string& text, const std::string& source_name) {
  proto::CoopConfig c;
  parse_text_proto(text, source_name, c);
  return coop_options_from_proto(c, source_name);
}

proto::CoopConfig to_proto(const coop::CoopOptions& o) {
  proto::CoopConfig c;
  c.set_min_parallax_deg(o.min_parallax_rad / kDeg);
  switch (o.search_mode) {
    case coop::SearchMode::kPolytope: c.set_search_mode(proto::CoopConfig::POLYTOPE); break;
    case coop::SearchMode::kCovariance: c.set_search_mode(proto::CoopConfig::COVARIANCE); break;
    case coop::SearchMode::kFinal: c.set_search_mode(proto::CoopConfig::FINAL); break;
  }
  c.set_k_sigma(o.k_sigma);
  c.set_epsilon_px(o.epsilon_px);
  c.set_clip_to_parallax_region(o.clip_to_parallax_region);
  auto* b = c.mutable_brief();
  b->set_patch_size(o.brief.patch_size);
  b->set_smoothing_sigma(o.brief.smoothing_sigma);
  b->set_seed(o.brief.seed);
  b->set_pair_variance_factor(o.brief.pair_variance_factor);
  c.set_max_cost(o.max_cost);
  c.set_uniqueness_ratio(o.uniqueness_ratio);
  c.set_uniqueness_radius_px(o.uniqueness_radius_px);
  c.set_subpixel(o.subpixel);
  c.set_pixel_sigma(o.pixel_sigma);
  c.set_include_robot_pose_covariance(o.include_robot_pose_covariance);
  c.set_max_pixels_per_feature(o.max_pixels_per_feature);
  c.set_coarse_stride(o.coarse_stride);
  c.set_coarse_margin_bits(o.coarse_margin_bits);
  c.set_align_views(o.align_views);
  c.set_align_features(o.align_features);
  c.set_align_min_matches(o.align_min_matches);
  c.set_half_scale_below(o.half_scale_below);
  c.set_threads(o.threads);
  switch (o.scorer) {
    case coop::ScorerKind::kBrief: c.set_scorer(proto::CoopConfig::BRIEF); break;
    case coop::ScorerKind::kPatchNcc: c.set_scorer(proto::CoopConfig::PATCH_NCC); break;
    case coop::ScorerKind::kSift: c.set_scorer(proto::CoopConfig::SIFT); break;
  }
  auto* n = c.mutable_ncc();
  n->set_window(o.ncc.window);
  n->set_min_pixels(o.ncc.min_pixels);
  n->set_min_ncc(o.ncc.min_ncc);
  n->set_uniqueness_ratio(o.ncc.uniqueness_ratio);
  n->set_half_scale_below(o.ncc.half_scale_below);
  n->set_coarse_margin(o.ncc.coarse_margin);
  n->set_ray_surface(o.ncc.ray_surface);
  auto* s = c.mutable_sift();
  s->set_keypoint_size(o.sift.keypoint_size);
  s->set_max_distance(o.sift.max_distance);
  s->set_uniqueness_ratio(o.sift.uniqueness_ratio);
  s->set_coarse_margin(o.sift.coarse_margin);
  auto* l = c.mutable_lk();
  l->set_enabled(o.lk.enabled);
  l->set_window(o.lk.window);
  l->set_max_iterations(o.lk.max_iterations);
  l->set_converge_px(o.lk.converge_px);
  l->set_affine_damping(o.lk.affine_damping);
  l->set_max_shift_px(o.lk.max_shift_px);
  l->set_min_ncc(o.lk.min_ncc);
  l->set_candidates(o.lk.candidates);
  l->set_uniqueness_ratio(o.lk.uniqueness_ratio);
  l->set_falling_iterations(o.lk.falling_iterations);
  c.set_uniqueness_basin_px(o.uniqueness_basin_px);
  c.set_back_match(o.back_match);
  c.set_back_match_px(o.back_match_px);
  c.set_patch_side(o.patch_side);
  c.set_steering(o.steering == coop::Steering::kRotation ? proto::CoopConfig::ROTATION : proto::CoopConfig::AFFINE);
  c.set_pose_band_k(o.pose_band_k);
  c.set_snap_to_segment(o.snap_to_segment);
  c.set_robot_pose_band(o.robot_pose_band);
  return c;
}

std::string coop_config_text(const coop::CoopOptions& o) {
  return to_text(to_proto(o), true);
}

}  // namespace parallax::config
