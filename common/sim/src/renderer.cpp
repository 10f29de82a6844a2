#include "parallax/sim/renderer.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "parallax/base/errors.hpp"

namespace parallax::sim {

cv::Mat marker_texture(int id, int texels);  // texture.cpp

namespace {

constexpr std::uint16_t kNone = 0xFFFF;
constexpr int kMaxTextureSide = 2048;
constexpr int kMinTextureSide = 16;
constexpr int kMaxClipVertices = 32;
constexpr float kLevelScale[16] = {1.f,     0x1p-1f, 0x1p-2f,  0x1p-3f,  0x1p-4f,  0x1p-5f,  0x1p-6f,  0x1p-7f,
                                   0x1p-8f, 0x1p-9f, 0x1p-10f, 0x1p-11f, 0x1p-12f, 0x1p-13f, 0x1p-14f, 0x1p-15f};

int next_pow2(double v, int lo, int hi) {
  int p = lo;
  while (p < hi && p < v - 1e-6) p *= 2;
  return p;
}

struct Level {  ///< raw view of one pyramid level for the per-pixel loop
  const std::uint8_t* data;
  std::size_t step;
  int wmask, hmask;  ///< side − 1 (sides are powers of two)
};

struct Texture {
  std::vector<cv::Mat> levels;  ///< level k: 2^-k of level 0 (power-of-two sides)
  std::vector<Level> views;     ///< views[k] of levels[k]
  double texels_per_m_s = 0.0;  ///< level 0
  double texels_per_m_t = 0.0;
};

struct PolyData {
  std::vector<Vec3> vertices_w;
  Vec3 n_w, o_w, u_w, v_w;
  double d_w = 0.0;  ///< n_w · p_w = d_w on the plane
  Texture tex;
};

void build_levels(Texture& t, const cv::Mat& level0) {
  t.levels.clear();
  t.levels.push_back(level0);
  while (t.levels.back().cols > 4 && t.levels.back().rows > 4) {
    cv::Mat half;
    // INTER_AREA by exactly 2 = mean of 2×2 texels: texel i of level k+1 is centred where
    // texels 2i, 2i+1 of level k meet, so the texture does not shift between levels.
    cv::resize(t.levels.back(), half, cv::Size(t.levels.back().cols / 2, t.levels.back().rows / 2), 0, 0,
               cv::INTER_AREA);
    t.levels.push_back(half);
  }
  for (const cv::Mat& m : t.levels) t.views.push_back({m.data, m.step[0], m.cols - 1, m.rows - 1});
}

Texture make_texture(const Polygon& p) {
  // Extent of the polygon in texture coordinates (m) from the texture origin.
  double smax = 0.0, tmax = 0.0;
  for (const auto& v : p.vertices_w) {
    smax = std::max(smax, (v - p.tex_origin_w).dot(p.tex_u_w));
    tmax = std::max(tmax, (v - p.tex_origin_w).dot(p.tex_v_w));
  }
  const TextureSpec& spec = p.texture;
  Texture t;
  cv::Mat level0;
  switch (spec.kind) {
    case TextureKind::kProcedural: {
      const int w = next_pow2(smax / spec.metres_per_texel, kMinTextureSide, kMaxTextureSide);
      const int h = next_pow2(tmax / spec.metres_per_texel, kMinTextureSide, kMaxTextureSide);
      level0 = procedural_texture(spec.seed, w, h, spec.contrast);
      t.texels_per_m_s = t.texels_per_m_t = 1.0 / spec.metres_per_texel;
      break;
    }
    case TextureKind::kImageFile:
    case TextureKind::kImage: {
      cv::Mat img;
      if (spec.kind == TextureKind::kImageFile) {
        img = cv::imread(spec.image_path, cv::IMREAD_GRAYSCALE);
        if (img.empty())
          throw ConfigError(spec.image_path, "cannot read the texture image of polygon '" + p.name +
                                                 "' (missing file or unsupported format)");
      } else if (spec.image.type() == CV_8UC3) {
        cv::cvtColor(spec.image, img, cv::COLOR_BGR2GRAY);
      } else {
        img = spec.image;
      }
      // Resample to power-of-two sides keeping the physical size of the image.
      const int w = next_pow2(img.cols, 1, 4096), h = next_pow2(img.rows, 1, 4096);
      if (w != img.cols || h != img.rows)
        cv::resize(img, level0, cv::Size(w, h), 0, 0, w > img.cols ? cv::INTER_CUBIC : cv::INTER_AREA);
      else
        level0 = img.clone();
      t.texels_per_m_s = w / (img.cols * spec.metres_per_texel);
      t.texels_per_m_t = h / (img.rows * spec.metres_per_texel);
      break;
    }
    case TextureKind::kMarker: {
      const int n = next_pow2(smax / spec.metres_per_texel, kMinTextureSide, kMaxTextureSide);
      level0 = marker_texture(spec.marker_id, n);
      t.texels_per_m_s = n / smax;
      t.texels_per_m_t = n / tmax;
      break;
    }
  }
  build_levels(t, level0);
  return t;
}

/// Per-frame data of one visible polygon.
struct FramePoly {
  std::uint16_t index = 0;
  // Inverse depth 1/z = inv · (x, y, 1).
  double inv[3];
  // s = z · (su · r) + s0, t = z · (sv · r) + t0 (level-0 texel-centre index space).
  double su[3], sv[3], s0, t0;
  double k_mip;  ///< footprint² (texels², level 0) = r³ · k_mip, r = distance to the point
  int n_edges = 0;
  double edge[kMaxClipVertices][3];  ///< inside iff edge · (x, y, 1) ≥ −eps
  int u0, u1, v0, v1;                ///< pixel bounding box (inclusive), clamped to the image
  const Texture* tex = nullptr;
};

/// Sutherland–Hodgman against z ≥ near. Returns the number of output vertices.
int clip_near(const std::vector<Vec3>& in, double near, Vec3* out) {
  int m = 0;
  const std::size_t n = in.size();
  for (std::size_t i = 0; i < n && m < kMaxClipVertices - 1; ++i) {
    const Vec3& a = in[i];
    const Vec3& b = in[(i + 1) % n];
    const bool ain = a.z() >= near, bin = b.z() >= near;
    if (ain) out[m++] = a;
    if (ain != bin) {
      const double t = (near - a.z()) / (b.z() - a.z());
      out[m++] = a + t * (b - a);
    }
  }
  return m;
}

/// IEEE exponent of a positive float: floor(log2(x)).
inline int float_exponent(float x) {
  std::uint32_t bits;
  std::memcpy(&bits, &x, sizeof bits);
  return static_cast<int>((bits >> 23) & 0xFF) - 127;
}

/// Shade pixels [u0, u1) of row v, all showing polygon f: exact depth (double) and the
/// bilinear texture sample of the mip level matching the pixel's footprint.
void shade_run(const RayMap& rays, const FramePoly& f, bool mipmap, int v, int u0, int u1, std::uint8_t* g, float* dz) {
  const auto& K = rays.camera.intrinsics();
  const int W = K.width;
  const std::size_t row = static_cast<std::size_t>(v) * W;
  const double ifx = 1.0 / K.fx;
  const double y_row = (v - K.cy) / K.fy;
  const int n_levels = static_cast<int>(f.tex->levels.size());
  const float k_mip = static_cast<float>(f.k_mip);
  const float su0 = static_cast<float>(f.su[0]), su1 = static_cast<float>(f.su[1]), su2 = static_cast<float>(f.su[2]);
  const float sv0 = static_cast<float>(f.sv[0]), sv1 = static_cast<float>(f.sv[1]), sv2 = static_cast<float>(f.sv[2]);
  const float s0 = static_cast<float>(f.s0), t0 = static_cast<float>(f.t0);
  for (int u = u0; u < u1; ++u) {
    double x, y;
    if (rays.distorted) {
      x = rays.x[row + u], y = rays.y[row + u];
    } else {
      x = (u - K.cx) * ifx, y = y_row;
    }
    const double z = 1.0 / (f.inv[0] * x + f.inv[1] * y + f.inv[2]);
    dz[u] = static_cast<float>(z);
    const float zf = static_cast<float>(z), xf = static_cast<float>(x), yf = static_cast<float>(y);
    float s = zf * (su0 * xf + su1 * yf + su2) + s0;
    float t = zf * (sv0 * xf + sv1 * yf + sv2) + t0;
    int level = 0;
    if (mipmap) {
      const float r = zf * rays.normf[row + u];
      const float fp2 = r * r * r * k_mip;  // footprint² in level-0 texels²
      // level = round(log2(footprint)) = floor(log2(2·footprint²) / 2)
      if (fp2 > 0.5f) level = std::min(float_exponent(2.0f * fp2) / 2, n_levels - 1);
    }
    const Level& img = f.tex->views[static_cast<std::size_t>(level)];
    if (level > 0) {
      const float sc = kLevelScale[level];
      s = (s + 0.5f) * sc - 0.5f;
      t = (t + 0.5f) * sc - 0.5f;
    }
    const float fs = std::floor(s), ft = std::floor(t);
    const float ax = s - fs, ay = t - ft;
    const int x0 = static_cast<int>(fs) & img.wmask, y0 = static_cast<int>(ft) & img.hmask;
    const int x1 = (x0 + 1) & img.wmask, y1 = (y0 + 1) & img.hmask;
    const std::uint8_t* r0 = img.data + static_cast<std::size_t>(y0) * img.step;
    const std::uint8_t* r1 = img.data + static_cast<std::size_t>(y1) * img.step;
    const float top = r0[x0] + ax * (r0[x1] - r0[x0]);
    const float bot = r1[x0] + ax * (r1[x1] - r1[x0]);
    const float val = top + ay * (bot - top);
    g[u] = static_cast<std::uint8_t>(std::min(255.0f, std::max(0.0f, val + 0.5f)));
  }
}

}  // namespace

// ---------------------------------------------------------------------------------------------

RayMap::RayMap(const geometry::CameraIntrinsics& intrinsics)
    : camera(intrinsics), distorted(intrinsics.model != geometry::DistortionModel::kNone) {
  bool any = false;
  for (double k : intrinsics.distortion) any = any || k != 0.0;
  distorted = distorted && any;
  const int w = intrinsics.width, h = intrinsics.height;
  x.resize(static_cast<std::size_t>(w) * h);
  y.resize(x.size());
  norm.resize(x.size());
  normf.resize(x.size());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * w + u;
      Vec3 ray;
      if (camera.unproject(Vec2(u, v), ray)) {
        x[i] = ray.x();
        y[i] = ray.y();
        norm[i] = ray.norm();
        normf[i] = static_cast<float>(norm[i]);
      } else {
        x[i] = y[i] = norm[i] = nan;
        normf[i] = 0.0f;
      }
    }
  }
}

