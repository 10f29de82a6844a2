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

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

#include "parallax/geometry/rounding.hpp"
#include "parallax/geometry/so3.hpp"

namespace parallax::coop {

namespace {

using geometry::round_to_int;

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

/// How far a feature got through the pipeline (for choosing its status among several views).
int progress(MatchStatus s) {
  switch (s) {
    case MatchStatus::kInvalidFeature: return 0;
    case MatchStatus::kAnchor: return 0;  // never compared: anchors bypass the views
    case MatchStatus::kOutsideCommonRegion: return 1;
    case MatchStatus::kOutsideImage2: return 2;
    case MatchStatus::kNoMatch: return 3;
    case MatchStatus::kAmbiguous: return 4;
    case MatchStatus::kBehindCamera: return 5;
    case MatchStatus::kLowParallax: return 6;
    case MatchStatus::kInitialized: return 7;
  }
  return 0;
}

/// A second view ready for matching: camera, pose, smoothed image.
struct PreparedView {
  geometry::Camera camera;
  PoseWithCovariance pose;
  CommonRegion region;
  cv::Mat smoothed;
};

/// Parabola vertex offset through (−1, cm), (0, c0), (1, cp); 0 when not a strict minimum.
double parabola_offset(double cm, double c0, double cp) {
  const double den = cm - 2 * c0 + cp;
  if (!(den > 0)) return 0.0;
  return std::clamp(0.5 * (cm - cp) / den, -0.5, 0.5);
}

struct Outcome {
  MatchStatus status = MatchStatus::kInvalidFeature;
  FeatureDiagnostics diag;
  LandmarkMatch match;
};

class FeatureMatcher {
 public:
  FeatureMatcher(const RobotKeyframe& robot, const geometry::Camera& cam1, const CoopOptions& o, const vision::Brief& brief,
                 CoopTimings& timings)
      : robot_(robot), cam1_(cam1), o_(o), brief_(brief), timings_(timings),
        T_c1_w_(robot.pose.T_w_c.inverse()), c1_(robot.pose.T_w_c.translation()) {}

