// `parallax match`: the cooperative initializer offline on any image pair (docs/method.md).
//   parallax match --robot-image A --robot-camera CA --human-image B --human-camera CB
//                  --features F --out result.json [--draw out.png] [--config coop.pbtxt]
//                  [--scorer NAME] [--patches P.csv] [--corrupt-fraction F [--corrupt-seed S]]
// Camera files: docs/formats.md (idl/camera.proto); both need known_pose.fixed (T_w_c and its
// covariance; the robot's is its keyframe pose estimate). Features CSV, one row per feature:
//   id,u,v,inverse_depth,sigma_inverse_depth[,ox,oy,oz,dx,dy,dz]
// (optional header line; without the ray, it starts at the robot camera centre through (u, v);
// with it, o is the anchor and d the direction in world coordinates). Bad input → exit 2
// naming the file and row; a feature outside image 1 or too close to its border is kept and
// ends with status invalid_feature.
#include <cmath>
#include <fstream>
#include <numbers>
#include <set>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "command.hpp"

#include "parallax/base/errors.hpp"
#include "parallax/base/log.hpp"
#include "parallax/base/out_file.hpp"
#include "parallax/config/camera_file.hpp"
#include "parallax/config/coop_config.hpp"
#include "parallax/coop/draw.hpp"
#include "parallax/coop/fault_injection.hpp"
#include "parallax/coop/initializer.hpp"
#include "parallax/coop/scorer.hpp"
#include "parallax/dataset/features_csv.hpp"

