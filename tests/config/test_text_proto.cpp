// load_text_proto: syntax errors with exact file:line:column, unknown fields rejected,
// missing files named; to_text shows effective defaults.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "test_support.hpp"

#include "parallax/base/errors.hpp"
#include "parallax/config/text_proto.hpp"
#include "parallax/proto/camera.pb.h"

namespace parallax::config {
namespace {

using test::error_of;
using test::fresh_dir;
using test::write_file;
using ::testing::HasSubstr;
using ::testing::StartsWith;

TEST(TextProto, ParsesValidFile) {
  const auto dir = fresh_dir();
  const auto f = write_file(
      dir / "ok.pbtxt", "name: \"cam\"\nintrinsics { width: 320 height: 240 fx: 250.5 fy: 251 cx: 159.5 cy: 119.5 }\n");
  proto::CameraFile c;
  load_text_proto(f, c);
  EXPECT_EQ(c.name(), "cam");
  EXPECT_EQ(c.intrinsics().width(), 320);
  EXPECT_DOUBLE_EQ(c.intrinsics().fx(), 250.5);
  EXPECT_FALSE(c.has_distortion());
}

TEST(TextProto, SyntaxErrorHasExactLineAndColumn) {
  const auto dir = fresh_dir();
  // Line 4, the '=' is the 7th character: 1-based 4:7.
  const auto f = write_file(dir / "bad.pbtxt", "name: \"cam\"\nintrinsics {\n  fx: 500\n  fy: = 3\n}\n");
  proto::CameraFile c;
  const std::string msg = error_of<ConfigError>([&] { load_text_proto(f, c); });
  EXPECT_THAT(msg, StartsWith(f + ":4:7: ")) << msg;
}

TEST(TextProto, UnclosedBraceReportsEndOfFile) {
  const auto dir = fresh_dir();
  // Three lines; the parser reaches end of input on line 3 after "  fx: 1\n" → 0-based (3, 0).
  const auto f = write_file(dir / "open.pbtxt", "intrinsics {\n  fx: 1\n");
  proto::CameraFile c;
  const std::string msg = error_of<ConfigError>([&] { load_text_proto(f, c); });
  EXPECT_THAT(msg, StartsWith(f + ":3:1: ")) << msg;
}

TEST(TextProto, TabAdvancesColumnToNextMultipleOfEight) {
  const auto dir = fresh_dir();
  // "\tfx: x": tab → column 8 (0-based), 'fx' 8-9, ':' 10, ' ' 11, 'x' 12 → 1-based 13.
  const auto f = write_file(dir / "tab.pbtxt", "intrinsics {\n\tfx: x\n}\n");
  proto::CameraFile c;
  const std::string msg = error_of<ConfigError>([&] { load_text_proto(f, c); });
  EXPECT_THAT(msg, StartsWith(f + ":2:13: ")) << msg;
}

TEST(TextProto, UnknownFieldRejectedWithPosition) {
  const auto dir = fresh_dir();
  const auto f = write_file(dir / "unknown.pbtxt", "intrinsics {\n  fx: 500\n  focal: 3\n}\n");
  proto::CameraFile c;
  const std::string msg = error_of<ConfigError>([&] { load_text_proto(f, c); });
  EXPECT_THAT(msg, StartsWith(f + ":3:3: ")) << msg;
  EXPECT_THAT(msg, HasSubstr("focal")) << msg;
}

TEST(TextProto, UnknownEnumValueRejected) {
  const auto dir = fresh_dir();
  const auto f = write_file(dir / "enum.pbtxt", "distortion { model: FISHEYE }\n");
  proto::CameraFile c;
  const std::string msg = error_of<ConfigError>([&] { load_text_proto(f, c); });
  EXPECT_THAT(msg, StartsWith(f + ":1:"));
  EXPECT_THAT(msg, HasSubstr("FISHEYE"));
}

TEST(TextProto, RepeatedNonRepeatedFieldRejected) {
  const auto dir = fresh_dir();
  const auto f = write_file(dir / "twice.pbtxt", "name: \"a\"\nname: \"b\"\n");
  proto::CameraFile c;
  const std::string msg = error_of<ConfigError>([&] { load_text_proto(f, c); });
  EXPECT_THAT(msg, StartsWith(f + ":2:")) << msg;
}

TEST(TextProto, MissingFileIsNamed) {
  const auto dir = fresh_dir();
  const std::string f = (dir / "does_not_exist.pbtxt").string();
  proto::CameraFile c;
  const std::string msg = error_of<ConfigError>([&] { load_text_proto(f, c); });
  EXPECT_THAT(msg, StartsWith(f + ": ")) << msg;
  EXPECT_THAT(msg, HasSubstr("cannot open"));
}

TEST(TextProto, DirectoryIsNotAFile) {
  const auto dir = fresh_dir();
  proto::CameraFile c;
  const std::string msg = error_of<ConfigError>([&] { load_text_proto(dir.string(), c); });
  EXPECT_THAT(msg, StartsWith(dir.string() + ": ")) << msg;
}

TEST(TextProto, ParseClearsPreviousContent) {
  proto::CameraFile c;
  c.set_name("old");
  parse_text_proto("intrinsics { fx: 1 }", "inline", c);
  EXPECT_FALSE(c.has_name());
  EXPECT_DOUBLE_EQ(c.intrinsics().fx(), 1.0);
}

TEST(TextProto, EffectiveConfigShowsDefaultsOfPresentMessages) {
  proto::CameraFile c;
  parse_text_proto("intrinsics { fx: 400 }\ndistortion { }", "inline", c);
  const std::string text = to_text(c);
  EXPECT_THAT(text, HasSubstr("width: 640"));  // schema default, not written in the file
  EXPECT_THAT(text, HasSubstr("fx: 400"));
  EXPECT_THAT(text, HasSubstr("model: NONE"));
  EXPECT_THAT(text, ::testing::Not(HasSubstr("known_pose")));  // absent optional message stays absent
  // The effective text parses back to the same values.
  proto::CameraFile back;
  parse_text_proto(text, "echo", back);
  EXPECT_EQ(back.intrinsics().width(), 640);
  EXPECT_TRUE(back.intrinsics().has_width());
  EXPECT_DOUBLE_EQ(back.intrinsics().fx(), 400.0);
}

}  // namespace
}  // namespace parallax::config
