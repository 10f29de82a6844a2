// bench_scorers: the matcher's scorers and verifications side by side on the same bands
// (docs/matching.md is this program's output). For each scene (synthetic scenarios with the
// renderer's exact ground truth; real photographs with ground truth from OpenCV's sample data,
// tests/coop/real_pairs.hpp) and each configuration: precision and recall (within 2 px of the
// true projection; recall over the features visible in image 2 with parallax ≥ φ_min), the
// median sub-pixel error of the correct matches, the initializer's time per 100 features on
// one thread, and the bytes a robot sends per feature for it.
//
// Usage: bench_scorers [--out FILE.md] [--note TEXT] [--scenes office,marker_wall,...] [--configs a,b,...]
// (--note: a line under the page's title, e.g. the commit, date and machine measured on)
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/core/utility.hpp>

#include "real_pairs.hpp"
#include "scorer_eval.hpp"

#include "parallax/base/out_file.hpp"

using namespace parallax;

namespace {

struct Config {
  std::string name;
  coop::CoopOptions options;
  int wire_bytes = 0;  ///< per feature, beyond the state (BRIEF descriptors always sent)
  std::string wire_note;
};

std::vector<Config> configs() {
  std::vector<Config> c;
  const int brief = 2 * 32 + 1;         // full + half BRIEF, flag
  const int patches = 2 * 21 * 21 + 8;  // full + half 21×21 patches, sequence headers
  const int sift = 128 + 4;
  auto add = [&](std::string name, auto&& set, int bytes, std::string note) {
    coop::CoopOptions o;  // every configuration from the seed's: BRIEF, no verification
    o.threads = 1;
    o.scorer = coop::ScorerKind::kBrief;
    o.lk.enabled = false;
    o.back_match = false;
    o.ncc.ray_surface = false;  // only the +ray configuration adds the second surface
    set(o);
    c.push_back({std::move(name), o, bytes, std::move(note)});
  };
  add(
      "brief", [](coop::CoopOptions&) {}, brief, "BRIEF");
  add(
      "brief+lk", [](coop::CoopOptions& o) { o.lk.enabled = true; }, brief + patches, "BRIEF + patches");
  add(
      "patch_ncc", [](coop::CoopOptions& o) { o.scorer = coop::ScorerKind::kPatchNcc; }, brief + patches,
      "BRIEF + patches");
  add(
      "patch_ncc+lk", [](coop::CoopOptions& o) { o.scorer = coop::ScorerKind::kPatchNcc, o.lk.enabled = true; },
      brief + patches, "BRIEF + patches");
  add(
      "patch_ncc+lk+ray",
      [](coop::CoopOptions& o) { o.scorer = coop::ScorerKind::kPatchNcc, o.lk.enabled = o.ncc.ray_surface = true; },
      brief + patches, "BRIEF + patches");
  add(
      "patch_ncc+lk+back",
      [](coop::CoopOptions& o) { o.scorer = coop::ScorerKind::kPatchNcc, o.lk.enabled = o.back_match = true; },
      brief + patches, "+ robot image");
  add(
      "sift", [](coop::CoopOptions& o) { o.scorer = coop::ScorerKind::kSift; }, brief + sift, "BRIEF + SIFT");
  add(
      "sift+lk", [](coop::CoopOptions& o) { o.scorer = coop::ScorerKind::kSift, o.lk.enabled = true; },
      brief + sift + patches, "BRIEF + SIFT + patches");
  return c;
}

struct Scene {
  std::string name;
  std::vector<test::SimPair> pairs;
  long long image_bytes = 0;  ///< robot image bytes per keyframe (back-match)
};

std::vector<Scene> scenes(const std::vector<std::string>& wanted) {
  auto want = [&](const std::string& n) {
    return wanted.empty() || std::find(wanted.begin(), wanted.end(), n) != wanted.end();
  };
  coop::DescribeOptions d;
  d.sift_size = coop::SiftOptions{}.keypoint_size;
  const std::string dir = std::string(PARALLAX_SOURCE_DIR) + "/deploy/scenarios/";
  std::vector<Scene> s;
  if (want("office"))
    s.push_back({"office", test::scenario_pairs(dir + "office.pbtxt", test::office_seed_frames(), d)});
  if (want("marker_wall"))
    s.push_back({"marker_wall", test::scenario_pairs(dir + "marker_wall.pbtxt", {{11, 0}, {11, 150}, {11, 300}}, d)});
  if (want("corridor"))
    s.push_back({"corridor", test::scenario_pairs(dir + "corridor.pbtxt",
                                                  {{11, 60}, {11, 200}, {11, 340}, {11, 480}, {11, 620}}, d)});
  if (want("office_reported"))
    s.push_back({"office, reported pose",
                 test::scenario_pairs(dir + "office.pbtxt", test::office_seed_frames(), d, 100, 0.3, true)});
  if (want("corridor_reported"))
    s.push_back({"corridor, reported pose",
                 test::scenario_pairs(dir + "corridor.pbtxt", {{11, 60}, {11, 200}, {11, 340}, {11, 480}, {11, 620}}, d,
                                      100, 0.3, true)});
  if (want("photo_walls"))
    s.push_back(
        {"photo_walls", test::scenario_pairs(std::string(PARALLAX_SOURCE_DIR) + "/tests/coop/data/photo_walls.pbtxt",
                                             {{5, 60}, {5, 200}, {5, 340}, {5, 480}}, d)});
  if (test::real_data_available()) {
    if (want("aloe")) s.push_back({"real: aloe", {test::aloe_pair(d).pair}});
    if (want("graffiti")) s.push_back({"real: graffiti", {test::graffiti_pair(d).pair}});
    if (want("chessboard")) {
      Scene c{"real: chessboard", {}};
      for (int i : {1, 2, 3, 4, 5}) c.pairs.push_back(test::chessboard_pair(i, d).pair);
      s.push_back(std::move(c));
    }
  }
  for (auto& sc : s) {
    if (!sc.pairs.empty()) sc.image_bytes = static_cast<long long>(sc.pairs[0].robot.image.total());
  }
  return s;
}

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  for (std::string t; std::getline(ss, t, ',');)
    if (!t.empty()) out.push_back(t);
  return out;
}

