#pragma once
/// The marker map file (protobuf text, schema idl/markers.proto, docs/formats.md "Marker
/// map") ↔ vision::MarkerMap. This header is protobuf-free.
#include <string>

#include "parallax/sim/world.hpp"
#include "parallax/vision/marker_pose.hpp"

namespace parallax::config {

/// Loads and validates a marker map; throws ConfigError naming the file (line/column for
/// syntax errors, the field otherwise: `markers[1] (id 3).id: duplicate id`, a non-positive
/// size, an id outside 0..49, an invalid pose, an empty map).
vision::MarkerMap load_marker_map(const std::string& path);
/// The same from text (`source_name` in messages).
vision::MarkerMap parse_marker_map(const std::string& text, const std::string& source_name);
/// A map as MarkerMap text (loads back to the same map).
std::string marker_map_text(const vision::MarkerMap& map);

/// The markers of a scenario world as a marker map (black square side = 6/8 of the drawn
/// marker, frame from its corners: x right, y up, z out of the marker).
vision::MarkerMap marker_map_of(const sim::World& world);

}  // namespace parallax::config