struct Renderer::Impl {
  std::vector<PolyData> polys;

  void setup(const RayMap& rays, const geometry::SE3& T_w_c, const RenderOptions& opt,
             std::vector<FramePoly>& out) const;
  void zbuffer(const RayMap& rays, const std::vector<FramePoly>& fp, std::vector<float>& zb,
               std::vector<std::uint16_t>& ids) const;
};

Renderer::Renderer(const World& world) : impl_(std::make_unique<Impl>()) {
  if (auto e = validate_world(world); !e.empty()) throw std::invalid_argument(e);
  const auto polygons = tessellate(world);
  if (polygons.size() >= kNone) throw std::invalid_argument("world: too many polygons (max 65534)");
  for (const auto& p : polygons) {
    if (auto e = p.validate(); !e.empty()) throw std::invalid_argument("world: " + e);
    PolyData d;
    d.vertices_w = p.vertices_w;
    Vec3 n = Vec3::Zero();
    for (std::size_t i = 0; i < p.vertices_w.size(); ++i)
      n += p.vertices_w[i].cross(p.vertices_w[(i + 1) % p.vertices_w.size()]);
    d.n_w = n.normalized();
    d.d_w = d.n_w.dot(p.vertices_w[0]);
    d.o_w = p.tex_origin_w;
    d.u_w = p.tex_u_w;
    d.v_w = p.tex_v_w;
    d.tex = make_texture(p);
    impl_->polys.push_back(std::move(d));
  }
}

