#include "parallax/dataset/synthetic_source.hpp"

#include <algorithm>

namespace parallax::dataset {
namespace {

std::shared_ptr<const sim::Renderer> renderer_or_new(const config::ScenarioFile& s,
                                                     std::shared_ptr<const sim::Renderer> r) {
  return r ? std::move(r) : std::make_shared<const sim::Renderer>(s.scenario.world);
}

}  // namespace

SyntheticSource::SyntheticSource(const config::ScenarioFile& scenario, int agent_index,
                                 std::shared_ptr<const sim::Renderer> renderer, int max_frames)
    : scenario_name_(scenario.scenario.name),
      // A human's camera file names its reported-pose file; the path only matters when the
      // frames are written out (TumDatasetWriter resolves it inside the dataset folder).
      camera_(config::agent_camera(scenario, agent_index, "reported_pose.txt")),
      sim_(scenario.scenario, agent_index, renderer_or_new(scenario, std::move(renderer))) {
  count_ = sim_.num_frames();
  if (max_frames >= 0) count_ = std::min(count_, max_frames);
}

std::unique_ptr<SyntheticSource> SyntheticSource::open(const std::string& scenario_path, const std::string& agent_name,
                                                       int max_frames) {
  const config::ScenarioFile s = config::load_scenario(scenario_path);
  return std::make_unique<SyntheticSource>(s, s.require_agent(agent_name), nullptr, max_frames);
}

Frame SyntheticSource::frame(int i) const {
  sim::Frame f = sim_.frame(i);
  Frame out;
  out.index = f.index;
  out.stamp = f.stamp;
  out.gray = std::move(f.gray);
  out.depth = std::move(f.depth);
  out.T_w_c = f.T_w_c;
  if (sim_.agent().role == AgentRole::kHuman) out.known_pose = f.reported;
  return out;
}

std::optional<Frame> SyntheticSource::next() {
  if (pos_ >= count_) return std::nullopt;
  return frame(pos_++);
}

std::string SyntheticSource::describe() const {
  return "synthetic camera '" + sim_.agent().name + "' of scenario '" + scenario_name_ + "' (" +
         std::to_string(count_) + " frames, " + std::to_string(camera_.intrinsics.width) + "x" +
         std::to_string(camera_.intrinsics.height) + ")";
}

}  // namespace parallax::dataset
