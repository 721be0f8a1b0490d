// Online fit of the slip difference a turn makes.
//
// In a skid-steer turn the outer track delivers the thrust that overcomes the turning moment,
// so it slips more than the inner one: the estimator's slip difference grows with the
// track-speed difference, i_R - i_L = delta + kappa r, r = D / V_s, D = V_R - V_L [m/s],
// V_s = sqrt(V^2 + v_soft^2) [m/s] with V the mean track speed. kappa depends on the ground (on
// the simulator's mud about 0.5, on sandy loam and grass 0.1-0.3); delta is what does not come
// from the turn (a side slope, the tracks on different soils). TurnSlipFit estimates
// (delta, kappa) by exponentially weighted least squares (forgetting time tau_s) over samples
// with |r| <= max_ratio (the near-linear range: a spinning track's slip saturates), kappa
// regularised towards prior_gain with prior_weight (the information of 0.25 s of turning at
// r = 0.28), so that without turns the prior stands, and delta towards 0 with a negligible
// weight. kappa is clamped to [0, gain_max].
//
// Units SI. validate() and the constructor throw std::invalid_argument naming the field; add()
// ignores non-finite samples and samples below min_speed_mps.
#pragma once

#include <Eigen/Core>

#include "vcm/mpc/forgetting_fit.hpp"

namespace vcm::mpc {

struct TurnSlipFitOptions {
  double tau_s = 10.0;         ///< forgetting time [s]
  double prior_gain = 0.3;     ///< kappa without turns [-]
  double prior_weight = 0.02;  ///< weight of kappa's prior [s] (delta's: kOffsetPriorWeight)
  double gain_max = 0.8;       ///< upper bound of kappa [-]
  double v_soft_mps = 0.5;     ///< v_soft of V_s [m/s]
  double max_ratio = 0.5;      ///< samples with |r| above it are skipped [-]
  double min_speed_mps = 1.0;  ///< samples below this mean track speed are skipped [m/s]
  void validate() const;
};

class TurnSlipFit {
 public:
  static constexpr double kOffsetPriorWeight = 1e-3;  ///< delta's prior weight [s]

  /// Throws std::invalid_argument on bad options.
  explicit TurnSlipFit(TurnSlipFitOptions options = {});

  /// One sample over dt [s], in the travel frame (reversing: the vehicle turned by pi, tracks
  /// swapped): the estimated slips [-] and track speeds [m/s].
  void add(double slip_l, double slip_r, double v_l, double v_r, double dt);
  /// r = D / V_s of track speeds [m/s].
  double ratio(double v_l, double v_r) const;
  /// kappa [-]; the prior before any turn.
  double gain() const { return gain_; }
  /// delta [-].
  double offset() const { return offset_; }
  /// The information about kappa gathered (the weighted sum of r^2 over the window) [s].
  double excitation() const { return fit_.information(1); }
  void reset();
  const TurnSlipFitOptions& options() const { return opt_; }

 private:
  TurnSlipFitOptions opt_;
  ForgettingFit2 fit_;
  double gain_ = 0.0, offset_ = 0.0;
};

}  // namespace vcm::mpc
