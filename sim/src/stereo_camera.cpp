// The stereo camera pair: per-column ray casting (SceneCaster), procedural texture, pixel noise.
#include "vcm/sim/stereo_camera.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>

#include "vcm/core/validate.hpp"

namespace vcm::sim {
namespace {

// The messages are "Type.field must be ...", not check::Fields' "Type.field: ...".
using check::require;

inline uint32_t hash2(int32_t x, int32_t y, uint32_t seed) {
  uint32_t h = static_cast<uint32_t>(x) * 0x8da6b343u ^ static_cast<uint32_t>(y) * 0xd8163841u ^
               seed * 0xcb1ab31fu;
  h ^= h >> 13;
  h *= 0x85ebca6bu;
  h ^= h >> 16;
  h *= 0xc2b2ae35u;
  h ^= h >> 15;
  return h;
}

/// Value noise in [0, 1) on the unit lattice, smoothstep-interpolated (C1), remembering the
/// corner values of the last cell: neighbouring pixels mostly fall in the same cell of the coarser
/// octaves, and the result is the same bit for bit.
class ValueNoise {
 public:
  double operator()(double x, double y, uint32_t seed) {
    const double fx = std::floor(x), fy = std::floor(y);
    const int32_t ix = static_cast<int32_t>(fx), iy = static_cast<int32_t>(fy);
    if (!valid_ || ix != ix_ || iy != iy_ || seed != seed_) {
      constexpr double k = 1.0 / 4294967296.0;
      a_ = hash2(ix, iy, seed) * k;
      b_ = hash2(ix + 1, iy, seed) * k;
      c_ = hash2(ix, iy + 1, seed) * k;
      d_ = hash2(ix + 1, iy + 1, seed) * k;
      ix_ = ix;
      iy_ = iy;
      seed_ = seed;
      valid_ = true;
    }
    double tx = x - fx, ty = y - fy;
    tx = tx * tx * (3.0 - 2.0 * tx);
    ty = ty * ty * (3.0 - 2.0 * ty);
    return (a_ + (b_ - a_) * tx) + ((c_ + (d_ - c_) * tx) - (a_ + (b_ - a_) * tx)) * ty;
  }

 private:
  bool valid_ = false;
  int32_t ix_ = 0, iy_ = 0;
  uint32_t seed_ = 0;
  double a_ = 0.0, b_ = 0.0, c_ = 0.0, d_ = 0.0;
};

/// Band-limited texture: octaves of wavelength 2 m / 2^k (k = 0..6), each faded out once it is
/// shorter than about four pixel footprints (so the two views do not alias differently).
/// Zero-mean, grey levels. Used for the obstacles' sides; the ground has its own vectorised
/// version (ground_texture).
class Texture {
 public:
  double operator()(double x, double y, double footprint, uint32_t seed) {
    ValueNoise* cache = octaves_;
    double v = 0.0;
    double lambda = 2.0, inv_lambda = 0.5;  // powers of two: x * inv_lambda == x / lambda exactly
    const double inv_2foot = 1.0 / (2.0 * footprint);
    for (int k = 0; k < 7; ++k, lambda *= 0.5, inv_lambda *= 2.0) {
      const double w = std::clamp(lambda * inv_2foot - 1.0, 0.0, 1.0);
      if (w <= 0.0) break;  // shorter octaves fade out too
      v += w *
           (cache[k](x * inv_lambda, y * inv_lambda, seed + 977u * static_cast<uint32_t>(k)) - 0.5);
    }
    return 70.0 * v;
  }

