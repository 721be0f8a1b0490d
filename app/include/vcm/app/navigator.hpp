// The semi-autonomous behaviours on top of guidance: waypoint navigation with planned legs, path
// following, point seeking, tele-guidance, and dynamic obstacle avoidance (replanning around the
// map's obstacles, yielding to moving obstacles predicted at constant velocity, a controlled stop
// while no safe path exists). Runs on the estimate and an obstacle snapshot; produces the
// reference path and the setpoints for the controller.
//
// Planning uses the deterministic grid planner ("astar": 8-connected A* without corner cutting,
// then exact shortcutting) so that runs stay reproducible; legs whose straight line is free are
// kept straight. Units SI, world frame ENU.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "vcm/app/scenario.hpp"
#include "vcm/control/guidance.hpp"
#include "vcm/core/grid_map.hpp"

namespace vcm::planning {
class GridCollisionChecker;
}

namespace vcm::app {

/// A moving obstacle as perception (or the truth oracle) reports it.
struct TrackedObstacle {
  Vec2 position = Vec2::Zero();
  Vec2 velocity = Vec2::Zero();  ///< [m/s]
  double radius_m = 1.0;
};

/// What the navigator knows of the world at one instant.
struct ObstacleSnapshot {
  std::shared_ptr<const GridMap> map;  ///< static obstacles (occupancy)
  std::vector<TrackedObstacle> moving;
};

struct NavigatorOptions {
  double robot_radius_m = 3.6;          ///< circumscribed radius of the footprint [m]
  double safety_margin_m = 1.0;         ///< added to the radius when planning and yielding [m]
  double replan_period_s = 2.0;         ///< how often the path is checked and replanned [s]
  double prediction_horizon_s = 6.0;    ///< moving obstacles predicted this far ahead [s]
  double plan_time_s = 0.5;             ///< planner budget per request [s]
  double teleguide_lookahead_m = 25.0;  ///< tele-guidance: corridor checked ahead [m]
  /// Throws std::invalid_argument naming the bad field.
  void validate() const;
};

enum class NavState {
  kFollowing,  ///< following the reference path
  kYielding,   ///< stopped for a moving obstacle predicted on the path
  kNoPath,     ///< controlled stop: no safe path to the goal now
  kDone,       ///< goal reached (guidance says so)
};
const char* to_string(NavState s);

struct NavOutput {
  control::GuidanceOutput guidance;  ///< setpoints (speed 0 when yielding or without a path)
  NavState state = NavState::kFollowing;
  std::string event;          ///< what changed this step (replanned, yielding, no path), else empty
  bool path_changed = false;  ///< the reference path was replaced this step
  std::optional<double> hint_heading;  ///< teleguide: the operator's heading in force [rad]
};

class Navigator {
 public:
  /// Throws ConfigError when the mission cannot be started (e.g. teleguide without hints) and
  /// std::invalid_argument on bad options.
  Navigator(const Scenario& scenario, const control::GuidanceOptions& guidance,
            const NavigatorOptions& options);
  ~Navigator();

  /// One step at time t with the estimate `est` and the current obstacle snapshot.
  NavOutput update(double t, const VehicleState& est, const ObstacleSnapshot& obstacles);

  /// The path being followed (the mission polyline, planned legs, or a planned detour).
  const Path& reference() const;
  int replans() const { return replans_; }

 private:
  bool replan(double t, const Vec2& from, const ObstacleSnapshot& obs, std::string* why);
  std::vector<Vec2> goals_from(size_t leg) const;
  std::optional<std::string> conflict(double t, const Vec2& p, double speed,
                                      const ObstacleSnapshot& obs) const;
  void set_path(Path p);
  /// The reference from p on: p, then the vertices after the current segment.
  Path remaining_path(const Vec2& p) const;
  void update_passed_waypoints(const Vec2& p);

  Scenario scenario_;
  control::GuidanceOptions gopt_;
  NavigatorOptions opt_;
  std::unique_ptr<control::PathGuidance> guidance_;
  std::shared_ptr<const GridMap> checker_map_;  ///< map the checker was built for
  std::unique_ptr<planning::GridCollisionChecker> checker_;
  double next_check_t_ = 0.0;
  int replans_ = 0;
  bool have_path_ = false;
  NavState last_state_ = NavState::kFollowing;
  size_t passed_waypoints_ = 0;  ///< waypoints passed (estimate), for replanning the rest
  size_t last_segment_ = 0;      ///< guidance's current segment
  size_t hint_ = 0;              ///< teleguide: current hint
  bool detour_ = false;          ///< teleguide: following a planned detour
};

}  // namespace vcm::app
