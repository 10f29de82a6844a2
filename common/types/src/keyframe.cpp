#include "parallax/types/keyframe.hpp"

namespace parallax {

const char* to_string(MatchStatus s) {
  switch (s) {
    case MatchStatus::kInitialized: return "initialized";
    case MatchStatus::kOutsideCommonRegion: return "outside_common_region";
    case MatchStatus::kOutsideImage2: return "outside_image2";
    case MatchStatus::kNoMatch: return "no_match";
    case MatchStatus::kAmbiguous: return "ambiguous";
    case MatchStatus::kLowParallax: return "low_parallax";
    case MatchStatus::kBehindCamera: return "behind_camera";
    case MatchStatus::kInvalidFeature: return "invalid_feature";
    case MatchStatus::kAnchor: return "anchor";
    case MatchStatus::kUnverified: return "unverified";
  }
  return "unknown";
}

}  // namespace parallax
