#include "parallax/coop/patch_warp.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>

#include <Eigen/LU>
#include <Eigen/SVD>
#include <opencv2/imgproc.hpp>

#if defined(__AVX2__)
#include <immintrin.h>
#endif

#include "parallax/geometry/rounding.hpp"

namespace parallax::coop {

namespace {

using geometry::round_to_int;

/// Bilinear sample of a side × side uint8 patch at (x, y); false outside [0, side − 1]².
bool sample(const std::uint8_t* p, int side, double x, double y, double& v) {
  if (!(x >= 0.0 && y >= 0.0 && x <= side - 1 && y <= side - 1)) return false;
  const int x0 = std::min(static_cast<int>(x), side - 2), y0 = std::min(static_cast<int>(y), side - 2);
  const double ax = x - x0, ay = y - y0;
  const std::uint8_t* r0 = p + static_cast<std::ptrdiff_t>(y0) * side + x0;
  const std::uint8_t* r1 = r0 + side;
  v = (1 - ay) * ((1 - ax) * r0[0] + ax * r0[1]) + ay * ((1 - ax) * r1[0] + ax * r1[1]);
  return true;
}

int patch_side_of(const std::vector<std::uint8_t>& p) {
  const int s = static_cast<int>(std::lround(std::sqrt(static_cast<double>(p.size()))));
  return s * s == static_cast<int>(p.size()) ? s : 0;
}

/// Level l (0 full, 1 half, 2 quarter resolution) of f's patch seen from the box around the
/// feature in image 2: box offset (j − h, i − h) comes from the patch point origin + A⁻¹·offset.
struct LevelWarp {
  const std::uint8_t* patch = nullptr;
  int side = 0;  ///< patch side; < 3: no patch at this level
  Vec2 origin = Vec2::Zero();
  Mat2 Ainv = Mat2::Identity();
  LevelWarp(const KeyframeFeature& f, const Mat2& A, int level) {
    const std::vector<std::uint8_t>& p = level == 0 ? f.patch : level == 1 ? f.patch_half : f.patch_quarter;
    side = patch_side_of(p);
    if (side < 3) return;
    patch = p.data();
    const double scale = 1.0 / (1 << level);
    const Vec2 uv = scale * f.uv;
    const Vec2 c(round_to_int(uv.x()), round_to_int(uv.y()));
    origin = Vec2::Constant(side / 2) + (uv - c);
    Ainv = (A / scale).inverse();
  }
  /// The source point of box pixel (i, j) (h: the box half-size); count and warp use this
  /// one expression, so they agree on which points are inside.
  void source(int i, int j, int h, double& x, double& y) const {
    const double dx = j - h, dy = i - h;
    x = origin.x() + (Ainv(0, 0) * dx + Ainv(0, 1) * dy);
    y = origin.y() + (Ainv(1, 0) * dx + Ainv(1, 1) * dy);
  }
  /// The number of pixels of the box (2·h + 1)² whose source point is inside the patch.
  int count(int h) const {
    if (side < 3) return 0;
    const double last = side - 1;
    int n = 0;
    for (int i = 0; i <= 2 * h; ++i)
      for (int j = 0; j <= 2 * h; ++j) {
        double x, y;
        source(i, j, h, x, y);
        n += static_cast<int>((x >= 0.0) & (y >= 0.0) & (x <= last) & (y <= last));  // branch-free: vectorised
      }
    return n;
  }
  /// The warped patch over the box: value and validity (source inside the patch) per box
  /// pixel, row-major.
  void warp(int h, std::vector<double>& v, std::vector<char>& ok) const {
    const int n = 2 * h + 1;
    v.assign(static_cast<std::size_t>(n) * static_cast<std::size_t>(n), 0.0);
    ok.assign(v.size(), 0);
    if (side < 3) return;
    std::size_t k = 0;
#if defined(__AVX2__)
    // The source points first (the expression count uses), then four samples at a time: the
    // weights and interpolation in vectors, each pixel pair one 16-bit load (as align_lk's
    // sampler); points outside the patch read its first pixels and are masked.
    thread_local std::vector<double> xs, ys;
    xs.resize(v.size()), ys.resize(v.size());
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) {
        const auto q = static_cast<std::size_t>(i * n + j);
        source(i, j, h, xs[q], ys[q]);
      }
    const __m256d zero = _mm256_setzero_pd(), last = _mm256_set1_pd(side - 1), one = _mm256_set1_pd(1.0);
    const __m128i vside = _mm_set1_epi32(side), cap = _mm_set1_epi32(side - 2), byte = _mm_set1_epi32(0xff);
    for (; k + 4 <= v.size(); k += 4) {
      const __m256d X = _mm256_loadu_pd(xs.data() + k), Y = _mm256_loadu_pd(ys.data() + k);
      const __m256d in =
          _mm256_and_pd(_mm256_and_pd(_mm256_cmp_pd(X, zero, _CMP_GE_OQ), _mm256_cmp_pd(Y, zero, _CMP_GE_OQ)),
                        _mm256_and_pd(_mm256_cmp_pd(X, last, _CMP_LE_OQ), _mm256_cmp_pd(Y, last, _CMP_LE_OQ)));
      const int inside = _mm256_movemask_pd(in);
      if (inside == 0) continue;
      const __m256d Xc = _mm256_and_pd(X, in), Yc = _mm256_and_pd(Y, in);  // outside: (0, 0)
      const __m128i ix = _mm_min_epi32(_mm256_cvttpd_epi32(Xc), cap), iy = _mm_min_epi32(_mm256_cvttpd_epi32(Yc), cap);
      const __m256d ax = _mm256_sub_pd(Xc, _mm256_cvtepi32_pd(ix)), ay = _mm256_sub_pd(Yc, _mm256_cvtepi32_pd(iy));
      alignas(16) int at[4];
      _mm_store_si128(reinterpret_cast<__m128i*>(at), _mm_add_epi32(_mm_mullo_epi32(iy, vside), ix));
      std::uint16_t q0[4], q1[4];
      for (int l = 0; l < 4; ++l) {
        std::memcpy(&q0[l], patch + at[l], 2);
        std::memcpy(&q1[l], patch + at[l] + side, 2);
      }
      const __m128i w0 = _mm_setr_epi32(q0[0], q0[1], q0[2], q0[3]), w1 = _mm_setr_epi32(q1[0], q1[1], q1[2], q1[3]);
      const __m256d p00 = _mm256_cvtepi32_pd(_mm_and_si128(w0, byte)), p01 = _mm256_cvtepi32_pd(_mm_srli_epi32(w0, 8));
      const __m256d p10 = _mm256_cvtepi32_pd(_mm_and_si128(w1, byte)), p11 = _mm256_cvtepi32_pd(_mm_srli_epi32(w1, 8));
      const __m256d bx = _mm256_sub_pd(one, ax), by = _mm256_sub_pd(one, ay);
      const __m256d top = _mm256_add_pd(_mm256_mul_pd(bx, p00), _mm256_mul_pd(ax, p01));
      const __m256d bottom = _mm256_add_pd(_mm256_mul_pd(bx, p10), _mm256_mul_pd(ax, p11));
      _mm256_storeu_pd(v.data() + k,
                       _mm256_and_pd(_mm256_add_pd(_mm256_mul_pd(by, top), _mm256_mul_pd(ay, bottom)), in));
      for (int l = 0; l < 4; ++l) ok[k + static_cast<std::size_t>(l)] = static_cast<char>((inside >> l) & 1);
    }
#endif
    for (; k < v.size(); ++k) {
      const int i = static_cast<int>(k) / n, j = static_cast<int>(k) % n;
      double x, y;
      source(i, j, h, x, y);
      if (sample(patch, side, x, y, v[k])) ok[k] = 1;
    }
  }
};

bool map_usable(const Mat2& A) {
  if (!A.allFinite()) return false;
  const Eigen::JacobiSVD<Mat2> svd(A);
  return svd.singularValues()(1) > 1.0 / 8 && svd.singularValues()(0) < 8.0 && A.determinant() > 0;
}

/// The level warp_template chooses (see the header) and its warp; false if none covers.
bool warp_choose(const KeyframeFeature& f, const Mat2& A, int h, int min_pixels, double half_scale_below, int& level,
                 std::vector<double>& v, std::vector<char>& ok) {
  if (!map_usable(A)) return false;
  const double s = std::sqrt(std::abs(A.determinant()));
  const int preferred = s < 0.5 * half_scale_below ? 2 : s < half_scale_below ? 1 : 0;
  const std::array<LevelWarp, 3> levels{LevelWarp(f, A, 0), LevelWarp(f, A, 1), LevelWarp(f, A, 2)};
  level = preferred;
  const int np = levels[static_cast<std::size_t>(preferred)].count(h);
  // A preferred level covering the whole box is chosen whatever the others cover (then
  // np ≥ nm): they are counted only when it does not.
  if (np < (2 * h + 1) * (2 * h + 1)) {
    std::array<int, 3> n{};
    int most = 0;
    for (int l = 0; l < 3; ++l) {
      n[static_cast<std::size_t>(l)] = l == preferred ? np : levels[static_cast<std::size_t>(l)].count(h);
      if (n[static_cast<std::size_t>(l)] > n[static_cast<std::size_t>(most)]) most = l;
    }
    const int nm = n[static_cast<std::size_t>(most)];
    if (np < min_pixels || 3 * np < 2 * nm) level = most;
    if (n[static_cast<std::size_t>(level)] < min_pixels) return false;
  } else if (np < min_pixels) {
    return false;
  }
  levels[static_cast<std::size_t>(level)].warp(h, v, ok);
  return true;
}

}  // namespace

