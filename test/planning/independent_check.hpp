// An independent exact path checker for the planning tests. It does NOT use the planner's
// GridCollisionChecker: for every blocked cell near a segment it decides by a separating-axis test
// (segment vs closed square: bounding boxes overlap and the square's corners are not all strictly
// on one side of the line) or, for a robot radius, by the exact segment-to-square distance.
// Touching a blocked square counts as a collision; the outside of the map is blocked.
#pragma once

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "independent_path_check.hpp"
#include "vcm/core/grid_map.hpp"
#include "vcm/core/types.hpp"

namespace vcm::test {

// The point-robot rules are the benchmark's (bench/independent_path_check.hpp), shared.
using bench::cell_blocked;
using bench::segment_meets_square;

inline double point_seg_dist(double px, double py, double ax, double ay, double bx, double by) {
  const double vx = bx - ax, vy = by - ay;
  const double l2 = vx * vx + vy * vy;
  const double t = l2 > 0 ? std::clamp(((px - ax) * vx + (py - ay) * vy) / l2, 0.0, 1.0) : 0.0;
  return std::hypot(ax + t * vx - px, ay + t * vy - py);
}

inline double seg_square_dist(double ax, double ay, double bx, double by, double x0, double y0,
                              double x1, double y1) {
  if (segment_meets_square(ax, ay, bx, by, x0, y0, x1, y1)) return 0.0;
  auto pt_sq = [&](double px, double py) {
    return std::hypot(std::max({x0 - px, 0.0, px - x1}), std::max({y0 - py, 0.0, py - y1}));
  };
  double d = std::min(pt_sq(ax, ay), pt_sq(bx, by));
  const double cx[4] = {x0, x1, x1, x0}, cy[4] = {y0, y0, y1, y1};
  for (int k = 0; k < 4; ++k) d = std::min(d, point_seg_dist(cx[k], cy[k], ax, ay, bx, by));
  return d;
}

/// Empty string when the segment a -> b (map frame, metres) is free for a disc of `radius`;
/// otherwise a description of the first blocked cell it meets.
inline std::string segment_violation(const GridMap& m, const Vec2& a, const Vec2& b,
                                     double radius = 0.0) {
  const double res = m.resolution();
  const double ax = (a.x() - m.origin().x()) / res, ay = (a.y() - m.origin().y()) / res;
  const double bx = (b.x() - m.origin().x()) / res, by = (b.y() - m.origin().y()) / res;
  const double rc = radius / res;
  // Outside of the map.
  for (double x : {ax, bx}) {
    if (x < rc || x > m.width() - rc) return "leaves the map in x";
  }
  for (double y : {ay, by}) {
    if (y < rc || y > m.height() - rc) return "leaves the map in y";
  }
  const int c0 = static_cast<int>(std::floor(std::min(ax, bx) - rc)) - 1;
  const int c1 = static_cast<int>(std::floor(std::max(ax, bx) + rc)) + 1;
  const int r0 = static_cast<int>(std::floor(std::min(ay, by) - rc)) - 1;
  const int r1 = static_cast<int>(std::floor(std::max(ay, by) + rc)) + 1;
  for (int r = std::max(0, r0); r <= std::min(m.height() - 1, r1); ++r) {
    for (int c = std::max(0, c0); c <= std::min(m.width() - 1, c1); ++c) {
      if (!cell_blocked(m, c, r)) continue;
      const bool hit = rc <= 0.0 ? segment_meets_square(ax, ay, bx, by, c, r, c + 1.0, r + 1.0)
                                 : seg_square_dist(ax, ay, bx, by, c, r, c + 1.0, r + 1.0) < rc;
      if (hit) return "meets blocked cell (" + std::to_string(c) + ", " + std::to_string(r) + ")";
    }
  }
  return "";
}

/// Empty when every segment of the path is free and it runs from `start` to `goal` (within
/// 1e-9 m); otherwise what is wrong.
inline std::string path_violation(const GridMap& m, const Path& p, const Vec2& start,
                                  const Vec2& goal, double radius = 0.0) {
  if (p.points.size() < 2) return "fewer than 2 points";
  if ((p.points.front() - start).norm() > 1e-9) return "does not begin at the start";
  if ((p.points.back() - goal).norm() > 1e-9) return "does not end at the goal";
  for (size_t i = 0; i + 1 < p.points.size(); ++i) {
    const std::string v = segment_violation(m, p.points[i], p.points[i + 1], radius);
    if (!v.empty()) return "segment " + std::to_string(i) + " " + v;
  }
  return "";
}

/// Empty when the rectangle with centre `c`, heading `yaw`, half length `hl` along the heading
/// and half width `hw` (map frame, metres) stays inside the map and touches no blocked square;
/// otherwise what it meets. Separating-axis test (the square's two axes and the rectangle's two)
/// against every blocked cell of its bounding box; touching counts.
inline std::string box_violation(const GridMap& m, const Vec2& c, double yaw, double hl,
                                 double hw) {
  const double res = m.resolution();
  const double cx = (c.x() - m.origin().x()) / res, cy = (c.y() - m.origin().y()) / res;
  const double ux = std::cos(yaw), uy = std::sin(yaw), l = hl / res, w = hw / res;
  double px[4], py[4];
  const double sl[4] = {1, 1, -1, -1}, sw[4] = {1, -1, -1, 1};
  for (int k = 0; k < 4; ++k) {
    px[k] = cx + sl[k] * l * ux - sw[k] * w * uy;
    py[k] = cy + sl[k] * l * uy + sw[k] * w * ux;
    if (px[k] < 0 || px[k] > m.width() || py[k] < 0 || py[k] > m.height()) {
      return "leaves the map";
    }
  }
  const int c0 = static_cast<int>(std::floor(*std::min_element(px, px + 4))) - 1;
  const int c1 = static_cast<int>(std::floor(*std::max_element(px, px + 4))) + 1;
  const int r0 = static_cast<int>(std::floor(*std::min_element(py, py + 4))) - 1;
  const int r1 = static_cast<int>(std::floor(*std::max_element(py, py + 4))) + 1;
  const double axes[4][2] = {{1, 0}, {0, 1}, {ux, uy}, {-uy, ux}};
  for (int r = std::max(0, r0); r <= std::min(m.height() - 1, r1); ++r) {
    for (int col = std::max(0, c0); col <= std::min(m.width() - 1, c1); ++col) {
      if (!cell_blocked(m, col, r)) continue;
      const double qx[4] = {double(col), col + 1.0, col + 1.0, double(col)};
      const double qy[4] = {double(r), double(r), r + 1.0, r + 1.0};
      bool separated = false;
      for (const auto& a : axes) {
        double amin = 1e300, amax = -1e300, bmin = 1e300, bmax = -1e300;
        for (int k = 0; k < 4; ++k) {
          const double pa = px[k] * a[0] + py[k] * a[1];
          const double pb = qx[k] * a[0] + qy[k] * a[1];
          amin = std::min(amin, pa);
          amax = std::max(amax, pa);
          bmin = std::min(bmin, pb);
          bmax = std::max(bmax, pb);
        }
        if (amax < bmin || bmax < amin) {
          separated = true;
          break;
        }
      }
      if (!separated) {
        return "meets blocked cell (" + std::to_string(col) + ", " + std::to_string(r) + ")";
      }
    }
  }
  return "";
}

/// Empty when a length x width rectangle driving straight from a to b (heading along a -> b)
/// touches nothing blocked: the swept region is one rectangle.
inline std::string sweep_violation(const GridMap& m, const Vec2& a, const Vec2& b, double length,
                                   double width) {
  const Vec2 d = b - a;
  return box_violation(m, 0.5 * (a + b), std::atan2(d.y(), d.x()), 0.5 * d.norm() + 0.5 * length,
                       0.5 * width);
}

/// Empty when the rectangle turning on the spot at p from yaw0 to yaw1 (the shorter way) is free
/// at every yaw of a fine sampling (0.002 rad): a necessary condition (sampling can miss a graze).
inline std::string turn_violation(const GridMap& m, const Vec2& p, double yaw0, double yaw1,
                                  double length, double width) {
  const double d = std::remainder(yaw1 - yaw0, 2.0 * M_PI);
  const int n = std::max(1, static_cast<int>(std::ceil(std::abs(d) / 0.002)));
  for (int k = 0; k <= n; ++k) {
    const std::string v = box_violation(m, p, yaw0 + d * k / n, 0.5 * length, 0.5 * width);
    if (!v.empty()) return "turn at yaw " + std::to_string(yaw0 + d * k / n) + " " + v;
  }
  return "";
}

/// Empty when the drive-and-turn motion through the poses (GridCollisionChecker::
/// first_blocked_pose_segment) passes the checks above and runs from `start` to `goal`.
inline std::string pose_path_violation(const GridMap& m, const std::vector<Pose2>& poses,
                                       const Pose2& start, const Pose2& goal, double length,
                                       double width) {
  if (poses.size() < 2) return "fewer than 2 poses";
  if (std::hypot(poses.front().x - start.x, poses.front().y - start.y) > 1e-9 ||
      std::abs(std::remainder(poses.front().yaw - start.yaw, 2 * M_PI)) > 1e-9) {
    return "does not begin at the start pose";
  }
  if (std::hypot(poses.back().x - goal.x, poses.back().y - goal.y) > 1e-9 ||
      std::abs(std::remainder(poses.back().yaw - goal.yaw, 2 * M_PI)) > 1e-9) {
    return "does not end at the goal pose";
  }
  for (size_t i = 0; i + 1 < poses.size(); ++i) {
    const Vec2 a(poses[i].x, poses[i].y), b(poses[i + 1].x, poses[i + 1].y);
    const Vec2 d = b - a;
    std::string v;
    if (d.norm() > 0) {
      const double h = std::atan2(d.y(), d.x());
      v = turn_violation(m, a, poses[i].yaw, h, length, width);
      if (v.empty()) v = sweep_violation(m, a, b, length, width);
      if (v.empty()) v = turn_violation(m, b, h, poses[i + 1].yaw, length, width);
    } else {
      v = turn_violation(m, a, poses[i].yaw, poses[i + 1].yaw, length, width);
    }
    if (!v.empty()) return "segment " + std::to_string(i) + " " + v;
  }
  return "";
}

}  // namespace vcm::test
