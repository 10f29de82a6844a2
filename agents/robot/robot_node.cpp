#include "robot_node.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <thread>

#include "parallax/agent/metrics.hpp"
#include "parallax/base/log.hpp"
#include "parallax/dds/convert.hpp"
#include "parallax/dds/topics.hpp"
#include "parallax/slam/keyframe.hpp"

namespace parallax::robot {

namespace {
constexpr dds::AttachToken kTokenUpdate{1}, kTokenShutdown{2};
}  // namespace

struct RobotNode::Transport {
  dds::Participant participant;
  dds::Topic<parallax_RobotKeyframe> keyframe_topic;
  dds::Topic<parallax_LandmarkUpdate> update_topic;
  dds::Writer<parallax_RobotKeyframe> keyframe_writer;
  dds::Subscriber subscriber;  ///< this robot's partition only
  dds::Reader<parallax_LandmarkUpdate> update_reader;
  dds::WaitSet waitset;
  dds::ReadCondition update_ready;

  Transport(int domain, AgentId id, const dds::GuardCondition& shutdown)
      : participant(domain),
        keyframe_topic(participant, dds::kRobotKeyframeTopic),
        update_topic(participant, dds::kLandmarkUpdateTopic),
        keyframe_writer(participant, keyframe_topic, dds::robot_keyframe_qos()),
        subscriber(participant, {dds::robot_partition(id)}),
        update_reader(subscriber, update_topic, dds::landmark_update_qos()),
        update_ready(update_reader) {
    waitset.attach(update_ready, kTokenUpdate);
    waitset.attach(shutdown, kTokenShutdown);
  }
};

RobotNode::RobotNode(NodeOptions options, std::unique_ptr<dataset::FrameSource> source, geometry::SE3 T_w_c0,
                     std::vector<slam::KnownPoint> known_points, dds::ShutdownSignal& shutdown)
    : options_(std::move(options)),
      source_(std::move(source)),
      shutdown_(shutdown),
      slam_(source_->camera().intrinsics, options_.config.ekf, T_w_c0, std::move(known_points)) {
  if (!options_.out_dir.empty())
    recorder_.emplace(options_.out_dir.string(), options_.config.ekf.converged_sigma_ratio);
  if (!options_.solo) transport_ = std::make_unique<Transport>(options_.domain, options_.id, shutdown_.guard());
  status_ = std::make_unique<agent::StatusReporter>(transport_ ? &transport_->participant : nullptr, AgentRole::kRobot,
                                                    options_.id, options_.name, options_.status_stdout);
}

RobotNode::~RobotNode() = default;

bool RobotNode::initializer_matched() const {
  return transport_ && transport_->keyframe_writer.status().matched_readers > 0;
}

void RobotNode::poll_updates(bool block, std::chrono::milliseconds timeout) {
  if (!transport_) return;
  if (block) transport_->waitset.wait(timeout);
  while (true) {
    auto samples = transport_->update_reader.take(16);
    if (samples.empty()) return;
    for (auto& s : samples) {
      if (!s.info.valid_data) continue;
      if (!s.rejected.empty()) {
        ++updates_rejected_;
        ++rejected_["landmark_update." + agent::rejection_key(s.rejected)];
        log().warn("rejected a landmark update: {}", s.rejected);
        continue;
      }
      auto decoded = dds::from_msg(*s.data);
      if (!decoded.ok()) {
        ++updates_rejected_;
        ++rejected_["landmark_update." + agent::rejection_key(decoded.reason())];
        log().warn("rejected a landmark update (keyframe {}): {}", s.data->keyframe_seq, decoded.reason());
        continue;
      }
      const LandmarkUpdate& update = decoded.value();
      if (update.robot_id != options_.id) {
        ++updates_foreign_;
        ++rejected_["landmark_update.robot_id"];
        log().warn("rejected a landmark update addressed to robot {} (this is robot {})", update.robot_id, options_.id);
        continue;
      }
      if (answered_.count(update.keyframe_seq)) {
        ++updates_duplicate_;
        continue;
      }
      answered_.insert(update.keyframe_seq);
      // A keyframe no longer awaited (its bounded wait timed out) is long past its frame.
      std::int64_t keyframe_frame = std::numeric_limits<std::int64_t>::min() / 2;
      if (auto it = awaiting_.find(update.keyframe_seq); it != awaiting_.end()) {
        latency_ms_.push_back(
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - it->second.at).count());
        keyframe_frame = it->second.frame;
        awaiting_.erase(it);
      }
      if (options_.deterministic) {
        parked_.emplace(update.keyframe_seq, Parked{keyframe_frame, update});
      } else {
        apply_update(update);
      }
    }
  }
}

