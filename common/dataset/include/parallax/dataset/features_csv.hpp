#pragma once
/// The CSV files of `parallax match` (docs/formats.md): the robot keyframe's features and,
/// optionally, their patches. Blank lines and `#` comment lines are skipped; cells are
/// separated by commas; a trailing CR is dropped. Bad input is a ConfigError naming the file
/// and the row ("<file>: row <n>: ..."), never a partial result.
///
///  * features: `id,u,v,inverse_depth,sigma_inverse_depth[,ox,oy,oz,dx,dy,dz]` (optional
///    header line). Without the ray, it starts at the robot camera centre through (u, v);
///    with it, o is the anchor and d the direction in world coordinates.
///  * patches: `id,level,v0,...,v(n-1)` with level full, half or quarter and n = side² grey
///    levels (row-major; every row the same side, odd, 9..63; optional header `id,...`).
#include <istream>
#include <string>
#include <vector>

#include "parallax/geometry/camera.hpp"
#include "parallax/geometry/se3.hpp"
#include "parallax/types/keyframe.hpp"

namespace parallax::dataset {

/// Reads a features CSV; `cam1` and `T_w_c1` (the robot camera and its pose) give the ray of a
/// 5-column row. Throws ConfigError (also for a missing file or a folder).
std::vector<KeyframeFeature> read_features_csv(const std::string& path, const geometry::Camera& cam1,
                                               const geometry::SE3& T_w_c1);
/// Same, from a stream; `source_name` names the file in messages.
std::vector<KeyframeFeature> parse_features_csv(std::istream& in, const std::string& source_name,
                                                const geometry::Camera& cam1, const geometry::SE3& T_w_c1);

/// Reads a patches CSV into the features of `robot` (matched by id) and returns the patch
/// side. Throws ConfigError.
int read_patches_csv(const std::string& path, RobotKeyframe& robot);
/// Same, from a stream; `source_name` names the file in messages.
int parse_patches_csv(std::istream& in, const std::string& source_name, RobotKeyframe& robot);

}  // namespace parallax::dataset
