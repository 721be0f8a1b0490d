// Scores a perceived obstacle grid against the truth: precision and recall of obstacle cells
// within 30 m of the vehicle, for obstacles at least 0.3 m tall.
//
// The truth raster is built by the caller from the simulator (perception does not see sim/):
//   GridMap truth = world.static_obstacle_map(res);                      // static obstacles
//   for each moving obstacle i: truth.fill_disk(world.moving_position(i, t), radius_i);
// (every obstacle of the simulated world is taller than 0.3 m: vcm::sim::ObstacleHeights).
// Both grids must have the same geometry (width, height, resolution, origin).
//
// Precision: of the perceived occupied cells (>= 50) whose centre lies within radius_m of the
// vehicle, the share that have a truth-occupied cell within tolerance_cells (Chebyshev).
// Recall: of the truth-occupied cells within radius_m that a range sensor at the vehicle could see
// (visible_only: the first occupied cell along 2D rays from the vehicle; interiors of buildings and
// the far sides of trees cannot be seen), the share that have a perceived occupied cell within
// tolerance_cells. NaN when the denominator is 0. Throws std::invalid_argument on mismatched grids
// or bad options.
#pragma once

#include "vcm/core/grid_map.hpp"
#include "vcm/core/types.hpp"

namespace vcm::perception {

struct ScoreOptions {
  double radius_m = 30.0;
  int tolerance_cells = 1;
  bool visible_only = true;
  void validate() const;
};

struct GridScore {
  double precision = 0.0;
  double recall = 0.0;
  int perceived = 0;      ///< perceived occupied cells in range
  int true_positive = 0;  ///< of those, near a truth cell
  int truth = 0;          ///< truth cells counted for recall
  int detected = 0;       ///< of those, near a perceived cell
};

GridScore score_grid(const GridMap& perceived, const GridMap& truth, const Vec2& vehicle,
                     const ScoreOptions& o = {});

}  // namespace vcm::perception