PatchPyramid::PatchPyramid(const cv::Mat& gray) : full(gray) {
  if (gray.empty()) return;
  cv::pyrDown(gray, half);
  cv::pyrDown(half, quarter);
}

void extract_feature_patches(const PatchPyramid& pyr, const Vec2& uv, int side, KeyframeFeature& f) {
  auto cut = [side](const cv::Mat& img, const Vec2& at, std::vector<std::uint8_t>& out) {
    out.clear();
    if (img.empty() || !at.allFinite()) return;
    const int h = side / 2, cx = round_to_int(at.x()), cy = round_to_int(at.y());
    if (cx - h < 0 || cy - h < 0 || cx + h >= img.cols || cy + h >= img.rows) return;
    out.resize(static_cast<std::size_t>(side) * static_cast<std::size_t>(side));
    for (int i = 0; i < side; ++i) {
      const std::uint8_t* row = img.ptr<std::uint8_t>(cy - h + i) + (cx - h);
      std::copy(row, row + side, out.begin() + static_cast<std::ptrdiff_t>(i) * side);
    }
  };
  cut(pyr.full, uv, f.patch);
  cut(pyr.half, 0.5 * uv, f.patch_half);
  cut(pyr.quarter, 0.25 * uv, f.patch_quarter);
}

bool warp_template(const KeyframeFeature& f, const Mat2& A, int window, int min_pixels, double half_scale_below,
                   WarpedTemplate& out) {
  out.valid = false;
  out.half = window / 2;
  out.stride = (window + 7) / 8 * 8;
  out.map = A;
  out.pixels = 0;
  thread_local std::vector<double> v;  // reused: no allocation per call
  thread_local std::vector<char> ok;
  if (!warp_choose(f, A, out.half, min_pixels, half_scale_below, out.level, v, ok)) return false;
  const int n = out.side();
  out.values.assign(static_cast<std::size_t>(n) * static_cast<std::size_t>(out.stride), 0);
  out.mask.assign(out.values.size(), 0);
  double s = 0, s2 = 0;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      const auto k = static_cast<std::size_t>(i * n + j);
      if (!ok[k]) continue;
      const auto t = static_cast<std::int16_t>(std::lround(v[k]));
      const auto o = static_cast<std::size_t>(i * out.stride + j);
      out.values[o] = t;
      out.mask[o] = 1;
      s += t;
      s2 += static_cast<double>(t) * t;
      ++out.pixels;
    }
  }
  out.sum = s;
  out.var = s2 - s * s / out.pixels;
  out.valid = out.var > out.pixels;  // a template that varies by less than ±1 grey level is flat
  return out.valid;
}

