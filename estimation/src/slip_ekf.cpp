#include "vcm/estimation/slip_ekf.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>
#include <string>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include "vcm/core/units.hpp"
#include "vcm/core/validate.hpp"

namespace vcm::estimation {
namespace {

std::string num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

// The messages are "SlipEkfOptions.field must be ..., got v", not check::Fields'
// "Type.field: ...".
void require(bool ok, const char* field, const std::string& what, double v) {
  if (!ok) {
    throw std::invalid_argument(std::string("SlipEkfOptions.") + field + " must be " + what +
                                ", got " + num(v));
  }
}
void positive(const char* field, double v) {
  require(check::positive(v), field, "finite and > 0", v);
}
void non_negative(const char* field, double v) {
  require(check::nonnegative(v), field, "finite and >= 0", v);
}

bool is_slip(int i) {
  return i == kSlipL || i == kSlipR || i == kSlipS;
}

}  // namespace

void SlipEkfOptions::validate() const {
  positive("track_gauge_m", track_gauge_m);
  positive("sprocket_radius_m", sprocket_radius_m);
  positive("counts_per_rev", counts_per_rev);
  non_negative("position_noise", position_noise);
  non_negative("position_noise_per_speed", position_noise_per_speed);
  non_negative("slip_mean_walk", slip_mean_walk);
  non_negative("slip_mean_walk_with_accel", slip_mean_walk_with_accel);
  non_negative("slip_mean_walk_per_accel", slip_mean_walk_per_accel);
  non_negative("slip_accel_deadband", slip_accel_deadband);
  non_negative("slip_mean_walk_per_slip", slip_mean_walk_per_slip);
  non_negative("slip_diff_walk", slip_diff_walk);
  require(check::in_range(slip_turn_rise, 0.0, 0.5), "slip_turn_rise", "finite and in [0, 0.5]",
          slip_turn_rise);
  positive("slip_turn_rise_min_slip", slip_turn_rise_min_slip);
  non_negative("slip_track_accel_walk", slip_track_accel_walk);
  non_negative("side_slip_walk", side_slip_walk);
  non_negative("slip_mean_walk_per_accel_dr", slip_mean_walk_per_accel_dr);
  non_negative("slip_track_accel_walk_dr", slip_track_accel_walk_dr);
  non_negative("side_slip_walk_dr", side_slip_walk_dr);
  non_negative("gyro_noise_density", gyro_noise_density);
  non_negative("gyro_bias_walk", gyro_bias_walk);
  non_negative("attitude_walk", attitude_walk);
  non_negative("accel_noise_density", accel_noise_density);
  non_negative("accel_vibration_density_per_mps", accel_vibration_density_per_mps);
  non_negative("accel_bias_walk", accel_bias_walk);
  positive("initial_accel_bias_sigma_mps2", initial_accel_bias_sigma_mps2);
  positive("accel_bias_max_mps2", accel_bias_max_mps2);
  positive("speed_link_sigma_mps", speed_link_sigma_mps);
  positive("lateral_accel_model_sigma_mps2", lateral_accel_model_sigma_mps2);
  positive("gyro_sigma_radps", gyro_sigma_radps);
  non_negative("yaw_rate_model_sigma_radps", yaw_rate_model_sigma_radps);
  positive("attitude_sigma_rad", attitude_sigma_rad);
  positive("gnss_velocity_sigma_mps", gnss_velocity_sigma_mps);
  positive("sigma_gps_m", sigma_gps_m);
  positive("sigma_dgps_m", sigma_dgps_m);
  positive("sigma_rtk_float_m", sigma_rtk_float_m);
  positive("sigma_rtk_fixed_m", sigma_rtk_fixed_m);
  positive("gnss_sigma_floor_m", gnss_sigma_floor_m);
  if (!(gnss_bias_fraction >= 0.0 && gnss_bias_fraction < 1.0)) {
    throw std::invalid_argument("SlipEkfOptions.gnss_bias_fraction: must be in [0, 1)");
  }
  positive("gnss_bias_tau_s", gnss_bias_tau_s);
  require(check::finite(slip_min) && slip_min >= -10.0 && slip_min < 0.0, "slip_min",
          "finite and in [-10, 0)", slip_min);
  require(check::positive(slip_max) && slip_max <= 1.0, "slip_max", "finite and in (0, 1]",
          slip_max);
  require(check::positive(side_slip_max) && side_slip_max <= 1.0, "side_slip_max",
          "finite and in (0, 1]", side_slip_max);
  positive("gyro_bias_max_radps", gyro_bias_max_radps);
  require(check::positive(attitude_max_rad) && attitude_max_rad < 1.5, "attitude_max_rad",
          "in (0, 1.5)", attitude_max_rad);
  non_negative("slip_hold_speed_mps", slip_hold_speed_mps);
  non_negative("free_track_speed_mps", free_track_speed_mps);
  require(check::nonnegative(free_track_ratio) && free_track_ratio < 1.0, "free_track_ratio",
          "in [0, 1)", free_track_ratio);
  require(check::finite(free_track_slide_slip) && std::abs(free_track_slide_slip) <= 1.0,
          "free_track_slide_slip", "in [-1, 1]", free_track_slide_slip);
  require(check::finite(gate_probability) && gate_probability > 0.5 && gate_probability < 1.0,
          "gate_probability", "in (0.5, 1)", gate_probability);
  require(gate_force_after >= 1, "gate_force_after", ">= 1", gate_force_after);
  if (initial_yaw) {
    require(check::finite(*initial_yaw), "initial_yaw", "finite (or empty)", *initial_yaw);
  }
  positive("initial_yaw_sigma_rad", initial_yaw_sigma_rad);
  positive("course_yaw_sigma_rad", course_yaw_sigma_rad);
  positive("initial_slip_sigma", initial_slip_sigma);
  positive("initial_side_slip_sigma", initial_side_slip_sigma);
  positive("initial_gyro_bias_sigma_radps", initial_gyro_bias_sigma_radps);
  positive("initial_attitude_sigma_rad", initial_attitude_sigma_rad);
  require(check::positive(max_step_s) && max_step_s <= 0.1, "max_step_s", "in (0, 0.1] s",
          max_step_s);
}

double chi2_quantile(double p, int dof) {
  if (!(p > 0.0 && p < 1.0)) throw std::invalid_argument("chi2_quantile: p must be in (0, 1)");
  if (dof == 2) return -2.0 * std::log(1.0 - p);
  if (dof != 1) throw std::invalid_argument("chi2_quantile: dof must be 1 or 2");
  // X = Z^2: P(|Z| <= z) = erf(z/sqrt(2)) = p. Bisection on the monotone erf.
  double lo = 0.0, hi = 40.0;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (std::erf(mid / std::sqrt(2.0)) < p ? lo : hi) = mid;
  }
  const double z = 0.5 * (lo + hi);
  return z * z;
}

