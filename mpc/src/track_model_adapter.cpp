#include "vcm/mpc/track_model_adapter.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "vcm/core/validate.hpp"

namespace vcm::mpc {

void TrackModelAdapterOptions::validate() const {
  const check::Fields f("TrackModelAdapterOptions");
  f.require(check::positive(tau_s), "tau_s", "must be > 0 [s]");
  f.require(check::positive(prior_weight), "prior_weight", "must be > 0");
  f.require(check::finite(kd_scale_max) && kd_scale_max >= 1.0, "kd_scale_max", "must be >= 1");
  f.require(check::positive(cd_scale_min) && cd_scale_min <= 1.0, "cd_scale_min",
            "must be in (0, 1]");
  f.require(check::positive(min_speed_mps), "min_speed_mps", "must be > 0 [m/s]");
}

TrackModelAdapter::TrackModelAdapter(TrackModelAdapterOptions options, double k_d, double c_d,
                                     double v_eps)
    : opt_((options.validate(), options)),  // validated before the fit is built from them
      k_d_(k_d),
      c_d_(c_d),
      v_eps_(v_eps),
      fit_(opt_.tau_s, Eigen::Vector2d::Ones(), Eigen::Vector2d::Constant(opt_.prior_weight)) {
  if (!(std::isfinite(k_d) && k_d > 0.0 && std::isfinite(c_d) && c_d > 0.0 && v_eps > 0.0)) {
    throw std::invalid_argument("TrackModelAdapter: k_d, c_d and v_eps must be finite and > 0");
  }
}

void TrackModelAdapter::add(double d_then, double v_then, double db, double d_now, double dt) {
  if (!(dt > 0.0 && std::isfinite(dt) && std::isfinite(d_then) && std::isfinite(v_then) &&
        std::isfinite(db) && std::isfinite(d_now))) {
    return;
  }
  if (std::abs(v_then) < opt_.min_speed_mps) return;
  // D_dot = s_k [k_d db sigma] + s_c [-c_d D]: linear in the scales.
  const Eigen::Vector2d phi(k_d_ * db * std::tanh(v_then / v_eps_), -c_d_ * d_then);
  fit_.add(phi, (d_now - d_then) / dt, dt);
  Eigen::Vector2d th;
  if (!fit_.solve(0, 1.0, opt_.kd_scale_max, &th)) return;
  scales_(0) = th(0);
  scales_(1) = std::clamp(th(1), opt_.cd_scale_min, 1.0 / opt_.cd_scale_min);
}

void TrackModelAdapter::reset() {
  fit_.reset();
  scales_.setOnes();
}

}  // namespace vcm::mpc
