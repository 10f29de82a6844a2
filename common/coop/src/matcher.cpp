#include "parallax/coop/matcher.hpp"

#include <chrono>
#include <cmath>
#include <limits>

#include "parallax/coop/patch_warp.hpp"
#include "parallax/coop/refine.hpp"
#include "parallax/coop/search_band.hpp"

namespace parallax::coop {

namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

/// The image-2 window around uv2 seen in image-1 geometry: T(d1) = I2(uv2 + A·d1).
bool back_template(const cv::Mat& gray2, const Vec2& uv2, const Mat2& A, int side, WarpedTemplate& t) {
  t.valid = false;
  t.half = side / 2;
  t.stride = (side + 7) / 8 * 8;
  t.values.assign(static_cast<std::size_t>(side) * static_cast<std::size_t>(t.stride), 0);
  t.mask = t.values;
  const int h = t.half;
  double s = 0, s2 = 0;
  for (int i = 0; i < side; ++i) {
    for (int j = 0; j < side; ++j) {
      const Vec2 q = uv2 + A * Vec2(j - h, i - h);
      if (!(q.x() >= 0 && q.y() >= 0 && q.x() < gray2.cols - 1 && q.y() < gray2.rows - 1)) return false;
      const int x0 = static_cast<int>(q.x()), y0 = static_cast<int>(q.y());
      const double ax = q.x() - x0, ay = q.y() - y0;
      const auto* r0 = gray2.ptr<std::uint8_t>(y0) + x0;
      const auto* r1 = gray2.ptr<std::uint8_t>(y0 + 1) + x0;
      const double v = (1 - ay) * ((1 - ax) * r0[0] + ax * r0[1]) + ay * ((1 - ax) * r1[0] + ax * r1[1]);
      const auto tv = static_cast<std::int16_t>(std::lround(v));
      t.values[static_cast<std::size_t>(i * t.stride + j)] = tv;
      t.mask[static_cast<std::size_t>(i * t.stride + j)] = 1;
      s += tv;
      s2 += static_cast<double>(tv) * tv;
    }
  }
  t.pixels = side * side;
  t.sum = s;
  t.var = s2 - s * s / t.pixels;
  t.valid = t.var > t.pixels;
  return t.valid;
}

}  // namespace

RobotImage prepare_robot_image(const RobotKeyframe& robot, const CoopOptions& o) {
  RobotImage r;
  if (!o.back_match || robot.image.empty() || robot.image.type() != CV_8UC1) return r;
  r.gray = robot.image;
  return r;
}

FeatureMatcher::FeatureMatcher(const RobotKeyframe& robot, const geometry::Camera& cam1, const CoopOptions& o,
                               const vision::Brief& brief, const RobotImage& robot_image, CoopTimings& timings)
    : robot_(robot),
      cam1_(cam1),
      o_(o),
      robot_image_(robot_image),
      timings_(timings),
      c1_(robot.pose.T_w_c.translation()),
      scorer_(make_scorer(o, brief)) {}

MatchOutcome FeatureMatcher::run(const KeyframeFeature& f, const PreparedView& view) {
  MatchOutcome out;
  out.diag.id = f.id;
  out.match.feature_id = f.id;
  auto finish = [&](MatchStatus s) {
    out.status = out.diag.status = out.match.status = s;
    return out;
  };
  // Stage 1: the band.
  auto t0 = Clock::now();
  SearchBand band;
  const MatchStatus bs = make_search_band(f, cam1_, robot_.pose, view, o_, scorer_->border(), band);
  timings_.segments_ms += ms_since(t0);
  if (bs != MatchStatus::kInvalidFeature && bs != MatchStatus::kOutsideCommonRegion) {
    out.diag.has_interval = true;
    out.diag.interval = band.interval;
    out.diag.p_near = band.ray.at(band.interval.t0);
    out.diag.p_far = std::isfinite(band.interval.t1) ? band.ray.at(band.interval.t1)
                                                     : Vec3::Constant(std::numeric_limits<double>::infinity());
    out.diag.band_px = band.band_px;
    if (band.segment.polyline.size() >= 2) {
      out.diag.has_segment = true;
      out.diag.uv_near = band.segment.uv_near;
      out.diag.uv_far = band.segment.uv_far;
      out.diag.pixels = static_cast<int>(band.segment.pixels.size());
    }
  }
  if (bs != MatchStatus::kInitialized) return finish(bs);

  // Stages 2–4: local maps, costs along the band, best and second best.
  t0 = Clock::now();
  const Stretches stretches = make_stretches(band, f.uv, cam1_, robot_.pose.T_w_c, view.camera, view.pose.T_w_c);
  if (!scorer_->prepare(f, stretches, view)) {
    timings_.matching_ms += ms_since(t0);
    return finish(MatchStatus::kInvalidFeature);
  }
  {
    const Mat2 A = scorer_->map(stretches.size() / 2);
    out.diag.angle_rad = std::atan2(A(1, 0), A(0, 0));
  }
  search_band_costs(band, stretches, *scorer_, o_.coarse_stride, costs_, scratch_);
  out.diag.candidates = static_cast<int>(costs_.scored);
  const Uniqueness u = best_and_second(band.segment, costs_.cost, o_.uniqueness_radius_px, o_.uniqueness_basin_px,
                                       uscratch_, o_.lk.enabled ? o_.lk.candidates : 2);
  if (u.best < 0) {
    timings_.matching_ms += ms_since(t0);
    return finish(MatchStatus::kOutsideImage2);
  }
  // Stage 5: thresholds, refinement, verification.
  const MatchStatus as = accept(f, view, band, stretches, u, out);
  timings_.matching_ms += ms_since(t0);
  if (as != MatchStatus::kInitialized) return finish(as);
  return finish(triangulate_match(f, view, out));
}

