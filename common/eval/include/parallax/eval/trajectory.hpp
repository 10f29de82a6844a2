#pragma once
/// Stamped pose trajectories in the TUM convention, and timestamp association.
///
/// TUM file: one pose per line, `timestamp tx ty tz qx qy qz qw` (seconds; metres; Hamilton
/// quaternion, scalar last), T_w_c (world from camera). Lines starting with '#' and empty
/// lines are skipped; fields may be separated by spaces, tabs or commas. Timestamps are
/// parsed from their decimal text to integer nanoseconds exactly (no binary rounding).
///
/// This is a self-contained reader (parallax::eval has no dependency on common/dataset), so
/// the metrics score trajectories of any system that writes TUM files.
///
/// Association (`associate`) follows evo's `sync.associate_trajectories`
/// (github.com/MichaelGrupp/evo, evo/core/sync.py): the offset is added to the estimate's
/// stamps; each stamp of the shorter trajectory is paired with the closest stamp of the
/// longer one if |Δt| ≤ max_diff (default 10 ms). One difference: evo may pair one stamp of
/// the longer trajectory with several of the shorter one; here pairs are one-to-one (a
/// stamp already taken goes to its closest partner, the other is dropped).
#include <string>
#include <vector>

#include "parallax/eval/csv.hpp"
#include "parallax/geometry/se3.hpp"
#include "parallax/geometry/types.hpp"

namespace parallax::eval {

struct Trajectory {
  std::vector<TimestampNs> stamps;   ///< strictly increasing
  std::vector<geometry::SE3> poses;  ///< T_w_c
  std::size_t size() const { return stamps.size(); }
  bool empty() const { return stamps.empty(); }
  void push_back(TimestampNs t, const geometry::SE3& T) {
    stamps.push_back(t);
    poses.push_back(T);
  }
  std::vector<Vec3> positions() const;
};

struct TumFile {
  Trajectory trajectory;
  std::vector<RowProblem> rejected;  ///< malformed lines, skipped (line number + reason)
};

/// Reads a TUM file, skipping malformed lines (wrong field count, non-numbers, non-finite
/// values, zero-norm quaternion, non-increasing timestamp) with a reason each.
/// Throws ConfigError if the file cannot be opened.
TumFile read_tum(const std::string& path);
/// As read_tum but any malformed line is a ConfigError "<file>:<line>: <reason>".
Trajectory read_tum_strict(const std::string& path);
/// Writes a TUM file (timestamp with 9 decimals, positions and quaternions with 9 digits).
/// Throws std::runtime_error if the file cannot be written.
void write_tum(const std::string& path, const Trajectory& trajectory);

/// Parses a decimal seconds string ("1305031102.175304", "-0.5", "12") into nanoseconds;
/// digits past the 9th decimal are rounded. Exponent forms go through double. nullopt if bad.
std::optional<TimestampNs> parse_seconds(std::string_view s);

struct AssociationOptions {
  double max_diff_s = 0.01;  ///< evo's --t_max_diff
  double offset_s = 0.0;     ///< evo's --t_offset, added to the estimate's stamps
};

/// Index pairs (ref[i], est[i]) of associated poses, ascending in time.
struct Association {
  std::vector<std::size_t> ref;
  std::vector<std::size_t> est;
  std::size_t size() const { return ref.size(); }
};

Association associate(const Trajectory& ref, const Trajectory& est, const AssociationOptions& options = {});

}  // namespace parallax::eval
