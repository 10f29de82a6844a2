#include "synthetic_sequence.hpp"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <map>
#include <mutex>
#include <numbers>

#if PARALLAX_EKF_TEST_HAVE_CONFIG
#include "parallax/config/scenario.hpp"
#endif
#include "parallax/eval/alignment.hpp"
#include "parallax/sim/trajectory.hpp"
#include "parallax/sim/world.hpp"

namespace parallax::slam::test {

namespace {

// Built-in stand-in for deploy/scenarios/office.pbtxt (used only if the file is missing).
sim::Scenario builtin_scenario(int frames, std::vector<Vec3>& target_w) {
  sim::Scenario sc;
  sc.name = "office (tests/ekf built-in)";
  sc.seed = 7;
  sc.world.room = sim::make_room(8.0, 6.0, 3.0, 11);
  sc.world.boxes.push_back(sim::make_box("desk", -1.0, 2.2, 1.6, 0.8, 0.75, 0.0, 21));
  sc.world.boxes.push_back(sim::make_box("cabinet", 3.2, -1.0, 0.6, 1.2, 1.4, 0.0, 22));
  sc.world.boxes.push_back(sim::make_box("crate", -2.8, -1.8, 0.7, 0.7, 0.6, 0.4, 23));
  sim::make_marker_wall(sc.world, "target", 1.5, 2.2, -std::numbers::pi / 2, 1.4, 1.2, 0, 0.5, 31);
  target_w = sim::marker_corners_w(sc.world.markers.front());
  sim::AgentSpec robot;
  robot.name = "robot";
  robot.role = AgentRole::kRobot;
  robot.id = 1;
  robot.trajectory = sim::robot_trajectory_defaults();
  robot.frame_rate_hz = 30.0;
  robot.frame_count = frames > 0 ? frames : 600;
  robot.image_noise.gaussian_sigma = 2.0;
  robot.image_noise.blur_sigma = 0.5;
  robot.seed = 5;
  sc.agents.push_back(robot);
  return sc;
}

/// deploy/scenarios/office.pbtxt's first robot (its known target), or the built-in stand-in.
sim::Scenario office_scenario(int frames, std::vector<Vec3>& target_w, int& agent) {
  const std::string path = std::string(PARALLAX_SOURCE_DIR) + "/deploy/scenarios/office.pbtxt";
#if PARALLAX_EKF_TEST_HAVE_CONFIG
  const bool have_file = std::filesystem::exists(path);
#else
  const bool have_file = false;  // built without parallax::config
#endif
  if (!have_file) {
    agent = 0;
    return builtin_scenario(frames, target_w);
  }
#if PARALLAX_EKF_TEST_HAVE_CONFIG
  const config::ScenarioFile f = config::load_scenario(path);
  agent = -1;
  for (std::size_t i = 0; i < f.scenario.agents.size(); ++i) {
    if (f.scenario.agents[i].role == AgentRole::kRobot) {
      agent = static_cast<int>(i);
      break;
    }
  }
  if (agent < 0) throw std::runtime_error(path + ": no robot");
  sim::Scenario sc = f.scenario;
  if (frames > 0) sc.agents[agent].frame_count = frames;
  target_w = f.options[agent].known_target.points_w;
  return sc;
#endif
}

}  // namespace

const SyntheticSequence& office_sequence(int frames) {
  static std::mutex mu;
  static std::map<int, std::unique_ptr<SyntheticSequence>> cache;
  std::lock_guard lock(mu);
  auto& slot = cache[frames];
  if (slot) return *slot;
  const auto t0 = std::chrono::steady_clock::now();
  auto seq = std::make_unique<SyntheticSequence>();
  std::vector<Vec3> target_w;
  seq->scenario = office_scenario(frames, target_w, seq->agent);
  const sim::AgentSpec& a = seq->scenario.agents[seq->agent];
  const int n = sim::num_frames(a);
  seq->intrinsics = a.intrinsics;
  const sim::Renderer renderer(seq->scenario.world);
  const sim::RayMap rays(a.intrinsics);
  for (int i = 0; i < n; ++i) {
    const geometry::SE3 T = sim::true_pose(a, i);
    sim::RenderOutput out = renderer.render(rays, T);
    seq->clean.push_back(out.gray);
    seq->depth.push_back(out.depth);
    seq->T_w_c.push_back(T);
    seq->stamps.push_back(sim::frame_stamp(a, i));
    if (i > 0) seq->distance += (T.translation() - seq->T_w_c[i - 1].translation()).norm();
  }
  const geometry::Camera cam(a.intrinsics);
  for (const Vec3& p : target_w) {
    Vec2 uv;
    if (cam.project(seq->T_w_c[0].inverse() * p, uv) && cam.in_image(uv, 20)) seq->known.push_back({p, uv});
  }
  seq->render_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  slot = std::move(seq);
  return *slot;
}

RunResult run_sequence(const SyntheticSequence& seq, const RunOptions& o, MonoSlam** keep) {
  RunResult res;
  const int n = o.frames < 0 ? static_cast<int>(seq.clean.size()) : std::min<int>(o.frames, seq.clean.size());
  EkfOptions eo = o.ekf;
  eo.seed = o.seed;
  auto slam = std::make_unique<MonoSlam>(seq.intrinsics, eo, o.known_target ? seq.T_w_c[0] : geometry::SE3(),
                                         o.known_target ? seq.known : std::vector<KnownPoint>{});
  const geometry::Camera cam(seq.intrinsics);
  LandmarkLedger ledger(eo.converged_sigma_ratio);
  const auto t0 = std::chrono::steady_clock::now();
  double in_view = 0;
  for (int i = 0; i < n; ++i) {
    cv::Mat img = seq.clean[i].clone();
    sim::apply_image_noise(img, seq.scenario.agents[seq.agent].image_noise, sim::mix_seed(o.seed, i));
    const FrameStats st = slam->process_frame(seq.stamps[i], img);
    if (!st.accepted) {
      res.diverged = true;
      break;
    }
    in_view += st.predicted;
    res.ekf_ms_per_frame += st.time_ms;
    res.predict_ms += st.predict_ms;
    res.search_ms += st.search_ms;
    res.update_ms += st.update_ms;
    res.map_ms += st.map_ms;
    ledger.on_frame(*slam);
    for (const auto& b : slam->events().born) {
      const int u = static_cast<int>(std::lround(b.uv.x())), v = static_cast<int>(std::lround(b.uv.y()));
      const float z = seq.depth[i].at<float>(v, u);
      Vec3 ray;
      if (z > 0 && cam.unproject(b.uv, ray)) ledger.set_ground_truth_depth(b.id, z * ray.norm());
    }
    const State& s = slam->state();
    if (!s.is_finite()) {
      res.diverged = true;
      break;
    }
    res.estimate.push_back(s.pose());
    if (o.known_target) {
      const Vec3 e = s.r() - seq.T_w_c[i].translation();
      const Mat3 P = s.camera_covariance().topLeftCorner<3, 3>();
      res.nees_position.push_back(i == 0 ? 3.0 : e.dot(P.ldlt().solve(e)));
      res.max_position_error = std::max(res.max_position_error, e.norm());
      if (e.norm() > 1.0) res.diverged = true;
    }
  }
  res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  res.counters = slam->counters();
  res.landmarks = ledger.records();
  res.mean_features_in_view = n > 0 ? in_view / n : 0;
  res.ekf_ms_per_frame /= std::max(1, n);
  for (double* v : {&res.predict_ms, &res.search_ms, &res.update_ms, &res.map_ms}) *v /= std::max(1, n);
  const int m = static_cast<int>(res.estimate.size());
  std::vector<Vec3> est, gt;
  for (int i = 0; i < m; ++i) {
    est.push_back(res.estimate[i].translation());
    gt.push_back(seq.T_w_c[i].translation());
  }
  eval::Sim3 S;
  if (m >= 3 && eval::umeyama(est, gt, !o.known_target, &S)) {
    double sum = 0;
    for (int i = 0; i < m; ++i) sum += (gt[i] - S.apply(est[i])).squaredNorm();
    res.rmse = std::sqrt(sum / m);
    res.scale = S.s;
  } else {
    res.rmse = std::numeric_limits<double>::infinity();
  }
  if (!res.nees_position.empty()) {
    double sum = 0;
    for (double v : res.nees_position) sum += v;
    res.mean_nees = sum / res.nees_position.size();
  }
  if (keep) *keep = slam.release();
  return res;
}

}  // namespace parallax::slam::test
