#include "vcm/core/kinematic_model.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include "vcm/core/units.hpp"

namespace vcm {

SkidSteerKinematics::SkidSteerKinematics(double track_gauge) : b_(track_gauge) {
  if (!std::isfinite(track_gauge) || track_gauge <= 0.0) {
    throw std::invalid_argument("SkidSteerKinematics: track_gauge must be finite and > 0, got " +
                                std::to_string(track_gauge));
  }
}

BodyVelocity SkidSteerKinematics::body_velocity(const KinematicInput& u) const {
  const double gl = u.v_l * (1.0 - u.slip_l);  // V_P, ground speed of the left track
  const double gr = u.v_r * (1.0 - u.slip_r);  // V_Q
  BodyVelocity v;
  v.vx = 0.5 * (gl + gr);
  v.wz = (gr - gl) / b_;  // REP-103 (z up); the seed's z-down form has the opposite sign
  v.vy = u.slip_s * v.vx;
  return v;
}

PoseVec SkidSteerKinematics::pose_rate(const PoseVec& s, const KinematicInput& u) const {
  const BodyVelocity v = body_velocity(u);
  const double c = std::cos(s[2]), sn = std::sin(s[2]);
  const double att = std::cos(u.roll) / std::cos(u.pitch);
  return PoseVec(v.vx * c - v.vy * sn, v.vx * sn + v.vy * c, v.wz * att);
}

KinematicJacobians SkidSteerKinematics::jacobians(const PoseVec& s, const KinematicInput& u) const {
  const BodyVelocity v = body_velocity(u);
  const double c = std::cos(s[2]), sn = std::sin(s[2]);
  const double att = std::cos(u.roll) / std::cos(u.pitch);
  KinematicJacobians j;
  j.df_ds.setZero();
  j.df_ds(0, 2) = -v.vx * sn - v.vy * c;
  j.df_ds(1, 2) = v.vx * c - v.vy * sn;

  // Partials of (vx, vy, wz) with respect to u = [V_L, V_R, i_L, i_R, i_s].
  const double dvx[5] = {0.5 * (1.0 - u.slip_l), 0.5 * (1.0 - u.slip_r), -0.5 * u.v_l, -0.5 * u.v_r,
                         0.0};
  const double dwz[5] = {-(1.0 - u.slip_l) / b_, (1.0 - u.slip_r) / b_, u.v_l / b_, -u.v_r / b_,
                         0.0};
  for (int k = 0; k < 5; ++k) {
    const double dvy = u.slip_s * dvx[k] + (k == 4 ? v.vx : 0.0);
    j.df_du(0, k) = dvx[k] * c - dvy * sn;
    j.df_du(1, k) = dvx[k] * sn + dvy * c;
    j.df_du(2, k) = dwz[k] * att;
  }
  return j;
}

PoseVec SkidSteerKinematics::step(const PoseVec& s, const KinematicInput& u, double dt,
                                  KinematicJacobians* jac) const {
  PoseVec next = s + dt * pose_rate(s, u);
  next[2] = wrap_angle(next[2]);
  if (jac) {
    KinematicJacobians j = jacobians(s, u);
    jac->df_ds = Eigen::Matrix3d::Identity() + dt * j.df_ds;
    jac->df_du = dt * j.df_du;
  }
  return next;
}

std::optional<double> SkidSteerKinematics::slip_ratio(double track_speed, double ground_speed,
                                                      double min_speed) {
  if (!std::isfinite(track_speed) || !std::isfinite(ground_speed) ||
      std::abs(track_speed) < min_speed) {
    return std::nullopt;
  }
  return (track_speed - ground_speed) / track_speed;
}

std::optional<double> SkidSteerKinematics::side_slip(double vx, double vy, double min_speed) {
  if (!std::isfinite(vx) || !std::isfinite(vy) || std::abs(vx) < min_speed) return std::nullopt;
  return vy / vx;
}

void SkidSteerKinematics::track_ground_speeds(double vx, double wz, double* v_p,
                                              double* v_q) const {
  *v_p = vx - wz * 0.5 * b_;
  *v_q = vx + wz * 0.5 * b_;
}

}  // namespace vcm
