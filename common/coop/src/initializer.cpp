#include "parallax/coop/initializer.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <exception>
#include <memory>
#include <numeric>
#include <optional>
#include <stdexcept>
#include <thread>

#include <opencv2/imgproc.hpp>

#include "parallax/coop/alignment.hpp"
#include "parallax/coop/matcher.hpp"
#include "parallax/coop/patch_warp.hpp"
#include "parallax/coop/sift.hpp"

namespace parallax::coop {

namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

/// Workers for the per-feature matching: CoopOptions::threads (0: the hardware's, at most 4),
/// and no more than one per 16 features (a small keyframe is not worth a thread).
int effective_threads(const CoopOptions& o, int features) {
  const int hw = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const int wanted = o.threads > 0 ? o.threads : std::min(hw, 4);
  return std::max(1, std::min(wanted, features / 16));
}

/// How far a feature got through the stages (for choosing its status among several views).
int progress(MatchStatus s) {
  switch (s) {
    case MatchStatus::kInvalidFeature: return 0;
    case MatchStatus::kAnchor: return 0;  // never compared: anchors bypass the views
    case MatchStatus::kOutsideCommonRegion: return 1;
    case MatchStatus::kOutsideImage2: return 2;
    case MatchStatus::kNoMatch: return 3;
    case MatchStatus::kAmbiguous: return 4;
    case MatchStatus::kUnverified: return 5;
    case MatchStatus::kBehindCamera: return 6;
    case MatchStatus::kLowParallax: return 7;
    case MatchStatus::kInitialized: return 8;
  }
  return 0;
}

/// Runs fn(matcher, k) for k in [0, n) on up to `workers` threads, each with its own matcher
/// (scratch buffers, timings). The k are taken in any order, so fn writes only k's results;
/// the outcome for a k does not depend on which worker took it.
class MatcherPool {
 public:
  MatcherPool(FeatureMatcher& first, const RobotKeyframe& robot, const geometry::Camera& cam1, const CoopOptions& o,
              const vision::Brief& brief, const RobotImage& robot_image, int workers)
      : first_(first), timings_(static_cast<std::size_t>(std::max(workers - 1, 0))) {
    for (auto& t : timings_) extra_.push_back(std::make_unique<FeatureMatcher>(robot, cam1, o, brief, robot_image, t));
  }

  template <class Fn>
  void run(std::size_t n, Fn&& fn) {
    const std::size_t workers = std::min(extra_.size() + 1, n);
    if (workers <= 1) {
      for (std::size_t k = 0; k < n; ++k) fn(first_, k);
      return;
    }
    std::atomic<std::size_t> next{0};
    std::vector<std::exception_ptr> errors(workers);
    auto work = [&](FeatureMatcher& m, std::exception_ptr& error) {
      try {
        for (std::size_t k = next.fetch_add(1); k < n; k = next.fetch_add(1)) fn(m, k);
      } catch (...) {
        error = std::current_exception();
        next.store(n);  // the others stop at their next item
      }
    };
    std::vector<std::thread> threads;
    for (std::size_t t = 1; t < workers; ++t) threads.emplace_back(work, std::ref(*extra_[t - 1]), std::ref(errors[t]));
    work(first_, errors[0]);
    for (auto& t : threads) t.join();
    for (const auto& e : errors) {
      if (e) std::rethrow_exception(e);
    }
  }

  /// The other workers' segment, matching and triangulation times (CPU time, summed).
  void add_timings_to(CoopTimings& t) const {
    for (const auto& w : timings_) {
      t.segments_ms += w.segments_ms;
      t.matching_ms += w.matching_ms;
      t.triangulation_ms += w.triangulation_ms;
    }
  }

