#include "initializer_node.hpp"

#include <algorithm>
#include <numbers>
#include <set>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sys/resource.h>

#include "parallax/agent/metrics.hpp"
#include "parallax/base/log.hpp"
#include "parallax/coop/draw.hpp"
#include "parallax/coop/scorer.hpp"
#include "parallax/dds/convert.hpp"
#include "parallax/dds/topics.hpp"

namespace parallax::initializer {

namespace {
constexpr dds::AttachToken kTokenRobot{1}, kTokenHuman{2}, kTokenShutdown{3};

}  // namespace

InitializerNode::InitializerNode(NodeOptions options, dds::ShutdownSignal& shutdown)
    : options_(std::move(options)),
      shutdown_(shutdown),
      service_(options_.config.service),
      participant_(options_.domain),
      status_(&participant_, AgentRole::kInitializer, options_.id, options_.name, options_.status_stdout),
      robot_topic_(participant_, dds::kRobotKeyframeTopic),
      human_topic_(participant_, dds::kHumanKeyframeTopic),
      update_topic_(participant_, dds::kLandmarkUpdateTopic),
      robot_reader_(participant_, robot_topic_, dds::robot_keyframe_qos()),
      // Deeper reader history than the writers' transient-local depth: a burst of human
      // keyframes (deterministic mode) is never overwritten before it is taken.
      human_reader_(participant_, human_topic_, dds::human_keyframe_qos().history_keep_last(256),
                    [this](const dds::StatusEvent& e) {
                      // Cyclone 0.10 leaves the instance "alive" when a lease expires: the
                      // liveliness event is the signal that a human process is gone.
                      if (e.kind == dds::StatusKind::kLivelinessChanged && e.change != 0) {
                        std::lock_guard lock(lost_mu_);
                        (e.change < 0 ? lost_writers_ : regained_writers_).push_back(e.handle);
                      }
                    }) {
  if (!options_.out_dir.empty()) {
    std::filesystem::create_directories(options_.out_dir);
    matches_csv_ = OutFile::streaming(options_.out_dir / "matches.csv");
    matches_csv_
        << "robot_id,keyframe_seq,human_id,human_seq,feature_id,status,u2,v2,cost,parallax_deg,x,y,z,corrupted\n";
    matches_csv_.flush();
  }
}

InitializerNode::~InitializerNode() = default;

void InitializerNode::take_human_keyframes() {
  while (true) {
    auto samples = human_reader_.take(16);
    if (samples.empty()) return;
    for (auto& s : samples) {
      if (!s.info.valid_data) {
        // No live writer (a lease expired or the process ended): the history waits
        // human_grace_s for the human to come back (a paused process), as on a liveliness loss.
        if (s.info.instance_state != dds::InstanceState::kAlive) schedule_drop(s.data->human_id, "no live writer");
        continue;
      }
      if (!s.rejected.empty()) {
        ++rejected_total_;
        ++rejected_["human_keyframe." + agent::rejection_key(s.rejected)];
        log().warn("rejected a human keyframe: {}", s.rejected);
        continue;
      }
      auto decoded = dds::from_msg(*s.data);
      if (!decoded.ok()) {
        ++rejected_total_;
        ++rejected_[std::string("human_keyframe.") + agent::rejection_key(decoded.reason())];
        log().warn("rejected a human keyframe (human {} seq {}): {}", s.data->human_id, s.data->seq, decoded.reason());
        continue;
      }
      human_writers_[s.info.publication_handle] = decoded.value().human_id;
      if (drop_at_.erase(decoded.value().human_id)) {
        ++humans_back_;
        log().info("human {} is back: its history is kept", decoded.value().human_id);
      }
      const AgentId id = decoded.value().human_id;
      const KeyframeSeq seq = decoded.value().seq;
      switch (service_.add_human_keyframe(std::move(decoded.value()))) {
        case initializer::InitializerService::Added::kAdded: break;
        case initializer::InitializerService::Added::kDuplicate: ++duplicates_; break;
        case initializer::InitializerService::Added::kTooLarge:
          refuse_human(id, seq, "over memory budget",
                       fmt::format("alone over initializer.history_mb_per_human ({} MB)",
                                   options_.config.service.max_bytes_per_human >> 20));
          break;
        case initializer::InitializerService::Added::kTooManyHumans:
          refuse_human(
              id, seq, "too many humans",
              fmt::format("{} humans already held (initializer.max_humans)", options_.config.service.max_humans));
          break;
      }
    }
  }
}

void InitializerNode::refuse_human(AgentId id, KeyframeSeq seq, const std::string& key, const std::string& why) {
  ++rejected_total_;
  ++rejected_["human_keyframe." + key];
  log().warn("refused a human keyframe (human {} seq {}): {}", id, seq, why);
}

void InitializerNode::take_robot_keyframes() {
  while (true) {
    auto samples = robot_reader_.take(16);
    if (samples.empty()) return;
    for (auto& s : samples) {
      if (!s.info.valid_data) continue;  // a robot went away: nothing to keep for it
      if (!s.rejected.empty()) {
        ++rejected_total_;
        ++rejected_["robot_keyframe." + agent::rejection_key(s.rejected)];
        log().warn("rejected a robot keyframe: {}", s.rejected);
        continue;
      }
      auto decoded = dds::from_msg(*s.data);
      if (!decoded.ok()) {
        ++rejected_total_;
        ++rejected_[std::string("robot_keyframe.") + agent::rejection_key(decoded.reason())];
        log().warn("rejected a robot keyframe (robot {} seq {}): {}", s.data->robot_id, s.data->seq, decoded.reason());
        continue;
      }
      RobotKeyframe& kf = decoded.value();
      // A keyframe the configured scorer cannot read (a robot configured for another
      // matcher) is refused, counted by reason, rather than matched with nothing.
      if (const std::string why = coop::scorer_input_problem(kf, options_.config.service.coop); !why.empty()) {
        ++rejected_total_;
        ++rejected_[std::string("robot_keyframe.") + agent::rejection_key(why)];
        log().warn("rejected a robot keyframe (robot {} seq {}): {}", kf.robot_id, kf.seq, why);
        continue;
      }
      auto& link = ensure_writer(kf.robot_id);
      const bool queued = std::any_of(pending_.begin(), pending_.end(), [&](const Pending& p) {
        return p.kf.robot_id == kf.robot_id && p.kf.seq == kf.seq;
      });
      if (link.served.count(kf.seq) || queued) {
        ++duplicates_;
        continue;
      }
      pending_.push_back({std::move(kf), std::chrono::steady_clock::now()});
      max_backlog_ = std::max(max_backlog_, pending_.size());
    }
  }
}

void InitializerNode::schedule_drop(AgentId id, const char* why) {
  if (drop_at_.count(id)) return;  // already waiting
  ++humans_lost_;
  const double grace = options_.config.human_grace_s;
  log().warn("human {} paused or gone ({}): its {} keyframes are kept {} s for it to come back", id, why,
             service_.history_size(id), grace);
  drop_at_[id] = std::chrono::steady_clock::now() +
                 std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(grace));
}