void RobotNode::apply_update(const LandmarkUpdate& update) {
  const slam::CoopStats cs = slam_.apply_cooperative(update);
  if (recorder_) recorder_->on_cooperative(slam_);
  applied_log_.emplace_back(update.keyframe_seq, frames_processed_);
  ++updates_applied_;
  coop_features_applied_ += cs.applied;
  for (const auto& m : update.matches) features_initialized_ += m.status == MatchStatus::kInitialized ? 1 : 0;
  log().debug("update for keyframe {}: {} applied, {} gated, {} deleted meanwhile", update.keyframe_seq, cs.applied,
              cs.gated, cs.ignored_deleted);
}

void RobotNode::apply_parked(std::int64_t frames, bool all) {
  for (auto it = parked_.begin(); it != parked_.end();) {
    if (!all && it->second.keyframe_frame + options_.config.deterministic_lag_frames > frames) {
      ++it;
      continue;
    }
    apply_update(it->second.update);
    it = parked_.erase(it);
  }
}

RobotKeyframe RobotNode::build_keyframe(const cv::Mat& gray, bool with_image) {
  RobotKeyframe kf =
      slam::select_keyframe(slam_, options_.id, next_seq_, {options_.config.ekf.keyframe_sigma_ratio, -1});
  kf.image = gray;
  coop::describe_keyframe(kf, options_.describe, options_.config.keyframe_anchors);
  kf.image = with_image ? gray.clone() : cv::Mat();
  return kf;
}

void RobotNode::maybe_publish_keyframe(std::int64_t frame_index, const dataset::Frame& frame) {
  const cv::Mat& gray = frame.gray;
  if (!transport_ || frame_index - last_keyframe_frame_ < options_.config.keyframe_every_frames) return;
  if (!initializer_matched()) return;  // nobody listens: keyframes would be lost anyway
  const bool with_image = options_.every_keyframe_image || (options_.config.keyframe_image_every > 0 &&
                                                            next_seq_ % options_.config.keyframe_image_every == 0);
  RobotKeyframe kf = build_keyframe(gray, with_image);
  const auto uncertain =
      std::count_if(kf.features.begin(), kf.features.end(), [](const KeyframeFeature& f) { return !f.anchor; });
  if (uncertain < options_.config.min_keyframe_features) return;
  transport_->keyframe_writer.write(*dds::to_msg(kf));
  if (recorder_) recorder_->on_keyframe(slam_, kf, frame.T_w_c, frame.depth);
  awaiting_[kf.seq] = Sent{frame_index, std::chrono::steady_clock::now()};
  ++next_seq_;
  ++keyframes_sent_;
  last_keyframe_frame_ = frame_index;
}

