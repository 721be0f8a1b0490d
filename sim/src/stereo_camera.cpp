// The stereo camera pair: per-column ray casting (SceneCaster), procedural texture, pixel noise.
#include "vcm/sim/stereo_camera.hpp"

#include <algorithm>
#include <cmath>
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

/// Value noise in [0, 1) on the unit lattice, smoothstep-interpolated (C1).
inline double value_noise(double x, double y, uint32_t seed) {
  const double fx = std::floor(x), fy = std::floor(y);
  const int32_t ix = static_cast<int32_t>(fx), iy = static_cast<int32_t>(fy);
  double tx = x - fx, ty = y - fy;
  tx = tx * tx * (3.0 - 2.0 * tx);
  ty = ty * ty * (3.0 - 2.0 * ty);
  constexpr double k = 1.0 / 4294967296.0;
  const double a = hash2(ix, iy, seed) * k, b = hash2(ix + 1, iy, seed) * k;
  const double c = hash2(ix, iy + 1, seed) * k, d = hash2(ix + 1, iy + 1, seed) * k;
  return (a + (b - a) * tx) + ((c + (d - c) * tx) - (a + (b - a) * tx)) * ty;
}

/// Band-limited texture: octaves of wavelength 2 m / 2^k (k = 0..6), each faded out once it is
/// shorter than about four pixel footprints (so the two views do not alias differently).
/// Zero-mean, grey levels.
double texture(double x, double y, double footprint, uint32_t seed) {
  double v = 0.0;
  double lambda = 2.0;
  for (int k = 0; k < 7; ++k, lambda *= 0.5) {
    const double w = std::clamp(lambda / (2.0 * footprint) - 1.0, 0.0, 1.0);
    if (w <= 0.0) break;  // shorter octaves fade out too
    v += w * (value_noise(x / lambda, y / lambda, seed + 977u * static_cast<uint32_t>(k)) - 0.5);
  }
  return 70.0 * v;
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
                                    std::vector<uint8_t>* img) {
  const int w = p_.width, h = p_.height;
  img->assign(static_cast<size_t>(w) * static_cast<size_t>(h), 0);
  caster_.prepare(Vec2(o.x(), o.y()), t);
  const double cyaw = std::cos(yaw), syaw = std::sin(yaw);
  std::vector<double> field(static_cast<size_t>(h));
  for (int u = 0; u < w; ++u) {
    const double a = (u - p_.cx) / p_.fx;  // lateral (to the right) per unit forward
    const double hn = std::sqrt(1.0 + a * a);
    // Level-frame horizontal direction (forward, left) = (1, -a)/hn, rotated by the heading.
    const double fwd = 1.0 / hn, left = -a / hn;
    const Vec2 dir(cyaw * fwd - syaw * left, syaw * fwd + cyaw * left);
    for (int j = 0; j < h; ++j) {  // j = 0 is the bottom row (steepest ray)
      const int v = h - 1 - j;
      slopes_[static_cast<size_t>(j)] = -((v - p_.cy) / p_.fy) / hn;
    }
    caster_.cast_column(o, dir, slopes_.data(), h, hits_.data());
    for (int j = 0; j < h; ++j) {
      const ColumnHit& hit = hits_[static_cast<size_t>(j)];
      const double m = slopes_[static_cast<size_t>(j)];
      double g;
      if (hit.kind == HitKind::kNone) {
        g = 200.0;
      } else {
        const double r3 = hit.s * std::sqrt(1.0 + m * m) * hn;  // along the ray
        // Texture is faded by the footprint across a row (r3 / fx): along a column the two views
        // sample a level surface at the same depths, so they alias alike there.
        const double foot = r3 / p_.fx;
        if (hit.kind == HitKind::kTerrain) {
          const Vec2 p = Vec2(o.x(), o.y()) + hit.s * dir;
          g = 120.0 + texture(p.x(), p.y(), foot, 17u);
        } else {
          const double base = hit.kind == HitKind::kPolygon  ? 150.0
                              : hit.kind == HitKind::kMoving ? 95.0
                                                             : 70.0;
          const uint32_t seed =
              1000u * static_cast<uint32_t>(hit.kind) + 7u * static_cast<uint32_t>(hit.index) + 3u;
          g = (base + texture(hit.surface, hit.z, foot, seed)) * (0.6 + 0.4 * hit.cos_incidence);
        }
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
      const double val = (*img)[k] + (sum - 510.0) * scale;
      (*img)[k] = static_cast<uint8_t>(std::clamp(std::lround(val), 0L, 255L));
    }
  }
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
  const double c = std::cos(s.pose.yaw), sn = std::sin(s.pose.yaw);
  auto at = [&](double mx, double my) {
    return Eigen::Vector3d(s.pose.x + c * mx - sn * my, s.pose.y + sn * mx + c * my,
                           s.z + p_.mount_z_m);
  };
  render_view(at(p_.mount_x_m, p_.mount_y_m), s.pose.yaw, s.t, &f.left);
  render_view(at(p_.mount_x_m, p_.mount_y_m - p_.baseline_m), s.pose.yaw, s.t, &f.right);
  return f;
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