int ncc_border(int window) {
  const int h = window / 2, stride = (window + 7) / 8 * 8;
  return std::max(h + 1, stride - h);
}

double zncc_at(const WarpedTemplate& t, const cv::Mat& gray, int x, int y) {
  const int n = t.side();
  const int x0 = x - t.half, y0 = y - t.half;
  std::int32_t sti = 0, si = 0, si2 = 0;
  const std::int16_t* tv = t.values.data();
  const std::int16_t* tm = t.mask.data();
  int i = 0;
#if defined(__AVX2__)
  // Rows of stride 16 (the default window 15): each row's 16 pixels widened to 16 bits and
  // multiplied by pairs (_mm256_madd_epi16) into 32-bit sums, exact as the scalar loop below
  // (|T·I|, I² ≤ 255², sums of 16 such per row and lane).
  if (t.stride == 16) {
    __m256i a = _mm256_setzero_si256(), b = a, c = a;
    for (; i < n; ++i) {
      const std::uint8_t* row = gray.ptr<std::uint8_t>(y0 + i) + x0;
      const __m256i I = _mm256_cvtepu8_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(row)));
      const __m256i T = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(tv + static_cast<std::ptrdiff_t>(i) * 16));
      const __m256i W = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(tm + static_cast<std::ptrdiff_t>(i) * 16));
      a = _mm256_add_epi32(a, _mm256_madd_epi16(T, I));
      b = _mm256_add_epi32(b, _mm256_madd_epi16(W, I));
      c = _mm256_add_epi32(c, _mm256_madd_epi16(_mm256_mullo_epi16(W, I), I));
    }
    auto total = [](__m256i v) {
      const __m128i s = _mm_add_epi32(_mm256_castsi256_si128(v), _mm256_extracti128_si256(v, 1));
      const __m128i q = _mm_add_epi32(s, _mm_shuffle_epi32(s, 0x4e));
      return _mm_cvtsi128_si32(_mm_add_epi32(q, _mm_shuffle_epi32(q, 0xb1)));
    };
    sti = total(a), si = total(b), si2 = total(c);
  }
