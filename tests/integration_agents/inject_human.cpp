// Test helper: a hostile human. Publishes on a domain, as human ids 500…, human keyframes an
// initializer must not hold: 12000x12000 images (a 12000x12000 PNG is ~0.2 MB on the wire
// and 144 MB decoded), PNGs whose header declares 12000x12000 under a 640x480 sample, and
// keyframes from more humans than the initializer holds; then a valid robot keyframe, and waits
// for its landmark update. Exit 0 iff that update arrives (the initializer lived and kept
// serving), 1 otherwise, 2 on usage errors.
#include <chrono>
#include <iostream>
#include <thread>

#include <CLI/CLI.hpp>
#include <opencv2/core.hpp>

#include "inject_support.hpp"

#include "parallax/dds/convert.hpp"
#include "parallax/dds/entity.hpp"
#include "parallax/dds/topics.hpp"

using namespace parallax;

namespace {

HumanKeyframe human(AgentId id, KeyframeSeq seq, int w, int h) {
  HumanKeyframe kf;
  kf.human_id = id;
  kf.seq = seq;
  kf.stamp = 1'000'000'000 + seq;
  kf.intrinsics.width = w;
  kf.intrinsics.height = h;
  kf.intrinsics.fx = kf.intrinsics.fy = 0.8 * w;
  kf.intrinsics.cx = 0.5 * w;
  kf.intrinsics.cy = 0.5 * h;
  kf.pose.cov = Mat6::Identity() * 1e-4;
  kf.image = cv::Mat(h, w, CV_8UC1, cv::Scalar(seq % 256));
  return kf;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"a hostile human: oversized and too many keyframes, then a valid robot keyframe"};
  int domain = 0, robot_id = 78, oversized = 6, humans = 20;
  double timeout_s = 30;
  app.add_option("--domain", domain)->required();
  app.add_option("--robot-id", robot_id);
  app.add_option("--oversized", oversized, "keyframes of each oversized kind");
  app.add_option("--humans", humans, "distinct valid humans");
  app.add_option("--timeout", timeout_s);
  CLI11_PARSE(app, argc, argv);
  try {
    dds::Participant participant(domain);
    dds::Topic<parallax_HumanKeyframe> hk_topic(participant, dds::kHumanKeyframeTopic);
    dds::Topic<parallax_RobotKeyframe> rk_topic(participant, dds::kRobotKeyframeTopic);
    dds::Topic<parallax_LandmarkUpdate> up_topic(participant, dds::kLandmarkUpdateTopic);
    dds::Writer<parallax_HumanKeyframe> hwriter(participant, hk_topic, dds::human_keyframe_qos());
    dds::Writer<parallax_RobotKeyframe> rwriter(participant, rk_topic, dds::robot_keyframe_qos());
    dds::Subscriber sub(participant, {dds::robot_partition(robot_id)});
    dds::Reader<parallax_LandmarkUpdate> reader(sub, up_topic, dds::landmark_update_qos());
    const auto wait = std::chrono::seconds(static_cast<int>(timeout_s));
    if (!hwriter.wait_for_readers(1, wait) || !rwriter.wait_for_readers(1, wait)) {
      std::cerr << "no initializer matched\n";
      return 1;
    }
    const dds::ImageOptions png{ImageEncoding::kPng, 90, 1};
    // 1) A 12000x12000 camera and image.
    auto huge = dds::to_msg(human(500, 0, 12000, 12000), png);
    std::cout << "12000x12000 PNG: " << huge->image.data._length << " bytes\n";
    // One instance (human id) per sample: the writer's keep-last 4 history would otherwise let
    // a newer sample of the same human replace one not yet delivered.
    for (int k = 0; k < oversized; ++k) {
      huge->human_id = 500 + k;
      hwriter.write(*huge);
    }
    // 2) A 640x480 sample whose PNG holds 12000x12000 pixels.
    auto lying = dds::to_msg(human(501, 0, 640, 480), png);
    std::swap(lying->image.data, huge->image.data);
    for (int k = 0; k < oversized; ++k) {
      lying->human_id = 550 + k;
      hwriter.write(*lying);
    }
    std::swap(lying->image.data, huge->image.data);
    // 3) More humans than the initializer holds.
    for (int i = 0; i < humans; ++i) hwriter.write(*dds::to_msg(human(600 + i, 0, 640, 480)));
    std::this_thread::sleep_for(std::chrono::seconds(1));
    // 4) A valid robot keyframe (with the patches the default matcher needs): it must be answered.
    RobotKeyframe kf;
    kf.robot_id = robot_id;
    kf.seq = 1;
    kf.stamp = 1'000'000'000;
    kf.intrinsics = human(0, 0, 640, 480).intrinsics;
    kf.pose.cov = Mat6::Identity() * 1e-4;
    kf.patch_side = 21;
    for (int i = 0; i < 20; ++i) {
      KeyframeFeature f;
      f.id = i;
      f.uv = Vec2(100 + 20 * i, 240);
      f.inverse_depth << 0, 0, 0, 0.01 * i, 0.0, 0.5;
      f.inverse_depth_cov = Mat6::Identity() * 1e-4;
      f.inverse_depth_cov(5, 5) = 0.25;
      f.patch.assign(21 * 21, 128);
      f.patch_half.assign(21 * 21, 128);
      kf.features.push_back(f);
    }
    rwriter.write(*dds::to_msg(kf));
    return test::await_update(reader, kf.seq, kf.features.size(), timeout_s);
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 2;
  }
}
