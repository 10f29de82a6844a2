#include "parallax/vision/brief.hpp"

#include <algorithm>
#include <array>
#include <atomic>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>

#include <opencv2/imgproc.hpp>

#include "parallax/geometry/rounding.hpp"

#if defined(__AVX2__)
#include <immintrin.h>
#endif

namespace parallax::vision {

namespace {

/// One rotated sample pair resolved for bilinear reading at an integer base pixel:
/// top-left pixel offsets (row-major, in elements) and the four bilinear weights of x and y.
struct ResolvedPair {
  int off_x, off_y;
  float wx[4], wy[4];
};

using geometry::round_half_away;

/// Pairs mapped by the 2×2 matrix A (a rotation R(a) for steered BRIEF) resolved for a
/// given sub-pixel fraction (fx, fy) of the centre.
void resolve(const std::vector<Eigen::Vector4f>& pairs, const Mat2& A, double fx, double fy, int step,
             std::vector<ResolvedPair>& out) {
  const float a00 = static_cast<float>(A(0, 0)), a01 = static_cast<float>(A(0, 1));
  const float a10 = static_cast<float>(A(1, 0)), a11 = static_cast<float>(A(1, 1));
  out.resize(pairs.size());
  auto one = [&](float px, float py, int& off, float* w) {
    // x' = A x; for a rotation, a is measured from the image x-axis towards the y-axis.
    const float rx = a00 * px + a01 * py + static_cast<float>(fx);
    const float ry = a10 * px + a11 * py + static_cast<float>(fy);
    const float flx = std::floor(rx), fly = std::floor(ry);
    const int ix = static_cast<int>(flx), iy = static_cast<int>(fly);
    const float ax = rx - flx, ay = ry - fly;
    w[0] = (1 - ax) * (1 - ay);
    w[1] = ax * (1 - ay);
    w[2] = (1 - ax) * ay;
    w[3] = ax * ay;
    off = iy * step + ix;
  };
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    one(pairs[i][0], pairs[i][1], out[i].off_x, out[i].wx);
    one(pairs[i][2], pairs[i][3], out[i].off_y, out[i].wy);
  }
}

Mat2 rotation(double a) {
  Mat2 R;
  R << std::cos(a), -std::sin(a), std::sin(a), std::cos(a);
  return R;
}

inline float sample(const float* p, int step, const float* w) {
  return w[0] * p[0] + w[1] * p[1] + w[2] * p[step] + w[3] * p[step + 1];
}

void describe_at(const float* base, int step, const std::vector<ResolvedPair>& table, Descriptor& out) {
  std::uint64_t words[4] = {0, 0, 0, 0};
  for (std::size_t i = 0; i < table.size(); ++i) {
    const ResolvedPair& r = table[i];
    const float a = sample(base + r.off_x, step, r.wx);
    const float b = sample(base + r.off_y, step, r.wy);
    words[i >> 6] |= static_cast<std::uint64_t>(a < b) << (i & 63);
  }
  std::memcpy(out.data(), words, sizeof(words));
}

/// The nearest-pixel table: the two offsets of each pair, packed (8 bytes a pair instead of
/// 40, so the 256 pairs sit in 2 kB of L1).
struct NearestTable {
  std::vector<int> off_x, off_y;
  /// The pairs mapped by A and read at the nearest pixel of an integer centre (the bilinear
  /// table's top-left texels once the mapped points are rounded), as offsets.
  void from_pairs(const std::vector<Eigen::Vector4f>& pairs, const Mat2& A, int step) {
    const float a00 = static_cast<float>(A(0, 0)), a01 = static_cast<float>(A(0, 1));
    const float a10 = static_cast<float>(A(1, 0)), a11 = static_cast<float>(A(1, 1));
    off_x.resize(pairs.size());
    off_y.resize(pairs.size());
    auto one = [&](float px, float py) {
      const float rx = round_half_away(a00 * px + a01 * py + 0.0f);
      const float ry = round_half_away(a10 * px + a11 * py + 0.0f);
      return static_cast<int>(ry) * step + static_cast<int>(rx);
    };
    for (std::size_t i = 0; i < pairs.size(); ++i) {
      off_x[i] = one(pairs[i][0], pairs[i][1]);
      off_y[i] = one(pairs[i][2], pairs[i][3]);
    }
  }
};

/// Nearest-pixel variant (all weights on the top-left texel): 2 loads per pair, one 64-bit
/// accumulator per word so the four words' chains are independent.
void describe_at_nearest(const float* base, const NearestTable& t, Descriptor& out) {
  std::uint64_t words[4];
  const int* ox = t.off_x.data();
  const int* oy = t.off_y.data();
  for (int w = 0; w < 4; ++w, ox += 64, oy += 64) {
    std::uint64_t acc = 0;
    for (int j = 0; j < 64; ++j) acc |= static_cast<std::uint64_t>(base[ox[j]] < base[oy[j]]) << j;
    words[w] = acc;
  }
  std::memcpy(out.data(), words, sizeof(words));
}

#if defined(__AVX2__)
/// Eight nearest-pixel descriptors at once, at the consecutive pixels base[0], …, base[7] of
/// one row: each pair's two samples are one unaligned 8-float load each, so one compare gives
/// that pair's bit for all eight (a byte per pair); the bytes are then transposed into the
/// eight descriptors' words (the movemask bit-matrix transpose). `want` selects the
/// descriptors written (bit k: out[k]). Bit-identical to describe_at_nearest (the same
/// float comparisons, ordered quiet "<").
void describe8_nearest(const float* base, const NearestTable& t, std::uint8_t want, Descriptor* const* out) {
  alignas(32) std::uint8_t masks[Brief::kBits];
  const int* ox = t.off_x.data();
  const int* oy = t.off_y.data();
  for (int j = 0; j < Brief::kBits; ++j) {
    const __m256 a = _mm256_loadu_ps(base + ox[j]);
    const __m256 b = _mm256_loadu_ps(base + oy[j]);
    masks[j] = static_cast<std::uint8_t>(_mm256_movemask_ps(_mm256_cmp_ps(a, b, _CMP_LT_OQ)));
  }
  std::uint64_t words[8][4] = {};
  for (int blk = 0; blk < Brief::kBits / 32; ++blk) {  // pairs 32·blk … 32·blk + 31
    const __m256i v = _mm256_load_si256(reinterpret_cast<const __m256i*>(masks + 32 * blk));
    for (int k = 0; k < 8; ++k) {
      // bit k of every byte to the byte's top bit (16-bit lanes: bits never cross into a
      // byte's top bit from the other byte), then one bit per byte
      const __m256i sh = _mm256_sll_epi16(v, _mm_cvtsi32_si128(7 - k));
      const auto bits = static_cast<std::uint32_t>(_mm256_movemask_epi8(sh));
      words[k][blk >> 1] |= static_cast<std::uint64_t>(bits) << (32 * (blk & 1));
    }
  }
  for (int k = 0; k < 8; ++k) {
    if (want & (1u << k)) std::memcpy(out[k]->data(), words[k], sizeof(words[k]));
  }
}
constexpr bool kHaveDescribe8 = true;
#else
constexpr bool kHaveDescribe8 = false;
#endif

}  // namespace

