// The viewer's core without sockets or DDS: the team's state and its JSON (docs/viewer.md),
// and the decimated paths the agents send.
#include <gtest/gtest.h>

#include "parallax/types/decimated_path.hpp"
#include "parallax/view/team_state.hpp"

namespace parallax::view {
namespace {

AgentStatus robot(AgentId id, const std::string& state) {
  AgentStatus s;
  s.agent_id = id;
  s.role = AgentRole::kRobot;
  s.state = state;
  s.seq = 3;
  s.frames = 120;
  s.features = 40;
  s.keyframes_sent = 6;
  s.updates_applied = 5;
  s.messages_rejected = 1;
  s.pose = PoseWithCovariance{geometry::SE3(Quat::Identity(), Vec3(1.0, 2.0, 0.3)), Mat6::Zero()};
  s.true_pose = geometry::SE3(Quat::Identity(), Vec3(1.01, 2.0, 0.3));
  geometry::CameraIntrinsics k;
  k.width = 640;
  k.height = 480;
  k.fx = k.fy = 500;
  k.cx = 319.5;
  k.cy = 239.5;
  s.camera = k;
  s.path = {Eigen::Vector3f(0, 0, 0.3f), Eigen::Vector3f(1.0f, 2.0f, 0.3f)};
  s.true_path = {Eigen::Vector3f(0, 0, 0.3f), Eigen::Vector3f(1.01f, 2.0f, 0.3f)};
  s.landmarks = {LandmarkSummary{7, Eigen::Vector3f(3.0f, 1.0f, 0.5f), true},
                 LandmarkSummary{8, Eigen::Vector3f(3.1234567f, 1.0f, 0.5f), false}};
  return s;
}

TEST(TeamState, WaitingLiveEnded) {
  TeamState t;
  EXPECT_EQ(t.run_state(), RunState::kWaiting);
  t.on_status(robot(1, "running"));
  t.on_status(robot(2, "running"));
  EXPECT_EQ(t.run_state(), RunState::kLive);
  t.on_status(robot(1, "finished"));
  EXPECT_EQ(t.run_state(), RunState::kLive);  // robot 2 still runs
  t.on_gone(2);                               // ... until it vanishes
  EXPECT_EQ(t.run_state(), RunState::kEnded);
  t.on_status(robot(2, "running"));  // it came back (same id, a restart)
  EXPECT_EQ(t.run_state(), RunState::kLive);
}

TEST(TeamState, AGoneAgentStaysInTheTableAsGone) {
  TeamState t;
  t.on_status(robot(1, "running"));
  const auto v = t.version();
  t.on_gone(1);
  EXPECT_GT(t.version(), v);
  t.on_gone(1);  // twice: no change
  t.on_gone(9);  // never seen: ignored
  const auto j = t.snapshot(1, 0, 220);
  ASSERT_EQ(j["agents"].size(), 1u);
  EXPECT_EQ(j["agents"][0]["alive"], false);
  EXPECT_EQ(j["agents"][0]["state"], "running");
  EXPECT_EQ(j["run"], "ended");
}

TEST(TeamState, SnapshotFollowsTheSchema) {
  TeamState t;
  t.on_status(robot(1, "running"));
  t.on_rejected("truncated sample: x");
  t.on_rejected("truncated sample: x");
  const auto j = t.snapshot(17, 1234, 221);
  EXPECT_EQ(j["type"], "state");
  EXPECT_EQ(j["seq"], 17);
  EXPECT_EQ(j["stamp_ns"], 1234);
  EXPECT_EQ(j["domain"], 221);
  EXPECT_EQ(j["run"], "live");
  EXPECT_EQ(j["viewer"]["rejected"], 2);
  EXPECT_EQ(j["viewer"]["rejected_by_reason"]["truncated sample: x"], 2);
  const auto& a = j["agents"][0];
  EXPECT_EQ(a["name"], "robot-1");
  EXPECT_EQ(a["role"], "robot");
  EXPECT_EQ(a["frames"], 120);
  EXPECT_EQ(a["features"], 40);
  EXPECT_EQ(a["keyframes"], 6);
  EXPECT_EQ(a["updates"], 5);
  EXPECT_EQ(a["rejected"], 1);
  EXPECT_EQ(a["pose"]["p"], nlohmann::json::array({1.0, 2.0, 0.3}));
  EXPECT_EQ(a["pose"]["q"], nlohmann::json::array({1.0, 0.0, 0.0, 0.0}));
  EXPECT_EQ(a["true_pose"]["p"][0], 1.01);
  EXPECT_EQ(a["camera"]["width"], 640);
  EXPECT_EQ(a["camera"]["fx"], 500.0);
  EXPECT_EQ(a["path"].size(), 2u);
  EXPECT_EQ(a["true_path"].size(), 2u);
  ASSERT_EQ(a["landmarks"].size(), 2u);
  EXPECT_EQ(a["landmarks"][0], nlohmann::json::array({3.0, 1.0, 0.5, 1}));
  EXPECT_EQ(a["landmarks"][1][0], 3.123);  // rounded to the millimetre
  EXPECT_EQ(a["landmarks"][1][3], 0);
  EXPECT_EQ(a["landmarks_cooperative"], 1);
}

TEST(TeamState, AnAgentWithoutViewerMembersHasNulls) {
  TeamState t;
  AgentStatus s;
  s.agent_id = 900;
  s.role = AgentRole::kInitializer;
  s.state = "running";
  t.on_status(s);
  const auto a = t.snapshot(1, 0, 0)["agents"][0];
  EXPECT_EQ(a["name"], "initializer-900");
  EXPECT_TRUE(a["pose"].is_null());
  EXPECT_TRUE(a["true_pose"].is_null());
  EXPECT_TRUE(a["camera"].is_null());
  EXPECT_TRUE(a["path"].empty());
  EXPECT_TRUE(a["landmarks"].empty());
}

TEST(DecimatedPath, KeepsEvenlySpacedPointsAndTheLastWithinCapacity) {
  DecimatedPath<int> p(8);
  for (int i = 0; i < 1000; ++i) {
    p.push(i);
    const auto pts = p.points();
    ASSERT_LE(pts.size(), 9u);  // capacity + the last point
    ASSERT_EQ(pts.front(), 0);
    ASSERT_EQ(pts.back(), i);
    for (std::size_t k = 1; k + 1 < pts.size(); ++k)
      ASSERT_EQ(pts[k] - pts[k - 1], static_cast<int>(p.stride())) << "at push " << i;
  }
  EXPECT_EQ(p.pushed(), 1000u);
  EXPECT_EQ(p.stride(), 128u);  // doubled at pushes 8, 16, ..., 512; the next at 1024
  EXPECT_THROW(DecimatedPath<int>(1), std::invalid_argument);
}

TEST(DecimatedPath, ShortPathsAreKeptWhole) {
  DecimatedPath<int> p(512);
  for (int i = 0; i < 300; ++i) p.push(i);
  const auto pts = p.points();
  ASSERT_EQ(pts.size(), 300u);
  for (int i = 0; i < 300; ++i) EXPECT_EQ(pts[static_cast<std::size_t>(i)], i);
}

}  // namespace
}  // namespace parallax::view