Renderer::~Renderer() = default;
Renderer::Renderer(Renderer&&) noexcept = default;
Renderer& Renderer::operator=(Renderer&&) noexcept = default;

std::size_t Renderer::num_polygons() const {
  return impl_->polys.size();
}
const cv::Mat& Renderer::texture(std::size_t polygon) const {
  return impl_->polys.at(polygon).tex.levels[0];
}
Vec2 Renderer::metres_per_texel(std::size_t polygon) const {
  const auto& t = impl_->polys.at(polygon).tex;
  return {1.0 / t.texels_per_m_s, 1.0 / t.texels_per_m_t};
}

void Renderer::Impl::setup(const RayMap& rays, const geometry::SE3& T_w_c, const RenderOptions& opt,
                           std::vector<FramePoly>& out) const {
  const geometry::Camera& cam = rays.camera;
  const auto& K = cam.intrinsics();
  const int W = cam.width(), H = cam.height();
  const Mat3 R_cw = T_w_c.rotation().transpose();
  const Vec3 t_wc = T_w_c.translation();
  const Vec3 t_cw = -R_cw * t_wc;
  out.clear();
  std::vector<Vec3> vc;
  Vec3 clipped[kMaxClipVertices];
  for (std::size_t k = 0; k < polys.size(); ++k) {
    const PolyData& P = polys[k];
    vc.resize(P.vertices_w.size());
    for (std::size_t i = 0; i < vc.size(); ++i) vc[i] = R_cw * P.vertices_w[i] + t_cw;
    const int m = clip_near(vc, opt.near, clipped);
    if (m < 3) continue;
    const Vec3 n_c = R_cw * P.n_w;
    const double d_c = P.d_w - P.n_w.dot(t_wc);
    if (std::abs(d_c) < 1e-9) continue;  // camera in the plane: seen edge-on
    FramePoly f;
    f.index = static_cast<std::uint16_t>(k);
    f.tex = &P.tex;
    for (int i = 0; i < 3; ++i) f.inv[i] = n_c[i] / d_c;
    const Vec3 su = R_cw * P.u_w * P.tex.texels_per_m_s, sv = R_cw * P.v_w * P.tex.texels_per_m_t;
    for (int i = 0; i < 3; ++i) f.su[i] = su[i], f.sv[i] = sv[i];
    f.s0 = (t_wc - P.o_w).dot(P.u_w) * P.tex.texels_per_m_s - 0.5;
    f.t0 = (t_wc - P.o_w).dot(P.v_w) * P.tex.texels_per_m_t - 0.5;
    // Footprint of a pixel at distance r on a plane at distance |d| seen at incidence cos = |d|/r:
    // r/f across and r/(f cos) along the slope; geometric mean² = r³ / (f² |d|), in texels².
    const double f_px = std::sqrt(K.fx * K.fy);
    f.k_mip = P.tex.texels_per_m_s * P.tex.texels_per_m_t / (f_px * f_px * std::abs(d_c));
    // Edge planes through the camera centre, oriented toward the polygon's interior.
    Vec3 centroid = Vec3::Zero();
    for (int i = 0; i < m; ++i) centroid += clipped[i];
    centroid /= m;
    f.n_edges = 0;
    for (int i = 0; i < m; ++i) {
      Vec3 e = clipped[i].cross(clipped[(i + 1) % m]);
      const double en = e.norm();
      if (en < 1e-15) continue;  // duplicate vertex
      e /= en;
      if (e.dot(centroid) < 0) e = -e;
      for (int j = 0; j < 3; ++j) f.edge[f.n_edges][j] = e[j];
      ++f.n_edges;
    }
    if (f.n_edges < 3) continue;
    // Pixel bounding box.
    double umin = 1e300, umax = -1e300, vmin = 1e300, vmax = -1e300;
    bool full = false;
    if (!rays.distorted) {
      for (int i = 0; i < m; ++i) {
        const double u = K.fx * clipped[i].x() / clipped[i].z() + K.cx;
        const double v = K.fy * clipped[i].y() / clipped[i].z() + K.cy;
        umin = std::min(umin, u), umax = std::max(umax, u), vmin = std::min(vmin, v), vmax = std::max(vmax, v);
      }
    } else {
      // Edges curve under distortion: sample them densely and pad.
      constexpr int kSamples = 32;
      for (int i = 0; i < m && !full; ++i) {
        for (int s = 0; s < kSamples; ++s) {
          const Vec3 p = clipped[i] + (clipped[(i + 1) % m] - clipped[i]) * (static_cast<double>(s) / kSamples);
          Vec2 uv;
          if (!cam.project(p, uv)) {
            full = true;
            break;
          }
          umin = std::min(umin, uv.x()), umax = std::max(umax, uv.x());
          vmin = std::min(vmin, uv.y()), vmax = std::max(vmax, uv.y());
        }
      }
      umin -= 2, vmin -= 2, umax += 2, vmax += 2;
    }
    if (full) {
      f.u0 = 0, f.v0 = 0, f.u1 = W - 1, f.v1 = H - 1;
    } else {
      if (umax < -0.5 || vmax < -0.5 || umin > W - 0.5 || vmin > H - 0.5) continue;
      // Clamp in double before converting (projections near the near plane are huge).
      f.u0 = static_cast<int>(std::clamp(std::floor(umin), 0.0, W - 1.0));
      f.v0 = static_cast<int>(std::clamp(std::floor(vmin), 0.0, H - 1.0));
      f.u1 = static_cast<int>(std::clamp(std::ceil(umax), 0.0, W - 1.0));
      f.v1 = static_cast<int>(std::clamp(std::ceil(vmax), 0.0, H - 1.0));
    }
    out.push_back(f);
  }
}