Brief::Brief(const BriefOptions& options) : options_(options) {
  static std::atomic<std::uint64_t> next_id{1};
  id_ = next_id.fetch_add(1, std::memory_order_relaxed);
  const int S = options_.patch_size;
  if (S < 5 || S % 2 == 0) {
    throw std::invalid_argument("BriefOptions.patch_size must be odd and >= 5, got " + std::to_string(S));
  }
  if (!(options_.pair_variance_factor > 0.0) || !std::isfinite(options_.smoothing_sigma)) {
    throw std::invalid_argument("BriefOptions: pair_variance_factor must be > 0 and smoothing_sigma finite");
  }
  std::mt19937 rng(options_.seed);
  std::normal_distribution<double> gauss(0.0, std::sqrt(options_.pair_variance_factor) * S);
  const double half = (S - 1) / 2.0;
  auto draw = [&] { return static_cast<float>(std::clamp(std::round(gauss(rng)), -half, half)); };
  pairs_.reserve(kBits);
  while (static_cast<int>(pairs_.size()) < kBits) {
    Eigen::Vector4f p(draw(), draw(), draw(), draw());
    if (p[0] == p[2] && p[1] == p[3]) continue;  // a pair of identical points carries no bit
    pairs_.push_back(p);
  }
  float r = 0;
  for (const auto& p : pairs_) r = std::max({r, p.head<2>().norm(), p.tail<2>().norm()});
  radius_ = static_cast<int>(std::ceil(r)) + 2;  // bilinear neighbour + sub-pixel centre
}

cv::Mat Brief::smooth(const cv::Mat& gray) const {
  if (gray.empty() || gray.type() != CV_8UC1) {
    throw std::invalid_argument("Brief::smooth expects a non-empty CV_8UC1 image");
  }
  cv::Mat f;
  gray.convertTo(f, CV_32F);
  if (options_.smoothing_sigma > 0) {
    cv::GaussianBlur(f, f, cv::Size(0, 0), options_.smoothing_sigma, options_.smoothing_sigma, cv::BORDER_REFLECT_101);
  }
  return f;
}