  Outcome run(const KeyframeFeature& f, const PreparedView& view) {
    Outcome out;
    out.diag.id = f.id;
    out.match.feature_id = f.id;
    auto finish = [&](MatchStatus s) {
      out.status = s;
      out.diag.status = s;
      out.match.status = s;
      return out;
    };
    if (!f.uv.allFinite() || !cam1_.in_image(f.uv)) return finish(MatchStatus::kInvalidFeature);
    auto t0 = Clock::now();
    const auto ray = feature_ray(f, c1_, o_.k_sigma);
    if (!ray) return finish(MatchStatus::kInvalidFeature);
    auto interval = search_interval(*ray, view.region.polytope, o_.search_mode);
    if (interval && o_.clip_to_parallax_region) {
      interval = parallax_interval(*ray, *interval, c1_, view.pose.T_w_c.translation(), o_.min_parallax_rad);
    }
    if (!interval || interval->empty()) {
      timings_.segments_ms += ms_since(t0);
      return finish(MatchStatus::kOutsideCommonRegion);
    }
    out.diag.has_interval = true;
    out.diag.interval = *interval;
    out.diag.p_near = ray->at(interval->t0);
    out.diag.p_far = std::isfinite(interval->t1) ? ray->at(interval->t1) : Vec3::Constant(std::numeric_limits<double>::infinity());
    auto seg = project_segment(*ray, *interval, view.camera, view.pose.T_w_c, o_.epsilon_px, brief_.radius(),
                                     static_cast<std::size_t>(o_.max_pixels_per_feature));
    if (seg && o_.pose_band_k > 0 && !view.pose.cov.isZero(0)) {
      // Widen the band by the projected uncertainty of the second camera's pose across the
      // segment: ε' = ε + k·σ⊥ at the hypothesised depth.
      const double sigma = perpendicular_sigma(*ray, *interval, *seg, view);
      const double eps = o_.epsilon_px + o_.pose_band_k * sigma;
      out.diag.band_px = eps;
      if (eps > o_.epsilon_px) {
        seg = project_segment(*ray, *interval, view.camera, view.pose.T_w_c, eps, brief_.radius(),
                              static_cast<std::size_t>(o_.max_pixels_per_feature));
      }
    }
    timings_.segments_ms += ms_since(t0);
    if (!seg) return finish(MatchStatus::kOutsideImage2);
    out.diag.has_segment = true;
    out.diag.uv_near = seg->uv_near;
    out.diag.uv_far = seg->uv_far;
    out.diag.pixels = static_cast<int>(seg->pixels.size());
    if (seg->pixels.empty()) return finish(MatchStatus::kOutsideImage2);

    // Steering predicted from the poses, per stretch of the segment (depth varies along it).
    t0 = Clock::now();
    const std::size_t npx = seg->pixels.size();
    const int stretches = static_cast<int>(std::clamp<std::size_t>(npx / 64, 1, 8));
    const double s_near = 1.0 / std::max(interval->t0, 1e-9);
    const double s_far = std::isfinite(interval->t1) ? 1.0 / interval->t1 : 0.0;
    std::vector<Vec2> centres(stretches);
    std::vector<Mat2> maps(stretches);
    std::vector<const Descriptor*> refs(stretches, &f.descriptor);
    for (int k = 0; k < stretches; ++k) {
      const double s = s_near + (s_far - s_near) * (k + 0.5) / stretches;
      const double t = s > 1e-9 ? 1.0 / s : 1e9;
      bool half = false;
      maps[k] = predicted_map(f, ray->at(t), view, half);
      if (half) refs[k] = &f.descriptor_half;
      if (!view.camera.project(view.pose.T_w_c.inverse() * ray->at(t), centres[k])) centres[k] = Vec2::Constant(1e18);
    }
    if (o_.steering == Steering::kRotation) {
      for (auto& A : maps) {
        const double a = std::atan2(A(1, 0), A(0, 0));
        A << std::cos(a), -std::sin(a), std::sin(a), std::cos(a);
      }
    }
    {
      const int mid = stretches / 2;
      out.diag.angle_rad = std::atan2(maps[mid](1, 0), maps[mid](0, 0));
    }
    ok_.assign(npx, 0);
    costs_.assign(npx, -1);
    group_of_.resize(npx);  // set for the pixels described (evaluate)
    // Stretch of a pixel (the nearest stretch centre, the first of equals): it is described
    // with that stretch's map. The 8 (padded) squared distances side by side vectorise.
    alignas(32) double cx[8], cy[8];
    for (int k = 0; k < 8; ++k) {
      cx[k] = k < stretches ? centres[k].x() : std::numeric_limits<double>::infinity();
      cy[k] = k < stretches ? centres[k].y() : std::numeric_limits<double>::infinity();
    }
    auto stretch_of = [&cx, &cy](const Vec2& q) {
      const double px = q.x(), py = q.y();
      alignas(32) double d[8];
      for (int k = 0; k < 8; ++k) d[k] = (px - cx[k]) * (px - cx[k]) + (py - cy[k]) * (py - cy[k]);
      double m = d[0];
      for (int k = 1; k < 8; ++k) m = std::min(m, d[k]);
      int kb = 0;
      while (kb < 7 && d[kb] != m) ++kb;
      return kb;
    };
    // Describes the listed pixels (grouped by stretch) and sets their costs.
    auto evaluate = [&](const std::vector<std::size_t>& which) {
      for (int k = 0; k < stretches; ++k) group_[k].clear(), group_idx_[k].clear();
      for (std::size_t i : which) {
        const int k = stretch_of(seg->pixels[i]);
        group_of_[i] = k;
        group_[k].push_back(seg->pixels[i]);
        group_idx_[k].push_back(i);
      }
      for (int k = 0; k < stretches; ++k) {
        if (group_[k].empty()) continue;
        brief_.describe_many_affine(view.smoothed, group_[k], maps[k], gdescs_, gok_);
        for (std::size_t j = 0; j < group_[k].size(); ++j) {
          const std::size_t i = group_idx_[k][j];
          ok_[i] = gok_[j];
          if (ok_[i]) {
            costs_[i] = vision::Brief::distance(*refs[k], gdescs_[j]);
            ++out.diag.candidates;
          }
        }
      }
    };
    // Coarse to fine (coarse_stride s > 1): first every s-th pixel — along the segment for a
    // thin band, on an s×s lattice for a band widened by the pose uncertainty — then every
    // pixel within s − 1 (Chebyshev) of a coarse pixel whose cost could make it the best or
    // the second-best that decides uniqueness (≤ max_cost / uniqueness_ratio + margin).
    const int stride = o_.coarse_stride;
    if (stride <= 1) {
      which_.resize(npx);
      for (std::size_t i = 0; i < npx; ++i) which_[i] = i;
      evaluate(which_);
    } else {
      const Vec2 dir = seg->uv_far - seg->uv_near;
      const bool thin = !(out.diag.band_px >= stride);
      // A thin band is sampled on every s-th column for a shallow segment (|slope| < 1/2) and
      // on every s-th row otherwise: each band pixel is then within s − 1 of a coarse one,
      // and the rows' runs stay whole for the row-batched BRIEF (vision::Brief, 8 at a time).
      const bool by_rows = std::abs(dir.y()) >= 0.5 * std::abs(dir.x());
      // c mod s == 0, remembered for the last coordinate of each axis (consecutive pixels
      // share a row or a column, and the division is the loop's cost otherwise).
      struct Lattice {
        int stride, last = std::numeric_limits<int>::min();
        bool on = false;
        bool operator()(double c) {
          const int v = round_to_int(c);
          if (v != last) last = v, on = v % stride == 0;
          return on;
        }
      } lattice_x{stride}, lattice_y{stride};
      which_.clear();
      for (std::size_t i = 0; i < npx; ++i) {
        const Vec2& q = seg->pixels[i];
        const bool coarse = thin ? (by_rows ? lattice_y(q.y()) : lattice_x(q.x())) : (lattice_x(q.x()) && lattice_y(q.y()));
        if (coarse) which_.push_back(i);
      }
      evaluate(which_);
      // Index of every segment pixel, for the neighbourhoods.
      int y0 = std::numeric_limits<int>::max(), y1 = std::numeric_limits<int>::min();
      for (const Vec2& q : seg->pixels) y0 = std::min(y0, static_cast<int>(q.y())), y1 = std::max(y1, static_cast<int>(q.y()));
      // Per row, the x-range of the band's pixels; the index holds only those ranges (a long
      // diagonal band's bounding box is ~20× its pixel count).
      const int bh = y1 - y0 + 1;
      row_lo_.assign(bh, std::numeric_limits<int>::max());
      row_hi_.assign(bh, std::numeric_limits<int>::min());
      for (const Vec2& q : seg->pixels) {
        const int r = static_cast<int>(q.y()) - y0, x = static_cast<int>(q.x());
        row_lo_[r] = std::min(row_lo_[r], x), row_hi_[r] = std::max(row_hi_[r], x);
      }
      row_start_.resize(bh);
      std::size_t cells = 0;
      for (int r = 0; r < bh; ++r) {
        row_start_[r] = cells;
        if (row_lo_[r] <= row_hi_[r]) cells += static_cast<std::size_t>(row_hi_[r] - row_lo_[r] + 1);
      }
      index_.assign(cells, -1);
      for (std::size_t i = 0; i < npx; ++i) {
        const int r = static_cast<int>(seg->pixels[i].y()) - y0;
        index_[row_start_[r] + static_cast<std::size_t>(static_cast<int>(seg->pixels[i].x()) - row_lo_[r])] = static_cast<int>(i);
      }
      const double limit = o_.max_cost / o_.uniqueness_ratio + o_.coarse_margin_bits;
      refine_.clear();
      for (std::size_t i : which_) {
        if (costs_[i] < 0 || costs_[i] > limit) continue;
        const int cx = static_cast<int>(seg->pixels[i].x()), cy = static_cast<int>(seg->pixels[i].y());
        for (int y = std::max(cy - stride + 1, y0); y <= std::min(cy + stride - 1, y1); ++y) {
          const int r = y - y0;
          for (int x = std::max(cx - stride + 1, row_lo_[r]); x <= std::min(cx + stride - 1, row_hi_[r]); ++x) {
            const int j = index_[row_start_[r] + static_cast<std::size_t>(x - row_lo_[r])];
            if (j >= 0 && costs_[static_cast<std::size_t>(j)] < 0 && !ok_[static_cast<std::size_t>(j)]) {
              ok_[static_cast<std::size_t>(j)] = 2;  // queued (reset by evaluate)
              refine_.push_back(static_cast<std::size_t>(j));
            }
          }
        }
      }
      evaluate(refine_);
    }
    int best = -1, best_i = -1;
    for (std::size_t i = 0; i < npx; ++i) {
      if (costs_[i] < 0) continue;
      if (best < 0 || costs_[i] < best) {
        best = costs_[i];
        best_i = static_cast<int>(i);
      }
    }
    if (best_i < 0) {
      timings_.matching_ms += ms_since(t0);
      return finish(MatchStatus::kOutsideImage2);
    }
    const Mat2 best_map = maps[group_of_[best_i]];
    const Descriptor& best_ref = *refs[group_of_[best_i]];
    const Vec2 best_px = seg->pixels[best_i];
    // Uniqueness: the second-best is searched outside the best's basin. Pixels are binned by
    // their position along the segment; the cost profile (per-bin minimum, min-filtered over
    // ±1 bin against integer noise) is walked outwards from the best bin while it does not
    // decrease; bins inside that basin, and pixels within ±uniqueness_radius_px, are excluded.
    const Vec2 seg_o = seg->uv_near;
    Vec2 seg_d = seg->uv_far - seg->uv_near;
    seg_d = seg_d.norm() > 1e-9 ? Vec2(seg_d.normalized()) : Vec2(1, 0);
    int bmin = std::numeric_limits<int>::max(), bmax = std::numeric_limits<int>::min();
    // Only described pixels have a cost, so only they are binned (pixels without one would
    // leave their bins empty: the walk below stops at an empty bin either way).
    bins_.resize(npx);
    for (std::size_t i = 0; i < npx; ++i) {
      if (costs_[i] < 0) continue;
      bins_[i] = round_to_int((seg->pixels[i] - seg_o).dot(seg_d));
      bmin = std::min(bmin, bins_[i]);
      bmax = std::max(bmax, bins_[i]);
    }
    const int nb = bmax - bmin + 1;
    profile_.assign(nb, std::numeric_limits<int>::max());
    for (std::size_t i = 0; i < npx; ++i) {
      if (costs_[i] >= 0) profile_[bins_[i] - bmin] = std::min(profile_[bins_[i] - bmin], costs_[i]);
    }
    filtered_.resize(nb);
    for (int b = 0; b < nb; ++b) {
      int m = profile_[b];
      if (b > 0) m = std::min(m, profile_[b - 1]);
      if (b + 1 < nb) m = std::min(m, profile_[b + 1]);
      filtered_[b] = m;
    }
    const int bb = bins_[best_i] - bmin;
    int lo = bb, hi = bb;
    while (lo > 0 && filtered_[lo - 1] >= filtered_[lo] && filtered_[lo - 1] != std::numeric_limits<int>::max()) --lo;
    while (hi + 1 < nb && filtered_[hi + 1] >= filtered_[hi] && filtered_[hi + 1] != std::numeric_limits<int>::max()) ++hi;
    int second = -1;
    for (std::size_t i = 0; i < seg->pixels.size(); ++i) {
      if (costs_[i] < 0) continue;
      const Vec2 d = (seg->pixels[i] - best_px).cwiseAbs();
      if (std::max(d.x(), d.y()) <= o_.uniqueness_radius_px) continue;
      if (bins_[i] - bmin >= lo && bins_[i] - bmin <= hi) continue;
      if (second < 0 || costs_[i] < second) {
        second = costs_[i];
        out.diag.second_px = seg->pixels[i];
      }
    }
    out.diag.best_cost = best;
    out.diag.second_cost = second;
    out.diag.best_px = best_px;
    out.match.cost = best;
    out.match.uv_second = best_px;
    if (best > o_.max_cost) {
      timings_.matching_ms += ms_since(t0);
      return finish(MatchStatus::kNoMatch);
    }
    if (second >= 0 && best > o_.uniqueness_ratio * second) {
      timings_.matching_ms += ms_since(t0);
      return finish(MatchStatus::kAmbiguous);
    }
    Vec2 uv2 = best_px;
    if (o_.subpixel) uv2 = refine(best_ref, view.smoothed, best_px, best_map, best);
    if (o_.snap_to_segment && !(out.diag.band_px > o_.epsilon_px)) {
      // Known pose: the match lies on the projected ray; drop the across-segment offset.
      double dbest = std::numeric_limits<double>::infinity();
      Vec2 snapped = uv2;
      for (std::size_t k = 0; k + 1 < seg->polyline.size(); ++k) {
        const Vec2 a = seg->polyline[k], ab = seg->polyline[k + 1] - a;
        const double t = std::clamp((uv2 - a).dot(ab) / std::max(ab.squaredNorm(), 1e-300), 0.0, 1.0);
        const Vec2 q = a + t * ab;
        if ((q - uv2).norm() < dbest) dbest = (q - uv2).norm(), snapped = q;
      }
      uv2 = snapped;
    }
    out.match.uv_second = uv2;
    timings_.matching_ms += ms_since(t0);

    // Triangulation.
    t0 = Clock::now();
    TriangulationInput in;
    in.uv1 = f.uv;
    in.uv2 = uv2;
    in.pose1 = robot_.pose;
    in.pose2 = view.pose;
    in.pixel_sigma = o_.pixel_sigma;
    in.include_pose1_covariance = o_.include_robot_pose_covariance;
    const Triangulation tri = triangulate(cam1_, view.camera, in);
    timings_.triangulation_ms += ms_since(t0);
    if (!tri.ok) return finish(MatchStatus::kLowParallax);  // parallel rays
    out.match.p_w = tri.p_w;
    out.match.p_w_cov = tri.cov;
    out.match.parallax_rad = tri.parallax_rad;
    if (tri.behind) return finish(MatchStatus::kBehindCamera);
    if (tri.parallax_rad < o_.min_parallax_rad) return finish(MatchStatus::kLowParallax);
    return finish(MatchStatus::kInitialized);
  }

