#include "parallax/sim/scenario.hpp"

#include <cmath>
#include <numbers>
#include <random>
#include <set>

#include "parallax/base/printf.hpp"
#include "parallax/geometry/so3.hpp"
#include "parallax/sim/renderer.hpp"

namespace parallax::sim {
namespace {

std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

/// Portable standard normal draws (Box–Muller on mt19937_64 bits).
class Normal {
 public:
  explicit Normal(std::uint64_t seed) : g_(seed) {}
  double operator()() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u1;
    do u1 = static_cast<double>(g_() >> 11) * 0x1.0p-53;
    while (u1 <= 0.0);
    const double u2 = static_cast<double>(g_() >> 11) * 0x1.0p-53;
    const double r = std::sqrt(-2.0 * std::log(u1));
    spare_ = r * std::sin(2.0 * std::numbers::pi * u2);
    has_spare_ = true;
    return r * std::cos(2.0 * std::numbers::pi * u2);
  }

 private:
  std::mt19937_64 g_;
  double spare_ = 0.0;
  bool has_spare_ = false;
};

std::string agent_field(const AgentSpec& a, std::size_t i) {
  return "agents[" + std::to_string(i) + "] ('" + a.name + "')";
}

std::string fmt_time(double t) {
  return printf_string("%.3f", t);
}

constexpr std::uint64_t kImageNoiseSalt = 0x1D4A6E5ULL;
constexpr std::uint64_t kPoseNoiseSalt = 0x905E0ULL;

}  // namespace

std::uint64_t mix_seed(std::uint64_t a, std::uint64_t b) {
  return splitmix64(splitmix64(a) ^ (b + 0x632BE59BD9B4E019ULL));
}

int num_frames(const AgentSpec& a) {
  if (a.frame_count > 0) return a.frame_count;
  return std::max(1, static_cast<int>(std::floor(a.duration_s * a.frame_rate_hz + 1e-9)));
}

double frame_time_s(const AgentSpec& a, int i) {
  return i / a.frame_rate_hz;
}

TimestampNs frame_stamp(const AgentSpec& a, int i) {
  return from_seconds(a.start_time_s + frame_time_s(a, i));
}

std::string check_world_not_empty(const Scenario& s) {
  return check_world_not_empty(s.world, "world");
}

std::string check_cameras_outside_boxes(const Scenario& s, double margin) {
  for (std::size_t ai = 0; ai < s.agents.size(); ++ai) {
    const AgentSpec& a = s.agents[ai];
    if (!a.trajectory.validate().empty() || !(a.frame_rate_hz > 0)) continue;  // reported elsewhere
    const Trajectory traj(a.trajectory);
    const int n = num_frames(a);
    for (int i = 0; i < n; ++i) {
      const double t = frame_time_s(a, i);
      const Vec3 p = traj.position_w(t);
      for (const Box& b : s.world.boxes) {
        if (inside_box(b, p, margin))
          return agent_field(a, ai) + ".trajectory: the camera is inside box '" + b.name + "' at frame " +
                 std::to_string(i) + " (t = " + fmt_time(t) + " s)";
      }
      if (s.world.room && !inside_room(*s.world.room, p, margin))
        return agent_field(a, ai) + ".trajectory: the camera leaves room '" + s.world.room->name + "' at frame " +
               std::to_string(i) + " (t = " + fmt_time(t) + " s)";
    }
  }
  return "";
}

std::string validate_scenario(const Scenario& s) {
  if (auto e = validate_world(s.world, "world"); !e.empty()) return e;
  if (auto e = check_texture_files(s.world, "world"); !e.empty()) return e;
  if (s.agents.empty()) return "agents: a scenario needs at least one camera (robot or human)";
  std::set<std::string> names;
  std::set<AgentId> ids;
  for (std::size_t i = 0; i < s.agents.size(); ++i) {
    const AgentSpec& a = s.agents[i];
    const std::string f = agent_field(a, i);
    if (a.name.empty()) return "agents[" + std::to_string(i) + "].name: every camera needs a name";
    if (!names.insert(a.name).second) return f + ".name: duplicate agent name '" + a.name + "'";
    if (!ids.insert(a.id).second) return f + ".id: duplicate agent id " + std::to_string(a.id);
    if (a.role != AgentRole::kRobot && a.role != AgentRole::kHuman) return f + ".role: must be robot or human";
    if (auto e = a.intrinsics.validate(); !e.empty()) return f + ".intrinsics: " + e;
    if (auto e = a.trajectory.validate(f + ".trajectory"); !e.empty()) return e;
    if (!(a.frame_rate_hz > 0.0 && std::isfinite(a.frame_rate_hz)))
      return f + ".frame_rate_hz: must be > 0 (got " + std::to_string(a.frame_rate_hz) + ")";
    if (a.frame_count < 0) return f + ".frame_count: must be >= 0 (got " + std::to_string(a.frame_count) + ")";
    if (a.frame_count == 0 && !(a.duration_s > 0.0))
      return f + ".duration_s: give frame_count > 0 or duration_s > 0 (got " + std::to_string(a.duration_s) + ")";
    if (!std::isfinite(a.start_time_s)) return f + ".start_time_s: must be finite";
    if (!(a.image_noise.gaussian_sigma >= 0.0)) return f + ".image_noise.gaussian_sigma: must be >= 0";
    if (!(a.image_noise.blur_sigma >= 0.0)) return f + ".image_noise.blur_sigma: must be >= 0";
    if (!(a.reported_pose_noise.position_sigma >= 0.0)) return f + ".reported_pose_noise.position_sigma: must be >= 0";
    if (!(a.reported_pose_noise.rotation_sigma >= 0.0)) return f + ".reported_pose_noise.rotation_sigma: must be >= 0";
  }
  return check_cameras_outside_boxes(s);
}