SlipEkf::SlipEkf(const SlipEkfOptions& options)
    : opt_((options.validate(), options)), kin_(options.track_gauge_m) {
  gate1_ = chi2_quantile(opt_.gate_probability, 1);
  gate2_ = chi2_quantile(opt_.gate_probability, 2);
}

EkfState SlipEkf::initial_state(double t, double x, double y, double pos_sigma, double yaw,
                                double yaw_sigma, double roll, double pitch) const {
  EkfState s;
  s.t = t;
  s.x.setZero();
  s.x[kX] = x;
  s.x[kY] = y;
  s.x[kYaw] = wrap_angle(yaw);
  s.x[kRoll] = roll;
  s.x[kPitch] = pitch;
  clamp(s.x);
  s.P.setZero();
  s.P(kX, kX) = s.P(kY, kY) = pos_sigma * pos_sigma;
  s.P(kYaw, kYaw) = yaw_sigma * yaw_sigma;
  if (opt_.estimate_slips) {
    s.P(kSlipL, kSlipL) = s.P(kSlipR, kSlipR) = opt_.initial_slip_sigma * opt_.initial_slip_sigma;
    s.P(kSlipS, kSlipS) = opt_.initial_side_slip_sigma * opt_.initial_side_slip_sigma;
  }
  s.P(kGyroBias, kGyroBias) =
      opt_.initial_gyro_bias_sigma_radps * opt_.initial_gyro_bias_sigma_radps;
  s.P(kRoll, kRoll) = s.P(kPitch, kPitch) =
      opt_.initial_attitude_sigma_rad * opt_.initial_attitude_sigma_rad;
  // The speed is unknown until the speed link ties it to the tracks (the first encoder
  // interval); the biases start at zero.
  s.P(kSpeed, kSpeed) = kInitialSpeedVariance;
  s.P(kAccelBiasX, kAccelBiasX) = s.P(kAccelBiasY, kAccelBiasY) =
      opt_.initial_accel_bias_sigma_mps2 * opt_.initial_accel_bias_sigma_mps2;
  // The position is the fix's: its error is minus the fix's bias and white error.
  reset_gnss_bias(s, opt_.gnss_bias_fraction * pos_sigma);
  for (int a = 0; a < 2; ++a)
    s.P(kX + a, kGnssBiasE + a) = s.P(kGnssBiasE + a, kX + a) =
        -s.P(kGnssBiasE + a, kGnssBiasE + a);
  return s;
}

void SlipEkf::reset_gnss_bias(EkfState& s, double sigma) const {
  s.gnss_bias_sigma = sigma;
  for (int a = 0; a < 2; ++a) {
    const int i = kGnssBiasE + a;
    s.x[i] = 0.0;
    s.P.row(i).setZero();
    s.P.col(i).setZero();
    s.P(i, i) = sigma * sigma;
  }
}

int SlipEkf::free_track(const EkfInput& u) const {
  const double vf = opt_.free_track_speed_mps;
  if (!opt_.estimate_slips || !(vf > 0.0)) return -1;
  const double al = std::abs(u.v_l), ar = std::abs(u.v_r);
  if (ar >= vf && al < std::max(vf, opt_.free_track_ratio * ar)) return 0;
  if (al >= vf && ar < std::max(vf, opt_.free_track_ratio * al)) return 1;
  return -1;
}

int SlipEkf::free_track(const EkfState& s, const EkfInput& u) const {
  const int rule = free_track(u);
  if (rule < 0 || opt_.free_track_slide_slip >= 1.0) return rule;  // 1: the ratio alone
  const double v = rule == 0 ? u.v_l : u.v_r;
  if (s.free == rule || std::abs(v) < opt_.free_track_speed_mps) return rule;
  double sl, sr;
  track_slips(s, u, &sl, &sr);
  return (rule == 0 ? sl : sr) < opt_.free_track_slide_slip ? rule : -1;
}

