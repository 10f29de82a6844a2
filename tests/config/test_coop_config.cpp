// The cooperative initializer's options file (idl/coop.proto) ↔ coop::CoopOptions.
#include <gtest/gtest.h>

#include "test_support.hpp"

#include "parallax/base/errors.hpp"
#include "parallax/config/coop_config.hpp"

namespace parallax::config {
namespace {

void expect_same(const coop::CoopOptions& a, const coop::CoopOptions& b) {
  EXPECT_DOUBLE_EQ(a.min_parallax_rad, b.min_parallax_rad);
  EXPECT_EQ(a.search_mode, b.search_mode);
  EXPECT_DOUBLE_EQ(a.k_sigma, b.k_sigma);
  EXPECT_DOUBLE_EQ(a.epsilon_px, b.epsilon_px);
  EXPECT_EQ(a.clip_to_parallax_region, b.clip_to_parallax_region);
  EXPECT_EQ(a.brief.patch_size, b.brief.patch_size);
  EXPECT_DOUBLE_EQ(a.brief.smoothing_sigma, b.brief.smoothing_sigma);
  EXPECT_EQ(a.brief.seed, b.brief.seed);
  EXPECT_DOUBLE_EQ(a.brief.pair_variance_factor, b.brief.pair_variance_factor);
  EXPECT_EQ(a.max_cost, b.max_cost);
  EXPECT_DOUBLE_EQ(a.uniqueness_ratio, b.uniqueness_ratio);
  EXPECT_EQ(a.uniqueness_radius_px, b.uniqueness_radius_px);
  EXPECT_EQ(a.subpixel, b.subpixel);
  EXPECT_DOUBLE_EQ(a.pixel_sigma, b.pixel_sigma);
  EXPECT_EQ(a.include_robot_pose_covariance, b.include_robot_pose_covariance);
  EXPECT_EQ(a.max_pixels_per_feature, b.max_pixels_per_feature);
  EXPECT_EQ(a.coarse_stride, b.coarse_stride);
  EXPECT_EQ(a.coarse_margin_bits, b.coarse_margin_bits);
  EXPECT_EQ(a.align_views, b.align_views);
  EXPECT_EQ(a.align_features, b.align_features);
  EXPECT_EQ(a.align_min_matches, b.align_min_matches);
  EXPECT_DOUBLE_EQ(a.half_scale_below, b.half_scale_below);
  EXPECT_EQ(a.ncc.ray_surface, b.ncc.ray_surface);
  EXPECT_EQ(a.threads, b.threads);
}

// An empty file means "the defaults": the schema's defaults must be the library's.
TEST(CoopConfig, EmptyFileGivesTheLibraryDefaults) {
  expect_same(parse_coop_config("", "empty.pbtxt"), coop::CoopOptions{});
}

TEST(CoopConfig, TextRoundTrips) {
  coop::CoopOptions o;
  o.k_sigma = 2.0;
  o.uniqueness_ratio = 0.7;
  o.coarse_stride = 1;
  o.coarse_margin_bits = 4;
  o.search_mode = coop::SearchMode::kPolytope;
  o.align_views = false;
  o.align_features = 7;
  o.align_min_matches = 5;
  o.half_scale_below = 0.0;
  o.ncc.ray_surface = true;
  o.threads = 3;
  expect_same(parse_coop_config(coop_config_text(o), "round_trip.pbtxt"), o);
}

TEST(CoopConfig, ErrorsNameTheField) {
  auto err = [](const std::string& text) {
    return test::error_of<ConfigError>([&] { parse_coop_config(text, "bad.pbtxt"); });
  };
  EXPECT_NE(err("coarse_stride: 0").find("coarse_stride"), std::string::npos) << err("coarse_stride: 0");
  EXPECT_NE(err("coarse_stride: 9").find("coarse_stride"), std::string::npos);
  EXPECT_NE(err("coarse_margin_bits: -1").find("coarse_margin_bits"), std::string::npos);
  EXPECT_NE(err("align_min_matches: 2").find("align_min_matches"), std::string::npos);
  EXPECT_NE(err("align_features: 0").find("align_features"), std::string::npos);
  EXPECT_NE(err("half_scale_below: -0.1").find("half_scale_below"), std::string::npos);
  EXPECT_NE(err("half_scale_below: 2").find("half_scale_below"), std::string::npos);
  EXPECT_NE(err("threads: -1").find("threads"), std::string::npos);
  EXPECT_NE(err("threads: 65").find("threads"), std::string::npos);
  EXPECT_NE(err("uniqueness_ratio: 1.5").find("uniqueness_ratio"), std::string::npos);
  EXPECT_NE(err("coarse_strid: 2").find("bad.pbtxt:1:"), std::string::npos) << err("coarse_strid: 2");
}

}  // namespace
}  // namespace parallax::config