 private:
  FeatureMatcher& first_;
  std::vector<CoopTimings> timings_;  // sized once: the extra matchers keep references into it
  std::vector<std::unique_ptr<FeatureMatcher>> extra_;
};

int count_in_region(const RobotKeyframe& robot, const Polytope& region, const CoopOptions& o) {
  int n = 0;
  const Vec3 c1 = robot.pose.T_w_c.translation();
  for (const auto& f : robot.features) {
    if (f.anchor) continue;  // only the features to initialize count
    const auto ray = feature_ray(f, c1, o.k_sigma);
    if (!ray) continue;
    const auto in = search_interval(*ray, region, o.search_mode);
    if (in && !in->empty()) ++n;
  }
  return n;
}

/// View alignment (alignment.hpp): the anchors, then the most certain features (shortest
/// depth interval), at most align_features, are matched in the band widened by the full pose
/// covariance; their matches' constraints are fitted. When the fit is applied the view's pose
/// changes and every feature is matched again; otherwise the outcomes of these matches are
/// kept in `unaligned` (by feature index) so that they are not computed twice.
void align_view(const RobotKeyframe& robot, MatcherPool& pool, PreparedView& view, const CoopOptions& o,
                ViewDiagnostics& vd, std::vector<std::optional<MatchOutcome>>& unaligned) {
  unaligned.assign(robot.features.size(), std::nullopt);
  if (!(view.pose.cov.trace() > 0) || o.pose_band_k <= 0) return;
  const Vec3 c1 = robot.pose.T_w_c.translation();
  std::vector<std::pair<double, std::size_t>> order;
  for (std::size_t i = 0; i < robot.features.size(); ++i) {
    const auto ray = feature_ray(robot.features[i], c1, o.k_sigma);
    if (!ray) continue;
    order.emplace_back((robot.features[i].anchor ? 0.0 : 1e6) + (ray->t_hi - ray->t_lo) / ray->t_hat, i);
  }
  std::sort(order.begin(), order.end());
  if (static_cast<int>(order.size()) > o.align_features) order.resize(static_cast<std::size_t>(o.align_features));
  pool.run(order.size(), [&](FeatureMatcher& m, std::size_t k) {
    const std::size_t i = order[k].second;
    unaligned[i].emplace(m.run(robot.features[i], view));
  });
  std::vector<AlignmentRow> rows;
  for (const auto& [unused, i] : order) {
    (void)unused;
    const MatchOutcome& out = *unaligned[i];
    vd.align_candidates += out.diag.candidates;
    if (out.status != MatchStatus::kInitialized && out.status != MatchStatus::kLowParallax) continue;
    const auto ray = feature_ray(robot.features[i], c1, o.k_sigma);
    if (!ray) continue;
    if (auto row = alignment_row(*ray, out.match.uv_second, view.camera, view.pose.T_w_c)) rows.push_back(*row);
  }
  vd.align_matches = static_cast<int>(rows.size());
  const long long spent = vd.align_candidates;
  vd.align_candidates = 0;  // reused by the final pass unless the view changes
  const AlignmentFit fit = fit_alignment(rows, view.pose.cov, o.pixel_sigma, o.align_min_matches);
  vd.align_inliers = fit.inliers;
  if (!fit.ok) return;                                    // no consistent correction: the view stays as reported
  unaligned.assign(robot.features.size(), std::nullopt);  // the view changes: match again
  vd.align_candidates = spent;
  view.pose = apply_alignment(view.pose, fit);
  vd.aligned = true;
  vd.rotation_correction = fit.xi.tail<3>();
  vd.translation_correction = fit.xi.head<3>();
  vd.align_residual_px = fit.sigma_px;
}

}  // namespace

const char* to_string(Steering s) {
  switch (s) {
    case Steering::kRotation: return "rotation";
    case Steering::kAffine: return "affine";
  }
  return "unknown";
}

