#pragma once
/// Stage 5 of the matcher (docs/method.md, "Sub-pixel refinement"): the best integer pixel
/// refined by a parabola through the scorer's costs at ±1 px along u and along v, then — with
/// the robot's patch — aligned by Lucas–Kanade (patch_warp.hpp), and with a band of ε only
/// (known pose) moved onto the projected ray.
#include "parallax/coop/scorer.hpp"

namespace parallax::coop {

/// Vertex offset of the parabola through (−1, cm), (0, c0), (1, cp), clamped to ±0.5; 0 when
/// (cm, c0, cp) is not a strict minimum.
double parabola_offset(double cm, double c0, double cp);

/// best_px + the parabola offsets from the scorer's costs at the four neighbours on stretch k;
/// best_px itself if a neighbour cannot be scored.
Vec2 refine_parabola(Scorer& scorer, int k, const Vec2& best_px, double best_cost);

/// The point of the polyline nearest to uv.
Vec2 snap_to_polyline(const std::vector<Vec2>& polyline, const Vec2& uv);

}  // namespace parallax::coop
