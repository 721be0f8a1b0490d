#include "vcm/planning/planner.hpp"

#include <chrono>
#include <cmath>
#include <stdexcept>

#include "backends.hpp"
#include "vcm/planning/grid_search.hpp"

namespace vcm::planning {
namespace {

bool finite(const Pose2& p) {
  return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.yaw);
}

std::string names_list() {
  std::string s;
  for (const std::string& n : planner_names()) s += (s.empty() ? "" : ", ") + n;
  return s;
}

// The grid search alone: A* and greedy shortcutting.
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
      r.message = checker.rectangle()
                      ? "no path on the lattice of cell centres for this rectangle (moves "
                        "checked, turns not)"
                  : checker.robot_radius() > 0.0
                      ? "no path on the lattice of cell centres for this robot radius"
                      : "no path exists (8-connected grid search, no corner cutting)";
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

}  // namespace detail

const char* to_string(PlanStatus s) {
  switch (s) {
    case PlanStatus::kSolved:
      return "solved";
    case PlanStatus::kApproximate:
      return "approximate";
    case PlanStatus::kNoPath:
      return "no_path";
    case PlanStatus::kInvalidStart:
      return "invalid_start";
    case PlanStatus::kInvalidGoal:
      return "invalid_goal";
    case PlanStatus::kTimeout:
      return "timeout";
  }
  return "?";
}

const std::vector<std::string>& planner_names() {
  static const std::vector<std::string> kNames = {"rrtconnect", "rrtstar", "informedrrtstar",
                                                  "bitstar",    "prmstar", "astar"};
  return kNames;
}

void PlannerOptions::validate() const {
  auto bad = [](const std::string& field, const std::string& what) {
    throw std::invalid_argument("PlannerOptions." + field + " " + what);
  };
  bool known = false;
  for (const std::string& n : planner_names()) known = known || n == planner;
  if (!known) bad("planner", "'" + planner + "' is not a planner; valid: " + names_list());
  if (!std::isfinite(time_limit_s) || time_limit_s <= 0.0) {
    bad("time_limit_s", "must be finite and > 0 s, got " + std::to_string(time_limit_s));
  }
  if (!std::isfinite(min_turning_radius_m) || min_turning_radius_m < 0.0) {
    bad("min_turning_radius_m", "must be finite and >= 0 m (0 = turn on the spot), got " +
                                    std::to_string(min_turning_radius_m));
  }
  if (!(guide_sample_fraction >= 0.0 && guide_sample_fraction <= 1.0)) {
    bad("guide_sample_fraction", "must be in [0, 1], got " + std::to_string(guide_sample_fraction));
  }
  if (!std::isfinite(guide_sigma_m) || guide_sigma_m < 0.0) {
    bad("guide_sigma_m",
        "must be finite and >= 0 m (0 = 2 cells), got " + std::to_string(guide_sigma_m));
  }
  if (!std::isfinite(range_m) || range_m < 0.0) {
    bad("range_m",
        "must be finite and >= 0 m (0 = planner default), got " + std::to_string(range_m));
  }
  if (!(simplify_share >= 0.0 && simplify_share <= 0.5)) {
    bad("simplify_share", "must be in [0, 0.5], got " + std::to_string(simplify_share));
  }
}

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
  if (name == "astar") return std::make_unique<GridAStarPlanner>();
  for (const std::string& n : planner_names()) {
    if (n == name) return detail::make_ompl_planner(name);
  }
  throw std::invalid_argument("unknown planner '" + name + "'; valid: " + names_list());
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
