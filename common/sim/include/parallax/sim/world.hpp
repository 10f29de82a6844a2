#pragma once
/// The synthetic world: a list of textured planar convex polygons.
///
/// World frame w: z up, gravity along −z; the floor of a room is the plane z = room.min_w.z
/// (usually 0). Distances in metres, angles in radians.
///
/// A world is declared with primitives (a room, boxes, free-standing walls, fiducial markers)
/// and/or raw polygons; tessellate() turns all of them into polygons. Every polygon is
/// two-sided (visible from both sides).
///
/// Texture mapping of a polygon: a point p_w on its plane has texture coordinates (in metres)
///     s = (p_w − tex_origin_w) · tex_u_w,   t = (p_w − tex_origin_w) · tex_v_w,
/// and texel (i, j) of the texture image (column i, row j) covers
///     s ∈ [i·mpt_s, (i+1)·mpt_s), t ∈ [j·mpt_t, (j+1)·mpt_t),
/// so the texel *centre* (i, j) is at s = (i + ½)·mpt_s (mpt = metres per texel). Textures
/// repeat (tile) outside their extent.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "parallax/geometry/types.hpp"

namespace parallax::sim {

enum class TextureKind {
  kProcedural,  ///< deterministic from `seed`: random rotated rectangles/blobs at several octaves
  kImageFile,   ///< gray image read from `image_path` (cv::imread); ConfigError naming it if missing
  kImage,       ///< in-memory gray image `image` (CV_8UC1), for tests and generated content
  kMarker,      ///< ArUco marker (DICT_4X4_50, id `marker_id`) with a one-cell white quiet zone
};

const char* to_string(TextureKind k);

struct TextureSpec {
  TextureKind kind = TextureKind::kProcedural;
  std::uint64_t seed = 1;  ///< kProcedural
  std::string image_path;  ///< kImageFile (absolute, or relative to the cwd of the caller)
  cv::Mat image;           ///< kImage: CV_8UC1
  int marker_id = 0;       ///< kMarker: 0..49
  /// Physical size of one texel (metres). For kMarker the drawn marker (rounded to a
  /// power-of-two side) is stretched to the polygon's texture extent.
  double metres_per_texel = 0.004;
  /// kProcedural: contrast of the drawn shapes, 0..1 (1: gray levels span ~[10, 245]).
  double contrast = 1.0;

  /// Empty when valid; otherwise one sentence naming the offending field ("texture.<field>").
  std::string validate() const;
};

/// One convex planar polygon, vertices in order around its boundary (either orientation).
struct Polygon {
  std::string name;
  std::vector<Vec3> vertices_w;      ///< 3..24, coplanar (within 1e-6 m), convex
  Vec3 tex_origin_w = Vec3::Zero();  ///< texture coordinate (0, 0)
  Vec3 tex_u_w = Vec3::UnitX();      ///< unit, in the plane: direction of increasing s (columns)
  Vec3 tex_v_w = Vec3::UnitY();      ///< unit, in the plane, ⟂ tex_u_w: increasing t (rows)
  TextureSpec texture;

