// Path planning on an occupancy grid: OMPL planners guided by the grid, behind a core-types API.
//
//   planning::GridCollisionChecker checker(map, {.robot_radius_m = 3.6});   // once per map
//   planning::PlannerOptions opt;                  // rrtconnect, 1 s, grid guidance
//   planning::PlanResult r = planning::plan(checker, start, goal, opt);
//   if (r.status == planning::PlanStatus::kSolved) follow(r.path);
//
// Frames and units: map frame of the GridMap, metres, radians (yaw counter-clockwise from +x).
// What the planners do (docs/PLANNING.md):
// - State space: SE2 (x, y, yaw; the yaw does not enter distances, the tracked vehicle turns on
//   the spot) or, with min_turning_radius_m > 0, Reeds-Shepp curves (Dubins without reverse).
// - Validity: GridCollisionChecker (disc of the robot radius, or the oriented rectangle; exact;
//   see collision.hpp). Motions are validated exactly by walking the grid cells along each
//   segment, never by sampling; curved motions as chords 1/4 cell long with the radius grown by
//   the chord's sagitta. With the rectangle (SE2 only) a motion is: turn on the spot to the
//   segment's heading, drive, turn to the next state's yaw; `poses` then describe checked turns.
// - Grid guidance (default): an 8-connected A* on the grid (no corner cutting) runs first. No
//   grid path (point robot) proves that no path exists -> kNoPath. Otherwise its shortcut path
//   guides the OMPL samplers (a fraction of the samples near it, along it and at the trees'
//   frontiers on it) and, unless guide_candidate is false, is a candidate solution: the shorter
//   valid one of the OMPL path and the grid path is returned (`source` says which).
// - Budget: time_limit_s is wall time for everything (search, planning, simplification); OMPL is
//   stopped by a termination condition that also reads our own steady clock.
// - Simplification: OMPL's reduceVertices and shortcutPath with the exact motion validator (never
//   the B-spline smoothing), then every segment is checked again.
// Thread safety: plan() may run concurrently on different checkers or on one shared const checker.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "vcm/core/grid_map.hpp"
#include "vcm/core/types.hpp"
#include "vcm/planning/collision.hpp"

namespace vcm::planning {

/// Expected outcomes of one planning request.
enum class PlanStatus {
  kSolved,        ///< path from start to goal, every segment free
  kApproximate,   ///< path from start to the state nearest the goal (see message for the gap)
  kNoPath,        ///< the grid search proved there is none (point robot; lattice for R > 0)
  kInvalidStart,  ///< start outside the map or in collision
  kInvalidGoal,   ///< goal outside the map or in collision
  kTimeout,       ///< the budget ran out before any path was found
};
/// "solved", "approximate", "no_path", "invalid_start", "invalid_goal", "timeout".
const char* to_string(PlanStatus s);

/// The planner names of DESIGN.md section 3, plus "astar" (the grid search alone).
const std::vector<std::string>& planner_names();

enum class Guidance {
  kGrid,  ///< A* on the grid: proves no_path, biases sampling, competes as a candidate path
  kNone,  ///< plain OMPL sampling (for comparison)
};

struct PlannerOptions {
  std::string planner = "rrtconnect";  ///< one of planner_names()
  double time_limit_s = 1.0;           ///< wall-time budget for the whole request [s], > 0
  /// > 0: Reeds-Shepp (or Dubins without reverse) state space with this radius [m].
  double min_turning_radius_m = 0.0;
  bool allow_reverse = true;  ///< with a turning radius: Reeds-Shepp (true) or Dubins (false)
  Guidance guidance = Guidance::kGrid;
  double guide_sample_fraction = 0.5;  ///< share of samples drawn near the grid path, [0, 1]
  /// Spread of those samples [m]; 0 = 2 cells. Half of the guided samples use
  /// min(guide_sigma_m, 1/4 cell) instead, so that they land inside one-cell doors.
  double guide_sigma_m = 0.0;
  /// With grid guidance: the shortcut grid path competes as a candidate solution (and
  /// rrtconnect's own run is then capped at a quarter of the budget). false: the grid only
  /// guides the sampling and proves no_path; every returned path is the OMPL planner's own.
  bool guide_candidate = true;
  /// OMPL's extension range [m]; 0 = 10 cells for rrtconnect, OMPL's default for the others.
  double range_m = 0.0;
  bool simplify = true;  ///< exact shortcutting of the result
  /// Share of the budget kept for simplification after the planner's own run, [0, 0.5].
  double simplify_share = 0.1;
  /// Optimizing planners (rrtstar, informedrrtstar, bitstar, prmstar) stop at the first
  /// solution instead of using the whole budget.
  bool stop_at_first_solution = false;
  uint32_t seed = 0;  ///< > 0: seeds OMPL's random numbers once per process (first call wins)

  /// Throws std::invalid_argument naming the bad field and what would be valid.
  void validate() const;
};

struct PlanResult {
  PlanStatus status = PlanStatus::kTimeout;
  std::string message;
  std::string planner;         ///< the planner name that ran
  std::string source;          ///< "ompl", "grid" (the guide path won), or "" without a path
  std::vector<Pose2> poses;    ///< start ... goal (yaw: the state's, or the next segment's in SE2)
  Path path;                   ///< the same points as a polyline
  double length_m = 0.0;       ///< length of `path` (for curves: the curves' length) [m]
  double time_ms = 0.0;        ///< wall time of the whole request [ms]
  int iterations = 0;          ///< OMPL's "iterations" progress value, else motions checked
  double grid_length_m = 0.0;  ///< length of the shortcut grid guide path (0 without one) [m]

  bool solved() const { return status == PlanStatus::kSolved; }
  bool has_path() const { return !path.points.empty(); }
};

/// Planner backend interface (Drake's solver pattern): solve() is non-virtual; it validates the
/// options (throws std::invalid_argument), rejects non-finite poses (std::invalid_argument),
/// answers kInvalidStart / kInvalidGoal, times the request and calls do_solve(). Any path a backend
/// returns is checked again segment by segment; a backend returning a blocked path is a bug and
/// throws std::logic_error.
class PathPlanner {
 public:
  virtual ~PathPlanner() = default;
  PlanResult solve(const GridCollisionChecker& checker, const Pose2& start, const Pose2& goal,
                   const PlannerOptions& options) const;
  virtual std::string name() const = 0;

 protected:
  /// Start and goal are valid; fills status, message, poses, path, length, iterations, source.
  virtual PlanResult do_solve(const GridCollisionChecker& checker, const Pose2& start,
                              const Pose2& goal, const PlannerOptions& options) const = 0;
};

/// The backend for options.planner: OMPL for the five sampling planners, the grid search for
/// "astar". Throws std::invalid_argument naming the valid names.
std::unique_ptr<PathPlanner> make_planner(const std::string& name);

/// make_planner(options.planner)->solve(...).
PlanResult plan(const GridCollisionChecker& checker, const Pose2& start, const Pose2& goal,
                const PlannerOptions& options = {});
/// Builds a checker on a copy of `map` first (convenient, but the distance field is computed on
/// every call: reuse a checker for repeated plans on one map).
PlanResult plan(const GridMap& map, const Pose2& start, const Pose2& goal,
                const PlannerOptions& options = {}, const CollisionOptions& collision = {});

}  // namespace vcm::planning