std::string CoopOptions::validate() const {
  if (!(min_parallax_rad > 0.0 && min_parallax_rad < std::numbers::pi))
    return "min_parallax must be in (0, 180) degrees";
  if (!(k_sigma > 0.0) || !std::isfinite(k_sigma)) return "k_sigma must be > 0";
  if (!(epsilon_px > 0.0) || !std::isfinite(epsilon_px)) return "epsilon_px must be > 0";
  if (!(pose_band_k >= 0.0) || !std::isfinite(pose_band_k)) return "pose_band_k must be >= 0";
  if (brief.patch_size < 5 || brief.patch_size % 2 == 0) return "brief.patch_size must be odd and >= 5";
  if (max_cost < 0 || max_cost > vision::Brief::kBits) return "max_cost must be in [0, 256]";
  if (!(uniqueness_ratio > 0.0 && uniqueness_ratio <= 1.0)) return "uniqueness_ratio must be in (0, 1]";
  if (uniqueness_radius_px < 0) return "uniqueness_radius_px must be >= 0";
  if (uniqueness_basin_px < 0) return "uniqueness_basin_px must be >= 0";
  if (!(pixel_sigma > 0.0) || !std::isfinite(pixel_sigma)) return "pixel_sigma must be > 0";
  if (max_pixels_per_feature < 1) return "max_pixels_per_feature must be >= 1";
  if (coarse_stride < 1 || coarse_stride > 4) return "coarse_stride must be in [1, 4]";
  if (coarse_margin_bits < 0) return "coarse_margin_bits must be >= 0";
  if (align_features < 1) return "align_features must be >= 1";
  if (align_min_matches < 3) return "align_min_matches must be >= 3";
  if (!(half_scale_below >= 0.0 && half_scale_below <= 1.0)) return "half_scale_below must be in [0, 1]";
  if (threads < 0 || threads > 64) return "threads must be in [0, 64]";
  if (ncc.window < 5 || ncc.window > 31 || ncc.window % 2 == 0) return "ncc.window must be odd and in [5, 31]";
  if (!(ncc.min_ncc > -1.0 && ncc.min_ncc < 1.0)) return "ncc.min_ncc must be in (-1, 1)";
  if (!(ncc.uniqueness_ratio > 0.0 && ncc.uniqueness_ratio <= 1.0)) return "ncc.uniqueness_ratio must be in (0, 1]";
  if (!(ncc.half_scale_below >= 0.0 && ncc.half_scale_below <= 1.0)) return "ncc.half_scale_below must be in [0, 1]";
  if (!(ncc.coarse_margin >= 0.0) || !std::isfinite(ncc.coarse_margin)) return "ncc.coarse_margin must be >= 0";
  if (!(sift.keypoint_size > 1.0) || !std::isfinite(sift.keypoint_size)) return "sift.keypoint_size must be > 1";
  if (!(sift.max_distance > 0.0) || !std::isfinite(sift.max_distance)) return "sift.max_distance must be > 0";
  if (!(sift.uniqueness_ratio > 0.0 && sift.uniqueness_ratio <= 1.0)) return "sift.uniqueness_ratio must be in (0, 1]";
  if (!(sift.coarse_margin >= 0.0) || !std::isfinite(sift.coarse_margin)) return "sift.coarse_margin must be >= 0";
  if (lk.window < 5 || lk.window > 31 || lk.window % 2 == 0) return "lk.window must be odd and in [5, 31]";
  if (lk.max_iterations < 1 || lk.max_iterations > 200) return "lk.max_iterations must be in [1, 200]";
  if (!(lk.converge_px > 0.0) || !std::isfinite(lk.converge_px)) return "lk.converge_px must be > 0";
  if (!(lk.max_shift_px > 0.0) || !std::isfinite(lk.max_shift_px)) return "lk.max_shift_px must be > 0";
  if (!(lk.min_ncc > -1.0 && lk.min_ncc < 1.0)) return "lk.min_ncc must be in (-1, 1)";
  if (lk.candidates < 1 || lk.candidates > 8) return "lk.candidates must be in [1, 8]";
  if (!(lk.uniqueness_ratio > 0.0 && lk.uniqueness_ratio <= 1.0)) return "lk.uniqueness_ratio must be in (0, 1]";
  if (lk.falling_iterations < 0) return "lk.falling_iterations must be >= 0";
  if (ncc.min_pixels < 9) return "ncc.min_pixels must be >= 9";
  if (!(back_match_px > 0.0) || !std::isfinite(back_match_px)) return "back_match_px must be > 0";
  if (patch_side < 9 || patch_side > 63 || patch_side % 2 == 0) return "patch_side must be odd and in [9, 63]";
  return {};
}

