#include "parallax/vision/patch.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include <opencv2/imgproc.hpp>

#if defined(__AVX2__)
#include <immintrin.h>
#endif

namespace parallax::vision {

bool extract_patch(const cv::Mat& gray, const Vec2& uv, int size, cv::Mat& patch) {
  if (gray.empty() || gray.type() != CV_8UC1 || size < 1 || size % 2 == 0 || !uv.allFinite()) return false;
  const int h = size / 2;
  const int u = static_cast<int>(std::lround(uv.x())), v = static_cast<int>(std::lround(uv.y()));
  if (u - h < 0 || v - h < 0 || u + h >= gray.cols || v + h >= gray.rows) return false;
  gray(cv::Rect(u - h, v - h, size, size)).copyTo(patch);
  return true;
}

bool warp_patch(const cv::Mat& source, const Mat2& A, int size, cv::Mat& out) {
  if (source.empty() || source.type() != CV_8UC1 || !A.allFinite() || size < 1 || size % 2 == 0) return false;
  const int h = size / 2;
  const double cu = (source.cols - 1) / 2.0, cv_ = (source.rows - 1) / 2.0;
  // extreme corners of the sampled region must stay inside (with the bilinear neighbour)
  for (int sx : {-h, h}) {
    for (int sy : {-h, h}) {
      const Vec2 p = A * Vec2(sx, sy) + Vec2(cu, cv_);
      if (p.x() < 0 || p.y() < 0 || p.x() > source.cols - 1.001 || p.y() > source.rows - 1.001) return false;
    }
  }
  out.create(size, size, CV_8UC1);
  for (int i = 0; i < size; ++i) {
    for (int j = 0; j < size; ++j) {
      const Vec2 p = A * Vec2(j - h, i - h) + Vec2(cu, cv_);
      const int x0 = static_cast<int>(std::floor(p.x())), y0 = static_cast<int>(std::floor(p.y()));
      const double fx = p.x() - x0, fy = p.y() - y0;
      const int x1 = std::min(x0 + 1, source.cols - 1), y1 = std::min(y0 + 1, source.rows - 1);
      const double val = (1 - fy) * ((1 - fx) * source.at<uchar>(y0, x0) + fx * source.at<uchar>(y0, x1)) +
                         fy * ((1 - fx) * source.at<uchar>(y1, x0) + fx * source.at<uchar>(y1, x1));
      out.at<uchar>(i, j) = cv::saturate_cast<uchar>(val);
    }
  }
  return true;
}

double ncc(const cv::Mat& a, const cv::Mat& b) {
  if (a.empty() || a.size() != b.size() || a.type() != CV_8UC1 || b.type() != CV_8UC1) return -1.0;
  const int n = a.rows * a.cols;
  double sa = 0, sb = 0;
  for (int i = 0; i < a.rows; ++i) {
    for (int j = 0; j < a.cols; ++j) {
      sa += a.at<uchar>(i, j);
      sb += b.at<uchar>(i, j);
    }
  }
  const double ma = sa / n, mb = sb / n;
  double sab = 0, saa = 0, sbb = 0;
  for (int i = 0; i < a.rows; ++i) {
    for (int j = 0; j < a.cols; ++j) {
      const double da = a.at<uchar>(i, j) - ma, db = b.at<uchar>(i, j) - mb;
      sab += da * db;
      saa += da * da;
      sbb += db * db;
    }
  }
  if (saa < 1e-9 || sbb < 1e-9) return -1.0;
  return sab / std::sqrt(saa * sbb);
}

namespace {

/// Zero-mean NCC (TM_CCOEFF_NORMED) of a template against the windows of one image region,
/// from exact sums: with N = size², score = (N ΣTI − ΣT ΣI) / sqrt((N ΣT² − (ΣT)²)(N ΣI² − (ΣI)²)).
/// ΣI and ΣI² come from integral images of the region; ΣTI per window in int16 × int16 → int32
/// lanes for patches up to 16×16, else in double (every partial sum an integer below 2⁵³):
/// either way exact, so the order of summation does not matter. The scores are
/// therefore exact up to the final division, and evaluated only where asked (inside the
/// innovation ellipse, which is ~π/4 of its box), where OpenCV's matchTemplate pays an FFT over
/// the whole box per call.
class RegionNcc {
 public:
  /// Region of `gray` with top-left (x0, y0), w × h pixels (inside the image); window (i, j) has
  /// its top-left at region pixel (j, i).
  RegionNcc(const cv::Mat& gray, int x0, int y0, int w, int h, const cv::Mat& templ)
      : size_(templ.rows), w_(w), n_(static_cast<std::int64_t>(templ.rows) * templ.rows), small_(templ.rows <= kLanes) {
    const auto area = static_cast<std::size_t>(w) * h;
    if (small_) {
      // rows padded by kLanes so a window row can be read as kLanes values (the template's
      // padding lanes are 0)
      img16_.assign(static_cast<std::size_t>(w + kLanes) * h, 0);
      t16_.assign(static_cast<std::size_t>(kLanes) * size_, 0);
    } else {
      imgd_.resize(area);
      td_.resize(static_cast<std::size_t>(n_));
    }
    sum_.assign(static_cast<std::size_t>(w + 1) * (h + 1), 0);
    sq_.assign(sum_.size(), 0);
    for (int r = 0; r < h; ++r) {
      const uchar* row = gray.ptr<uchar>(y0 + r) + x0;
      std::int64_t rs = 0, rq = 0;
      for (int c = 0; c < w; ++c) {
        const std::int64_t v = row[c];
        if (small_) {
          img16_[r * (w + kLanes) + c] = static_cast<std::int16_t>(v);
        } else {
          imgd_[r * w + c] = static_cast<double>(v);
        }
        rs += v;
        rq += v * v;
        sum_[(r + 1) * (w + 1) + c + 1] = sum_[r * (w + 1) + c + 1] + rs;
        sq_[(r + 1) * (w + 1) + c + 1] = sq_[r * (w + 1) + c + 1] + rq;
      }
    }
    std::int64_t st = 0, stt = 0;
    for (int i = 0; i < size_; ++i) {
      const uchar* row = templ.ptr<uchar>(i);
      for (int j = 0; j < size_; ++j) {
        if (small_) {
          t16_[i * kLanes + j] = row[j];
        } else {
          td_[i * size_ + j] = row[j];
        }
        st += row[j];
        stt += row[j] * row[j];
      }
    }
    st_ = st;
    den_t_ = static_cast<double>(n_ * stt - st * st);
  }