 private:
  /// σ of the projection of the hypothesised point across the segment due to the second
  /// camera's pose covariance: p_c2 = R̂ᵀ exp(−δθ)(P − ĉ − δp) ⇒ ∂p_c2/∂δp = −R̂ᵀ,
  /// ∂p_c2/∂δθ = R̂ᵀ [P − ĉ]×; Σ_uv = J Σ Jᵀ, σ⊥ = √(nᵀ Σ_uv n), n ⟂ the segment.
  double perpendicular_sigma(const FeatureRay& ray, const RayInterval& in, const Segment& seg, const PreparedView& view) const {
    const double s_mid = 0.5 * (1.0 / std::max(in.t0, 1e-9) + (std::isfinite(in.t1) ? 1.0 / in.t1 : 0.0));
    const Vec3 P = ray.at(s_mid > 1e-9 ? 1.0 / s_mid : 1e9);
    const Mat3 Rt = view.pose.T_w_c.rotation().transpose();
    const Vec3 v = P - view.pose.T_w_c.translation();
    Mat23 J_proj;
    Vec2 uv;
    if (!view.camera.project(Rt * v, uv, &J_proj)) return 0.0;
    Eigen::Matrix<double, 3, 6> J_pose;
    J_pose.leftCols<3>() = -Rt;
    J_pose.rightCols<3>() = Rt * geometry::skew(v);
    const Eigen::Matrix<double, 2, 6> J = J_proj * J_pose;
    const Mat2 S = J * view.pose.cov * J.transpose();
    Vec2 dir = seg.uv_far - seg.uv_near;
    if (!(dir.norm() > 1e-9)) return std::sqrt(std::max(S.eigenvalues().real().maxCoeff(), 0.0));
    dir.normalize();
    const Vec2 n(-dir.y(), dir.x());
    return std::sqrt(std::max(n.dot(S * n), 0.0));
  }

