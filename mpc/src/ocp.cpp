#include "vcm/mpc/ocp.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "vcm/core/error.hpp"
#include "vcm/core/validate.hpp"
#include "vcm/core/yaml_config.hpp"

namespace vcm::mpc {
namespace {

// Index helpers of the z layout.
inline int u_idx(int k) {
  return Ocp::kBlock * k;
}
inline int s_idx(int k) {  // state k+1
  return Ocp::kBlock * k + kNu;
}
inline int sl_idx(int k) {  // slack of state k+1
  return Ocp::kBlock * k + kNu + kNx;
}

}  // namespace

void TrackModel::validate() const {
  const check::Fields f("TrackModel");
  f.require(check::positive(k_u), "k_u", "must be finite and > 0");
  f.require(check::positive(c1), "c1", "must be finite and > 0");
  f.require(check::finite(c0), "c0", "must be finite");
  f.require(check::positive(k_b), "k_b", "must be finite and > 0");
  f.require(check::positive(k_d), "k_d", "must be finite and > 0");
  f.require(check::positive(c_d), "c_d", "must be finite and > 0");
  f.require(check::positive(v_eps), "v_eps", "must be finite and > 0");
}

TrackModel load_track_model(const std::string& file) {
  const YAML::Node root = load_yaml_file(file);
  if (!root.IsMap() || !root["track_model"]) {
    throw ConfigError(file + ": no track_model section (regenerate with vcm identify)");
  }
  YamlMap m(root["track_model"], file, "track_model");
  TrackModel tm;
  auto req = [&](const char* key, double* out) {
    if (!m.has(key)) throw ConfigError(file + ": track_model." + key + ": missing");
    m.get(key, out);
  };
  req("k_u", &tm.k_u);
  req("c1", &tm.c1);
  req("c0", &tm.c0);
  req("k_b", &tm.k_b);
  req("k_d", &tm.k_d);
  req("c_d", &tm.c_d);
  req("v_eps", &tm.v_eps);
  (void)m.take("fit");  // quality figures of the identification, for people
  m.finish();
  validate_from_yaml(tm, root["track_model"], file, "track_model");
  return tm;
}

void OcpOptions::validate() const {
  const check::Fields f("OcpOptions");
  f.require(horizon >= 2 && horizon <= 200, "horizon", "must be in [2, 200]");
  f.require(check::positive(step_s) && step_s <= 1.0, "step_s", "must be in (0, 1] s");
  f.require(check::positive(track_gauge_m), "track_gauge_m", "must be > 0");
  f.require(check::nonnegative(w_cross_track), "w_cross_track", "must be >= 0");
  f.require(check::nonnegative(w_heading), "w_heading", "must be >= 0");
  f.require(check::nonnegative(w_speed), "w_speed", "must be >= 0");
  f.require(check::nonnegative(w_throttle), "w_throttle", "must be >= 0");
  f.require(check::nonnegative(w_brake), "w_brake", "must be >= 0");
  f.require(check::nonnegative(w_dthrottle), "w_dthrottle", "must be >= 0");
  f.require(check::nonnegative(w_dbrake), "w_dbrake", "must be >= 0");
  f.require(check::nonnegative(w_terminal_cross_track), "w_terminal_cross_track", "must be >= 0");
  f.require(check::nonnegative(w_terminal_heading), "w_terminal_heading", "must be >= 0");
  f.require(check::nonnegative(w_terminal_speed), "w_terminal_speed", "must be >= 0");
  f.require(check::nonnegative(w_corner), "w_corner", "must be >= 0");
  f.require(check::positive(w_obstacle), "w_obstacle", "must be > 0");
  f.require(check::nonnegative(w_turn_limit), "w_turn_limit", "must be >= 0");
  f.require(check::nonnegative(w_speed_floor), "w_speed_floor", "must be >= 0");
  f.require(check::nonnegative(clearance_m), "clearance_m", "must be >= 0");
  f.require(check::positive(max_speed_mps), "max_speed_mps", "must be > 0");
  f.require(check::positive(speed_limit_decel_mps2), "speed_limit_decel_mps2", "must be > 0");
  f.require(check::positive(rate_throttle_per_s), "rate_throttle_per_s", "must be > 0");
  f.require(check::positive(rate_brake_per_s), "rate_brake_per_s", "must be > 0");
}

void OcpParameters::resize(int n) {
  ref_point.assign(n, Eigen::Vector2d::Zero());
  ref_normal.assign(n, Eigen::Vector2d(0.0, 1.0));
  ref_heading.assign(n, 0.0);
  obs_distance.assign(n, 1e3);
  obs_gradient.assign(n, Eigen::Vector2d::Zero());
  obs_point.assign(n, Eigen::Vector2d::Zero());
  corner_on.assign(n, 0.0);
  corner_point.assign(n, Eigen::Vector2d::Zero());
}

std::string OcpParameters::check(int n) const {
  const size_t un = static_cast<size_t>(n);
  if (ref_point.size() != un || ref_normal.size() != un || ref_heading.size() != un ||
      obs_distance.size() != un || obs_gradient.size() != un || obs_point.size() != un ||
      corner_on.size() != un || corner_point.size() != un) {
    return "stage arrays do not have the horizon's size";
  }
  if (!s0.allFinite() || !u_prev.allFinite()) return "initial state or previous input not finite";
  for (double v : {slip_l, slip_r, slip_s, roll, pitch, v_ref, dist_v}) {
    if (!std::isfinite(v)) return "slips, attitude, disturbance or speed reference not finite";
  }
  if (!(slip_l < 0.95 && slip_r < 0.95)) return "track slip >= 0.95";
  if (!(std::isfinite(yaw_slip_gain) && yaw_slip_gain >= 0.0 &&
        yaw_slip_gain < std::min(1.0 - slip_l, 1.0 - slip_r))) {
    return "yaw_slip_gain must be >= 0 and below min(1 - slip_l, 1 - slip_r)";
  }
  if (!(cross_track_scale >= 0.0 && cross_track_scale <= 1.0)) {
    return "cross_track_scale not in [0, 1]";
  }
  if (!(k_d_scale > 0.0 && c_d_scale > 0.0 && std::isfinite(k_d_scale) &&
        std::isfinite(c_d_scale))) {
    return "k_d_scale and c_d_scale must be finite and > 0";
  }
  if (!(std::abs(pitch) < 1.4)) return "|pitch| too large";
  if (!(std::isfinite(turn_rate_rest) && turn_rate_rest >= 0.0 && std::isfinite(turn_curvature) &&
        turn_curvature >= 0.0)) {
    return "turn_rate_rest and turn_curvature must be finite and >= 0";
  }
  if (!(std::isfinite(speed_floor) && speed_floor >= 0.0)) return "speed_floor must be >= 0";
  for (int k = 0; k < n; ++k) {
    if (!ref_point[k].allFinite() || !ref_normal[k].allFinite() || !std::isfinite(ref_heading[k]) ||
        !std::isfinite(obs_distance[k]) || !obs_gradient[k].allFinite() ||
        !obs_point[k].allFinite() || !std::isfinite(corner_on[k]) || !corner_point[k].allFinite()) {
      return "reference or obstacle data not finite at stage " + std::to_string(k);
    }
  }
  return {};
}

const char* to_string(CostTerm t) {
  switch (t) {
    case CostTerm::kCrossTrack:
      return "cross_track";
    case CostTerm::kHeading:
      return "heading";
    case CostTerm::kSpeed:
      return "speed";
    case CostTerm::kEffort:
      return "effort";
    case CostTerm::kSmoothness:
      return "smoothness";
    case CostTerm::kTerminal:
      return "terminal";
    case CostTerm::kCorner:
      return "corner";
    case CostTerm::kObstacle:
      return "obstacle";
    case CostTerm::kTurnLimit:
      return "turn_limit";
    case CostTerm::kSpeedFloor:
      return "speed_floor";
  }
  return "?";
}

void Trajectory::resize(int n) {
  states.assign(n + 1, StateVec::Zero());
  inputs.assign(n, InputVec::Zero());
  slacks.assign(n, 0.0);
}

Ocp::Ocp(OcpOptions options, TrackModel model) : opt_(options), model_(model) {
  opt_.validate();
  model_.validate();
}

double Ocp::forward_speed(const StateVec& s, const OcpParameters& p) const {
  return 0.5 * ((1.0 - p.slip_l) * s(3) + (1.0 - p.slip_r) * s(4));
}

double Ocp::yaw_rate(const StateVec& s, const OcpParameters& p) const {
  const double c = std::cos(p.roll) / std::cos(p.pitch);
  const double g = p.yaw_slip_gain;
  return c * ((1.0 - p.slip_r - g) * s(4) - (1.0 - p.slip_l - g) * s(3)) / opt_.track_gauge_m;
}

double Ocp::speed_limit(int k, const OcpParameters& p) const {
  const double v0 = forward_speed(p.s0, p);
  return std::max(opt_.max_speed_mps, v0 - (k + 1) * opt_.step_s * opt_.speed_limit_decel_mps2);
}

Eigen::Vector2d Ocp::track_model_rates(const StateVec& s, const InputVec& u, double kd_scale,
                                       double cd_scale) const {
  const TrackModel& m = model_;
  const double v = 0.5 * (s(3) + s(4)), d = s(4) - s(3);
  const double sg = std::tanh(v / m.v_eps);
  const double bm = 0.5 * (u(1) + u(2)), db = u(1) - u(2);
  return {m.k_u * u(0) - m.c1 * v - (m.c0 + m.k_b * bm) * sg,
          kd_scale * m.k_d * db * sg - cd_scale * m.c_d * d};
}

StateVec Ocp::step(const StateVec& s, const InputVec& u, const OcpParameters& p, StateMat* a,
                   InputMat* b) const {
  const double h = opt_.step_s, al = 1.0 - p.slip_l, ar = 1.0 - p.slip_r, is = p.slip_s;
  const double c = std::cos(p.roll) / std::cos(p.pitch), gb = opt_.track_gauge_m;
  const TrackModel& m = model_;
  const double cp = std::cos(s(2)), sp = std::sin(s(2));
  const double cx = cp - is * sp, cy = sp + is * cp;
  const double vx = 0.5 * (al * s(3) + ar * s(4));
  const double v = 0.5 * (s(3) + s(4));
  const double sg = std::tanh(v / m.v_eps), dsg = (1.0 - sg * sg) / m.v_eps;
  const double bm = 0.5 * (u(1) + u(2)), db = u(1) - u(2);
  const Eigen::Vector2d f = track_model_rates(s, u, p.k_d_scale, p.c_d_scale);
  const double fv = f(0) + p.dist_v, fd = f(1);
  const double kd = m.k_d * p.k_d_scale, cd = m.c_d * p.c_d_scale;
  StateVec out;
  out(0) = s(0) + h * vx * cx;
  out(1) = s(1) + h * vx * cy;
  const double yl = al - p.yaw_slip_gain, yr = ar - p.yaw_slip_gain;  // yaw coefficients
  out(2) = s(2) + h * c * (yr * s(4) - yl * s(3)) / gb;
  out(3) = s(3) + h * (fv - 0.5 * fd);
  out(4) = s(4) + h * (fv + 0.5 * fd);
  if (a) {
    a->setIdentity();
    (*a)(0, 2) += h * vx * (-cy);
    (*a)(0, 3) += h * 0.5 * al * cx;
    (*a)(0, 4) += h * 0.5 * ar * cx;
    (*a)(1, 2) += h * vx * cx;
    (*a)(1, 3) += h * 0.5 * al * cy;
    (*a)(1, 4) += h * 0.5 * ar * cy;
    (*a)(2, 3) += -h * c * yl / gb;
    (*a)(2, 4) += h * c * yr / gb;
    // d fv/d V_L = d fv/d V_R = 0.5 dfv/dV; d fd/d V_L = 0.5 dfd/dV - (-c_d) ...
    const double dfv_dv = -m.c1 - (m.c0 + m.k_b * bm) * dsg;
    const double dfd_dv = kd * db * dsg;
    const double dfv_l = 0.5 * dfv_dv, dfv_r = 0.5 * dfv_dv;
    const double dfd_l = 0.5 * dfd_dv + cd, dfd_r = 0.5 * dfd_dv - cd;
    (*a)(3, 3) += h * (dfv_l - 0.5 * dfd_l);
    (*a)(3, 4) += h * (dfv_r - 0.5 * dfd_r);
    (*a)(4, 3) += h * (dfv_l + 0.5 * dfd_l);
    (*a)(4, 4) += h * (dfv_r + 0.5 * dfd_r);
  }
  if (b) {
    b->setZero();
    const double dfv_t = m.k_u, dfv_b = -0.5 * m.k_b * sg;  // same for b_l and b_r
    const double dfd_bl = kd * sg, dfd_br = -kd * sg;
    (*b)(3, 0) = h * dfv_t;
    (*b)(4, 0) = h * dfv_t;
    (*b)(3, 1) = h * (dfv_b - 0.5 * dfd_bl);
    (*b)(3, 2) = h * (dfv_b - 0.5 * dfd_br);
    (*b)(4, 1) = h * (dfv_b + 0.5 * dfd_bl);
    (*b)(4, 2) = h * (dfv_b + 0.5 * dfd_br);
  }
  return out;
}

Eigen::Matrix<double, kNx + kNu, kNx + kNu> Ocp::step_hessian(const StateVec& s, const InputVec& u,
                                                              const OcpParameters& p,
                                                              const StateVec& lam) const {
  const double h = opt_.step_s, al = 1.0 - p.slip_l, ar = 1.0 - p.slip_r, is = p.slip_s;
  const TrackModel& m = model_;
  const double cp = std::cos(s(2)), sp = std::sin(s(2));
  const double cx = cp - is * sp, cy = sp + is * cp;
  const double vx = 0.5 * (al * s(3) + ar * s(4));
  const double v = 0.5 * (s(3) + s(4));
  const double sg = std::tanh(v / m.v_eps), dsg = (1.0 - sg * sg) / m.v_eps;
  const double d2sg = -2.0 * sg * dsg / m.v_eps;
  const double bm = 0.5 * (u(1) + u(2)), db = u(1) - u(2);
  const double kd = m.k_d * p.k_d_scale;
  Eigen::Matrix<double, kNx + kNu, kNx + kNu> hs = Eigen::Matrix<double, 8, 8>::Zero();
  // Kinematics (rows x, y): x_dot = V_x cx(psi), y_dot = V_x cy(psi), cx' = -cy, cy' = cx.
  hs(2, 2) = h * (lam(0) * (-vx * cx) + lam(1) * (-vx * cy));
  hs(2, 3) = hs(3, 2) = h * 0.5 * al * (lam(0) * (-cy) + lam(1) * cx);
  hs(2, 4) = hs(4, 2) = h * 0.5 * ar * (lam(0) * (-cy) + lam(1) * cx);
  // Track model: V_L' = fv - fd/2, V_R' = fv + fd/2 -> weights on fv and fd.
  const double wv = lam(3) + lam(4), wd = 0.5 * (lam(4) - lam(3));
  const double q_vv = h * (wv * (-(m.c0 + m.k_b * bm) * d2sg) + wd * (kd * db * d2sg));
  const double q_vbl = h * (wv * (-0.5 * m.k_b * dsg) + wd * (kd * dsg));
  const double q_vbr = h * (wv * (-0.5 * m.k_b * dsg) - wd * (kd * dsg));
  for (int i = 3; i <= 4; ++i) {
    for (int j = 3; j <= 4; ++j) hs(i, j) = 0.25 * q_vv;
    hs(i, 6) = hs(6, i) = 0.5 * q_vbl;  // u index 1 (b_l) -> 5 + 1
    hs(i, 7) = hs(7, i) = 0.5 * q_vbr;
  }
  return hs;
}

void Ocp::rollout(const std::vector<InputVec>& u, const OcpParameters& p,
                  std::vector<StateVec>* states) const {
  const int n = opt_.horizon;
  states->resize(n + 1);
  (*states)[0] = p.s0;
  for (int k = 0; k < n; ++k) (*states)[k + 1] = step((*states)[k], u[k], p);
}

double Ocp::state_cost(int k, const StateVec& s, const OcpParameters& p, StateVec* g,
                       StateMat* hs) const {
  const bool term = k == opt_.horizon - 1;
  const double wct =
      p.cross_track_scale * (opt_.w_cross_track + (term ? opt_.w_terminal_cross_track : 0.0));
  const double wh = opt_.w_heading + (term ? opt_.w_terminal_heading : 0.0);
  const double wv = opt_.w_speed + (term ? opt_.w_terminal_speed : 0.0);
  const Eigen::Vector2d& n = p.ref_normal[k];
  const double e = n.x() * (s(0) - p.ref_point[k].x()) + n.y() * (s(1) - p.ref_point[k].y());
  const double eh = s(2) - p.ref_heading[k];
  const double al = 0.5 * (1.0 - p.slip_l), ar = 0.5 * (1.0 - p.slip_r);
  const double ev = al * s(3) + ar * s(4) - p.v_ref;
  if (g) {
    (*g)(0) += 2.0 * wct * e * n.x();
    (*g)(1) += 2.0 * wct * e * n.y();
    (*g)(2) += 2.0 * wh * eh;
    (*g)(3) += 2.0 * wv * ev * al;
    (*g)(4) += 2.0 * wv * ev * ar;
  }
  double fc = 0.0;
  if (p.corner_on[k] != 0.0 && opt_.w_corner > 0.0) {
    const double wc = opt_.w_corner * p.corner_on[k];
    const Eigen::Vector2d dc(s(0) - p.corner_point[k].x(), s(1) - p.corner_point[k].y());
    fc = wc * dc.squaredNorm();
    if (g) {
      (*g)(0) += 2.0 * wc * dc.x();
      (*g)(1) += 2.0 * wc * dc.y();
    }
    if (hs) {
      (*hs)(0, 0) += 2.0 * wc;
      (*hs)(1, 1) += 2.0 * wc;
    }
  }
  // Turn limit: e = +-psi_dot - kappa V_x - w_0 = q . (V_L, V_R) - w_0, one side at a time.
  double ft = 0.0;
  if (opt_.w_turn_limit > 0.0) {
    const double c = std::cos(p.roll) / std::cos(p.pitch), gb = opt_.track_gauge_m;
    const double gy = p.yaw_slip_gain;
    const double wl = -c * (1.0 - p.slip_l - gy) / gb, wr = c * (1.0 - p.slip_r - gy) / gb;
    for (double sign : {1.0, -1.0}) {
      const double ql = sign * wl - p.turn_curvature * al, qr = sign * wr - p.turn_curvature * ar;
      const double ex = ql * s(3) + qr * s(4) - p.turn_rate_rest;
      if (ex <= 0.0) continue;
      ft += opt_.w_turn_limit * ex * ex;
      if (g) {
        (*g)(3) += 2.0 * opt_.w_turn_limit * ex * ql;
        (*g)(4) += 2.0 * opt_.w_turn_limit * ex * qr;
      }
      if (hs) {
        (*hs)(3, 3) += 2.0 * opt_.w_turn_limit * ql * ql;
        (*hs)(3, 4) += 2.0 * opt_.w_turn_limit * ql * qr;
        (*hs)(4, 3) += 2.0 * opt_.w_turn_limit * ql * qr;
        (*hs)(4, 4) += 2.0 * opt_.w_turn_limit * qr * qr;
      }
    }
  }
  // Speed floor: e = v_floor - V_x.
  if (opt_.w_speed_floor > 0.0 && p.speed_floor > 0.0) {
    const double ef = p.speed_floor - (al * s(3) + ar * s(4));
    if (ef > 0.0) {
      const double w = opt_.w_speed_floor;
      ft += w * ef * ef;
      if (g) {
        (*g)(3) -= 2.0 * w * ef * al;
        (*g)(4) -= 2.0 * w * ef * ar;
      }
      if (hs) {
        (*hs)(3, 3) += 2.0 * w * al * al;
        (*hs)(3, 4) += 2.0 * w * al * ar;
        (*hs)(4, 3) += 2.0 * w * al * ar;
        (*hs)(4, 4) += 2.0 * w * ar * ar;
      }
    }
  }
  if (hs) {
    (*hs)(0, 0) += 2.0 * wct * n.x() * n.x();
    (*hs)(0, 1) += 2.0 * wct * n.x() * n.y();
    (*hs)(1, 0) += 2.0 * wct * n.x() * n.y();
    (*hs)(1, 1) += 2.0 * wct * n.y() * n.y();
    (*hs)(2, 2) += 2.0 * wh;
    (*hs)(3, 3) += 2.0 * wv * al * al;
    (*hs)(3, 4) += 2.0 * wv * al * ar;
    (*hs)(4, 3) += 2.0 * wv * al * ar;
    (*hs)(4, 4) += 2.0 * wv * ar * ar;
  }
  return wct * e * e + wh * eh * eh + wv * ev * ev + fc + ft;
}

InputVec Ocp::effort_hessian() const {
  return InputVec(2.0 * opt_.w_throttle, 2.0 * opt_.w_brake, 2.0 * opt_.w_brake);
}
InputVec Ocp::smooth_hessian() const {
  return InputVec(2.0 * opt_.w_dthrottle, 2.0 * opt_.w_dbrake, 2.0 * opt_.w_dbrake);
}

double Ocp::input_cost(const InputVec& u, const InputVec& ub, InputVec* gu, InputVec* gp) const {
  const InputVec he = effort_hessian(), hm = smooth_hessian();
  const InputVec du = u - ub;
  if (gu) *gu += he.cwiseProduct(u) + hm.cwiseProduct(du);
  if (gp) *gp -= hm.cwiseProduct(du);
  return 0.5 * (u.cwiseProduct(he).dot(u) + du.cwiseProduct(hm).dot(du));
}

double Ocp::obstacle_violation(int k, const StateVec& s, const OcpParameters& p,
                               Eigen::Vector2d* grad) const {
  const Eigen::Vector2d& g = p.obs_gradient[k];
  const double d = p.obs_distance[k] + g.dot(Eigen::Vector2d(s(0), s(1)) - p.obs_point[k]);
  const double viol = opt_.clearance_m - d;
  if (viol <= 0.0) {
    if (grad) grad->setZero();
    return 0.0;
  }
  if (grad) *grad = -g;
  return viol;
}

double Ocp::cost_term(CostTerm t, const Eigen::VectorXd& z, const OcpParameters& p,
                      Eigen::VectorXd* grad) const {
  const int n = opt_.horizon;
  if (grad) grad->setZero(num_vars());
  double f = 0.0;
  OcpOptions only = opt_;  // a copy with the other weights zeroed, for the state terms
  auto zero_state_weights = [&only]() {
    only.w_cross_track = only.w_heading = only.w_speed = 0.0;
    only.w_terminal_cross_track = only.w_terminal_heading = only.w_terminal_speed = 0.0;
    only.w_corner = 0.0;
    only.w_turn_limit = 0.0;
    only.w_speed_floor = 0.0;
  };
  switch (t) {
    case CostTerm::kCrossTrack:
    case CostTerm::kHeading:
    case CostTerm::kSpeed:
    case CostTerm::kTerminal:
    case CostTerm::kCorner:
    case CostTerm::kTurnLimit:
    case CostTerm::kSpeedFloor: {
      zero_state_weights();
      if (t == CostTerm::kSpeedFloor) only.w_speed_floor = opt_.w_speed_floor;
      if (t == CostTerm::kCorner) only.w_corner = opt_.w_corner;
      if (t == CostTerm::kTurnLimit) only.w_turn_limit = opt_.w_turn_limit;
      if (t == CostTerm::kCrossTrack) only.w_cross_track = opt_.w_cross_track;
      if (t == CostTerm::kHeading) only.w_heading = opt_.w_heading;
      if (t == CostTerm::kSpeed) only.w_speed = opt_.w_speed;
      if (t == CostTerm::kTerminal) {
        only.w_terminal_cross_track = opt_.w_terminal_cross_track;
        only.w_terminal_heading = opt_.w_terminal_heading;
        only.w_terminal_speed = opt_.w_terminal_speed;
      }
      const Ocp sub(only, model_);
      for (int k = 0; k < n; ++k) {
        const StateVec s = z.segment<kNx>(s_idx(k));
        StateVec g = StateVec::Zero();
        f += sub.state_cost(k, s, p, grad ? &g : nullptr, nullptr);
        if (grad) grad->segment<kNx>(s_idx(k)) += g;
      }
      return f;
    }
    case CostTerm::kEffort:
    case CostTerm::kSmoothness: {
      const InputVec he = effort_hessian(), hm = smooth_hessian();
      for (int k = 0; k < n; ++k) {
        const InputVec u = z.segment<kNu>(u_idx(k));
        const InputVec ub = k == 0 ? p.u_prev : InputVec(z.segment<kNu>(u_idx(k - 1)));
        if (t == CostTerm::kEffort) {
          f += 0.5 * u.cwiseProduct(he).dot(u);
          if (grad) grad->segment<kNu>(u_idx(k)) += he.cwiseProduct(u);
        } else {
          const InputVec du = u - ub;
          f += 0.5 * du.cwiseProduct(hm).dot(du);
          if (grad) {
            grad->segment<kNu>(u_idx(k)) += hm.cwiseProduct(du);
            if (k > 0) grad->segment<kNu>(u_idx(k - 1)) -= hm.cwiseProduct(du);
          }
        }
      }
      return f;
    }
    case CostTerm::kObstacle: {
      for (int k = 0; k < n; ++k) {
        const double sl = z(sl_idx(k));
        f += opt_.w_obstacle * sl * sl;
        if (grad) (*grad)(sl_idx(k)) += 2.0 * opt_.w_obstacle * sl;
      }
      return f;
    }
  }
  return f;
}

double Ocp::cost(const Eigen::VectorXd& z, const OcpParameters& p, Eigen::VectorXd* grad) const {
  if (grad) grad->setZero(num_vars());
  double f = 0.0;
  Eigen::VectorXd g;
  for (CostTerm t : kAllCostTerms) {
    f += cost_term(t, z, p, grad ? &g : nullptr);
    if (grad) *grad += g;
  }
  return f;
}

Eigen::VectorXd Ocp::constraints(const Eigen::VectorXd& z, const OcpParameters& p) const {
  const int n = opt_.horizon;
  Eigen::VectorXd c(num_constraints());
  for (int k = 0; k < n; ++k) {
    const StateVec sk = k == 0 ? p.s0 : StateVec(z.segment<kNx>(s_idx(k - 1)));
    const InputVec uk = z.segment<kNu>(u_idx(k));
    const InputVec ub = k == 0 ? p.u_prev : InputVec(z.segment<kNu>(u_idx(k - 1)));
    const StateVec s1 = z.segment<kNx>(s_idx(k));
    const int r = kConPerStage * k;
    c.segment<kNx>(r) = s1 - step(sk, uk, p);
    c.segment<kNu>(r + 5) = uk - ub;
    c(r + 8) = forward_speed(s1, p);
    c(r + 9) = p.obs_gradient[k].dot(Eigen::Vector2d(s1(0), s1(1))) + z(sl_idx(k));
  }
  return c;
}

void Ocp::constraint_bounds(const OcpParameters& p, Eigen::VectorXd* lo,
                            Eigen::VectorXd* hi) const {
  const int n = opt_.horizon;
  lo->resize(num_constraints());
  hi->resize(num_constraints());
  const double rt = opt_.rate_throttle_per_s * opt_.step_s,
               rb = opt_.rate_brake_per_s * opt_.step_s;
  for (int k = 0; k < n; ++k) {
    const int r = kConPerStage * k;
    lo->segment<kNx>(r).setZero();
    hi->segment<kNx>(r).setZero();
    (*lo)(r + 5) = -rt;
    (*hi)(r + 5) = rt;
    (*lo)(r + 6) = (*lo)(r + 7) = -rb;
    (*hi)(r + 6) = (*hi)(r + 7) = rb;
    (*lo)(r + 8) = -kInf;
    (*hi)(r + 8) = speed_limit(k, p);
    (*lo)(r + 9) = opt_.clearance_m - p.obs_distance[k] + p.obs_gradient[k].dot(p.obs_point[k]);
    (*hi)(r + 9) = kInf;
  }
}

Eigen::VectorXd Ocp::pack(const Trajectory& t) const {
  const int n = opt_.horizon;
  Eigen::VectorXd z(num_vars());
  for (int k = 0; k < n; ++k) {
    z.segment<kNu>(u_idx(k)) = t.inputs[k];
    z.segment<kNx>(s_idx(k)) = t.states[k + 1];
    z(sl_idx(k)) = t.slacks[k];
  }
  return z;
}

Trajectory Ocp::unpack(const Eigen::VectorXd& z, const OcpParameters& p) const {
  const int n = opt_.horizon;
  Trajectory t;
  t.resize(n);
  t.states[0] = p.s0;
  for (int k = 0; k < n; ++k) {
    t.inputs[k] = z.segment<kNu>(u_idx(k));
    t.states[k + 1] = z.segment<kNx>(s_idx(k));
    t.slacks[k] = z(sl_idx(k));
  }
  return t;
}

}  // namespace vcm::mpc
