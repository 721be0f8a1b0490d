// The "astar" backend: the grid search alone (A* on the cell lattice, then greedy shortcutting).
#include <chrono>
#include <memory>
#include <stdexcept>
#include <string>

#include "backends.hpp"
#include "vcm/planning/grid_search.hpp"

namespace vcm::planning {
namespace {

class GridAStarPlanner final : public PathPlanner {
 public:
  std::string name() const override { return "astar"; }

 protected:
  PlanResult do_solve(const GridCollisionChecker& checker, const Pose2& start, const Pose2& goal,
                      const PlannerOptions& options) const override {
    using Clock = std::chrono::steady_clock;
    const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                             std::chrono::duration<double>(options.time_limit_s));
    if (checker.rectangle()) {
      throw std::invalid_argument(
          "planner astar does not support the rectangle footprint (its lattice search ignores "
          "the turns); use an OMPL planner");
    }
    PlanResult r;
    const GridSearchResult g = grid_astar(checker, {start.x, start.y}, {goal.x, goal.y},
                                          [&] { return Clock::now() > deadline; });
    r.iterations = g.expanded;
    if (g.stopped) {
      r.status = PlanStatus::kTimeout;
      r.message = "grid search stopped by the time budget";
      return r;
    }
    if (!g.found) {
      r.status = PlanStatus::kNoPath;
      r.message = detail::no_path_message(checker);
      return r;
    }
    r.path = options.simplify ? shortcut_path(checker, g.path) : g.path;
    r.status = PlanStatus::kSolved;
    r.source = "grid";
    r.grid_length_m = r.path.length();
    r.message = "grid path, octile cost " + std::to_string(g.cost_m) + " m";
    r.poses = detail::poses_from_polyline(r.path, start.yaw, goal.yaw);
    r.length_m = r.path.length();
    return r;
  }
};

}  // namespace

namespace detail {
std::unique_ptr<PathPlanner> make_grid_planner() {
  return std::make_unique<GridAStarPlanner>();
}
}  // namespace detail

}  // namespace vcm::planning