  /// NCC of window (i, j); −1 if the window or the template is flat.
  double at(int i, int j) const {
    if (small_) return score(i, j, dot_lanes(img16_.data() + i * (w_ + kLanes) + j, w_ + kLanes));
    return score(i, j, dot(imgd_.data() + i * w_ + j, w_, td_.data(), size_));
  }

  /// at(i, j + q) for q in [0, len) into out.
  void run(int i, int j, int len, double* out) const {
    if (small_) {
      const std::int16_t* img = img16_.data() + i * (w_ + kLanes) + j;
      for (int q = 0; q < len; ++q) out[q] = score(i, j + q, dot_lanes(img + q, w_ + kLanes));
    } else {
      accd_.assign(static_cast<std::size_t>(len), 0.0);
      accumulate(imgd_.data() + i * w_ + j, w_, td_.data(), size_, len, accd_.data());
      for (int q = 0; q < len; ++q) out[q] = score(i, j + q, accd_[q]);
    }
  }

 private:
  static constexpr int kLanes = 16;  ///< largest patch of the int16 path

  /// ΣTI of one window, int16 pixels, template rows zero-padded to kLanes (exact: each int32
  /// lane sums ≤ 2·16 products of ≤ 255²). With AVX2 one pmaddwd per template row.
  std::int32_t dot_lanes(const std::int16_t* img, int stride) const {
#if defined(__AVX2__)
    __m256i acc = _mm256_setzero_si256();
    for (int a = 0; a < size_; ++a) {
      const __m256i p = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(img + a * stride));
      const __m256i t = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(t16_.data() + a * kLanes));
      acc = _mm256_add_epi32(acc, _mm256_madd_epi16(p, t));
    }
    __m128i h = _mm_add_epi32(_mm256_castsi256_si128(acc), _mm256_extracti128_si256(acc, 1));
    h = _mm_add_epi32(h, _mm_shuffle_epi32(h, 0x4E));
    h = _mm_add_epi32(h, _mm_shuffle_epi32(h, 0xB1));
    return _mm_cvtsi128_si32(h);
#else
    std::int32_t sum = 0;
    for (int a = 0; a < size_; ++a) {
      const std::int16_t* p = img + a * stride;
      const std::int16_t* t = t16_.data() + a * kLanes;
      for (int k = 0; k < kLanes; ++k) sum += static_cast<std::int32_t>(t[k]) * p[k];
    }
    return sum;
#endif
  }

  template <typename T>
  static T dot(const T* img, int w, const T* t, int size) {
    T sti = 0;
    for (int a = 0; a < size; ++a) {
      for (int b = 0; b < size; ++b) sti += t[a * size + b] * img[a * w + b];
    }
    return sti;
  }
  /// acc[q] += Σ_ab t(a, b) img(a, b + q), q < len (restrict parameters: no aliasing checks).
  template <typename T>
  static void accumulate(const T* __restrict img, int w, const T* __restrict t, int size, int len, T* __restrict acc) {
    for (int a = 0; a < size; ++a) {
      for (int b = 0; b < size; ++b) {
        const T tb = t[a * size + b];
        const T* __restrict p = img + a * w + b;
        for (int q = 0; q < len; ++q) acc[q] += tb * p[q];
      }
    }
  }

