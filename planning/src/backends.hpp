// Internal: backend factories (no OMPL types here).
#pragma once

#include <memory>
#include <string>

#include "vcm/planning/planner.hpp"

namespace vcm::planning::detail {

/// The OMPL backend for rrtconnect, rrtstar, informedrrtstar, bitstar, prmstar.
std::unique_ptr<PathPlanner> make_ompl_planner(const std::string& name);

/// Yaw of every vertex of a straight-line path: the heading of the next segment; the first and
/// last poses take the start and goal yaw.
std::vector<Pose2> poses_from_polyline(const Path& path, double start_yaw, double goal_yaw);

}  // namespace vcm::planning::detail
