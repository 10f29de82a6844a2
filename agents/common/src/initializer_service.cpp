#include "parallax/agent/initializer_service.hpp"

#include <algorithm>
#include <chrono>
#include <stdexcept>

namespace parallax::initializer {

InitializerService::InitializerService(ServiceOptions options) : options_(std::move(options)) {
  if (auto err = options_.coop.validate(); !err.empty()) throw std::invalid_argument("coop." + err);
  if (options_.history_per_human < 1) throw std::invalid_argument("history_per_human must be ≥ 1");
  if (options_.max_humans < 1) throw std::invalid_argument("max_humans must be ≥ 1");
  if (options_.max_bytes_per_human < 1) throw std::invalid_argument("max_bytes_per_human must be ≥ 1");
  if (options_.max_views < 1) throw std::invalid_argument("max_views must be ≥ 1");
  if (auto err = options_.corruption.validate(); !err.empty()) throw std::invalid_argument(err);
  if (options_.causal && options_.causal_cap_per_human < options_.history_per_human) {
    throw std::invalid_argument("causal_cap_per_human must be ≥ history_per_human");
  }
}

std::size_t InitializerService::held_bytes(const HumanKeyframe& kf, const coop::ViewImage& image) {
  auto mat = [](const cv::Mat& m) { return m.empty() ? std::size_t{0} : m.total() * m.elemSize(); };
  const bool shared = !kf.image.empty() && kf.image.data == image.gray.data;
  return sizeof(HumanKeyframe) + mat(kf.image) + (shared ? 0 : mat(image.gray)) + mat(image.smoothed);
}

InitializerService::Added InitializerService::add_human_keyframe(HumanKeyframe kf) {
  auto found = history_.find(kf.human_id);
  const auto holding = std::count_if(history_.begin(), history_.end(), [](const auto& e) { return !e.second.empty(); });
  if ((found == history_.end() || found->second.empty()) && holding >= options_.max_humans) {
    ++counters_.human_refused_too_many;
    return Added::kTooManyHumans;
  }
  if (found != history_.end()) {
    for (const auto& held : found->second) {
      if (held.kf.seq == kf.seq) {
        ++counters_.human_duplicates;
        return Added::kDuplicate;
      }
    }
  }
  auto image = std::make_shared<const coop::ViewImage>(coop::prepare_view_image(kf.image, options_.coop));
  const std::size_t bytes = held_bytes(kf, *image);
  if (bytes > options_.max_bytes_per_human) {
    ++counters_.human_refused_too_large;
    return Added::kTooLarge;
  }
  auto& h = history_[kf.human_id];
  // Keep the history sorted by seq (out-of-order arrival is harmless).
  auto pos = std::upper_bound(h.begin(), h.end(), kf.seq, [](KeyframeSeq s, const Held& x) { return s < x.kf.seq; });
  h.insert(pos, Held{std::move(kf), std::move(image), {}, bytes});
  if (options_.causal) {
    evict_causal();
  } else {
    while (static_cast<int>(h.size()) > options_.history_per_human) h.pop_front();
  }
  enforce_budget(h);
  ++counters_.human_keyframes;
  return Added::kAdded;
}

void InitializerService::enforce_budget(std::deque<Held>& h) {
  std::size_t total = 0;
  for (const auto& held : h) total += held.bytes;
  while (total > options_.max_bytes_per_human && h.size() > 1) {
    total -= h.front().bytes;
    h.pop_front();
    ++counters_.human_budget_dropped;
  }
}

std::size_t InitializerService::history_bytes(AgentId human_id) const {
  const auto it = history_.find(human_id);
  std::size_t total = 0;
  if (it != history_.end())
    for (const auto& held : it->second) total += held.bytes;
  return total;
}

void InitializerService::evict_causal() {
  // Every known robot's next keyframe has stamp ≥ its latest, so with t_min the smallest of
  // those, what any of them can select is among the newest history_per_human keyframes with
  // stamp ≤ t_min, and newer ones. Older ones go. No robot heard from yet: only the cap.
  std::optional<TimestampNs> t_min;
  for (const auto& [robot, t] : robot_stamp_) t_min = t_min ? std::min(*t_min, t) : t;
  for (auto& [id, h] : history_) {
    if (t_min) {
      int selectable_old = 0;
      for (const auto& held : h) selectable_old += held.kf.stamp <= *t_min;
      while (selectable_old > options_.history_per_human && !h.empty() && h.front().kf.stamp <= *t_min) {
        h.pop_front();
        --selectable_old;
      }
    }
    while (static_cast<int>(h.size()) > options_.causal_cap_per_human) {
      h.pop_front();
      ++counters_.causal_cap_dropped;
    }
  }
}

void InitializerService::drop_human(AgentId human_id) {
  history_.erase(human_id);
}

std::optional<TimestampNs> InitializerService::latest_stamp(AgentId human_id) const {
  auto it = history_.find(human_id);
  if (it == history_.end() || it->second.empty()) return std::nullopt;
  TimestampNs latest = it->second.front().kf.stamp;
  for (const auto& held : it->second) latest = std::max(latest, held.kf.stamp);
  return latest;
}

std::vector<AgentId> InitializerService::humans() const {
  std::vector<AgentId> ids;
  for (const auto& [id, h] : history_) ids.push_back(id);
  return ids;
}

std::size_t InitializerService::history_size(AgentId human_id) const {
  auto it = history_.find(human_id);
  return it == history_.end() ? 0 : it->second.size();
}

const HumanKeyframe* InitializerService::find(AgentId human_id, KeyframeSeq seq) const {
  const auto it = history_.find(human_id);
  if (it == history_.end()) return nullptr;
  for (const auto& held : it->second) {
    if (held.kf.seq == seq) return &held.kf;
  }
  return nullptr;
}

std::optional<PoseWithCovariance> InitializerService::alignment(AgentId human_id, KeyframeSeq seq,
                                                                AgentId robot_id) const {
  const auto it = history_.find(human_id);
  if (it == history_.end()) return std::nullopt;
  for (const auto& held : it->second) {
    if (held.kf.seq != seq) continue;
    const auto a = held.aligned.find(robot_id);
    if (a == held.aligned.end()) return std::nullopt;
    return a->second;
  }
  return std::nullopt;
}

LandmarkUpdate InitializerService::process(const RobotKeyframe& kf, TimestampNs now_ns,
                                           coop::CoopDiagnostics* diagnostics, std::vector<FeatureId>* corrupted) {
  if (corrupted) corrupted->clear();
  ++counters_.robot_keyframes;
  const auto t0 = std::chrono::steady_clock::now();
  struct Candidate {
    Held* held;
    const HumanKeyframe* kf;
    std::shared_ptr<const coop::ViewImage> image;
    double score;
  };
  std::vector<Candidate> candidates;
  const TimestampNs window = from_seconds(options_.time_window_s);
  if (options_.causal) {
    auto& t = robot_stamp_[kf.robot_id];
    t = std::max(t, kf.stamp);
  }
  for (auto& [id, h] : history_) {
    // Causal: per human, only the newest history_per_human keyframes with stamp ≤ the robot's.
    int causal_left = options_.history_per_human;
    for (auto it = h.rbegin(); it != h.rend(); ++it) {
      Held& held = *it;
      const HumanKeyframe& hk = held.kf;
      if (options_.causal) {
        if (hk.stamp > kf.stamp) continue;
        if (causal_left-- <= 0) break;
      }
      if (options_.time_window_s > 0 && (hk.stamp > kf.stamp || hk.stamp < kf.stamp - window)) continue;
      const double s = coop::view_score(kf, hk.intrinsics, hk.pose.T_w_c, options_.coop);
      if (s > 0) candidates.push_back({&held, &hk, held.image, s});
    }
  }
  // Best score first; ties by newest stamp, then human id (deterministic order).
  std::sort(candidates.begin(), candidates.end(), [](const Candidate& a, const Candidate& b) {
    if (a.score != b.score) return a.score > b.score;
    if (a.kf->stamp != b.kf->stamp) return a.kf->stamp > b.kf->stamp;
    return a.kf->human_id < b.kf->human_id;
  });
  if (static_cast<int>(candidates.size()) > options_.max_views) candidates.resize(options_.max_views);
  counters_.last_selection_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();

  LandmarkUpdate update;
  if (candidates.empty()) {
    ++counters_.no_candidate;
    update.robot_id = kf.robot_id;
    update.keyframe_seq = kf.seq;
    for (const auto& f : kf.features) {
      LandmarkMatch m;
      m.feature_id = f.id;
      m.status = MatchStatus::kOutsideCommonRegion;
      update.matches.push_back(m);
    }
    if (diagnostics) *diagnostics = coop::CoopDiagnostics{};
  } else {
    std::vector<HumanKeyframe> views;
    std::vector<std::shared_ptr<const coop::ViewImage>> images;
    std::vector<char> had_kept;
    views.reserve(candidates.size());
    for (const auto& c : candidates) {
      views.push_back(*c.kf);
      images.push_back(c.image);
      had_kept.push_back(0);
      if (!options_.remember_alignment) continue;
      const auto kept = c.held->aligned.find(kf.robot_id);
      if (kept != c.held->aligned.end()) {
        views.back().pose = kept->second;
        had_kept.back() = 1;
        ++counters_.aligned_reused;
      }
    }
    coop::CoopDiagnostics local;
    coop::CoopDiagnostics& diag = diagnostics ? *diagnostics : local;
    update = coop::initialize(kf, views, images, options_.coop, &diag);
    // The human's own report (a kept alignment replaced views[v].pose above): the robot's
    // prior on the view's pose error, independent of its own features.
    for (std::size_t v = 0; v < candidates.size() && v < update.views.size(); ++v)
      update.views[v].reported = candidates[v].kf->pose;
    if (options_.corruption.fraction > 0) {
      const auto ids = coop::corrupt_matches(update, kf, diag, options_.corruption);
      counters_.corrupted += static_cast<long long>(ids.size());
      if (corrupted) *corrupted = ids;
    }
    // Only the first alignment is kept: a later one starts from it (its posterior is that
    // keyframe's prior), and keeping that too would count the first one's evidence again at
    // every step.
    for (std::size_t v = 0; v < candidates.size() && v < diag.views.size(); ++v) {
      if (!diag.views[v].aligned) continue;
      ++counters_.alignments;
      if (options_.remember_alignment && !had_kept[v]) candidates[v].held->aligned[kf.robot_id] = update.views[v].pose;
    }
  }
  if (options_.causal) evict_causal();
  update.stamp = now_ns;
  for (const auto& m : update.matches) ++counters_.status[static_cast<int>(m.status)];
  ++counters_.updates;
  return update;
}

}  // namespace parallax::initializer