#endif
  for (; i < n; ++i) {
    const std::uint8_t* row = gray.ptr<std::uint8_t>(y0 + i) + x0;
    const std::int16_t* trow = tv + static_cast<std::ptrdiff_t>(i) * t.stride;
    const std::int16_t* mrow = tm + static_cast<std::ptrdiff_t>(i) * t.stride;
    std::int32_t a = 0, b = 0, c = 0;
    for (int j = 0; j < t.stride; ++j) {
      const std::int32_t I = row[j];
      a += static_cast<std::int32_t>(trow[j]) * I;
      const std::int32_t mi = mrow[j] * I;
      b += mi;
      c += mi * I;
    }
    sti += a, si += b, si2 += c;
  }
  const double np = t.pixels;
  const double var_i = si2 - static_cast<double>(si) * si / np;
  if (!(var_i > np)) return -1.0;  // flat window
  return (sti - t.sum * si / np) / std::sqrt(t.var * var_i);
}

cv::Mat lk_template(const KeyframeFeature& f, const Mat2& A, int side, int min_pixels, double half_scale_below) {
  thread_local std::vector<double> v;  // reused: no allocation per call
  thread_local std::vector<char> ok;
  int level = 0;
  const int h = side / 2 + 1;
  if (!warp_choose(f, A, h, min_pixels, half_scale_below, level, v, ok)) return {};
  const int n = 2 * h + 1;
  cv::Mat t(n, n, CV_64FC2);
  for (int i = 0; i < n; ++i) {
    auto* row = t.ptr<cv::Vec2d>(i);
    for (int j = 0; j < n; ++j) {
      const auto k = static_cast<std::size_t>(i * n + j);
      row[j] = cv::Vec2d(v[k], ok[k] ? 1.0 : 0.0);
    }
  }
  return t;
}