int RobotNode::run() {
  status_->claim_id();
  status_->status().state = "running";
  const auto total = source_->size();
  if (total) status_->extra()["total_frames"] = *total;
  status_->extra()["mode"] = options_.solo ? "solo" : "coop";
  status_->publish(true);
  log().info("robot {} ({}): {}", options_.id, options_.solo ? "solo" : "cooperative", source_->describe());
  if (transport_ && options_.deterministic) {
    if (!transport_->keyframe_writer.wait_for_readers(
            1, std::chrono::duration_cast<dds::Duration>(
                   std::chrono::duration<double>(options_.config.initializer_wait_s)))) {
      log().warn("no initializer within {:.0f} s: starting solo (cooperation resumes when one appears)",
                 options_.config.initializer_wait_s);
    }
  }

  wall0_ = std::chrono::steady_clock::now();
  std::int64_t frames = 0;
  double fps = 0.0;
  auto fps_t0 = std::chrono::steady_clock::now();
  std::int64_t fps_frames = 0;
  while (!shutdown_.requested()) {
    auto frame = dataset::next_readable(*source_, &frames_skipped_,
                                        [](const std::string& why) { log().warn("skipped a frame: {}", why); });
    if (!frame) break;
    if (!stamp0_) stamp0_ = frame->stamp;
    if (options_.realtime) {
      const auto due = wall0_ + std::chrono::nanoseconds(frame->stamp - *stamp0_);
      while (std::chrono::steady_clock::now() < due && !shutdown_.requested()) {
        poll_updates(
            true, std::chrono::duration_cast<std::chrono::milliseconds>(std::min<std::chrono::steady_clock::duration>(
                      due - std::chrono::steady_clock::now(), std::chrono::milliseconds(20))) +
                      std::chrono::milliseconds(1));
      }
    }
    poll_updates(false, {});
    if (options_.deterministic && transport_) {
      // Wait (bounded) for updates of keyframes sent `lag` frames ago or earlier.
      while (!awaiting_.empty() &&
             awaiting_.begin()->second.frame + options_.config.deterministic_lag_frames <= frames &&
             !shutdown_.requested()) {
        const auto& [seq, sent] = *awaiting_.begin();
        if (!initializer_matched() ||
            std::chrono::steady_clock::now() - sent.at > std::chrono::duration<double>(options_.config.update_wait_s)) {
          ++waits_timed_out_;
          log().debug("keyframe {}: no update within {:.1f} s; going on", seq, options_.config.update_wait_s);
          awaiting_.erase(awaiting_.begin());  // a late update is still applied when it comes
          continue;
        }
        poll_updates(true, std::chrono::milliseconds(20));
      }
      apply_parked(frames, false);
    }
    const slam::FrameStats stats = slam_.process_frame(frame->stamp, frame->gray);
    ++frames;
    frames_processed_ = frames;
    if (recorder_) recorder_->on_frame(slam_, stats, frame->T_w_c, frame->depth);
    maybe_write_metrics();
    if (!stats.accepted) {
      ++frames_rejected_;
      ++rejected_["frame." + agent::rejection_key(stats.reject_reason)];
      log().warn("frame {} rejected: {}", frame->index, stats.reject_reason);
      continue;
    }
    maybe_publish_keyframe(stats.frame, *frame);
    truth_complete_ = truth_complete_ && frame->T_w_c.has_value();
    last_true_pose_ = frame->T_w_c;
    if (const Vec3 r = slam_.state().r(); r.allFinite()) {  // both paths in step: the same frames
      path_.push(r.cast<float>());
      if (truth_complete_) true_path_.push(frame->T_w_c->translation().cast<float>());
    }

    ++fps_frames;
    const auto now = std::chrono::steady_clock::now();
    if (now - fps_t0 > std::chrono::seconds(1)) {
      fps = fps_frames / std::chrono::duration<double>(now - fps_t0).count();
      fps_t0 = now;
      fps_frames = 0;
    }
    auto& st = status_->status();
    st.frames = frames;
    st.features = stats.features_in_state;
    st.keyframes_sent = keyframes_sent_;
    st.updates_applied = updates_applied_;
    st.messages_rejected = updates_rejected_ + updates_foreign_ + frames_rejected_;
    st.bytes_sent = transport_ ? static_cast<long long>(transport_->keyframe_writer.bytes_written()) : 0;
    status_->extra()["fps"] = fps;
    if (transport_ && status_->due()) fill_view_status();
    status_->publish();
  }
  if (frames == 0 && frames_skipped_ > 0)
    throw ConfigError(source_->describe() + ": no frame could be read (" + std::to_string(frames_skipped_) +
                      " unreadable)");
  // Collect the updates still in flight (bounded) so the last keyframes count too.
  const auto drain_until = std::chrono::steady_clock::now() + std::chrono::seconds(2);
  while (transport_ && !awaiting_.empty() && initializer_matched() && std::chrono::steady_clock::now() < drain_until &&
         !shutdown_.requested()) {
    poll_updates(true, std::chrono::milliseconds(50));
  }
  apply_parked(frames, true);  // the last keyframes' updates count too
  if (recorder_) recorder_->write(slam_, run_summary(), node_metrics());

  if (transport_) fill_view_status();
  status_->status().state = "finished";
  status_->publish(true);
  log().info("robot {}: {} frames in {:.1f} s, {} keyframes sent, {} updates applied ({} features)", options_.id,
             frames, run_summary().duration_s, keyframes_sent_, updates_applied_, coop_features_applied_);
  return 0;
}

