// Core value types shared by every module.
// Frames: world ENU (x east, y north, z up), body x forward, y left, z up (REP-103); yaw is
// counter-clockwise positive from world x. Roll is positive left side up, pitch positive nose down
// (right-hand rotations about body x and y). SI units: m, s, rad, m/s, rad/s.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace vcm {

using Vec2 = Eigen::Vector2d;

/// Planar pose in the world frame [m, m, rad].
struct Pose2 {
  double x = 0.0;
  double y = 0.0;
  double yaw = 0.0;
};

/// Drive-by-wire gear. The numeric value is the sign of the drive direction.
enum class Gear : int8_t { kReverse = -1, kNeutral = 0, kForward = 1 };

/// "R", "N", "F".
const char* to_string(Gear g);

/// One drive-by-wire command. Throttle and brakes are fractions in [0, 1].
struct DbwCommand {
  double throttle = 0.0;
  double brake_l = 1.0;
  double brake_r = 1.0;
  Gear gear = Gear::kNeutral;

  /// Full brakes, idle throttle, gear unchanged: the safe command.
  static DbwCommand safe_stop(Gear gear = Gear::kNeutral) { return {0.0, 1.0, 1.0, gear}; }
  /// True when every field is finite and in range.
  bool valid() const;
};

/// The vehicle state as the controllers see it (an estimate, or the truth when scoring).
/// Velocities are in the body frame. Slips follow the seed: i = (V - V_ground)/V per track,
/// i_s = V_y / V_x.
struct VehicleState {
  double t = 0.0;       ///< time of validity [s]
  Pose2 pose;           ///< world pose
  double vx = 0.0;      ///< body forward speed [m/s]
  double vy = 0.0;      ///< body lateral speed [m/s]
  double wz = 0.0;      ///< body yaw rate [rad/s]
  double roll = 0.0;    ///< [rad], positive left side up
  double pitch = 0.0;   ///< [rad], positive nose down
  double v_l = 0.0;     ///< left track (sprocket) speed [m/s]
  double v_r = 0.0;     ///< right track (sprocket) speed [m/s]
  double slip_l = 0.0;  ///< left track slip i_L [-]
  double slip_r = 0.0;  ///< right track slip i_R [-]
  double slip_s = 0.0;  ///< side slip i_s [-]
  /// 1-sigma of the position error, the larger of east and north [m]; 0 when exact (truth) or
  /// not known.
  double position_sigma_m = 0.0;
  /// Covariance of the pose error (x, y, yaw), upper triangle row by row: xx, xy, x_yaw, yy,
  /// y_yaw, yaw_yaw [m^2, m^2, m rad, m^2, m rad, rad^2]; all 0 when exact (truth) or not known.
  std::array<double, 6> pose_cov{};
  bool valid = false;  ///< false when the estimate is lost or not initialised
};

/// A polyline path in world coordinates [m].
struct Path {
  std::vector<Vec2> points;

  bool empty() const { return points.empty(); }
  /// Total length [m].
  double length() const;
};

/// Simulated (or real) time. Only the runtime advances it.
class Clock {
 public:
  double now() const { return t_; }
  void advance(double dt) { t_ += dt; }
  void reset(double t = 0.0) { t_ = t; }

 private:
  double t_ = 0.0;
};

}  // namespace vcm
