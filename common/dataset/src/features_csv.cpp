#include "parallax/dataset/features_csv.hpp"

#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "parallax/base/errors.hpp"

namespace parallax::dataset {
namespace {

double parse_number(const std::string& s, const std::string& file, int row, const char* column) {
  std::size_t used = 0;
  double v = 0;
  try {
    v = std::stod(s, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  while (used < s.size() && std::isspace(static_cast<unsigned char>(s[used]))) ++used;
  if (used != s.size() || s.empty()) {
    throw ConfigError(file + ": row " + std::to_string(row) + ": column " + column + " is not a number ('" + s + "')");
  }
  return v;
}

/// A feature id: a whole number in [0, 2⁶³) written as digits (not through a double, which
/// would round or wrap a large one).
FeatureId parse_id(const std::string& cell, const std::string& file, int row) {
  const auto b = cell.find_first_not_of(" \t"), e = cell.find_last_not_of(" \t");
  long long v = -1;
  const char* first = b == std::string::npos ? cell.data() : cell.data() + b;
  const char* last = b == std::string::npos ? cell.data() : cell.data() + e + 1;
  const auto [end, ec] = std::from_chars(first, last, v);
  if (b == std::string::npos || ec != std::errc() || end != last || v < 0) {
    throw ConfigError(file + ": row " + std::to_string(row) + ": id '" + cell +
                      "' is not a whole number in [0, 9223372036854775807]");
  }
  return static_cast<FeatureId>(v);
}

/// The next CSV row of `in` that is not blank or a `#` comment, split at commas; `row` counts
/// every line read (1-based, for error messages). false at the end of the file.
bool next_csv_row(std::istream& in, int& row, std::vector<std::string>& cells) {
  std::string line;
  while (std::getline(in, line)) {
    ++row;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const auto first = line.find_first_not_of(" \t");
    if (first == std::string::npos || line[first] == '#') continue;
    cells.clear();
    std::stringstream ss(line);
    for (std::string cell; std::getline(ss, cell, ',');) cells.push_back(cell);
    return true;
  }
  return false;
}

std::ifstream open_csv(const std::string& path, const char* what) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw ConfigError(path, std::string("is a directory, not a ") + what);
  std::ifstream in(path);
  if (!in) throw ConfigError(path, std::string("cannot read the ") + what);
  return in;
}

}  // namespace

std::vector<KeyframeFeature> parse_features_csv(std::istream& in, const std::string& path, const geometry::Camera& cam1,
                                                const geometry::SE3& T_w_c1) {
  static const char* kCols[] = {"id", "u",  "v", "inverse_depth", "sigma_inverse_depth", "ox", "oy", "oz",
                                "dx", "dy", "dz"};
  std::vector<KeyframeFeature> out;
  std::set<long long> ids;
  int row = 0;
  std::vector<std::string> cells;
  while (next_csv_row(in, row, cells)) {
    if (row == 1 && !cells.empty() && cells[0].find_first_of("0123456789") == std::string::npos) continue;  // header
    auto err = [&](const std::string& what) {
      return ConfigError(path + ": row " + std::to_string(row) + ": " + what);
    };
    if (cells.size() != 5 && cells.size() != 11) {
      throw err("expected 5 columns (id,u,v,inverse_depth,sigma_inverse_depth) or 11 (+ox,oy,oz,dx,dy,dz), got " +
                std::to_string(cells.size()));
    }
    double v[11];
    for (std::size_t i = 0; i < cells.size(); ++i) {
      v[i] = parse_number(cells[i], path, row, kCols[i]);
      if (!std::isfinite(v[i])) throw err(std::string("column ") + kCols[i] + " is not finite");
    }
    const FeatureId id = parse_id(cells[0], path, row);
    if (!ids.insert(static_cast<long long>(id)).second) throw err("duplicate id " + cells[0]);
    if (!(v[4] >= 0)) throw err("sigma_inverse_depth must be >= 0");
    // Its square is the variance: a finite sigma whose square overflows is no covariance.
    if (!std::isfinite(v[4] * v[4]))
      throw err("sigma_inverse_depth " + cells[4] + " is too large (its square is not finite)");
    KeyframeFeature f;
    f.id = id;
    f.uv = Vec2(v[1], v[2]);
    Vec3 o = T_w_c1.translation(), d;
    if (cells.size() == 11) {
      o = Vec3(v[5], v[6], v[7]);
      d = Vec3(v[8], v[9], v[10]);
      // stableNorm: the plain norm overflows (1e200) or underflows (1e-200) where the
      // direction is still well defined.
      const double n = d.stableNorm();
      if (!(n > 0)) throw err("ray direction (dx,dy,dz) is zero");
      d /= n;
    } else {
      Vec3 r;
      if (!cam1.unproject(f.uv, r)) r = Vec3::UnitZ();  // outside the model: rejected later (outside image 1)
      d = (T_w_c1.rotation() * r).normalized();
    }
    f.inverse_depth << o, std::atan2(d.x(), d.z()), std::atan2(-d.y(), std::hypot(d.x(), d.z())), v[3];
    f.inverse_depth_cov(5, 5) = v[4] * v[4];
    out.push_back(f);
  }
  if (out.empty()) throw ConfigError(path, "no features");
  return out;
}

std::vector<KeyframeFeature> read_features_csv(const std::string& path, const geometry::Camera& cam1,
                                               const geometry::SE3& T_w_c1) {
  std::ifstream in = open_csv(path, "features file");
  return parse_features_csv(in, path, cam1, T_w_c1);
}

int parse_patches_csv(std::istream& in, const std::string& path, RobotKeyframe& robot) {
  std::map<FeatureId, std::size_t> index;
  for (std::size_t i = 0; i < robot.features.size(); ++i) index[robot.features[i].id] = i;
  int row = 0, side = 0, first_row = 0;
  std::vector<std::string> cells;
  while (next_csv_row(in, row, cells)) {
    if (row == 1 && !cells.empty() && cells[0] == "id") continue;  // header
    auto err = [&](const std::string& what) {
      return ConfigError(path + ": row " + std::to_string(row) + ": " + what);
    };
    if (cells.size() < 3) throw err("expected id,level,values...");
    const auto it = index.find(parse_id(cells[0], path, row));
    if (it == index.end()) throw err("feature id " + cells[0] + " is not in the features file");
    const std::size_t n = cells.size() - 2;
    const int s = static_cast<int>(std::lround(std::sqrt(static_cast<double>(n))));
    if (static_cast<std::size_t>(s) * static_cast<std::size_t>(s) != n || s % 2 == 0 || s < 9 || s > 63) {
      throw err(std::to_string(n) + " grey levels: not an odd square side in [9, 63] (side² values)");
    }
    if (side == 0) side = s, first_row = row;
    if (s != side) {
      throw err(std::to_string(n) + " grey levels, but row " + std::to_string(first_row) + " has " +
                std::to_string(side * side) + " (every patch must have the same side)");
    }
    KeyframeFeature& f = robot.features[it->second];
    std::vector<std::uint8_t>* level = cells[1] == "full"      ? &f.patch
                                       : cells[1] == "half"    ? &f.patch_half
                                       : cells[1] == "quarter" ? &f.patch_quarter
                                                               : nullptr;
    if (!level) throw err("level '" + cells[1] + "' is not full, half or quarter");
    if (!level->empty()) throw err("a second " + cells[1] + " patch for feature " + cells[0]);
    level->resize(n);
    for (std::size_t k = 0; k < n; ++k) {
      const double v = parse_number(cells[k + 2], path, row, "value");
      if (!(v >= 0 && v <= 255) || v != std::floor(v))
        throw err("value " + cells[k + 2] + " is not a grey level 0..255");
      (*level)[k] = static_cast<std::uint8_t>(v);
    }
  }
  if (side == 0) throw ConfigError(path, "no patches");
  return side;
}

int read_patches_csv(const std::string& path, RobotKeyframe& robot) {
  std::ifstream in = open_csv(path, "patches file");
  return parse_patches_csv(in, path, robot);
}

}  // namespace parallax::dataset
