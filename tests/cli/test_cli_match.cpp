// `parallax match` on files written from a synthetic marker_wall pair: the JSON answers every
// feature with the same status as the library on the same inputs, the picture is drawn, and
// bad input exits 2 naming the file and row.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sys/wait.h>

#include "sim_pair.hpp"

#include "parallax/config/camera_file.hpp"
#include "parallax/config/scenario.hpp"
#include "parallax/coop/scorer.hpp"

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
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

int run(const std::string& args, const fs::path& log) {
  const std::string cmd =
      (fs::path(PARALLAX_BIN_DIR) / "parallax").string() + " match " + args + " > " + log.string() + " 2>&1";
  const int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

void save_camera(const fs::path& p, const std::string& name, const geometry::CameraIntrinsics& k,
                 const PoseWithCovariance& pose) {
  config::CameraSpec spec;
  spec.name = name;
  spec.intrinsics = k;
  config::KnownPoseSpec kp;
  kp.source = config::KnownPoseSpec::Source::kFixed;
  kp.T_w_c = pose.T_w_c;
  kp.cov = pose.cov;
  spec.known_pose = kp;
  config::save_camera_file(p.string(), spec);
}

/// id,u,v,inverse_depth,sigma_inverse_depth,ox,oy,oz,dx,dy,dz — the exact rays of the pair.
void save_features(const fs::path& p, const RobotKeyframe& kf) {
  std::ofstream out(p);
  out << "id,u,v,inverse_depth,sigma_inverse_depth,ox,oy,oz,dx,dy,dz\n";
  char buf[512];
  for (const auto& f : kf.features) {
    const Vec6& y = f.inverse_depth;
    const double th = y(3), ph = y(4);
    const Vec3 d(std::cos(ph) * std::sin(th), -std::sin(ph), std::cos(ph) * std::cos(th));
    std::snprintf(buf, sizeof buf, "%d,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n",
                  static_cast<int>(f.id), f.uv.x(), f.uv.y(), y(5), std::sqrt(f.inverse_depth_cov(5, 5)), y(0), y(1),
                  y(2), d.x(), d.y(), d.z());
    out << buf;
  }
}

/// id,level,v0..v(n-1) for every level a feature has.
void save_patches(const fs::path& p, const RobotKeyframe& kf) {
  std::ofstream out(p);
  out << "id,level,values\n";
  for (const auto& f : kf.features) {
    const std::pair<const char*, const std::vector<std::uint8_t>*> levels[] = {
        {"full", &f.patch}, {"half", &f.patch_half}, {"quarter", &f.patch_quarter}};
    for (const auto& [name, v] : levels) {
      if (v->empty()) continue;
      out << f.id << ',' << name;
      for (const std::uint8_t g : *v) out << ',' << static_cast<int>(g);
      out << '\n';
    }
  }
}

struct Files {
  fs::path dir, robot_image, robot_camera, human_image, human_camera, features;
  std::string args(const fs::path& features_file, const fs::path& out, const fs::path& draw = {},
                   const std::string& extra = {}) const {
    std::string a = extra + " " + "--robot-image " + robot_image.string() + " --robot-camera " + robot_camera.string() +
                    " --human-image " + human_image.string() + " --human-camera " + human_camera.string() +
                    " --features " + features_file.string() + " --out " + out.string();
    if (!draw.empty()) a += " --draw " + draw.string();
    return a;
  }
};

Files write_pair(const test::SimPair& p, const std::string& name) {
  Files f;
  f.dir = out_dir(name);
  f.robot_image = f.dir / "robot.png";
  f.human_image = f.dir / "human.png";
  f.robot_camera = f.dir / "robot_camera.pbtxt";
  f.human_camera = f.dir / "human_camera.pbtxt";
  f.features = f.dir / "features.csv";
  cv::imwrite(f.robot_image.string(), p.robot.image);
  cv::imwrite(f.human_image.string(), p.human.image);
  save_camera(f.robot_camera, "robot", p.robot.intrinsics, p.robot.pose);
  save_camera(f.human_camera, "human", p.human.intrinsics, p.human.pose);
  save_features(f.features, p.robot);
  return f;
}

test::SimPair marker_wall_pair() {
  const auto file = config::load_scenario(std::string(PARALLAX_SOURCE_DIR) + "/deploy/scenarios/marker_wall.pbtxt");
  auto renderer = std::make_shared<const sim::Renderer>(file.scenario.world);
  test::SimPairOptions so;
  so.max_features = 30;
  so.robot_frame = so.human_frame = 150;
  so.seed = 250;
  so.keep = [](const Vec3& x) { return std::abs(x.x() - 3.0) < 0.01; };
  return test::make_sim_pair(file.scenario, renderer, so, coop::CoopOptions{}.brief);
}

TEST(CliMatch, AnswersEveryFeatureAsTheLibraryDoesAndDraws) {
  const test::SimPair p = marker_wall_pair();
  const Files f = write_pair(p, "match_ok");
  const fs::path json = f.dir / "result.json", png = f.dir / "match.png", log = f.dir / "log.txt";
  ASSERT_EQ(run(f.args(f.features, json, png), log), 0) << slurp(log);
  const nlohmann::json j = nlohmann::json::parse(slurp(json));

  const LandmarkUpdate u = coop::initialize(p.robot, p.human, coop::CoopOptions{});
  ASSERT_EQ(j["features"].size(), u.matches.size());
  int initialized = 0;
  for (std::size_t i = 0; i < u.matches.size(); ++i) {
    const auto& jf = j["features"][i];
    EXPECT_EQ(jf["id"].get<int>(), u.matches[i].feature_id);
    EXPECT_EQ(jf["status"].get<std::string>(), to_string(u.matches[i].status)) << "feature " << i;
    if (u.matches[i].status == MatchStatus::kInitialized) {
      ++initialized;
      ASSERT_TRUE(jf.contains("match") && jf.contains("xyz") && jf.contains("covariance") && jf.contains("segment"));
      EXPECT_NEAR(jf["match"][0].get<double>(), u.matches[i].uv_second.x(), 1e-6);
      EXPECT_NEAR(jf["xyz"][2].get<double>(), u.matches[i].p_w.z(), 1e-6);
      EXPECT_EQ(jf["covariance"].size(), 9u);
    }
  }
  EXPECT_GT(initialized, 10);
  EXPECT_EQ(j["counts"]["initialized"].get<int>(), initialized);
  EXPECT_FALSE(j["common_region"]["empty"].get<bool>());
  EXPECT_GE(j["common_region"]["vertices"].size(), 4u);
  const cv::Mat pic = cv::imread(png.string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(pic.empty());
  EXPECT_EQ(pic.cols, p.robot.image.cols + p.human.image.cols);
}

TEST(CliMatch, BadInputExitsTwoNamingTheFileAndRow) {
  const test::SimPair p = marker_wall_pair();
  const Files f = write_pair(p, "match_bad");
  const fs::path json = f.dir / "result.json", log = f.dir / "log.txt";
  auto expect_error = [&](const fs::path& features, const std::string& needle) {
    EXPECT_EQ(run(f.args(features, json), log), 2) << slurp(log);
    EXPECT_NE(slurp(log).find(needle), std::string::npos) << "expected '" << needle << "' in: " << slurp(log);
  };
  const fs::path nan_sigma = f.dir / "nan_sigma.csv";
  std::ofstream(nan_sigma) << "id,u,v,inverse_depth,sigma_inverse_depth\n1,320,240,0.5,0.1\n2,300,200,0.5,nan\n";
  expect_error(nan_sigma, nan_sigma.string() + ": row 3: column sigma_inverse_depth is not finite");
  const fs::path negative = f.dir / "negative.csv";
  std::ofstream(negative) << "1,320,240,0.5,-0.1\n";
  expect_error(negative, negative.string() + ": row 1: sigma_inverse_depth must be >= 0");
  const fs::path short_row = f.dir / "short.csv";
  std::ofstream(short_row) << "1,320,240,0.5,0.1\n2,300,200\n";
  expect_error(short_row, short_row.string() + ": row 2: expected 5 columns");
  const fs::path huge_id = f.dir / "huge_id.csv";  // would wrap to INT64_MIN through a double
  std::ofstream(huge_id) << "1,320,240,0.5,0.1\n99999999999999999999,300,200,0.5,0.1\n";
  expect_error(huge_id, huge_id.string() + ": row 2: id '99999999999999999999' is not a whole number");
  expect_error(f.dir, f.dir.string() + ": is a directory, not a features file");  // was "no features"
  const fs::path half_id = f.dir / "half_id.csv";
  std::ofstream(half_id) << "1.5,320,240,0.5,0.1\n";
  expect_error(half_id, half_id.string() + ": row 1: id '1.5' is not a whole number");
  // An image of the wrong size for its camera file.
  cv::Mat small(100, 100, CV_8UC1, cv::Scalar(7));
  cv::imwrite((f.dir / "small.png").string(), small);
  Files wrong_size = f;
  wrong_size.human_image = f.dir / "small.png";
  EXPECT_EQ(run(wrong_size.args(f.features, json), log), 2) << slurp(log);
  EXPECT_NE(slurp(log).find("small.png"), std::string::npos) << slurp(log);
  // A camera file without a known pose.
  std::ofstream(f.dir / "no_pose.pbtxt")
      << "intrinsics { width: 640 height: 480 fx: 500 fy: 500 cx: 319.5 cy: 239.5 }\n";
  Files no_pose = f;
  no_pose.human_camera = f.dir / "no_pose.pbtxt";
  EXPECT_EQ(run(no_pose.args(f.features, json), log), 2) << slurp(log);
  EXPECT_NE(slurp(log).find("known_pose.fixed"), std::string::npos) << slurp(log);
}

/// --scorer picks the scorer as the library's option does; --patches gives the same answers
/// as the patches cut from the robot image when it holds exactly those patches.
TEST(CliMatch, ScorerAndPatchesFileAnswerAsTheLibrary) {
  const test::SimPair p = marker_wall_pair();
  const Files f = write_pair(p, "match_scorer");
  const fs::path log = f.dir / "log.txt";
  auto statuses = [](const nlohmann::json& j) {
    std::vector<std::string> s;
    for (const auto& jf : j["features"]) s.push_back(jf["status"].get<std::string>());
    return s;
  };
  auto library = [&](coop::ScorerKind scorer) {
    coop::CoopOptions o;
    o.scorer = scorer;
    std::vector<std::string> s;
    for (const auto& m : coop::initialize(p.robot, p.human, o).matches) s.push_back(to_string(m.status));
    return s;
  };
  const fs::path brief = f.dir / "brief.json";
  ASSERT_EQ(run(f.args(f.features, brief, {}, "--scorer brief"), log), 0) << slurp(log);
  const nlohmann::json jb = nlohmann::json::parse(slurp(brief));
  EXPECT_EQ(jb["options"]["scorer"].get<std::string>(), "brief");
  EXPECT_EQ(statuses(jb), library(coop::ScorerKind::kBrief));

  const fs::path from_image = f.dir / "from_image.json";
  ASSERT_EQ(run(f.args(f.features, from_image, {}, "--scorer patch_ncc"), log), 0) << slurp(log);
  const nlohmann::json ji = nlohmann::json::parse(slurp(from_image));
  EXPECT_EQ(ji["options"]["scorer"].get<std::string>(), "patch_ncc");
  EXPECT_EQ(statuses(ji), library(coop::ScorerKind::kPatchNcc));
  EXPECT_GT(ji["counts"]["initialized"].get<int>(), 10);

  RobotKeyframe described = p.robot;
  coop::describe_features(described, coop::describe_options(coop::CoopOptions{}));
  const fs::path patches = f.dir / "patches.csv", from_file = f.dir / "from_file.json";
  save_patches(patches, described);
  ASSERT_EQ(run(f.args(f.features, from_file, {}, "--scorer patch_ncc --patches " + patches.string()), log), 0)
      << slurp(log);
  const nlohmann::json jf = nlohmann::json::parse(slurp(from_file));
  EXPECT_EQ(statuses(jf), statuses(ji));
  ASSERT_EQ(jf["features"].size(), ji["features"].size());
  for (std::size_t i = 0; i < ji["features"].size(); ++i) {
    if (!ji["features"][i].contains("match")) continue;
    EXPECT_NEAR(jf["features"][i]["match"][0].get<double>(), ji["features"][i]["match"][0].get<double>(), 1e-9) << i;
  }

  EXPECT_EQ(run(f.args(f.features, from_file, {}, "--scorer orb"), log), 2) << slurp(log);
  EXPECT_NE(slurp(log).find("--scorer: orb"), std::string::npos) << slurp(log);
}

// Fault injection (--corrupt-fraction): every initialized match replaced by a pixel at least
// --corrupt-min-px from the true one along its segment and marked; the other statuses as
// without it; out of range → exit 2 naming the option.
TEST(CliMatch, CorruptFractionReplacesAndMarksMatches) {
  const test::SimPair p = marker_wall_pair();
  const Files f = write_pair(p, "match_corrupt");
  const fs::path clean = f.dir / "clean.json", bad = f.dir / "corrupted.json", log = f.dir / "log.txt";
  ASSERT_EQ(run(f.args(f.features, clean), log), 0) << slurp(log);
  ASSERT_EQ(run(f.args(f.features, bad, {}, "--corrupt-fraction 1 --corrupt-min-px 3"), log), 0) << slurp(log);
  const nlohmann::json jc = nlohmann::json::parse(slurp(clean)), jb = nlohmann::json::parse(slurp(bad));
  ASSERT_EQ(jc["features"].size(), jb["features"].size());
  EXPECT_EQ(jb["options"]["corrupt_fraction"].get<double>(), 1.0);
  int corrupted = 0, initialized = 0;
  for (std::size_t i = 0; i < jc["features"].size(); ++i) {
    const auto &c = jc["features"][i], &b = jb["features"][i];
    EXPECT_FALSE(c.contains("corrupted")) << i;
    if (c["status"] != "initialized") {
      EXPECT_EQ(b["status"], c["status"]) << i;
      EXPECT_FALSE(b.contains("corrupted")) << i;
      continue;
    }
    ++initialized;
    if (!b.value("corrupted", false)) continue;
    ++corrupted;
    const double du = b["match"][0].get<double>() - c["match"][0].get<double>();
    const double dv = b["match"][1].get<double>() - c["match"][1].get<double>();
    EXPECT_GE(std::hypot(du, dv), 3.0 - 1e-9) << "feature " << i;
  }
  ASSERT_GT(initialized, 10);
  // A match is left as it was only where its segment is too short for a pixel 3 px away.
  EXPECT_GE(corrupted, initialized * 8 / 10) << corrupted << " of " << initialized;

  EXPECT_EQ(run(f.args(f.features, bad, {}, "--corrupt-fraction 1.5"), log), 2) << slurp(log);
  EXPECT_NE(slurp(log).find("--corrupt-fraction"), std::string::npos) << slurp(log);
  EXPECT_EQ(run(f.args(f.features, bad, {}, "--corrupt-fraction 0.5 --corrupt-min-px -1"), log), 2) << slurp(log);
  EXPECT_NE(slurp(log).find("--corrupt-min-px"), std::string::npos) << slurp(log);
}

TEST(CliMatch, BadPatchesFileExitsTwoNamingTheFileAndRow) {
  const test::SimPair p = marker_wall_pair();
  const Files f = write_pair(p, "match_bad_patches");
  const fs::path json = f.dir / "result.json", log = f.dir / "log.txt";
  const int id = static_cast<int>(p.robot.features.at(0).id);
  const std::string good = std::to_string(id) + ",full" + [] {
    std::string v;
    for (int k = 0; k < 21 * 21; ++k) v += ",128";
    return v;
  }();
  auto expect_error = [&](const std::string& name, const std::string& content, const std::string& needle) {
    const fs::path file = f.dir / name;
    std::ofstream(file) << content;
    EXPECT_EQ(run(f.args(f.features, json, {}, "--patches " + file.string()), log), 2) << slurp(log);
    EXPECT_NE(slurp(log).find(file.string() + needle), std::string::npos)
        << "expected '" << file.string() + needle << "' in: " << slurp(log);
  };
  expect_error("count.csv", "id,level,values\n" + good + "\n" + std::to_string(id) + ",half,1,2,3\n",
               ": row 3: 3 grey levels: not an odd square side");
  expect_error("level.csv", good.substr(0, good.find(',')) + ",huge" + good.substr(good.find(",full") + 5) + "\n",
               ": row 1: level 'huge' is not full, half or quarter");
  expect_error("value.csv", good + "\n" + std::to_string(id) + ",half,300" + good.substr(good.find(",full") + 9) + "\n",
               ": row 2: value 300 is not a grey level 0..255");
  expect_error("unknown.csv", "987654" + good.substr(good.find(',')) + "\n",
               ": row 1: feature id 987654 is not in the features file");
  expect_error("twice.csv", good + "\n" + good + "\n", ": row 2: a second full patch for feature");
  expect_error("empty.csv", "id,level,values\n", ": no patches");
}

}  // namespace
}  // namespace parallax