namespace {

/// align_lk's arrays over the template pixels taking part (reused by each thread from call to
/// call: no allocation once they have grown): value, coordinates relative to the centre, the
/// steepest-descent images (column p of a capacity × 6 column-major matrix: parameter p) and
/// the image sampled at the warped pixels.
struct LkBuffers {
  std::size_t capacity = 0;
  std::vector<double> t, tc, x, y, image, sd;  ///< tc: T − T̄
  void reserve(std::size_t n) {
    if (n <= capacity) return;
    capacity = n;
    for (std::vector<double>* v : {&t, &tc, &x, &y, &image}) v->resize(n);
    sd.resize(6 * n);
  }
};

LkBuffers& lk_buffers() {
  thread_local LkBuffers b;
  return b;
}

/// The bilinear sample of `data` (row stride `step`) at (u, v), u, v ≥ 0 and inside.
inline double bilinear(const std::uint8_t* data, std::ptrdiff_t step, double u, double v) {
  const int u0 = static_cast<int>(u), v0 = static_cast<int>(v);
  const double ax = u - u0, ay = v - v0;
  const std::uint8_t* r0 = data + static_cast<std::ptrdiff_t>(v0) * step + u0;
  const std::uint8_t* r1 = r0 + step;
  return (1 - ay) * ((1 - ax) * r0[0] + ax * r0[1]) + ay * ((1 - ax) * r1[0] + ax * r1[1]);
}

/// One pass over the m sampled values I (the mean subtracted in place): Σ (I − Ī)², into g
/// Σ sd_p·(I − Ī) for the six columns p of sd (column stride cap), and into c Σ (I − Ī)·tc.
double centre_and_project(double* I, std::size_t m, double mean, const double* sd, std::size_t cap, const double* tc,
                          Vec6& g, double& c) {
  std::size_t k = 0;
  double v = 0;
  c = 0;
  g.setZero();
#if defined(__AVX2__)
  // four interleaved partial sums each
  const __m256d vmean = _mm256_set1_pd(mean);
  __m256d vv = _mm256_setzero_pd(), vc = vv, a0 = vv, a1 = vv, a2 = vv, a3 = vv, a4 = vv, a5 = vv;
  for (; k + 4 <= m; k += 4) {
    const __m256d d = _mm256_sub_pd(_mm256_loadu_pd(I + k), vmean);
    _mm256_storeu_pd(I + k, d);
    vv = _mm256_fmadd_pd(d, d, vv);
    vc = _mm256_fmadd_pd(_mm256_loadu_pd(tc + k), d, vc);
    a0 = _mm256_fmadd_pd(_mm256_loadu_pd(sd + k), d, a0);
    a1 = _mm256_fmadd_pd(_mm256_loadu_pd(sd + cap + k), d, a1);
    a2 = _mm256_fmadd_pd(_mm256_loadu_pd(sd + 2 * cap + k), d, a2);
    a3 = _mm256_fmadd_pd(_mm256_loadu_pd(sd + 3 * cap + k), d, a3);
    a4 = _mm256_fmadd_pd(_mm256_loadu_pd(sd + 4 * cap + k), d, a4);
    a5 = _mm256_fmadd_pd(_mm256_loadu_pd(sd + 5 * cap + k), d, a5);
  }
  auto total = [](__m256d x) {
    alignas(32) double l[4];
    _mm256_store_pd(l, x);
    return (l[0] + l[1]) + (l[2] + l[3]);
  };
  v = total(vv);
  c = total(vc);
  g << total(a0), total(a1), total(a2), total(a3), total(a4), total(a5);
#endif
  for (; k < m; ++k) {
    const double d = I[k] - mean;
    I[k] = d;
    v += d * d;
    c += tc[k] * d;
    for (std::size_t p = 0; p < 6; ++p) g(static_cast<Eigen::Index>(p)) += sd[p * cap + k] * d;
  }
  return v;
}

}  // namespace