double view_score(const RobotKeyframe& robot, const geometry::CameraIntrinsics& second_intrinsics,
                  const geometry::SE3& T_w_c2, const CoopOptions& options, int* features_in_region) {
  if (features_in_region) *features_in_region = 0;
  const geometry::Camera cam1(robot.intrinsics), cam2(second_intrinsics);
  const CommonRegion region = common_region(cam1, robot.pose.T_w_c, cam2, T_w_c2, options.min_parallax_rad);
  if (region.empty()) return 0.0;
  const int n = count_in_region(robot, region.polytope, options);
  if (features_in_region) *features_in_region = n;
  return n + region.volume / (region.volume + 1.0);
}

std::vector<std::size_t> describe_features(RobotKeyframe& robot, const vision::BriefOptions& options) {
  DescribeOptions d;
  d.brief = options;
  d.patch_side = 0;
  return describe_features(robot, d);
}

std::vector<std::size_t> describe_features(RobotKeyframe& robot, const DescribeOptions& options) {
  const vision::Brief brief(options.brief);
  const cv::Mat s = brief.smooth(robot.image);
  const cv::Mat sh = brief.smooth_half(robot.image);
  const PatchPyramid pyramid(options.patch_side > 0 ? robot.image : cv::Mat());
  std::vector<std::size_t> failed;
  std::vector<Vec2> uvs;
  for (std::size_t i = 0; i < robot.features.size(); ++i) {
    KeyframeFeature& f = robot.features[i];
    uvs.push_back(f.uv);
    Descriptor d;
    if (brief.describe(s, f.uv, 0.0, d)) {
      f.descriptor = d;
    } else {
      failed.push_back(i);
    }
    f.has_descriptor_half = f.uv.allFinite() && brief.describe_half(sh, f.uv, f.descriptor_half);
    if (options.patch_side > 0) extract_feature_patches(pyramid, f.uv, options.patch_side, f);
  }
  robot.patch_side = options.patch_side;
  robot.sift_size = options.sift_size;
  if (options.sift_size > 0) {
    auto sift = describe_sift_upright(robot.image, uvs, options.sift_size);
    for (std::size_t i = 0; i < robot.features.size(); ++i) robot.features[i].sift = std::move(sift[i]);
  }
  return failed;
}

void describe_keyframe(RobotKeyframe& kf, const DescribeOptions& options, int max_anchors) {
  const std::vector<std::size_t> failed = describe_features(kf, options);
  std::vector<KeyframeFeature> kept;
  int anchors = 0;
  for (std::size_t i = 0, k = 0; i < kf.features.size(); ++i) {
    if (k < failed.size() && failed[k] == i) {
      ++k;
      continue;
    }
    if (kf.features[i].anchor && anchors++ >= max_anchors) continue;
    kept.push_back(std::move(kf.features[i]));
  }
  kf.features = std::move(kept);
}

LandmarkUpdate initialize(const RobotKeyframe& robot, const std::vector<HumanKeyframe>& views,
                          const CoopOptions& options, CoopDiagnostics* diagnostics) {
  return initialize(robot, views, std::vector<std::shared_ptr<const ViewImage>>{}, options, diagnostics);
}

