// Exact collision checks of a robot footprint (a disc, a point, or an oriented rectangle) against
// an occupancy grid.
//
// Blocked cells are CLOSED squares [ox + c*res, ox + (c+1)*res] x [oy + r*res, oy + (r+1)*res]
// (GridMap convention) and the outside of the map is blocked. Touching counts as a collision: a
// diagonal step between two cell centres through a corner is free only when all four cells at
// that corner are free (MovingAI's "no corner cutting"). A margin of 1e-7 cells makes every answer
// conservative against rounding.
//
// Footprint::kCircle (default): the robot is the circle of radius R = robot_radius_m (R = 0: a
// point). A position p is free when the distance from p to every blocked square and to the
// outside is larger than R. A straight motion a -> b is free when the capsule of radius R around
// the segment touches nothing blocked. How: R = 0 walks every cell the segment passes through or
// touches (a supercover, column by column). R > 0 walks the same cells and accepts a cell at once
// when the exact distance field says that its nearest blocked cell is farther than R + sqrt(2)
// cells; otherwise it computes the exact segment-to-square distance to every blocked cell within
// R of that cell.
//
// Footprint::kRectangle: the vehicle is a length_m x width_m rectangle centred on its reference
// point, length along its heading; it drives straight along its heading and turns on the spot (a
// skid-steered tracked vehicle). R = hypot(length, width) / 2 is the circumscribed radius.
// - pose_free(pose): the rectangle at that pose touches nothing blocked (exact: the cells it
//   overlaps are found by scanlines over the convex polygon).
// - segment_free(a, b): the rectangle, heading along a -> b, driving from a to b: the swept
//   region is one longer rectangle (exact). A zero-length segment has no heading: the disc of R.
// - turn_free(p, yaw0, yaw1): the rectangle turning on the spot the shorter way: rectangles at
//   yaw steps of at most 0.05 rad, each grown on every side by R * step / 2, which covers every
//   intermediate yaw (conservative by at most 0.09 m for tracked_15t).
// - point_free(p): the vehicle can turn on the spot at p to any heading: the disc of R.
// Long swept rectangles are checked in pieces; a piece is accepted at once when the distance
// field shows nothing blocked within its half-diagonal, otherwise its cells are walked exactly.
//
// Units: metres, map frame. Thread-safe for concurrent const use.
#pragma once

#include <cstdint>
#include <vector>

#include "vcm/core/grid_map.hpp"
#include "vcm/core/types.hpp"

namespace vcm::planning {

enum class Footprint {
  kCircle,     ///< the circle of radius robot_radius_m (0 = a point)
  kRectangle,  ///< length_m x width_m, centred on the reference point (robot_radius_m unused)
};

struct CollisionOptions {
  Footprint footprint = Footprint::kCircle;
  double robot_radius_m = 0.0;      ///< kCircle: radius [m], >= 0; 0 = point robot
  double length_m = 0.0;            ///< kRectangle: along the heading [m], > 0
  double width_m = 0.0;             ///< kRectangle: across [m], > 0
  int occupied_threshold = 50;      ///< a cell with value >= this is blocked (1..100)
  bool unknown_is_occupied = true;  ///< cells with value -1 are blocked

  /// Throws std::invalid_argument naming the bad field and its valid range.
  void validate() const;
};

class GridCollisionChecker {
 public:
  /// Copies the map and, when R > 0, computes its distance field (outside = blocked).
  /// Throws std::invalid_argument on an empty map or bad options.
  explicit GridCollisionChecker(const GridMap& map, const CollisionOptions& options = {});

  const GridMap& map() const { return map_; }
  const CollisionOptions& options() const { return options_; }
  /// The circle's radius, or the rectangle's circumscribed radius.
  double robot_radius() const { return radius_; }
  bool rectangle() const { return options_.footprint == Footprint::kRectangle; }

  /// Cell (col, row) is blocked; cells outside the map are blocked.
  bool blocked(int col, int row) const { return cell_blocked_fast(col, row); }
  /// The robot centred at p touches nothing blocked (rectangle: at any heading, the disc of R).
  bool point_free(const Vec2& p) const;
  /// The robot at this pose touches nothing blocked (circle: point_free; rectangle: at the yaw).
  bool pose_free(const Pose2& pose) const;
  /// The straight motion a -> b is free (exact; see the file comment). `extra_radius_m` >= 0 is
  /// added to the robot radius (rectangle: to every side; used for chords of curved motions).
  bool segment_free(const Vec2& a, const Vec2& b, double extra_radius_m = 0.0) const;
  /// Turning on the spot at p from yaw0 to yaw1 the shorter way (circle: point_free).
  bool turn_free(const Vec2& p, double yaw0, double yaw1) const;
  /// Every vertex and every segment of the polyline is free. An empty path is not free. A Path
  /// has no yaws: with a rectangle the vehicle starts along the first segment, turns the shorter
  /// way at every inner vertex, and ends along the last one (poses_free checks the end turns).
  bool path_free(const Path& path) const;
  /// Index i of the first blocked segment points[i] -> points[i+1] (with a rectangle: or the
  /// turn at its end), or of a lone blocked point; -1 when the path is free.
  int first_blocked_segment(const Path& path) const;
  /// The drive-and-turn motion through the poses: at pose i the vehicle turns on the spot from
  /// poses[i].yaw to the heading of the segment to pose i+1, drives straight, and turns to
  /// poses[i+1].yaw (a zero-length segment is a turn). Index of the first blocked segment, or -1.
  /// For a circle the yaws do not matter and this equals first_blocked_segment of the points.
  int first_blocked_pose_segment(const std::vector<Pose2>& poses) const;

 private:
  bool cell_blocked_fast(int col, int row) const {
    return col < 0 || row < 0 || col >= w_ || row >= h_ ||
           blocked_[static_cast<size_t>(row) * w_ + col] != 0;
  }
  // Cell-unit helpers.
  bool capsule_free(double u0, double v0, double u1, double v1, double rc) const;
  // Oriented box (cell units): centre (cu, cv), unit axis (ax, ay), half extents.
  bool box_free(double cu, double cv, double ax, double ay, double half_len, double half_wid) const;
  bool box_cells_free(const double (&pu)[4], const double (&pv)[4]) const;

  GridMap map_;
  CollisionOptions options_;
  int w_ = 0;
  int h_ = 0;
  double res_ = 1.0;
  double radius_ = 0.0;  // m
  std::vector<uint8_t> blocked_;
  std::vector<float> dist_cells_;  // distance field in cells (empty when R = 0)
};

}  // namespace vcm::planning
