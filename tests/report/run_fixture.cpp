#include "run_fixture.hpp"

#include <cmath>
#include <fstream>
#include <numbers>
#include <random>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "parallax/config/camera_file.hpp"
#include "parallax/eval/trajectory.hpp"
#include "parallax/geometry/camera.hpp"
#include "parallax/geometry/so3.hpp"

namespace parallax::test {
namespace fs = std::filesystem;
using geometry::SE3;

namespace {

/// Camera looking along `forward` (horizontal), world z up, camera y down.
SE3 camera_pose(const Vec3& centre, const Vec3& forward) {
  const Vec3 z = forward.normalized();
  const Vec3 y(0, 0, -1);
  const Vec3 x = y.cross(z);
  Mat3 R;
  R.col(0) = x;
  R.col(1) = y;
  R.col(2) = z;
  return SE3(R, centre);
}

eval::Trajectory robot_truth(int id, int frames) {
  eval::Trajectory t;
  const double r = 2.0 + id, phase = 0.7 * id;
  for (int k = 0; k < frames; ++k) {
    const double a = phase + 1.5 * std::numbers::pi * k / frames;
    const Vec3 c(r * std::cos(a), r * std::sin(a), 0.3);
    const Vec3 tangent(-std::sin(a), std::cos(a), 0.0);
    t.push_back(from_seconds(10.0 + 0.1 * k), camera_pose(c, tangent));
  }
  return t;
}

eval::Trajectory human_truth(int frames) {
  eval::Trajectory t;
  for (int k = 0; k < frames; ++k) {
    const double s = static_cast<double>(k) / frames;
    const Vec3 c(-3.0 + 6.0 * s, -4.5, 1.6);
    t.push_back(from_seconds(10.0 + 0.1 * k), camera_pose(c, Vec3(0.1, 1.0, 0.0)));
  }
  return t;
}

void write_json(const fs::path& p, const nlohmann::json& j) {
  std::ofstream(p) << j.dump(2) << "\n";
}

}  // namespace

void write_run_folder(const RunFixture& f) {
  fs::remove_all(f.dir);
  fs::create_directories(f.dir);
  std::mt19937 rng(42);
  std::normal_distribution<double> n01(0.0, 1.0);
  auto noise3 = [&](double s) { return Vec3(s * n01(rng), s * n01(rng), s * n01(rng)); };

  geometry::CameraIntrinsics k;  // 640×480, f = 500
  const geometry::Camera cam(k);
  const eval::Trajectory human = human_truth(f.frames);
  // Human keyframes every 10 frames.
  std::vector<std::pair<KeyframeSeq, std::size_t>> human_kf;
  for (std::size_t i = 0, seq = 0; i < human.size(); i += 10, ++seq) human_kf.emplace_back(seq, i);

  nlohmann::json agents = nlohmann::json::array();
  std::ofstream matches;
  fs::create_directories(f.dir / "initializer");
  matches.open(f.dir / "initializer" / "matches.csv");
  matches.precision(10);
  matches << "robot_id,keyframe_seq,human_id,human_seq,feature_id,status,u2,v2,cost,parallax_deg,x,y,z\n";

  // Solo frame: p_solo = s·R·p + t.
  const Mat3 R_solo = geometry::so3_exp(Vec3(0, 0, 0.2));
  const Vec3 t_solo(0.5, -0.3, 0.0);

  for (int id = 1; id <= f.robots; ++id) {
    const eval::Trajectory gt = robot_truth(id, f.frames);
    // Landmark truth: the first ones are seen by the human (for matches), the rest on a far wall.
    std::vector<Vec3> lm;
    std::vector<double> lm_depth;
    const int n_match = f.matches_correct + f.matches_wrong + f.matches_missed;
    const auto& H0 = human.poses[human_kf[static_cast<std::size_t>(id)].second];
    for (int i = 0; i < f.landmarks_per_robot; ++i) {
      Vec3 p;
      if (i < n_match) {
        Vec3 ray;
        cam.unproject(Vec2(80.0 + 45.0 * i, 100.0 + 25.0 * i + 10.0 * id), ray);
        p = H0 * (ray * (3.0 + 0.2 * i));
      } else {
        const double a = 2.0 * std::numbers::pi * i / f.landmarks_per_robot;
        p = Vec3(7.0 * std::cos(a), 7.0 * std::sin(a), 0.2 + 2.0 * ((i * 37) % 10) / 10.0);
      }
      lm.push_back(p);
      lm_depth.push_back((p - gt.poses[static_cast<std::size_t>(i % gt.size())].translation()).norm());
    }
    for (int mode = 0; mode < 2; ++mode) {
      const bool solo = mode == 1;
      const std::string name = "robot-" + std::to_string(id) + (solo ? "-solo" : "");
      const fs::path d = f.dir / name;
      fs::create_directories(d);
      eval::write_tum((d / "groundtruth.txt").string(), gt);
      eval::Trajectory est;
      for (std::size_t i = 0; i < gt.size(); ++i) {
        const SE3& T = gt.poses[i];
        if (solo) {
          const Vec3 p = f.solo_scale * (R_solo * (T.translation() + noise3(f.solo_noise_m))) + t_solo;
          est.push_back(gt.stamps[i], SE3(Mat3(R_solo * T.rotation()), p));
        } else {
          est.push_back(gt.stamps[i], SE3(T.quaternion(), T.translation() + noise3(f.coop_noise_m)));
        }
      }
      eval::write_tum((d / "trajectory.txt").string(), est);

      std::ofstream map(d / "map.csv"), lms(d / "landmarks.csv"), conv(d / "convergence.csv"), frames(d / "frames.csv");
      map.precision(10);
      lms.precision(10);
      map << "id,x,y,z,cxx,cxy,cxz,cyy,cyz,czz,parametrization,birth_frame,coop_updates,gt_x,gt_y,gt_z\n";
      lms << "id,birth_frame,birth_u,birth_v,deleted_frame,frames_to_converge,coop_frame,depth,depth_sigma,gt_depth,gt_"
             "x,gt_y,gt_z\n";
      conv << "id,age,depth_sigma,depth_error\n";
      for (int i = 0; i < f.landmarks_per_robot; ++i) {
        const Vec3& g = lm[static_cast<std::size_t>(i)];
        const double sigma = solo ? 0.25 : f.coop_landmark_noise_m;
        Vec3 p = g + noise3(sigma);
        if (solo) p = f.solo_scale * (R_solo * p) + t_solo;
        // Elongated covariance (along the robot→landmark ray in the horizontal plane).
        const Vec3 ray = (g - gt.poses[static_cast<std::size_t>(i % gt.size())].translation()).normalized();
        const double s_scale = solo ? f.solo_scale : 1.0;
        Mat3 C = (sigma * sigma) * (0.3 * Mat3::Identity() + 4.0 * ray * ray.transpose()) * s_scale * s_scale;
        map << 1000 * id + i << "," << p.x() << "," << p.y() << "," << p.z() << "," << C(0, 0) << "," << C(0, 1) << ","
            << C(0, 2) << "," << C(1, 1) << "," << C(1, 2) << "," << C(2, 2) << "," << (i % 3 ? "inverse_depth" : "xyz")
            << "," << i << "," << (solo ? 0 : 1 + i % 4) << "," << g.x() << "," << g.y() << "," << g.z() << "\n";
        const double gd = lm_depth[static_cast<std::size_t>(i)];
        const double depth = solo ? f.solo_scale * gd * (1.0 + 0.1 * n01(rng))
                                  : gd * (1.0 + (i % 2 ? f.coop_depth_rel_error : -f.coop_depth_rel_error));
        const int ftc = solo ? 25 + i % 30 : 3 + i % 5;
        lms << 1000 * id + i << "," << i << ",320,240," << (i % 7 == 0 ? std::to_string(i + 50) : "nan") << ","
            << ((solo && i % 4 == 0) ? "nan" : std::to_string(ftc)) << "," << (solo ? "nan" : std::to_string(i + 2))
            << "," << depth << "," << (solo ? 0.2 : 0.05) * gd << "," << gd << "," << g.x() << "," << g.y() << ","
            << g.z() << "\n";
        for (int age = 0; age < 100; ++age) {
          const double tau = solo ? 40.0 : 4.0;
          const double s = gd * (0.02 + 0.6 * std::exp(-age / tau));
          conv << 1000 * id + i << "," << age << "," << s << "," << (i % 2 ? 0.5 : -0.5) * s << "\n";
        }
      }
      frames << "frame,stamp,features_in_state,predicted,matched,inliers,new_features,deleted,coop_applied,time_ms\n";
      for (int i = 0; i < f.frames; ++i) {
        frames << i << "," << 10.0 + 0.1 * i << ",25,24,22,21,1,1," << (!solo && i % 10 == 5 ? 3 : 0) << ","
               << 8.0 + (i % 10) * 0.5 << "\n";
      }
      nlohmann::json m = {
          {"agent", name},
          {"role", "robot"},
          {"mode", solo ? "solo" : "coop"},
          {"frames", f.frames},
          {"keyframes_sent", solo ? 0 : f.frames / 10},
          {"updates_applied", solo ? 0 : f.frames / 10 - 2},
          {"updates_ignored", solo ? 0 : 2},
          {"messages_rejected", 0},
          {"duration_s", 30.0},
          {"bytes_sent", solo ? nlohmann::json::object() : nlohmann::json{{"keyframes", 3'000'000}, {"status", 6'000}}},
          {"bytes_received", solo ? nlohmann::json::object() : nlohmann::json{{"updates", 120'000}}},
          {"latency_ms", nlohmann::json::array()}};
      for (int i = 0; i < 20 && !solo; ++i) m["latency_ms"].push_back(10.0 + i);
      write_json(d / "metrics.json", m);
      agents.push_back({{"name", name},
                        {"role", "robot"},
                        {"id", id},
                        {"mode", solo ? "solo" : "coop"},
                        {"dir", name},
                        {"exit_code", 0}});
    }
    // Matches of this robot's keyframe 3 against human keyframe `id`.
    const KeyframeSeq hseq = human_kf[static_cast<std::size_t>(id)].first;
    int fid = 0;
    auto row = [&](const std::string& status, const Vec2& uv, int feature) {
      const Vec3& g = lm[static_cast<std::size_t>(feature)];
      matches << id << ",3,1," << hseq << "," << 1000 * id + feature << "," << status << "," << uv.x() << "," << uv.y()
              << ",20,6," << g.x() << "," << g.y() << "," << g.z() << "\n";
    };
    auto true_uv = [&](int feature) {
      Vec2 uv;
      cam.project(H0.inverse() * lm[static_cast<std::size_t>(feature)], uv);
      return uv;
    };
    for (int i = 0; i < f.matches_correct; ++i, ++fid) row("initialized", true_uv(fid) + Vec2(0.3, 0.4), fid);
    for (int i = 0; i < f.matches_wrong; ++i, ++fid) row("initialized", true_uv(fid) + Vec2(3.0, 4.0), fid);
    for (int i = 0; i < f.matches_missed; ++i, ++fid) row(i % 2 ? "ambiguous" : "no_match", Vec2(NAN, NAN), fid);
    // Outside: far-wall landmarks behind the human camera (it looks towards +y from y = −4.5).
    int outside = 0;
    for (int i = n_match; i < f.landmarks_per_robot && outside < f.matches_outside; ++i) {
      if ((H0.inverse() * lm[static_cast<std::size_t>(i)]).z() < 0.0) {
        row("outside_common_region", Vec2(NAN, NAN), i);
        ++outside;
      }
    }
  }

  // Human.
  {
    const fs::path d = f.dir / "human-1";
    fs::create_directories(d);
    eval::write_tum((d / "groundtruth.txt").string(), human);
    eval::Trajectory rep;
    for (std::size_t i = 0; i < human.size(); ++i) {
      rep.push_back(human.stamps[i], SE3(human.poses[i].quaternion(), human.poses[i].translation() + noise3(0.01)));
    }
    eval::write_tum((d / "trajectory.txt").string(), rep);
    std::ofstream kf(d / "keyframes.csv");
    kf << "seq,stamp\n";
    for (const auto& [seq, i] : human_kf) {
      char b[64];
      std::snprintf(b, sizeof b, "%.9f", to_seconds(human.stamps[i]));
      kf << seq << "," << b << "\n";
    }
    config::CameraSpec spec;
    spec.name = "human-1";
    spec.intrinsics = k;
    config::save_camera_file((d / "camera.pbtxt").string(), spec);
    write_json(d / "metrics.json", {{"agent", "human-1"},
                                    {"role", "human"},
                                    {"frames", f.frames},
                                    {"keyframes_sent", human_kf.size()},
                                    {"duration_s", 30.0},
                                    {"bytes_sent", {{"human_keyframes", 9'000'000}}}});
    agents.push_back({{"name", "human-1"}, {"role", "human"}, {"id", 1}, {"dir", "human-1"}, {"exit_code", 0}});
  }
  // Initializer.
  {
    nlohmann::json m = {{"agent", "initializer"},
                        {"role", "initializer"},
                        {"duration_s", 30.0},
                        {"bytes_sent", {{"updates", 240'000}}},
                        {"bytes_received", {{"keyframes", 6'000'000}, {"human_keyframes", 9'000'000}}},
                        {"latency_ms", {12.0, 14.0, 15.0, 18.0, 40.0}}};
    write_json(f.dir / "initializer" / "metrics.json", m);
    agents.push_back(
        {{"name", "initializer"}, {"role", "initializer"}, {"id", 100}, {"dir", "initializer"}, {"exit_code", 0}});
  }
  if (f.with_match_png) {
    cv::Mat img(120, 320, CV_8UC3, cv::Scalar(40, 40, 40));
    cv::rectangle(img, {10, 10}, {150, 110}, {0, 200, 0}, 2);
    cv::line(img, {170, 20}, {300, 100}, {0, 0, 255}, 2);
    // Where parallax-initializer draws it (the report also takes RUN_DIR/match.png first).
    cv::imwrite((f.dir / "initializer" / "match.png").string(), img);
  }
  write_json(f.dir / "run.json", {{"scenario", "scenarios/two_robots.pbtxt"},
                                  {"started", "2026-12-13T13:00:00Z"},
                                  {"finished", "2026-12-13T13:00:31Z"},
                                  {"solo", true},
                                  {"agents", agents}});
}

}  // namespace parallax::test