namespace {

/// Regions, scores and ranking of the views (diag.views, diag.view_order), and their images.
std::vector<PreparedView> prepare_views(const RobotKeyframe& robot, const geometry::Camera& cam1,
                                        const std::vector<HumanKeyframe>& views,
                                        const std::vector<std::shared_ptr<const ViewImage>>& images,
                                        const CoopOptions& options, LandmarkUpdate& update, CoopDiagnostics& diag) {
  auto t0 = Clock::now();
  std::vector<PreparedView> prepared;
  prepared.reserve(views.size());
  for (std::size_t v = 0; v < views.size(); ++v) {
    const HumanKeyframe& h = views[v];
    update.stamp = std::max(update.stamp, h.stamp);
    update.views.push_back(SecondView{h.human_id, h.seq, h.stamp, h.intrinsics, h.pose, h.pose});  // reported: its own
    if (h.image.empty() || h.image.type() != CV_8UC1 || h.image.cols != h.intrinsics.width ||
        h.image.rows != h.intrinsics.height) {
      throw std::invalid_argument("human keyframe " + std::to_string(v) + ": image must be CV_8UC1 of " +
                                  std::to_string(h.intrinsics.width) + "x" + std::to_string(h.intrinsics.height));
    }
    PreparedView pv{geometry::Camera(h.intrinsics), h.pose, {}, {}};
    pv.region = common_region(cam1, robot.pose.T_w_c, pv.camera, h.pose.T_w_c, options.min_parallax_rad);
    ViewDiagnostics vd;
    vd.index = static_cast<int>(v);
    vd.empty = pv.region.empty();
    vd.d_max = pv.region.d_max;
    vd.volume = pv.region.volume;
    vd.vertices = pv.region.vertices;
    vd.edges = Polytope::edges(pv.region.polytope.planes(), pv.region.vertices);
    if (!vd.empty) {
      vd.features_in_region = count_in_region(robot, pv.region.polytope, options);
      vd.score = vd.features_in_region + vd.volume / (vd.volume + 1.0);
      diag.view_order.push_back(static_cast<int>(v));
    }
    diag.views.push_back(std::move(vd));
    prepared.push_back(std::move(pv));
  }
  std::stable_sort(diag.view_order.begin(), diag.view_order.end(), [&](int a, int b) {
    return diag.views[static_cast<std::size_t>(a)].score > diag.views[static_cast<std::size_t>(b)].score;
  });
  diag.timings.region_ms = ms_since(t0);
  // Each non-empty view's image data, once.
  t0 = Clock::now();
  for (int v : diag.view_order) {
    const auto vi = static_cast<std::size_t>(v);
    const std::shared_ptr<const ViewImage>* given = images.empty() ? nullptr : &images[vi];
    if (given && *given && !view_image_fits(**given, options, views[vi].image.cols, views[vi].image.rows)) {
      throw std::invalid_argument("initialize: prepared image " + std::to_string(v) + " does not fit its view");
    }
    prepared[vi].image =
        given && *given ? *given : std::make_shared<const ViewImage>(prepare_view_image(views[vi].image, options));
  }
  diag.timings.smoothing_ms = ms_since(t0);
  return prepared;
}

}  // namespace

