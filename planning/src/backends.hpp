// Internal: the planner backends behind make_planner() and the helpers they share (no OMPL types
// here). Dependencies run one way: planner.cpp (validation, timing, dispatch) calls the backends
// (grid_backend.cpp, ompl_backend.cpp); they use the leaf helpers (backend_common.cpp,
// planner_options.cpp) and never call back into planner.cpp.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "vcm/core/types.hpp"
#include "vcm/planning/collision.hpp"
#include "vcm/planning/planner.hpp"

namespace vcm::planning::detail {

// ---------------------------------------------------------------- backends

/// The grid search alone ("astar"): A* and greedy shortcutting (grid_backend.cpp).
std::unique_ptr<PathPlanner> make_grid_planner();

/// The OMPL backend for rrtconnect, rrtstar, informedrrtstar, bitstar, prmstar (ompl_backend.cpp).
std::unique_ptr<PathPlanner> make_ompl_planner(const std::string& name);

// ---------------------------------------------------------------- shared helpers

/// Yaw of every vertex of a straight-line path: the heading of the next segment; the first and
/// last poses take the start and goal yaw (backend_common.cpp).
std::vector<Pose2> poses_from_polyline(const Path& path, double start_yaw, double goal_yaw);

/// The kNoPath message after the grid search found no path, for the checker's footprint
/// (backend_common.cpp).
std::string no_path_message(const GridCollisionChecker& checker);

/// planner_names() as "a, b, c" (planner_options.cpp).
std::string planner_names_list();

}  // namespace vcm::planning::detail