geometry::SE3 true_pose(const AgentSpec& a, int i) {
  return Trajectory(a.trajectory).T_w_c(frame_time_s(a, i));
}

PoseWithCovariance perturb_pose(const geometry::SE3& T, const PoseNoise& noise, std::uint64_t seed) {
  Normal n(seed);
  Vec3 dp, dth;
  for (int k = 0; k < 3; ++k) dp[k] = noise.position_sigma * n();
  for (int k = 0; k < 3; ++k) dth[k] = noise.rotation_sigma * n();
  PoseWithCovariance out;
  // Truth = estimate ⊕ error: p = p̂ + δp, R = exp(δθ) R̂  ⇒  p̂ = p − δp, R̂ = exp(−δθ) R.
  out.T_w_c = geometry::SE3(geometry::so3_exp(-dth) * T.rotation(), T.translation() - dp);
  out.cov.setZero();
  out.cov.topLeftCorner<3, 3>().diagonal().setConstant(noise.position_sigma * noise.position_sigma);
  out.cov.bottomRightCorner<3, 3>().diagonal().setConstant(noise.rotation_sigma * noise.rotation_sigma);
  return out;
}

PoseWithCovariance reported_pose(const Scenario& s, int agent_index, int i) {
  const AgentSpec& a = s.agents.at(static_cast<std::size_t>(agent_index));
  const std::uint64_t seed =
      mix_seed(mix_seed(mix_seed(s.seed, a.seed), static_cast<std::uint64_t>(i)), kPoseNoiseSalt);
  return perturb_pose(true_pose(a, i), a.reported_pose_noise, seed);
}

// ---- AgentSimulator -------------------------------------------------------------------------

AgentSimulator::AgentSimulator(const Scenario& scenario, int agent_index, std::shared_ptr<const Renderer> renderer)
    : scenario_(scenario),
      agent_index_(agent_index),
      renderer_(std::move(renderer)),
      rays_(scenario.agents.at(static_cast<std::size_t>(agent_index)).intrinsics),
      trajectory_(scenario.agents.at(static_cast<std::size_t>(agent_index)).trajectory) {
  if (!renderer_) throw std::invalid_argument("AgentSimulator: no renderer");
}

int AgentSimulator::num_frames() const {
  return sim::num_frames(agent());
}

const AgentSpec& AgentSimulator::agent() const {
  return scenario_.agents[static_cast<std::size_t>(agent_index_)];
}

Frame AgentSimulator::frame(int i) const {
  const AgentSpec& a = agent();
  Frame f;
  f.index = i;
  f.stamp = frame_stamp(a, i);
  f.T_w_c = trajectory_.T_w_c(frame_time_s(a, i));
  RenderOutput out;
  renderer_->render(rays_, f.T_w_c, out);
  f.gray = out.gray;
  f.depth = out.depth;
  const std::uint64_t seed =
      mix_seed(mix_seed(mix_seed(scenario_.seed, a.seed), static_cast<std::uint64_t>(i)), kImageNoiseSalt);
  apply_image_noise(f.gray, a.image_noise, seed);
  const std::uint64_t pose_seed =
      mix_seed(mix_seed(mix_seed(scenario_.seed, a.seed), static_cast<std::uint64_t>(i)), kPoseNoiseSalt);
  f.reported = perturb_pose(f.T_w_c, a.reported_pose_noise, pose_seed);
  return f;
}

}  // namespace parallax::sim