slam::RunSummary RobotNode::run_summary() const {
  slam::RunSummary summary;
  summary.agent = options_.name;
  summary.mode = options_.solo ? "solo" : "coop";
  summary.keyframes_sent = keyframes_sent_;
  summary.messages_rejected = updates_rejected_ + updates_foreign_ + frames_rejected_;
  summary.duration_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0_).count();
  return summary;
}

nlohmann::json RobotNode::node_metrics() const {
  nlohmann::json j;
  j["id"] = options_.id;
  j["frames"] = frames_processed_;
  j["frames_rejected"] = frames_rejected_;
  j["frames_skipped"] = frames_skipped_;  // unreadable (missing or truncated image): consumed, not processed
  j["keyframes_sent"] = keyframes_sent_;
  j["updates_applied"] = updates_applied_;
  j["updates_duplicate"] = updates_duplicate_;
  j["updates_ignored"] = updates_duplicate_ + slam_.counters().coop.ignored_deleted;
  j["coop_features_applied"] = coop_features_applied_;
  j["coop_features_initialized"] = features_initialized_;
  j["coop_ignored_deleted"] = slam_.counters().coop.ignored_deleted;
  j["coop_gated"] = slam_.counters().coop.gated;
  j["coop_rejected"] = slam_.counters().coop.rejected;
  j["messages_rejected"] = updates_rejected_ + updates_foreign_ + frames_rejected_;
  j["rejected_by_reason"] = rejected_;
  j["deterministic_waits_timed_out"] = waits_timed_out_;
  j["keyframes_unanswered"] = awaiting_.size();
  j["bytes_sent"] = nlohmann::json::object();
  if (transport_) j["bytes_sent"][dds::kRobotKeyframeTopic] = transport_->keyframe_writer.bytes_written();
  j["duration_s"] = run_summary().duration_s;
  j["sequence_s"] = stamp0_ ? to_seconds(slam_.last_stamp() - *stamp0_) : 0.0;
  j["latency_ms"] = latency_ms_;
  j["updates_log"] = nlohmann::json::array();
  for (const auto& [seq, at] : applied_log_) j["updates_log"].push_back({{"keyframe_seq", seq}, {"frame", at}});
  j["latency"] = agent::summarize(latency_ms_);
  return j;
}

void RobotNode::fill_view_status() {
  auto& st = status_->status();
  st.camera = source_->camera().intrinsics;
  if (!slam_.initialized()) return;
  // What a receiver would reject (a diverged filter) is left out, not sent.
  const PoseWithCovariance pose = slam_.pose();
  st.pose.reset();
  if (pose.T_w_c.translation().allFinite() && pose.T_w_c.quaternion().coeffs().allFinite() && pose.cov.allFinite())
    st.pose = pose;
  st.true_pose = last_true_pose_;
  st.path = path_.points();
  st.true_path = truth_complete_ ? true_path_.points() : std::vector<Eigen::Vector3f>{};
  const auto& state = slam_.state();
  st.landmarks.clear();
  st.landmarks.reserve(static_cast<std::size_t>(state.feature_count()));
  for (int i = 0; i < state.feature_count(); ++i) {
    const Vec3 p = state.point(i);
    if (!p.allFinite()) continue;
    const FeatureId id = state.features()[static_cast<std::size_t>(i)].id;
    st.landmarks.push_back(LandmarkSummary{id, p.cast<float>(), slam_.has_cooperative_information(id)});
  }
}

void RobotNode::maybe_write_metrics() {
  if (recorder_ && metrics_timer_.due()) recorder_->write_metrics(slam_, run_summary(), node_metrics());
}

}  // namespace parallax::robot
