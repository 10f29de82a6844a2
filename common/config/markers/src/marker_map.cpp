#include "parallax/config/marker_map.hpp"

#include "parallax/base/errors.hpp"
#include "parallax/config/proto_convert.hpp"
#include "parallax/config/text_proto.hpp"
#include "parallax/config/validate.hpp"
#include "parallax/proto/markers.pb.h"

namespace parallax::config {
namespace {

vision::MarkerMap from_proto(const proto::MarkerMap& p, const std::string& file) {
  vision::MarkerMap map;
  if (p.markers_size() == 0) field_error(file, "markers", "the map lists no marker");
  for (int i = 0; i < p.markers_size(); ++i) {
    const auto& m = p.markers(i);
    const std::string at = "markers[" + std::to_string(i) + "]";
    if (!m.has_id()) field_error(file, at + ".id", "missing");
    if (!m.has_size()) field_error(file, at + ".size", "missing (the side of the black square, m)");
    if (!m.has_pose()) field_error(file, at + ".pose", "missing (T_w_marker)");
    map.markers.push_back({m.id(), m.size(), pose_from_proto(m.pose(), file, at + ".pose")});
  }
  if (const std::string bad = map.validate(); !bad.empty()) throw ConfigError(file, bad);
  return map;
}

}  // namespace

vision::MarkerMap load_marker_map(const std::string& path) {
  proto::MarkerMap p;
  load_text_proto(path, p);
  return from_proto(p, path);
}

vision::MarkerMap parse_marker_map(const std::string& text, const std::string& source_name) {
  proto::MarkerMap p;
  parse_text_proto(text, source_name, p);
  return from_proto(p, source_name);
}

vision::MarkerMap marker_map_of(const sim::World& world) {
  vision::MarkerMap map;
  for (const auto& m : world.markers) {
    const auto c = sim::marker_corners_w(m);  // TL, TR, BR, BL
    Mat3 R;
    R.col(0) = (c[1] - c[0]).normalized();
    R.col(1) = (c[0] - c[3]).normalized();
    R.col(2) = R.col(0).cross(R.col(1));
    map.markers.push_back({m.id, (c[1] - c[0]).norm(), geometry::SE3(R, 0.25 * (c[0] + c[1] + c[2] + c[3]))});
  }
  return map;
}

std::string marker_map_text(const vision::MarkerMap& map) {
  proto::MarkerMap p;
  for (const auto& m : map.markers) {
    auto* o = p.add_markers();
    o->set_id(m.id);
    o->set_size(m.size);
    to_proto(m.T_w_m, *o->mutable_pose());
  }
  return to_text(p, false);
}

}  // namespace parallax::config
