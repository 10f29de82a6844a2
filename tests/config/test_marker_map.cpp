// The marker map file (idl/markers.proto): values read, written and read back, and each bad
// field named (exit-2 errors of parallax-human --marker-map).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "parallax/base/errors.hpp"
#include "parallax/config/marker_map.hpp"

namespace parallax::config {
namespace {

using ::testing::HasSubstr;

std::string error_of(const std::string& text) {
  try {
    parse_marker_map(text, "markers.pbtxt");
  } catch (const ConfigError& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected a ConfigError for: " << text;
  return "";
}

TEST(MarkerMapFile, ReadsWritesAndReadsBack) {
  const auto map = parse_marker_map(
      "markers { id: 0 size: 0.6 pose { translation { x: 3 y: 0 z: 1.2 } rotation { w: 0.5 x: 0.5 y: -0.5 z: -0.5 } } "
      "}\n"
      "markers { id: 7 size: 0.2 pose { translation { x: 1 } } }\n",
      "markers.pbtxt");
  ASSERT_EQ(map.markers.size(), 2u);
  EXPECT_EQ(map.markers[0].id, 0);
  EXPECT_EQ(map.markers[0].size, 0.6);
  EXPECT_LT((map.markers[0].T_w_m.translation() - Vec3(3, 0, 1.2)).norm(), 1e-15);
  EXPECT_EQ(map.markers[1].id, 7);
  const auto again = parse_marker_map(marker_map_text(map), "again");
  ASSERT_EQ(again.markers.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(again.markers[i].id, map.markers[i].id);
    EXPECT_EQ(again.markers[i].size, map.markers[i].size);
    EXPECT_LT((again.markers[i].T_w_m.matrix() - map.markers[i].T_w_m.matrix()).cwiseAbs().maxCoeff(), 1e-15);
  }
}

TEST(MarkerMapFile, BadFieldsAreNamed) {
  const std::string pose = " pose { translation { x: 3 } }";
  EXPECT_THAT(error_of("markers { id: 1 size: 0.5" + pose + " }\nmarkers { id: 1 size: 0.5" + pose + " }\n"),
              HasSubstr("markers.pbtxt: markers[1] (id 1).id: duplicate id"));
  EXPECT_THAT(error_of("markers { id: 1 size: 0" + pose + " }\n"), HasSubstr("markers[0] (id 1).size: must be > 0"));
  EXPECT_THAT(error_of("markers { id: 1 size: -0.2" + pose + " }\n"), HasSubstr("markers[0] (id 1).size: must be > 0"));
  EXPECT_THAT(error_of("markers { id: 60 size: 0.2" + pose + " }\n"),
              HasSubstr("markers[0] (id 60).id: must be in [0, 49]"));
  EXPECT_THAT(error_of("markers { id: 1" + pose + " }\n"), HasSubstr("markers[0].size: missing"));
  EXPECT_THAT(error_of("markers { id: 1 size: 0.2 }\n"), HasSubstr("markers[0].pose: missing"));
  EXPECT_THAT(error_of("markers { size: 0.2" + pose + " }\n"), HasSubstr("markers[0].id: missing"));
  EXPECT_THAT(error_of("markers { id: 1 size: 0.2 pose { rotation { w: 2 } } }\n"),
              HasSubstr("markers[0].pose.rotation"));
  EXPECT_THAT(error_of(""), HasSubstr("markers: the map lists no marker"));
  EXPECT_THAT(error_of("markers { idd: 1 }\n"), HasSubstr("markers.pbtxt:1:"));
}

}  // namespace
}  // namespace parallax::config