void InitializerNode::drop_vanished_humans() {
  std::vector<dds::InstanceHandle> lost, regained;
  {
    std::lock_guard lock(lost_mu_);
    lost.swap(lost_writers_);
    regained.swap(regained_writers_);
  }
  const auto now = std::chrono::steady_clock::now();
  for (const auto h : regained) {
    auto it = human_writers_.find(h);
    if (it != human_writers_.end() && drop_at_.erase(it->second)) {
      ++humans_back_;
      log().info("human {} regained liveliness (a paused process): its history is kept", it->second);
    }
  }
  for (const auto h : lost) {
    auto it = human_writers_.find(h);
    if (it == human_writers_.end()) continue;  // a robot's writer, or a human never heard from
    schedule_drop(it->second, "liveliness lost");
  }
  for (auto it = drop_at_.begin(); it != drop_at_.end();) {
    if (now < it->second) {
      ++it;
      continue;
    }
    const AgentId id = it->first;
    log().warn("human {} not back after {} s: dropping its {} keyframes", id, options_.config.human_grace_s,
               service_.history_size(id));
    service_.drop_human(id);
    ++humans_dropped_;
    std::erase_if(human_writers_, [id](const auto& w) { return w.second == id; });
    it = drop_at_.erase(it);
  }
}

bool InitializerNode::ready(const Pending& p) const {
  if (!options_.deterministic) return true;
  const auto waited = std::chrono::steady_clock::now() - p.received;
  if (waited > std::chrono::duration<double>(options_.config.deterministic_wait_s)) {
    log().warn("robot {} keyframe {}: human coverage not complete after {:.1f} s, serving anyway", p.kf.robot_id,
               p.kf.seq, options_.config.deterministic_wait_s);
    return true;
  }
  for (AgentId h : service_.humans()) {
    const auto latest = service_.latest_stamp(h);
    if (latest && *latest < p.kf.stamp) return false;
  }
  return true;
}

