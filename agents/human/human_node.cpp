#include "human_node.hpp"

#include <cmath>
#include <fstream>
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

int HumanNode::run() {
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

  std::vector<dataset::StampedPose> truth, reported;
  std::vector<std::pair<KeyframeSeq, TimestampNs>> keyframes;
  const auto& intrinsics = source_->camera().intrinsics;
  const auto wall0 = std::chrono::steady_clock::now();
  std::optional<TimestampNs> stamp0, next_keyframe;
  KeyframeSeq seq = 0;
  Mat6 last_cov = Mat6::Zero();
  long long frames = 0, no_pose = 0;
  std::int64_t skipped = 0;
  while (!shutdown_.requested()) {
    auto frame = dataset::next_readable(*source_, &skipped,
                                        [](const std::string& why) { log().warn("skipped a frame: {}", why); });
    if (!frame) break;
    ++frames;
    if (!stamp0) stamp0 = frame->stamp;
    if (options_.realtime) {
      const auto due = wall0 + std::chrono::nanoseconds(frame->stamp - *stamp0);
      while (std::chrono::steady_clock::now() < due && !shutdown_.requested()) {
        std::this_thread::sleep_until(std::min(due, std::chrono::steady_clock::now() + std::chrono::milliseconds(50)));
      }
    }
    const auto pose = pose_(*frame);
    if (frame->T_w_c) truth.push_back({frame->stamp, *frame->T_w_c});
    if (!pose) {
      ++no_pose;
    } else {
      reported.push_back({frame->stamp, pose->T_w_c});
      last_cov = pose->cov;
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
        keyframes.emplace_back(kf.seq, kf.stamp);
        next_keyframe = frame->stamp + from_seconds(options_.keyframe_period_s) - from_seconds(1e-4);
      }
    }
    auto& st = status_.status();
    st.frames = frames;
    st.keyframes_sent = static_cast<long long>(keyframes.size());
    st.bytes_sent = static_cast<long long>(writer_.bytes_written());
    status_.publish();
  }
  if (frames == 0 && skipped > 0)
    throw ConfigError(source_->describe() + ": no frame could be read (" + std::to_string(skipped) + " unreadable)");
  const auto wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  if (no_pose > 0) log().warn("{} frames had no known pose and were not published", no_pose);

  if (!options_.out_dir.empty()) {
    std::filesystem::create_directories(options_.out_dir);
    if (!truth.empty())
      dataset::write_trajectory(options_.out_dir / "groundtruth.txt", truth, "true T_w_c of the human camera");
    dataset::write_trajectory(options_.out_dir / "trajectory.txt", reported, "T_w_c as the human's sensors report it");
    // The camera file of this camera with known pose: its intrinsics and the reported poses.
    config::CameraSpec spec = source_->camera();
    config::KnownPoseSpec known;
    known.source = config::KnownPoseSpec::Source::kGroundtruth;
    known.groundtruth = std::filesystem::absolute(options_.out_dir / "trajectory.txt");
    known.cov = last_cov;
    spec.known_pose = known;
    config::save_camera_file((options_.out_dir / "camera.pbtxt").string(), spec);
    std::ofstream kcsv(options_.out_dir / "keyframes.csv");
    kcsv << "seq,stamp\n";
    for (const auto& [s, t] : keyframes) kcsv << s << ',' << dataset::format_stamp(t) << '\n';
    nlohmann::json j;
    j["agent"] = options_.name;
    j["role"] = "human";
    j["id"] = options_.id;
    j["frames"] = frames;
    j["keyframes_sent"] = keyframes.size();
    j["frames_without_pose"] = no_pose;
    j["frames_skipped"] = skipped;  // unreadable (missing or truncated image)
    j["duration_s"] = wall_s;
    j["sequence_s"] = stamp0 && !reported.empty() ? to_seconds(reported.back().stamp - *stamp0) : 0.0;
    j["bytes_sent"] = {{dds::kHumanKeyframeTopic, writer_.bytes_written()}};
    j["image_encoding"] = options_.image.encoding == ImageEncoding::kRaw   ? "raw"
                          : options_.image.encoding == ImageEncoding::kPng ? "png"
                                                                           : "jpeg";
    agent::write_json(options_.out_dir / "metrics.json", j);
  }
  status_.status().state = "finished";
  status_.publish(true);
  log().info("human {}: {} frames, {} keyframes, {:.2f} MB sent", options_.id, frames, keyframes.size(),
             writer_.bytes_written() / 1e6);
  // Linger so that a (re)started initializer still receives the last keyframes.
  while (!options_.exit_at_end && !shutdown_.requested()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    status_.publish();
  }
  return 0;
}

}  // namespace parallax::human