  double score(int i, int j, double sti_d) const {
    const int W = w_ + 1;
    auto box = [&](const std::vector<std::int64_t>& I) {
      return I[(i + size_) * W + j + size_] - I[i * W + j + size_] - I[(i + size_) * W + j] + I[i * W + j];
    };
    const std::int64_t si = box(sum_), sii = box(sq_);
    const auto sti = static_cast<std::int64_t>(sti_d);
    const double den_i = static_cast<double>(n_ * sii - si * si);
    if (!(den_t_ > 0) || !(den_i > 0)) return -1.0;
    return static_cast<double>(n_ * sti - st_ * si) / std::sqrt(den_t_ * den_i);
  }

  int size_, w_;
  std::int64_t n_;
  bool small_;  ///< patch ≤ kLanes: int16 path, else double
  std::int64_t st_ = 0;
  double den_t_ = 0;
  std::vector<std::int16_t> img16_, t16_;
  std::vector<double> imgd_, td_;
  std::vector<std::int64_t> sum_, sq_;  ///< integral images, (w+1)×(h+1)
  mutable std::vector<double> accd_;
};

}  // namespace

SearchResult search_ellipse(const cv::Mat& gray, const cv::Mat& templ, const Vec2& centre, const Mat2& S, double chi2,
                            double min_score, int max_half_extent) {
  SearchResult res;
  if (gray.empty() || gray.type() != CV_8UC1 || templ.empty() || templ.type() != CV_8UC1 || templ.rows != templ.cols ||
      templ.rows % 2 == 0 || !centre.allFinite() || !S.allFinite() || !(S.determinant() > 0) || !(chi2 > 0)) {
    return res;
  }
  const int size = templ.rows, h = size / 2;
  const double hu = std::min<double>(max_half_extent, std::sqrt(chi2 * S(0, 0)));
  const double hv = std::min<double>(max_half_extent, std::sqrt(chi2 * S(1, 1)));
  const int u0 = std::max(h, static_cast<int>(std::ceil(centre.x() - hu)));
  const int u1 = std::min(gray.cols - 1 - h, static_cast<int>(std::floor(centre.x() + hu)));
  const int v0 = std::max(h, static_cast<int>(std::ceil(centre.y() - hv)));
  const int v1 = std::min(gray.rows - 1 - h, static_cast<int>(std::floor(centre.y() + hv)));
  if (u1 < u0 || v1 < v0) return res;
  const int rows = v1 - v0 + 1, cols = u1 - u0 + 1;
  // region: every window of the box; score(i, j) is pixel (u0 + j, v0 + i)
  const RegionNcc ncc(gray, u0 - h, v0 - h, cols + size - 1, rows + size - 1, templ);
  auto score = [&](int i, int j) { return ncc.at(i, j); };
  const Mat2 S_inv = S.inverse();
  double best = -2.0;
  int bi = -1, bj = -1;
  std::vector<double> row_scores(cols);
  for (int i = 0; i < rows; ++i) {
    const double dv = v0 + i - centre.y();
    // the ellipse cuts each pixel row in one run of columns [ja, jb]
    int ja = -1, jb = -2;
    for (int j = 0; j < cols; ++j) {
      const double du = u0 + j - centre.x();
      const double m2 = du * du * S_inv(0, 0) + 2 * du * dv * S_inv(0, 1) + dv * dv * S_inv(1, 1);
      if (m2 > chi2) continue;
      if (ja < 0) ja = j;
      jb = j;
    }
    if (ja < 0) continue;
    res.candidates += jb - ja + 1;
    ncc.run(i, ja, jb - ja + 1, row_scores.data());
    for (int j = ja; j <= jb; ++j) {
      const double s = row_scores[j - ja];
      if (std::isfinite(s) && s > best) {
        best = s;
        bi = i;
        bj = j;
      }
    }
  }
  if (bi < 0) return res;
  res.score = best;
  res.uv = Vec2(u0 + bj, v0 + bi);
  // sub-pixel: 1-D parabola through the neighbours along each axis (neighbours inside the
  // ellipse's bounding box, whether or not inside the ellipse)
  auto refine = [](double l, double c, double r) {
    const double den = l - 2 * c + r;
    if (!(std::abs(den) > 1e-12)) return 0.0;
    const double d = 0.5 * (l - r) / den;
    return std::clamp(d, -0.5, 0.5);
  };
  if (bj > 0 && bj + 1 < cols) res.uv.x() += refine(score(bi, bj - 1), best, score(bi, bj + 1));
  if (bi > 0 && bi + 1 < rows) res.uv.y() += refine(score(bi - 1, bj), best, score(bi + 1, bj));
  res.found = best >= min_score;
  return res;
}

}  // namespace parallax::vision