cv::Mat Brief::smooth_half(const cv::Mat& gray) const {
  if (gray.empty() || gray.type() != CV_8UC1) {
    throw std::invalid_argument("Brief::smooth_half expects a non-empty CV_8UC1 image");
  }
  cv::Mat half;
  cv::pyrDown(gray, half);
  return smooth(half);
}

int Brief::radius(const Mat2& A) const {
  // Largest |A·p| over the pair points, + 2 (bilinear neighbour and sub-pixel centre).
  float r = 0;
  const Eigen::Matrix2f Af = A.cast<float>();
  for (const auto& p : pairs_) {
    r = std::max({r, (Af * p.head<2>()).norm(), (Af * p.tail<2>()).norm()});
  }
  return static_cast<int>(std::ceil(r)) + 2;
}

bool Brief::describe(const cv::Mat& smoothed, const Vec2& uv, double angle_rad, Descriptor& out) const {
  if (!std::isfinite(angle_rad)) return false;
  return describe_affine(smoothed, uv, rotation(angle_rad), out);
}

bool Brief::describe_affine(const cv::Mat& smoothed, const Vec2& uv, const Mat2& A, Descriptor& out) const {
  if (smoothed.empty() || smoothed.type() != CV_32FC1 || !uv.allFinite() || !A.allFinite()) return false;
  const int r = is_rotation(A) ? radius_ : radius(A);
  const double bx = std::floor(uv.x()), by = std::floor(uv.y());
  if (bx < r || by < r || bx > smoothed.cols - 1 - r || by > smoothed.rows - 1 - r) return false;
  const int step = static_cast<int>(smoothed.step1());
  thread_local std::vector<ResolvedPair> table;
  resolve(pairs_, A, uv.x() - bx, uv.y() - by, step, table);
  describe_at(smoothed.ptr<float>(static_cast<int>(by)) + static_cast<int>(bx), step, table, out);
  return true;
}

void Brief::describe_many(const cv::Mat& smoothed, const std::vector<Vec2>& uvs, double angle_rad,
                          std::vector<Descriptor>& out, std::vector<std::uint8_t>& ok) const {
  if (!std::isfinite(angle_rad)) {
    out.resize(uvs.size());
    ok.assign(uvs.size(), 0);
    return;
  }
  describe_many_affine(smoothed, uvs, rotation(angle_rad), out, ok);
}

