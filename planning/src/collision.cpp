#include "vcm/planning/collision.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace vcm::planning {
namespace {

constexpr double kEps = 1e-7;  // cells
constexpr double kSqrt2 = 1.4142135623730951;

// Calls fn(col, row) for every cell whose closed square lies within kEps of the segment
// (u0, v0) -> (u1, v1) in cell units (a supercover swept column by column). Stops and returns
// false as soon as fn returns false.
template <typename Fn>
bool for_each_touched_cell(double u0, double v0, double u1, double v1, Fn&& fn) {
  const double umin = std::min(u0, u1), umax = std::max(u0, u1);
  const double du = u1 - u0, dv = v1 - v0;
  const bool vertical = std::abs(du) < 1e-12;
  const int c0 = static_cast<int>(std::floor(umin - kEps));
  const int c1 = static_cast<int>(std::floor(umax + kEps));
  for (int c = c0; c <= c1; ++c) {
    double vlo, vhi;
    if (vertical) {
      vlo = std::min(v0, v1);
      vhi = std::max(v0, v1);
    } else {
      const double ua = std::clamp(static_cast<double>(c) - kEps, umin, umax);
      const double ub = std::clamp(static_cast<double>(c + 1) + kEps, umin, umax);
      const double va = v0 + (ua - u0) * dv / du;
      const double vb = v0 + (ub - u0) * dv / du;
      vlo = std::min(va, vb);
      vhi = std::max(va, vb);
    }
    const int r0 = static_cast<int>(std::floor(vlo - kEps));
    const int r1 = static_cast<int>(std::floor(vhi + kEps));
    for (int r = r0; r <= r1; ++r) {
      if (!fn(c, r)) return false;
    }
  }
  return true;
}

double point_box_dist2(double u, double v, double bu0, double bv0, double bu1, double bv1) {
  const double dx = u < bu0 ? bu0 - u : (u > bu1 ? u - bu1 : 0.0);
  const double dy = v < bv0 ? bv0 - v : (v > bv1 ? v - bv1 : 0.0);
  return dx * dx + dy * dy;
}

double point_segment_dist2(double px, double py, double u0, double v0, double u1, double v1) {
  const double dx = u1 - u0, dy = v1 - v0;
  const double l2 = dx * dx + dy * dy;
  double t = l2 > 0.0 ? ((px - u0) * dx + (py - v0) * dy) / l2 : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  const double ex = u0 + t * dx - px, ey = v0 + t * dy - py;
  return ex * ex + ey * ey;
}

// Liang-Barsky: does the segment meet the closed box?
bool segment_hits_box(double u0, double v0, double u1, double v1, double bu0, double bv0,
                      double bu1, double bv1) {
  double t0 = 0.0, t1 = 1.0;
  const double d[2] = {u1 - u0, v1 - v0};
  const double p0[2] = {u0, v0};
  const double lo[2] = {bu0, bv0};
  const double hi[2] = {bu1, bv1};
  for (int k = 0; k < 2; ++k) {
    if (std::abs(d[k]) < 1e-15) {
      if (p0[k] < lo[k] || p0[k] > hi[k]) return false;
    } else {
      double ta = (lo[k] - p0[k]) / d[k];
      double tb = (hi[k] - p0[k]) / d[k];
      if (ta > tb) std::swap(ta, tb);
      t0 = std::max(t0, ta);
      t1 = std::min(t1, tb);
      if (t0 > t1) return false;
    }
  }
  return true;
}

// Exact distance^2 between a segment and the closed unit square of cell (c, r).
double segment_cell_dist2(double u0, double v0, double u1, double v1, int c, int r) {
  const double bu0 = c, bv0 = r, bu1 = c + 1.0, bv1 = r + 1.0;
  if (segment_hits_box(u0, v0, u1, v1, bu0, bv0, bu1, bv1)) return 0.0;
  double d2 = std::min(point_box_dist2(u0, v0, bu0, bv0, bu1, bv1),
                       point_box_dist2(u1, v1, bu0, bv0, bu1, bv1));
  const double cu[4] = {bu0, bu1, bu0, bu1};
  const double cv[4] = {bv0, bv0, bv1, bv1};
  for (int k = 0; k < 4; ++k) d2 = std::min(d2, point_segment_dist2(cu[k], cv[k], u0, v0, u1, v1));
  return d2;
}

}  // namespace

