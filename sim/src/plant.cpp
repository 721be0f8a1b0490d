// The tracked-vehicle plant. Equations, regularisations and sign conventions: docs/PLANT.md.
#include "vcm/sim/plant.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include <Eigen/Cholesky>

#include "vcm/core/units.hpp"

namespace vcm::sim {
namespace {

/// Below `band` gives 0, above rescaled linearly so that 1 stays 1.
double dead_band(double u, double band) {
  return u <= band ? 0.0 : (u - band) / (1.0 - band);
}

/// Backlash of width `band` on a command in [0, 1]: the output moves only when the input is
/// more than band/2 away from it. At the end stops (0 and 1) the play is taken up.
double backlash(double in, double out, double band) {
  if (in <= 0.0 || in >= 1.0) return in;
  const double h = 0.5 * band;
  if (in > out + h) return in - h;
  if (in < out - h) return in + h;
  return out;
}

/// tanh(x / eps) / x, the secant slope of a regularised sign, finite at x = 0.
double tanh_secant(double x, double eps) {
  const double r = x / eps;
  if (std::fabs(r) < 1e-4) return (1.0 - r * r / 3.0) / eps;
  return std::tanh(r) / x;
}

double lag_alpha(double dt, double tau) {
  return tau > 0.0 ? -std::expm1(-dt / tau) : 1.0;
}

}  // namespace

TrackedVehiclePlant::TrackedVehiclePlant(const VehicleParams& params, const World& world)
    : params_(params), world_(world) {
  params_.validate();
  reset(Pose2{});
}

void TrackedVehiclePlant::reset(const Pose2& pose, Gear gear, double t) {
  state_ = PlantState{};
  state_.t = t;
  state_.pose = pose;
  state_.pose.yaw = wrap_angle(pose.yaw);
  state_.z = world_.surface(state_.pose, &state_.roll, &state_.pitch);
  state_.gear = gear;
  // A parked vehicle: idle throttle, brakes fully applied (the safe command).
  cmd_ = DbwCommand::safe_stop(gear);
  throttle_filtered_ = 0.0;
  brake_hyst_l_ = brake_hyst_r_ = 1.0;
  brake_lag_l_ = brake_lag_r_ = 1.0;
  state_.brake_cmd_l = state_.brake_cmd_r = 1.0;
  state_.brake_torque_l = state_.brake_torque_r = params_.max_brake_torque_nm;
  const double w = params_.mass_kg * kGravity * std::cos(state_.pitch) * std::cos(state_.roll);
  state_.normal_load_l = state_.normal_load_r = 0.5 * w;
}

void TrackedVehiclePlant::command(const DbwCommand& cmd) {
  cmd_.throttle = std::isnan(cmd.throttle) ? 0.0 : clamp01(cmd.throttle);
  cmd_.brake_l = std::isnan(cmd.brake_l) ? 1.0 : clamp01(cmd.brake_l);
  cmd_.brake_r = std::isnan(cmd.brake_r) ? 1.0 : clamp01(cmd.brake_r);
  // An out-of-range gear value is ignored (the previous request stands).
  const int g = static_cast<int>(cmd.gear);
  if (g >= -1 && g <= 1) cmd_.gear = cmd.gear;
  if (cmd_.gear != state_.gear && std::fabs(state_.vx) < params_.shift_max_speed_mps) {
    state_.gear = cmd_.gear;
  }
}

void TrackedVehiclePlant::step(double dt) {
  if (!(dt > 0.0 && dt <= 0.01)) {
    throw std::invalid_argument("TrackedVehiclePlant::step: dt = " + std::to_string(dt) +
                                " s; must be in (0, 0.01]");
  }
  const VehicleParams& p = params_;
  PlantState& s = state_;

  // --- Gear: a held request engages once the vehicle is slow enough.
  if (cmd_.gear != s.gear && std::fabs(s.vx) < p.shift_max_speed_mps) s.gear = cmd_.gear;

  // --- Actuators: dead-band, backlash, first-order lags (exact discretisation).
  if (dt != cached_dt_) {
    cached_dt_ = dt;
    alpha_throttle_ = lag_alpha(dt, p.throttle_lag_s);
    alpha_brake_ = lag_alpha(dt, p.brake_lag_s);
  }
  throttle_filtered_ +=
      alpha_throttle_ * (dead_band(cmd_.throttle, p.throttle_deadband) - throttle_filtered_);
  brake_hyst_l_ =
      backlash(dead_band(cmd_.brake_l, p.brake_deadband), brake_hyst_l_, p.brake_hysteresis);
  brake_hyst_r_ =
      backlash(dead_band(cmd_.brake_r, p.brake_deadband), brake_hyst_r_, p.brake_hysteresis);
  brake_lag_l_ += alpha_brake_ * (brake_hyst_l_ - brake_lag_l_);
  brake_lag_r_ += alpha_brake_ * (brake_hyst_r_ - brake_lag_r_);
  const double tb_l = brake_lag_l_ * p.max_brake_torque_nm;
  const double tb_r = brake_lag_r_ * p.max_brake_torque_nm;

  // --- Engine and transmission: constant torque, then constant power, governed near the
  // top speed (on the mean track speed), signed by the gear; open differential: T/2 each.
  const double rs = p.sprocket_radius_m;
  const double omega_mean = 0.5 * (s.omega_l + s.omega_r);
  double torque = 0.0;
  const double dir = static_cast<double>(static_cast<int>(s.gear));
  if (dir != 0.0) {
    const double v_lim = dir > 0.0 ? p.top_speed_mps : p.reverse_speed_mps;
    const double v_dir = dir * rs * omega_mean;
    const double governor = std::clamp((v_lim - v_dir) / (0.1 * v_lim), 0.0, 1.0);
    const double available =
        std::min(p.max_drive_torque_nm, p.engine_power_w / std::max(std::fabs(omega_mean), 1e-6));
    torque = dir * throttle_filtered_ * available * governor;
  }

  // --- Terrain under the vehicle: attitude (from the last pose), soils under each track.
  const double cy = std::cos(s.pose.yaw), sy = std::sin(s.pose.yaw);
  const double cp = std::cos(s.pitch), sp = std::sin(s.pitch);
  const double cr = std::cos(s.roll), sr = std::sin(s.roll);
  const double half_b = 0.5 * p.track_gauge_m;
  const Vec2 centre(s.pose.x, s.pose.y);
  const Vec2 left(-sy, cy);
  const Soil& soil_l = world_.soil_at(centre + half_b * left);
  const Soil& soil_r = world_.soil_at(centre - half_b * left);

  // --- Normal loads: W = m g cos(pitch) cos(roll), roll shifts load to the lower (right) side.
  const double mg = p.mass_kg * kGravity;
  const double w_total = mg * cp * cr;
  const double shift = mg * p.cg_height_m * sr / p.track_gauge_m;
  double w_l = 0.5 * w_total - shift;
  double w_r = 0.5 * w_total + shift;
  if (w_l < 0.0) {
    w_l = 0.0;
    w_r = w_total;
  } else if (w_r < 0.0) {
    w_r = 0.0;
    w_l = w_total;
  }

  // --- Secant (frozen-coefficient) slopes of every dissipative law at the current state:
  // each force is written f = -c(q) * (velocity), c >= 0, and the step is implicit in the
  // velocity with c frozen. Steady states are exact; the step cannot overshoot a sign change.
  const double area = p.track_width_m * p.contact_length_m;
  const double len = p.contact_length_m;
  const double v_l = rs * s.omega_l, v_r = rs * s.omega_r;
  const double vg_l = s.vx - s.wz * half_b, vg_r = s.vx + s.wz * half_b;
  const double den_l = std::max({std::fabs(v_l), std::fabs(vg_l), p.slip_min_speed_mps});
  const double den_r = std::max({std::fabs(v_r), std::fabs(vg_r), p.slip_min_speed_mps});
  const double k_l =
      track_thrust_per_slip(soil_l, (v_l - vg_l) / den_l, w_l, area, len) / den_l;  // [N s/m]
  const double k_r = track_thrust_per_slip(soil_r, (v_r - vg_r) / den_r, w_r, area, len) / den_r;
  const double vf = p.friction_min_speed_mps;
  const double c_roll_l = soil_l.rolling_coeff * w_l * tanh_secant(vg_l, vf);
  const double c_roll_r = soil_r.rolling_coeff * w_r * tanh_secant(vg_r, vf);
  const double c_brake_l = tb_l * tanh_secant(s.omega_l, p.brake_min_speed_radps);
  const double c_brake_r = tb_r * tanh_secant(s.omega_r, p.brake_min_speed_radps);
  const double drag = p.driveline_drag_nm_per_radps;
  // Skid-steer moment (Wong): M_r = (sum mu_t W_side L/4) * mu(R)/mu_max, mu(R) from
  // mu_max/(0.925 + 0.15 R/B), R = |vx/wz|, written smooth in wz: M_r = c_turn * wz.
  const double m_max = 0.25 * len * (soil_l.mu_t * w_l + soil_r.mu_t * w_r);
  constexpr double kTurnEps = 0.02;  // [rad/s], smooths the sign of M_r at wz = 0
  const double c_turn = m_max * p.track_gauge_m /
                        (0.925 * std::fabs(s.wz) * p.track_gauge_m + 0.15 * std::fabs(s.vx) +
                         kTurnEps * p.track_gauge_m);
  const double mu_lat = w_total > 0.0 ? (soil_l.mu_t * w_l + soil_r.mu_t * w_r) / w_total : 0.0;
  const double c_lat = mu_lat * w_total * tanh_secant(s.vy, vf);

  // --- Linearly implicit step of q = (omega_l, omega_r, vx, wz):
  // (M + dt C) q+ = M q + dt f,  C = sum k a a^T + sum c_roll b b^T + diag(brake + drag, turn).
  // Thrust acts through the contact-patch slip velocity a.q = V - V_g, rolling resistance
  // through the ground speed b.q = V_g.
  const double jm = p.sprocket_inertia, m = p.mass_kg, iz = p.yaw_inertia;
  Eigen::Matrix4d a = Eigen::Matrix4d::Zero();
  const Eigen::Vector4d al(rs, 0.0, -1.0, half_b);
  const Eigen::Vector4d ar(0.0, rs, -1.0, -half_b);
  const Eigen::Vector4d bl(0.0, 0.0, 1.0, -half_b);
  const Eigen::Vector4d br(0.0, 0.0, 1.0, half_b);
  a.noalias() += (dt * k_l) * al * al.transpose();
  a.noalias() += (dt * k_r) * ar * ar.transpose();
  a.noalias() += (dt * c_roll_l) * bl * bl.transpose();
  a.noalias() += (dt * c_roll_r) * br * br.transpose();
  a(0, 0) += jm + dt * (c_brake_l + drag);
  a(1, 1) += jm + dt * (c_brake_r + drag);
  a(2, 2) += m;
  a(3, 3) += iz + dt * c_turn;
  const double grade = mg * sp;  // pitch positive nose down: gravity pushes along +x
  Eigen::Vector4d rhs(jm * s.omega_l + dt * 0.5 * torque, jm * s.omega_r + dt * 0.5 * torque,
                      m * s.vx + dt * (grade + m * s.vy * s.wz), iz * s.wz);
  const Eigen::Vector4d q = a.llt().solve(rhs);
  const double ax = (q(2) - s.vx) / dt;
  s.omega_l = q(0);
  s.omega_r = q(1);
  s.vx = q(2);
  s.wz = q(3);
  // Lateral: sliding friction (implicit) + gravity on a side slope + centripetal term.
  const double grav_y = -mg * sr * cp;  // left side up pushes towards -y (downhill)
  s.vy = (m * s.vy + dt * (grav_y - m * s.vx * s.wz)) / (m + dt * c_lat);

  // --- Pose: horizontal projection of the body velocity (R = Rz Ry Rx), semi-implicit.
  const double xdot = s.vx * cp * cy + s.vy * (sr * sp * cy - cr * sy);
  const double ydot = s.vx * cp * sy + s.vy * (sr * sp * sy + cr * cy);
  const double yawdot = s.wz * cr / cp;
  s.pose.x += dt * xdot;
  s.pose.y += dt * ydot;
  s.pose.yaw += dt * yawdot;
  if (s.pose.yaw > kPi) s.pose.yaw -= 2.0 * kPi;
  if (s.pose.yaw <= -kPi) s.pose.yaw += 2.0 * kPi;
  s.t += dt;
  s.z = world_.surface(s.pose, &s.roll, &s.pitch);

  // --- Report.
  s.v_l = rs * s.omega_l;
  s.v_r = rs * s.omega_r;
  s.v_ground_l = s.vx - s.wz * half_b;
  s.v_ground_r = s.vx + s.wz * half_b;
  s.thrust_l = k_l * (s.v_l - s.v_ground_l);
  s.thrust_r = k_r * (s.v_r - s.v_ground_r);
  s.rolling_l = c_roll_l * s.v_ground_l;
  s.rolling_r = c_roll_r * s.v_ground_r;
  s.turn_moment = c_turn * s.wz;
  s.lateral_force = -c_lat * s.vy;
  s.normal_load_l = w_l;
  s.normal_load_r = w_r;
  s.ax = ax;
  constexpr double kSlipMinSpeed = 0.1;  // [m/s] below which the seed's slips are reported as 0
  s.slip_l = std::fabs(s.v_l) < kSlipMinSpeed
                 ? 0.0
                 : std::clamp((s.v_l - s.v_ground_l) / s.v_l, -1.0, 1.0);
  s.slip_r = std::fabs(s.v_r) < kSlipMinSpeed
                 ? 0.0
                 : std::clamp((s.v_r - s.v_ground_r) / s.v_r, -1.0, 1.0);
  s.slip_s = std::fabs(s.vx) < kSlipMinSpeed ? 0.0 : s.vy / s.vx;
  s.drive_torque = torque;
  s.brake_torque_l = tb_l;
  s.brake_torque_r = tb_r;
  s.brake_cmd_l = brake_hyst_l_;
  s.brake_cmd_r = brake_hyst_r_;
}

}  // namespace vcm::sim
