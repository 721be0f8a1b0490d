// The seed's slip-aware skid-steer kinematic model, used by the estimator and the MPC.
//
// Kept exactly as the seed writes it, except the sign of the yaw rate: the seed has z down,
//   w_z = (V_L(1-i_L) - V_R(1-i_R))/b,
// and in our REP-103 frame (z up, yaw counter-clockwise positive) that is
//   w_z = (V_R(1-i_R) - V_L(1-i_L))/b.
// The rest:
//   V_x = (V_L(1-i_L) + V_R(1-i_R))/2,   V_y = i_s V_x,
//   psi_dot = w_z cos(phi)/cos(theta)    (phi roll, theta pitch),
//   x_dot = V_x cos(psi) - V_y sin(psi), y_dot = V_x sin(psi) + V_y cos(psi).
// Slips: i_L = (V_L - V_P)/V_L, i_R = (V_R - V_Q)/V_R with V_P, V_Q the ground speeds of the
// tracks' contact patches; i_s = V_y/V_x. All three are undefined at standstill: slip_ratio()
// and side_slip() return a status instead of dividing by a near-zero speed.
//
// Units: m, s, rad, m/s. Frames: world ENU for x, y, psi; body for V_x, V_y, w_z.
#pragma once

#include <optional>

#include <Eigen/Core>

namespace vcm {

/// Inputs of the model: track (sprocket) speeds, slips and the attitude.
struct KinematicInput {
  double v_l = 0.0;     ///< left track speed V_L [m/s]
  double v_r = 0.0;     ///< right track speed V_R [m/s]
  double slip_l = 0.0;  ///< i_L [-]
  double slip_r = 0.0;  ///< i_R [-]
  double slip_s = 0.0;  ///< i_s [-]
  double roll = 0.0;    ///< phi [rad]
  double pitch = 0.0;   ///< theta [rad]; |theta| < pi/2
};

/// Body velocity produced by the model.
struct BodyVelocity {
  double vx = 0.0;  ///< [m/s]
  double vy = 0.0;  ///< [m/s]
  double wz = 0.0;  ///< [rad/s], z up
};

/// Pose state [x, y, psi] and its derivative.
using PoseVec = Eigen::Vector3d;

/// Jacobians of the pose derivative f(s, u) with s = [x, y, psi] and
/// u = [V_L, V_R, i_L, i_R, i_s] (roll and pitch are parameters).
struct KinematicJacobians {
  Eigen::Matrix3d df_ds;
  Eigen::Matrix<double, 3, 5> df_du;
};

class SkidSteerKinematics {
 public:
  /// @param track_gauge b, distance between the track centre lines [m]; throws
  /// std::invalid_argument unless finite and > 0.
  explicit SkidSteerKinematics(double track_gauge);

  double track_gauge() const { return b_; }

  /// V_x, V_y, w_z from the seed equations (REP-103 sign of w_z).
  BodyVelocity body_velocity(const KinematicInput& u) const;

  /// [x_dot, y_dot, psi_dot] at pose s.
  PoseVec pose_rate(const PoseVec& s, const KinematicInput& u) const;

  /// Analytic Jacobians of pose_rate with respect to s and u = [V_L, V_R, i_L, i_R, i_s].
  KinematicJacobians jacobians(const PoseVec& s, const KinematicInput& u) const;

  /// One explicit Euler step of length dt [s]; psi is wrapped to (-pi, pi].
  /// If jac is given it receives d s_next / d s (3x3) and d s_next / d u (3x5).
  PoseVec step(const PoseVec& s, const KinematicInput& u, double dt,
               KinematicJacobians* jac = nullptr) const;

  /// Seed slip i = (V - V_ground)/V. Empty when |V| < min_speed (undefined at standstill).
  static std::optional<double> slip_ratio(double track_speed, double ground_speed,
                                          double min_speed = 0.1);
  /// Seed side slip i_s = V_y/V_x. Empty when |V_x| < min_speed.
  static std::optional<double> side_slip(double vx, double vy, double min_speed = 0.1);

  /// Ground speeds of the left and right contact patches for body velocity (V_x, w_z):
  /// V_P = V_x - w_z b/2, V_Q = V_x + w_z b/2.
  void track_ground_speeds(double vx, double wz, double* v_p, double* v_q) const;

 private:
  double b_;
};

}  // namespace vcm
