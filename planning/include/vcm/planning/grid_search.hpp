// Search on the grid itself: 8-connected A* between cell centres with no corner cutting, and
// shortcutting of its polyline. Used to guide the OMPL planners through narrow passages, to prove
// that no path exists, and as a baseline.
//
// Moves: to the 8 neighbours, cost 1 (straight) or sqrt(2) (diagonal) cells times the resolution.
// A move is allowed when the checker says the straight motion between the two cell centres is free
// (for a point robot: the target cell is free and, for a diagonal, both side cells are free: the
// MovingAI rule). For a point robot the search is complete: no path on the grid means that no
// path exists at all (free space is the union of free cells, and two cells connect only through
// a shared edge). For R > 0 it is complete on the lattice of cell centres only. With the
// rectangle footprint a move is the rectangle driving along it and turns are not checked: a
// relaxation (its no-path answer holds on the lattice; a found path may need turns that do not
// fit).
//
// Units: metres, map frame.
#pragma once

#include <functional>
#include <vector>

#include "vcm/core/types.hpp"
#include "vcm/planning/collision.hpp"

namespace vcm::planning {

struct GridSearchResult {
  bool found = false;
  bool stopped = false;  ///< `stop` returned true before the search finished
  Path path;             ///< start point, the cell centres strictly between, goal point
  double cost_m = 0.0;   ///< octile cost between the start and goal cell centres [m]
  int expanded = 0;      ///< cells taken off the open list
};

/// A* from the cell containing `start` to the cell containing `goal`. The returned path begins at
/// `start` and ends at `goal` (not at their cell centres) and is checked with the checker; when a
/// first or last piece is not free the path is not found. `stop` (may be empty) is polled every
/// 1024 expansions. Throws std::invalid_argument when start or goal are not finite.
GridSearchResult grid_astar(const GridCollisionChecker& checker, const Vec2& start,
                            const Vec2& goal, const std::function<bool()>& stop = {});

/// Greedy shortcutting: from each kept vertex, jump to the last vertex that is still directly
/// reachable by a free straight motion. The result is free when the input is, never longer, and
/// keeps the first and last points.
Path shortcut_path(const GridCollisionChecker& checker, const Path& path);

}  // namespace vcm::planning
