#include "parallax/dataset/open_source.hpp"

#include <filesystem>

#include "parallax/base/errors.hpp"
#include "parallax/config/scenario.hpp"
#include "parallax/dataset/euroc.hpp"
#include "parallax/dataset/synthetic_source.hpp"
#include "parallax/dataset/tum_dataset.hpp"
#include "parallax/dataset/video_source.hpp"

namespace parallax::dataset {

std::unique_ptr<FrameSource> open_dataset_folder(const std::string& dir, const std::string& camera_file) {
  if (is_euroc_folder(dir)) {
    EurocDatasetSource::Options e;
    e.camera_file = camera_file;
    return std::make_unique<EurocDatasetSource>(dir, e);
  }
  TumDatasetSource::Options t;
  t.camera_file = camera_file;
  return std::make_unique<TumDatasetSource>(dir, t);
}

std::unique_ptr<FrameSource> open_frame_source(const std::string& what, const SourceOptions& o) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (what.empty())
    throw ConfigError("--source", "is empty (a scenario .pbtxt, a dataset folder, a video file or a camera index)");
  if (fs::path(what).extension() == ".pbtxt") {
    const config::ScenarioFile s = config::load_scenario(what);
    int index = -1;
    if (!o.agent.empty()) {
      index = s.require_agent(o.agent);
    } else {
      for (std::size_t i = 0; i < s.scenario.agents.size() && index < 0; ++i) {
        if (s.scenario.agents[i].role == AgentRole::kRobot) index = static_cast<int>(i);
      }
      if (index < 0) index = 0;
    }
    return std::make_unique<SyntheticSource>(s, index, nullptr, o.max_frames);
  }
  if (fs::is_directory(what, ec)) return open_dataset_folder(what, o.camera_file);
  if (o.camera_file.empty()) {
    throw ConfigError(what, "a video file or live camera needs a camera file with its intrinsics (--camera FILE)");
  }
  return std::make_unique<VideoSource>(what, config::load_camera_file(o.camera_file));
}

}  // namespace parallax::dataset
