#pragma once
/// The cooperative initializer service, without transport: it keeps a bounded history of
/// human keyframes per human and answers each robot keyframe with one LandmarkUpdate.
///
/// For a robot keyframe at time t, the candidate second views are the human keyframes in the
/// history with stamp in [t − time_window, t] (all of them when time_window_s ≤ 0). Each
/// candidate is scored with coop::view_score() (robot feature rays whose search interval
/// meets the common region); the best max_views with a non-empty common region are given to
/// coop::initialize(). No candidate with a common region: every feature is answered
/// kOutsideCommonRegion (the seed's objective 1: no matching is computed at all).
///
/// Alignment memory (remember_alignment, on by default): when coop::initialize() aligns a held
/// human keyframe's reported pose against a robot keyframe (CoopOptions::align_views), the
/// aligned pose and its posterior covariance are kept with that human keyframe, per robot, and
/// the next keyframes of the same robot are matched against them instead of the reported pose:
/// the band is narrower from the start, and a later keyframe that aligns again starts from the
/// kept estimate (its posterior is that keyframe's prior; only the first alignment is kept, so
/// its evidence is never counted more than twice). A live robot keyframe often carries too few uncertain
/// features to align on its own (coop: align_min_matches); this way it still profits from
/// an earlier keyframe's alignment. Per robot, because each robot's map has its own small frame
/// error and the alignment makes the human view consistent with that map.
///
/// Deterministic runs (ServiceOptions::causal): the candidates are chosen as in real time, so
/// that the same frames give the same updates however far ahead a human process runs.
///
/// Idempotent: a human keyframe (human_id, seq) already held is ignored; the node drops
/// duplicated robot keyframes before they get here. Each human image is prepared for the
/// scorer (coop::prepare_view_image) once, when it arrives, not once per robot keyframe it is
/// matched against.
#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <vector>

#include "parallax/coop/fault_injection.hpp"
#include "parallax/coop/initializer.hpp"
#include "parallax/types/keyframe.hpp"
#include "parallax/vision/brief.hpp"

namespace parallax::initializer {

struct ServiceOptions {
  coop::CoopOptions coop;
  int history_per_human = 16;      ///< human keyframes kept per human (oldest dropped)
  int max_views = 2;               ///< second views tried per robot keyframe
  double time_window_s = 0.0;      ///< ≤ 0: any held human keyframe is a candidate
  bool remember_alignment = true;  ///< keep aligned human poses per robot (see the file comment)
  /// Causal selection (deterministic runs, where a human may publish far ahead of a robot): a
  /// robot keyframe at t sees only what it would have seen in real time, per human the newest
  /// history_per_human keyframes with stamp ≤ t. The history then drops a keyframe only when no
  /// robot heard from can select it any more (their keyframe stamps only grow), and holds at
  /// most causal_cap_per_human keyframes per human.
  bool causal = false;
  int causal_cap_per_human = 64;       ///< ~1.5 MB each (image + smoothed float copy): ~100 MB per human
  coop::CorruptionOptions corruption;  ///< fault injection (coop/fault_injection.hpp); off by default
  /// Memory bounds against a stranger (or a misconfigured camera): a human's history is cut to
  /// max_bytes_per_human (oldest first, as the count cap) and a keyframe alone over it is
  /// refused; keyframes of humans beyond the first max_humans held are refused. The history
  /// therefore never holds more than max_humans × max_bytes_per_human.
  std::size_t max_bytes_per_human = std::size_t{256} << 20;
  int max_humans = 16;
};

struct ServiceCounters {
  long long robot_keyframes = 0;
  long long human_keyframes = 0;
  long long human_duplicates = 0;
  long long human_refused_too_large = 0;  ///< a keyframe alone over max_bytes_per_human
  long long human_refused_too_many = 0;   ///< from a human beyond max_humans
  long long human_budget_dropped = 0;     ///< dropped (oldest) to stay within max_bytes_per_human
  long long updates = 0;
  long long no_candidate = 0;    ///< robot keyframes without any human view with a common region
  long long alignments = 0;      ///< views aligned by coop::initialize()
  long long aligned_reused = 0;  ///< views matched against a kept alignment
  long long causal_cap_dropped = 0;
  long long corrupted = 0;  ///< matches replaced by fault injection  ///< causal mode: keyframes dropped at the cap
                            ///< while still selectable
  std::array<long long, kMatchStatusCount> status{};
  double last_selection_ms = 0.0;  ///< scoring the candidate views of the last keyframe
};

class InitializerService {
 public:
  /// Throws std::invalid_argument when options are invalid (message names the field).
  explicit InitializerService(ServiceOptions options);

  enum class Added { kAdded, kDuplicate, kTooLarge, kTooManyHumans };
  /// Adds a human keyframe, or says why not: (human_id, seq) already held, the keyframe alone
  /// over max_bytes_per_human, or a new human while max_humans are held.
  Added add_human_keyframe(HumanKeyframe kf);
  /// Bytes the history holds for a human (images, prepared images, the keyframe itself).
  std::size_t history_bytes(AgentId human_id) const;
  /// Forgets a human (its process vanished).
  void drop_human(AgentId human_id);
  /// Latest stamp held for a human, if any.
  std::optional<TimestampNs> latest_stamp(AgentId human_id) const;
  std::vector<AgentId> humans() const;
  std::size_t history_size(AgentId human_id) const;
  /// The held human keyframe (human_id, seq), or nullptr (never held, or already dropped).
  const HumanKeyframe* find(AgentId human_id, KeyframeSeq seq) const;
  /// The kept alignment of the held human keyframe (human_id, seq) for robot_id, if any.
  std::optional<PoseWithCovariance> alignment(AgentId human_id, KeyframeSeq seq, AgentId robot_id) const;

  /// One landmark update for the robot keyframe (exactly one match per feature).
  /// `corrupted` (optional) receives the feature ids fault injection corrupted.
  LandmarkUpdate process(const RobotKeyframe& kf, TimestampNs now_ns, coop::CoopDiagnostics* diagnostics = nullptr,
                         std::vector<FeatureId>* corrupted = nullptr);

  const ServiceCounters& counters() const { return counters_; }
  const ServiceOptions& options() const { return options_; }

 private:
  ServiceOptions options_;
  struct Held {
    HumanKeyframe kf;
    std::shared_ptr<const coop::ViewImage> image;   ///< prepared once on arrival
    std::map<AgentId, PoseWithCovariance> aligned;  ///< per robot (remember_alignment)
    std::size_t bytes = 0;                          ///< held_bytes() on arrival
  };
  static std::size_t held_bytes(const HumanKeyframe& kf, const coop::ViewImage& image);
  /// Drops a human's oldest keyframes while it holds more than max_bytes_per_human.
  void enforce_budget(std::deque<Held>& h);
  /// Causal mode: drops each human's keyframes that no known robot can select any more.
  void evict_causal();

  std::map<AgentId, std::deque<Held>> history_;
  std::map<AgentId, TimestampNs> robot_stamp_;  ///< causal mode: latest keyframe stamp per robot
  ServiceCounters counters_;
};

}  // namespace parallax::initializer
