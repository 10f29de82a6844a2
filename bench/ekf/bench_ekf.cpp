// Per-frame cost of the inverse-depth EKF (predict + active search + 1-point RANSAC updates +
// map management) at 25/50/100/200 features, on frames rendered once from a synthetic room
// (a camera sliding sideways 3 m from a textured wall, so N features stay in view), and the
// cost of the EKF update alone (StateHelper::update with all N features measured).
#include <memory>
#include <random>

#include <benchmark/benchmark.h>

#include "parallax/sim/renderer.hpp"
#include "parallax/sim/scenario.hpp"
#include "parallax/sim/trajectory.hpp"
#include "parallax/sim/world.hpp"
#include "parallax/slam/mono_slam.hpp"

namespace {

using namespace parallax;

struct Frames {
  geometry::CameraIntrinsics K;
  std::vector<cv::Mat> gray;
  std::vector<TimestampNs> stamps;
};

const Frames& frames() {
  static const Frames f = [] {
    Frames out;
    sim::World w;
    w.room = sim::make_room(8.0, 6.0, 3.0, 3);
    sim::AgentSpec a;
    a.name = "bench";
    a.frame_rate_hz = 30;
    a.trajectory.path = sim::PathKind::kBackAndForth;
    a.trajectory.start_xy = Vec2(-0.4, 0.0);
    a.trajectory.end_xy = Vec2(0.4, 0.0);
    a.trajectory.speed = 0.2;
    a.trajectory.height = 1.3;
    a.trajectory.look = sim::LookMode::kAtTarget;
    a.trajectory.target_w = Vec3(0.0, 3.0, 1.3);
    const sim::Renderer renderer(w);
    const sim::RayMap rays(a.intrinsics);
    out.K = a.intrinsics;
    for (int i = 0; i < 240; ++i) {
      cv::Mat g = renderer.render(rays, sim::true_pose(a, i)).gray;
      sim::apply_image_noise(g, sim::ImageNoise{2.0, 0.5}, 1000 + i);
      out.gray.push_back(g);
      out.stamps.push_back(sim::frame_stamp(a, i));
    }
    return out;
  }();
  return f;
}

ekf::EkfOptions options_for(int n, int corner_grid) {
  ekf::EkfOptions o;
  o.corner_grid = corner_grid;
  o.min_features_in_view = n;
  o.max_new_per_frame = n;
  o.max_features_in_state = n;
  o.corner_min_distance = n > 100 ? 8.0 : 12.0;
  return o;
}

void BM_FrameCost(benchmark::State& bs) {
  const int n = static_cast<int>(bs.range(0)), grid = static_cast<int>(bs.range(1));
  const Frames& f = frames();
  auto slam = std::make_unique<slam::MonoSlam>(f.K, options_for(n, grid));
  // warm-up: fill the map
  int i = 0;
  for (; i < 20; ++i) slam->process_frame(f.stamps[i], f.gray[i]);
  double in_state = 0, predict = 0, search = 0, update = 0, map = 0;
  std::int64_t count = 0;
  for (auto _ : bs) {
    if (i >= static_cast<int>(f.gray.size())) {  // restart the sequence (fresh filter, untimed)
      bs.PauseTiming();
      slam = std::make_unique<slam::MonoSlam>(f.K, options_for(n, grid));
      for (i = 0; i < 20; ++i) slam->process_frame(f.stamps[i], f.gray[i]);
      bs.ResumeTiming();
    }
    const slam::FrameStats st = slam->process_frame(f.stamps[i], f.gray[i]);
    ++i;
    in_state += st.features_in_state;
    predict += st.predict_ms;
    search += st.search_ms;
    update += st.update_ms;
    map += st.map_ms;
    ++count;
  }
  bs.counters["features"] = in_state / count;
  bs.counters["predict_ms"] = predict / count;
  bs.counters["search_ms"] = search / count;
  bs.counters["update_ms"] = update / count;
  bs.counters["map_ms"] = map / count;
}
// Second argument: corner_grid (3, the default, against 1, the whole image, in the same run).
BENCHMARK(BM_FrameCost)
    ->ArgNames({"features", "grid"})
    ->ArgsProduct({{25, 50, 100, 200}, {3, 1}})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(200);

// The EKF update alone: N inverse-depth features, all measured (m = 2N rows).
void BM_Update(benchmark::State& bs) {
  const int n = static_cast<int>(bs.range(0));
  const geometry::Camera cam{geometry::CameraIntrinsics{}};
  ekf::Vec13 x = ekf::Vec13::Zero();
  x(3) = 1.0;
  ekf::Mat13 P = ekf::Mat13::Identity() * 1e-4;
  ekf::State s(x, P);
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(20, 620), v(20, 460);
  for (int k = 0; k < n; ++k) ekf::StateHelper::add_inverse_depth(s, cam, k, Vec2(u(rng), v(rng)), 0.5, 0.5, 1.0);
  std::vector<ekf::FeatureMeasurement> zs;
  for (int k = 0; k < n; ++k) {
    ekf::FeatureMeasurement m;
    m.feature = k;
    Vec2 h;
    Mat26 J;
    ekf::project_inverse_depth(cam, s.r(), s.q(), s.inverse_depth(k), h, &m.H_c, &J);
    m.H_f = J;
    m.residual = Vec2(0.1, -0.1);
    zs.push_back(m);
  }
  for (auto _ : bs) {
    benchmark::DoNotOptimize(ekf::StateHelper::update(s, zs));
  }
  bs.counters["state_dim"] = s.dim();
}
BENCHMARK(BM_Update)->Arg(25)->Arg(50)->Arg(100)->Arg(200)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
