// Identification manoeuvres on the simulator, the source of the controllers' calibration tables
// (`vcm identify`). The tables come from what the vehicle does (steady speeds, decelerations), not
// from the plant's equations, as they would on the real vehicle.
//
// Throttle table: demand x in [0, 1] (fraction of the top steady speed) -> throttle command, so
// that steady speed is linear in the demand. Brake table: demand x in [0, 1] (fraction of the
// largest deceleration above coasting) -> brake command. Both start at the measured dead-band
// and end at (1, 1).
#pragma once

#include <string>
#include <vector>

#include "vcm/core/calibration_table.hpp"

namespace vcm::app {

struct IdentifyOptions {
  std::string vehicle = "tracked_15t";  ///< preset
  std::string soil = "sandy_loam";      ///< flat ground of this soil
  int throttle_steps = 40;              ///< throttle sweep 0..1 in this many steps
  int brake_steps = 40;                 ///< brake sweep 0..1
  double brake_test_speed_mps = 10.0;   ///< speed from which the brakes are applied
  double max_settle_s = 200.0;          ///< longest wait for a steady speed
  double physics_dt_s = 0.001;
  /// identify_thrust_slip: white noise added to the measured ground and track speeds [m/s, 1
  /// sigma] (GNSS velocity about 0.05, encoders less), from a fixed seed.
  double speed_noise_mps = 0.0;
  /// Throws std::invalid_argument naming the bad field (or an unknown vehicle or soil).
  void validate() const;
};

/// Track-speed model for the MPC, fitted by least squares to a recorded sequence of throttle and
/// brake steps on the simulator (identify_track_model). In the demand space of the calibration
/// tables (u, b_l, b_r in [0, 1], applied through the tables), with V = (V_L + V_R)/2 and
/// D = V_R - V_L (track speeds [m/s]) and sigma(V) = tanh(V / v_eps):
///   dV/dt = k_u u - c1 V - (c0 + k_b (b_l + b_r)/2) sigma(V)
///   dD/dt = k_d (b_l - b_r) sigma(V) - c_d D
/// (an open differential: braking the left track speeds the right one up and turns CCW).
struct TrackModelFit {
  double k_u = 0.0;              ///< drive gain [m/s^2 per unit demand]
  double c1 = 0.0;               ///< linear drag [1/s]
  double c0 = 0.0;               ///< constant resistance [m/s^2]
  double k_b = 0.0;              ///< brake deceleration per unit mean brake demand [m/s^2]
  double k_d = 0.0;              ///< differential gain [m/s^2 per unit of b_l - b_r]
  double c_d = 0.0;              ///< decay of the speed difference [1/s]
  double v_eps = 0.5;            ///< smoothing speed of the sign function [m/s]
  double sample_s = 0.05;        ///< sampling of the record [s]
  double duration_s = 0.0;       ///< length of the record [s]
  double rms_mean_mps2 = 0.0;    ///< rms residual of dV/dt [m/s^2]
  double rms_diff_mps2 = 0.0;    ///< rms residual of dD/dt [m/s^2]
  double rms_pred_1s_mps = 0.0;  ///< rms error of 1 s open-loop predictions of V_L, V_R [m/s]
};

struct IdentifyResult {
  CalibrationTable throttle;
  CalibrationTable brake;
  std::vector<double> throttle_cmd, steady_speed_mps;  ///< the raw sweep
  std::vector<double> brake_cmd, decel_mps2;
  TrackModelFit track_model;  ///< filled by identify_calibration via identify_track_model
};

/// Runs the throttle and brake sweeps for the tables, then identify_track_model on them.
IdentifyResult identify_calibration(const IdentifyOptions& options);

/// Track-speed model identification: a deterministic sequence of 4 s holds of throttle, mean
/// and differential brake demands (through the tables of `tables`) on flat ground of
/// options.soil, sampled at 50 ms; least-squares fit of the model of TrackModelFit to central
/// differences. Throws std::runtime_error if the fit is degenerate.
TrackModelFit identify_track_model(const IdentifyResult& tables, const IdentifyOptions& options);

/// The thrust-slip curve of the ground, from what the vehicle measures in straight driving:
/// ground speed V_g (GNSS velocity on the vehicle), track speeds (encoders), and the
/// acceleration dV_g/dt. Model (both tracks at the mean slip i, TERRAMECHANICS.md):
///   dV_g/dt / g = mu JH(i L / K) - f_r,   JH(x) = sign(x) (1 - (1 - exp(-|x|)) / |x|)
/// with mu the traction coefficient (saturation thrust of both tracks over the weight), K the
/// shear deformation modulus [m], f_r the rolling resistance coefficient, L the contact length.
/// The slip is the plant's: (V - V_g) / max(|V|, |V_g|), negative when braking.
struct ThrustSlipFit {
  double mu = 0.0;                        ///< traction coefficient [-]
  double shear_modulus_m = 0.0;           ///< K [m]
  double rolling_coeff = 0.0;             ///< f_r [-]
  double contact_length_m = 0.0;          ///< L used [m]
  double slip_min = 0.0, slip_max = 0.0;  ///< the slips the manoeuvre covered (the fit's range)
  long samples = 0;
  double rms_mps2 = 0.0;  ///< rms residual of the acceleration [m/s^2]
  /// The model's traction coefficient mu JH(i L / K) at slip i (without f_r) [-].
  double traction(double slip) const;
};

/// Fits ThrustSlipFit to samples (V_g, V_L, V_R [m/s], a [m/s^2]) of straight driving: for each K
/// on a log grid over [1 mm, 0.5 m], then refined, (mu, f_r) by linear least squares; the K of
/// the smallest residual. Samples below min_speed_mps of ground speed or with a slip beyond
/// 0.95 are left out. Throws std::invalid_argument on inputs of different sizes and
/// std::runtime_error when fewer than 50 samples remain or the slips span less than 0.005.
ThrustSlipFit fit_thrust_slip(const std::vector<double>& v_ground, const std::vector<double>& v_l,
                              const std::vector<double>& v_r, const std::vector<double>& accel,
                              double contact_length_m, double min_speed_mps = 1.0);

/// The excitation manoeuvre on flat ground of options.soil (throttle from rest, coasting, brake
/// applications of both tracks, at several levels; about 80 s), sampled at 50 ms, the
/// acceleration from central differences over 0.1 s within a hold, then fit_thrust_slip.
/// Throws as fit_thrust_slip.
ThrustSlipFit identify_thrust_slip(const IdentifyOptions& options);

/// `vcm identify --thrust-slip`'s output: the fit as a YAML document (`thrust_slip:` with the
/// soil, the parameters, the slips covered, the samples and the residual).
std::string thrust_slip_yaml(const ThrustSlipFit& fit, const IdentifyOptions& options);

/// The calibration file (as read by control::load_calibration), with the raw sweeps and the
/// `track_model:` section (read by the MPC).
std::string calibration_yaml(const IdentifyResult& result, const IdentifyOptions& options);

}  // namespace vcm::app