namespace detail {

bool sample_warped(const cv::Mat& gray, const Vec2& start, const Mat3& M, const double* x, const double* y,
                   std::size_t m, double extent, double* out, double& sum) {
  const double m00 = M(0, 0), m01 = M(0, 1), m02 = M(0, 2), m10 = M(1, 0), m11 = M(1, 1), m12 = M(1, 2);
  const double sx = start.x(), sy = start.y();
  const double xmax = gray.cols - 1, ymax = gray.rows - 1;
  const std::uint8_t* data = gray.data;
  const auto step = static_cast<std::ptrdiff_t>(gray.step[0]);
  // Every point lies in the square [−extent, extent]², so in the parallelogram its corners map
  // to: the per-point bounds check is only needed where a corner comes within a rounding margin
  // of the image's border (or the warp is not finite).
  bool inside = true;
  constexpr double kMargin = 1e-6;
  for (const double cx : {-extent, extent})
    for (const double cy : {-extent, extent}) {
      const double u = sx + (m00 * cx + m01 * cy + m02), v = sy + (m10 * cx + m11 * cy + m12);
      inside = inside && u >= kMargin && v >= kMargin && u < xmax - kMargin && v < ymax - kMargin;
    }
  if (!inside) {
    double s = 0;
    for (std::size_t k = 0; k < m; ++k) {
      const double u = sx + (m00 * x[k] + m01 * y[k] + m02), v = sy + (m10 * x[k] + m11 * y[k] + m12);
      if (!(u >= 0.0 && v >= 0.0 && u < xmax && v < ymax)) return false;
      out[k] = bilinear(data, step, u, v);
      s += out[k];
    }
    sum = s;
    return true;
  }
  std::size_t k = 0;
  double s = 0;
#if defined(__AVX2__)
  // Four points at a time: the warp, weights and interpolation in vectors; each pixel pair
  // (r0[0], r0[1]) and (r1[0], r1[1]) one 16-bit load (~4 % faster than 32-bit gathers here,
  // and reads only the four pixels). Offsets in 32 bits: images under 2 GB.
  {
    const __m256d vm00 = _mm256_set1_pd(m00), vm01 = _mm256_set1_pd(m01), vm02 = _mm256_set1_pd(m02);
    const __m256d vm10 = _mm256_set1_pd(m10), vm11 = _mm256_set1_pd(m11), vm12 = _mm256_set1_pd(m12);
    const __m256d vsx = _mm256_set1_pd(sx), vsy = _mm256_set1_pd(sy), one = _mm256_set1_pd(1.0);
    const __m128i vstep = _mm_set1_epi32(static_cast<int>(step)), byte = _mm_set1_epi32(0xff);
    __m256d acc = _mm256_setzero_pd();
    for (; k + 4 <= m; k += 4) {
      const __m256d X = _mm256_loadu_pd(x + k), Y = _mm256_loadu_pd(y + k);
      const __m256d U = _mm256_add_pd(vsx, _mm256_add_pd(_mm256_fmadd_pd(vm01, Y, _mm256_mul_pd(vm00, X)), vm02));
      const __m256d V = _mm256_add_pd(vsy, _mm256_add_pd(_mm256_fmadd_pd(vm11, Y, _mm256_mul_pd(vm10, X)), vm12));
      const __m128i iu = _mm256_cvttpd_epi32(U), iv = _mm256_cvttpd_epi32(V);
      const __m256d ax = _mm256_sub_pd(U, _mm256_cvtepi32_pd(iu)), ay = _mm256_sub_pd(V, _mm256_cvtepi32_pd(iv));
      const __m128i i0 = _mm_add_epi32(_mm_mullo_epi32(iv, vstep), iu);
      alignas(16) int at[4];
      _mm_store_si128(reinterpret_cast<__m128i*>(at), i0);
      std::uint16_t q0[4], q1[4];
      for (int l = 0; l < 4; ++l) {
        std::memcpy(&q0[l], data + at[l], 2);
        std::memcpy(&q1[l], data + at[l] + step, 2);
      }
      const __m128i w0 = _mm_setr_epi32(q0[0], q0[1], q0[2], q0[3]);  // little endian: r[0] the low byte
      const __m128i w1 = _mm_setr_epi32(q1[0], q1[1], q1[2], q1[3]);
      const __m256d p00 = _mm256_cvtepi32_pd(_mm_and_si128(w0, byte)), p01 = _mm256_cvtepi32_pd(_mm_srli_epi32(w0, 8));
      const __m256d p10 = _mm256_cvtepi32_pd(_mm_and_si128(w1, byte)), p11 = _mm256_cvtepi32_pd(_mm_srli_epi32(w1, 8));
      const __m256d bx = _mm256_sub_pd(one, ax), by = _mm256_sub_pd(one, ay);
      const __m256d top = _mm256_add_pd(_mm256_mul_pd(bx, p00), _mm256_mul_pd(ax, p01));
      const __m256d bottom = _mm256_add_pd(_mm256_mul_pd(bx, p10), _mm256_mul_pd(ax, p11));
      const __m256d val = _mm256_add_pd(_mm256_mul_pd(by, top), _mm256_mul_pd(ay, bottom));
      _mm256_storeu_pd(out + k, val);
      acc = _mm256_add_pd(acc, val);
    }
    alignas(32) double lanes[4];
    _mm256_store_pd(lanes, acc);
    s = (lanes[0] + lanes[1]) + (lanes[2] + lanes[3]);
  }
#endif
  for (; k < m; ++k) {
    out[k] = bilinear(data, step, sx + (m00 * x[k] + m01 * y[k] + m02), sy + (m10 * x[k] + m11 * y[k] + m12));
    s += out[k];
  }
  sum = s;
  return true;
}

}  // namespace detail

