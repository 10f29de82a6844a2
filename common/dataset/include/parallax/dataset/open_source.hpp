#pragma once
/// One entry point for commands taking a frame source (`--source WHAT`):
///  * a scenario file (*.pbtxt)  → SyntheticSource of the agent `agent` (default: the first
///                                 robot; the built-in default source);
///  * a folder                   → open_dataset_folder (EuRoC or TUM);
///  * a decimal number ("0")     → VideoSource of that live camera (needs `camera_file`);
///  * anything else              → VideoSource of that video file (needs `camera_file`).
/// Throws ConfigError naming what is missing or wrong.
#include <memory>
#include <string>

#include "parallax/dataset/frame_source.hpp"

namespace parallax::dataset {

struct SourceOptions {
  std::string agent;        ///< scenario sources: agent name
  std::string camera_file;  ///< dataset/video sources: camera file
  int max_frames = -1;      ///< scenario sources: cap on the number of frames
};

/// A dataset folder: EurocDatasetSource if it has mav0/ (camera cam0), else TumDatasetSource;
/// `camera_file` (optional) as their Options::camera_file.
std::unique_ptr<FrameSource> open_dataset_folder(const std::string& dir, const std::string& camera_file = {});

std::unique_ptr<FrameSource> open_frame_source(const std::string& what, const SourceOptions& options = {});

}  // namespace parallax::dataset