void Renderer::Impl::zbuffer(const RayMap& rays, const std::vector<FramePoly>& fps, std::vector<float>& zb,
                             std::vector<std::uint16_t>& ids) const {
  const auto& K = rays.camera.intrinsics();
  const int W = K.width, H = K.height;
  zb.assign(static_cast<std::size_t>(W) * H, 0.0f);
  ids.assign(zb.size(), kNone);
  constexpr double kEps = 1e-9;  // edge tolerance (normalised units): no cracks on shared edges
  for (const FramePoly& f : fps) {
    if (!rays.distorted) {
      const double ifx = 1.0 / K.fx, ify = 1.0 / K.fy;
      for (int v = f.v0; v <= f.v1; ++v) {
        const double y = (v - K.cy) * ify;
        // Each edge: e·r = A u + B ≥ −eps with r = ((u − cx)/fx, y, 1).
        double lo = f.u0, hi = f.u1;
        for (int k = 0; k < f.n_edges; ++k) {
          const double A = f.edge[k][0] * ifx;
          const double B = f.edge[k][1] * y + f.edge[k][2] - f.edge[k][0] * K.cx * ifx + kEps;
          if (A > 1e-15) {
            lo = std::max(lo, -B / A);
          } else if (A < -1e-15) {
            hi = std::min(hi, -B / A);
          } else if (B < 0) {
            hi = lo - 1;
          }
        }
        if (hi < lo) continue;
        const int ua = std::max(f.u0, static_cast<int>(std::ceil(lo)));
        const int ub = std::min(f.u1, static_cast<int>(std::floor(hi)));
        // 1/z = α u + β along the row.
        const double alpha = f.inv[0] * ifx;
        const double beta = f.inv[1] * y + f.inv[2] - f.inv[0] * K.cx * ifx;
        float* zr = zb.data() + static_cast<std::size_t>(v) * W;
        std::uint16_t* ir = ids.data() + static_cast<std::size_t>(v) * W;
        for (int u = ua; u <= ub; ++u) {
          const float inv = static_cast<float>(alpha * u + beta);
          if (inv > zr[u]) {
            zr[u] = inv;
            ir[u] = f.index;
          }
        }
      }
    } else {
      for (int v = f.v0; v <= f.v1; ++v) {
        const std::size_t row = static_cast<std::size_t>(v) * W;
        for (int u = f.u0; u <= f.u1; ++u) {
          const double x = rays.x[row + u], y = rays.y[row + u];
          bool in = !std::isnan(x);  // NaN: the pixel has no ray
          for (int k = 0; k < f.n_edges && in; ++k) in = f.edge[k][0] * x + f.edge[k][1] * y + f.edge[k][2] >= -kEps;
          if (!in) continue;
          const float inv = static_cast<float>(f.inv[0] * x + f.inv[1] * y + f.inv[2]);
          if (inv > zb[row + u]) {
            zb[row + u] = inv;
            ids[row + u] = f.index;
          }
        }
      }
    }
  }
}

