#include "vcm/planning/collision.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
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

double wrap_pi(double a) {
  a = std::remainder(a, 2.0 * M_PI);
  return a;
}

}  // namespace

void CollisionOptions::validate() const {
  if (footprint == Footprint::kRectangle) {
    if (!std::isfinite(length_m) || length_m <= 0.0) {
      throw std::invalid_argument(
          "CollisionOptions.length_m must be finite and > 0 m for the "
          "rectangle footprint, got " +
          std::to_string(length_m));
    }
    if (!std::isfinite(width_m) || width_m <= 0.0) {
      throw std::invalid_argument(
          "CollisionOptions.width_m must be finite and > 0 m for the "
          "rectangle footprint, got " +
          std::to_string(width_m));
    }
  }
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
  radius_ =
      rectangle() ? 0.5 * std::hypot(options_.length_m, options_.width_m) : options_.robot_radius_m;
  if (radius_ > 0.0) {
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

// Every cell whose closed square meets the closed convex quadrilateral (corners in order, cell
// units, inside the map) is free. Scanlines: per row, the quadrilateral's u-range within the slab
// [r, r + 1] decides exactly which cells of the row it meets.
bool GridCollisionChecker::box_cells_free(const double (&pu)[4], const double (&pv)[4]) const {
  const double vmin = std::min({pv[0], pv[1], pv[2], pv[3]});
  const double vmax = std::max({pv[0], pv[1], pv[2], pv[3]});
  const int r0 = std::max(0, static_cast<int>(std::floor(vmin - kEps)));
  const int r1 = std::min(h_ - 1, static_cast<int>(std::floor(vmax + kEps)));
  for (int r = r0; r <= r1; ++r) {
    const double lo = r - kEps, hi = r + 1 + kEps;
    double umin = std::numeric_limits<double>::infinity();
    double umax = -umin;
    for (int k = 0; k < 4; ++k) {
      const double u0 = pu[k], v0 = pv[k], u1 = pu[(k + 1) % 4], v1 = pv[(k + 1) % 4];
      if (v0 >= lo && v0 <= hi) {
        umin = std::min(umin, u0);
        umax = std::max(umax, u0);
      }
      const double dv = v1 - v0;
      if (std::abs(dv) > 1e-15) {
        for (double line : {lo, hi}) {
          const double t = (line - v0) / dv;
          if (t > 0.0 && t < 1.0) {
            const double u = u0 + t * (u1 - u0);
            umin = std::min(umin, u);
            umax = std::max(umax, u);
          }
        }
      }
    }
    if (umin > umax) continue;
    const int c0 = std::max(0, static_cast<int>(std::floor(umin - kEps)));
    const int c1 = std::min(w_ - 1, static_cast<int>(std::floor(umax + kEps)));
    const uint8_t* row = &blocked_[static_cast<size_t>(r) * w_];
    for (int c = c0; c <= c1; ++c) {
      if (row[c]) return false;
    }
  }
  return true;
}

bool GridCollisionChecker::box_free(double cu, double cv, double ax, double ay, double half_len,
                                    double half_wid) const {
  if (!std::isfinite(cu) || !std::isfinite(cv) || !std::isfinite(ax) || !std::isfinite(ay)) {
    return false;
  }
  const double nx = -ay, ny = ax;  // normal
  auto corners = [&](double c0u, double c0v, double hl, double(&pu)[4], double(&pv)[4]) {
    const double su[4] = {1, 1, -1, -1}, sw[4] = {-1, 1, 1, -1};
    for (int k = 0; k < 4; ++k) {
      pu[k] = c0u + su[k] * hl * ax + sw[k] * half_wid * nx;
      pv[k] = c0v + su[k] * hl * ay + sw[k] * half_wid * ny;
    }
  };
  double pu[4], pv[4];
  corners(cu, cv, half_len, pu, pv);
  // The outside of the map: a convex box is inside when its corners are.
  for (int k = 0; k < 4; ++k) {
    if (pu[k] < kEps || pu[k] > w_ - kEps || pv[k] < kEps || pv[k] > h_ - kEps) return false;
  }
  // Pieces about as long as the box is wide, so that the distance field can accept them.
  const double piece = std::max(2.0 * half_wid, 1.0);
  const int n = std::max(1, static_cast<int>(std::ceil(2.0 * half_len / piece)));
  const double hl = half_len / n;
  const double half_diag = std::hypot(hl, half_wid);
  for (int i = 0; i < n; ++i) {
    const double t = -half_len + (2 * i + 1) * hl;
    const double qu = cu + t * ax, qv = cv + t * ay;
    const int c = static_cast<int>(std::floor(qu)), r = static_cast<int>(std::floor(qv));
    if (!dist_cells_.empty() && c >= 0 && r >= 0 && c < w_ && r < h_ &&
        dist_cells_[static_cast<size_t>(r) * w_ + c] - kSqrt2 - half_diag > kEps) {
      continue;  // no blocked square within reach of any point of this piece
    }
    double qu4[4], qv4[4];
    corners(qu, qv, hl, qu4, qv4);
    if (!box_cells_free(qu4, qv4)) return false;
  }
  return true;
}

bool GridCollisionChecker::point_free(const Vec2& p) const {
  const Vec2& o = map_.origin();
  const double u = (p.x() - o.x()) / res_, v = (p.y() - o.y()) / res_;
  return capsule_free(u, v, u, v, radius_ / res_);
}

bool GridCollisionChecker::pose_free(const Pose2& pose) const {
  if (!rectangle()) return point_free({pose.x, pose.y});
  const Vec2& o = map_.origin();
  return box_free((pose.x - o.x()) / res_, (pose.y - o.y()) / res_, std::cos(pose.yaw),
                  std::sin(pose.yaw), 0.5 * options_.length_m / res_,
                  0.5 * options_.width_m / res_);
}

bool GridCollisionChecker::segment_free(const Vec2& a, const Vec2& b, double extra_radius_m) const {
  if (!(extra_radius_m >= 0.0)) {
    throw std::invalid_argument("segment_free: extra_radius_m must be >= 0");
  }
  const Vec2& o = map_.origin();
  const double u0 = (a.x() - o.x()) / res_, v0 = (a.y() - o.y()) / res_;
  const double u1 = (b.x() - o.x()) / res_, v1 = (b.y() - o.y()) / res_;
  const double e = extra_radius_m / res_;
  if (rectangle()) {
    const double len = std::hypot(u1 - u0, v1 - v0);
    if (!(len > 1e-12)) return capsule_free(u0, v0, u0, v0, radius_ / res_ + e);
    return box_free(0.5 * (u0 + u1), 0.5 * (v0 + v1), (u1 - u0) / len, (v1 - v0) / len,
                    0.5 * len + 0.5 * options_.length_m / res_ + e,
                    0.5 * options_.width_m / res_ + e);
  }
  return capsule_free(u0, v0, u1, v1, radius_ / res_ + e);
}

bool GridCollisionChecker::turn_free(const Vec2& p, double yaw0, double yaw1) const {
  if (!rectangle()) return point_free(p);
  if (!std::isfinite(yaw0) || !std::isfinite(yaw1)) return false;
  const double d = wrap_pi(yaw1 - yaw0);
  if (std::abs(d) < 1e-12) return pose_free({p.x(), p.y(), yaw0});
  constexpr double kMaxStep = 0.05;  // rad
  const int n = std::max(1, static_cast<int>(std::ceil(std::abs(d) / kMaxStep)));
  const double step = d / n;
  // A body point at distance <= R from the centre moves at most R * |step| / 2 between a yaw
  // and the nearest sampled yaw.
  const double grow = radius_ * std::abs(step) / 2.0 / res_;
  const Vec2& o = map_.origin();
  const double u = (p.x() - o.x()) / res_, v = (p.y() - o.y()) / res_;
  for (int k = 0; k <= n; ++k) {
    const double yaw = yaw0 + k * step;
    if (!box_free(u, v, std::cos(yaw), std::sin(yaw), 0.5 * options_.length_m / res_ + grow,
                  0.5 * options_.width_m / res_ + grow)) {
      return false;
    }
  }
  return true;
}

int GridCollisionChecker::first_blocked_segment(const Path& path) const {
  const auto& p = path.points;
  if (p.empty()) return 0;
  if (p.size() == 1) return point_free(p[0]) ? -1 : 0;
  for (size_t i = 0; i + 1 < p.size(); ++i) {
    if (!segment_free(p[i], p[i + 1])) return static_cast<int>(i);
    if (rectangle() && i + 2 < p.size()) {
      const Vec2 d0 = p[i + 1] - p[i], d1 = p[i + 2] - p[i + 1];
      if (d0.norm() > 0.0 && d1.norm() > 0.0 &&
          !turn_free(p[i + 1], std::atan2(d0.y(), d0.x()), std::atan2(d1.y(), d1.x()))) {
        return static_cast<int>(i);
      }
      if ((d0.norm() == 0.0 || d1.norm() == 0.0) && !point_free(p[i + 1])) {
        return static_cast<int>(i);
      }
    }
  }
  return -1;
}

int GridCollisionChecker::first_blocked_pose_segment(const std::vector<Pose2>& poses) const {
  if (poses.empty()) return 0;
  if (!rectangle()) {
    Path path;
    for (const Pose2& q : poses) path.points.emplace_back(q.x, q.y);
    return first_blocked_segment(path);
  }
  if (poses.size() == 1) return pose_free(poses[0]) ? -1 : 0;
  for (size_t i = 0; i + 1 < poses.size(); ++i) {
    const Vec2 a(poses[i].x, poses[i].y), b(poses[i + 1].x, poses[i + 1].y);
    const Vec2 d = b - a;
    bool ok;
    if (d.norm() > 0.0) {
      const double h = std::atan2(d.y(), d.x());
      ok = turn_free(a, poses[i].yaw, h) && segment_free(a, b) && turn_free(b, h, poses[i + 1].yaw);
    } else {
      ok = turn_free(a, poses[i].yaw, poses[i + 1].yaw);
    }
    if (!ok) return static_cast<int>(i);
  }
  return -1;
}

bool GridCollisionChecker::path_free(const Path& path) const {
  return !path.points.empty() && first_blocked_segment(path) < 0;
}

}  // namespace vcm::planning