MatchStatus FeatureMatcher::accept(const KeyframeFeature& f, const PreparedView& view, const SearchBand& band,
                                   const Stretches& stretches, const Uniqueness& u, MatchOutcome& out) {
  const std::vector<Vec2>& px = band.segment.pixels;
  out.diag.best_cost = u.best_cost;
  out.diag.second_cost = u.second_cost;
  out.diag.best_px = px[static_cast<std::size_t>(u.best)];
  if (u.second >= 0) out.diag.second_px = px[static_cast<std::size_t>(u.second)];
  out.match.cost = u.best_cost;
  out.match.uv_second = out.diag.best_px;
  int chosen = u.best;
  Vec2 uv2 = px[static_cast<std::size_t>(chosen)];
  if (!o_.lk.enabled) {
    if (u.best_cost > scorer_->max_cost()) return MatchStatus::kNoMatch;
    if (u.second >= 0 && u.best_cost > scorer_->uniqueness_ratio() * u.second_cost) return MatchStatus::kAmbiguous;
    if (o_.subpixel)
      uv2 = refine_parabola(*scorer_, costs_.stretch[static_cast<std::size_t>(chosen)], uv2, u.best_cost);
  } else {
    // Align the best candidates' warped patches; the match is the best aligned one, and it
    // must beat every other candidate (aligned, or at its unaligned cost).
    struct Aligned {
      int index;
      LkResult lk;
      double cost;  ///< 1 − ZNCC after alignment, or the unaligned scorer cost if it failed
    };
    std::vector<Aligned> cands;
    for (int i : u.ranked) {
      const auto k = static_cast<std::size_t>(costs_.stretch[static_cast<std::size_t>(i)]);
      std::optional<Mat2> A = scorer_->map_at(static_cast<int>(k), px[static_cast<std::size_t>(i)]);
      if (!A) A = stretches.stretches[k].map;
      const cv::Mat templ =
          A ? lk_template(f, *A, o_.lk.window, o_.ncc.min_pixels, o_.ncc.half_scale_below) : cv::Mat();
      Aligned a{i, align_lk(templ, view.image->gray, px[static_cast<std::size_t>(i)], o_.lk), 0.0};
      a.cost = a.lk.converged ? 1.0 - a.lk.ncc : std::numeric_limits<double>::infinity();
      cands.push_back(a);
    }
    const auto best = std::min_element(cands.begin(), cands.end(),
                                       [](const Aligned& a, const Aligned& b) { return a.cost < b.cost; });
    chosen = best->index;
    out.diag.lk_ncc = best->lk.ncc;
    out.diag.best_px = px[static_cast<std::size_t>(chosen)];
    out.diag.lk_shift_px = (best->lk.uv - out.diag.best_px).norm();
    out.match.cost = costs_.cost[static_cast<std::size_t>(chosen)];
    if (!best->lk.converged || best->lk.ncc < o_.lk.min_ncc) {
      out.diag.failed_check = FeatureDiagnostics::Check::kAlignment;
      return MatchStatus::kUnverified;
    }
    if (costs_.cost[static_cast<std::size_t>(chosen)] > scorer_->max_cost()) return MatchStatus::kNoMatch;
    for (const Aligned& a : cands) {
      if (a.index == chosen) continue;
      const double other = std::min(a.cost, costs_.cost[static_cast<std::size_t>(a.index)]);
      if (best->cost > o_.lk.uniqueness_ratio * other) return MatchStatus::kAmbiguous;
    }
    uv2 = best->lk.uv;
  }
  const int chosen_k = costs_.stretch[static_cast<std::size_t>(chosen)];
  std::optional<Mat2> A = scorer_->map_at(chosen_k, px[static_cast<std::size_t>(chosen)]);
  if (!A) A = stretches.stretches[static_cast<std::size_t>(chosen_k)].map;
  if (o_.back_match && !robot_image_.empty()) {
    const bool ok = A && back_match(f, view, uv2, *A);
    out.diag.back_match = ok ? 1 : 0;
    if (!ok) {
      out.diag.failed_check = FeatureDiagnostics::Check::kBackMatch;
      return MatchStatus::kUnverified;
    }
  }
  if (o_.snap_to_segment && !(band.band_px > o_.epsilon_px)) uv2 = snap_to_polyline(band.segment.polyline, uv2);
  out.match.uv_second = uv2;
  return MatchStatus::kInitialized;
}