void Renderer::render(const RayMap& rays, const geometry::SE3& T_w_c, RenderOutput& out,
                      const RenderOptions& options) const {
  const auto& K = rays.camera.intrinsics();
  const int W = K.width, H = K.height;
  thread_local std::vector<FramePoly> fps;
  thread_local std::vector<float> zb;
  thread_local std::vector<std::uint16_t> ids;
  impl_->setup(rays, T_w_c, options, fps);
  impl_->zbuffer(rays, fps, zb, ids);
  // Map polygon index → its FramePoly.
  thread_local std::vector<const FramePoly*> by_index;
  by_index.assign(impl_->polys.size(), nullptr);
  for (const auto& f : fps) by_index[f.index] = &f;

  out.gray.create(H, W, CV_8UC1);
  out.depth.create(H, W, CV_32FC1);
  out.T_w_c = T_w_c;
  for (int v = 0; v < H; ++v) {
    std::uint8_t* g = out.gray.ptr<std::uint8_t>(v);
    float* dz = out.depth.ptr<float>(v);
    const std::uint16_t* ir = ids.data() + static_cast<std::size_t>(v) * W;
    int u = 0;
    while (u < W) {
      const std::uint16_t id = ir[u];
      int e = u + 1;
      while (e < W && ir[e] == id) ++e;
      if (id == kNone) {
        std::fill(g + u, g + e, std::uint8_t{0});
        std::fill(dz + u, dz + e, 0.0f);
      } else {
        shade_run(rays, *by_index[id], options.mipmap, v, u, e, g, dz);
      }
      u = e;
    }
  }
}