void CollisionOptions::validate() const {
  if (!std::isfinite(robot_radius_m) || robot_radius_m < 0.0) {
    throw std::invalid_argument("CollisionOptions.robot_radius_m must be finite and >= 0 m, got " +
                                std::to_string(robot_radius_m));
  }
  if (occupied_threshold < 1 || occupied_threshold > 100) {
    throw std::invalid_argument("CollisionOptions.occupied_threshold must be in [1, 100], got " +
                                std::to_string(occupied_threshold));
  }
}

GridCollisionChecker::GridCollisionChecker(const GridMap& map, const CollisionOptions& options)
    : map_(map), options_(options) {
  options_.validate();
  if (map_.empty()) throw std::invalid_argument("GridCollisionChecker: empty map");
  w_ = map_.width();
  h_ = map_.height();
  res_ = map_.resolution();
  blocked_.resize(static_cast<size_t>(w_) * h_);
  const int8_t thr = static_cast<int8_t>(options_.occupied_threshold);
  for (int r = 0; r < h_; ++r) {
    for (int c = 0; c < w_; ++c) {
      blocked_[static_cast<size_t>(r) * w_ + c] =
          map_.occupied(c, r, thr, options_.unknown_is_occupied) ? 1 : 0;
    }
  }
  if (options_.robot_radius_m > 0.0) {
    map_.compute_distance_field(thr, options_.unknown_is_occupied, /*outside_is_occupied=*/true);
    dist_cells_.resize(blocked_.size());
    for (int r = 0; r < h_; ++r) {
      for (int c = 0; c < w_; ++c) {
        dist_cells_[static_cast<size_t>(r) * w_ + c] =
            static_cast<float>(map_.distance_at(c, r) / res_);
      }
    }
  }
}

bool GridCollisionChecker::capsule_free(double u0, double v0, double u1, double v1,
                                        double rc) const {
  if (!std::isfinite(u0) || !std::isfinite(v0) || !std::isfinite(u1) || !std::isfinite(v1)) {
    return false;
  }
  if (rc <= 0.0) {
    return for_each_touched_cell(u0, v0, u1, v1,
                                 [&](int c, int r) { return !cell_blocked_fast(c, r); });
  }
  // The outside of the map: the distance from a segment to each boundary line is linear along
  // it, so the endpoints decide.
  const double lim = rc + kEps;
  for (double u : {u0, u1}) {
    if (u < lim || u > w_ - lim) return false;
  }
  for (double v : {v0, v1}) {
    if (v < lim || v > h_ - lim) return false;
  }
  const int k = static_cast<int>(std::ceil(rc)) + 1;
  const double lim2 = lim * lim;
  return for_each_touched_cell(u0, v0, u1, v1, [&](int c, int r) {
    if (cell_blocked_fast(c, r)) return false;
    if (!dist_cells_.empty() && dist_cells_[static_cast<size_t>(r) * w_ + c] - kSqrt2 >= lim) {
      return true;  // every blocked square is farther than R from any point of this cell
    }
    const int ca = std::max(0, c - k), cb = std::min(w_ - 1, c + k);
    const int ra = std::max(0, r - k), rb = std::min(h_ - 1, r + k);
    for (int rr = ra; rr <= rb; ++rr) {
      const uint8_t* row = &blocked_[static_cast<size_t>(rr) * w_];
      for (int cc = ca; cc <= cb; ++cc) {
        if (row[cc] && segment_cell_dist2(u0, v0, u1, v1, cc, rr) < lim2) return false;
      }
    }
    return true;
  });
}

bool GridCollisionChecker::point_free(const Vec2& p) const {
  return segment_free(p, p);
}

bool GridCollisionChecker::segment_free(const Vec2& a, const Vec2& b, double extra_radius_m) const {
  if (!(extra_radius_m >= 0.0)) {
    throw std::invalid_argument("segment_free: extra_radius_m must be >= 0");
  }
  const Vec2& o = map_.origin();
  return capsule_free((a.x() - o.x()) / res_, (a.y() - o.y()) / res_, (b.x() - o.x()) / res_,
                      (b.y() - o.y()) / res_, (options_.robot_radius_m + extra_radius_m) / res_);
}

int GridCollisionChecker::first_blocked_segment(const Path& path) const {
  if (path.points.empty()) return 0;
  if (path.points.size() == 1) return point_free(path.points[0]) ? -1 : 0;
  for (size_t i = 0; i + 1 < path.points.size(); ++i) {
    if (!segment_free(path.points[i], path.points[i + 1])) return static_cast<int>(i);
  }
  return -1;
}

bool GridCollisionChecker::path_free(const Path& path) const {
  return !path.points.empty() && first_blocked_segment(path) < 0;
}

}  // namespace vcm::planning
