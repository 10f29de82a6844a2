// Scenario files: conversion onto sim::Scenario, every semantic error names its field, and
// every shipped scenario in deploy/scenarios parses and validates.
#include <filesystem>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "test_support.hpp"

#include "parallax/base/errors.hpp"
#include "parallax/config/scenario.hpp"

namespace parallax::config {
namespace {

namespace fs = std::filesystem;
using test::error_of;
using test::fresh_dir;
using test::write_file;
using ::testing::HasSubstr;
using ::testing::StartsWith;

// A small valid scenario; the error cases below each change one thing.
const std::string kBase = R"(
name: "t"
seed: 5
world {
  room { min_w { x: -3 y: -3 z: 0 } max_w { x: 3 y: 3 z: 2.5 } }
  boxes { name: "crate" centre_w { x: 1.5 y: 0 } size { x: 0.5 y: 0.5 z: 0.5 } yaw: 0.2 }
  markers { name: "m" id: 4 centre_w { x: 2.99 y: 0 z: 0.6 } yaw: 3.14159265358979 size: 0.4 }
}
agents {
  name: "robot-1"
  id: 1
  intrinsics { width: 320 height: 240 fx: 250 fy: 250 cx: 159.5 cy: 119.5 }
  trajectory { path: ELLIPSE radius_x: 0.8 speed: 0.4 look: AT_TARGET target_w { x: 2 y: 0 z: 0.5 } }
  frame_count: 30
  known_target { marker: "m" }
}
agents {
  name: "human-1"
  role: HUMAN
  id: 101
  intrinsics { width: 320 height: 240 fx: 260 fy: 260 cx: 159.5 cy: 119.5 }
  trajectory { path: BACK_AND_FORTH start_xy { x: -1 y: -2 } end_xy { x: 1 y: -2 } target_w { x: 2 y: 0 z: 0.5 } }
  duration_s: 2
  reported_pose_noise { position_sigma: 0.02 rotation_sigma: 0.01 }
  keyframe_rate_hz: 3
}
)";

std::string replace(std::string s, const std::string& from, const std::string& to) {
  const auto p = s.find(from);
  EXPECT_NE(p, std::string::npos) << "test bug: '" << from << "' not in the base scenario";
  if (p != std::string::npos) s.replace(p, from.size(), to);
  return s;
}

TEST(Scenario, ConvertsOntoSimStructs) {
  const auto dir = fresh_dir();
  const ScenarioFile s = load_scenario(write_file(dir / "t.pbtxt", kBase));
  EXPECT_EQ(s.scenario.name, "t");
  EXPECT_EQ(s.scenario.seed, 5u);
  ASSERT_TRUE(s.scenario.world.room);
  EXPECT_EQ(s.scenario.world.room->max_w, Vec3(3, 3, 2.5));
  ASSERT_EQ(s.scenario.world.boxes.size(), 1u);
  EXPECT_EQ(s.scenario.world.boxes[0].centre_w, Vec3(1.5, 0, 0.25));  // z omitted: standing on the floor
  ASSERT_EQ(s.scenario.agents.size(), 2u);
  ASSERT_EQ(s.options.size(), 2u);

  const sim::AgentSpec& r = s.scenario.agents[0];
  EXPECT_EQ(r.role, AgentRole::kRobot);
  EXPECT_EQ(r.id, 1);
  EXPECT_EQ(r.intrinsics.width, 320);
  EXPECT_EQ(r.intrinsics.fx, 250.0);
  EXPECT_EQ(r.frame_count, 30);
  EXPECT_EQ(r.frame_rate_hz, 30.0);  // schema default
  EXPECT_EQ(r.seed, 2u);             // unset: id + 1
  EXPECT_EQ(r.trajectory.path, sim::PathKind::kEllipse);
  EXPECT_EQ(r.trajectory.radius_x, 0.8);
  EXPECT_EQ(r.trajectory.radius_y, 0.8);  // a circle when only radius_x is given
  EXPECT_EQ(r.trajectory.height, sim::robot_trajectory_defaults().height);
  EXPECT_EQ(r.trajectory.look, sim::LookMode::kAtTarget);
  EXPECT_EQ(s.options[0].known_target.kind, KnownTarget::Kind::kMarker);
  ASSERT_EQ(s.options[0].known_target.points_w.size(), 4u);
  for (const Vec3& c : s.options[0].known_target.points_w) EXPECT_NEAR(c.x(), 2.99, 1e-12);  // on the marker plane

  const sim::AgentSpec& h = s.scenario.agents[1];
  EXPECT_EQ(h.role, AgentRole::kHuman);
  EXPECT_EQ(h.frame_count, 0);
  EXPECT_EQ(sim::num_frames(h), 60);
  EXPECT_EQ(h.trajectory.height, sim::human_trajectory_defaults().height);  // role default
  EXPECT_EQ(h.trajectory.path, sim::PathKind::kBackAndForth);
  EXPECT_EQ(h.reported_pose_noise.position_sigma, 0.02);
  EXPECT_EQ(s.options[1].keyframe_rate_hz, 3.0);
  EXPECT_EQ(s.options[1].known_target.kind, KnownTarget::Kind::kNone);
  EXPECT_EQ(s.require_agent("human-1"), 1);
  EXPECT_THAT(error_of<ConfigError>([&] { s.require_agent("nobody"); }), HasSubstr("agents: robot-1, human-1"));
  EXPECT_THAT(s.effective_text, HasSubstr("frame_rate_hz: 30"));
}

TEST(Scenario, DefaultTextureSeedsDifferPerPrimitive) {
  const auto dir = fresh_dir();
  const std::string text = replace(
      kBase, "  markers {", "  boxes { centre_w { x: -1.5 y: 1.5 } size { x: 0.3 y: 0.3 z: 0.3 } }\n  markers {");
  const ScenarioFile s = load_scenario(write_file(dir / "t.pbtxt", text));
  ASSERT_EQ(s.scenario.world.boxes.size(), 2u);
  EXPECT_EQ(s.scenario.world.boxes[1].name, "box1");
  EXPECT_NE(s.scenario.world.boxes[0].texture.seed, s.scenario.world.boxes[1].texture.seed);
  EXPECT_NE(s.scenario.world.boxes[0].texture.seed, s.scenario.world.room->texture.seed);
}

TEST(Scenario, TextureImageResolvedRelativeToScenarioFile) {
  const auto dir = fresh_dir();
  fs::create_directories(dir / "textures");
  ASSERT_TRUE(cv::imwrite((dir / "textures" / "wood.png").string(), cv::Mat(64, 64, CV_8UC1, cv::Scalar(128))));
  const std::string text =
      replace(kBase, "yaw: 0.2 }", "yaw: 0.2 texture { kind: IMAGE_FILE image_path: \"textures/wood.png\" } }");
  const ScenarioFile s = load_scenario(write_file(dir / "t.pbtxt", text));
  EXPECT_EQ(s.scenario.world.boxes[0].texture.kind, sim::TextureKind::kImageFile);
  EXPECT_TRUE(fs::equivalent(s.scenario.world.boxes[0].texture.image_path, dir / "textures" / "wood.png"));
}

TEST(Scenario, SyntaxErrorHasFileLineColumn) {
  const auto dir = fresh_dir();
  // kBase starts with a newline: line 6 is the boxes line.
  const std::string text = replace(kBase, "centre_w { x: 1.5", "centre_w x: 1.5");
  const std::string f = write_file(dir / "t.pbtxt", text);
  const std::string msg = error_of<ConfigError>([&] { load_scenario(f); });
  // "  boxes { name: \"crate\" centre_w x: 1.5": the parser expects '{' after the message
  // field centre_w and finds 'x' at 0-based column 33 → 1-based 34.
  EXPECT_THAT(msg, StartsWith(f + ":6:34: ")) << msg;
}

TEST(Scenario, UnknownFieldRejected) {
  const auto dir = fresh_dir();
  const std::string f = write_file(dir / "t.pbtxt", replace(kBase, "frame_count: 30", "frame_count: 30\n  fps: 30"));
  const std::string msg = error_of<ConfigError>([&] { load_scenario(f); });
  EXPECT_THAT(msg, StartsWith(f + ":15:3: "));
  EXPECT_THAT(msg, HasSubstr("no field named \"fps\""));
}

struct BadCase {
  const char* what;
  const char* from;
  const char* to;
  const char* expected;  ///< the message after "<file>: "
};

class ScenarioErrors : public ::testing::TestWithParam<BadCase> {};

TEST_P(ScenarioErrors, NamesTheField) {
  const auto dir = fresh_dir();
  const std::string f = write_file(dir / "t.pbtxt", replace(kBase, GetParam().from, GetParam().to));
  const std::string msg = error_of<ConfigError>([&] { load_scenario(f); });
  EXPECT_THAT(msg, StartsWith(f + ": " + GetParam().expected)) << msg;
}

INSTANTIATE_TEST_SUITE_P(
    All, ScenarioErrors,
    ::testing::Values(
        BadCase{"focal_zero", "fx: 250", "fx: 0", "agents[0] ('robot-1').intrinsics.fx: must be > 0 (got 0)"},
        BadCase{"focal_negative", "fy: 260", "fy: -260", "agents[1] ('human-1').intrinsics.fy: must be > 0 (got -260)"},
        BadCase{"camera_inside_box", "centre_w { x: 1.5 y: 0 } size { x: 0.5 y: 0.5 z: 0.5 }",
                "centre_w { x: 0.8 y: 0 } size { x: 0.5 y: 0.5 z: 0.5 }",
                "agents[0] ('robot-1').trajectory: the camera is inside box 'crate'"},
        BadCase{"texture_file_missing", "yaw: 0.2 }",
                "yaw: 0.2 texture { kind: IMAGE_FILE image_path: \"nope.png\" } }",
                "world.boxes[0].texture.image_path: names a file that does not exist"},
        BadCase{"texture_path_without_kind", "yaw: 0.2 }", "yaw: 0.2 texture { image_path: \"a.png\" } }",
                "world.boxes[0].texture.image_path: is set but kind is PROCEDURAL"},
        BadCase{"frame_count_zero", "frame_count: 30", "frame_count: 0",
                "agents[0] ('robot-1').frame_count: must be > 0 (got 0)"},
        BadCase{"frame_count_negative", "frame_count: 30", "frame_count: -5",
                "agents[0] ('robot-1').frame_count: must be > 0 (got -5)"},
        BadCase{"frame_count_huge", "frame_count: 30", "frame_count: 1000000000",
                "agents[0] ('robot-1').frame_count: must be at most 1000000 frames"},
        BadCase{"duration_huge", "duration_s: 2", "duration_s: 1e300",
                "agents[1] ('human-1').duration_s: must give at most 1000000 frames"},
        BadCase{"no_frame_count", "frame_count: 30", "", "agents[0] ('robot-1').frame_count: is required"},
        BadCase{"duplicate_id", "id: 101", "id: 1", "agents[1] ('human-1').id: duplicate agent id 1"},
        BadCase{"duplicate_name", "name: \"human-1\"", "name: \"robot-1\"",
                "agents[1] ('robot-1').name: duplicate agent name"},
        BadCase{"missing_name", "name: \"robot-1\"", "", "agents[0].name: is required"},
        BadCase{"missing_id", "id: 1\n", "", "agents[0] ('robot-1').id: is required"},
        BadCase{"missing_intrinsics", "intrinsics { width: 320 height: 240 fx: 250 fy: 250 cx: 159.5 cy: 119.5 }", "",
                "agents[0] ('robot-1').intrinsics: is required"},
        BadCase{"zero_speed", "speed: 0.4", "speed: 0", "agents[0] ('robot-1').trajectory.speed: must be > 0"},
        BadCase{"bad_frame_rate", "frame_count: 30", "frame_count: 30 frame_rate_hz: -1",
                "agents[0] ('robot-1').frame_rate_hz: must be > 0"},
        BadCase{"box_zero_size", "size { x: 0.5 y: 0.5 z: 0.5 }", "size { x: 0.5 y: 0 z: 0.5 }",
                "world.boxes[0] ('crate').size: every extent must be > 0"},
        BadCase{"marker_id_range", "id: 4", "id: 60", "world.markers[0].id: must be in [0, 49]"},
        BadCase{"unknown_target_marker", "marker: \"m\"", "marker: \"nope\"",
                "agents[0] ('robot-1').known_target.marker: names no marker of the world ('nope'; markers: 'm')"},
        BadCase{"human_known_target", "keyframe_rate_hz: 3", "keyframe_rate_hz: 3 known_target { marker: \"m\" }",
                "agents[1] ('human-1').known_target: is for robots only"},
        BadCase{"human_without_target", "end_xy { x: 1 y: -2 } target_w { x: 2 y: 0 z: 0.5 }", "end_xy { x: 1 y: -2 }",
                "agents[1] ('human-1').trajectory.target_w: is required when look is AT_TARGET"},
        BadCase{"keyframe_rate", "keyframe_rate_hz: 3", "keyframe_rate_hz: 0",
                "agents[1] ('human-1').keyframe_rate_hz: must be > 0"},
        BadCase{"ekf_config_missing", "frame_count: 30", "frame_count: 30 ekf_config: \"ekf/none.pbtxt\"",
                "agents[0] ('robot-1').ekf_config: names a file that does not exist"},
        BadCase{"camera_outside_room", "start_xy { x: -1 y: -2 }", "start_xy { x: -1 y: -4 }",
                "agents[1] ('human-1').trajectory: "},
        BadCase{"distortion_not_invertible", "cy: 119.5 }\n  trajectory { path: ELLIPSE",
                "cy: 119.5 }\n  distortion { model: RADTAN k1: -3 }\n  trajectory { path: ELLIPSE",
                "agents[0] ('robot-1').distortion: is unusable"}),
    [](const ::testing::TestParamInfo<BadCase>& i) { return std::string(i.param.what); });

TEST(Scenario, EmptyWorldIsNamed) {
  const auto dir = fresh_dir();
  const std::string text = replace(
      replace(replace(kBase, "  room { min_w { x: -3 y: -3 z: 0 } max_w { x: 3 y: 3 z: 2.5 } }\n", ""),
              "  boxes { name: \"crate\" centre_w { x: 1.5 y: 0 } size { x: 0.5 y: 0.5 z: 0.5 } yaw: 0.2 }\n", ""),
      "  markers { name: \"m\" id: 4 centre_w { x: 2.99 y: 0 z: 0.6 } yaw: 3.14159265358979 size: 0.4 }\n", "");
  const std::string no_target = replace(text, "  known_target { marker: \"m\" }\n", "");
  const std::string f = write_file(dir / "t.pbtxt", no_target);
  EXPECT_THAT(error_of<ConfigError>([&] { load_scenario(f); }), StartsWith(f + ": world: the world is empty"));
}

TEST(Scenario, NoAgentsIsNamed) {
  const auto dir = fresh_dir();
  const std::string f = write_file(dir / "t.pbtxt", kBase.substr(0, kBase.find("agents {")));
  EXPECT_THAT(error_of<ConfigError>([&] { load_scenario(f); }), StartsWith(f + ": agents: "));
}

std::vector<std::string> shipped_scenarios() {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(fs::path(PARALLAX_SOURCE_DIR) / "deploy" / "scenarios")) {
    if (e.path().extension() == ".pbtxt") out.push_back(e.path().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

TEST(ShippedScenarios, AllParseAndValidate) {
  const auto files = shipped_scenarios();
  ASSERT_GE(files.size(), 3u);
  for (const auto& f : files) {
    SCOPED_TRACE(f);
    const ScenarioFile s = load_scenario(f);
    EXPECT_FALSE(s.scenario.agents.empty());
  }
}

TEST(ShippedScenarios, MeetTheIssueRequirements) {
  const fs::path d = fs::path(PARALLAX_SOURCE_DIR) / "deploy" / "scenarios";
  auto count = [](const ScenarioFile& s, AgentRole r) {
    return std::count_if(s.scenario.agents.begin(), s.scenario.agents.end(),
                         [&](const sim::AgentSpec& a) { return a.role == r; });
  };
  for (const char* name : {"office.pbtxt", "two_robots.pbtxt", "marker_wall.pbtxt"}) {
    SCOPED_TRACE(name);
    const ScenarioFile s = load_scenario((d / name).string());
    for (std::size_t i = 0; i < s.scenario.agents.size(); ++i) {
      const sim::AgentSpec& a = s.scenario.agents[i];
      EXPECT_GE(sim::num_frames(a), 600);
      EXPECT_EQ(a.intrinsics.width, 640);
      EXPECT_EQ(a.intrinsics.height, 480);
      if (a.role == AgentRole::kRobot) {
        EXPECT_NEAR(a.trajectory.height, 0.3, 0.05);
        EXPECT_GE(a.trajectory.speed, 0.2);
        EXPECT_LE(a.trajectory.speed, 1.0);
        EXPECT_EQ(s.options[i].known_target.kind, KnownTarget::Kind::kMarker);
      } else {
        EXPECT_NEAR(a.trajectory.height, 1.6, 0.1);
        EXPECT_GT(a.reported_pose_noise.position_sigma, 0.0);
      }
    }
    EXPECT_GE(count(s, AgentRole::kHuman), 1);
    EXPECT_EQ(count(s, AgentRole::kRobot), std::string(name) == "two_robots.pbtxt" ? 2 : 1);
    if (std::string(name) == "office.pbtxt") {
      EXPECT_GE(s.scenario.world.boxes.size(), 3u);
    }
    if (std::string(name) == "marker_wall.pbtxt") {
      EXPECT_EQ(s.scenario.world.markers.size(), 1u);
    }
  }
}

}  // namespace
}  // namespace parallax::config
