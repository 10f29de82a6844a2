// Renderer speed: a 640×480 frame of a 20-polygon room (room 6 + two boxes 10 + two walls +
// a marker wall 2), camera moving along a robot loop. Run with
//   bench_sim --benchmark_repetitions=9 --benchmark_report_aggregates_only=true
// and quote the median (single thread; the renderer never spawns threads).
#include <numbers>

#include <benchmark/benchmark.h>

#include "parallax/sim/renderer.hpp"

namespace {

using namespace parallax;
using namespace parallax::sim;

World room20() {
  World w;
  w.room = make_room(8.0, 6.0, 3.0, 7);
  w.boxes.push_back(make_box("crate", 1.0, -1.0, 0.6, 0.5, 0.7, 0.3, 100));
  w.boxes.push_back(make_box("table", -1.2, 1.3, 1.2, 0.7, 0.75, -0.2, 101));
  Wall a;
  a.name = "partition";
  a.centre_w = Vec3(2.5, 1.5, 1.0);
  a.yaw = std::numbers::pi;
  a.width = 1.5;
  a.height = 2.0;
  a.texture.seed = 102;
  w.walls.push_back(a);
  Wall b = a;
  b.name = "screen";
  b.centre_w = Vec3(-2.5, -2.0, 0.8);
  b.yaw = 0.4;
  b.texture.seed = 103;
  w.walls.push_back(b);
  make_marker_wall(w, "marker_wall", -3.0, 0.0, 0.0, 1.5, 1.5, 3, 0.6, 104);
  return w;
}

const Renderer& renderer() {
  static const Renderer r(room20());
  return r;
}

void render_loop(benchmark::State& state, const geometry::CameraIntrinsics& K) {
  const Renderer& r = renderer();
  if (r.num_polygons() != 20) state.SkipWithError("world does not have 20 polygons");
  const RayMap rays(K);
  const Trajectory traj(robot_trajectory_defaults());
  RenderOutput out;
  int i = 0;
  for (auto _ : state) {
    r.render(rays, traj.T_w_c((i++ % 300) / 30.0), out);
    benchmark::DoNotOptimize(out.gray.data);
  }
}

void BM_RenderRoom20_Pinhole(benchmark::State& state) {
  render_loop(state, geometry::CameraIntrinsics{});
}

void BM_RenderRoom20_RadTan(benchmark::State& state) {
  geometry::CameraIntrinsics K;
  K.model = geometry::DistortionModel::kRadTan;
  K.distortion = {-0.28, 0.08, 1e-3, -5e-4, 0.0};
  render_loop(state, K);
}

void BM_ImageNoise(benchmark::State& state) {
  cv::Mat img(480, 640, CV_8UC1, cv::Scalar(128));
  ImageNoise n{2.0, 0.8};
  std::uint64_t seed = 0;
  for (auto _ : state) {
    cv::Mat g = img.clone();
    apply_image_noise(g, n, ++seed);
    benchmark::DoNotOptimize(g.data);
  }
}

void BM_BuildRoom20Textures(benchmark::State& state) {
  const World w = room20();
  for (auto _ : state) {
    Renderer r(w);
    benchmark::DoNotOptimize(r.num_polygons());
  }
}

BENCHMARK(BM_RenderRoom20_Pinhole)->Unit(benchmark::kMillisecond)->MinTime(1.0);
BENCHMARK(BM_RenderRoom20_RadTan)->Unit(benchmark::kMillisecond)->MinTime(1.0);
BENCHMARK(BM_ImageNoise)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_BuildRoom20Textures)->Unit(benchmark::kMillisecond)->Iterations(2);

}  // namespace

BENCHMARK_MAIN();
