#include "vcm/mpc/turn_slip_fit.hpp"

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

TurnSlipFit::TurnSlipFit(TurnSlipFitOptions options)
    : opt_((options.validate(), options)),  // validated before the fit is built from them
      fit_(opt_.tau_s, Eigen::Vector2d(0.0, opt_.prior_gain),
           Eigen::Vector2d(kOffsetPriorWeight, opt_.prior_weight)) {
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
  Eigen::Vector2d th;
  fit_.add(Eigen::Vector2d(1.0, r), slip_r - slip_l, dt);
  if (!fit_.solve(1, 0.0, opt_.gain_max, &th)) return;
  offset_ = th(0);
  gain_ = th(1);
}

void TurnSlipFit::reset() {
  fit_.reset();
  gain_ = opt_.prior_gain;
  offset_ = 0.0;
}

}  // namespace vcm::mpc