void SlipEkf::effective_slips(const StateVec& x, int free, const EkfInput& u, double* slip_l,
                              double* slip_r, Eigen::Matrix2d* E) const {
  const double bl = x[kSlipL], br = x[kSlipR];
  double rise = 0.0, dr_dl = 0.0, dr_dr = 0.0;
  const double v0 = opt_.slip_hold_speed_mps;
  const bool moving = std::abs(u.v_l) >= v0 && std::abs(u.v_r) >= v0 && free < 0;
  if (opt_.estimate_slips && opt_.slip_turn_rise > 0.0 && moving) {
    const double m = 0.5 * (bl + br), d = br - bl;
    // c = h / m; below the floor c fades linearly to 0 at m = 0 (no thrust: no curvature to
    // climb), so c = h m / floor^2 there. |rise| <= |m|.
    const double h = opt_.slip_turn_rise, floor = opt_.slip_turn_rise_min_slip;
    const bool above = std::abs(m) >= floor;
    const double c = above ? h / m : h * m / (floor * floor);
    rise = c * d * d;
    double dr_dd = 2.0 * c * d;
    double dr_dm = above ? -rise / m : h * d * d / (floor * floor);
    if (std::abs(rise) > std::abs(m)) {
      rise = m;
      dr_dd = 0.0;
      dr_dm = 1.0;
    }
    dr_dl = 0.5 * dr_dm - dr_dd;
    dr_dr = 0.5 * dr_dm + dr_dd;
  }
  const double l = bl + rise, r = br + rise;
  *slip_l = std::clamp(l, opt_.slip_min, opt_.slip_max);
  *slip_r = std::clamp(r, opt_.slip_min, opt_.slip_max);
  if (E) {
    *E << 1.0 + dr_dl, dr_dr, dr_dl, 1.0 + dr_dr;
    if (*slip_l != l) E->row(0).setZero();
    if (*slip_r != r) E->row(1).setZero();
  }
}

KinematicInput SlipEkf::model_input(const EkfState& s, const EkfInput& u, Eigen::Vector2d* eff,
                                    Eigen::Matrix2d* E) const {
  KinematicInput ki;
  ki.v_l = u.v_l;
  ki.v_r = u.v_r;
  effective_slips(s.x, s.free, u, &ki.slip_l, &ki.slip_r, E);
  if (eff) *eff = Eigen::Vector2d(ki.slip_l, ki.slip_r);
  ki.slip_s = s.x[kSlipS];
  ki.roll = s.x[kRoll];
  ki.pitch = s.x[kPitch];
  // Rigid body: V_Q - V_P = w_z b, with w_z = w_g - b_g from the gyro.
  const double wb = (u.gyro - s.x[kGyroBias]) * kin_.track_gauge();
  const int free = s.free;
  if (free == 0) {
    ki.v_l = u.v_r * (1.0 - ki.slip_r) - wb;
    ki.slip_l = 0.0;
  } else if (free == 1) {
    ki.v_r = u.v_l * (1.0 - ki.slip_l) + wb;
    ki.slip_r = 0.0;
  }
  return ki;
}

BodyVelocity SlipEkf::body_velocity(const EkfState& s, const EkfInput& u) const {
  return kin_.body_velocity(model_input(s, u));
}

void SlipEkf::track_slips(const EkfState& s, const EkfInput& u, double* slip_l,
                          double* slip_r) const {
  Eigen::Vector2d eff;
  const KinematicInput ki = model_input(s, u, &eff);
  const double v0 = opt_.slip_hold_speed_mps;
  auto report = [&](double v, double patch, double state, bool free) {
    if (!(std::abs(v) >= v0)) return 0.0;
    return std::clamp(free ? (v - patch) / v : state, -1.0, 1.0);
  };
  const int free = s.free;
  *slip_l = report(u.v_l, ki.v_l, eff[0], free == 0);
  *slip_r = report(u.v_r, ki.v_r, eff[1], free == 1);
}

Eigen::Vector2d SlipEkf::ground_velocity(const EkfState& s, const EkfInput& u,
                                         Eigen::Matrix<double, 2, kStateDim>* J,
                                         Eigen::Matrix2d* G) const {
  Eigen::Vector2d eff;
  Eigen::Matrix2d E;
  const KinematicInput ki = model_input(s, u, &eff, &E);
  const PoseVec pose(s.x[kX], s.x[kY], s.x[kYaw]);
  const PoseVec rate = kin_.pose_rate(pose, ki);
  const KinematicJacobians j = kin_.jacobians(pose, ki);
  const double cth = opt_.project_on_slope ? std::cos(ki.pitch) : 1.0;
  const double sth = opt_.project_on_slope ? std::sin(ki.pitch) : 0.0;
  const double b = kin_.track_gauge();
  const int free = s.free;
  const double el = eff[0], er = eff[1];
  J->setZero();
  for (int r = 0; r < 2; ++r) {
    (*J)(r, kYaw) = cth * j.df_ds(r, 2);
    (*J)(r, kSlipS) = cth * j.df_du(r, 4);
    (*J)(r, kPitch) = -sth * rate[r];
    Eigen::RowVector2d d_eff(0.0, 0.0);  // with respect to the effective [i_L, i_R]
    if (free == 0) {                     // V_P = V_R (1 - i_R) - (w_g - b_g) b
      d_eff[1] = cth * (j.df_du(r, 3) - u.v_r * j.df_du(r, 0));
      (*J)(r, kGyroBias) = cth * b * j.df_du(r, 0);
    } else if (free == 1) {  // V_Q = V_L (1 - i_L) + (w_g - b_g) b
      d_eff[0] = cth * (j.df_du(r, 2) - u.v_l * j.df_du(r, 1));
      (*J)(r, kGyroBias) = -cth * b * j.df_du(r, 1);
    } else {
      d_eff << cth * j.df_du(r, 2), cth * j.df_du(r, 3);
    }
    const Eigen::RowVector2d d_state = d_eff * E;
    (*J)(r, kSlipL) = d_state[0];
    (*J)(r, kSlipR) = d_state[1];
    if (G) {
      double gl = j.df_du(r, 0), gr = j.df_du(r, 1);
      if (free == 0) {
        gr += (1.0 - er) * gl;
        gl = 0.0;
      } else if (free == 1) {
        gl += (1.0 - el) * gr;
        gr = 0.0;
      }
      (*G)(r, 0) = cth * gl;
      (*G)(r, 1) = cth * gr;
    }
  }
  return Eigen::Vector2d(cth * rate[0], cth * rate[1]);
}