std::string pct(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.1f %%", 100.0 * v);
  return b;
}

}  // namespace

/// The page's head: what the table is and how it was made.
std::string preamble(const std::string& note) {
  std::string p =
      "# The matcher's scorers compared\n\n"
      "Generated by `build/release/bench/bench_scorers --out docs/matching.md` (bench/coop/bench_scorers.cpp); "
      "do not edit by hand.\n";
  if (!note.empty()) p += "\n*" + note + "*\n";
  p += "\nEach scorer and verification on the same bands (docs/method.md, \"The matcher in stages\"): synthetic "
       "pairs with the renderer's exact ground truth (office, marker_wall, corridor — with the true and the reported "
       "human pose —, photo_walls: walls textured with real photographs) and real photographs with ground truth "
       "from OpenCV's sample data (aloe: rectified stereo with true disparity; graffiti: a ~40° viewpoint change "
       "of a planar wall with its true homography; chessboard: calibrated stereo of a repetitive pattern). A match "
       "is correct within 2 px of the true projection; recall is over the features visible in image 2 with "
       "parallax ≥ φ_min; time is the initializer's per 100 features on one thread; bytes are what a robot sends "
       "per feature for the configuration. The default is `patch_ncc+lk`.\n\n";
  return p;
}

int main(int argc, char** argv) {
  std::string out_path, note;
  std::vector<std::string> want_scenes, want_configs;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--out" && i + 1 < argc)
      out_path = argv[++i];
    else if (a == "--note" && i + 1 < argc)
      note = argv[++i];
    else if (a == "--scenes" && i + 1 < argc)
      want_scenes = split(argv[++i]);
    else if (a == "--configs" && i + 1 < argc)
      want_configs = split(argv[++i]);
    else {
      std::cerr << "usage: bench_scorers [--out FILE.md] [--note TEXT] [--scenes a,b] [--configs a,b]\n";
      return 2;
    }
  }
  cv::setNumThreads(1);
  const auto all_scenes = scenes(want_scenes);
  std::ostringstream md;
  md << "| scene | configuration | precision | recall | correct / initialized | sub-pixel error (median) | ms per 100 "
        "features | bytes per feature |\n|---|---|---|---|---|---|---|---|\n";
  std::map<std::string, test::ScorerScore> totals;
  for (const auto& cfg : configs()) {
    if (!want_configs.empty() && std::find(want_configs.begin(), want_configs.end(), cfg.name) == want_configs.end())
      continue;
    for (const auto& sc : all_scenes) {
      const test::ScorerScore s = test::evaluate(sc.pairs, cfg.options);
      totals[cfg.name].add(s);
      long long bytes = cfg.wire_bytes;
      if (cfg.options.back_match)
        bytes += sc.image_bytes / std::max<long long>(1, s.features / static_cast<long long>(sc.pairs.size()));
      char line[512];
      std::snprintf(line, sizeof line, "| %s | %s | %s | %s | %lld / %lld | %.2f px | %.1f | %lld |\n", sc.name.c_str(),
                    cfg.name.c_str(), pct(s.precision()).c_str(), pct(s.recall()).c_str(), s.correct, s.initialized,
                    s.median_subpixel(), s.ms_per_100_features(), bytes);
      md << line;
      std::cout << line << std::flush;
    }
  }
  md << "\n| configuration (all scenes) | precision | recall | correct / initialized | ms per 100 features "
        "|\n|---|---|---|---|---|\n";
  for (const auto& [name, s] : totals) {
    char line[256];
    std::snprintf(line, sizeof line, "| %s | %s | %s | %lld / %lld | %.1f |\n", name.c_str(),
                  pct(s.precision()).c_str(), pct(s.recall()).c_str(), s.correct, s.initialized,
                  s.ms_per_100_features());
    md << line;
  }
  std::cout << "\n" << md.str().substr(md.str().find("| configuration (all")) << std::flush;
  if (!out_path.empty()) {
    try {
      parallax::write_file_atomic(out_path, preamble(note) + md.str());
    } catch (const parallax::IoError& e) {
      std::cerr << "error: " << e.what() << "\n";
      return 1;
    }
  }
  return 0;
}