LkResult align_lk(const cv::Mat& templ, const cv::Mat& gray, const Vec2& start, const LkOptions& o) {
  LkResult r;
  r.uv = start;
  if (templ.empty() || templ.type() != CV_64FC2 || templ.rows != templ.cols || templ.rows < 5) return r;
  const int n = templ.rows, h = n / 2 - 1, side = 2 * h + 1;
  // Template pixels whose value and four neighbours are valid: values, gradients and
  // steepest-descent images (fixed: inverse compositional).
  LkBuffers& b = lk_buffers();
  b.reserve(static_cast<std::size_t>(side) * static_cast<std::size_t>(side));
  const std::size_t cap = b.capacity;
  double* sd = b.sd.data();
  std::size_t m = 0;
  double tmean = 0;
  for (int i = 0; i < side; ++i) {
    // (value, validity) pairs of template rows i, i + 1 and i + 2 (pixel (i, j) is at i + 1, j + 1)
    const double* up = templ.ptr<double>(i);
    const double* at = templ.ptr<double>(i + 1);
    const double* down = templ.ptr<double>(i + 2);
    for (int j = 0; j < side; ++j) {
      const int c = 2 * (j + 1);
      if (at[c + 1] == 0 || at[c + 3] == 0 || at[c - 1] == 0 || down[c + 1] == 0 || up[c + 1] == 0) continue;
      const double gx = 0.5 * (at[c + 2] - at[c - 2]);
      const double gy = 0.5 * (down[c] - up[c]);
      const double x = j - h, y = i - h;
      b.t[m] = at[c];
      b.x[m] = x;
      b.y[m] = y;
      tmean += at[c];
      // W(x; p) = [(1 + p0) x + p2 y + p4; p1 x + (1 + p3) y + p5]
      sd[m] = gx * x, sd[cap + m] = gy * x, sd[2 * cap + m] = gx * y, sd[3 * cap + m] = gy * y;
      sd[4 * cap + m] = gx, sd[5 * cap + m] = gy;
      ++m;
    }
  }
  if (m < 25) return r;
  const auto rows = static_cast<Eigen::Index>(m);
  const Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, 6>, 0, Eigen::OuterStride<>> S(
      sd, rows, 6, Eigen::OuterStride<>(static_cast<Eigen::Index>(cap)));
  const Eigen::Map<const Eigen::VectorXd> T(b.t.data(), rows);
  tmean /= static_cast<double>(m);
  const double tstd = std::sqrt((T.array() - tmean).square().sum() / static_cast<double>(m));
  Mat6 H = S.transpose().lazyProduct(S);
  for (int i = 0; i < 4; ++i) H(i, i) *= 1.0 + o.affine_damping;
  const Eigen::LDLT<Mat6> Hf(H);
  if (!(tstd > 1.0) || Hf.info() != Eigen::Success) return r;
  const Mat6 Hinv = Hf.solve(Mat6::Identity());  // H is fixed: one product per iteration instead of a solve
  // The gradient Σ sd·((I − Ī)·gain + T̄ − T) is gain·Σ sd·(I − Ī) + Σ sd·(T̄ − T), the
  // second sum fixed.
  const Vec6 gt = S.transpose() * (tmean - T.array()).matrix();
  for (std::size_t k = 0; k < m; ++k) b.tc[k] = b.t[k] - tmean;

  Mat3 M = Mat3::Identity();  // warp, template coords → image offsets from start
  Eigen::Map<Eigen::VectorXd> I(b.image.data(), rows);
  // Samples the image under M: false if it leaves the image or is flat, else its mean and
  // standard deviation, I − Ī in place of I, and Σ sd·(I − Ī).
  Vec6 gi;
  double ti = 0;  // Σ (I − Ī)·(T − T̄)
  auto sample_patch = [&](double& mean, double& stdev) {
    double sum = 0;
    if (!detail::sample_warped(gray, start, M, b.x.data(), b.y.data(), m, h, I.data(), sum)) return false;
    mean = sum / static_cast<double>(m);
    stdev = std::sqrt(centre_and_project(I.data(), m, mean, sd, cap, b.tc.data(), gi, ti) / static_cast<double>(m));
    return stdev > 1e-9;
  };
  // The early rejection (LkOptions::falling_iterations): the ZNCC of the sampled patch, the
  // objective the normalised Gauss–Newton steps descend, fell in that many consecutive
  // iterations while below the level a converged result needs to matter to the matcher.
  const double useless_ncc = 1.0 - (1.0 - o.min_ncc) / o.uniqueness_ratio;
  double last_ncc = -2.0;
  int falling = 0;
  for (r.iterations = 1; r.iterations <= o.max_iterations; ++r.iterations) {
    double imean, istd;
    if (!sample_patch(imean, istd)) return r;
    if (o.falling_iterations > 0) {
      const double c = ti / (static_cast<double>(m) * istd * tstd);
      falling = c < last_ncc ? falling + 1 : 0;
      last_ncc = c;
      if (falling >= o.falling_iterations && c < useless_ncc) return r;
    }
    const Vec6 g = (tstd / istd) * gi + gt;
    const Vec6 dp = Hinv * g;
    Mat3 D;
    D << 1 + dp(0), dp(2), dp(4), dp(1), 1 + dp(3), dp(5), 0, 0, 1;
    const Mat3 Mn = M * D.inverse();
    const double moved = (Mn.block<2, 1>(0, 2) - M.block<2, 1>(0, 2)).norm();
    M = Mn;
    if (!M.allFinite() || M.block<2, 1>(0, 2).norm() > o.max_shift_px) return r;
    if (moved < o.converge_px) {
      r.converged = true;
      break;
    }
  }
  if (!r.converged) return r;
  const Mat2 L = M.topLeftCorner<2, 2>();
  const Eigen::JacobiSVD<Mat2> svd(L);
  r.linear = L;
  r.uv = start + M.block<2, 1>(0, 2);
  if (!(svd.singularValues()(1) > 0.5 && svd.singularValues()(0) < 2.0)) {
    r.converged = false;
    return r;
  }
  double imean, istd;
  if (!sample_patch(imean, istd)) {
    r.converged = false;
    return r;
  }
  r.ncc = I.dot((T.array() - tmean).matrix()) / (static_cast<double>(m) * istd * tstd);
  return r;
}

}  // namespace parallax::coop