void SlipEkf::set_free_track(EkfState& s, const EkfInput& u, int free) const {
  if (!opt_.estimate_slips) free = -1;
  if (s.free >= 0 && s.free != free) {
    // Track s.free stops being free: its held slip is stale; restart it from its patch speed
    // (the rigid body's, under the assignment that ends).
    const int i = s.free == 0 ? kSlipL : kSlipR;
    const double v = s.free == 0 ? u.v_l : u.v_r;
    if (v != 0.0 && std::abs(v) >= opt_.slip_hold_speed_mps) {
      const KinematicInput ki = model_input(s, u);
      const double patch = s.free == 0 ? ki.v_l : ki.v_r;
      const double target = std::clamp((v - patch) / v, opt_.slip_min, opt_.slip_max);
      // The state is the base slip: base = target - rise, with the rise taken at base =
      // target (one step: iterating can run away where the rise is capped).
      s.x[i] = target;
      double el = 0.0, er = 0.0;
      effective_slips(s.x, free, u, &el, &er);
      s.x[i] = std::clamp(2.0 * target - (i == kSlipL ? el : er), opt_.slip_min, opt_.slip_max);
      s.P.row(i).setZero();
      s.P.col(i).setZero();
      s.P(i, i) = opt_.initial_slip_sigma * opt_.initial_slip_sigma;
    }
  }
  s.free = free;
}

void SlipEkf::predict(EkfState& s, const EkfInput& u, double dt) const {
  if (!(dt > 0.0)) return;
  if (!opt_.free_track_by_gnss) {
    // Speed rule. A track that stops being free is restarted only if it would still be free
    // were it stopped (the other track still fast): else its held slip is kept.
    const int free = free_track(u);
    EkfInput was = u;
    if (s.free == 0) was.v_l = 0.0;
    if (s.free == 1) was.v_r = 0.0;
    if (s.free >= 0 && s.free != free && free_track(was) == s.free) set_free_track(s, u, free);
    s.free = free;
  }
  const int n = std::max(1, static_cast<int>(std::ceil(dt / opt_.max_step_s - 1e-9)));
  const double h = dt / n;
  for (int i = 0; i < n; ++i) step(s, u, h);
  s.t += dt;
}

void SlipEkf::step(EkfState& s, const EkfInput& u, double h) const {
  StateVec& x = s.x;
  Eigen::Matrix<double, 2, kStateDim> J;
  const Eigen::Vector2d vel = ground_velocity(s, u, &J);
  const double cphi = std::cos(x[kRoll]), sphi = std::sin(x[kRoll]);
  const double cp = std::cos(x[kPitch]), sp = std::sin(x[kPitch]);
  const double wz = u.gyro - x[kGyroBias];
  const double att = cphi / cp;

  // Jacobian F = I + h A of the discrete step (A the continuous-time Jacobian at the start).
  StateCov F = StateCov::Identity();
  F.topRows<2>() += h * J;
  F(kYaw, kGyroBias) = -h * att;
  F(kYaw, kRoll) = -h * wz * sphi / cp;
  F(kYaw, kPitch) = h * wz * cphi * sp / (cp * cp);

  // The speed: v_dot = f_x - b_ax + g sin(theta) (held without accelerometers).
  const bool acc = accel_active(u);
  s.without_accel_s = acc ? 0.0 : s.without_accel_s + h;
  if (s.without_accel_s > kUnlinkAfterS) s.speed_linked = false;
  const double v = x[kSpeed];
  if (acc) {
    F(kSpeed, kAccelBiasX) = -h;
    F(kSpeed, kPitch) = h * kGravity * cp;
  }
  // The GNSS bias decays towards 0 with its correlation time.
  const double decay = std::exp(-h / opt_.gnss_bias_tau_s);
  F(kGnssBiasE, kGnssBiasE) = F(kGnssBiasN, kGnssBiasN) = decay;

  // State.
  const double vx = body_velocity(s, u).vx;
  x[kX] += h * vel[0];
  x[kY] += h * vel[1];
  x[kYaw] = wrap_angle(x[kYaw] + h * wz * att);
  if (acc) x[kSpeed] += h * (u.spec_force_x - x[kAccelBiasX] + kGravity * sp);
  x[kGnssBiasE] *= decay;
  x[kGnssBiasN] *= decay;

  // Process noise, discretised as Q h.
  bool held[kStateDim];
  held_mask(s, u, held);
  const double qp =
      opt_.position_noise * opt_.position_noise + std::pow(opt_.position_noise_per_speed * vx, 2);
  StateVec q = StateVec::Zero();
  q[kX] = q[kY] = qp;
  q[kYaw] = std::pow(opt_.gyro_noise_density * att, 2);
  // i_L = m - d/2, i_R = m + d/2 with m, d independent walks.
  double el = 0.0, er = 0.0;
  effective_slips(x, s.free, u, &el, &er);
  const double walk = acc ? opt_.slip_mean_walk_with_accel : opt_.slip_mean_walk;
  const bool dr = u.dead_reckoning;
  const double per_accel = dr ? opt_.slip_mean_walk_per_accel_dr : opt_.slip_mean_walk_per_accel;
  const double track_walk = dr ? opt_.slip_track_accel_walk_dr : opt_.slip_track_accel_walk;
  const double side_walk = dr ? opt_.side_slip_walk_dr : opt_.side_slip_walk;
  const double qm =
      walk * walk +
      std::pow(per_accel * std::max(0.0, std::abs(u.accel) - opt_.slip_accel_deadband), 2) +
      std::pow(opt_.slip_mean_walk_per_slip * 0.5 * (el + er), 2);
  const double qd = opt_.slip_diff_walk * opt_.slip_diff_walk;
  const double vref = std::max(opt_.free_track_speed_mps, opt_.slip_hold_speed_mps);
  auto q_track = [&](double v, double a, double slip) {
    return std::pow(track_walk * (1.0 - slip) * a / std::max(std::abs(v), vref), 2);
  };
  q[kSlipL] = held[kSlipL] ? 0.0 : qm + 0.25 * qd + q_track(u.v_l, u.accel_l, el);
  q[kSlipR] = held[kSlipR] ? 0.0 : qm + 0.25 * qd + q_track(u.v_r, u.accel_r, er);
  const double q_lr = (held[kSlipL] || held[kSlipR]) ? 0.0 : qm - 0.25 * qd;
  q[kSlipS] = held[kSlipS] ? 0.0 : side_walk * side_walk;
  q[kGyroBias] = opt_.gyro_bias_walk * opt_.gyro_bias_walk;
  q[kRoll] = q[kPitch] = opt_.attitude_walk * opt_.attitude_walk;
  if (acc) {
    q[kSpeed] = std::pow(opt_.accel_noise_density, 2) +
                std::pow(opt_.accel_vibration_density_per_mps * v, 2);
    q[kAccelBiasX] = q[kAccelBiasY] = opt_.accel_bias_walk * opt_.accel_bias_walk;
  }
  if (!held[kGnssBiasE]) {
    // Its steady variance kept: sigma^2 (1 - decay^2) per step, as a density over h.
    q[kGnssBiasE] = q[kGnssBiasN] =
        s.gnss_bias_sigma * s.gnss_bias_sigma * (1.0 - decay * decay) / h;
  }

  s.P = (F * s.P * F.transpose()).eval();
  s.P.diagonal() += h * q;
  s.P(kSlipL, kSlipR) += h * q_lr;
  s.P(kSlipR, kSlipL) += h * q_lr;
  s.P = 0.5 * (s.P + s.P.transpose()).eval();
}