  /// Local map image 1 → image 2 at the depth of P_w (see the header); identity on failure.
  /// When the second view sees the feature at less than half_scale_below of the robot's scale
  /// (√|det A|) and the feature has a half-resolution descriptor, `half` is set and the map
  /// returned is from the half-resolution robot image (2·A).
  Mat2 predicted_map(const KeyframeFeature& f, const Vec3& P_w, const PreparedView& view, bool& half) const {
    half = false;
    const Vec2& uv1 = f.uv;
    const double z = (T_c1_w_ * P_w).z();
    constexpr double kStep = 2.0;  // px
    Vec3 r0, rx, ry;
    if (!(z > 0) || !cam1_.unproject(uv1, r0) || !cam1_.unproject(uv1 + Vec2(kStep, 0), rx) ||
        !cam1_.unproject(uv1 + Vec2(0, kStep), ry)) {
      return Mat2::Identity();
    }
    const geometry::SE3 T_c2_c1 = view.pose.T_w_c.inverse() * robot_.pose.T_w_c;
    Vec2 a, bx, by;
    if (!view.camera.project(T_c2_c1 * Vec3(z * r0), a) || !view.camera.project(T_c2_c1 * Vec3(z * rx), bx) ||
        !view.camera.project(T_c2_c1 * Vec3(z * ry), by)) {
      return Mat2::Identity();
    }
    Mat2 A;
    A.col(0) = (bx - a) / kStep;
    A.col(1) = (by - a) / kStep;
    if (f.has_descriptor_half && std::sqrt(std::abs(A.determinant())) < o_.half_scale_below) {
      half = true;
      A *= 2.0;
    }
    // Keep the patch reasonable: singular values within [1/4, 4] (else fall back to rotation).
    const Eigen::JacobiSVD<Mat2> svd(A);
    const double smax = svd.singularValues()(0), smin = svd.singularValues()(1);
    if (!(smin > 0.25) || !(smax < 4.0) || !(A.determinant() > 0)) {
      const double ang = std::atan2(A(1, 0), A(0, 0));
      A << std::cos(ang), -std::sin(ang), std::sin(ang), std::cos(ang);
    }
    return A;
  }

