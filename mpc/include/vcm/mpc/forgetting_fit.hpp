// Exponentially weighted least squares in two parameters, regularised towards a prior, with one
// parameter clamped to an interval and the other then re-solved for it: the online fits of the
// MPC's model to the ground (TrackModelAdapter, TurnSlipFit) keep only their regressors.
//
// Minimises sum_j lambda^(T - t_j) dt_j (y_j - phi_j . theta)^2 + sum_i w_i (theta_i - p_i)^2,
// lambda = exp(-dt / tau_s) per sample. Units are the caller's. The constructor throws
// std::invalid_argument unless tau_s > 0, the prior finite and the weights finite and > 0.
#pragma once

#include <Eigen/Core>

namespace vcm::mpc {

class ForgettingFit2 {
 public:
  ForgettingFit2(double tau_s, const Eigen::Vector2d& prior, const Eigen::Vector2d& prior_weight);

  /// The sample y = phi . theta over dt > 0 [s] (the caller checks both for finiteness).
  void add(const Eigen::Vector2d& phi, double y, double dt);
  /// The estimate with theta(i) clamped to [lo, hi] and the other parameter the best for that
  /// value; false (theta unchanged) where it is not finite.
  bool solve(int i, double lo, double hi, Eigen::Vector2d* theta) const;
  /// The weighted sum of phi_i^2 gathered (parameter i's information) [s].
  double information(int i) const { return a_(i, i); }
  void reset();

 private:
  double tau_s_;
  Eigen::Vector2d prior_, weight_;
  Eigen::Matrix2d a_ = Eigen::Matrix2d::Zero();
  Eigen::Vector2d b_ = Eigen::Vector2d::Zero();
};

}  // namespace vcm::mpc
