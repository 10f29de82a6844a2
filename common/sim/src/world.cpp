#include "parallax/sim/world.hpp"

#include <cmath>
#include <sstream>

#include <opencv2/imgcodecs.hpp>

#include "parallax/sim/scenario.hpp"  // mix_seed

namespace parallax::sim {
namespace {

std::string vec_str(const Vec3& v) {
  std::ostringstream os;
  os << v.x() << " " << v.y() << " " << v.z();
  return os.str();
}

/// Rectangle with centre c, unit in-plane axes a (s direction) and b (t direction),
/// half extents ha, hb; texture origin at c − a·ha − b·hb.
Polygon rect(const std::string& name, const Vec3& c, const Vec3& a, const Vec3& b, double ha, double hb,
             const TextureSpec& tex) {
  Polygon p;
  p.name = name;
  p.vertices_w = {c - a * ha - b * hb, c + a * ha - b * hb, c + a * ha + b * hb, c - a * ha + b * hb};
  p.tex_origin_w = c - a * ha - b * hb;
  p.tex_u_w = a;
  p.tex_v_w = b;
  p.texture = tex;
  return p;
}

TextureSpec face_texture(const TextureSpec& base, int face) {
  TextureSpec t = base;
  if (t.kind == TextureKind::kProcedural) t.seed = mix_seed(base.seed, static_cast<std::uint64_t>(face) + 1);
  return t;
}

Vec3 yaw_dir(double yaw) {
  return {std::cos(yaw), std::sin(yaw), 0.0};
}

}  // namespace

const char* to_string(TextureKind k) {
  switch (k) {
    case TextureKind::kProcedural: return "procedural";
    case TextureKind::kImageFile: return "image_file";
    case TextureKind::kImage: return "image";
    case TextureKind::kMarker: return "marker";
  }
  return "?";
}

std::string TextureSpec::validate() const {
  if (kind != TextureKind::kMarker && !(metres_per_texel > 0.0 && std::isfinite(metres_per_texel)))
    return "texture.metres_per_texel: must be > 0 (got " + std::to_string(metres_per_texel) + ")";
  switch (kind) {
    case TextureKind::kProcedural:
      if (!(contrast > 0.0 && contrast <= 1.0))
        return "texture.contrast: must be in (0, 1] (got " + std::to_string(contrast) + ")";
      break;
    case TextureKind::kImageFile:
      if (image_path.empty()) return "texture.image_path: an image texture needs a file path";
      break;
    case TextureKind::kImage:
      if (image.empty() || (image.type() != CV_8UC1 && image.type() != CV_8UC3))
        return "texture.image: must be a non-empty CV_8UC1 or CV_8UC3 image";
      break;
    case TextureKind::kMarker:
      if (marker_id < 0 || marker_id >= 50)
        return "texture.marker_id: must be in [0, 49] (DICT_4X4_50), got " + std::to_string(marker_id);
      break;
  }
  return "";
}

std::string Polygon::validate() const {
  const std::string f = "polygon '" + name + "'";
  if (vertices_w.size() < 3) return f + ".vertices: a polygon needs at least 3 vertices";
  if (vertices_w.size() > 24)
    return f + ".vertices: at most 24 vertices (got " + std::to_string(vertices_w.size()) + ")";
  for (const auto& v : vertices_w)
    if (!v.allFinite()) return f + ".vertices: non-finite vertex";
  // Plane from Newell's method.
  Vec3 n = Vec3::Zero();
  const std::size_t m = vertices_w.size();
  for (std::size_t i = 0; i < m; ++i) n += vertices_w[i].cross(vertices_w[(i + 1) % m]);
  if (n.norm() < 1e-12) return f + ".vertices: the polygon has zero area";
  n.normalize();
  for (const auto& v : vertices_w)
    if (std::abs(n.dot(v - vertices_w[0])) > 1e-6) return f + ".vertices: the vertices are not coplanar";
  for (std::size_t i = 0; i < m; ++i) {
    const Vec3 e0 = vertices_w[(i + 1) % m] - vertices_w[i];
    const Vec3 e1 = vertices_w[(i + 2) % m] - vertices_w[(i + 1) % m];
    if (n.dot(e0.cross(e1)) < -1e-12) return f + ".vertices: the polygon is not convex";
  }
  if (std::abs(tex_u_w.norm() - 1.0) > 1e-6 || std::abs(tex_v_w.norm() - 1.0) > 1e-6)
    return f + ".tex_u_w/tex_v_w: texture axes must be unit vectors";
  if (std::abs(tex_u_w.dot(tex_v_w)) > 1e-6) return f + ".tex_u_w/tex_v_w: texture axes must be orthogonal";
  if (std::abs(tex_u_w.dot(n)) > 1e-6 || std::abs(tex_v_w.dot(n)) > 1e-6)
    return f + ".tex_u_w/tex_v_w: texture axes must lie in the polygon's plane";
  const std::string t = texture.validate();
  if (!t.empty()) return f + "." + t;
  return "";
}

// Walls are textured as seen from inside the room (s to the right, t downwards).
std::vector<Polygon> room_polygons(const Room& r) {
  const Vec3 lo = r.min_w, hi = r.max_w, c = 0.5 * (lo + hi), h = 0.5 * (hi - lo);
  const Vec3 X = Vec3::UnitX(), Y = Vec3::UnitY(), Z = Vec3::UnitZ();
  std::vector<Polygon> out;
  out.push_back(rect(r.name + "/floor", {c.x(), c.y(), lo.z()}, X, Y, h.x(), h.y(), face_texture(r.texture, 0)));
  if (r.ceiling)
    out.push_back(rect(r.name + "/ceiling", {c.x(), c.y(), hi.z()}, X, -Y, h.x(), h.y(), face_texture(r.texture, 1)));
  out.push_back(rect(r.name + "/wall_-y", {c.x(), lo.y(), c.z()}, -X, -Z, h.x(), h.z(), face_texture(r.texture, 2)));
  out.push_back(rect(r.name + "/wall_+x", {hi.x(), c.y(), c.z()}, -Y, -Z, h.y(), h.z(), face_texture(r.texture, 3)));
  out.push_back(rect(r.name + "/wall_+y", {c.x(), hi.y(), c.z()}, X, -Z, h.x(), h.z(), face_texture(r.texture, 4)));
  out.push_back(rect(r.name + "/wall_-x", {lo.x(), c.y(), c.z()}, Y, -Z, h.y(), h.z(), face_texture(r.texture, 5)));
  return out;
}

std::vector<Polygon> box_polygons(const Box& b) {
  const Eigen::Matrix3d R = Eigen::AngleAxisd(b.yaw, Vec3::UnitZ()).toRotationMatrix();
  const Vec3 X = R.col(0), Y = R.col(1), Z = R.col(2), h = 0.5 * b.size, c = b.centre_w;
  std::vector<Polygon> out;
  out.push_back(rect(b.name + "/+x", c + X * h.x(), Y, -Z, h.y(), h.z(), face_texture(b.texture, 0)));
  out.push_back(rect(b.name + "/+y", c + Y * h.y(), -X, -Z, h.x(), h.z(), face_texture(b.texture, 1)));
  out.push_back(rect(b.name + "/-x", c - X * h.x(), -Y, -Z, h.y(), h.z(), face_texture(b.texture, 2)));
  out.push_back(rect(b.name + "/-y", c - Y * h.y(), X, -Z, h.x(), h.z(), face_texture(b.texture, 3)));
  out.push_back(rect(b.name + "/top", c + Z * h.z(), X, Y, h.x(), h.y(), face_texture(b.texture, 4)));
  if (b.bottom) out.push_back(rect(b.name + "/bottom", c - Z * h.z(), X, -Y, h.x(), h.y(), face_texture(b.texture, 5)));
  return out;
}

namespace {
/// Seen from the front (looking along −n): right = −n × z, down = −z.
void front_axes(double yaw, Vec3& right, Vec3& down) {
  const Vec3 n = yaw_dir(yaw);
  right = (-n).cross(Vec3::UnitZ());
  down = -Vec3::UnitZ();
}
}  // namespace

Polygon wall_polygon(const Wall& w) {
  Vec3 right, down;
  front_axes(w.yaw, right, down);
  return rect(w.name, w.centre_w, right, down, 0.5 * w.width, 0.5 * w.height, w.texture);
}

Polygon marker_polygon(const Marker& m) {
  Vec3 right, down;
  front_axes(m.yaw, right, down);
  TextureSpec t;
  t.kind = TextureKind::kMarker;
  t.marker_id = m.id;
  t.metres_per_texel = m.size / m.texels;
  return rect(m.name, m.centre_w, right, down, 0.5 * m.size, 0.5 * m.size, t);
}

std::vector<Vec3> marker_corners_w(const Marker& m) {
  Vec3 right, down;
  front_axes(m.yaw, right, down);
  const double h = 0.5 * m.size * 6.0 / 8.0;
  const Vec3 c = m.centre_w;
  return {c - right * h - down * h, c + right * h - down * h, c + right * h + down * h, c - right * h + down * h};
}

std::vector<Polygon> tessellate(const World& world) {
  std::vector<Polygon> out;
  if (world.room) {
    auto p = room_polygons(*world.room);
    out.insert(out.end(), p.begin(), p.end());
  }
  for (const auto& b : world.boxes) {
    auto p = box_polygons(b);
    out.insert(out.end(), p.begin(), p.end());
  }
  for (const auto& w : world.walls) out.push_back(wall_polygon(w));
  for (const auto& m : world.markers) out.push_back(marker_polygon(m));
  out.insert(out.end(), world.polygons.begin(), world.polygons.end());
  return out;
}

bool inside_box(const Box& b, const Vec3& p_w, double margin) {
  const Eigen::Matrix3d R = Eigen::AngleAxisd(b.yaw, Vec3::UnitZ()).toRotationMatrix();
  const Vec3 q = R.transpose() * (p_w - b.centre_w);
  const Vec3 h = 0.5 * b.size;
  return std::abs(q.x()) < h.x() + margin && std::abs(q.y()) < h.y() + margin && std::abs(q.z()) < h.z() + margin;
}

bool inside_room(const Room& r, const Vec3& p_w, double margin) {
  return (p_w.array() > r.min_w.array() + margin).all() && (p_w.array() < r.max_w.array() - margin).all();
}

std::string check_world_not_empty(const World& world, const std::string& field) {
  if (!world.room && world.boxes.empty() && world.walls.empty() && world.markers.empty() && world.polygons.empty())
    return field + ": the world is empty (no room, box, wall, marker or polygon)";
  return "";
}

std::string validate_world(const World& world, const std::string& field) {
  if (auto e = check_world_not_empty(world, field); !e.empty()) return e;
  auto positive = [](const Vec3& v) { return v.allFinite() && (v.array() > 0.0).all(); };
  if (world.room) {
    const Room& r = *world.room;
    if (!positive(r.max_w - r.min_w))
      return field + ".room: max must exceed min along every axis (min " + vec_str(r.min_w) + ", max " +
             vec_str(r.max_w) + ")";
    if (auto e = r.texture.validate(); !e.empty()) return field + ".room." + e;
  }
  for (std::size_t i = 0; i < world.boxes.size(); ++i) {
    const Box& b = world.boxes[i];
    const std::string f = field + ".boxes[" + std::to_string(i) + "] ('" + b.name + "')";
    if (!positive(b.size)) return f + ".size: every extent must be > 0 (got " + vec_str(b.size) + ")";
    if (!b.centre_w.allFinite() || !std::isfinite(b.yaw)) return f + ".centre: must be finite";
    if (auto e = b.texture.validate(); !e.empty()) return f + "." + e;
  }
  for (std::size_t i = 0; i < world.walls.size(); ++i) {
    const Wall& w = world.walls[i];
    const std::string f = field + ".walls[" + std::to_string(i) + "] ('" + w.name + "')";
    if (!(w.width > 0.0) || !(w.height > 0.0))
      return f + ".width/height: must be > 0 (got " + std::to_string(w.width) + " x " + std::to_string(w.height) + ")";
    if (!w.centre_w.allFinite() || !std::isfinite(w.yaw)) return f + ".centre: must be finite";
    if (auto e = w.texture.validate(); !e.empty()) return f + "." + e;
  }
  for (std::size_t i = 0; i < world.markers.size(); ++i) {
    const Marker& m = world.markers[i];
    const std::string f = field + ".markers[" + std::to_string(i) + "] ('" + m.name + "')";
    if (m.id < 0 || m.id >= 50) return f + ".id: must be in [0, 49] (DICT_4X4_50), got " + std::to_string(m.id);
    if (!(m.size > 0.0)) return f + ".size: must be > 0 (got " + std::to_string(m.size) + ")";
    if (m.texels < 16 || (m.texels & (m.texels - 1)) != 0 || m.texels % 8 != 0)
      return f + ".texels: must be a power of two ≥ 16 (got " + std::to_string(m.texels) + ")";
    if (!m.centre_w.allFinite() || !std::isfinite(m.yaw)) return f + ".centre: must be finite";
  }
  for (std::size_t i = 0; i < world.polygons.size(); ++i)
    if (auto e = world.polygons[i].validate(); !e.empty()) return field + ".polygons[" + std::to_string(i) + "]: " + e;
  return "";
}

std::string check_texture_files(const World& world, const std::string& field) {
  auto check = [](const TextureSpec& t, const std::string& f) -> std::string {
    if (t.kind != TextureKind::kImageFile) return "";
    if (!cv::haveImageReader(t.image_path))
      return f + ".texture.image_path: cannot read image file '" + t.image_path +
             "' (missing, unreadable or not an image)";
    return "";
  };
  if (world.room)
    if (auto e = check(world.room->texture, field + ".room"); !e.empty()) return e;
  for (std::size_t i = 0; i < world.boxes.size(); ++i)
    if (auto e =
            check(world.boxes[i].texture, field + ".boxes[" + std::to_string(i) + "] ('" + world.boxes[i].name + "')");
        !e.empty())
      return e;
  for (std::size_t i = 0; i < world.walls.size(); ++i)
    if (auto e =
            check(world.walls[i].texture, field + ".walls[" + std::to_string(i) + "] ('" + world.walls[i].name + "')");
        !e.empty())
      return e;
  for (std::size_t i = 0; i < world.polygons.size(); ++i)
    if (auto e = check(world.polygons[i].texture,
                       field + ".polygons[" + std::to_string(i) + "] ('" + world.polygons[i].name + "')");
        !e.empty())
      return e;
  return "";
}

Room make_room(double sx, double sy, double sz, std::uint64_t seed, double metres_per_texel) {
  Room r;
  r.min_w = Vec3(-0.5 * sx, -0.5 * sy, 0.0);
  r.max_w = Vec3(0.5 * sx, 0.5 * sy, sz);
  r.texture.seed = seed;
  r.texture.metres_per_texel = metres_per_texel;
  return r;
}

Box make_box(const std::string& name, double x, double y, double sx, double sy, double sz, double yaw,
             std::uint64_t seed, double metres_per_texel) {
  Box b;
  b.name = name;
  b.centre_w = Vec3(x, y, 0.5 * sz);
  b.size = Vec3(sx, sy, sz);
  b.yaw = yaw;
  b.texture.seed = seed;
  b.texture.metres_per_texel = metres_per_texel;
  return b;
}

void make_marker_wall(World& world, const std::string& name, double x, double y, double yaw, double width,
                      double height, int marker_id, double marker_size, std::uint64_t seed, double metres_per_texel) {
  Wall w;
  w.name = name;
  w.centre_w = Vec3(x, y, 0.5 * height);
  w.yaw = yaw;
  w.width = width;
  w.height = height;
  w.texture.seed = seed;
  w.texture.metres_per_texel = metres_per_texel;
  world.walls.push_back(w);
  Marker m;
  m.name = name + "/marker";
  m.id = marker_id;
  m.centre_w = w.centre_w + 0.001 * yaw_dir(yaw);
  m.yaw = yaw;
  m.size = marker_size;
  world.markers.push_back(m);
}

}  // namespace parallax::sim
