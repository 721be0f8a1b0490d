// Exact collision checks of a disc robot (or a point) against an occupancy grid.
//
// The robot is its circumscribed circle of radius R (R = 0: a point). Blocked cells are CLOSED
// squares [ox + c*res, ox + (c+1)*res] x [oy + r*res, oy + (r+1)*res] (GridMap convention) and the
// outside of the map is blocked. A position p is free when the distance from p to every blocked
// square and to the outside is larger than R (for R = 0: no blocked square contains or touches p).
// A straight motion a -> b is free when every point on it is free, i.e. the capsule of radius R
// around the segment touches nothing blocked. Touching counts as a collision: a diagonal step
// between two cell centres through a corner is free only when all four cells at that corner are
// free (MovingAI's "no corner cutting"). A margin of 1e-7 cells makes every answer conservative
// against rounding.
//
// How: R = 0 walks every cell the segment passes through or touches (a supercover, column by
// column). R > 0 walks the same cells and accepts a cell at once when the exact distance field
// says that its nearest blocked cell is farther than R + sqrt(2) cells; otherwise it computes the
// exact segment-to-square distance to every blocked cell within R of that cell.
//
// Units: metres, map frame. Thread-safe for concurrent const use.
#pragma once

#include <cstdint>
#include <vector>

#include "vcm/core/grid_map.hpp"
#include "vcm/core/types.hpp"

namespace vcm::planning {

struct CollisionOptions {
  double robot_radius_m = 0.0;      ///< circumscribed radius [m], >= 0; 0 = point robot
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
  double robot_radius() const { return options_.robot_radius_m; }

  /// Cell (col, row) is blocked; cells outside the map are blocked.
  bool blocked(int col, int row) const { return cell_blocked_fast(col, row); }
  /// The robot centred at p touches nothing blocked.
  bool point_free(const Vec2& p) const;
  /// The straight motion a -> b is free (exact; see the file comment). `extra_radius_m` >= 0 is
  /// added to the robot radius (used for chords of curved motions).
  bool segment_free(const Vec2& a, const Vec2& b, double extra_radius_m = 0.0) const;
  /// Every vertex and every segment of the polyline is free. An empty path is not free.
  bool path_free(const Path& path) const;
  /// Index i of the first blocked segment points[i] -> points[i+1] (or of a lone blocked point),
  /// -1 when the path is free.
  int first_blocked_segment(const Path& path) const;

 private:
  bool cell_blocked_fast(int col, int row) const {
    return col < 0 || row < 0 || col >= w_ || row >= h_ ||
           blocked_[static_cast<size_t>(row) * w_ + col] != 0;
  }
  // Cell-unit helpers.
  bool capsule_free(double u0, double v0, double u1, double v1, double rc) const;

  GridMap map_;
  CollisionOptions options_;
  int w_ = 0;
  int h_ = 0;
  double res_ = 1.0;
  std::vector<uint8_t> blocked_;
  std::vector<float> dist_cells_;  // distance field in cells (empty when R = 0)
};

}  // namespace vcm::planning
