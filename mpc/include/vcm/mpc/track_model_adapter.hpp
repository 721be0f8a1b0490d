// Online fit of the track-speed difference model to the soil.
//
// The identified model (vcm identify, on sandy loam) is D_dot = k_d (b_l - b_r) sigma(V) - c_d D
// with D = V_R - V_L [m/s], brake demands b in [0, 1] and sigma(V) = tanh(V / v_eps). On mud a
// braked track lets the other spin up through the open differential, so D responds several times
// faster than identified. TrackModelAdapter estimates the scales (s_k, s_c) of k_d and c_d from
// measured steps by exponentially weighted least squares (forgetting time tau_s), regularised
// towards (1, 1) with prior_weight, so that without excitation (no brake difference, D near 0)
// the identified values stand. The scales are clamped to s_k in [1, kd_scale_max] (the
// identification's firm soil is taken as the least responsive) and s_c in
// [cd_scale_min, 1 / cd_scale_min].
//
// Units SI. validate() and the constructor throw std::invalid_argument naming the field; add()
// ignores non-finite or non-positive-dt samples.
#pragma once

#include <Eigen/Core>

#include "vcm/mpc/forgetting_fit.hpp"

namespace vcm::mpc {

struct TrackModelAdapterOptions {
  double tau_s = 5.0;          ///< forgetting time [s]
  double prior_weight = 0.05;  ///< weight of the identified values [(m/s^2)^2 s]
  double kd_scale_max = 12.0;  ///< upper bound of the k_d scale (lower: 1)
  double cd_scale_min = 0.2;   ///< bounds of the c_d scale: [min, 1/min]
  double min_speed_mps = 1.0;  ///< samples below this mean track speed are skipped
  void validate() const;
};

class TrackModelAdapter {
 public:
  /// The identified model's k_d [m/s^2 per unit brake-demand difference], c_d [1/s] and
  /// v_eps [m/s]. Throws std::invalid_argument unless all are finite and > 0.
  TrackModelAdapter(TrackModelAdapterOptions options, double k_d, double c_d, double v_eps);

  /// One step, in the travel frame (reversing: the vehicle turned by pi, tracks swapped): the
  /// track-speed difference D = V_R - V_L [m/s] and the signed mean track speed V [m/s] at the
  /// start, D at the end after dt [s], under the brake-demand difference db = b_l - b_r held over
  /// it. (The demands, not the brakes' response: the fit's scales absorb the actuator lag.)
  void add(double d_then, double v_then, double db, double d_now, double dt);
  /// (s_k, s_c); (1, 1) before any sample.
  Eigen::Vector2d scales() const { return scales_; }
  void reset();

 private:
  TrackModelAdapterOptions opt_;
  double k_d_, c_d_, v_eps_;
  ForgettingFit2 fit_;
  Eigen::Vector2d scales_ = Eigen::Vector2d::Ones();
};

}  // namespace vcm::mpc
