// Landmark position/depth errors, depth-σ convergence, and match precision/recall, on real
// map.csv / landmarks.csv / convergence.csv / matches.csv files with known errors.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include <gtest/gtest.h>

#include "parallax/base/errors.hpp"
#include "parallax/eval/map_metrics.hpp"
#include "parallax/eval/match_metrics.hpp"
#include "parallax/geometry/so3.hpp"

namespace parallax::eval {
namespace {

namespace fs = std::filesystem;

fs::path out_dir(const std::string& name) {
  const fs::path d = fs::path(PARALLAX_TEST_OUTPUT_DIR) / "eval" / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

TEST(MapMetrics, PositionErrorsRawAndAligned) {
  const fs::path d = out_dir("map");
  // Truth on a grid; the estimate is S⁻¹(truth) plus a known error e_k of norm 0.05·k in the
  // truth frame (so after applying S the error is exactly e_k).
  Sim3 S;
  S.R = geometry::so3_exp(Vec3(0.0, 0.4, 0.0));
  S.t = Vec3(0.5, 0.0, -1.0);
  S.s = 0.8;
  std::vector<double> expected_aligned, expected_raw;
  {
    std::ofstream o(d / "map.csv");
    o << "id,x,y,z,cxx,cxy,cxz,cyy,cyz,czz,parametrization,birth_frame,coop_updates,gt_x,gt_y,gt_z\n";
    for (int k = 0; k < 10; ++k) {
      const Vec3 gt(k % 5, -1.0 - 0.1 * k, 3.0 + k / 5);
      const Vec3 e = 0.05 * k * Vec3(1, 2, 2).normalized();
      const Vec3 est = S.R.transpose() * (gt + e - S.t) / S.s;
      expected_aligned.push_back(e.norm());
      expected_raw.push_back((est - gt).norm());
      o << k << "," << est.x() << "," << est.y() << "," << est.z() << ",0.01,0.001,0,0.02,0,0.03,"
        << (k % 2 ? "xyz" : "inverse_depth") << "," << 3 * k << "," << k % 3 << "," << gt.x() << "," << gt.y() << ","
        << gt.z() << "\n";
    }
    o << "10,1,2,3,0.01,0,0,0.01,0,0.01,xyz,4,0,nan,nan,nan\n";  // no truth: counted, not scored
    o << "11,1,2,3,-0.5,0,0,0.01,0,0.01,xyz,4,0,1,2,3\n";        // negative variance: rejected
    o << "12,1,2,oops,0.01,0,0,0.01,0,0.01,xyz,4,0,1,2,3\n";     // not a number: rejected
    o << "13,1,2,3,0.01,0,0";                                    // truncated
  }
  const MapFile m = read_map_csv(d / "map.csv");
  ASSERT_EQ(m.landmarks.size(), 11u);
  ASSERT_EQ(m.rejected.size(), 3u);
  EXPECT_EQ(m.rejected[0].line, 15u);  // the truncated row is found first (field count)
  EXPECT_NE(m.rejected[0].reason.find("truncated"), std::string::npos);
  EXPECT_EQ(m.rejected[1].line, 13u);
  EXPECT_NE(m.rejected[1].reason.find("semi-definite"), std::string::npos);
  EXPECT_EQ(m.rejected[2].line, 14u);
  EXPECT_NE(m.rejected[2].reason.find("column z"), std::string::npos);
  EXPECT_EQ(m.landmarks[3].parametrization, "xyz");
  EXPECT_DOUBLE_EQ(m.landmarks[3].cov(0, 1), 0.001);
  EXPECT_DOUBLE_EQ(m.landmarks[3].cov(1, 0), 0.001);

  const PositionErrors e = landmark_position_errors(m.landmarks, S);
  EXPECT_EQ(e.landmarks, 11u);
  EXPECT_EQ(e.with_truth, 10u);
  const Stats want_aligned = summarize(expected_aligned);
  const Stats want_raw = summarize(expected_raw);
  EXPECT_NEAR(e.aligned_m.mean, want_aligned.mean, 1e-5);  // csv written with 6 significant digits
  EXPECT_NEAR(e.aligned_m.max, 0.45, 1e-5);
  EXPECT_NEAR(e.raw_m.mean, want_raw.mean, 1e-5);
  EXPECT_GT(e.raw_m.mean, e.aligned_m.mean);
}

// Cooperative and solo twins: a landmark pairs with the one born in the same frame at the same
// pixel (to 0.001 px), at most once; pairs without a scored depth in both runs are left out.
TEST(MapMetrics, PairedDepthErrorsCompareTheSameLandmarks) {
  auto rec = [](long long frame, double u, double v, double depth, double gt) {
    LandmarkRecord l;
    l.birth_frame = frame;
    l.birth_u = u;
    l.birth_v = v;
    l.depth = depth;
    l.gt_depth = gt;
    return l;
  };
  const double nan = std::nan("");
  const std::vector<LandmarkRecord> coop = {
      rec(0, 100, 120, 2.1, 2.0),       // pairs with solo[1]: 0.1 vs 0.5
      rec(3, 200.0004, 120, 4.2, 4.0),  // same pixel to 0.001 px: pairs with solo[2]: 0.2 vs 1.0
      rec(3, 250, 130, 3.0, 3.0),       // no twin (the solo run detected another corner)
      rec(5, 300, 200, nan, 8.0),       // no depth here: its twin is not scored either
      rec(7, 10, 10, 1.3, 1.0),         // two coop landmarks at one pixel: the first pairs ...
      rec(7, 10, 10, 1.6, 1.0),         // ... the second finds no twin left
  };
  const std::vector<LandmarkRecord> solo = {
      rec(0, 100.002, 120, 9.0, 2.0),  // 0.002 px away, listed first: not a twin of coop[0]
      rec(0, 100, 120, 2.5, 2.0),     rec(3, 200, 120, 5.0, 4.0),
      rec(4, 250, 130, 3.0, 3.0),  // another frame: not the same landmark
      rec(5, 300, 200, 9.0, 8.0),     rec(7, 10, 10, 1.5, 1.0),
  };
  const PairedDepthErrors p = paired_depth_errors(coop, solo);
  EXPECT_EQ(p.pairs, 3u);
  EXPECT_NEAR(p.a_mean_m, (0.1 + 0.2 + 0.3) / 3, 1e-12);
  EXPECT_NEAR(p.b_mean_m, (0.5 + 1.0 + 0.5) / 3, 1e-12);
  const PairedDepthErrors none = paired_depth_errors(coop, {});
  EXPECT_EQ(none.pairs, 0u);
  EXPECT_TRUE(std::isnan(none.a_mean_m));
  EXPECT_TRUE(std::isnan(none.b_mean_m));
}

TEST(MapMetrics, DepthErrorsAndConvergence) {
  const fs::path d = out_dir("landmarks");
  {
    std::ofstream o(d / "landmarks.csv");
    o << "id,birth_frame,birth_u,birth_v,deleted_frame,frames_to_converge,coop_frame,depth,depth_sigma,gt_depth\n";
    // Estimated depths are 1.25× the truth: relative error 0.25, scale-corrected error 0 for s = 0.8.
    o << "1,0,100,120,nan,12,nan,2.5,0.1,2\n";
    o << "2,3,200,120,40,4,5,5,0.2,4\n";
    o << "3,5,300,200,nan,nan,nan,10,1.5,8\n";
    o << "4,9,310,210,nan,2,10,1.25,0.05,1\n";
    o << "5,9,311,211,nan,nan,nan,nan,nan,3\n";  // depth unknown: created but not scored
  }
  const LandmarkFile f = read_landmarks_csv(d / "landmarks.csv");
  ASSERT_TRUE(f.rejected.empty());
  ASSERT_EQ(f.landmarks.size(), 5u);
  EXPECT_TRUE(std::isnan(f.landmarks[0].deleted_frame));
  const DepthErrors e = landmark_depth_errors(f.landmarks, 0.8);
  EXPECT_EQ(e.created, 5u);
  EXPECT_EQ(e.with_truth, 4u);
  // |d − d_gt| = 0.5, 1, 2, 0.25
  EXPECT_NEAR(e.abs_m.mean, (0.5 + 1 + 2 + 0.25) / 4, 1e-12);
  EXPECT_NEAR(e.abs_m.max, 2.0, 1e-12);
  EXPECT_NEAR(e.relative.min, 0.25, 1e-12);
  EXPECT_NEAR(e.relative.max, 0.25, 1e-12);
  EXPECT_NEAR(e.scaled_abs_m.max, 0.0, 1e-12);
  EXPECT_EQ(e.converged, 3u);
  EXPECT_NEAR(e.frames_to_converge.median, 4.0, 1e-12);
  EXPECT_EQ(e.with_coop, 2u);
  EXPECT_NEAR(e.frames_to_converge_coop.mean, 3.0, 1e-12);

  {
    std::ofstream o(d / "convergence.csv");
    o << "id,age,depth_sigma,depth_error\n";
    // Three landmarks, σ = c/(age+1) with c = 1, 2, 3; error = −σ/2 (sign ignored); the third dies at age 5.
    for (int id = 1; id <= 3; ++id) {
      for (int age = 0; age < (id == 3 ? 5 : 10); ++age) {
        const double s = id / (age + 1.0);
        o << id << "," << age << "," << s << "," << -s / 2 << "\n";
      }
    }
    o << "4,-3,1,1\n";  // bad age
    o << "4,x,1,1\n";   // not an integer
  }
  const ConvergenceFile c = read_convergence_csv(d / "convergence.csv");
  EXPECT_EQ(c.rejected.size(), 2u);
  const ConvergenceCurve curve = convergence_curve(c.samples);
  ASSERT_EQ(curve.age.size(), 10u);
  EXPECT_NEAR(curve.median_sigma[0], 2.0, 1e-9);  // median of 1, 2, 3
  EXPECT_NEAR(curve.median_abs_error[0], 1.0, 1e-9);
  EXPECT_EQ(curve.count[4], 3u);
  EXPECT_EQ(curve.count[5], 2u);
  EXPECT_NEAR(curve.median_sigma[9], 1.5 / 10.0, 1e-6);  // median of 0.1, 0.2
  EXPECT_EQ(convergence_curve(c.samples, 3).age.size(), 5u);
}

TEST(MapMetrics, MissingFileOrColumnIsConfigError) {
  const fs::path d = out_dir("map_bad");
  EXPECT_THROW(read_map_csv(d / "map.csv"), ConfigError);
  {
    std::ofstream o(d / "landmarks.csv");
    o << "id,birth_frame,depth\n1,2,3\n";
  }
  try {
    read_landmarks_csv(d / "landmarks.csv");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("missing column 'birth_u'"), std::string::npos) << e.what();
  }
  { std::ofstream o(d / "convergence.csv"); }
  EXPECT_THROW(read_convergence_csv(d / "convergence.csv"), ConfigError);
}

// A file cut at a number boundary (the last row has the right field count but no line end):
// the row is rejected as truncated, not read as a smaller number.
TEST(MapMetrics, RowCutAtANumberBoundaryIsTruncated) {
  const fs::path d = out_dir("map_cut");
  {
    std::ofstream o(d / "convergence.csv");
    o << "id,age,depth_sigma,depth_error\n1,0,0.5,0.25\n1,1,0.4,0.2";  // "0.2" was "0.21..." before the cut
  }
  const ConvergenceFile c = read_convergence_csv((d / "convergence.csv").string());
  ASSERT_EQ(c.samples.size(), 1u);
  ASSERT_EQ(c.rejected.size(), 1u);
  EXPECT_EQ(c.rejected[0].line, 3u);
  EXPECT_NE(c.rejected[0].reason.find("truncated"), std::string::npos) << c.rejected[0].reason;
}

const char* kMatchHeader =
    "robot_id,keyframe_seq,human_id,human_seq,feature_id,status,u2,v2,cost,parallax_deg,x,y,z,gt_x,gt_y,gt_z";

TEST(MatchMetrics, PixelCriterionCounts) {
  const fs::path d = out_dir("matches_px");
  {
    std::ofstream o(d / "matches.csv");
    o << kMatchHeader << ",gt_u2,gt_v2\n";
    // robot 1: 4 initialized at 0, 1.5, 1.99, 3 px from the truth; one ambiguous with truth
    // visible; one outside the common region whose truth is not visible (nan).
    o << "1,0,9,0,10,initialized,100,100,20,5,1,2,3,1,2,3,100,100\n";
    o << "1,0,9,0,11,initialized,101.5,100,22,5,1,2,3,1,2,3,100,100\n";
    o << "1,0,9,0,12,initialized,100,101.99,25,5,1,2,3,1,2,3,100,100\n";
    o << "1,0,9,0,13,initialized,103,100,30,5,1,2,3,1,2,3,100,100\n";
    o << "1,0,9,0,14,ambiguous,nan,nan,40,nan,nan,nan,nan,1,2,3,50,60\n";
    o << "1,0,9,0,15,outside_common_region,nan,nan,nan,nan,nan,nan,nan,1,2,3,nan,nan\n";
    // robot 2: one correct, one no_match with visible truth.
    o << "2,4,9,1,20,initialized,10,10,20,5,1,2,3,1,2,3,10.5,10.5\n";
    o << "2,4,9,1,21,no_match,nan,nan,80,nan,nan,nan,nan,1,2,3,30,30\n";
    // an anchor (alignment only) with visible truth: counted by status, never as possible
    o << "2,4,9,1,23,anchor,nan,nan,nan,nan,nan,nan,nan,1,2,3,40,40\n";
    o << "2,4,9,1,22,initialized,10,10,20,5,1,2";  // truncated
  }
  const MatchFile f = read_matches_csv(d / "matches.csv");
  EXPECT_TRUE(f.has_pixel_truth);
  ASSERT_EQ(f.rows.size(), 9u);
  ASSERT_EQ(f.rejected.size(), 1u);
  EXPECT_EQ(f.rejected[0].line, 11u);

  const MatchCounts all = match_precision_recall(f);
  EXPECT_EQ(all.criterion, "pixel");
  EXPECT_EQ(all.rows, 8u);
  EXPECT_EQ(all.accepted, 5u);
  EXPECT_EQ(all.judged, 5u);
  EXPECT_EQ(all.correct, 4u);   // 0, 1.5, 1.99 px and robot 2's 0.71 px
  EXPECT_EQ(all.possible, 7u);  // all but the one whose truth is not visible
  EXPECT_DOUBLE_EQ(all.precision, 4.0 / 5.0);
  EXPECT_DOUBLE_EQ(all.recall, 4.0 / 7.0);
  EXPECT_EQ(all.by_status.at("initialized"), 5u);
  EXPECT_EQ(all.by_status.at("outside_common_region"), 1u);
  EXPECT_EQ(all.by_status.at("anchor"), 1u);

  const MatchCounts r1 = match_precision_recall(f, {}, 1);
  EXPECT_EQ(r1.rows, 6u);
  EXPECT_EQ(r1.correct, 3u);
  EXPECT_DOUBLE_EQ(r1.precision, 3.0 / 4.0);
  EXPECT_DOUBLE_EQ(r1.recall, 3.0 / 5.0);
  // A stricter criterion changes the counts: only the exact match and 0.71 px remain.
  const MatchCounts strict = match_precision_recall(f, {.max_pixel_error = 1.0});
  EXPECT_EQ(strict.correct, 2u);
}

TEST(MatchMetrics, ThreeDCriterionWithoutPixelTruth) {
  const fs::path d = out_dir("matches_3d");
  {
    std::ofstream o(d / "matches.csv");
    o << kMatchHeader << "\n";
    o << "1,0,9,0,10,initialized,1,1,20,5,1.00,2,3,1,2,3\n";               // 0 m
    o << "1,0,9,0,11,initialized,1,1,20,5,1.08,2,3,1,2,3\n";               // 0.08 m
    o << "1,0,9,0,12,initialized,1,1,20,5,1.5,2,3,1,2,3\n";                // 0.5 m: wrong
    o << "1,0,9,0,13,initialized,1,1,20,5,1,2,3,nan,nan,nan\n";            // no truth: not judged
    o << "1,0,9,0,14,low_parallax,1,1,20,0.5,1,2,3,1,2,3\n";               // searched, possible
    o << "1,0,9,0,15,outside_image2,nan,nan,nan,nan,nan,nan,nan,1,2,3\n";  // not searched
  }
  const MatchFile f = read_matches_csv(d / "matches.csv");
  EXPECT_FALSE(f.has_pixel_truth);
  const MatchCounts m = match_precision_recall(f);
  EXPECT_EQ(m.criterion, "3d");
  EXPECT_EQ(m.accepted, 4u);
  EXPECT_EQ(m.judged, 3u);
  EXPECT_EQ(m.correct, 2u);
  EXPECT_EQ(m.possible, 4u);
  EXPECT_DOUBLE_EQ(m.precision, 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(m.recall, 2.0 / 4.0);
}

TEST(MatchMetrics, JoinsTruthFromLandmarksAndSecondCamera) {
  // The run-folder layout: matches.csv without ground truth; true points come from the
  // robot's landmarks.csv, the human camera's true pose and intrinsics project them.
  const fs::path d = out_dir("matches_join");
  geometry::CameraIntrinsics k;  // 640×480, f = 500
  const geometry::SE3 T_w_h(geometry::quat_exp(Vec3(0.0, 0.3, 0.0)), Vec3(0.5, -0.2, 0.0));
  const geometry::Camera cam(k);
  const std::vector<Vec3> pts = {Vec3(0.2, 0.1, 4.0), Vec3(-0.5, 0.3, 5.0), Vec3(1.0, -0.4, 3.0),
                                 Vec3(0.0, 0.0, -3.0) /* behind the human */};
  std::vector<Vec2> uv(pts.size());
  for (std::size_t i = 0; i < 3; ++i) ASSERT_TRUE(cam.project(T_w_h.inverse() * pts[i], uv[i]));
  {
    std::ofstream o(d / "matches.csv");
    o.precision(10);
    o << "robot_id,keyframe_seq,human_id,human_seq,feature_id,status,u2,v2,cost,parallax_deg,x,y,z\n";
    o << "1,3,7,2,100,initialized," << uv[0].x() + 1.0 << "," << uv[0].y() << ",20,5,0,0,0\n";  // 1 px: correct
    o << "1,3,7,2,101,initialized," << uv[1].x() << "," << uv[1].y() + 2.5 << ",20,5,0,0,0\n";  // 2.5 px: wrong
    o << "1,3,7,2,102,no_match,nan,nan,90,nan,nan,nan,nan\n";                                   // missed
    o << "1,3,7,2,103,outside_common_region,nan,nan,nan,nan,nan,nan,nan\n";                     // truth behind
    o << "1,3,7,2,104,initialized,10,10,20,5,0,0,0\n";                                          // no truth known
  }
  MatchFile f = read_matches_csv(d / "matches.csv");
  ASSERT_EQ(f.rows.size(), 5u);
  EXPECT_FALSE(f.has_pixel_truth);
  MatchTruth truth;
  for (std::size_t i = 0; i < pts.size(); ++i) truth.points[{1, 100 + static_cast<FeatureId>(i)}] = pts[i];
  truth.second_poses[{7, 2}] = T_w_h;
  truth.second_cameras[7] = k;
  const JoinReport rep = join_match_truth(f, truth);
  EXPECT_EQ(rep.missing_point, 1u);
  EXPECT_EQ(rep.missing_pose, 0u);
  EXPECT_TRUE(f.has_pixel_truth);
  EXPECT_LT((f.rows[0].gt_uv2 - uv[0]).norm(), 1e-9);
  EXPECT_FALSE(f.rows[3].gt_uv2.allFinite());
  const MatchCounts m = match_precision_recall(f);
  EXPECT_EQ(m.criterion, "pixel");
  EXPECT_EQ(m.accepted, 3u);
  EXPECT_EQ(m.judged, 2u);
  EXPECT_EQ(m.correct, 1u);
  EXPECT_EQ(m.possible, 3u);
  EXPECT_DOUBLE_EQ(m.precision, 0.5);
  EXPECT_DOUBLE_EQ(m.recall, 1.0 / 3.0);

  // Without the camera, the 3-D criterion is used on the joined points.
  MatchFile g = read_matches_csv(d / "matches.csv");
  truth.second_cameras.clear();
  EXPECT_EQ(join_match_truth(g, truth).missing_camera, 4u);
  EXPECT_FALSE(g.has_pixel_truth);
  EXPECT_EQ(match_precision_recall(g).criterion, "3d");
}

}  // namespace
}  // namespace parallax::eval