  /// Empty when valid; otherwise one sentence naming the offending field.
  std::string validate() const;
};

/// An axis-aligned room seen from inside: floor, four walls and (optionally) a ceiling.
/// Face f ∈ {0 floor, 1 ceiling, 2 wall −y, 3 wall +x, 4 wall +y, 5 wall −x} gets the
/// texture `texture` with, for kProcedural, seed derived from (texture.seed, f).
struct Room {
  std::string name = "room";
  Vec3 min_w{-4.0, -3.0, 0.0};
  Vec3 max_w{4.0, 3.0, 3.0};
  bool ceiling = true;
  TextureSpec texture;
};

/// A box standing on the plane z = centre_w.z − size.z/2, rotated by yaw about the world z
/// axis. Faces: 4 sides + top (+ bottom if `bottom`), seeds derived from (texture.seed, face).
struct Box {
  std::string name = "box";
  Vec3 centre_w = Vec3(0.0, 0.0, 0.25);
  Vec3 size = Vec3(0.5, 0.5, 0.5);  ///< extents along the box's own x, y, z (metres, > 0)
  double yaw = 0.0;
  bool bottom = false;
  TextureSpec texture;
};

/// A free-standing vertical rectangle. Its front normal is (cos yaw, sin yaw, 0); seen from
/// the front, s increases to the right and t downwards; the texture origin is the top-left
/// corner seen from the front.
struct Wall {
  std::string name = "wall";
  Vec3 centre_w = Vec3(0.0, 0.0, 1.0);
  double yaw = 0.0;
  double width = 2.0;
  double height = 2.0;
  TextureSpec texture;
};

/// A square vertical ArUco marker (DICT_4X4_50) of side `size` (metres, including the white
/// quiet zone of one cell on each side: the black square is size·6/8), centre centre_w, front
/// normal (cos yaw, sin yaw, 0). It is rendered as its own polygon; to put it on a wall, place
/// it a millimetre in front of it (make_marker_wall does).
struct Marker {
  std::string name = "marker";
  int id = 0;
  Vec3 centre_w = Vec3(0.0, 0.0, 1.0);
  double yaw = 0.0;
  double size = 0.5;
  int texels = 256;  ///< resolution of the drawn marker texture (texels per side)
};

struct World {
  std::optional<Room> room;
  std::vector<Box> boxes;
  std::vector<Wall> walls;
  std::vector<Marker> markers;
  std::vector<Polygon> polygons;  ///< extra raw polygons
};

/// Polygons of each primitive, in a fixed order; names are "<primitive name>/<face>".
std::vector<Polygon> room_polygons(const Room& room);
std::vector<Polygon> box_polygons(const Box& box);
Polygon wall_polygon(const Wall& wall);
Polygon marker_polygon(const Marker& marker);
/// All polygons of the world: room, boxes, walls, markers, then raw polygons.
std::vector<Polygon> tessellate(const World& world);

/// The 4 corners of a marker's black square in the world, in ArUco order (top-left,
/// top-right, bottom-right, bottom-left seen from the front).
std::vector<Vec3> marker_corners_w(const Marker& marker);

/// Is p_w strictly inside the box (at least `margin` metres from every face)?
bool inside_box(const Box& box, const Vec3& p_w, double margin = 0.0);
/// Is p_w inside the room (at least `margin` from every face)?
bool inside_room(const Room& room, const Vec3& p_w, double margin = 0.0);

/// "" when the world has at least one polygon; otherwise "world: the world is empty (no room,
/// box, wall, marker or polygon)". Field prefix `field` (default "world").
std::string check_world_not_empty(const World& world, const std::string& field = "world");
/// Validates every primitive and polygon (sizes > 0, textures); first error as one sentence
/// naming the field, e.g. "world.boxes[2].size: every extent must be > 0 (got 0.5 0 0.5)".
std::string validate_world(const World& world, const std::string& field = "world");

/// "" when every kImageFile texture names a readable image file (cv::haveImageReader: the file
/// exists and its signature is a known format); otherwise e.g.
/// "world.walls[1] ('poster').texture.image_path: cannot read image file 'x.png'".
std::string check_texture_files(const World& world, const std::string& field = "world");

// ---- Convenience builders (tests, default scenarios) --------------------------------------

/// Room spanning [−sx/2, sx/2] × [−sy/2, sy/2] × [0, sz], procedural texture from `seed`.
Room make_room(double sx, double sy, double sz, std::uint64_t seed,
               double metres_per_texel = TextureSpec{}.metres_per_texel);
/// Box standing on the floor (z = 0) at (x, y), procedural texture from `seed`.
Box make_box(const std::string& name, double x, double y, double sx, double sy, double sz, double yaw,
             std::uint64_t seed, double metres_per_texel = TextureSpec{}.metres_per_texel);
/// A textured wall (procedural, `seed`) of width × height standing on the floor with centre
/// of its base at (x, y), front normal at `yaw`, with a marker of side `marker_size` and id
/// `marker_id` at its centre, 1 mm in front of it. Adds both to `world`.
void make_marker_wall(World& world, const std::string& name, double x, double y, double yaw, double width,
                      double height, int marker_id, double marker_size, std::uint64_t seed,
                      double metres_per_texel = TextureSpec{}.metres_per_texel);

}  // namespace parallax::sim
