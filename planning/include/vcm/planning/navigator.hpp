// The semi-autonomous behaviours (DESIGN.md section 1): waypoint navigation with planned legs,
// path following, point seeking, tele-guidance, and dynamic obstacle avoidance (replanning
// around the map's obstacles, yielding to moving obstacles predicted at constant velocity, a
// controlled stop while no safe path exists). Runs on the estimate and an obstacle snapshot; says
// what to drive: a reference path with the estimate's progress along it (for guidance), or a
// heading and speed to hold (tele-guidance), and whether to stop.
//
// Planning uses the deterministic grid planner ("astar": 8-connected A* without corner cutting,
// then exact shortcutting) so that runs stay reproducible; legs whose straight line is free are
// kept straight. Units SI, world frame ENU.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "vcm/core/grid_map.hpp"
#include "vcm/core/mission.hpp"
#include "vcm/core/path_tracker.hpp"
#include "vcm/core/types.hpp"

namespace vcm::planning {

class GridCollisionChecker;

/// A moving obstacle as perception (or the truth oracle) reports it.
struct TrackedObstacle {
  Vec2 position = Vec2::Zero();
  Vec2 velocity = Vec2::Zero();  ///< [m/s]
  double radius_m = 1.0;
};

/// What the navigator knows of the world at one instant.
struct ObstacleSnapshot {
  std::shared_ptr<const GridMap> map;  ///< static obstacles (occupancy); null: none known
  std::vector<TrackedObstacle> moving;
};

struct NavigatorOptions {
  double robot_radius_m = 3.6;          ///< circumscribed radius of the footprint [m]
  double safety_margin_m = 1.0;         ///< added to the radius when planning and yielding [m]
  double replan_period_s = 2.0;         ///< how often the path is checked and replanned [s]
  double prediction_horizon_s = 6.0;    ///< moving obstacles predicted this far ahead [s]
  double plan_time_s = 0.5;             ///< planner budget per request [s]
  double teleguide_lookahead_m = 25.0;  ///< tele-guidance: corridor checked ahead [m]
  double teleguide_clear_m = 3.0;       ///< a detour ends this far past the blocked stretch [m]
  double escape_radius_m = 6.0;         ///< start inside the margin: nearest free point within [m]
  /// The reference path's projection window (the guidance's lookahead_max_m) [m].
  double search_window_m = 20.0;
  /// Throws std::invalid_argument naming the bad field.
  void validate() const;
};

enum class NavState {
  kFollowing,  ///< following the reference path, or holding the operator's heading
  kYielding,   ///< stopped for a moving obstacle predicted on the path
  kNoPath,     ///< controlled stop: no safe path to the goal now
  kDone,       ///< goal reached, or the last hint asks for a stop and the vehicle stands
};
const char* to_string(NavState s);

/// The behaviour's decision for one step.
struct NavOutput {
  NavState state = NavState::kFollowing;
  std::string event;          ///< what changed this step (replanned, yielding, no path), else empty
  bool path_changed = false;  ///< the reference path was replaced this step
  /// true: guidance pursues reference() from `progress`; false: hold `heading` at `speed_mps`.
  bool follow_path = false;
  PathProgress progress;   ///< the estimate on the reference (follow_path)
  double heading = 0.0;    ///< to hold [rad] (!follow_path)
  double speed_mps = 0.0;  ///< to hold [m/s] (!follow_path)
  /// true: the speed setpoint is 0 whatever guidance says (yielding, no path).
  bool stop = false;
  std::string reason;                  ///< why the vehicle stops (with stop), else empty
  std::optional<double> hint_heading;  ///< teleguide: the operator's heading in force [rad]
};

class Navigator {
 public:
  /// The speed that guidance will ask for on the reference path at this progress, for the
  /// yielding prediction (how soon the vehicle gets where a moving obstacle will be).
  using SpeedProfile =
      std::function<double(const PathTracker&, const PathProgress&, const VehicleState&)>;

  /// `start` begins the mission polyline. Throws std::invalid_argument on bad options or a
  /// mission that fails Mission::validate().
  Navigator(const Mission& mission, const Pose2& start, const NavigatorOptions& options,
            SpeedProfile speed_profile);
  ~Navigator();

  /// One step at time t with the estimate `est` (valid) and the current obstacle snapshot.
  NavOutput update(double t, const VehicleState& est, const ObstacleSnapshot& obstacles);

  /// The path being followed (the mission polyline, planned legs, or a planned detour); empty
  /// before the first update.
  const Path& reference() const;
  /// The tracker of reference() (null before the first path).
  const PathTracker* tracker() const { return tracker_.get(); }
  /// Changes whenever reference() is replaced.
  uint64_t revision() const { return revision_; }
  int replans() const { return replans_; }
  /// Check the path against the map now (a stop or a loss of the estimate may have moved the
  /// vehicle off its plan).
  void request_replan() { force_check_ = true; }
  const Mission& mission() const { return mission_; }

 private:
  bool replan(double t, const Vec2& from, std::string* why);
  std::vector<Vec2> goals_from(size_t leg) const;
  std::optional<std::string> conflict(const Vec2& p, double speed,
                                      const ObstacleSnapshot& obs) const;
  /// joined_start: the first leg joins a plan that starts at the nearest free point.
  void set_path(Path p, bool joined_start = false);
  /// The reference from p on: p, then the vertices after the current segment.
  Path remaining_path(const Vec2& p) const;
  void update_passed_waypoints(const Vec2& p);
  /// The reference ahead of p is blocked (a leading stretch inside the margin excepted).
  bool blocked_ahead(const Vec2& p) const;
  /// p when it is free, else the nearest free point within escape_radius_m, else nothing.
  std::optional<Vec2> free_start(const Vec2& p) const;
  /// Tele-guidance: plans around what blocks the heading `h` from p; true when planned.
  bool plan_detour(double t, const VehicleState& est, double h, std::string* why);
  void teleguide(double t, const VehicleState& est, NavOutput* out, std::string* why);
  void follow(double t, const VehicleState& est, NavOutput* out, std::string* why);

  Mission mission_;
  Pose2 start_;
  NavigatorOptions opt_;
  PathTrackerOptions topt_;
  SpeedProfile speed_profile_;
  std::unique_ptr<PathTracker> tracker_;
  uint64_t revision_ = 0;
  std::shared_ptr<const GridMap> checker_map_;  ///< map the checker was built for
  std::unique_ptr<GridCollisionChecker> checker_;
  double next_check_t_ = 0.0;
  double retry_t_ = 0.0;       ///< teleguide: when to try a detour again after none was found
  bool tried_ = false;         ///< a first plan has been tried
  bool joined_start_ = false;  ///< the reference's first leg leads out of the margin
  bool force_check_ = false;
  int replans_ = 0;
  bool have_path_ = false;
  NavState last_state_ = NavState::kFollowing;
  size_t passed_waypoints_ = 0;  ///< waypoints passed (estimate), for replanning the rest
  size_t last_segment_ = 0;      ///< the tracker's current segment
  size_t hint_ = 0;              ///< teleguide: current hint
  bool detour_ = false;          ///< teleguide: following a planned detour
};

}  // namespace vcm::planning
