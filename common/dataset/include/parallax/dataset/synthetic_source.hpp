#pragma once
/// One camera of a scenario rendered by parallax::sim — the built-in default frame source.
/// Frames carry the exact depth map and ground-truth pose; for a human, also the pose its
/// sensors report (ground truth + the scenario's reported-pose noise, with its covariance).
#include <memory>

#include "parallax/config/scenario.hpp"
#include "parallax/dataset/frame_source.hpp"
#include "parallax/sim/renderer.hpp"

namespace parallax::dataset {

class SyntheticSource : public FrameSource {
 public:
  /// `renderer` may be shared between the agents of one scenario (textures built once);
  /// nullptr builds one. `max_frames` ≥ 0 caps the number of frames.
  SyntheticSource(const config::ScenarioFile& scenario, int agent_index,
                  std::shared_ptr<const sim::Renderer> renderer = nullptr, int max_frames = -1);

  /// Loads the scenario file and picks the agent by name (ConfigError if there is none).
  static std::unique_ptr<SyntheticSource> open(const std::string& scenario_path, const std::string& agent_name,
                                               int max_frames = -1);

  std::optional<Frame> next() override;
  const config::CameraSpec& camera() const override { return camera_; }
  std::optional<std::int64_t> size() const override { return count_; }
  std::string describe() const override;

  const sim::AgentSpec& agent() const { return sim_.agent(); }
  /// Random access (frames depend only on the scenario, the agent and the index).
  Frame frame(int i) const;

 private:
  std::string scenario_name_;
  config::CameraSpec camera_;
  sim::AgentSimulator sim_;
  int count_ = 0;
  int pos_ = 0;
};

}  // namespace parallax::dataset