void SlipEkf::held_mask(const EkfState& s, const EkfInput& u, bool held[kStateDim]) const {
  for (int i = 0; i < kStateDim; ++i) held[i] = false;
  held[kGnssBiasE] = held[kGnssBiasN] = !(opt_.gnss_bias_fraction > 0.0);
  if (!opt_.estimate_slips) {
    held[kSlipL] = held[kSlipR] = held[kSlipS] = true;
    held[kSpeed] = held[kAccelBiasX] = held[kAccelBiasY] = true;
    return;
  }
  const double v0 = opt_.slip_hold_speed_mps;
  const int free = s.free;
  held[kSlipL] = !(std::abs(u.v_l) >= v0) || free == 0;
  held[kSlipR] = !(std::abs(u.v_r) >= v0) || free == 1;
  held[kSlipS] = !(std::abs(body_velocity(s, u).vx) >= v0);
  if (!accel_active(u)) held[kSpeed] = held[kAccelBiasX] = held[kAccelBiasY] = true;
}

void SlipEkf::clamp(StateVec& x) const {
  x[kYaw] = wrap_angle(x[kYaw]);
  if (!opt_.estimate_slips) {
    x[kSlipL] = x[kSlipR] = x[kSlipS] = 0.0;
  } else {
    x[kSlipL] = std::clamp(x[kSlipL], opt_.slip_min, opt_.slip_max);
    x[kSlipR] = std::clamp(x[kSlipR], opt_.slip_min, opt_.slip_max);
    x[kSlipS] = std::clamp(x[kSlipS], -opt_.side_slip_max, opt_.side_slip_max);
  }
  x[kGyroBias] = std::clamp(x[kGyroBias], -opt_.gyro_bias_max_radps, opt_.gyro_bias_max_radps);
  x[kRoll] = std::clamp(x[kRoll], -opt_.attitude_max_rad, opt_.attitude_max_rad);
  x[kPitch] = std::clamp(x[kPitch], -opt_.attitude_max_rad, opt_.attitude_max_rad);
  const double bmax = opt_.accel_bias_max_mps2;
  x[kAccelBiasX] = std::clamp(x[kAccelBiasX], -bmax, bmax);
  x[kAccelBiasY] = std::clamp(x[kAccelBiasY], -bmax, bmax);
}

template <int M>
UpdateInfo SlipEkf::apply(EkfState& s, const EkfInput& u, const Eigen::Matrix<double, M, 1>& y,
                          const Eigen::Matrix<double, M, kStateDim>& H,
                          const Eigen::Matrix<double, M, M>& R, bool force, bool rate_only,
                          uint32_t frozen) const {
  UpdateInfo info;
  info.dof = M;
  const Eigen::Matrix<double, kStateDim, M> PHt = s.P * H.transpose();
  const Eigen::Matrix<double, M, M> S = H * PHt + R;
  const Eigen::LLT<Eigen::Matrix<double, M, M>> llt(S);
  if (llt.info() != Eigen::Success) return info;
  info.nis = y.dot(llt.solve(y));
  if (!std::isfinite(info.nis)) return info;
  if constexpr (M == 1) {
    info.innovation = y(0);
    info.innovation_var = S(0, 0);
  }
  if (!force && info.nis > gate(M)) {
    info.result = UpdateResult::kGated;
    return info;
  }
  Eigen::Matrix<double, kStateDim, M> K = llt.solve(PHt.transpose()).transpose();
  bool held[kStateDim];
  held_mask(s, u, held);
  if (rate_only) {
    // The yaw-rate constraint as a consider update: it corrects the slip difference and the
    // gyro bias only (see update_yaw_rate); with one track held, the other track's slip.
    if (!held[kSlipL] && !held[kSlipR]) {
      const Eigen::Matrix<double, 1, M> mean = 0.5 * (K.row(kSlipL) + K.row(kSlipR));
      K.row(kSlipL) -= mean;
      K.row(kSlipR) -= mean;
    }
    for (int i = 0; i < kStateDim; ++i) {
      if (i != kSlipL && i != kSlipR && i != kGyroBias) K.row(i).setZero();
    }
  }
  for (int i = 0; i < kStateDim; ++i) {
    if (held[i]) K.row(i).setZero();
  }
  for (int i = 0; i < kStateDim; ++i) {
    if (frozen & (1 << i)) K.row(i).setZero();
  }
  s.x += K * y;
  clamp(s.x);
  // Joseph form: valid for any gain, so also with the held rows of K zeroed.
  StateCov ikh = StateCov::Identity();
  ikh.noalias() -= K * H;
  s.P = (ikh * s.P * ikh.transpose() + K * R * K.transpose()).eval();
  s.P = 0.5 * (s.P + s.P.transpose()).eval();
  info.result = UpdateResult::kAccepted;
  return info;
}

