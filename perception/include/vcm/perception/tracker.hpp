// Tracking of moving obstacles in the laser's obstacle points (part of thread C).
//
// Each laser Observation's obstacle points (class kObstacle, world frame) are binned into cells
// of cluster_cell_m and grouped by 8-connectivity; clusters of at least min_points points and a
// radius up to max_radius_m (people, vehicles; not walls or hedges) are associated with the
// tracks' predicted positions, nearest first, within gate_m. Each track is a constant-velocity
// Kalman filter on the cluster centroid (state x, y, vx, vy; white acceleration noise
// accel_noise_mps2). A track is reported once it has min_hits updates, while it has been seen
// within max_age_s, and as moving when its speed is at least min_speed_mps and at least twice its
// 1-sigma. Static obstacles stay in the grid alone; the navigator also yields to the movers.
//
// The centroid of what the laser sees lies on the side facing the sensor, so a track's position
// is offset towards the vehicle by up to the obstacle's radius; the reported radius covers it.
// Units SI, world frame ENU. Deterministic (no threads, no clocks). validate() and the
// constructor throw std::invalid_argument naming the field.
#pragma once

#include <cstdint>
#include <map>
#include <vector>

#include <Eigen/Core>

#include "vcm/core/types.hpp"
#include "vcm/perception/stages.hpp"

namespace vcm::perception {

struct TrackerOptions {
  double cluster_cell_m = 0.5;     ///< binning for the clusters [m]
  int min_points = 3;              ///< smaller clusters are noise
  double max_radius_m = 3.0;       ///< larger clusters are static structure [m]
  double gate_m = 2.0;             ///< association gate around the prediction [m]
  double accel_noise_mps2 = 0.5;   ///< process noise [m/s^2 per sqrt(Hz)]
  double position_sigma_m = 0.25;  ///< centroid measurement noise [m]
  int min_hits = 4;                ///< updates before a track is reported
  double max_age_s = 0.5;          ///< tracks unseen this long are dropped [s]
  double min_speed_mps = 0.5;      ///< slower tracks are not reported as moving [m/s]
  void validate() const;
};

struct Track {
  uint64_t id = 0;
  double t = 0.0;  ///< time of the state (the last laser observation) [s]
  Vec2 position = Vec2::Zero();
  Vec2 velocity = Vec2::Zero();  ///< [m/s]
  double speed_sigma_mps = 0.0;  ///< 1-sigma of the speed
  double radius_m = 0.0;         ///< the cluster's extent around the centroid
  int hits = 0;
};

class ObstacleTracker {
 public:
  explicit ObstacleTracker(const TrackerOptions& o = {});

  /// One laser observation (others are ignored). Observations must come in time order; an older
  /// one is ignored.
  void update(const Observation& obs);
  /// Confirmed tracks moving at least min_speed_mps at time t (predicted to t).
  std::vector<Track> moving(double t) const;
  /// Every live track, confirmed or not (for tests and logs).
  const std::vector<Track>& tracks() const { return tracks_; }
  const TrackerOptions& options() const { return o_; }

 private:
  TrackerOptions o_;
  std::vector<Track> tracks_;
  std::vector<Eigen::Matrix4d> covs_;  // parallel to tracks_: covariance of (x, y, vx, vy)
  std::map<uint64_t, double> seen_;    // track id -> time of its last update [s]
  uint64_t next_id_ = 1;
  double last_t_ = -1e300;
};

}  // namespace vcm::perception