namespace parallax::cli {
namespace {

struct MatchArgs {
  std::string robot_image, robot_camera, human_image, human_camera, features, out, draw, config, scorer, patches;
  double min_parallax_deg = -1;
  std::string mode;
  double k_sigma = -1;
  bool parallax_clip = false;
  coop::CorruptionOptions corruption;  ///< fault injection, off (fraction 0) by default
};

cv::Mat read_gray(const std::string& path, const geometry::CameraIntrinsics& k, const std::string& camera_file) {
  cv::Mat img = cv::imread(path, cv::IMREAD_UNCHANGED);
  if (img.empty()) throw ConfigError(path, "cannot read the image");
  if (img.depth() != CV_8U)
    throw ConfigError(path, "image must be 8-bit (got OpenCV depth " + std::to_string(img.depth()) + ")");
  if (img.channels() == 3) {
    cv::cvtColor(img, img, cv::COLOR_BGR2GRAY);
  } else if (img.channels() == 4) {
    cv::cvtColor(img, img, cv::COLOR_BGRA2GRAY);
  } else if (img.channels() != 1) {
    throw ConfigError(path, "image must have 1, 3 or 4 channels (got " + std::to_string(img.channels()) + ")");
  }
  if (img.cols != k.width || img.rows != k.height) {
    throw ConfigError(path, "image is " + std::to_string(img.cols) + "x" + std::to_string(img.rows) + " but " +
                                camera_file + " says intrinsics " + std::to_string(k.width) + "x" +
                                std::to_string(k.height));
  }
  return img;
}

PoseWithCovariance fixed_pose(const config::CameraSpec& spec, const std::string& file) {
  if (!spec.known_pose || spec.known_pose->source != config::KnownPoseSpec::Source::kFixed) {
    throw ConfigError(file, "known_pose.fixed is required by `parallax match` (the camera's T_w_c)");
  }
  return {spec.known_pose->T_w_c, spec.known_pose->cov};
}

nlohmann::json vec(const Eigen::Ref<const Eigen::VectorXd>& v) {
  nlohmann::json j = nlohmann::json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i)
    j.push_back(std::isfinite(v[i]) ? nlohmann::json(v[i]) : nlohmann::json(nullptr));
  return j;
}

int run_match(const MatchArgs& a) {
  const config::CameraSpec rc = config::load_camera_file(a.robot_camera);
  const config::CameraSpec hc = config::load_camera_file(a.human_camera);
  coop::CoopOptions options = a.config.empty() ? coop::CoopOptions{} : config::load_coop_config(a.config);
  if (a.min_parallax_deg > 0) options.min_parallax_rad = a.min_parallax_deg * std::numbers::pi / 180.0;
  if (a.k_sigma > 0) options.k_sigma = a.k_sigma;
  if (a.parallax_clip) options.clip_to_parallax_region = true;
  if (a.mode == "polytope") options.search_mode = coop::SearchMode::kPolytope;
  if (a.mode == "covariance") options.search_mode = coop::SearchMode::kCovariance;
  if (a.mode == "final") options.search_mode = coop::SearchMode::kFinal;
  if (!a.scorer.empty() && !coop::scorer_from_string(a.scorer, options.scorer)) {
    throw ConfigError("--scorer: '" + a.scorer + "' is not brief, patch_ncc or sift");
  }
  if (auto e = options.validate(); !e.empty()) throw ConfigError("options: " + e);
  if (!(a.corruption.fraction >= 0 && a.corruption.fraction <= 1)) {
    throw ConfigError("--corrupt-fraction: must be in [0, 1] (got " + std::to_string(a.corruption.fraction) + ")");
  }
  if (auto e = a.corruption.validate(); !e.empty()) throw ConfigError("--corrupt-min-px: " + e);

  RobotKeyframe robot;
  robot.intrinsics = rc.intrinsics;
  robot.pose = fixed_pose(rc, a.robot_camera);
  robot.image = read_gray(a.robot_image, rc.intrinsics, a.robot_camera);
  HumanKeyframe human;
  human.intrinsics = hc.intrinsics;
  human.pose = fixed_pose(hc, a.human_camera);
  human.image = read_gray(a.human_image, hc.intrinsics, a.human_camera);
  const geometry::Camera cam1(rc.intrinsics);
  robot.features = dataset::read_features_csv(a.features, cam1, robot.pose.T_w_c);

  // Descriptors: features outside image 1 or too close to its border get none and are
  // marked invalid (their uv is moved to NaN so the initializer rejects them).
  std::vector<std::string> reason(robot.features.size());
  for (std::size_t i = 0; i < robot.features.size(); ++i) {
    if (!cam1.in_image(robot.features[i].uv)) reason[i] = "outside image 1";
  }
  coop::DescribeOptions describe = coop::describe_options(options);
  if (!a.patches.empty()) describe.patch_side = 0;  // from the file instead
  for (std::size_t i : coop::describe_features(robot, describe)) {
    if (reason[i].empty()) reason[i] = "BRIEF patch leaves image 1";
  }
  if (!a.patches.empty()) {
    robot.patch_side = dataset::read_patches_csv(a.patches, robot);
    for (const auto& f : robot.features) {
      if (f.patch.empty() && f.patch_half.empty() && f.patch_quarter.empty() && cam1.in_image(f.uv)) {
        log().warn("{}: feature {} has no patch: it is answered invalid_feature", a.patches, f.id);
      }
    }
  }
  for (std::size_t i = 0; i < robot.features.size(); ++i) {
    if (!reason[i].empty()) robot.features[i].uv = Vec2::Constant(std::numeric_limits<double>::quiet_NaN());
  }

  coop::CoopDiagnostics d;
  LandmarkUpdate u = coop::initialize(robot, human, options, &d);
  const std::vector<FeatureId> corrupted_ids =
      a.corruption.fraction > 0 ? coop::corrupt_matches(u, robot, d, a.corruption) : std::vector<FeatureId>{};
  const std::set<FeatureId> corrupted(corrupted_ids.begin(), corrupted_ids.end());

  nlohmann::json j;
  j["robot_image"] = a.robot_image;
  j["human_image"] = a.human_image;
  j["options"] = {{"min_parallax_deg", options.min_parallax_rad * 180 / std::numbers::pi},
                  {"search_mode", coop::to_string(options.search_mode)},
                  {"steering", coop::to_string(options.steering)},
                  {"scorer", coop::to_string(options.scorer)},
                  {"lk", options.lk.enabled},
                  {"back_match", options.back_match},
                  {"k_sigma", options.k_sigma},
                  {"epsilon_px", options.epsilon_px},
                  {"clip_to_parallax_region", options.clip_to_parallax_region},
                  {"max_cost", options.max_cost},
                  {"uniqueness_ratio", options.uniqueness_ratio},
                  {"corrupt_fraction", a.corruption.fraction},
                  {"corrupt_seed", a.corruption.seed},
                  {"corrupt_min_px", a.corruption.min_px}};
  const auto& v = d.views.at(0);
  nlohmann::json verts = nlohmann::json::array();
  for (const auto& p : v.vertices) verts.push_back(vec(p));
  nlohmann::json edges = nlohmann::json::array();
  for (const auto& [e0, e1] : v.edges) edges.push_back({e0, e1});
  j["common_region"] = {
      {"empty", v.empty}, {"d_max", v.d_max}, {"volume", v.volume}, {"vertices", verts}, {"edges", edges}};
  nlohmann::json feats = nlohmann::json::array();
  for (std::size_t i = 0; i < u.matches.size(); ++i) {
    const auto& m = u.matches[i];
    const auto& fd = d.features[i];
    nlohmann::json f;
    f["id"] = m.feature_id;
    f["status"] = to_string(m.status);
    if (!reason[i].empty()) f["reason"] = reason[i];
    if (corrupted.count(m.feature_id)) f["corrupted"] = true;  // fault injection: a wrong pixel on purpose
    f["u"] =
        std::isfinite(robot.features[i].uv.x()) ? nlohmann::json(robot.features[i].uv.x()) : nlohmann::json(nullptr);
    f["v"] =
        std::isfinite(robot.features[i].uv.y()) ? nlohmann::json(robot.features[i].uv.y()) : nlohmann::json(nullptr);
    if (fd.has_segment) {
      f["segment"] = {
          {"near", vec(fd.uv_near)}, {"far", vec(fd.uv_far)}, {"pixels", fd.pixels}, {"candidates", fd.candidates}};
    }
    if (fd.best_cost >= 0) {
      f["best_pixel"] = vec(fd.best_px);
      f["cost"] = fd.best_cost;
      f["second_cost"] = fd.second_cost;
      if (fd.lk_ncc > -1.5) f["aligned_ncc"] = fd.lk_ncc;
      if (fd.failed_check != coop::FeatureDiagnostics::Check::kNone) {
        f["failed_check"] = fd.failed_check == coop::FeatureDiagnostics::Check::kAlignment ? "alignment" : "back_match";
      }
    }
    if (m.status == MatchStatus::kInitialized || m.status == MatchStatus::kLowParallax ||
        m.status == MatchStatus::kBehindCamera) {
      f["match"] = vec(m.uv_second);
      f["xyz"] = vec(m.p_w);
      f["covariance"] = vec(Eigen::Map<const Eigen::Matrix<double, 9, 1>>(m.p_w_cov.data()));
      f["parallax_deg"] = m.parallax_rad * 180 / std::numbers::pi;
    }
    feats.push_back(f);
  }
  j["features"] = feats;
  nlohmann::json counts;
  for (int k = 0; k < kMatchStatusCount; ++k) counts[to_string(static_cast<MatchStatus>(k))] = d.status_counts[k];
  j["counts"] = counts;
  j["search_pixels"] = {{"total", d.total_pixels},
                        {"image2", static_cast<long long>(hc.intrinsics.width) * hc.intrinsics.height}};
  j["timings_ms"] = {{"region", d.timings.region_ms},
                     {"smoothing", d.timings.smoothing_ms},
                     {"segments", d.timings.segments_ms},
                     {"matching", d.timings.matching_ms},
                     {"triangulation", d.timings.triangulation_ms},
                     {"total", d.timings.total_ms}};
  write_file_atomic(a.out, j.dump(2) + "\n");
  log().info("match: {} features, {} initialized; common region {} ({} vertices); {} ms", u.matches.size(),
             d.status_counts[0], v.empty ? "empty" : "non-empty", v.vertices.size(), d.timings.total_ms);

  if (!a.draw.empty()) {
    const cv::Mat canvas = coop::draw_match(robot, human, 0, u, d);
    std::vector<std::uint8_t> bytes;
    if (!cv::imencode(std::filesystem::path(a.draw).extension().string(), canvas, bytes))
      throw ConfigError(a.draw, "cannot encode the image (unknown extension?)");
    write_file_atomic(a.draw, std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
  }
  return kExitOk;
}

const CommandRegistrar kMatch{Command{
    "match",
    "Cooperative initializer on an image pair: common region, search segments, scorer (warped-patch ZNCC + "
    "Lucas-Kanade by default), triangulation",
    [](CLI::App& sub) -> std::function<int()> {
      auto args = std::make_shared<MatchArgs>();
      sub.add_option("--robot-image", args->robot_image, "robot keyframe image")->required();
      sub.add_option("--robot-camera", args->robot_camera, "robot camera file (known_pose.fixed = keyframe pose)")
          ->required();
      sub.add_option("--human-image", args->human_image, "second-view image")->required();
      sub.add_option("--human-camera", args->human_camera, "second camera file (known_pose.fixed + covariance)")
          ->required();
      sub.add_option("--features", args->features, "CSV id,u,v,inverse_depth,sigma_inverse_depth[,ox,oy,oz,dx,dy,dz]")
          ->required();
      sub.add_option("--out", args->out, "result JSON")->required();
      sub.add_option(
          "--draw", args->draw,
          "side-by-side picture: common region, segments, matches, and each rejected feature's best candidate "
          "coloured by the reason (no_match, ambiguous, unverified)");
      sub.add_option("--scorer", args->scorer, "brief, patch_ncc or sift (overrides --config; default patch_ncc)")
          ->check(CLI::IsMember({"brief", "patch_ncc", "sift"}));
      sub.add_option("--patches", args->patches,
                     "CSV id,level,v0..v(n-1) (level full/half/quarter, n = side² grey levels): the features' patches "
                     "instead of cutting them from --robot-image");
      sub.add_option("--config", args->config, "CoopConfig text file (idl/coop.proto)");
      sub.add_option("--min-parallax-deg", args->min_parallax_deg, "phi_min (overrides --config)");
      sub.add_option("--mode", args->mode, "search space: final, polytope or covariance")
          ->check(CLI::IsMember({"final", "polytope", "covariance"}));
      sub.add_option("--k-sigma", args->k_sigma, "covariance interval rho +- k sigma");
      sub.add_flag("--parallax-clip", args->parallax_clip, "clip each ray to the exact parallax >= phi_min region");
      sub.add_option("--corrupt-fraction", args->corruption.fraction,
                     "fault injection: replace this fraction [0, 1] of the initialized matches by wrong pixels along "
                     "their segments (marked \"corrupted\" in the result; default 0: off)");
      sub.add_option("--corrupt-seed", args->corruption.seed, "fault injection seed (default 1)");
      sub.add_option("--corrupt-min-px", args->corruption.min_px,
                     "a wrong pixel is at least this far from the match (default 2)");
      return [args]() { return run_match(*args); };
    }}};

}  // namespace
}  // namespace parallax::cli