bool FeatureMatcher::back_match(const KeyframeFeature& f, const PreparedView& view, const Vec2& uv2,
                                const Mat2& A) const {
  const int side = o_.lk.window;
  WarpedTemplate t;
  if (!back_template(view.image->gray, uv2, A, side, t)) return false;
  Vec3 b;
  if (!view.camera.unproject(uv2, b)) return false;
  FeatureRay r2;
  r2.origin = view.pose.T_w_c.translation();
  r2.dir = (view.pose.T_w_c.rotation() * b).normalized();
  const auto in = view.region.polytope.clip_ray(r2.origin, r2.dir, 0.0, std::numeric_limits<double>::infinity());
  if (!in || in->empty()) return false;
  const int border = ncc_border(side);
  const auto seg = project_segment(r2, *in, cam1_, robot_.pose.T_w_c, o_.epsilon_px + 1.0, border,
                                   static_cast<std::size_t>(o_.max_pixels_per_feature));
  if (!seg || seg->pixels.empty()) return false;
  std::vector<double> cost(seg->pixels.size(), -1.0);
  const cv::Mat& g = robot_image_.gray;
  for (std::size_t i = 0; i < seg->pixels.size(); ++i) {
    const int x = static_cast<int>(seg->pixels[i].x()), y = static_cast<int>(seg->pixels[i].y());
    if (x < border || y < border || x > g.cols - 1 - border || y > g.rows - 1 - border) continue;
    cost[i] = 1.0 - zncc_at(t, g, x, y);
  }
  UniquenessScratch us;
  const Uniqueness u = best_and_second(*seg, cost, o_.uniqueness_radius_px, o_.uniqueness_basin_px, us);
  if (u.best < 0) return false;
  const bool unique = u.second < 0 || u.best_cost <= o_.ncc.uniqueness_ratio * u.second_cost;
  return unique && (seg->pixels[static_cast<std::size_t>(u.best)] - f.uv).norm() <= o_.back_match_px;
}

MatchStatus FeatureMatcher::triangulate_match(const KeyframeFeature& f, const PreparedView& view, MatchOutcome& out) {
  const auto t0 = Clock::now();
  TriangulationInput in;
  in.uv1 = f.uv;
  in.uv2 = out.match.uv_second;
  in.pose1 = robot_.pose;
  in.pose2 = view.pose;
  in.pixel_sigma = o_.pixel_sigma;
  in.include_pose1_covariance = o_.include_robot_pose_covariance;
  const Triangulation tri = triangulate(cam1_, view.camera, in);
  timings_.triangulation_ms += ms_since(t0);
  if (!tri.ok) return MatchStatus::kLowParallax;  // parallel rays
  out.match.p_w = tri.p_w;
  out.match.p_w_cov = tri.cov;
  out.match.parallax_rad = tri.parallax_rad;
  if (tri.behind) return MatchStatus::kBehindCamera;
  if (tri.parallax_rad < o_.min_parallax_rad) return MatchStatus::kLowParallax;
  return MatchStatus::kInitialized;
}

}  // namespace parallax::coop
