#include "parallax/coop/refine.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace parallax::coop {

double parabola_offset(double cm, double c0, double cp) {
  const double den = cm - 2 * c0 + cp;
  if (!(den > 0)) return 0.0;
  return std::clamp(0.5 * (cm - cp) / den, -0.5, 0.5);
}

Vec2 refine_parabola(Scorer& scorer, int k, const Vec2& px, double c0) {
  const std::vector<Vec2> around{px + Vec2(-1, 0), px + Vec2(1, 0), px + Vec2(0, -1), px + Vec2(0, 1)};
  std::vector<double> c;
  std::vector<std::uint8_t> ok;
  scorer.score(k, around, c, ok);
  if (!std::all_of(ok.begin(), ok.end(), [](std::uint8_t v) { return v != 0; })) return px;
  return px + Vec2(parabola_offset(c[0], c0, c[1]), parabola_offset(c[2], c0, c[3]));
}

Vec2 snap_to_polyline(const std::vector<Vec2>& polyline, const Vec2& uv) {
  double dbest = std::numeric_limits<double>::infinity();
  Vec2 snapped = uv;
  for (std::size_t k = 0; k + 1 < polyline.size(); ++k) {
    const Vec2 a = polyline[k], ab = polyline[k + 1] - a;
    const double t = std::clamp((uv - a).dot(ab) / std::max(ab.squaredNorm(), 1e-300), 0.0, 1.0);
    const Vec2 q = a + t * ab;
    if ((q - uv).norm() < dbest) dbest = (q - uv).norm(), snapped = q;
  }
  return snapped;
}

}  // namespace parallax::coop
