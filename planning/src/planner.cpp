// The public entry: PathPlanner::solve() validates, answers invalid start or goal, times the
// request and checks the result again; make_planner() and plan() dispatch to the backends of
// backends.hpp, which never call back into this file.
#include "vcm/planning/planner.hpp"

#include <chrono>
#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>

#include "backends.hpp"

namespace vcm::planning {
namespace {

bool finite(const Pose2& p) {
  return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.yaw);
}

}  // namespace

PlanResult PathPlanner::solve(const GridCollisionChecker& checker, const Pose2& start,
                              const Pose2& goal, const PlannerOptions& options) const {
  options.validate();
  if (!finite(start)) throw std::invalid_argument("plan: start pose is not finite");
  if (!finite(goal)) throw std::invalid_argument("plan: goal pose is not finite");
  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed_ms = [&] {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  };
  PlanResult r;
  if (!checker.pose_free(start)) {
    r.status = PlanStatus::kInvalidStart;
    r.message = "start (" + std::to_string(start.x) + ", " + std::to_string(start.y) +
                ") is outside the map or in collision";
  } else if (!checker.pose_free(goal)) {
    r.status = PlanStatus::kInvalidGoal;
    r.message = "goal (" + std::to_string(goal.x) + ", " + std::to_string(goal.y) +
                ") is outside the map or in collision";
  } else {
    r = do_solve(checker, start, goal, options);
    if (r.has_path()) {
      const int bad = checker.rectangle() ? checker.first_blocked_pose_segment(r.poses)
                                          : checker.first_blocked_segment(r.path);
      if (bad >= 0) {
        std::string where;
        const size_t i = static_cast<size_t>(bad);
        if (i + 1 < r.poses.size()) {
          const Pose2 &a = r.poses[i], &b = r.poses[i + 1];
          where = " (" + std::to_string(a.x) + ", " + std::to_string(a.y) + ", yaw " +
                  std::to_string(a.yaw) + ") -> (" + std::to_string(b.x) + ", " +
                  std::to_string(b.y) + ", yaw " + std::to_string(b.yaw) + ")";
        }
        throw std::logic_error("planner " + name() + " returned a path whose segment " +
                               std::to_string(bad) + where + " is blocked (a bug)");
      }
    }
  }
  r.planner = options.planner;
  r.time_ms = elapsed_ms();
  return r;
}

std::unique_ptr<PathPlanner> make_planner(const std::string& name) {
  if (name == "astar") return detail::make_grid_planner();
  for (const std::string& n : planner_names()) {
    if (n == name) return detail::make_ompl_planner(name);
  }
  throw std::invalid_argument("unknown planner '" + name +
                              "'; valid: " + detail::planner_names_list());
}

PlanResult plan(const GridCollisionChecker& checker, const Pose2& start, const Pose2& goal,
                const PlannerOptions& options) {
  options.validate();
  return make_planner(options.planner)->solve(checker, start, goal, options);
}

PlanResult plan(const GridMap& map, const Pose2& start, const Pose2& goal,
                const PlannerOptions& options, const CollisionOptions& collision) {
  options.validate();
  const GridCollisionChecker checker(map, collision);
  return plan(checker, start, goal, options);
}

}  // namespace vcm::planning