LandmarkUpdate initialize(const RobotKeyframe& robot, const std::vector<HumanKeyframe>& views,
                          const std::vector<std::shared_ptr<const ViewImage>>& images, const CoopOptions& options,
                          CoopDiagnostics* diagnostics) {
  const auto t_total = Clock::now();
  if (!images.empty() && images.size() != views.size()) {
    throw std::invalid_argument("initialize: " + std::to_string(images.size()) + " prepared images for " +
                                std::to_string(views.size()) + " views");
  }
  if (auto err = options.validate(); !err.empty()) throw std::invalid_argument("CoopOptions: " + err);
  const geometry::Camera cam1(robot.intrinsics);
  const vision::Brief brief(options.brief);
  CoopDiagnostics local;
  CoopDiagnostics& diag = diagnostics ? *diagnostics : local;
  diag = CoopDiagnostics{};

  LandmarkUpdate update;
  update.robot_id = robot.robot_id;
  update.keyframe_seq = robot.seq;
  update.stamp = robot.stamp;
  std::vector<PreparedView> prepared = prepare_views(robot, cam1, views, images, options, update, diag);

  const RobotImage robot_image = prepare_robot_image(robot, options);
  FeatureMatcher matcher(robot, cam1, options, brief, robot_image, diag.timings);
  const std::size_t nf = robot.features.size();
  MatcherPool pool(matcher, robot, cam1, options, brief, robot_image, effective_threads(options, static_cast<int>(nf)));
  std::vector<std::vector<std::optional<MatchOutcome>>> cached(views.size());
  if (options.align_views) {
    for (int v : diag.view_order) {
      const auto vi = static_cast<std::size_t>(v);
      align_view(robot, pool, prepared[vi], options, diag.views[vi], cached[vi]);
      update.views[vi].pose = prepared[vi].pose;  // what the robot's EKF must use with these matches
    }
  }
  // Every feature against the ranked views, shared out among the workers.
  std::vector<MatchOutcome> outcomes(nf);
  auto match_feature = [&](FeatureMatcher& m, std::size_t fi) {
    const KeyframeFeature& f = robot.features[fi];
    std::optional<MatchOutcome> chosen;
    if (f.anchor) {
      // Alignment only: its diagnostics from the best view's alignment pass, if it took part.
      MatchOutcome o;
      for (int v : diag.view_order) {
        auto& c = cached[static_cast<std::size_t>(v)];
        if (fi < c.size() && c[fi]) {
          o = std::move(*c[fi]);
          o.diag.view_index = v;
          break;
        }
      }
      o.diag.id = o.match.feature_id = f.id;
      o.status = o.diag.status = o.match.status = MatchStatus::kAnchor;
      o.match.view_index = -1;
      chosen = std::move(o);
    }
    for (int v : diag.view_order) {
      if (f.anchor) break;
      auto& c = cached[static_cast<std::size_t>(v)];
      MatchOutcome o = fi < c.size() && c[fi] ? std::move(*c[fi]) : m.run(f, prepared[static_cast<std::size_t>(v)]);
      o.diag.view_index = v;
      if (o.status == MatchStatus::kInitialized) o.match.view_index = v;
      if (!chosen || progress(o.status) > progress(chosen->status)) chosen = std::move(o);
      if (chosen->status == MatchStatus::kInitialized) break;
    }
    if (!chosen) {
      // No view with a common region: the feature is outside every (empty) common region,
      // unless its own data are invalid.
      MatchOutcome o;
      o.diag.id = f.id;
      o.match.feature_id = f.id;
      const bool valid =
          f.uv.allFinite() && cam1.in_image(f.uv) && feature_ray(f, robot.pose.T_w_c.translation(), options.k_sigma);
      o.status = valid ? MatchStatus::kOutsideCommonRegion : MatchStatus::kInvalidFeature;
      o.diag.status = o.match.status = o.status;
      chosen = std::move(o);
    }
    outcomes[fi] = std::move(*chosen);
  };
  pool.run(nf, match_feature);
  pool.add_timings_to(diag.timings);
  update.matches.reserve(nf);
  diag.features.reserve(nf);
  for (MatchOutcome& o : outcomes) {
    diag.status_counts[static_cast<std::size_t>(o.status)]++;
    diag.total_pixels += o.diag.pixels;
    diag.total_candidates += o.diag.candidates;
    update.matches.push_back(std::move(o.match));
    diag.features.push_back(std::move(o.diag));
  }
  diag.timings.total_ms = ms_since(t_total);
  return update;
}

LandmarkUpdate initialize(const RobotKeyframe& robot, const HumanKeyframe& view, const CoopOptions& options,
                          CoopDiagnostics* diagnostics) {
  return initialize(robot, std::vector<HumanKeyframe>{view}, options, diagnostics);
}

}  // namespace parallax::coop
