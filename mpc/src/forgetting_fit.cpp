#include "vcm/mpc/forgetting_fit.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace vcm::mpc {

ForgettingFit2::ForgettingFit2(double tau_s, const Eigen::Vector2d& prior,
                               const Eigen::Vector2d& prior_weight)
    : tau_s_(tau_s), prior_(prior), weight_(prior_weight) {
  if (!(std::isfinite(tau_s) && tau_s > 0.0 && prior.allFinite() && prior_weight.allFinite() &&
        prior_weight.minCoeff() > 0.0)) {
    throw std::invalid_argument(
        "ForgettingFit2: tau_s must be > 0, the prior finite and its weights finite and > 0");
  }
}

void ForgettingFit2::add(const Eigen::Vector2d& phi, double y, double dt) {
  const double lam = std::exp(-dt / tau_s_);
  a_ = lam * a_ + dt * phi * phi.transpose();
  b_ = lam * b_ + dt * y * phi;
}

bool ForgettingFit2::solve(int i, double lo, double hi, Eigen::Vector2d* theta) const {
  const Eigen::Matrix2d reg = weight_.asDiagonal();
  const Eigen::Vector2d th = (a_ + reg).inverse() * (b_ + weight_.cwiseProduct(prior_));
  if (!th.allFinite()) return false;
  const int j = 1 - i;
  Eigen::Vector2d out;
  out(i) = std::clamp(th(i), lo, hi);
  // With theta(i) at a bound, theta(j) is the fit's best value for it (not the unconstrained one).
  out(j) = out(i) == th(i)
               ? th(j)
               : (b_(j) + weight_(j) * prior_(j) - a_(j, i) * out(i)) / (a_(j, j) + weight_(j));
  if (!out.allFinite()) return false;
  *theta = out;
  return true;
}

void ForgettingFit2::reset() {
  a_.setZero();
  b_.setZero();
}

}  // namespace vcm::mpc