RenderOutput Renderer::render(const RayMap& rays, const geometry::SE3& T_w_c, const RenderOptions& options) const {
  RenderOutput out;
  render(rays, T_w_c, out, options);
  return out;
}

cv::Mat Renderer::polygon_ids(const RayMap& rays, const geometry::SE3& T_w_c, const RenderOptions& options) const {
  std::vector<FramePoly> fps;
  std::vector<float> zb;
  std::vector<std::uint16_t> ids;
  impl_->setup(rays, T_w_c, options, fps);
  impl_->zbuffer(rays, fps, zb, ids);
  const auto& K = rays.camera.intrinsics();
  cv::Mat out(K.height, K.width, CV_16UC1);
  std::copy(ids.begin(), ids.end(), out.ptr<std::uint16_t>(0));
  return out;
}

void apply_image_noise(cv::Mat& gray, const ImageNoise& noise, std::uint64_t seed) {
  if (noise.blur_sigma > 0.0)
    cv::GaussianBlur(gray, gray, cv::Size(0, 0), noise.blur_sigma, noise.blur_sigma, cv::BORDER_REFLECT);
  if (noise.gaussian_sigma > 0.0) {
    cv::RNG rng(seed == 0 ? 0x5EEDULL : seed);
    cv::Mat n(gray.size(), CV_32FC1);
    rng.fill(n, cv::RNG::NORMAL, 0.0, noise.gaussian_sigma);
    cv::Mat f;
    gray.convertTo(f, CV_32FC1);
    f += n;
    f.convertTo(gray, CV_8UC1);  // rounds and saturates
  }
}

}  // namespace parallax::sim