UpdateInfo SlipEkf::update_position(EkfState& s, const EkfInput& u, double x, double y,
                                    double sigma_m, bool force) const {
  // The fix's sigma split into the bias's steady part and the white rest. A fix of another
  // kind (its sigma more than twice or less than half the bias's) starts a new bias process.
  const double f = opt_.gnss_bias_fraction;
  const double sb = f * sigma_m;
  if (f > 0.0 && !(sb <= 2.0 * s.gnss_bias_sigma && 2.0 * sb >= s.gnss_bias_sigma)) {
    reset_gnss_bias(s, sb);
  } else if (f > 0.0) {
    s.gnss_bias_sigma = sb;
  }
  Eigen::Matrix<double, 2, kStateDim> H = Eigen::Matrix<double, 2, kStateDim>::Zero();
  H(0, kX) = 1.0;
  H(1, kY) = 1.0;
  H(0, kGnssBiasE) = 1.0;
  H(1, kGnssBiasN) = 1.0;
  const Eigen::Vector2d innov(x - s.x[kX] - s.x[kGnssBiasE], y - s.x[kY] - s.x[kGnssBiasN]);
  const double white = sigma_m * sigma_m * (1.0 - f * f);
  const Eigen::Matrix2d R = Eigen::Matrix2d::Identity() * white;
  return apply<2>(s, u, innov, H, R, force, false);
}

void SlipEkf::velocity_innovation(const EkfState& s, const EkfInput& u, double ve, double vn,
                                  double sigma_mps, Eigen::Vector2d* y,
                                  Eigen::Matrix<double, 2, kStateDim>* H,
                                  Eigen::Matrix2d* R) const {
  Eigen::Matrix2d G;
  const Eigen::Vector2d v = ground_velocity(s, u, H, &G);
  *R = Eigen::Matrix2d::Identity() * (sigma_mps * sigma_mps);
  // The track speeds' quantisation error enters like measurement noise.
  R->noalias() += (u.speed_sigma * u.speed_sigma) * G * G.transpose();
  *y = Eigen::Vector2d(ve - v[0], vn - v[1]);
}

UpdateInfo SlipEkf::update_velocity(EkfState& s, const EkfInput& u, double ve, double vn,
                                    double sigma_mps, bool force) const {
  Eigen::Vector2d y;
  Eigen::Matrix<double, 2, kStateDim> H;
  Eigen::Matrix2d R;
  if (accel_active(u) && s.speed_linked) {
    // The ground velocity of the speed state (v_y = i_s v, the model's side slip): the
    // accelerometer's bias is seen directly; the slips follow through the speed link.
    const double v = s.x[kSpeed], is = s.x[kSlipS];
    const double c = std::cos(s.x[kYaw]), sn = std::sin(s.x[kYaw]);
    const double cth = opt_.project_on_slope ? std::cos(s.x[kPitch]) : 1.0;
    const double sth = opt_.project_on_slope ? std::sin(s.x[kPitch]) : 0.0;
    const double bx = v * cth, by = is * v * cth;  // body-frame horizontal components
    H.setZero();
    H(0, kSpeed) = cth * (c - is * sn);
    H(1, kSpeed) = cth * (sn + is * c);
    H(0, kYaw) = -bx * sn - by * c;
    H(1, kYaw) = bx * c - by * sn;
    H(0, kSlipS) = -v * cth * sn;
    H(1, kSlipS) = v * cth * c;
    H(0, kPitch) = -sth * v * (c - is * sn);
    H(1, kPitch) = -sth * v * (sn + is * c);
    y = Eigen::Vector2d(ve - (bx * c - by * sn), vn - (bx * sn + by * c));
    R = Eigen::Matrix2d::Identity() * (sigma_mps * sigma_mps);
    return apply<2>(s, u, y, H, R, force, false);
  }
  velocity_innovation(s, u, ve, vn, sigma_mps, &y, &H, &R);
  return apply<2>(s, u, y, H, R, force, false);
}

double SlipEkf::velocity_log_likelihood(const EkfState& s, const EkfInput& u, double ve, double vn,
                                        double sigma_mps) const {
  Eigen::Vector2d y;
  Eigen::Matrix<double, 2, kStateDim> H;
  Eigen::Matrix2d R;
  velocity_innovation(s, u, ve, vn, sigma_mps, &y, &H, &R);
  const Eigen::LLT<Eigen::Matrix2d> llt(H * s.P * H.transpose() + R);
  if (llt.info() != Eigen::Success) return -std::numeric_limits<double>::infinity();
  const double logdet = 2.0 * std::log(llt.matrixL()(0, 0) * llt.matrixL()(1, 1));
  return -0.5 * (y.dot(llt.solve(y)) + logdet) - std::log(2.0 * kPi);
}

