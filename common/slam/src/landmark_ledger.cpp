#include "parallax/slam/landmark_ledger.hpp"

#include <algorithm>
#include <cmath>

#include "parallax/ekf/models.hpp"

namespace parallax::slam {

void LandmarkLedger::take(const SlamEvents& e, std::int64_t frame, const State* state) {
  for (const auto& b : e.born) {
    if (b.id < 0) continue;
    if (static_cast<std::size_t>(b.id) >= records_.size()) records_.resize(static_cast<std::size_t>(b.id) + 1);
    LandmarkRecord& r = records_[static_cast<std::size_t>(b.id)];
    r.id = b.id;
    r.known = b.known;
    r.birth_frame = frame;
    r.birth_uv = b.uv;
    if (!state) continue;
    const int i = state->find(b.id);
    if (i < 0) continue;
    if (state->features()[static_cast<std::size_t>(i)].param == FeatureParametrization::kInverseDepth) {
      const Vec6 y = state->inverse_depth(i);
      r.anchor_w = y.head<3>();
      r.ray_w = ekf::ray_direction(y(3), y(4));
    } else {
      r.anchor_w = state->r();
      r.ray_w = (state->point(i) - state->r()).normalized();
    }
  }
  for (const auto& d : e.deleted) {
    if (d.id < 0 || static_cast<std::size_t>(d.id) >= records_.size()) continue;
    LandmarkRecord& r = records_[static_cast<std::size_t>(d.id)];
    r.deleted_frame = frame;
    // Its estimate at removal, along the birth ray.
    if (d.p_w.allFinite()) {
      r.depth = r.ray_w.dot(d.p_w - r.anchor_w);
      r.depth_sigma = std::sqrt(std::max(0.0, r.ray_w.dot(d.p_w_cov * r.ray_w)));
    }
  }
  auto each = [&](const std::vector<SlamEvents::Coop>& v, auto&& fn) {
    for (const auto& c : v) {
      if (c.seq <= last_coop_seq_ || c.id < 0 || static_cast<std::size_t>(c.id) >= records_.size()) continue;
      fn(records_[static_cast<std::size_t>(c.id)], c);
    }
  };
  each(e.coop_applied, [](LandmarkRecord& r, const SlamEvents::Coop& c) {
    ++r.coop_updates;
    if (r.coop_frame < 0) r.coop_frame = c.frame;
  });
  each(e.coop_reverted, [](LandmarkRecord& r, const SlamEvents::Coop&) { ++r.coop_reverts; });
  for (const auto* v : {&e.coop_applied, &e.coop_reverted, &e.coop_confirmed}) {
    for (const auto& c : *v) last_coop_seq_ = std::max(last_coop_seq_, c.seq);
  }
}

void LandmarkLedger::refresh(const MonoSlam& slam, bool history) {
  const State& s = slam.state();
  const std::int64_t frame = slam.frame_index();
  for (int i = 0; i < s.feature_count(); ++i) {
    const auto& f = s.features()[static_cast<std::size_t>(i)];
    if (f.id < 0 || static_cast<std::size_t>(f.id) >= records_.size()) continue;
    LandmarkRecord& rec = records_[static_cast<std::size_t>(f.id)];
    if (f.param == FeatureParametrization::kInverseDepth) {
      const double rho = s.inverse_depth(i)(5);
      rec.depth = 1.0 / rho;
      rec.depth_sigma = s.sigma_rho(i) / (rho * rho);
      rec.anchor_w = s.inverse_depth(i).head<3>();
      rec.ray_w = ekf::ray_direction(s.inverse_depth(i)(3), s.inverse_depth(i)(4));
    } else {
      const Vec3 d = s.point(i) - rec.anchor_w;
      rec.depth = rec.ray_w.dot(d);
      rec.depth_sigma = std::sqrt(std::max(0.0, rec.ray_w.dot(s.point_covariance(i) * rec.ray_w)));
    }
    if (rec.converged_frame < 0 && rec.depth > 0 && rec.depth_sigma / rec.depth < converged_ratio_)
      rec.converged_frame = frame;
    const std::int64_t age = frame - rec.birth_frame;
    if (history && age < history_frames_ && static_cast<std::int64_t>(rec.history.size()) == age) {
      rec.history.emplace_back(rec.depth, rec.depth_sigma);
    }
  }
}

void LandmarkLedger::on_frame(const MonoSlam& slam) {
  if (!slam.initialized()) return;
  take(slam.events(), slam.frame_index(), &slam.state());
  refresh(slam, true);
}

void LandmarkLedger::on_cooperative(const MonoSlam& slam) {
  if (!slam.initialized()) return;
  const std::uint64_t before = last_coop_seq_;
  take(slam.pending_events(), slam.frame_index(), &slam.state());
  if (last_coop_seq_ != before) refresh(slam, false);
}

void LandmarkLedger::set_ground_truth_depth(FeatureId id, double depth) {
  if (id < 0 || static_cast<std::size_t>(id) >= records_.size() || !std::isfinite(depth)) return;
  records_[static_cast<std::size_t>(id)].gt_depth = depth;
}

}  // namespace parallax::slam
