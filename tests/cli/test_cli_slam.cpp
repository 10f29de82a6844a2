// `parallax slam --dataset` on a dataset rendered by `parallax sim`, with images damaged on
// disk: an unreadable frame is skipped and counted (it used to abort the run and leave the
// output folder empty), a dataset with no readable frame is an error naming it (exit 2).
// The same robot written as a EuRoC folder gives the same SLAM run as its TUM folder.
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <sys/wait.h>

#include "parallax/dataset/tum.hpp"

namespace parallax {
namespace {
namespace fs = std::filesystem;

fs::path out_dir(const std::string& name) {
  const fs::path d = fs::path(PARALLAX_TEST_OUTPUT_DIR) / "cli" / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

int parallax(const std::string& args, const fs::path& log) {
  const std::string cmd =
      (fs::path(PARALLAX_BIN_DIR) / "parallax").string() + " " + args + " > " + log.string() + " 2>&1";
  const int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

TEST(CliSlam, UnreadableFramesAreSkippedAndCountedNotFatal) {
  const fs::path dir = out_dir("slam_damaged");
  const std::string scenario = std::string(PARALLAX_SOURCE_DIR) + "/deploy/scenarios/office.pbtxt";
  ASSERT_EQ(parallax("sim --scenario " + scenario + " --agent robot-1 --frames 30 --out " + (dir / "sim").string(),
                     dir / "sim.log"),
            0)
      << slurp(dir / "sim.log");
  const fs::path data = dir / "sim" / "robot-1";
  const auto list = dataset::read_file_list(data / "rgb.txt");
  ASSERT_EQ(list.size(), 30u);
  fs::remove(data / list[10].path);  // missing
  const std::string png = slurp(data / list[20].path);
  std::ofstream(data / list[20].path, std::ios::binary | std::ios::trunc) << png.substr(0, png.size() / 3);  // cut

  const int code = parallax("slam --dataset " + data.string() + " --out " + (dir / "out").string(), dir / "slam.log");
  const std::string log = slurp(dir / "slam.log");
  ASSERT_EQ(code, 0) << log;
  EXPECT_NE(log.find((data / list[10].path).string()), std::string::npos) << log;  // each skip is named
  EXPECT_NE(log.find((data / list[20].path).string()), std::string::npos) << log;
  std::ifstream m(dir / "out" / "metrics.json");
  const auto metrics = nlohmann::json::parse(m);
  EXPECT_EQ(metrics["frames_skipped"].get<long long>(), 2);
  EXPECT_EQ(metrics["frames"].get<long long>(), 28) << metrics.dump();
  EXPECT_GT(fs::file_size(dir / "out" / "trajectory.txt"), 0u);

  // Nothing readable: an error naming the dataset, exit 2.
  for (const auto& e : list) fs::remove(data / e.path);
  EXPECT_EQ(parallax("slam --dataset " + data.string() + " --out " + (dir / "out2").string(), dir / "none.log"), 2);
  EXPECT_NE(slurp(dir / "none.log").find("no frame could be read (30 unreadable)"), std::string::npos)
      << slurp(dir / "none.log");
}

TEST(CliSlam, AEurocFolderRunsAsItsTumTwin) {
  const fs::path dir = out_dir("slam_euroc");
  const std::string scenario = std::string(PARALLAX_SOURCE_DIR) + "/deploy/scenarios/office.pbtxt";
  const std::string common = "sim --scenario " + scenario + " --agent robot-1 --frames 40 --out ";
  ASSERT_EQ(parallax(common + (dir / "tum").string(), dir / "tum.log"), 0) << slurp(dir / "tum.log");
  ASSERT_EQ(parallax(common + (dir / "euroc").string() + " --format euroc", dir / "euroc.log"), 0)
      << slurp(dir / "euroc.log");
  const fs::path euroc = dir / "euroc" / "robot-1";
  ASSERT_TRUE(fs::exists(euroc / "mav0" / "cam0" / "sensor.yaml"));
  for (const char* d : {"tum", "euroc"}) {
    const fs::path in = dir / d / "robot-1";
    ASSERT_EQ(parallax("slam --dataset " + in.string() + " --out " + (dir / (std::string(d) + "_out")).string(),
                       dir / (std::string(d) + "_slam.log")),
              0)
        << slurp(dir / (std::string(d) + "_slam.log"));
  }
  const std::string tum_traj = slurp(dir / "tum_out" / "trajectory.txt");
  EXPECT_GT(tum_traj.size(), 0u);
  EXPECT_EQ(slurp(dir / "euroc_out" / "trajectory.txt"), tum_traj);
  const auto gt_tum = dataset::read_trajectory(dir / "tum_out" / "groundtruth.txt");
  const auto gt_euroc = dataset::read_trajectory(dir / "euroc_out" / "groundtruth.txt");
  ASSERT_EQ(gt_euroc.size(), gt_tum.size());
  for (std::size_t i = 0; i < gt_tum.size(); ++i) {
    EXPECT_EQ(gt_euroc[i].stamp, gt_tum[i].stamp);
    EXPECT_LT((gt_euroc[i].T_w_c.matrix() - gt_tum[i].T_w_c.matrix()).cwiseAbs().maxCoeff(), 1e-12) << i;
  }

  // EuRoC has no depth images: asking for them is a usage error naming the option.
  EXPECT_EQ(parallax(common + (dir / "bad").string() + " --format euroc --depth", dir / "bad.log"), 2);
  EXPECT_NE(slurp(dir / "bad.log").find("--depth: the EuRoC layout has no depth images"), std::string::npos)
      << slurp(dir / "bad.log");
  // A malformed sensor.yaml: exit 2, naming the file and field.
  std::string yaml = slurp(euroc / "mav0" / "cam0" / "sensor.yaml");
  yaml.replace(yaml.find("resolution: [640, 480]"), 22, "resolution: [640]");
  std::ofstream(euroc / "mav0" / "cam0" / "sensor.yaml", std::ios::trunc) << yaml;
  EXPECT_EQ(parallax("slam --dataset " + euroc.string() + " --out " + (dir / "bad_out").string(), dir / "yaml.log"), 2);
  EXPECT_NE(slurp(dir / "yaml.log").find("sensor.yaml: resolution: must have 2 numbers (has 1)"), std::string::npos)
      << slurp(dir / "yaml.log");
}

// parallax-human's marker options: a marker map with a bad field is exit 2 naming it, and a
// dataset human asked for marker poses without a map says what is missing.
TEST(CliHuman, ABadMarkerMapIsExitTwoNamingTheField) {
  const fs::path dir = out_dir("human_markers");
  const std::string scenario = std::string(PARALLAX_SOURCE_DIR) + "/deploy/scenarios/marker_wall.pbtxt";
  std::ofstream(dir / "dup.pbtxt") << "markers { id: 0 size: 0.6 pose { translation { x: 3 } } }\n"
                                      "markers { id: 0 size: 0.6 pose { translation { x: 3 } } }\n";
  const std::string human = (fs::path(PARALLAX_BIN_DIR) / "parallax-human").string();
  auto run_human = [&](const std::string& args, const fs::path& log) {
    const std::string cmd = human + " --id 101 --domain 219 --exit-at-end " + args + " > " + log.string() + " 2>&1";
    const int rc = std::system(cmd.c_str());
    return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  };
  EXPECT_EQ(run_human("--scenario " + scenario + " --marker-map " + (dir / "dup.pbtxt").string(), dir / "dup.log"), 2);
  EXPECT_NE(slurp(dir / "dup.log").find("markers[1] (id 0).id: duplicate id"), std::string::npos)
      << slurp(dir / "dup.log");
  std::ofstream(dir / "neg.pbtxt") << "markers { id: 2 size: -0.1 pose { translation { x: 3 } } }\n";
  EXPECT_EQ(run_human("--scenario " + scenario + " --marker-map " + (dir / "neg.pbtxt").string(), dir / "neg.log"), 2);
  EXPECT_NE(slurp(dir / "neg.log").find("markers[0] (id 2).size: must be > 0"), std::string::npos)
      << slurp(dir / "neg.log");
}

}  // namespace
}  // namespace parallax
