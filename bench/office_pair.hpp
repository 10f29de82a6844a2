#pragma once
/// The benchmarks' robot/human keyframe pair: office.pbtxt frame 300 for both cameras,
/// `features` Shi–Tomasi features of the robot image with σ_ρ = rel_sigma·ρ (tests/coop/
/// sim_pair.hpp), and the human's true pose or its noisy reported pose with covariance.
/// OpenCV is set to one thread (the benchmarks measure one core).
#include <memory>
#include <string>

#include <opencv2/core/utility.hpp>

#include "sim_pair.hpp"

#include "parallax/config/scenario.hpp"

namespace parallax::bench {

inline test::SimPair office_pair(int features, double rel_sigma, bool reported_human_pose) {
  cv::setNumThreads(1);
  const auto file = config::load_scenario(std::string(PARALLAX_SOURCE_DIR) + "/deploy/scenarios/office.pbtxt");
  auto renderer = std::make_shared<const sim::Renderer>(file.scenario.world);
  test::SimPairOptions so;
  so.robot_frame = so.human_frame = 300;
  so.max_features = features;
  so.rel_sigma = rel_sigma;
  so.reported_human_pose = reported_human_pose;
  return test::make_sim_pair(file.scenario, renderer, so, coop::CoopOptions{}.brief);
}

}  // namespace parallax::bench