InitializerNode::RobotLink& InitializerNode::ensure_writer(AgentId robot) {
  auto& link = robots_[robot];
  if (!link.writer) {
    link.publisher =
        std::make_unique<dds::Publisher>(participant_, std::vector<std::string>{dds::robot_partition(robot)});
    link.writer = std::make_unique<dds::Writer<parallax_LandmarkUpdate>>(*link.publisher, update_topic_,
                                                                         dds::landmark_update_qos());
    link.writer_created = std::chrono::steady_clock::now();
  }
  return link;
}

dds::Writer<parallax_LandmarkUpdate>& InitializerNode::update_writer(AgentId robot) {
  auto& link = ensure_writer(robot);
  // The update stream is volatile: the first write waits for the robot's reader, at most 2 s
  // after the writer was created (discovery has been running since its first keyframe came).
  if (link.writer->status().matched_readers == 0) {
    const auto left = std::chrono::seconds(2) - (std::chrono::steady_clock::now() - link.writer_created);
    if (left <= std::chrono::steady_clock::duration::zero() ||
        !link.writer->wait_for_readers(1, std::chrono::duration_cast<dds::Duration>(left))) {
      if (!link.warned_unmatched)
        log().warn("robot {}: no landmark-update reader matched yet; publishing anyway", robot);
      link.warned_unmatched = true;
    }
  }
  return *link.writer;
}

void InitializerNode::serve(Pending& p) {
  const auto t0 = std::chrono::steady_clock::now();
  coop::CoopDiagnostics diag;
  std::vector<FeatureId> corrupted;
  LandmarkUpdate update = service_.process(p.kf, agent::wall_now_ns(), &diag, &corrupted);
  const std::set<FeatureId> corrupted_set(corrupted.begin(), corrupted.end());
  const auto t1 = std::chrono::steady_clock::now();
  update_writer(p.kf.robot_id).write(*dds::to_msg(update));
  auto& link = robots_[p.kf.robot_id];
  link.served.insert(p.kf.seq);
  ++link.keyframes;
  service_ms_.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
  wait_ms_.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - p.received).count());
  int matched = 0;
  for (std::size_t i = 0; i < update.matches.size(); ++i) {
    const LandmarkMatch& m = update.matches[i];
    if (m.status == MatchStatus::kInitialized) ++matched;
    if (!matches_csv_.is_open()) continue;
    // The view that decided the feature's status (the matched one, or the one where it got
    // furthest), so the evaluator can judge rejections too; none when no view was tried.
    const int vi = m.view_index >= 0 ? m.view_index : (i < diag.features.size() ? diag.features[i].view_index : -1);
    const SecondView* v =
        vi >= 0 && vi < static_cast<int>(update.views.size()) ? &update.views[static_cast<std::size_t>(vi)] : nullptr;
    // Unmatched features have no second view: its ids are written as -1.
    matches_csv_ << update.robot_id << ',' << update.keyframe_seq << ',' << (v ? v->agent_id : -1) << ','
                 << (v ? v->seq : -1) << ',' << m.feature_id << ',' << to_string(m.status);
    if (m.status == MatchStatus::kInitialized || m.status == MatchStatus::kLowParallax ||
        m.status == MatchStatus::kBehindCamera) {
      matches_csv_.print(",{:.3f},{:.3f},{:.4g},{:.4f},{:.6f},{:.6f},{:.6f},{:d}\n", m.uv_second.x(), m.uv_second.y(),
                         m.cost, m.parallax_rad * 180.0 / std::numbers::pi, m.p_w.x(), m.p_w.y(), m.p_w.z(),
                         corrupted_set.count(m.feature_id) ? 1 : 0);
    } else {
      matches_csv_ << ",nan,nan,nan,nan,nan,nan,nan,0\n";
    }
  }
  if (matches_csv_.is_open()) matches_csv_.flush();  // the keyframe's rows, whole
  features_matched_ += matched;
  if (matched > picture_.initialized && !p.kf.image.empty() && !options_.out_dir.empty()) {
    keep_picture(p.kf, update, diag);
  }
  const auto& tm = diag.timings;
  log().debug(
      "robot {} keyframe {}: {} features, {} initialized, {} views, {:.2f} ms (selection {:.2f}, region {:.2f}, "
      "segments {:.2f}, smoothing {:.2f}, matching {:.2f}, triangulation {:.2f}); {} segment pixels, {} descriptors",
      update.robot_id, update.keyframe_seq, update.matches.size(), matched, update.views.size(), service_ms_.back(),
      service_.counters().last_selection_ms, tm.region_ms, tm.segments_ms, tm.smoothing_ms, tm.matching_ms,
      tm.triangulation_ms, diag.total_pixels, diag.total_candidates);
  selection_ms_.push_back(service_.counters().last_selection_ms);
  matching_ms_.push_back(tm.total_ms);
}

