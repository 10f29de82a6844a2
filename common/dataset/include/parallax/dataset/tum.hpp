#pragma once
/// Text files of the TUM RGB-D benchmark convention
/// (https://cvg.cit.tum.de/data/datasets/rgbd-dataset/file_formats):
///  * file lists (`rgb.txt`, `depth.txt`): lines `timestamp path`, path relative to the folder;
///  * trajectories (`groundtruth.txt`): lines `timestamp tx ty tz qx qy qz qw`, the pose T_w_c
///    (camera centre and Hamilton quaternion, world from camera).
/// `#` starts a comment line; blank lines are skipped; fields are separated by spaces/tabs.
/// Timestamps are seconds written in decimal and parsed exactly into integer nanoseconds
/// (at most 9 fractional digits); they are written with 9 decimals, so write → read is exact.
/// A malformed line is a ConfigError "<file>:<line>: <reason>".
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "parallax/geometry/se3.hpp"

namespace parallax::dataset {

struct StampedPose {
  TimestampNs stamp = 0;
  geometry::SE3 T_w_c;
};

struct ListEntry {
  TimestampNs stamp = 0;
  std::string path;  ///< as written in the file (relative to the file's folder)
  int line = 0;      ///< 1-based line in the list file
};

/// Stamps read from files are below this in magnitude (2⁶² ns, about 146 years): the
/// difference of any two of them fits in TimestampNs.
inline constexpr std::int64_t kMaxStampSeconds = 4'611'686'018;

/// Seconds as decimal text → ns, exactly. Returns nullopt if `text` is not a decimal number
/// with at most 9 fractional digits, or its magnitude is kMaxStampSeconds or more.
std::optional<TimestampNs> parse_stamp(std::string_view text);
/// ns → "<seconds>.<9 digits>" (e.g. 1.5 s → "1.500000000").
std::string format_stamp(TimestampNs t);

std::vector<ListEntry> read_file_list(const std::filesystem::path& path);
void write_file_list(const std::filesystem::path& path, const std::vector<ListEntry>& entries,
                     const std::string& header);

/// Reads a TUM trajectory; quaternions are normalised (a norm outside [0.99, 1.01] is an
/// error: a malformed line, not a rounding artefact). Stamps must be strictly increasing.
std::vector<StampedPose> read_trajectory(const std::filesystem::path& path);
/// Writes a TUM trajectory with shortest round-trip decimals (exact on re-read).
void write_trajectory(const std::filesystem::path& path, const std::vector<StampedPose>& poses,
                      const std::string& header);
/// One TUM trajectory line (no newline).
std::string format_pose_line(const StampedPose& p);

/// Poses looked up by timestamp.
///
/// lookup(t): if samples a ≤ t ≤ b bracket t and b − a ≤ max_gap, the pose is interpolated
/// (translation linearly, rotation by slerp at (t − a)/(b − a)); an exact stamp returns that
/// sample. Otherwise the nearest sample is returned if it is within max_time_offset of t;
/// else nullopt. (TUM's associate.py uses 0.02 s as its default offset.)
class Trajectory {
 public:
  struct LookupOptions {
    double max_time_offset_s = 0.02;
    double max_gap_s = 0.1;
  };

  Trajectory() = default;
  /// Poses must be strictly increasing in stamp (std::invalid_argument otherwise).
  explicit Trajectory(std::vector<StampedPose> poses);
  static Trajectory load(const std::filesystem::path& path) { return Trajectory(read_trajectory(path)); }

  std::optional<geometry::SE3> lookup(TimestampNs t, const LookupOptions& opt) const;
  std::optional<geometry::SE3> lookup(TimestampNs t) const { return lookup(t, LookupOptions{}); }
  const std::vector<StampedPose>& poses() const { return poses_; }
  bool empty() const { return poses_.empty(); }

 private:
  std::vector<StampedPose> poses_;
};

}  // namespace parallax::dataset
