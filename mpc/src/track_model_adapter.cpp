#include "vcm/mpc/track_model_adapter.hpp"

#include <Eigen/LU>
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
    : opt_(options), k_d_(k_d), c_d_(c_d), v_eps_(v_eps) {
  opt_.validate();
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
  const double y = (d_now - d_then) / dt;
  const double lam = std::exp(-dt / opt_.tau_s);
  a_ = lam * a_ + dt * phi * phi.transpose();
  b_ = lam * b_ + dt * y * phi;
  const double w = opt_.prior_weight;
  const Eigen::Vector2d th =
      (a_ + w * Eigen::Matrix2d::Identity()).inverse() * (b_ + w * Eigen::Vector2d::Ones());
  if (!th.allFinite()) return;
  const double sk = std::clamp(th(0), 1.0, opt_.kd_scale_max);
  // With s_k at a bound, s_c is the fit's best value for that s_k (not the unconstrained one).
  const double sc = sk == th(0) ? th(1) : (b_(1) + w - a_(1, 0) * sk) / (a_(1, 1) + w);
  if (!std::isfinite(sc)) return;
  scales_(0) = sk;
  scales_(1) = std::clamp(sc, opt_.cd_scale_min, 1.0 / opt_.cd_scale_min);
}

void TrackModelAdapter::reset() {
  a_.setZero();
  b_.setZero();
  scales_.setOnes();
}

}  // namespace vcm::mpc
