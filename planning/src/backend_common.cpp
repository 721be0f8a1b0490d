// Helpers shared by the planner backends (backends.hpp); they call no backend and no planner.
#include <cmath>
#include <string>
#include <vector>

#include "backends.hpp"

namespace vcm::planning::detail {

std::vector<Pose2> poses_from_polyline(const Path& path, double start_yaw, double goal_yaw) {
  std::vector<Pose2> out;
  const auto& p = path.points;
  out.reserve(p.size());
  for (size_t i = 0; i < p.size(); ++i) {
    double yaw = goal_yaw;
    if (i == 0) {
      yaw = start_yaw;
    } else if (i + 1 < p.size()) {
      const Vec2 d = p[i + 1] - p[i];
      yaw = std::atan2(d.y(), d.x());
    }
    out.push_back({p[i].x(), p[i].y(), yaw});
  }
  return out;
}

std::string no_path_message(const GridCollisionChecker& checker) {
  return checker.rectangle()
             ? "no path on the lattice of cell centres for this rectangle (moves checked, turns "
               "not)"
         : checker.robot_radius() > 0.0
             ? "no path on the lattice of cell centres for this robot radius"
             : "no path exists (8-connected grid search, no corner cutting)";
}

}  // namespace vcm::planning::detail