void Brief::describe_many_affine(const cv::Mat& smoothed, const std::vector<Vec2>& uvs, const Mat2& A,
                                 std::vector<Descriptor>& out, std::vector<std::uint8_t>& ok) const {
  out.resize(uvs.size());
  ok.assign(uvs.size(), 0);
  if (smoothed.empty() || smoothed.type() != CV_32FC1 || !A.allFinite()) return;
  const int step = static_cast<int>(smoothed.step1());
  const bool nearest_integer = options_.nearest_on_integer_pixels;
  // The integer-pixel table and the patch radius depend only on (this Brief, A, step): the
  // matcher describes each of a segment's (≤ 8) stretch maps twice (coarse pass, then
  // refinement), so the last 8 are kept per thread.
  struct IntegerCache {
    std::uint64_t brief_id = 0;
    Mat2 A = Mat2::Constant(std::numeric_limits<double>::quiet_NaN());
    int step = -1;
    bool nearest = false;
    bool have_table = false;
    int radius = 0;
    std::vector<ResolvedPair> table;
    NearestTable nearest_table;
  };
  constexpr std::size_t kCached = 8;
  thread_local std::array<IntegerCache, kCached> caches;
  thread_local std::size_t next_slot = 0;
  IntegerCache* hit = nullptr;
  for (auto& c : caches) {
    if (c.brief_id == id_ && c.step == step && c.nearest == nearest_integer && (c.A.array() == A.array()).all()) {
      hit = &c;
      break;
    }
  }
  if (hit == nullptr) {
    hit = &caches[next_slot];
    next_slot = (next_slot + 1) % kCached;
    hit->brief_id = id_;
    hit->A = A;
    hit->step = step;
    hit->nearest = nearest_integer;
    hit->have_table = false;
    hit->radius = is_rotation(A) ? radius_ : radius(A);
  }
  IntegerCache& cache = *hit;
  const int r = cache.radius;
  thread_local std::vector<ResolvedPair> table;
  const std::vector<ResolvedPair>& integer_table = cache.table;
  const NearestTable& nearest = cache.nearest_table;
  // integer pixels for the 8-wide path: y << 48 | x << 32 | index (row-major order)
  thread_local std::vector<std::uint64_t> integer_px;
  integer_px.clear();
  auto integer_setup = [&] {
    if (cache.have_table) return;
    if (nearest_integer) {
      cache.nearest_table.from_pairs(pairs_, A, step);
    } else {
      resolve(pairs_, A, 0.0, 0.0, step, cache.table);
    }
    cache.have_table = true;
  };
  for (std::size_t i = 0; i < uvs.size(); ++i) {
    const Vec2& uv = uvs[i];
    if (!uv.allFinite()) continue;
    const double bx = std::floor(uv.x()), by = std::floor(uv.y());
    if (bx < r || by < r || bx > smoothed.cols - 1 - r || by > smoothed.rows - 1 - r) continue;
    const double fx = uv.x() - bx, fy = uv.y() - by;
    if (fx == 0.0 && fy == 0.0) {
      // Integer pixels (the discretised segment): one table for the whole batch.
      integer_setup();
      if (nearest_integer && kHaveDescribe8 && options_.row_batches && smoothed.cols < 65536 && smoothed.rows < 65536 &&
          i <= 0xffffffffu) {
        // described below, eight neighbours of a row at a time
        integer_px.push_back(static_cast<std::uint64_t>(by) << 48 | static_cast<std::uint64_t>(bx) << 32 |
                             static_cast<std::uint64_t>(i));
        continue;
      }
      const float* base = smoothed.ptr<float>(static_cast<int>(by)) + static_cast<int>(bx);
      if (nearest_integer) {
        describe_at_nearest(base, nearest, out[i]);
      } else {
        describe_at(base, step, integer_table, out[i]);
      }
      ok[i] = 1;
      continue;
    }
    resolve(pairs_, A, fx, fy, step, table);
    describe_at(smoothed.ptr<float>(static_cast<int>(by)) + static_cast<int>(bx), step, table, out[i]);
    ok[i] = 1;
  }
  if (integer_px.empty()) return;
#if defined(__AVX2__)
  // A row's pixels are batched when they are adjacent in the list with x ascending: true of
  // a steep segment's band (discretise_line lists it row by row, forwards or backwards), so
  // only other lists (a shallow segment's, column by column) are sorted row-major. The
  // descriptors do not depend on the order.
  auto idx = [](std::uint64_t e) { return static_cast<std::size_t>(e & 0xffffffffu); };
  auto px = [](std::uint64_t e) {
    return std::pair<int, int>(static_cast<int>(e >> 48), static_cast<int>((e >> 32) & 0xffffu));
  };
  {
    std::size_t row_changes = 0;
    bool ascending = true;
    for (std::size_t m = 1; m < integer_px.size() && ascending; ++m) {
      const auto [ya, xa] = px(integer_px[m - 1]);
      const auto [yb, xb] = px(integer_px[m]);
      if (ya != yb) {
        ++row_changes;
      } else if (xb < xa) {
        ascending = false;
      }
    }
    if (!ascending || 2 * (row_changes + 1) > integer_px.size()) std::sort(integer_px.begin(), integer_px.end());
  }
  const int x_limit = smoothed.cols - 1 - r;  // a window's last pixel must not pass it
  std::size_t k = 0;
  while (k < integer_px.size()) {
    const auto [y, x0] = px(integer_px[k]);
    std::size_t e = k + 1;
    while (e < integer_px.size() && px(integer_px[e]).first == y && px(integer_px[e]).second < x0 + 8) ++e;
    const float* base = smoothed.ptr<float>(y) + x0;
    if (e - k >= 2 && x0 + 7 <= x_limit) {
      Descriptor* dst[8] = {};
      std::uint8_t want = 0;
      for (std::size_t m = k; m < e; ++m) {
        const int dx = px(integer_px[m]).second - x0;
        if (want & (1u << dx)) {  // the same pixel twice: copy after the pass
          continue;
        }
        want |= static_cast<std::uint8_t>(1u << dx);
        dst[dx] = &out[idx(integer_px[m])];
      }
      describe8_nearest(base, nearest, want, dst);
      for (std::size_t m = k; m < e; ++m) {
        const std::size_t i = idx(integer_px[m]);
        Descriptor* d = dst[px(integer_px[m]).second - x0];
        if (d != &out[i]) out[i] = *d;
        ok[i] = 1;
      }
    } else {
      for (std::size_t m = k; m < e; ++m) {
        const std::size_t i = idx(integer_px[m]);
        const auto [yi, xi] = px(integer_px[m]);
        describe_at_nearest(smoothed.ptr<float>(yi) + xi, nearest, out[i]);
        ok[i] = 1;
      }
    }
    k = e;
  }
#endif
}

bool Brief::is_rotation(const Mat2& A) {
  return (A.transpose() * A - Mat2::Identity()).cwiseAbs().maxCoeff() < 1e-9;
}

}  // namespace parallax::vision
