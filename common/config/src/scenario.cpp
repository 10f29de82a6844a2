#include "parallax/config/scenario.hpp"

#include <cmath>
#include <set>

#include "parallax/config/proto_convert.hpp"
#include "parallax/config/text_proto.hpp"
#include "parallax/config/validate.hpp"
#include "parallax/proto/scenario.pb.h"
#include "parallax/sim/world.hpp"

namespace parallax::config {
namespace {

namespace fs = std::filesystem;
using F = std::string;

// Salts for seeds derived from the scenario seed (textures without an explicit seed).
constexpr std::uint64_t kRoomSalt = 0x100;
constexpr std::uint64_t kBoxSalt = 0x10000;
constexpr std::uint64_t kWallSalt = 0x20000;
constexpr std::uint64_t kMarkerWallSalt = 0x30000;
constexpr std::uint64_t kPolygonSalt = 0x40000;

Vec2 from_proto2(const proto::Vector2& v) {
  return {v.x(), v.y()};
}

void require_file(const F& file, const F& field, const fs::path& p) {
  std::error_code ec;
  if (!fs::is_regular_file(p, ec)) field_error(file, field, "names a file that does not exist: " + p.string());
}

void require_vec_finite(const F& file, const F& field, const Eigen::Ref<const Eigen::VectorXd>& v) {
  if (!v.allFinite()) field_error(file, field, "must be finite");
}

sim::TextureSpec texture_from_proto(const proto::Texture& t, std::uint64_t default_seed, const F& file,
                                    const F& field) {
  sim::TextureSpec out;
  out.seed = t.has_seed() ? t.seed() : default_seed;
  out.metres_per_texel = t.metres_per_texel();
  out.contrast = t.contrast();
  if (!(std::isfinite(out.metres_per_texel) && out.metres_per_texel > 0)) {
    field_error(file, field + ".metres_per_texel", "must be > 0 (got " + fmt_value(out.metres_per_texel) + ")");
  }
  switch (t.kind()) {
    case proto::Texture::PROCEDURAL:
      out.kind = sim::TextureKind::kProcedural;
      if (t.has_image_path())
        field_error(file, field + ".image_path", "is set but kind is PROCEDURAL (set kind: IMAGE_FILE)");
      if (!(out.contrast > 0 && out.contrast <= 1))
        field_error(file, field + ".contrast", "must be in (0, 1] (got " + fmt_value(out.contrast) + ")");
      break;
    case proto::Texture::IMAGE_FILE: {
      out.kind = sim::TextureKind::kImageFile;
      if (t.image_path().empty()) field_error(file, field + ".image_path", "is required for an IMAGE_FILE texture");
      const fs::path p = resolve_relative(file, t.image_path());
      require_file(file, field + ".image_path", p);
      out.image_path = p.string();
      break;
    }
  }
  return out;
}

Vec3 vec_or(const proto::Vector3& v, bool has, const Vec3& fallback) {
  return has ? from_proto(v) : fallback;
}

sim::World world_from_proto(const proto::World& w, std::uint64_t seed, const F& file) {
  sim::World out;
  if (w.has_room()) {
    const proto::Room& r = w.room();
    const F f = "world.room";
    if (!r.has_min_w()) field_error(file, f + ".min_w", "is required");
    if (!r.has_max_w()) field_error(file, f + ".max_w", "is required");
    sim::Room room;
    room.name = r.name();
    room.min_w = from_proto(r.min_w());
    room.max_w = from_proto(r.max_w());
    require_vec_finite(file, f + ".min_w", room.min_w);
    require_vec_finite(file, f + ".max_w", room.max_w);
    room.ceiling = r.ceiling();
    room.texture = texture_from_proto(r.texture(), sim::mix_seed(seed, kRoomSalt), file, f + ".texture");
    out.room = room;
  }
  for (int i = 0; i < w.boxes_size(); ++i) {
    const proto::Box& b = w.boxes(i);
    const F f = path_index("world.boxes", i);
    if (!b.has_size()) field_error(file, f + ".size", "is required");
    sim::Box box;
    box.name = b.has_name() ? b.name() : "box" + std::to_string(i);
    box.size = from_proto(b.size());
    require_vec_finite(file, f + ".size", box.size);
    box.centre_w = from_proto(b.centre_w());
    if (!b.centre_w().has_z()) box.centre_w.z() = 0.5 * box.size.z();  // standing on the floor
    require_vec_finite(file, f + ".centre_w", box.centre_w);
    box.yaw = b.yaw();
    box.bottom = b.bottom();
    box.texture = texture_from_proto(b.texture(), sim::mix_seed(seed, kBoxSalt + static_cast<std::uint64_t>(i)), file,
                                     f + ".texture");
    out.boxes.push_back(box);
  }
  for (int i = 0; i < w.walls_size(); ++i) {
    const proto::Wall& p = w.walls(i);
    const F f = path_index("world.walls", i);
    sim::Wall wall;
    wall.name = p.has_name() ? p.name() : "wall" + std::to_string(i);
    wall.centre_w = vec_or(p.centre_w(), p.has_centre_w(), Vec3(0, 0, 0.5 * p.height()));
    require_vec_finite(file, f + ".centre_w", wall.centre_w);
    wall.yaw = p.yaw();
    wall.width = p.width();
    wall.height = p.height();
    wall.texture = texture_from_proto(p.texture(), sim::mix_seed(seed, kWallSalt + static_cast<std::uint64_t>(i)), file,
                                      f + ".texture");
    out.walls.push_back(wall);
  }
  for (int i = 0; i < w.markers_size(); ++i) {
    const proto::Marker& p = w.markers(i);
    const F f = path_index("world.markers", i);
    sim::Marker m;
    m.name = p.has_name() ? p.name() : "marker" + std::to_string(i);
    m.id = p.id();
    if (m.id < 0 || m.id > 49)
      field_error(file, f + ".id", "must be in [0, 49] (ArUco DICT_4X4_50), got " + std::to_string(m.id));
    m.centre_w = from_proto(p.centre_w());
    require_vec_finite(file, f + ".centre_w", m.centre_w);
    m.yaw = p.yaw();
    m.size = p.size();
    if (!(m.size > 0 && std::isfinite(m.size)))
      field_error(file, f + ".size", "must be > 0 (got " + fmt_value(m.size) + ")");
    m.texels = p.texels();
    if (m.texels < 16) field_error(file, f + ".texels", "must be >= 16 (got " + std::to_string(m.texels) + ")");
    out.markers.push_back(m);
  }
  for (int i = 0; i < w.marker_walls_size(); ++i) {
    const proto::MarkerWall& p = w.marker_walls(i);
    const F f = path_index("world.marker_walls", i);
    const F name = p.has_name() ? p.name() : "marker_wall" + std::to_string(i);
    if (!(p.width() > 0 && std::isfinite(p.width())))
      field_error(file, f + ".width", "must be > 0 (got " + fmt_value(p.width()) + ")");
    if (!(p.height() > 0 && std::isfinite(p.height())))
      field_error(file, f + ".height", "must be > 0 (got " + fmt_value(p.height()) + ")");
    if (!(p.marker_size() > 0 && p.marker_size() <= std::min(p.width(), p.height()))) {
      field_error(file, f + ".marker_size", "must be > 0 and fit on the wall (got " + fmt_value(p.marker_size()) + ")");
    }
    if (p.marker_id() < 0 || p.marker_id() > 49) {
      field_error(file, f + ".marker_id",
                  "must be in [0, 49] (ArUco DICT_4X4_50), got " + std::to_string(p.marker_id()));
    }
    const Vec2 xy = from_proto2(p.base_xy());
    require_vec_finite(file, f + ".base_xy", xy);
    const sim::TextureSpec tex = texture_from_proto(
        p.texture(), sim::mix_seed(seed, kMarkerWallSalt + static_cast<std::uint64_t>(i)), file, f + ".texture");
    sim::make_marker_wall(out, name, xy.x(), xy.y(), p.yaw(), p.width(), p.height(), p.marker_id(), p.marker_size(),
                          tex.seed, tex.metres_per_texel);
    out.walls.back().texture = tex;
  }
  for (int i = 0; i < w.polygons_size(); ++i) {
    const proto::Polygon& p = w.polygons(i);
    const F f = path_index("world.polygons", i);
    sim::Polygon poly;
    poly.name = p.has_name() ? p.name() : "polygon" + std::to_string(i);
    for (const auto& v : p.vertices_w()) poly.vertices_w.push_back(from_proto(v));
    if (poly.vertices_w.size() < 3) field_error(file, f + ".vertices_w", "needs at least 3 vertices");
    poly.tex_origin_w = vec_or(p.tex_origin_w(), p.has_tex_origin_w(), poly.vertices_w.front());
    poly.tex_u_w = vec_or(p.tex_u_w(), p.has_tex_u_w(), Vec3::UnitX());
    poly.tex_v_w = vec_or(p.tex_v_w(), p.has_tex_v_w(), Vec3::UnitY());
    poly.texture = texture_from_proto(p.texture(), sim::mix_seed(seed, kPolygonSalt + static_cast<std::uint64_t>(i)),
                                      file, f + ".texture");
    if (auto e = poly.validate(); !e.empty()) throw ConfigError(file, f + " (" + e + ")");
    out.polygons.push_back(poly);
  }
  return out;
}

sim::TrajectorySpec trajectory_from_proto(const proto::TrajectorySpec& t, AgentRole role, std::uint64_t agent_seed,
                                          const F& file, const F& f) {
  sim::TrajectorySpec s =
      role == AgentRole::kHuman ? sim::human_trajectory_defaults() : sim::robot_trajectory_defaults();
  if (t.has_path()) {
    switch (t.path()) {
      case proto::TrajectorySpec::STATIC: s.path = sim::PathKind::kStatic; break;
      case proto::TrajectorySpec::ELLIPSE: s.path = sim::PathKind::kEllipse; break;
      case proto::TrajectorySpec::FIGURE_EIGHT: s.path = sim::PathKind::kFigureEight; break;
      case proto::TrajectorySpec::BACK_AND_FORTH: s.path = sim::PathKind::kBackAndForth; break;
    }
  }
  if (t.has_centre_xy()) s.centre_xy = from_proto2(t.centre_xy());
  if (t.has_radius_x()) s.radius_x = t.radius_x();
  if (t.has_radius_y()) s.radius_y = t.radius_y();
  if (t.has_radius_x() && !t.has_radius_y()) s.radius_y = t.radius_x();  // a circle
  if (t.has_path_yaw()) s.path_yaw = t.path_yaw();
  if (t.has_start_phase()) s.start_phase = t.start_phase();
  if (t.has_clockwise()) s.clockwise = t.clockwise();
  if (t.has_start_xy()) s.start_xy = from_proto2(t.start_xy());
  if (t.has_end_xy()) s.end_xy = from_proto2(t.end_xy());
  if (t.has_position_w()) s.position_w = from_proto(t.position_w());
  if (s.path == sim::PathKind::kStatic && !t.has_position_w())
    field_error(file, f + ".position_w", "is required for a STATIC path");
  if (t.has_heading()) s.heading = t.heading();
  if (t.has_height()) s.height = t.height();
  if (t.has_speed()) s.speed = t.speed();
  if (t.has_look())
    s.look = t.look() == proto::TrajectorySpec::AT_TARGET ? sim::LookMode::kAtTarget : sim::LookMode::kAlongPath;
  if (t.has_target_w()) s.target_w = from_proto(t.target_w());
  if (s.look == sim::LookMode::kAtTarget && !t.has_target_w()) {
    field_error(file, f + ".target_w", "is required when look is AT_TARGET (the default for a human)");
  }
  if (t.has_pitch()) s.pitch = t.pitch();
  if (t.has_head()) {
    const proto::HeadMotion& h = t.head();
    if (h.has_bob_amplitude()) s.head.bob_amplitude = h.bob_amplitude();
    if (h.has_sway_amplitude()) s.head.sway_amplitude = h.sway_amplitude();
    if (h.has_step_frequency_hz()) s.head.step_frequency_hz = h.step_frequency_hz();
    if (h.has_rotation_amplitude()) s.head.rotation_amplitude = h.rotation_amplitude();
  }
  s.seed = t.has_seed() ? t.seed() : agent_seed;
  return s;
}

const sim::Marker* find_marker(const sim::World& w, const std::string& name) {
  for (const auto& m : w.markers) {
    if (m.name == name) return &m;
  }
  return nullptr;
}

ScenarioFile convert(const proto::Scenario& p, const F& file) {
  ScenarioFile out;
  out.path = file;
  sim::Scenario& s = out.scenario;
  s.name = p.has_name() ? p.name() : fs::path(file).stem().string();
  s.seed = p.seed();
  s.world = world_from_proto(p.world(), s.seed, file);
  for (int i = 0; i < p.agents_size(); ++i) {
    const proto::ScenarioAgent& a = p.agents(i);
    const F base = path_index("agents", i);
    if (!a.has_name() || a.name().empty())
      field_error(file, base + ".name", "is required (it names the agent's process and dataset folder)");
    const F f = base + " ('" + a.name() + "')";
    sim::AgentSpec spec;
    spec.name = a.name();
    spec.role = a.role() == proto::ScenarioAgent::HUMAN ? AgentRole::kHuman : AgentRole::kRobot;
    if (!a.has_id()) field_error(file, f + ".id", "is required");
    if (a.id() < 0) field_error(file, f + ".id", "must be >= 0 (got " + std::to_string(a.id()) + ")");
    spec.id = a.id();
    if (!a.has_intrinsics()) field_error(file, f + ".intrinsics", "is required");
    spec.intrinsics = intrinsics_from_proto(a.intrinsics(), a.has_distortion() ? &a.distortion() : nullptr, file,
                                            f + ".intrinsics", f + ".distortion");
    spec.seed = a.has_seed() ? a.seed() : static_cast<std::uint64_t>(a.id()) + 1;
    spec.trajectory = trajectory_from_proto(a.trajectory(), spec.role, spec.seed, file, f + ".trajectory");
    spec.frame_rate_hz = a.frame_rate_hz();
    if (!(std::isfinite(spec.frame_rate_hz) && spec.frame_rate_hz > 0)) {
      field_error(file, f + ".frame_rate_hz", "must be > 0 (got " + fmt_value(spec.frame_rate_hz) + ")");
    }
    // A synthetic sequence is rendered frame by frame: a billion frames would run for hours
    // before anything useful (and a duration of 1e300 s would overflow the frame count).
    constexpr double kMaxFrames = 1e6;
    const std::string limit = "at most 1000000 frames (" +
                              fmt_value(std::round(kMaxFrames / spec.frame_rate_hz / 36) / 100) + " h at " +
                              fmt_value(spec.frame_rate_hz) + " Hz)";
    if (a.has_frame_count()) {
      if (a.frame_count() <= 0)
        field_error(file, f + ".frame_count", "must be > 0 (got " + std::to_string(a.frame_count()) + ")");
      if (a.frame_count() > kMaxFrames) {
        field_error(file, f + ".frame_count", "must be " + limit + " (got " + std::to_string(a.frame_count()) + ")");
      }
      if (a.has_duration_s()) field_error(file, f + ".duration_s", "give either frame_count or duration_s, not both");
      spec.frame_count = a.frame_count();
    } else if (a.has_duration_s()) {
      if (!(std::isfinite(a.duration_s()) && a.duration_s() > 0)) {
        field_error(file, f + ".duration_s", "must be > 0 (got " + fmt_value(a.duration_s()) + ")");
      }
      if (a.duration_s() * spec.frame_rate_hz > kMaxFrames) {
        field_error(file, f + ".duration_s", "must give " + limit + " (got " + fmt_value(a.duration_s()) + " s)");
      }
      spec.duration_s = a.duration_s();
    } else {
      field_error(file, f + ".frame_count", "is required (or give duration_s)");
    }
    spec.start_time_s = a.start_time_s();
    spec.image_noise.gaussian_sigma = a.image_noise().gaussian_sigma();
    spec.image_noise.blur_sigma = a.image_noise().blur_sigma();
    spec.reported_pose_noise.position_sigma = a.reported_pose_noise().position_sigma();
    spec.reported_pose_noise.rotation_sigma = a.reported_pose_noise().rotation_sigma();

    AgentOptions opt;
    opt.keyframe_rate_hz = a.keyframe_rate_hz();
    if (!(std::isfinite(opt.keyframe_rate_hz) && opt.keyframe_rate_hz > 0)) {
      field_error(file, f + ".keyframe_rate_hz", "must be > 0 (got " + fmt_value(opt.keyframe_rate_hz) + ")");
    }
    if (a.has_known_target()) {
      const F kf = f + ".known_target";
      if (spec.role != AgentRole::kRobot) field_error(file, kf, "is for robots only (a human's pose is known)");
      const proto::KnownTarget& k = a.known_target();
      switch (k.source_case()) {
        case proto::KnownTarget::kMarker: {
          const sim::Marker* m = find_marker(s.world, k.marker());
          if (m == nullptr) {
            F names;
            for (const auto& mk : s.world.markers) names += (names.empty() ? "'" : ", '") + mk.name + "'";
            field_error(file, kf + ".marker",
                        "names no marker of the world ('" + k.marker() +
                            "'; markers: " + (names.empty() ? "none" : names) + ")");
          }
          opt.known_target.kind = KnownTarget::Kind::kMarker;
          opt.known_target.marker = m->name;
          opt.known_target.points_w = sim::marker_corners_w(*m);
          break;
        }
        case proto::KnownTarget::kPoints: {
          opt.known_target.kind = KnownTarget::Kind::kPoints;
          for (int j = 0; j < k.points().points_w_size(); ++j) {
            const Vec3 q = from_proto(k.points().points_w(j));
            require_vec_finite(file, path_index(kf + ".points.points_w", j), q);
            opt.known_target.points_w.push_back(q);
          }
          if (opt.known_target.points_w.size() < 3)
            field_error(file, kf + ".points.points_w", "needs at least 3 points");
          break;
        }
        case proto::KnownTarget::SOURCE_NOT_SET: field_error(file, kf, "needs 'marker' or 'points'");
      }
    }
    if (a.has_ekf_config()) {
      opt.ekf_config = resolve_relative(file, a.ekf_config());
      require_file(file, f + ".ekf_config", opt.ekf_config);
    }
    if (a.has_coop_config()) {
      opt.coop_config = resolve_relative(file, a.coop_config());
      require_file(file, f + ".coop_config", opt.coop_config);
    }
    s.agents.push_back(spec);
    out.options.push_back(opt);
  }
  if (auto e = sim::validate_scenario(s); !e.empty()) throw ConfigError(file, e);
  out.effective_text = to_text(p, true);
  return out;
}

}  // namespace

int ScenarioFile::agent_index(const std::string& name) const {
  for (std::size_t i = 0; i < scenario.agents.size(); ++i) {
    if (scenario.agents[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

int ScenarioFile::require_agent(const std::string& name) const {
  const int i = agent_index(name);
  if (i >= 0) return i;
  F names;
  for (const auto& a : scenario.agents) names += (names.empty() ? "" : ", ") + a.name;
  throw ConfigError(path.string(), "no agent named '" + name + "' (agents: " + names + ")");
}

ScenarioFile parse_scenario(const std::string& text, const std::string& source_name) {
  proto::Scenario p;
  parse_text_proto(text, source_name, p);
  return convert(p, source_name);
}

ScenarioFile load_scenario(const std::string& path) {
  proto::Scenario p;
  load_text_proto(path, p);
  return convert(p, path);
}

CameraSpec agent_camera(const ScenarioFile& s, int agent_index, const fs::path& reported_pose_file) {
  const sim::AgentSpec& a = s.scenario.agents.at(static_cast<std::size_t>(agent_index));
  CameraSpec c;
  c.name = a.name;
  c.intrinsics = a.intrinsics;
  if (a.role == AgentRole::kHuman) {
    KnownPoseSpec k;
    k.source = KnownPoseSpec::Source::kGroundtruth;
    k.groundtruth = reported_pose_file;
    const double sp = a.reported_pose_noise.position_sigma;
    const double sr = a.reported_pose_noise.rotation_sigma;
    k.cov.diagonal() << sp * sp, sp * sp, sp * sp, sr * sr, sr * sr, sr * sr;
    // Every frame has a reported pose: look up at exactly the frame stamps.
    k.max_time_offset_s = 0.5 / a.frame_rate_hz;
    k.max_gap_s = 1.5 / a.frame_rate_hz;
    c.known_pose = k;
  }
  return c;
}

}  // namespace parallax::config
