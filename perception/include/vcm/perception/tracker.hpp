// Tracking of moving obstacles in the laser's obstacle points (part of thread C).
//
// Each laser Observation's obstacle points (class kObstacle, world frame) are grouped into
// Euclidean clusters (`euclidean_clusters`, cluster_tolerance_m, in the horizontal plane);
// clusters of at least min_points points, a radius up to max_radius_m and not thinner than
// min_aspect (people, vehicles; not walls or hedges, whose partial views slide along them as the
// view changes) are associated with the tracks' predictions, nearest first, within gate_m.
// The laser sees the near side of an object: the centroid of a half circle of radius r lies
// 2r/pi from its centre towards the sensor, and its points reach 1.19 r from that centroid. The
// measured centre is therefore the centroid moved away from the sensor by 2 r_est / pi, with
// r_est = (cluster radius) / 1.19: without this, a tree's centroid slides round it as the
// vehicle drives past and the tree looks like it moves. Each track is a constant-velocity Kalman
// filter on that centre (state x, y, vx, vy; white acceleration noise accel_noise_mps2). A track
// is reported once it has min_hits updates, while updated within max_age_s, and as moving when
// its speed is at least min_speed_mps and at least twice its 1-sigma. Static obstacles stay in
// the grid alone; the navigator also yields to the movers.
//
// Units SI, world frame ENU. Deterministic (no threads, no clocks). validate() and the
// constructor throw std::invalid_argument naming the field.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "vcm/core/types.hpp"
#include "vcm/perception/stages.hpp"

namespace vcm::perception {

struct TrackerOptions {
  double cluster_tolerance_m = 0.6;  ///< Euclidean clustering distance [m]
  int min_points = 3;                ///< smaller clusters are noise
  double max_radius_m = 3.0;         ///< larger clusters are static structure [m]
  double min_aspect = 0.2;           ///< thinner clusters (spread across / along) are walls
  double gate_m = 2.0;               ///< association gate around the prediction [m]
  double accel_noise_mps2 = 0.5;     ///< process noise [m/s^2 per sqrt(Hz)]
  double position_sigma_m = 0.25;    ///< centroid measurement noise [m]
  int min_hits = 6;                  ///< updates before a track is reported
  double max_age_s = 0.5;            ///< tracks unseen this long are dropped [s]
  double min_speed_mps = 0.5;        ///< slower tracks are not reported as moving [m/s]
  void validate() const;
};

struct Track {
  uint64_t id = 0;
  double t = 0.0;          ///< time of the state (the last laser observation) [s]
  double updated_t = 0.0;  ///< time of the last associated cluster [s]
  Vec2 position = Vec2::Zero();
  Vec2 velocity = Vec2::Zero();  ///< [m/s]
  double speed_sigma_mps = 0.0;  ///< 1-sigma of the speed
  double radius_m = 0.0;         ///< the object's estimated radius r_est [m]
  int hits = 0;
};

class ObstacleTracker {
 public:
  explicit ObstacleTracker(const TrackerOptions& o = {});

  /// One laser observation (others are ignored). Observations must come in time order; an older
  /// one is ignored.
  void update(const Observation& obs);
  /// Confirmed tracks moving at least min_speed_mps, predicted to time t [s]; none that was
  /// last updated more than max_age_s before t.
  std::vector<Track> moving(double t) const;
  /// Drops every track (e.g. after the pose estimate was re-initialised).
  void reset();
  /// Every live track, confirmed or not (for tests and logs).
  const std::vector<Track>& tracks() const { return tracks_; }
  const TrackerOptions& options() const { return o_; }

 private:
  TrackerOptions o_;
  std::vector<Track> tracks_;
  std::vector<Eigen::Matrix4d> covs_;  // parallel to tracks_: covariance of (x, y, vx, vy)
  uint64_t next_id_ = 1;
  double last_t_ = -1e300;
};

}  // namespace vcm::perception
