// The benchmark's own exact path checker for a point robot, independent of the planner's
// GridCollisionChecker: for every blocked cell near a segment it decides by a separating-axis
// test (segment vs closed square: bounding boxes overlap and the square's corners are not all
// strictly on one side of the line). Touching a blocked square counts as a collision; the outside
// of the map is blocked. The planning tests' checker (test/planning/independent_check.hpp) uses
// these rules and adds the robot radius; bench/ does not build on test/.
#pragma once

#include <algorithm>
#include <cmath>
#include <string>

#include "vcm/core/grid_map.hpp"
#include "vcm/core/types.hpp"

namespace vcm::bench {

inline bool cell_blocked(const GridMap& m, int c, int r) {
  return !m.in_bounds(c, r) || m.occupied(c, r, 50, true);
}

// Segment (ax, ay)-(bx, by) against the closed square [x0, x1] x [y0, y1] (cell units).
inline bool segment_meets_square(double ax, double ay, double bx, double by, double x0, double y0,
                                 double x1, double y1) {
  if (std::max(ax, bx) < x0 || std::min(ax, bx) > x1 || std::max(ay, by) < y0 ||
      std::min(ay, by) > y1) {
    return false;
  }
  const double cx[4] = {x0, x1, x1, x0}, cy[4] = {y0, y0, y1, y1};
  int pos = 0, neg = 0;
  for (int k = 0; k < 4; ++k) {
    const double s = (bx - ax) * (cy[k] - ay) - (by - ay) * (cx[k] - ax);
    if (s > 0) ++pos;
    if (s < 0) ++neg;
  }
  return !(pos == 4 || neg == 4);
}

/// Empty string when the segment a -> b (map frame, metres) is free for a point robot;
/// otherwise a description of the first blocked cell it meets.
inline std::string segment_violation(const GridMap& m, const Vec2& a, const Vec2& b) {
  const double res = m.resolution();
  const double ax = (a.x() - m.origin().x()) / res, ay = (a.y() - m.origin().y()) / res;
  const double bx = (b.x() - m.origin().x()) / res, by = (b.y() - m.origin().y()) / res;
  for (double x : {ax, bx}) {
    if (x < 0.0 || x > m.width()) return "leaves the map in x";
  }
  for (double y : {ay, by}) {
    if (y < 0.0 || y > m.height()) return "leaves the map in y";
  }
  const int c0 = static_cast<int>(std::floor(std::min(ax, bx))) - 1;
  const int c1 = static_cast<int>(std::floor(std::max(ax, bx))) + 1;
  const int r0 = static_cast<int>(std::floor(std::min(ay, by))) - 1;
  const int r1 = static_cast<int>(std::floor(std::max(ay, by))) + 1;
  for (int r = std::max(0, r0); r <= std::min(m.height() - 1, r1); ++r) {
    for (int c = std::max(0, c0); c <= std::min(m.width() - 1, c1); ++c) {
      if (cell_blocked(m, c, r) && segment_meets_square(ax, ay, bx, by, c, r, c + 1.0, r + 1.0)) {
        return "meets blocked cell (" + std::to_string(c) + ", " + std::to_string(r) + ")";
      }
    }
  }
  return "";
}

/// Empty when every segment of the path is free for a point robot and it runs from `start` to
/// `goal` (within 1e-9 m); otherwise what is wrong.
inline std::string path_violation(const GridMap& m, const Path& p, const Vec2& start,
                                  const Vec2& goal) {
  if (p.points.size() < 2) return "fewer than 2 points";
  if ((p.points.front() - start).norm() > 1e-9) return "does not begin at the start";
  if ((p.points.back() - goal).norm() > 1e-9) return "does not end at the goal";
  for (size_t i = 0; i + 1 < p.points.size(); ++i) {
    const std::string v = segment_violation(m, p.points[i], p.points[i + 1]);
    if (!v.empty()) return "segment " + std::to_string(i) + " " + v;
  }
  return "";
}

}  // namespace vcm::bench