 private:
  ValueNoise octaves_[7];  ///< the last cell of each octave
};

// The ground's texture for the n points of a column at once, in single precision and without
// branches so that the compiler vectorises it (8 lanes with AVX2): the same value noise and
// octaves as Texture (seed 17), on coordinates relative to the camera (dx, dy: east and north of
// the optical centre o [m], |d| < 2^16 m), so that single precision resolves the finest octave's
// lattice. Differs from Texture by rounding only (below 0.01 grey levels).
// Not under ThreadSanitizer: g++ instruments the clones' ifunc resolver (__tsan_func_entry),
// which the loader runs before the TSan runtime is set up, and the program dies at load.
#if defined(__GNUC__) && defined(__x86_64__) && !defined(__clang__) && !defined(__SANITIZE_THREAD__)
__attribute__((target_clones("avx512f", "avx2", "default")))
#endif
void ground_texture(const Vec2& o, const float* __restrict dx, const float* __restrict dy,
                    const float* __restrict inv_2foot, int n, float* __restrict out) {
  for (int j = 0; j < n; ++j) out[j] = 0.0f;
  // floor for |v| < 2^22 by the 1.5 * 2^23 shift (round to nearest), one down where it rounded up.
  auto floor_small = [](float v) {
    const float r = (v + 12582912.0f) - 12582912.0f;
    return r > v ? r - 1.0f : r;
  };
  double lambda = 2.0, inv_lambda = 0.5;
  for (int k = 0; k < 7; ++k, lambda *= 0.5, inv_lambda *= 2.0) {
    const uint32_t hs = (17u + 977u * static_cast<uint32_t>(k)) * 0xcb1ab31fu;
    // Only up to the last point where this octave is not faded out (farther points fade the
    // finer octaves; a faded point in between adds 0).
    const float lam = static_cast<float>(lambda), inv = static_cast<float>(inv_lambda);
    int end = 0;
    for (int j = 0; j < n; ++j) {
      if (lam * inv_2foot[j] - 1.0f > 0.0f) end = j + 1;
    }
    if (end == 0) break;
    // The camera's cell in this octave's lattice, and its offset within it.
    const double cx = std::floor(o.x() * inv_lambda), cy = std::floor(o.y() * inv_lambda);
    const int32_t bx = static_cast<int32_t>(cx), by = static_cast<int32_t>(cy);
    const float ox = static_cast<float>(o.x() * inv_lambda - cx);
    const float oy = static_cast<float>(o.y() * inv_lambda - cy);
    for (int j = 0; j < end; ++j) {
      const float w0 = lam * inv_2foot[j] - 1.0f;
      const float w = w0 < 0.0f ? 0.0f : (w0 > 1.0f ? 1.0f : w0);
      const float u = ox + dx[j] * inv, v = oy + dy[j] * inv;
      const float fu = floor_small(u), fv = floor_small(v);
      const uint32_t ix = static_cast<uint32_t>(bx + static_cast<int32_t>(fu));
      const uint32_t iy = static_cast<uint32_t>(by + static_cast<int32_t>(fv));
      const uint32_t hx0 = ix * 0x8da6b343u, hx1 = (ix + 1u) * 0x8da6b343u;
      const uint32_t hy0 = iy * 0xd8163841u, hy1 = (iy + 1u) * 0xd8163841u;
      auto fin = [](uint32_t h) {  // hash2's finaliser, then h / 2^32
        h ^= h >> 13;
        h *= 0x85ebca6bu;
        h ^= h >> 16;
        h *= 0xc2b2ae35u;
        h ^= h >> 15;
        return (static_cast<float>(static_cast<int32_t>(h ^ 0x80000000u)) + 2147483648.0f) *
               (1.0f / 4294967296.0f);
      };
      const float a = fin(hx0 ^ hy0 ^ hs), b = fin(hx1 ^ hy0 ^ hs);
      const float c = fin(hx0 ^ hy1 ^ hs), d = fin(hx1 ^ hy1 ^ hs);
      float tx = u - fu, ty = v - fv;
      tx = tx * tx * (3.0f - 2.0f * tx);
      ty = ty * ty * (3.0f - 2.0f * ty);
      const float noise = (a + (b - a) * tx) + ((c + (d - c) * tx) - (a + (b - a) * tx)) * ty;
      out[j] += w * (noise - 0.5f);
    }
  }
  for (int j = 0; j < n; ++j) out[j] *= 70.0f;
}

}  // namespace

void StereoCameraParams::validate() const {
  require(check::positive(rate_hz) && rate_hz <= 100.0,
          "StereoCameraParams.rate_hz must be in (0, 100]");
  require(width >= 16 && width <= 8192 && height >= 16 && height <= 8192,
          "StereoCameraParams.width and height must be in [16, 8192]");
  require(check::positive(fx) && check::positive(fy),
          "StereoCameraParams.fx and fy must be finite and > 0");
  require(check::finite(cx) && check::finite(cy), "StereoCameraParams.cx and cy must be finite");
  require(check::positive(baseline_m), "StereoCameraParams.baseline_m must be finite and > 0");
  require(check::finite(mount_x_m) && check::finite(mount_y_m) && check::positive(mount_z_m),
          "StereoCameraParams.mount_x_m, mount_y_m finite and mount_z_m > 0");
  require(check::positive(max_range_m), "StereoCameraParams.max_range_m must be finite and > 0");
  require(check::nonnegative(noise_dn), "StereoCameraParams.noise_dn must be >= 0");
  require(check::nonnegative(latency_s), "StereoCameraParams.latency_s must be >= 0");
}

StereoCameraModel::StereoCameraModel(const StereoCameraParams& p, const World& world,
                                     const ObstacleHeights& heights, Rng rng)
    : p_((p.validate(), p)),
      caster_(world, heights, p.max_range_m),
      rng_(rng),
      slopes_(static_cast<size_t>(p.height)),
      hits_(static_cast<size_t>(p.height)),
      clock_(p.rate_hz) {}

void StereoCameraModel::render_view(const Eigen::Vector3d& o, double yaw, double t,
                                    std::vector<uint8_t>* img, double tilt_slope) {
  const int w = p_.width, h = p_.height;
  img->assign(static_cast<size_t>(w) * static_cast<size_t>(h), 0);
  caster_.prepare(Vec2(o.x(), o.y()), t);
  const double cyaw = std::cos(yaw), syaw = std::sin(yaw);
  std::vector<double> field(static_cast<size_t>(h));
  std::vector<float> gx(static_cast<size_t>(h)), gy(static_cast<size_t>(h)),
      ginv(static_cast<size_t>(h)), gtex(static_cast<size_t>(h));
  std::vector<int> grow(static_cast<size_t>(h));
  std::vector<double> gs(static_cast<size_t>(h)), gm(static_cast<size_t>(h));
  // Per row (j = 0 the bottom one): the ray's rise per forward metre on the optical axis' column.
  std::vector<double> row_slope(static_cast<size_t>(h));
  for (int j = 0; j < h; ++j) {
    row_slope[static_cast<size_t>(j)] = -((h - 1 - j) - p_.cy) / p_.fy + tilt_slope;
  }
  Texture texture;
  for (int u = 0; u < w; ++u) {
    const double a = (u - p_.cx) / p_.fx;  // lateral (to the right) per unit forward
    const double hn = std::sqrt(1.0 + a * a);
    // Level-frame horizontal direction (forward, left) = (1, -a)/hn, rotated by the heading.
    const double fwd = 1.0 / hn, left = -a / hn;
    const Vec2 dir(cyaw * fwd - syaw * left, syaw * fwd + cyaw * left);
    const double inv_hn = 1.0 / hn;
    for (int j = 0; j < h; ++j) {  // j = 0 is the bottom row (steepest ray)
      slopes_[static_cast<size_t>(j)] = row_slope[static_cast<size_t>(j)] * inv_hn;
    }
    caster_.cast_column(o, dir, slopes_.data(), h, hits_.data());
    // The ground's pixels first, all at once: their distances along the ray (for the footprint)
    // in a loop the compiler vectorises, then the texture.
    int ng = 0;
    for (int j = 0; j < h; ++j) {
      const ColumnHit& hit = hits_[static_cast<size_t>(j)];
      if (hit.kind != HitKind::kTerrain) continue;
      const double m = slopes_[static_cast<size_t>(j)];
      const size_t i = static_cast<size_t>(ng++);
      gs[i] = hit.s;
      gm[i] = m;
      grow[i] = j;
    }
    for (int i = 0; i < ng; ++i) {
      const size_t k = static_cast<size_t>(i);
      const double r3 = gs[k] * std::sqrt(1.0 + gm[k] * gm[k]) * hn;  // along the ray
      ginv[k] = static_cast<float>(p_.fx / (2.0 * r3));               // 1 / (2 footprint)
      gx[k] = static_cast<float>(gs[k] * dir.x());
      gy[k] = static_cast<float>(gs[k] * dir.y());
    }
    ground_texture(Vec2(o.x(), o.y()), gx.data(), gy.data(), ginv.data(), ng, gtex.data());
    for (int i = 0; i < ng; ++i) {
      field[static_cast<size_t>(grow[static_cast<size_t>(i)])] =
          120.0 + gtex[static_cast<size_t>(i)];
    }
    for (int j = 0; j < h; ++j) {
      const ColumnHit& hit = hits_[static_cast<size_t>(j)];
      const double m = slopes_[static_cast<size_t>(j)];
      double g;
      if (hit.kind == HitKind::kTerrain) continue;  // done above
      if (hit.kind == HitKind::kNone) {
        g = 200.0;
      } else {
        const double r3 = hit.s * std::sqrt(1.0 + m * m) * hn;  // along the ray
        // Texture is faded by the footprint across a row (r3 / fx): along a column the two views
        // sample a level surface at the same depths, so they alias alike there.
        const double foot = r3 / p_.fx;
        const double base = hit.kind == HitKind::kPolygon  ? 150.0
                            : hit.kind == HitKind::kMoving ? 95.0
                                                           : 70.0;
        const uint32_t seed =
            1000u * static_cast<uint32_t>(hit.kind) + 7u * static_cast<uint32_t>(hit.index) + 3u;
        g = (base + texture(hit.surface, hit.z, foot, seed)) * (0.6 + 0.4 * hit.cos_incidence);
      }
      field[static_cast<size_t>(j)] = g;
    }
    for (int j = 0; j < h; ++j) {
      const int v = h - 1 - j;
      (*img)[static_cast<size_t>(v) * static_cast<size_t>(w) + static_cast<size_t>(u)] =
          static_cast<uint8_t>(std::clamp(field[static_cast<size_t>(j)], 0.0, 255.0));
    }
  }
  // Sensor noise: a fixed number of draws per image (one 64-bit number per two pixels), each
  // pixel's noise the scaled sum of four uniform bytes (near-Gaussian, 1-sigma = noise_dn).
  const double scale = p_.noise_dn / 147.8;
  const size_t n = img->size();
  for (size_t i = 0; i < n; i += 2) {
    uint64_t r = rng_.next_u64();
    for (size_t k = i; k < std::min(n, i + 2); ++k) {
      const double sum = static_cast<double>((r & 0xff) + ((r >> 8) & 0xff) + ((r >> 16) & 0xff) +
                                             ((r >> 24) & 0xff));
      r >>= 32;
      // Clamped, then rounded half up: the same as rounding half away from zero, then clamping.
      const double val = std::clamp((*img)[k] + (sum - 510.0) * scale, 0.0, 255.0);
      (*img)[k] = static_cast<uint8_t>(val + 0.5);
    }
  }
}

Eigen::Vector3d StereoCameraModel::optical_centre(const PlantState& s, double mount_y) const {
  const double c = std::cos(s.pose.yaw), sn = std::sin(s.pose.yaw);
  return Eigen::Vector3d(s.pose.x + c * p_.mount_x_m - sn * mount_y,
                         s.pose.y + sn * p_.mount_x_m + c * mount_y, s.z + p_.mount_z_m);
}

StereoFrame StereoCameraModel::render(const PlantState& s) {
  StereoFrame f;
  f.t = s.t;
  f.seq = seq_++;
  f.width = p_.width;
  f.height = p_.height;
  f.channels = 1;
  f.intrinsics = {p_.fx, p_.fy, p_.cx, p_.cy};
  f.baseline_m = p_.baseline_m;
  f.mount_x_m = p_.mount_x_m;
  f.mount_y_m = p_.mount_y_m;
  f.mount_z_m = p_.mount_z_m;
  render_view(optical_centre(s, p_.mount_y_m), s.pose.yaw, s.t, &f.left);
  render_view(optical_centre(s, p_.mount_y_m - p_.baseline_m), s.pose.yaw, s.t, &f.right);
  return f;
}

std::vector<uint8_t> StereoCameraModel::render_left(const PlantState& s, double pan_rad,
                                                    double tilt_rad) {
  std::vector<uint8_t> img;
  render_view(optical_centre(s, p_.mount_y_m), s.pose.yaw + pan_rad, s.t, &img, std::tan(tilt_rad));
  return img;
}

void StereoCameraModel::update(const PlantState& s) {
  if (!clock_.due(s.t)) return;
  queue_.push_back(render(s));
}

void StereoCameraModel::drain(double t, std::vector<StereoFrame>* out) {
  while (!queue_.empty() && queue_.front().t + p_.latency_s <= t + SampleClock::kTolerance) {
    out->push_back(std::move(queue_.front()));
    queue_.pop_front();
  }
}

}  // namespace vcm::sim
