#include "vcm/mpc/turn_slip_fit.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>

#include "vcm/core/validate.hpp"

namespace vcm::mpc {

void TurnSlipFitOptions::validate() const {
  const check::Fields f("TurnSlipFitOptions");
  f.require(check::positive(tau_s), "tau_s", "must be > 0 [s]");
  f.require(check::finite(prior_gain) && prior_gain >= 0.0 && prior_gain <= gain_max, "prior_gain",
            "must be in [0, gain_max]");
  f.require(check::positive(prior_weight), "prior_weight", "must be > 0 [s]");
  f.require(check::finite(gain_max) && gain_max >= 0.0 && gain_max < 1.0, "gain_max",
            "must be in [0, 1)");
  f.require(check::positive(v_soft_mps), "v_soft_mps", "must be > 0 [m/s]");
  f.require(check::positive(max_ratio), "max_ratio", "must be > 0");
  f.require(check::positive(min_speed_mps), "min_speed_mps", "must be > 0 [m/s]");
}

TurnSlipFit::TurnSlipFit(TurnSlipFitOptions options) : opt_(options) {
  opt_.validate();
  reset();
}

double TurnSlipFit::ratio(double v_l, double v_r) const {
  const double v = 0.5 * (v_l + v_r);
  return (v_r - v_l) / std::hypot(v, opt_.v_soft_mps);
}

void TurnSlipFit::add(double slip_l, double slip_r, double v_l, double v_r, double dt) {
  if (!(dt > 0.0 && std::isfinite(dt) && std::isfinite(slip_l) && std::isfinite(slip_r) &&
        std::isfinite(v_l) && std::isfinite(v_r))) {
    return;
  }
  if (0.5 * (v_l + v_r) < opt_.min_speed_mps) return;
  const double r = ratio(v_l, v_r);
  if (std::abs(r) > opt_.max_ratio) return;
  const Eigen::Vector2d phi(1.0, r);
  const double lam = std::exp(-dt / opt_.tau_s);
  a_ = lam * a_ + dt * phi * phi.transpose();
  b_ = lam * b_ + dt * (slip_r - slip_l) * phi;
  const double w = opt_.prior_weight, w0 = kOffsetPriorWeight;
  const Eigen::Matrix2d reg = Eigen::Vector2d(w0, w).asDiagonal();
  const Eigen::Vector2d th =
      (a_ + reg).inverse() * (b_ + Eigen::Vector2d(0.0, w * opt_.prior_gain));
  if (!th.allFinite()) return;
  const double k = std::clamp(th(1), 0.0, opt_.gain_max);
  // With kappa at a bound, delta is the fit's best value for that kappa.
  offset_ = k == th(1) ? th(0) : (b_(0) - a_(0, 1) * k) / (a_(0, 0) + w0);
  gain_ = k;
}

void TurnSlipFit::reset() {
  a_.setZero();
  b_.setZero();
  gain_ = opt_.prior_gain;
  offset_ = 0.0;
}

}  // namespace vcm::mpc
