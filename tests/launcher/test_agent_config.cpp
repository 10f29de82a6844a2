#include <filesystem>
#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "proto_defaults.hpp"

#include "parallax/agent/agent_config.hpp"
#include "parallax/agent/agent_config_proto.hpp"
#include "parallax/base/errors.hpp"

namespace parallax::agent {
namespace {

std::string write_tmp(const std::string& name, const std::string& text) {
  const auto dir = std::filesystem::path(PARALLAX_TEST_OUTPUT_DIR) / "agent_config";
  std::filesystem::create_directories(dir);
  const auto p = dir / name;
  std::ofstream(p) << text;
  return p.string();
}

std::string error_of(const std::string& path) {
  try {
    load_agent_config(path);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

// One source of truth: the defaults are the structs' (RobotConfig, HumanConfig — with
// dds::ImageOptions —, InitializerConfig with initializer::ServiceOptions); every [default]
// of idl/agent.proto must say the same, and so must what an empty file gives.
TEST(AgentConfig, SchemaDefaultsAreTheStructs) {
  EXPECT_THAT(test::default_mismatches(to_proto(AgentConfig{})), ::testing::IsEmpty());
  const AgentConfig empty = load_agent_config(write_tmp("empty.pbtxt", ""));
  EXPECT_EQ(to_proto(empty).DebugString(), to_proto(AgentConfig{}).DebugString());
}

TEST(AgentConfig, ShippedExampleLoadsWithItsValues) {
  const AgentConfig c = load_agent_config(std::string(PARALLAX_SOURCE_DIR) + "/deploy/config/agents.pbtxt");
  EXPECT_EQ(c.robot.keyframe_every_frames, 10);
  EXPECT_EQ(c.robot.deterministic_lag_frames, 5);
  EXPECT_EQ(c.robot.keyframe_image_every, 10);
  EXPECT_EQ(c.human.image.encoding, ImageEncoding::kRaw);
  EXPECT_FALSE(c.human.keyframe_period_s);
  EXPECT_EQ(c.initializer.service.history_per_human, 16);
  EXPECT_EQ(c.initializer.service.max_views, 2);
  EXPECT_EQ(c.robot.keyframe_anchors, 20);
  EXPECT_TRUE(c.initializer.service.remember_alignment);
  EXPECT_EQ(c.initializer.human_grace_s, 30.0);
  EXPECT_EQ(c.human.pose_source, HumanConfig::PoseSource::kReported);
  EXPECT_EQ(c.human.marker_corner_sigma_px, 0.5);
}

TEST(AgentConfig, MarkerPoseFieldsAreReadAndChecked) {
  const auto map = write_tmp("markers.pbtxt", "markers { id: 3 size: 0.6 pose { translation { x: 3 } } }\n");
  const auto p =
      write_tmp("markers_cfg.pbtxt",
                "human { pose_source: MARKERS marker_map: \"markers.pbtxt\" marker_corner_sigma_px: 0.3 }\n");
  const AgentConfig c = load_agent_config(p);
  EXPECT_EQ(c.human.pose_source, HumanConfig::PoseSource::kMarkers);
  EXPECT_EQ(c.human.marker_map, map);
  EXPECT_EQ(c.human.marker_corner_sigma_px, 0.3);
  const auto sigma = write_tmp("sigma.pbtxt", "human { marker_corner_sigma_px: 0 }\n");
  EXPECT_NE(error_of(sigma).find("human.marker_corner_sigma_px: must be > 0"), std::string::npos) << error_of(sigma);
  const auto nomap = write_tmp("nomap.pbtxt", "human { marker_map: \"absent.pbtxt\" }\n");
  EXPECT_NE(error_of(nomap).find("human.marker_map"), std::string::npos) << error_of(nomap);
}

TEST(AgentConfig, ValuesAreRead) {
  const auto p = write_tmp("ok.pbtxt",
                           "robot { keyframe_every_frames: 4 keyframe_image_every: 0 keyframe_anchors: 0 }\n"
                           "human { keyframe_period_s: 0.25 encoding: JPEG }\n"
                           "initializer { max_views: 1 remember_alignment: false }\n");
  const AgentConfig c = load_agent_config(p);
  EXPECT_EQ(c.robot.keyframe_every_frames, 4);
  EXPECT_EQ(c.robot.keyframe_image_every, 0);
  ASSERT_TRUE(c.human.keyframe_period_s);
  EXPECT_DOUBLE_EQ(*c.human.keyframe_period_s, 0.25);
  EXPECT_EQ(c.human.image.encoding, ImageEncoding::kJpeg);
  EXPECT_EQ(c.initializer.service.max_views, 1);
  EXPECT_EQ(c.robot.keyframe_anchors, 0);
  EXPECT_FALSE(c.initializer.service.remember_alignment);
}

TEST(AgentConfig, ErrorsNameFileLineColumnOrField) {
  const auto typo = write_tmp("typo.pbtxt", "robot {\n  keyframe_every_frame: 3\n}\n");
  EXPECT_NE(error_of(typo).find(typo + ":2:3:"), std::string::npos) << error_of(typo);
  const auto zero = write_tmp("zero.pbtxt", "robot { keyframe_every_frames: 0 }\n");
  EXPECT_NE(error_of(zero).find("robot.keyframe_every_frames"), std::string::npos) << error_of(zero);
  const auto negative = write_tmp("negative.pbtxt", "robot { keyframe_image_every: -1 }\n");
  EXPECT_NE(error_of(negative).find("robot.keyframe_image_every"), std::string::npos) << error_of(negative);
  const auto anchors = write_tmp("anchors.pbtxt", "robot { keyframe_anchors: -1 }\n");
  EXPECT_NE(error_of(anchors).find("robot.keyframe_anchors"), std::string::npos) << error_of(anchors);
  const auto grace = write_tmp("grace.pbtxt", "initializer { human_grace_s: -1 }\n");
  EXPECT_NE(error_of(grace).find("initializer.human_grace_s"), std::string::npos) << error_of(grace);
  const auto missing = write_tmp("missing.pbtxt", "coop_config: \"no_such_file.pbtxt\"\n");
  EXPECT_NE(error_of(missing).find("coop_config"), std::string::npos) << error_of(missing);
  EXPECT_NE(error_of("/nonexistent/agents.pbtxt").find("/nonexistent/agents.pbtxt"), std::string::npos);
}

// Found by fuzz_agent_config: a file name longer than the file system allows (ENAMETOOLONG)
// made std::filesystem::exists throw out of the loader.
TEST(AgentConfig, AFileNameTooLongIsAnErrorNamingTheField) {
  const auto long_name = write_tmp("long_name.pbtxt", "coop_config: \"" + std::string(300, '8') + ".pbtxt\"\n");
  const std::string e = error_of(long_name);
  EXPECT_NE(e.find("coop_config"), std::string::npos) << e;
  EXPECT_NE(e.find(long_name), std::string::npos) << e;
}

}  // namespace
}  // namespace parallax::agent
