#pragma once
// Writes a realistic run folder (docs/run_folder.md) from a known ground truth, so the report
// tests can assert numbers: two robots (cooperative and solo), one human, the initializer.
#include <filesystem>
#include <string>

namespace parallax::test {

struct RunFixture {
  std::filesystem::path dir;
  // Known truth used to write the files.
  double coop_noise_m = 0.02;  ///< isotropic σ of the cooperative trajectories
  double solo_noise_m = 0.03;  ///< σ of the solo ones, in the true frame
  double solo_scale = 0.7;     ///< the solo estimate lives in a frame scaled by this
  double coop_landmark_noise_m = 0.05;
  double coop_depth_rel_error = 0.04;  ///< coop depth = gt · (1 ± this), alternating
  int robots = 2;
  int frames = 300;  ///< per robot, 10 Hz
  // Matches written per robot: correct (0.5 px off), wrong (5 px off), visible but missed,
  // and outside (truth behind the human).
  int matches_correct = 8, matches_wrong = 2, matches_missed = 3, matches_outside = 2;
  int landmarks_per_robot = 60;  ///< in map.csv / landmarks.csv (match features come first)
  bool with_match_png = true;    ///< initializer/match.png
};

/// Creates (or replaces) `f.dir` with a complete run folder.
void write_run_folder(const RunFixture& f);

}  // namespace parallax::test