void InitializerNode::keep_picture(const RobotKeyframe& kf, const LandmarkUpdate& update,
                                   const coop::CoopDiagnostics& diag) {
  const int view = coop::best_view(update);
  if (view < 0) return;
  const SecondView& sv = update.views[static_cast<std::size_t>(view)];
  const HumanKeyframe* human = service_.find(sv.agent_id, sv.seq);
  if (!human) return;
  int initialized = 0;
  for (const auto& m : update.matches) initialized += m.status == MatchStatus::kInitialized && m.view_index == view;
  if (initialized <= picture_.initialized) return;
  const std::string caption =
      fmt::format("robot {} keyframe {}  |  human {} keyframe {}  |  {} of {} features initialized in this view",
                  kf.robot_id, kf.seq, sv.agent_id, sv.seq, initialized, kf.features.size());
  try {
    const cv::Mat canvas = coop::draw_match(kf, *human, view, update, diag, caption);
    // Encoded in memory, written beside and renamed: a reader (the report) never sees half a file.
    std::vector<std::uint8_t> png;
    if (!cv::imencode(".png", canvas, png, {cv::IMWRITE_PNG_COMPRESSION, 1})) {
      log().warn("cannot encode the match picture");
      return;
    }
    write_file_atomic(options_.out_dir / "match.png",
                      std::string_view(reinterpret_cast<const char*>(png.data()), png.size()));
  } catch (const std::exception& e) {
    log().warn("match picture for robot {} keyframe {} not drawn: {}", kf.robot_id, kf.seq, e.what());
    return;
  }
  picture_ = Picture{initialized, kf.robot_id, sv.agent_id, kf.seq, sv.seq};
}

int InitializerNode::run() {
  status_.claim_id();
  status_.status().state = "running";
  status_.publish(true);
  log().info("initializer {} serving on domain {} ({} human keyframes per human, {} views per robot keyframe{})",
             options_.id, options_.domain, options_.config.service.history_per_human, options_.config.service.max_views,
             options_.deterministic ? ", deterministic" : "");

  dds::WaitSet ws;
  dds::ReadCondition rc_robot(robot_reader_), rc_human(human_reader_);
  ws.attach(rc_robot, kTokenRobot);
  ws.attach(rc_human, kTokenHuman);
  ws.attach(shutdown_.guard(), kTokenShutdown);
  while (!shutdown_.requested()) {
    ws.wait(std::chrono::milliseconds(pending_.empty() ? 200 : 10));
    take_human_keyframes();
    drop_vanished_humans();
    take_robot_keyframes();
    while (!pending_.empty() && !shutdown_.requested()) {
      if (!ready(pending_.front())) break;
      serve(pending_.front());
      pending_.pop_front();
      take_human_keyframes();  // keep the human reader drained between (slow) keyframes
      take_robot_keyframes();  // and the robot reader: pending_ is the true backlog
    }
    auto& st = status_.status();
    st.frames = service_.counters().robot_keyframes;
    st.features = features_matched_;
    st.updates_applied = service_.counters().updates;
    st.messages_rejected = rejected_total_;
    long long bytes = 0;
    for (const auto& [id, link] : robots_)
      bytes += link.writer ? static_cast<long long>(link.writer->bytes_written()) : 0;
    st.bytes_sent = bytes;
    status_.extra()["keyframes_received"] =
        service_.counters().robot_keyframes + static_cast<long long>(pending_.size());
    status_.extra()["human_keyframes"] = service_.counters().human_keyframes;
    status_.extra()["updates_sent"] = service_.counters().updates;
    status_.extra()["features_matched"] = features_matched_;
    status_.extra()["backlog"] = pending_.size();
    status_.publish();
    if (metrics_timer_.due()) write_metrics();
  }
  status_.status().state = "finished";
  status_.publish(true);
  if (matches_csv_.is_open()) matches_csv_.commit();
  write_metrics();
  log().info("initializer: {} robot keyframes served, {} features initialized, {} messages rejected",
             service_.counters().robot_keyframes, features_matched_, rejected_total_);
  if (service_.counters().causal_cap_dropped > 0) {
    log().warn(
        "deterministic mode: {} human keyframes dropped at the history cap ({} per human) while a robot could "
        "still select them; this run may not repeat exactly",
        service_.counters().causal_cap_dropped, service_.options().causal_cap_per_human);
  }
  return 0;
}