  Vec2 refine(const Descriptor& ref, const cv::Mat& smoothed, const Vec2& px, const Mat2& A, int c0) {
    const std::vector<Vec2> around{px + Vec2(-1, 0), px + Vec2(1, 0), px + Vec2(0, -1), px + Vec2(0, 1)};
    brief_.describe_many_affine(smoothed, around, A, rdescs_, rok_);
    if (!std::all_of(rok_.begin(), rok_.end(), [](std::uint8_t v) { return v != 0; })) return px;
    double c[4];
    for (int i = 0; i < 4; ++i) c[i] = vision::Brief::distance(ref, rdescs_[i]);
    return px + Vec2(parabola_offset(c[0], c0, c[1]), parabola_offset(c[2], c0, c[3]));
  }

  const RobotKeyframe& robot_;
  const geometry::Camera& cam1_;
  const CoopOptions& o_;
  const vision::Brief& brief_;
  CoopTimings& timings_;
  geometry::SE3 T_c1_w_;
  Vec3 c1_;
  std::vector<Descriptor> rdescs_, gdescs_;
  std::vector<std::uint8_t> ok_, rok_, gok_;
  std::array<std::vector<Vec2>, 8> group_;
  std::array<std::vector<std::size_t>, 8> group_idx_;
  std::vector<int> group_of_, bins_, profile_, filtered_;
  std::vector<int> costs_;
  std::vector<std::size_t> which_, refine_;
  std::vector<int> index_, row_lo_, row_hi_;
  std::vector<std::size_t> row_start_;
};

/// Runs fn(matcher, k) for k in [0, n) on up to `workers` threads, each with its own matcher
/// (scratch buffers, timings). The k are taken in any order, so fn writes only k's results;
/// the outcome for a k does not depend on which worker took it.
class MatcherPool {
 public:
  MatcherPool(FeatureMatcher& first, const RobotKeyframe& robot, const geometry::Camera& cam1, const CoopOptions& o,
              const vision::Brief& brief, int workers)
      : first_(first), timings_(static_cast<std::size_t>(std::max(workers - 1, 0))) {
    for (auto& t : timings_) extra_.push_back(std::make_unique<FeatureMatcher>(robot, cam1, o, brief, t));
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

/// View alignment (beyond the seed): the second camera's reported pose is uncertain, and its
/// error moves the projections of every feature in image 2 coherently (a rotation error by
/// nearly the same ~f·δθ everywhere). The most certain robot features (shortest depth
/// interval) are matched first in the band widened by the full pose covariance; each accepted
/// match m_i constrains the pose error ξ = [δp; δθ] across its projected ray only —
/// n_iᵀ(m_i − π(P_i)) = n_iᵀ·J_i·ξ, with P_i the point of the robot ray closest to the human
/// ray through m_i, n_i the normal of the projected ray there and J_i = ∂π(P_i)/∂ξ (across
/// the ray, the residual does not depend on the feature's depth). The MAP estimate under the
/// pose's own prior (its 6×6 covariance), with 3σ outlier rejection and the fit's residual
/// scale as pixel noise, gives the aligned pose (t = t̂ + δp, R = exp(δθ)·R̂) and its posterior
/// covariance. Every feature is then matched against the aligned view, in the band of the
/// remaining uncertainty, and triangulated with it.
/// When the view is left as it was, the outcomes of the alignment's matches are kept in
/// `unaligned` (by feature index) so that they are not computed twice.
void align_view(const RobotKeyframe& robot, MatcherPool& pool, PreparedView& view, const CoopOptions& o,
                ViewDiagnostics& vd, std::vector<std::optional<Outcome>>& unaligned) {
  unaligned.assign(robot.features.size(), std::nullopt);
  using Mat6d = Eigen::Matrix<double, 6, 6>;
  using Vec6v = Eigen::Matrix<double, 6, 1>;
  const Mat6d S = view.pose.cov;
  if (!(S.trace() > 0) || o.pose_band_k <= 0) return;
  const Vec3 c1 = robot.pose.T_w_c.translation();
  // Anchors first, then the most certain features.
  std::vector<std::pair<double, std::size_t>> order;
  for (std::size_t i = 0; i < robot.features.size(); ++i) {
    const auto ray = feature_ray(robot.features[i], c1, o.k_sigma);
    if (!ray) continue;
    order.emplace_back((robot.features[i].anchor ? 0.0 : 1e6) + (ray->t_hi - ray->t_lo) / ray->t_hat, i);
  }
  std::sort(order.begin(), order.end());
  if (static_cast<int>(order.size()) > o.align_features) order.resize(static_cast<std::size_t>(o.align_features));

  struct Row {
    Eigen::Matrix<double, 1, 6> J;
    double r;
  };
  std::vector<Row> rows;
  const Mat3 Rt = view.pose.T_w_c.rotation().transpose();
  const Vec3 c2 = view.pose.T_w_c.translation();
  // The alignment features' matches in the unaligned band (shared out among the workers).
  pool.run(order.size(), [&](FeatureMatcher& m, std::size_t k) {
    const std::size_t i = order[k].second;
    unaligned[i].emplace(m.run(robot.features[i], view));
  });
  for (const auto& [unused, i] : order) {
    (void)unused;
    const KeyframeFeature& f = robot.features[i];
    const Outcome& out = *unaligned[i];
    vd.align_candidates += out.diag.candidates;
    if (out.status != MatchStatus::kInitialized && out.status != MatchStatus::kLowParallax) continue;
    const auto ray = feature_ray(f, c1, o.k_sigma);
    Vec3 b;
    if (!ray || !view.camera.unproject(out.match.uv_second, b)) continue;
    const Vec3 d2 = view.pose.T_w_c.rotation() * b.normalized();
    // Closest point of the robot ray to the human ray through the match.
    const Vec3 w = ray->origin - c2;
    const double a = ray->dir.dot(ray->dir), bb = ray->dir.dot(d2), c = d2.dot(d2);
    const double den = a * c - bb * bb;
    if (!(std::abs(den) > 1e-12)) continue;
    const double t = (bb * d2.dot(w) - c * ray->dir.dot(w)) / den;
    if (!(t > 0)) continue;
    auto project = [&](double tt, Vec2& uv, Mat23* J) { return view.camera.project(Rt * (ray->at(tt) - c2), uv, J); };
    Vec2 uv, ua, ub;
    Mat23 Jp;
    if (!project(t, uv, &Jp) || !project(0.99 * t, ua, nullptr) || !project(1.01 * t, ub, nullptr)) continue;
    Vec2 dir = ub - ua;
    if (!(dir.norm() > 1e-9)) continue;
    dir.normalize();
    const Vec2 n(-dir.y(), dir.x());
    Eigen::Matrix<double, 3, 6> dPc;  // ∂P_c / ∂[δp; δθ]
    dPc.leftCols<3>() = -Rt;
    dPc.rightCols<3>() = Rt * geometry::skew(ray->at(t) - c2);
    rows.push_back({n.transpose() * Jp * dPc, n.dot(out.match.uv_second - uv)});
  }
  vd.align_matches = static_cast<int>(rows.size());
  const long long spent = vd.align_candidates;
  vd.align_candidates = 0;  // reused by the final pass unless the view changes
  if (static_cast<int>(rows.size()) < o.align_min_matches) return;

  // Prior information; a pose component with (near) zero variance is held fixed.
  const Eigen::SelfAdjointEigenSolver<Mat6d> es(0.5 * (S + S.transpose()));
  const double floor = 1e-12 * std::max(es.eigenvalues().maxCoeff(), 1e-300);
  const Mat6d info_prior = es.eigenvectors() * es.eigenvalues().cwiseMax(floor).cwiseInverse().asDiagonal() *
                           es.eigenvectors().transpose();
  std::vector<char> inlier(rows.size(), 1);
  Vec6v xi = Vec6v::Zero();
  Mat6d A = info_prior;
  double sigma = o.pixel_sigma;
  for (int pass = 0; pass < 3; ++pass) {
    A = info_prior;
    Vec6v g = Vec6v::Zero();
    for (std::size_t k = 0; k < rows.size(); ++k) {
      if (!inlier[k]) continue;
      A += rows[k].J.transpose() * rows[k].J / (sigma * sigma);
      g += rows[k].J.transpose() * rows[k].r / (sigma * sigma);
    }
    xi = A.ldlt().solve(g);
    // Residual scale of the fit (robust), never below the pixel noise; 3σ outliers out.
    std::vector<double> e;
    for (const auto& row : rows) e.push_back(std::abs(row.r - row.J.dot(xi)));
    std::vector<double> sorted = e;
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<long>(sorted.size() / 2), sorted.end());
    sigma = std::max(o.pixel_sigma, 1.4826 * sorted[sorted.size() / 2]);
    int kept = 0;
    for (std::size_t k = 0; k < rows.size(); ++k) kept += (inlier[k] = e[k] <= 3.0 * sigma) ? 1 : 0;
    vd.align_inliers = kept;
    if (kept < o.align_min_matches) return;  // no consistent correction: the view stays as reported
  }
  const Mat6d cov = A.inverse();
  unaligned.assign(robot.features.size(), std::nullopt);  // the view changes: match again
  vd.align_candidates = spent;
  view.pose.T_w_c = geometry::SE3(geometry::so3_exp(xi.tail<3>()) * view.pose.T_w_c.rotation(),
                                  view.pose.T_w_c.translation() + xi.head<3>());
  view.pose.cov = 0.5 * (cov + cov.transpose());
  vd.aligned = true;
  vd.rotation_correction = xi.tail<3>();
  vd.translation_correction = xi.head<3>();
  vd.align_residual_px = sigma;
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
  if (!(min_parallax_rad > 0.0 && min_parallax_rad < 3.14159265358979323846)) return "min_parallax must be in (0, 180) degrees";
  if (!(k_sigma > 0.0) || !std::isfinite(k_sigma)) return "k_sigma must be > 0";
  if (!(epsilon_px > 0.0) || !std::isfinite(epsilon_px)) return "epsilon_px must be > 0";
  if (brief.patch_size < 5 || brief.patch_size % 2 == 0) return "brief.patch_size must be odd and >= 5";
  if (max_cost < 0 || max_cost > vision::Brief::kBits) return "max_cost must be in [0, 256]";
  if (!(uniqueness_ratio > 0.0 && uniqueness_ratio <= 1.0)) return "uniqueness_ratio must be in (0, 1]";
  if (uniqueness_radius_px < 0) return "uniqueness_radius_px must be >= 0";
  if (!(pixel_sigma > 0.0) || !std::isfinite(pixel_sigma)) return "pixel_sigma must be > 0";
  if (max_pixels_per_feature < 1) return "max_pixels_per_feature must be >= 1";
  if (coarse_stride < 1 || coarse_stride > 4) return "coarse_stride must be in [1, 4]";
  if (coarse_margin_bits < 0) return "coarse_margin_bits must be >= 0";
  if (align_features < 1) return "align_features must be >= 1";
  if (align_min_matches < 3) return "align_min_matches must be >= 3";
  if (!(half_scale_below >= 0.0 && half_scale_below <= 1.0)) return "half_scale_below must be in [0, 1]";
  if (threads < 0 || threads > 64) return "threads must be in [0, 64]";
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
  const vision::Brief brief(options);
  const cv::Mat s = brief.smooth(robot.image);
  const cv::Mat sh = brief.smooth_half(robot.image);
  std::vector<std::size_t> failed;
  for (std::size_t i = 0; i < robot.features.size(); ++i) {
    KeyframeFeature& f = robot.features[i];
    Descriptor d;
    if (brief.describe(s, f.uv, 0.0, d)) {
      f.descriptor = d;
    } else {
      failed.push_back(i);
    }
    f.has_descriptor_half = f.uv.allFinite() && brief.describe_half(sh, f.uv, f.descriptor_half);
  }
  return failed;
}

LandmarkUpdate initialize(const RobotKeyframe& robot, const std::vector<HumanKeyframe>& views, const CoopOptions& options,
                          CoopDiagnostics* diagnostics) {
  return initialize(robot, views, std::vector<cv::Mat>{}, options, diagnostics);
}

LandmarkUpdate initialize(const RobotKeyframe& robot, const std::vector<HumanKeyframe>& views,
                          const std::vector<cv::Mat>& smoothed, const CoopOptions& options,
                          CoopDiagnostics* diagnostics) {
  const auto t_total = Clock::now();
  if (!smoothed.empty() && smoothed.size() != views.size()) {
    throw std::invalid_argument("initialize: " + std::to_string(smoothed.size()) + " smoothed images for " +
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
  // Regions, scores and ranking.
  auto t0 = Clock::now();
  std::vector<PreparedView> prepared;
  prepared.reserve(views.size());
  for (std::size_t v = 0; v < views.size(); ++v) {
    const HumanKeyframe& h = views[v];
    update.stamp = std::max(update.stamp, h.stamp);
    update.views.push_back(SecondView{h.human_id, h.seq, h.stamp, h.intrinsics, h.pose});
    PreparedView pv{geometry::Camera(h.intrinsics), h.pose, {}, {}};
    if (h.image.empty() || h.image.type() != CV_8UC1 || h.image.cols != h.intrinsics.width ||
        h.image.rows != h.intrinsics.height) {
      throw std::invalid_argument("human keyframe " + std::to_string(v) + ": image must be CV_8UC1 of " +
                                  std::to_string(h.intrinsics.width) + "x" + std::to_string(h.intrinsics.height));
    }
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
  std::stable_sort(diag.view_order.begin(), diag.view_order.end(),
                   [&](int a, int b) { return diag.views[a].score > diag.views[b].score; });
  diag.timings.region_ms = ms_since(t0);

  // Smooth each non-empty view's image once.
  t0 = Clock::now();
  for (int v : diag.view_order) {
    const cv::Mat* given = smoothed.empty() ? nullptr : &smoothed[static_cast<std::size_t>(v)];
    if (given && !given->empty() && given->size() != views[v].image.size()) {
      throw std::invalid_argument("initialize: smoothed image " + std::to_string(v) + " has the wrong size");
    }
    prepared[v].smoothed = given && !given->empty() ? *given : brief.smooth(views[v].image);
  }
  diag.timings.smoothing_ms = ms_since(t0);

  FeatureMatcher matcher(robot, cam1, options, brief, diag.timings);
  const std::size_t nf = robot.features.size();
  MatcherPool pool(matcher, robot, cam1, options, brief, effective_threads(options, static_cast<int>(nf)));
  std::vector<std::vector<std::optional<Outcome>>> cached(views.size());
  if (options.align_views) {
    for (int v : diag.view_order) {
      align_view(robot, pool, prepared[v], options, diag.views[v], cached[static_cast<std::size_t>(v)]);
      update.views[v].pose = prepared[v].pose;  // what the robot's EKF must use with these matches
    }
  }
  // Every feature against the ranked views. Once the views are aligned the features are
  // independent, so they are shared out among `threads` workers, each with its own matcher
  // (scratch buffers, timings); a feature's outcome does not depend on which worker took it.
  std::vector<Outcome> outcomes(nf);
  auto match_feature = [&](FeatureMatcher& m, std::size_t fi) {
    const KeyframeFeature& f = robot.features[fi];
    std::optional<Outcome> chosen;
    if (f.anchor) {
      // Alignment only: its diagnostics from the best view's alignment pass, if it took part.
      Outcome o;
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
      Outcome o = fi < c.size() && c[fi] ? std::move(*c[fi]) : m.run(f, prepared[v]);
      o.diag.view_index = v;
      if (o.status == MatchStatus::kInitialized) o.match.view_index = v;
      if (!chosen || progress(o.status) > progress(chosen->status)) chosen = std::move(o);
      if (chosen->status == MatchStatus::kInitialized) break;
    }
    if (!chosen) {
      // No view with a common region: the feature is outside every (empty) common region,
      // unless its own data are invalid.
      Outcome o;
      o.diag.id = f.id;
      o.match.feature_id = f.id;
      const bool valid = f.uv.allFinite() && cam1.in_image(f.uv) && feature_ray(f, robot.pose.T_w_c.translation(), options.k_sigma);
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
  for (Outcome& o : outcomes) {
    diag.status_counts[static_cast<int>(o.status)]++;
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
