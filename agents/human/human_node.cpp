#include "human_node.hpp"

#include <cmath>
#include <thread>

#include "parallax/agent/metrics.hpp"
#include "parallax/base/log.hpp"
#include "parallax/config/camera_file.hpp"
#include "parallax/dataset/tum.hpp"
#include "parallax/dds/topics.hpp"

namespace parallax::human {

HumanNode::HumanNode(NodeOptions options, std::unique_ptr<dataset::FrameSource> source, PoseLookup pose,
                     dds::ShutdownSignal& shutdown)
    : options_(std::move(options)),
      source_(std::move(source)),
      pose_(std::move(pose)),
      shutdown_(shutdown),
      participant_(options_.domain),
      status_(&participant_, AgentRole::kHuman, options_.id, options_.name, options_.status_stdout),
      topic_(participant_, dds::kHumanKeyframeTopic),
      writer_(participant_, topic_, dds::human_keyframe_qos()) {
  if (!(options_.keyframe_period_s > 0)) throw std::invalid_argument("keyframe_period_s must be > 0");
}

void HumanNode::open_outputs() {
  if (options_.out_dir.empty()) return;
  std::filesystem::create_directories(options_.out_dir);
  reported_ = OutFile::streaming(options_.out_dir / "trajectory.txt");
  reported_ << "# T_w_c as the human's sensors report it\n";
  keyframes_csv_ = OutFile::streaming(options_.out_dir / "keyframes.csv");
  keyframes_csv_ << "seq,stamp\n";
  keyframes_csv_.flush();
}

void HumanNode::log_pose(OutFile& f, TimestampNs stamp, const geometry::SE3& T_w_c) {
  if (!f.is_open()) return;
  f << dataset::format_pose_line({stamp, T_w_c}) << '\n';
  f.flush();
}

void HumanNode::write_camera_file(const Mat6& cov) const {
  if (options_.out_dir.empty()) return;
  // The camera file of this camera with known pose: its intrinsics and the reported poses.
  config::CameraSpec spec = source_->camera();
  config::KnownPoseSpec known;
  known.source = config::KnownPoseSpec::Source::kGroundtruth;
  known.groundtruth = std::filesystem::absolute(options_.out_dir / "trajectory.txt");
  known.cov = cov;
  spec.known_pose = known;
  config::save_camera_file((options_.out_dir / "camera.pbtxt").string(), spec);
}

void HumanNode::write_metrics() const {
  if (options_.out_dir.empty()) return;
  nlohmann::json j;
  j["agent"] = options_.name;
  j["role"] = "human";
  j["id"] = options_.id;
  j["frames"] = frames_;
  j["keyframes_sent"] = keyframes_sent_;
  j["frames_without_pose"] = no_pose_;
  j["frames_skipped"] = skipped_;  // unreadable (missing or truncated image): consumed, not published
  j["duration_s"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0_).count();
  j["sequence_s"] = stamp0_ && last_reported_ ? to_seconds(*last_reported_ - *stamp0_) : 0.0;
  j["bytes_sent"] = {{dds::kHumanKeyframeTopic, writer_.bytes_written()}};
  j["image_encoding"] = options_.image.encoding == ImageEncoding::kRaw   ? "raw"
                        : options_.image.encoding == ImageEncoding::kPng ? "png"
                                                                         : "jpeg";
  agent::write_json(options_.out_dir / "metrics.json", j);
}

int HumanNode::run() {
  open_outputs();
  status_.claim_id();
  status_.status().state = "running";
  const auto total = source_->size();
  if (total) status_.extra()["total_frames"] = *total;
  status_.publish(true);
  if (options_.wait_for_initializer_s > 0 &&
      !writer_.wait_for_readers(1, std::chrono::duration_cast<dds::Duration>(
                                       std::chrono::duration<double>(options_.wait_for_initializer_s)))) {
    log().warn("no initializer matched within {:.1f} s; publishing anyway", options_.wait_for_initializer_s);
  }
  log().info("human {}: {} — keyframe every {:.2f} s, {} images", options_.id, source_->describe(),
             options_.keyframe_period_s,
             options_.image.encoding == ImageEncoding::kRaw   ? "raw"
             : options_.image.encoding == ImageEncoding::kPng ? "PNG"
                                                              : "JPEG");

  const auto& intrinsics = source_->camera().intrinsics;
  wall0_ = std::chrono::steady_clock::now();
  std::optional<TimestampNs> next_keyframe;
  KeyframeSeq seq = 0;
  Mat6 last_cov = Mat6::Zero();
  bool camera_written = false;
  while (!shutdown_.requested()) {
    auto frame = dataset::next_readable(*source_, &skipped_,
                                        [](const std::string& why) { log().warn("skipped a frame: {}", why); });
    if (!frame) break;
    ++frames_;
    if (!stamp0_) stamp0_ = frame->stamp;
    if (options_.realtime) {
      const auto due = wall0_ + std::chrono::nanoseconds(frame->stamp - *stamp0_);
      while (std::chrono::steady_clock::now() < due && !shutdown_.requested()) {
        std::this_thread::sleep_until(std::min(due, std::chrono::steady_clock::now() + std::chrono::milliseconds(50)));
      }
    }
    const auto pose = pose_(*frame);
    if (frame->T_w_c && !options_.out_dir.empty() && !truth_.is_open()) {  // a source with ground truth
      truth_ = OutFile::streaming(options_.out_dir / "groundtruth.txt");
      truth_ << "# true T_w_c of the human camera\n";
    }
    if (frame->T_w_c) log_pose(truth_, frame->stamp, *frame->T_w_c);
    if (!pose) {
      ++no_pose_;
    } else {
      log_pose(reported_, frame->stamp, pose->T_w_c);
      last_reported_ = frame->stamp;
      last_cov = pose->cov;
      if (!camera_written) write_camera_file(last_cov);
      camera_written = true;
      if (!next_keyframe || frame->stamp >= *next_keyframe) {
        HumanKeyframe kf;
        kf.human_id = options_.id;
        kf.seq = seq++;
        kf.stamp = frame->stamp;
        kf.intrinsics = intrinsics;
        kf.pose = *pose;
        kf.image = frame->gray;
        writer_.write(*dds::to_msg(kf, options_.image));
        if (options_.wait_for_acks && writer_.wait_for_acks(std::chrono::seconds(5)) != dds::AckStatus::kAcknowledged) {
          throw std::runtime_error("human keyframe " + std::to_string(kf.seq) +
                                   ": not acknowledged by the matched readers within 5 s");
        }
        ++keyframes_sent_;
        // The live viewer draws the camera at its latest keyframe (status: pose, camera, paths).
        auto& st = status_.status();
        st.pose = kf.pose;
        st.true_pose = frame->T_w_c;
        st.camera = intrinsics;
        path_.push(kf.pose.T_w_c.translation().cast<float>());
        truth_complete_ = truth_complete_ && frame->T_w_c.has_value();
        if (truth_complete_) true_path_.push(frame->T_w_c->translation().cast<float>());
        st.path = path_.points();
        st.true_path = truth_complete_ ? true_path_.points() : std::vector<Eigen::Vector3f>{};
        if (keyframes_csv_.is_open()) {
          keyframes_csv_ << kf.seq << ',' << dataset::format_stamp(kf.stamp) << '\n';
          keyframes_csv_.flush();
        }
        next_keyframe = frame->stamp + from_seconds(options_.keyframe_period_s) - from_seconds(1e-4);
      }
    }
    if (metrics_timer_.due()) write_metrics();
    auto& st = status_.status();
    st.frames = frames_;
    st.keyframes_sent = keyframes_sent_;
    st.bytes_sent = static_cast<long long>(writer_.bytes_written());
    status_.publish();
  }
  if (frames_ == 0 && skipped_ > 0)
    throw ConfigError(source_->describe() + ": no frame could be read (" + std::to_string(skipped_) + " unreadable)");
  if (no_pose_ > 0) log().warn("{} frames had no known pose and were not published", no_pose_);

  if (!options_.out_dir.empty()) {
    if (truth_.is_open()) truth_.commit();
    reported_.commit();
    keyframes_csv_.commit();
    write_camera_file(last_cov);
    write_metrics();
  }
  status_.status().state = "finished";
  status_.publish(true);
  log().info("human {}: {} frames, {} keyframes, {:.2f} MB sent", options_.id, frames_, keyframes_sent_,
             writer_.bytes_written() / 1e6);
  // Linger so that a (re)started initializer still receives the last keyframes.
  while (!options_.exit_at_end && !shutdown_.requested()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    status_.publish();
  }
  return 0;
}

}  // namespace parallax::human
