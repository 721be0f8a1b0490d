// Thread C: log-odds fusion with ray-traced clearing along laser beams.
#include "vcm/perception/fusion.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "vcm/core/validate.hpp"

namespace vcm::perception {
namespace {

// The messages are "Type.field must be ...", not check::Fields' "Type.field: ...".
using check::require;

}  // namespace

void FusionOptions::validate() const {
  require(check::positive(resolution_m), "FusionOptions.resolution_m must be finite and > 0");
  require(check::positive(l_hit), "FusionOptions.l_hit must be > 0");
  require(std::isfinite(l_miss) && l_miss < 0.0, "FusionOptions.l_miss must be < 0");
  require(check::positive(stereo_l_hit), "FusionOptions.stereo_l_hit must be > 0");
  require(check::nonnegative(stereo_hit_ratio), "FusionOptions.stereo_hit_ratio must be >= 0");
  require(std::isfinite(l_min) && std::isfinite(l_max) && l_min < 0.0 && l_max > 0.0,
          "FusionOptions: l_min < 0 < l_max");
  require(check::positive(occupied_threshold) && occupied_threshold <= l_max,
          "FusionOptions.occupied_threshold must be in (0, l_max]");
  require(std::isfinite(free_threshold) && free_threshold < 0.0 && free_threshold >= l_min,
          "FusionOptions.free_threshold must be in [l_min, 0)");
  require(laser_min_hits >= 1 && stereo_min_hits >= 1,
          "FusionOptions.laser_min_hits and stereo_min_hits must be >= 1");
  require(check::nonnegative(clear_below_m), "FusionOptions.clear_below_m must be finite and >= 0");
  require(std::isfinite(laser_hit_floor) && laser_hit_floor >= l_min && laser_hit_floor <= l_max,
          "FusionOptions.laser_hit_floor must be in [l_min, l_max]");
  require(std::isfinite(laser_miss_ceiling) && laser_miss_ceiling >= l_min &&
              laser_miss_ceiling <= l_max,
          "FusionOptions.laser_miss_ceiling must be in [l_min, l_max]");
}

OccupancyFusion::OccupancyFusion(const FusionOptions& o, const Vec2& size_m, const Vec2& origin)
    : o_((o.validate(), o)), origin_(origin) {
  require(std::isfinite(size_m.x()) && std::isfinite(size_m.y()) && size_m.x() > 0.0 &&
              size_m.y() > 0.0 && std::isfinite(origin.x()) && std::isfinite(origin.y()),
          "OccupancyFusion: the extent must be finite and > 0");
  width_ = static_cast<int>(std::ceil(size_m.x() / o_.resolution_m - 1e-9));
  height_ = static_cast<int>(std::ceil(size_m.y() / o_.resolution_m - 1e-9));
  require(static_cast<double>(width_) * height_ <= 64.0e6,
          "OccupancyFusion: more than 64 million cells; use a coarser resolution_m");
  const size_t n = static_cast<size_t>(width_) * static_cast<size_t>(height_);
  l_.assign(n, 0.0f);
  seen_.assign(n, 0);
  stamp_.assign(n, 0);
  hits_.assign(n, 0);
  ground_.assign(n, 0);
  free_.assign(n, 0);
}

float OccupancyFusion::log_odds(int col, int row) const {
  if (col < 0 || row < 0 || col >= width_ || row >= height_) {
    throw std::out_of_range("OccupancyFusion::log_odds: cell (" + std::to_string(col) + ", " +
                            std::to_string(row) + ") outside the grid");
  }
  return l_[static_cast<size_t>(row) * width_ + col];
}

void OccupancyFusion::apply(const Observation& obs) {
  ++frame_;
  if (frame_ == 0) {  // wrapped: restart the stamps
    std::fill(stamp_.begin(), stamp_.end(), 0);
    frame_ = 1;
  }
  touched_.clear();
  const double res = o_.resolution_m;
  auto touch = [&](int idx) {
    if (stamp_[static_cast<size_t>(idx)] != frame_) {
      stamp_[static_cast<size_t>(idx)] = frame_;
      hits_[static_cast<size_t>(idx)] = 0;
      ground_[static_cast<size_t>(idx)] = 0;
      free_[static_cast<size_t>(idx)] = 0;
      touched_.push_back(idx);
    }
  };
  auto cell_of = [&](double x, double y, int* cx, int* cy) {
    const double fx = (x - origin_.x()) / res, fy = (y - origin_.y()) / res;
    if (!(fx >= 0.0 && fy >= 0.0 && fx < width_ && fy < height_)) return false;
    *cx = static_cast<int>(fx);
    *cy = static_cast<int>(fy);
    return true;
  };
  const double sx = (obs.sensor_xy.x() - origin_.x()) / res;
  const double sy = (obs.sensor_xy.y() - origin_.y()) / res;
  const double hs = obs.sensor_height_m;
  for (const ClassifiedPoint& p : obs.points) {
    int cx, cy;
    const bool inside = cell_of(p.x, p.y, &cx, &cy);
    if (inside) {
      const int idx = cy * width_ + cx;
      if (p.cls == PointClass::kObstacle) {
        touch(idx);
        if (hits_[static_cast<size_t>(idx)] < 65535) ++hits_[static_cast<size_t>(idx)];
      } else if (p.cls == PointClass::kGround) {
        touch(idx);
        free_[static_cast<size_t>(idx)] = 1;
        if (ground_[static_cast<size_t>(idx)] < 65535) ++ground_[static_cast<size_t>(idx)];
      }
    }
    if (!obs.beams) continue;
    // Amanatides-Woo traversal from the sensor to the beam's end (grid units), the end cell
    // excluded; a cell is cleared where the beam's height above ground (linear between the
    // sensor's and the end point's) is at most clear_below_m at the cell's exit.
    const double ex = (p.x - origin_.x()) / res, ey = (p.y - origin_.y()) / res;
    const double dx = ex - sx, dy = ey - sy;
    const double len = std::hypot(dx, dy);
    if (!(len > 1e-9)) continue;
    int ix = static_cast<int>(std::floor(sx)), iy = static_cast<int>(std::floor(sy));
    const int jx = static_cast<int>(std::floor(ex)), jy = static_cast<int>(std::floor(ey));
    const int stx = dx > 0 ? 1 : -1, sty = dy > 0 ? 1 : -1;
    const double tdx = dx != 0.0 ? std::fabs(1.0 / dx) : 1e30;
    const double tdy = dy != 0.0 ? std::fabs(1.0 / dy) : 1e30;
    double tmx = dx != 0.0 ? ((dx > 0 ? (ix + 1 - sx) : (sx - ix)) * tdx) : 1e30;
    double tmy = dy != 0.0 ? ((dy > 0 ? (iy + 1 - sy) : (sy - iy)) * tdy) : 1e30;
    const double he = p.h;
    int guard = 0;
    while ((ix != jx || iy != jy) && guard++ < 100000) {
      const double t_exit = std::min(tmx, tmy);  // fraction of the beam at this cell's exit
      const double h = hs + (he - hs) * std::min(1.0, t_exit);
      if (h <= o_.clear_below_m && ix >= 0 && iy >= 0 && ix < width_ && iy < height_) {
        const int idx = iy * width_ + ix;
        touch(idx);
        free_[static_cast<size_t>(idx)] = 1;
      }
      if (tmx < tmy) {
        tmx += tdx;
        ix += stx;
      } else {
        tmy += tdy;
        iy += sty;
      }
    }
  }
  const bool laser = obs.source == Source::kLaser;
  const int min_hits = laser ? o_.laser_min_hits : o_.stereo_min_hits;
  const double ratio = laser ? 0.0 : o_.stereo_hit_ratio;
  const float lh = static_cast<float>(laser ? o_.l_hit : o_.stereo_l_hit);
  const float lm = static_cast<float>(o_.l_miss);
  const float lo = static_cast<float>(o_.l_min), hi = static_cast<float>(o_.l_max);
  // Laser: the scan overrules the cell's history (moving obstacles); stereo: plain sums.
  const float floor_hit = laser ? static_cast<float>(o_.laser_hit_floor) : lo;
  const float ceil_miss = laser ? static_cast<float>(o_.laser_miss_ceiling) : hi;
  for (int idx : touched_) {
    const size_t i = static_cast<size_t>(idx);
    float& l = l_[i];
    if (hits_[i] >= min_hits && hits_[i] >= ratio * ground_[i]) {
      l = std::min(hi, std::max(l, floor_hit) + lh);
    } else if (free_[i]) {
      l = std::max(lo, std::min(l, ceil_miss) + lm);
    } else {
      continue;
    }
    seen_[i] = 1;
  }
}

GridMap OccupancyFusion::snapshot(const GridMap* previous) const {
  GridMap m(width_, height_, o_.resolution_m, origin_, GridMap::kUnknown);
  for (int r = 0; r < height_; ++r) {
    for (int c = 0; c < width_; ++c) {
      const size_t i = static_cast<size_t>(r) * width_ + c;
      if (!seen_[i]) continue;
      const float l = l_[i];
      if (l >= o_.occupied_threshold) {
        m.set(c, r, GridMap::kOccupied);
      } else if (l <= o_.free_threshold) {
        m.set(c, r, GridMap::kFree);
      }
    }
  }
  if (o_.distance_field) {
    m.compute_distance_field(previous, 50, /*unknown_is_occupied=*/false, false);
  }
  return m;
}

}  // namespace vcm::perception
