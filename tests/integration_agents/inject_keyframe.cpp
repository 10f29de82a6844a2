// Test helper: publishes malformed robot keyframes (NaN pose, raw image of the wrong size,
// duplicated feature ids, no patches for the default warped-patch matcher, a message cut
// inside a double array that Cyclone 0.10.2's receive validation lets through) and then a
// valid one on a domain, and waits for the initializer's
// landmark update to the valid one. Exit 0 iff that update arrives (the service kept serving
// after the malformed samples), 1 otherwise, 2 on usage errors.
#include <chrono>
#include <cmath>
#include <iostream>
#include <thread>

#include <CLI/CLI.hpp>

#include "inject_support.hpp"
#include "raw_cdr.hpp"

#include "parallax/dds/convert.hpp"
#include "parallax/dds/entity.hpp"
#include "parallax/dds/topics.hpp"

using namespace parallax;

int main(int argc, char** argv) {
  CLI::App app{"inject malformed robot keyframes, then a valid one"};
  int domain = 0, robot_id = 77;
  double timeout_s = 20;
  app.add_option("--domain", domain)->required();
  app.add_option("--robot-id", robot_id);
  app.add_option("--timeout", timeout_s);
  CLI11_PARSE(app, argc, argv);
  try {
    dds::Participant participant(domain);
    dds::Topic<parallax_RobotKeyframe> kf_topic(participant, dds::kRobotKeyframeTopic);
    dds::Topic<parallax_LandmarkUpdate> up_topic(participant, dds::kLandmarkUpdateTopic);
    dds::Writer<parallax_RobotKeyframe> writer(participant, kf_topic, dds::robot_keyframe_qos());
    // The topic's sertype, for raw messages: from a sample on a partition only this process uses.
    test::SertypeRef sertype;
    {
      dds::Publisher probe_pub(participant, {"inject_keyframe_probe"});
      dds::Subscriber probe_sub(participant, {"inject_keyframe_probe"});
      dds::Writer<parallax_RobotKeyframe> probe_writer(probe_pub, kf_topic, dds::robot_keyframe_qos());
      dds::Reader<parallax_RobotKeyframe> probe_reader(probe_sub, kf_topic, dds::robot_keyframe_qos());
      if (!probe_writer.wait_for_readers(1, std::chrono::seconds(5))) {
        std::cerr << "the probe reader did not match\n";
        return 1;
      }
      probe_writer.write(*dds::to_msg(RobotKeyframe{}));
      sertype = test::sertype_of(probe_reader);
    }
    dds::Subscriber sub(participant, {dds::robot_partition(robot_id)});
    dds::Reader<parallax_LandmarkUpdate> reader(sub, up_topic, dds::landmark_update_qos());
    if (!writer.wait_for_readers(1, std::chrono::seconds(static_cast<int>(timeout_s)))) {
      std::cerr << "no initializer matched\n";
      return 1;
    }
    RobotKeyframe kf;
    kf.robot_id = robot_id;
    kf.stamp = 1'000'000'000;
    kf.pose.cov = Mat6::Identity() * 1e-4;
    for (int i = 0; i < 20; ++i) {
      KeyframeFeature f;
      f.id = i;
      f.uv = Vec2(100 + 20 * i, 240);
      f.inverse_depth << 0, 0, 0, 0.01 * i, 0.0, 0.5;
      f.inverse_depth_cov = Mat6::Identity() * 1e-4;
      f.inverse_depth_cov(5, 5) = 0.25;
      kf.features.push_back(f);
    }
    // 4) Well formed, but without the patches the default matcher (patch ZNCC + Lucas-Kanade)
    // needs: a robot configured for another matcher.
    kf.seq = 3;
    writer.write(*dds::to_msg(kf));
    kf.patch_side = 21;
    for (auto& f : kf.features) {
      f.patch.assign(21 * 21, 128);
      f.patch_half.assign(21 * 21, 128);
    }
    // 1) NaN in the pose.
    kf.seq = 0;
    auto bad_pose = dds::to_msg(kf);
    bad_pose->pose.position[0] = std::nan("");
    writer.write(*bad_pose);
    // 2) Raw image whose byte count is not width × height.
    kf.seq = 1;
    kf.image = cv::Mat(480, 640, CV_8UC1, cv::Scalar(128));
    auto bad_image = dds::to_msg(kf);
    bad_image->image.data._length -= 10;
    writer.write(*bad_image);
    kf.image = cv::Mat();
    // 3) Duplicated feature ids.
    kf.seq = 2;
    auto dup = dds::to_msg(kf);
    dup->features._buffer[1].id = dup->features._buffer[0].id;
    writer.write(*dup);
    // 6) The next keyframe cut inside pose.cov (a remote writer's bytes, sent as they are).
    kf.seq = 5;
    if (!test::write_raw_xcdr2(
            writer.handle(), sertype.get(),
            test::cut_appendable(test::xcdr2(*dds::to_msg(kf)), test::kRobotKeyframePoseCov + 200))) {
      std::cerr << "Cyclone refused the cut message before sending it\n";
      return 1;
    }
    // 5) A valid keyframe: it must be answered.
    kf.seq = 4;
    writer.write(*dds::to_msg(kf));
    return test::await_update(reader, kf.seq, kf.features.size(), timeout_s);
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 2;
  }
}
