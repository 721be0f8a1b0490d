// Path guidance: from the reference polyline and the current pose to speed and heading setpoints
// (pure pursuit with a lookahead scheduled on speed), slowing before sharp turns and near the goal.
// Units SI, world frame ENU.
#pragma once

#include "vcm/control/controller.hpp"
#include "vcm/core/path_tracker.hpp"
#include "vcm/core/types.hpp"

namespace vcm::control {

struct GuidanceOptions {
  double cruise_speed_mps = 5.0;  ///< desired speed on straight path
  double lookahead_min_m = 5.0;   ///< lookahead at standstill
  double lookahead_time_s = 1.2;  ///< lookahead grows by speed * this
  double lookahead_max_m = 20.0;
  double max_lateral_accel_mps2 = 0.8;  ///< sets the speed through turns
  double decel_mps2 = 0.6;              ///< planned deceleration before turns and the goal
  double min_speed_mps = 0.8;           ///< lowest speed while the goal is not reached
  double goal_tolerance_m = 2.0;        ///< done within this distance of the final point
  double preview_m = 40.0;              ///< how far ahead turns are looked for
  /// Waypoint navigation: every vertex after the first must be passed within goal_tolerance_m
  /// (the lookahead never passes the next unvisited vertex). False: path following, where the
  /// lookahead may cut corners.
  bool visit_vertices = false;
  /// Throws std::invalid_argument naming the bad field.
  void validate() const;
  /// The projection's options: goal tolerance, visit_vertices, and lookahead_max_m as the
  /// search window.
  PathTrackerOptions tracker_options() const;
};

struct GuidanceOutput {
  Setpoints setpoints;
  Vec2 reference = Vec2::Zero();    ///< closest point on the path
  Vec2 lookahead = Vec2::Zero();    ///< pursuit target
  double cross_track_m = 0.0;       ///< signed distance to the path, positive left of it
  double path_heading = 0.0;        ///< tangent of the path at the reference [rad]
  double heading_error = 0.0;       ///< wrap(path_heading - yaw) [rad]
  double distance_to_goal_m = 0.0;  ///< along the path from the reference
  size_t segment = 0;               ///< index of the current segment
  size_t next_vertex = 1;           ///< with visit_vertices: the next vertex to pass
  bool done = false;                ///< within goal tolerance of the final point
};

/// Pure pursuit on `tracker`'s path from the progress `pr` of `pose` (the tracker's last update of
/// that pose), at `speed` [m/s]: the heading, curvature and speed setpoints and the projection.
GuidanceOutput pursue(const PathTracker& tracker, const PathProgress& pr, const Pose2& pose,
                      double speed, const GuidanceOptions& options);

/// A PathTracker and pure pursuit together.
class PathGuidance {
 public:
  /// Throws std::invalid_argument on bad options or a path with fewer than 2 distinct points.
  PathGuidance(Path path, const GuidanceOptions& options);

  /// Guidance for `pose`; progress along the path never goes back more than a segment.
  GuidanceOutput update(const Pose2& pose, double speed);
  void reset() { tracker_.reset(); }
  /// With visit_vertices: vertices passed so far, excluding the first.
  size_t vertices_visited() const { return tracker_.vertices_visited(); }

  const Path& path() const { return tracker_.path(); }
  const GuidanceOptions& options() const { return opt_; }
  const PathTracker& tracker() const { return tracker_; }

 private:
  GuidanceOptions opt_;
  PathTracker tracker_;
};

/// Closest point on the polyline to p, searching all segments: returns segment index and writes
/// the point, the parameter along the path [m] and the signed lateral offset (positive left).
/// Throws std::invalid_argument on a path with fewer than 2 points or a non-finite p.
size_t closest_point_on_path(const Path& path, const Vec2& p, Vec2* point, double* s,
                             double* lateral);

}  // namespace vcm::control