UpdateInfo SlipEkf::update_yaw_rate(EkfState& s, const EkfInput& u, double gyro, bool force) const {
  const double b = kin_.track_gauge();
  bool held[kStateDim];
  held_mask(s, u, held);
  // noslip: the track model's w_z (no slips) is wrong in any turn; apply it only while both
  // tracks are stopped (then the vehicle does not turn and the gyro reads its bias).
  const double v_stop = 0.1 * opt_.slip_hold_speed_mps;
  if (!opt_.estimate_slips && !(std::abs(u.v_l) < v_stop && std::abs(u.v_r) < v_stop)) return {};
  // A free track's patch speed is defined by this very relation: nothing left to correct.
  if (s.free >= 0) return {};
  const BodyVelocity v = body_velocity(s, u);
  double el = 0.0, er = 0.0;
  Eigen::Matrix2d E;
  effective_slips(s.x, s.free, u, &el, &er, &E);
  Eigen::Matrix<double, 1, kStateDim> H = Eigen::Matrix<double, 1, kStateDim>::Zero();
  if (opt_.estimate_slips) {
    const Eigen::RowVector2d h = Eigen::RowVector2d(u.v_l / b, -u.v_r / b) * E;
    H(0, kSlipL) = h[0];
    H(0, kSlipR) = h[1];
  }
  H(0, kGyroBias) = 1.0;
  const double gl = 1.0 - el, gr = 1.0 - er;
  double r = opt_.gyro_sigma_radps * opt_.gyro_sigma_radps +
             opt_.yaw_rate_model_sigma_radps * opt_.yaw_rate_model_sigma_radps +
             u.speed_sigma * u.speed_sigma * (gl * gl + gr * gr) / (b * b);
  // A held (nearly stopped) track's slip is undefined (up to order 1): its V (1 - i) term is
  // known only to about |V|.
  if (held[kSlipL]) r += std::pow(u.v_l / b, 2);
  if (held[kSlipR]) r += std::pow(u.v_r / b, 2);
  Eigen::Matrix<double, 1, 1> innov, R;
  innov(0) = gyro - (v.wz + s.x[kGyroBias]);
  R(0) = r;
  return apply<1>(s, u, innov, H, R, force, true);
}

UpdateInfo SlipEkf::update_body_velocity(EkfState& s, const EkfInput& lin, double vx, double vy,
                                         const Eigen::Matrix2d& R, bool force) const {
  // The model's body velocity and its Jacobian by central differences over the states it reads.
  const BodyVelocity b = body_velocity(s, lin);
  Eigen::Matrix<double, 2, kStateDim> H = Eigen::Matrix<double, 2, kStateDim>::Zero();
  EkfState d = s;
  for (int i : {kSlipL, kSlipR, kSlipS, kGyroBias, kRoll, kPitch}) {
    const double e = 1e-6;
    d.x[i] = s.x[i] + e;
    const BodyVelocity up = body_velocity(d, lin);
    d.x[i] = s.x[i] - e;
    const BodyVelocity dn = body_velocity(d, lin);
    d.x[i] = s.x[i];
    H(0, i) = (up.vx - dn.vx) / (2.0 * e);
    H(1, i) = (up.vy - dn.vy) / (2.0 * e);
  }
  // The level frame's velocity is the body's projected on the horizontal.
  const double cth = opt_.project_on_slope ? std::cos(s.x[kPitch]) : 1.0;
  H *= cth;
  if (opt_.project_on_slope) {
    H(0, kPitch) -= std::sin(s.x[kPitch]) * b.vx;
    H(1, kPitch) -= std::sin(s.x[kPitch]) * b.vy;
  }
  const Eigen::Vector2d y(vx - cth * b.vx, vy - cth * b.vy);
  // The track speeds' quantisation through the model, as for the GNSS velocity.
  Eigen::Matrix2d Rt = R;
  double el = 0.0, er = 0.0;
  effective_slips(s.x, s.free, lin, &el, &er);
  Rt(0, 0) += std::pow(lin.speed_sigma * 0.5 * std::hypot(1.0 - el, 1.0 - er), 2);
  return apply<2>(s, lin, y, H, Rt, force, false);
}

void SlipEkf::boost_mean_slip(EkfState& s, const EkfInput& u, double sigma) const {
  bool held[kStateDim];
  held_mask(s, u, held);
  if (held[kSlipL] || held[kSlipR] || !(sigma > 0.0)) return;
  const double q = sigma * sigma;
  s.P(kSlipL, kSlipL) += q;
  s.P(kSlipR, kSlipR) += q;
  s.P(kSlipL, kSlipR) += q;
  s.P(kSlipR, kSlipL) += q;
}

double SlipEkf::accel_sample_sigma(double speed_mps, double rate_hz) const {
  return std::sqrt(rate_hz) *
         std::hypot(opt_.accel_noise_density, opt_.accel_vibration_density_per_mps * speed_mps);
}

UpdateInfo SlipEkf::update_speed_link(EkfState& s, const EkfInput& u, const EkfInput& lin,
                                      bool dead_reckoning, bool force) const {
  if (!accel_active(u)) return {};
  // The model's forward speed, and its Jacobian by central differences over the states it
  // reads (slips, side slip, gyro bias through a free track, attitude) at `lin`'s smoothed track
  // speeds: a gain that followed each interval's quantisation noise would correlate with the
  // innovation, and their product, not zero-mean, would walk the speed and the slips together.
  Eigen::Matrix<double, 1, kStateDim> H = Eigen::Matrix<double, 1, kStateDim>::Zero();
  const double vm = body_velocity(s, u).vx;
  EkfState d = s;
  for (int i : {kSlipL, kSlipR, kSlipS, kGyroBias, kRoll, kPitch}) {
    const double e = 1e-6;
    d.x[i] = s.x[i] + e;
    const double up = body_velocity(d, lin).vx;
    d.x[i] = s.x[i] - e;
    const double dn = body_velocity(d, lin).vx;
    d.x[i] = s.x[i];
    H(0, i) = -(up - dn) / (2.0 * e);
  }
  H(0, kSpeed) = 1.0;
  // The track speeds' quantisation enters through the model: V_x = (V_L (1 - i_L) + V_R (1 -
  // i_R)) / 2 up to the free track's substitution.
  double el = 0.0, er = 0.0;
  effective_slips(s.x, s.free, u, &el, &er);
  const double g = 0.5 * std::hypot(1.0 - el, 1.0 - er);
  Eigen::Matrix<double, 1, 1> innov, R;
  innov(0) = vm - s.x[kSpeed];
  R(0) = opt_.speed_link_sigma_mps * opt_.speed_link_sigma_mps + std::pow(u.speed_sigma * g, 2);
  if (!s.speed_linked) {
    // The first link: the speed starts at the model's, uncorrelated, within the link's sigma.
    s.speed_linked = true;
    s.x[kSpeed] = vm;
    s.P.row(kSpeed).setZero();
    s.P.col(kSpeed).setZero();
    s.P(kSpeed, kSpeed) = R(0);
    UpdateInfo info;
    info.result = UpdateResult::kAccepted;
    info.dof = 1;
    return info;
  }
  // Dead reckoning, the model's errors (a slip that follows a throttle step, for seconds) taken
  // for the accelerometer's bias or the attitude (gravity's share of f_x) would make the speed
  // run away, nothing else telling them apart: the link then corrects neither.
  return apply<1>(s, u, innov, H, R, force, false,
                  dead_reckoning ? (1u << kAccelBiasX) | (1u << kRoll) | (1u << kPitch) : 0u);
}

