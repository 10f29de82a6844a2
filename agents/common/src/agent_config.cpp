#include "parallax/agent/agent_config.hpp"

#include <cmath>
#include <filesystem>

#include "parallax/agent/agent_config_proto.hpp"
#include "parallax/base/errors.hpp"
#include "parallax/config/coop_config.hpp"
#include "parallax/config/ekf_config.hpp"
#include "parallax/config/text_proto.hpp"

namespace parallax::agent {

namespace {
void require(bool ok, const std::string& file, const std::string& field, const std::string& what) {
  if (!ok) throw ConfigError(file, field + ": " + what);
}
}  // namespace

AgentConfig agent_config_from_proto(const proto::AgentConfig& p, const std::string& path) {
  AgentConfig cfg;
  const auto& r = p.robot();
  require(r.keyframe_every_frames() >= 1, path, "robot.keyframe_every_frames", "must be ≥ 1");
  require(r.min_keyframe_features() >= 1, path, "robot.min_keyframe_features", "must be ≥ 1");
  require(r.deterministic_lag_frames() >= 0, path, "robot.deterministic_lag_frames", "must be ≥ 0");
  require(r.update_wait_s() > 0, path, "robot.update_wait_s", "must be > 0");
  require(r.initializer_wait_s() >= 0, path, "robot.initializer_wait_s", "must be ≥ 0");
  require(r.keyframe_image_every() >= 0, path, "robot.keyframe_image_every", "must be ≥ 0 (0: never)");
  require(r.keyframe_anchors() >= 0, path, "robot.keyframe_anchors", "must be ≥ 0 (0: none)");
  cfg.robot.keyframe_every_frames = r.keyframe_every_frames();
  cfg.robot.min_keyframe_features = r.min_keyframe_features();
  cfg.robot.keyframe_image_every = r.keyframe_image_every();
  cfg.robot.keyframe_anchors = r.keyframe_anchors();
  cfg.robot.deterministic_lag_frames = r.deterministic_lag_frames();
  cfg.robot.update_wait_s = r.update_wait_s();
  cfg.robot.initializer_wait_s = r.initializer_wait_s();

  const auto& h = p.human();
  if (h.has_keyframe_period_s()) {
    require(h.keyframe_period_s() > 0, path, "human.keyframe_period_s", "must be > 0");
    cfg.human.keyframe_period_s = h.keyframe_period_s();
  }
  require(h.jpeg_quality() >= 0 && h.jpeg_quality() <= 100, path, "human.jpeg_quality", "must be in [0, 100]");
  require(h.png_compression() >= 0 && h.png_compression() <= 9, path, "human.png_compression", "must be in [0, 9]");
  cfg.human.image.encoding = h.encoding() == proto::HumanAgentConfig::PNG    ? ImageEncoding::kPng
                             : h.encoding() == proto::HumanAgentConfig::JPEG ? ImageEncoding::kJpeg
                                                                             : ImageEncoding::kRaw;
  cfg.human.image.jpeg_quality = h.jpeg_quality();
  cfg.human.image.png_compression = h.png_compression();
  require(std::isfinite(h.marker_corner_sigma_px()) && h.marker_corner_sigma_px() > 0, path,
          "human.marker_corner_sigma_px", "must be > 0");
  cfg.human.pose_source = h.pose_source() == proto::HumanAgentConfig::MARKERS ? HumanConfig::PoseSource::kMarkers
                                                                              : HumanConfig::PoseSource::kReported;
  cfg.human.marker_corner_sigma_px = h.marker_corner_sigma_px();

  const auto& i = p.initializer();
  require(i.history_per_human() >= 1, path, "initializer.history_per_human", "must be ≥ 1");
  require(i.max_views() >= 1, path, "initializer.max_views", "must be ≥ 1");
  require(i.time_window_s() >= 0, path, "initializer.time_window_s", "must be ≥ 0");
  require(i.deterministic_wait_s() > 0, path, "initializer.deterministic_wait_s", "must be > 0");
  cfg.initializer.service.history_per_human = i.history_per_human();
  cfg.initializer.service.max_views = i.max_views();
  cfg.initializer.service.time_window_s = i.time_window_s();
  cfg.initializer.service.remember_alignment = i.remember_alignment();
  require(i.corrupt_fraction() >= 0 && i.corrupt_fraction() <= 1, path, "initializer.corrupt_fraction",
          "must be in [0, 1]");
  require(i.corrupt_min_px() >= 0, path, "initializer.corrupt_min_px", "must be ≥ 0");
  cfg.initializer.service.corruption.fraction = i.corrupt_fraction();
  cfg.initializer.service.corruption.seed = i.corrupt_seed();
  cfg.initializer.service.corruption.min_px = i.corrupt_min_px();
  cfg.initializer.deterministic_wait_s = i.deterministic_wait_s();
  require(std::isfinite(i.human_grace_s()) && i.human_grace_s() >= 0, path, "initializer.human_grace_s", "must be ≥ 0");
  cfg.initializer.human_grace_s = i.human_grace_s();
  require(i.history_mb_per_human() >= 1 && i.history_mb_per_human() <= (1 << 20), path,
          "initializer.history_mb_per_human", "must be in [1, 1048576]");
  require(i.max_humans() >= 1, path, "initializer.max_humans", "must be ≥ 1");
  cfg.initializer.service.max_bytes_per_human = static_cast<std::size_t>(i.history_mb_per_human()) << 20;
  cfg.initializer.service.max_humans = i.max_humans();

  const auto dir = std::filesystem::path(path).parent_path();
  auto resolve = [&](const std::string& rel, const std::string& field) {
    const auto full = std::filesystem::path(rel).is_absolute() ? std::filesystem::path(rel) : dir / rel;
    std::error_code ec;  // a name too long for the file system is an answer too, not an exception
    const bool found = std::filesystem::exists(full, ec);
    require(!ec, path, field, "cannot look up file '" + full.string() + "': " + ec.message());
    require(found, path, field, "file '" + full.string() + "' does not exist");
    return full.string();
  };
  if (r.has_ekf_config()) {
    cfg.robot.ekf_config = resolve(r.ekf_config(), "robot.ekf_config");
    cfg.robot.ekf = config::load_ekf_config(cfg.robot.ekf_config);
  }
  if (h.has_marker_map()) cfg.human.marker_map = resolve(h.marker_map(), "human.marker_map");
  if (p.has_coop_config()) {
    cfg.coop_config = resolve(p.coop_config(), "coop_config");
    cfg.initializer.service.coop = config::load_coop_config(cfg.coop_config);
  }
  return cfg;
}

proto::AgentConfig to_proto(const AgentConfig& cfg) {
  proto::AgentConfig p;
  auto* r = p.mutable_robot();
  r->set_keyframe_every_frames(cfg.robot.keyframe_every_frames);
  r->set_min_keyframe_features(cfg.robot.min_keyframe_features);
  r->set_keyframe_image_every(cfg.robot.keyframe_image_every);
  r->set_keyframe_anchors(cfg.robot.keyframe_anchors);
  r->set_deterministic_lag_frames(cfg.robot.deterministic_lag_frames);
  r->set_update_wait_s(cfg.robot.update_wait_s);
  r->set_initializer_wait_s(cfg.robot.initializer_wait_s);
  if (!cfg.robot.ekf_config.empty()) r->set_ekf_config(cfg.robot.ekf_config);

  auto* h = p.mutable_human();
  if (cfg.human.keyframe_period_s) h->set_keyframe_period_s(*cfg.human.keyframe_period_s);
  h->set_encoding(cfg.human.image.encoding == ImageEncoding::kPng    ? proto::HumanAgentConfig::PNG
                  : cfg.human.image.encoding == ImageEncoding::kJpeg ? proto::HumanAgentConfig::JPEG
                                                                     : proto::HumanAgentConfig::RAW);
  h->set_jpeg_quality(cfg.human.image.jpeg_quality);
  h->set_png_compression(cfg.human.image.png_compression);
  h->set_pose_source(cfg.human.pose_source == HumanConfig::PoseSource::kMarkers ? proto::HumanAgentConfig::MARKERS
                                                                                : proto::HumanAgentConfig::REPORTED);
  if (!cfg.human.marker_map.empty()) h->set_marker_map(cfg.human.marker_map);
  h->set_marker_corner_sigma_px(cfg.human.marker_corner_sigma_px);

  auto* i = p.mutable_initializer();
  i->set_history_per_human(cfg.initializer.service.history_per_human);
  i->set_max_views(cfg.initializer.service.max_views);
  i->set_time_window_s(cfg.initializer.service.time_window_s);
  i->set_deterministic_wait_s(cfg.initializer.deterministic_wait_s);
  i->set_remember_alignment(cfg.initializer.service.remember_alignment);
  i->set_corrupt_fraction(cfg.initializer.service.corruption.fraction);
  i->set_corrupt_seed(cfg.initializer.service.corruption.seed);
  i->set_corrupt_min_px(cfg.initializer.service.corruption.min_px);
  i->set_human_grace_s(cfg.initializer.human_grace_s);
  i->set_history_mb_per_human(static_cast<int>(cfg.initializer.service.max_bytes_per_human >> 20));
  i->set_max_humans(cfg.initializer.service.max_humans);
  if (!cfg.coop_config.empty()) p.set_coop_config(cfg.coop_config);
  return p;
}

AgentConfig load_agent_config(const std::string& path) {
  if (path.empty()) return AgentConfig{};
  proto::AgentConfig p;
  config::load_text_proto(path, p);
  return agent_config_from_proto(p, path);
}

}  // namespace parallax::agent
