// One source of truth for configuration: the default of every option is the C++ struct's, and
// the schema's [default = ...] (what a reader of the .proto sees, and what an empty file gives)
// must say the same. Each schema is checked against its struct here (idl/agent.proto in
// tests/launcher): a default changed on one side only fails, naming the field.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "proto_defaults.hpp"

#include "parallax/config/coop_config.hpp"
#include "parallax/config/coop_config_proto.hpp"
#include "parallax/config/ekf_config.hpp"
#include "parallax/config/ekf_config_proto.hpp"
#include "parallax/config/proto_convert.hpp"
#include "parallax/config/scenario.hpp"
#include "parallax/sim/world.hpp"

namespace parallax::config {
namespace {

using ::testing::IsEmpty;

// idl/coop.proto ↔ coop::CoopOptions (fields the schema does not have, e.g. pose_band_k or
// steering, are the struct's alone).
TEST(Defaults, CoopSchemaMatchesCoopOptions) {
  EXPECT_THAT(test::default_mismatches(to_proto(coop::CoopOptions{})), IsEmpty());
  // What an empty file gives is then the struct's default as well (every field read back).
  EXPECT_EQ(coop_config_text(parse_coop_config("", "empty.pbtxt")), coop_config_text(coop::CoopOptions{}));
}

// idl/ekf.proto ↔ ekf::EkfOptions.
TEST(Defaults, EkfSchemaMatchesEkfOptions) {
  EXPECT_THAT(test::default_mismatches(to_proto(ekf::EkfOptions{})), IsEmpty());
  EXPECT_EQ(ekf_config_text(parse_ekf_config("", "empty.pbtxt")), ekf_config_text(ekf::EkfOptions{}));
}

// idl/camera.proto ↔ geometry::CameraIntrinsics (size, distortion) and KnownPoseSpec (lookup
// tolerances). The camera file writes the coefficients of its model only, and fx..cy have no
// schema default (they are required).
TEST(Defaults, CameraSchemaMatchesCameraSpec) {
  CameraSpec spec;
  spec.known_pose = KnownPoseSpec{};
  const proto::CameraFile c = camera_to_proto(spec, "");
  EXPECT_THAT(test::default_mismatches(c, "", false), IsEmpty());
  EXPECT_TRUE(c.known_pose().has_max_time_offset() && c.known_pose().has_max_gap());
  EXPECT_TRUE(c.intrinsics().has_width() && c.intrinsics().has_height());
}

// idl/scenario.proto ↔ the sim structs and AgentOptions. There is no scenario writer, so the
// fields that mirror a struct's default are listed: a minimal file leaves each of them unset.
// Not mirrored (derived when unset): texture and agent seeds, names ("box<i>"), the trajectory
// (role defaults, sim::robot_trajectory_defaults()), and the scenario seed (schema 1,
// sim::Scenario{} 0 for scenarios built in code).
TEST(Defaults, ScenarioSchemaMatchesSimStructs) {
  const ScenarioFile s = parse_scenario(R"(
world {
  room { min_w { x: -3 y: -3 z: 0 } max_w { x: 3 y: 3 z: 2.5 } }
  boxes { size { x: 0.5 y: 0.5 z: 0.5 } }
  walls { centre_w { x: 2.5 y: 0 z: 1 } }
  markers { centre_w { x: 2.49 y: 0 z: 1 } }
}
agents {
  name: "r" id: 1
  intrinsics { fx: 500 fy: 500 cx: 319.5 cy: 239.5 }
  trajectory { path: ELLIPSE radius_x: 0.8 speed: 0.4 look: AT_TARGET target_w { x: 2 y: 0 z: 1 } }
  frame_count: 1
}
)",
                                        "defaults.pbtxt");
  const sim::World& w = s.scenario.world;
  ASSERT_TRUE(w.room);
  EXPECT_EQ(w.room->name, sim::Room{}.name);
  EXPECT_EQ(w.room->ceiling, sim::Room{}.ceiling);
  const sim::TextureSpec texture;
  EXPECT_EQ(w.room->texture.kind, texture.kind);
  EXPECT_EQ(w.room->texture.metres_per_texel, texture.metres_per_texel);
  EXPECT_EQ(w.room->texture.contrast, texture.contrast);
  ASSERT_EQ(w.boxes.size(), 1u);
  EXPECT_EQ(w.boxes[0].yaw, sim::Box{}.yaw);
  EXPECT_EQ(w.boxes[0].bottom, sim::Box{}.bottom);
  ASSERT_EQ(w.walls.size(), 1u);
  EXPECT_EQ(w.walls[0].yaw, sim::Wall{}.yaw);
  EXPECT_EQ(w.walls[0].width, sim::Wall{}.width);
  EXPECT_EQ(w.walls[0].height, sim::Wall{}.height);
  ASSERT_EQ(w.markers.size(), 1u);
  EXPECT_EQ(w.markers[0].id, sim::Marker{}.id);
  EXPECT_EQ(w.markers[0].yaw, sim::Marker{}.yaw);
  EXPECT_EQ(w.markers[0].size, sim::Marker{}.size);
  EXPECT_EQ(w.markers[0].texels, sim::Marker{}.texels);
  ASSERT_EQ(s.scenario.agents.size(), 1u);
  const sim::AgentSpec& a = s.scenario.agents[0];
  EXPECT_EQ(a.role, sim::AgentSpec{}.role);
  EXPECT_EQ(a.frame_rate_hz, sim::AgentSpec{}.frame_rate_hz);
  EXPECT_EQ(a.start_time_s, sim::AgentSpec{}.start_time_s);
  EXPECT_EQ(a.image_noise.gaussian_sigma, sim::ImageNoise{}.gaussian_sigma);
  EXPECT_EQ(a.image_noise.blur_sigma, sim::ImageNoise{}.blur_sigma);
  EXPECT_EQ(a.reported_pose_noise.position_sigma, sim::PoseNoise{}.position_sigma);
  EXPECT_EQ(a.reported_pose_noise.rotation_sigma, sim::PoseNoise{}.rotation_sigma);
  EXPECT_EQ(s.options[0].keyframe_rate_hz, AgentOptions{}.keyframe_rate_hz);
  EXPECT_EQ(a.intrinsics.width, geometry::CameraIntrinsics{}.width);
  EXPECT_EQ(a.intrinsics.height, geometry::CameraIntrinsics{}.height);
}

}  // namespace
}  // namespace parallax::config
