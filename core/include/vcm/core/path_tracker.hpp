// Progress of a vehicle along a reference polyline: the one projection of a pose onto a path
// that guidance, the behaviours and the scoring share. Progress never jumps to a later pass of
// the path that comes near (loops, out-and-back): each update searches from one segment back to
// the segments that start within search_window_m of the previous reference point.
//
// Units SI, world frame ENU; cross-track positive left of the path. Constructor throws
// std::invalid_argument on bad options or a path with fewer than 2 distinct finite points;
// update() does not throw.
#pragma once

#include <algorithm>
#include <cstddef>
#include <vector>

#include "vcm/core/types.hpp"

namespace vcm {

/// Projection of p on the segment [a, b]: the parameter in [0, 1] (0 for a point segment).
inline double project_on_segment(const Vec2& a, const Vec2& b, const Vec2& p) {
  const Vec2 d = b - a;
  const double l2 = d.squaredNorm();
  if (l2 <= 0.0) return 0.0;
  return std::clamp((p - a).dot(d) / l2, 0.0, 1.0);
}

/// The z component of the cross product of two plane vectors.
inline double cross2(const Vec2& a, const Vec2& b) {
  return a.x() * b.y() - a.y() * b.x();
}

struct PathTrackerOptions {
  double goal_tolerance_m = 2.0;  ///< done within this distance of the final point [m], > 0
  /// Arrival: within goal_tolerance_m of the final point and, in addition, within this fraction
  /// of it or with the final point abeam or behind (the projection at the path's end). Stopping
  /// at the tolerance's edge would leave an estimate's error outside it. In (0, 1].
  double arrive_fraction = 0.5;
  /// Every vertex after the first must be passed within goal_tolerance_m, and the projection
  /// never searches past the segment ending at the next vertex to pass (waypoint navigation).
  bool visit_vertices = false;
  double search_window_m = 20.0;  ///< how far past the previous reference to search [m], > 0
  /// Throws std::invalid_argument naming the bad field.
  void validate() const;
};

/// The projection of one pose onto the path.
struct PathProgress {
  Vec2 reference = Vec2::Zero();    ///< closest point on the path (within the search window)
  double s_m = 0.0;                 ///< arc length of the reference [m]
  double cross_track_m = 0.0;       ///< signed distance to the path, positive left of it
  double path_heading = 0.0;        ///< tangent of the path at the reference [rad]
  double heading_error = 0.0;       ///< wrap(path_heading - yaw) [rad]
  double distance_to_goal_m = 0.0;  ///< along the path from the reference [m]
  size_t segment = 0;               ///< index of the current segment
  size_t next_vertex = 1;           ///< with visit_vertices: the next vertex to pass
  bool done = false;                ///< arrived at the final point (arrive_fraction)
};

class PathTracker {
 public:
  /// Drops repeated points. Throws std::invalid_argument (see the file comment); `who` names the
  /// caller in those messages.
  PathTracker(Path path, const PathTrackerOptions& options, const char* who = "PathTracker");

  /// Progress of `pose`; never goes back more than one segment.
  PathProgress update(const Pose2& pose);
  void reset();

  const Path& path() const { return path_; }
  const PathTrackerOptions& options() const { return opt_; }
  /// Cumulative arc length at each vertex [m] (front 0, back the length).
  const std::vector<double>& cumulative_length() const { return cumlen_; }
  double length() const { return cumlen_.back(); }
  /// Point at arc length s along the path, clamped to its ends.
  Vec2 point_at(double s) const;
  /// With visit_vertices: vertices passed so far, excluding the first.
  size_t vertices_visited() const { return next_vertex_ - 1; }

 private:
  Path path_;
  PathTrackerOptions opt_;
  std::vector<double> cumlen_;
  size_t segment_ = 0;
  size_t next_vertex_ = 1;
  double s_ref_ = 0.0;  ///< arc length of the previous reference point [m]
};

}  // namespace vcm