void InitializerNode::write_metrics() const {
  if (options_.out_dir.empty()) return;
  nlohmann::json j;
  j["agent"] = options_.name;
  j["role"] = "initializer";
  j["id"] = options_.id;
  const auto& c = service_.counters();
  j["robot_keyframes"] = c.robot_keyframes;
  j["human_keyframes"] = c.human_keyframes;
  j["updates_sent"] = c.updates;
  j["no_candidate_view"] = c.no_candidate;
  j["views_aligned"] = c.alignments;
  j["views_matched_against_kept_alignment"] = c.aligned_reused;
  j["causal_selection"] = service_.options().causal;
  j["causal_cap_dropped"] = c.causal_cap_dropped;
  j["history_budget_dropped"] = c.human_budget_dropped;  // oldest dropped at history_mb_per_human
  std::size_t held = 0;
  for (const AgentId h : service_.humans()) held += service_.history_bytes(h);
  j["history_mb_held"] = static_cast<double>(held) / (1 << 20);
  j["matches_corrupted"] = c.corrupted;  // fault injection (initializer.corrupt_fraction)
  j["corrupt_fraction"] = service_.options().corruption.fraction;
  j["duplicates_ignored"] = duplicates_ + c.human_duplicates;
  j["messages_rejected"] = rejected_total_;
  j["humans_liveliness_lost"] = humans_lost_;  // paused or gone
  j["humans_back"] = humans_back_;             // heard from again within human_grace_s
  j["humans_dropped"] = humans_dropped_;       // not back in time: history dropped
  j["rejected_by_reason"] = rejected_;
  j["max_backlog"] = max_backlog_;
  j["pending_at_exit"] = pending_.size();
  nlohmann::json status = nlohmann::json::object();
  for (int s = 0; s < kMatchStatusCount; ++s) status[to_string(static_cast<MatchStatus>(s))] = c.status[s];
  j["matches_by_status"] = status;
  if (picture_.initialized > 0) {
    j["match_picture"] = {
        {"file", "match.png"},        {"robot_id", picture_.robot},      {"keyframe_seq", picture_.keyframe},
        {"human_id", picture_.human}, {"human_seq", picture_.human_seq}, {"initialized", picture_.initialized}};
  }
  nlohmann::json per_robot = nlohmann::json::object();
  long long bytes = 0;
  nlohmann::json bytes_sent = nlohmann::json::object();
  for (const auto& [id, link] : robots_) {
    per_robot[std::to_string(id)] = link.keyframes;
    if (link.writer) bytes += static_cast<long long>(link.writer->bytes_written());
  }
  bytes_sent[dds::kLandmarkUpdateTopic] = bytes;
  j["keyframes_per_robot"] = per_robot;
  j["bytes_sent"] = bytes_sent;
  j["service_ms"] = agent::summarize(service_ms_);
  j["receipt_to_publish_ms"] = agent::summarize(wait_ms_);
  j["service_ms_samples"] = service_ms_;
  j["selection_ms"] = agent::summarize(selection_ms_);
  j["coop_initialize_ms"] = agent::summarize(matching_ms_);
  j["duration_s"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count();
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  j["cpu_s"] = ru.ru_utime.tv_sec + ru.ru_utime.tv_usec * 1e-6 + ru.ru_stime.tv_sec + ru.ru_stime.tv_usec * 1e-6;
  j["max_rss_mb"] = static_cast<double>(ru.ru_maxrss) / 1024.0;  // peak resident memory (Linux: KiB)
  agent::write_json(options_.out_dir / "metrics.json", j);
}

}  // namespace parallax::initializer