UpdateInfo SlipEkf::update_lateral_accel(EkfState& s, const EkfInput& u, double f_y,
                                         double sample_sigma, int n_samples, bool force) const {
  if (!accel_active(u) || !s.speed_linked || n_samples < 1 || !std::isfinite(f_y)) return {};
  const double v = s.x[kSpeed];
  const double wz = u.gyro - s.x[kGyroBias];
  const double cphi = std::cos(s.x[kRoll]), sphi = std::sin(s.x[kRoll]);
  const double cth = std::cos(s.x[kPitch]), sth = std::sin(s.x[kPitch]);
  Eigen::Matrix<double, 1, kStateDim> H = Eigen::Matrix<double, 1, kStateDim>::Zero();
  H(0, kSpeed) = wz;
  H(0, kGyroBias) = -v;
  H(0, kAccelBiasY) = 1.0;
  H(0, kRoll) = kGravity * cphi * cth;
  H(0, kPitch) = -kGravity * sphi * sth;
  Eigen::Matrix<double, 1, 1> innov, R;
  innov(0) = f_y - (wz * v + s.x[kAccelBiasY] + kGravity * sphi * cth);
  R(0) = sample_sigma * sample_sigma / n_samples +
         std::pow(opt_.lateral_accel_model_sigma_mps2, 2) +
         std::pow(opt_.gyro_sigma_radps * v, 2) / n_samples;
  return apply<1>(s, u, innov, H, R, force, false);
}

UpdateInfo SlipEkf::update_attitude(EkfState& s, const EkfInput& u, double roll, double pitch,
                                    bool force) const {
  Eigen::Matrix<double, 2, kStateDim> H = Eigen::Matrix<double, 2, kStateDim>::Zero();
  H(0, kRoll) = 1.0;
  H(1, kPitch) = 1.0;
  const Eigen::Vector2d innov(wrap_angle(roll - s.x[kRoll]), wrap_angle(pitch - s.x[kPitch]));
  const double r = opt_.attitude_sigma_rad * opt_.attitude_sigma_rad;
  return apply<2>(s, u, innov, H, Eigen::Matrix2d::Identity() * r, force, false);
}

std::optional<double> SlipEkf::gnss_sigma(const GnssFix& f) const {
  double base = 0.0;
  switch (f.kind) {
    case FixKind::kGps:
      base = opt_.sigma_gps_m;
      break;
    case FixKind::kDgps:
      base = opt_.sigma_dgps_m;
      break;
    case FixKind::kRtkFloat:
      base = opt_.sigma_rtk_float_m;
      break;
    case FixKind::kRtkFixed:
      base = opt_.sigma_rtk_fixed_m;
      break;
    default:
      return std::nullopt;
  }
  const double hdop = (std::isfinite(f.hdop) && f.hdop > 0.0) ? f.hdop : 1.0;
  const double sigma = (std::isfinite(f.sigma_m) && f.sigma_m > 0.0) ? f.sigma_m : base * hdop;
  return std::max(sigma, opt_.gnss_sigma_floor_m);
}

bool SlipEkf::condition(EkfState& s) const {
  if (!s.x.allFinite() || !s.P.allFinite()) return false;
  s.P = 0.5 * (s.P + s.P.transpose()).eval();
  if (!opt_.estimate_slips) {
    for (int i = 0; i < kStateDim; ++i) {
      if (!is_slip(i)) continue;
      s.P.row(i).setZero();
      s.P.col(i).setZero();
    }
  }
  // Positive definiteness of the estimated block (the slip block of noslip is exactly zero).
  StateCov test = s.P;
  if (!opt_.estimate_slips) {
    for (int i = 0; i < kStateDim; ++i) {
      if (is_slip(i)) test(i, i) = 1.0;
    }
  }
  Eigen::LLT<StateCov> llt(test);
  bool pd = llt.info() == Eigen::Success;
  if (pd) {
    for (int i = 0; i < kStateDim; ++i) {
      if (!(test(i, i) >= kMinVariance)) pd = false;
    }
  }
  if (pd) return true;
  Eigen::SelfAdjointEigenSolver<StateCov> es(test);
  if (es.info() != Eigen::Success) return false;
  StateVec ev = es.eigenvalues().cwiseMax(kMinVariance);
  test = es.eigenvectors() * ev.asDiagonal() * es.eigenvectors().transpose();
  test = 0.5 * (test + test.transpose()).eval();
  if (!opt_.estimate_slips) {
    for (int i = 0; i < kStateDim; ++i) {
      if (!is_slip(i)) continue;
      test.row(i).setZero();
      test.col(i).setZero();
    }
  }
  s.P = test;
  return s.P.allFinite();
}

}  // namespace vcm::estimation
