// The tracked-vehicle plant: a planar rigid body on the terrain of a World, two tracks whose
// thrust follows the Janosi-Hanamoto shear law, rolling, grade and skid-steer resistances, and a
// drivetrain (throttle lag and dead-band, ideal transmission, open differential, gear, brakes with
// dead-band, hysteresis and lag). Equations: ../shared/TERRAMECHANICS.md, values: docs/PLANT.md.
// This is deliberately richer than the controllers' kinematic model (vcm/core/kinematic_model.hpp).
//
// Frames: world ENU, body REP-103; SI units. Integration: semi-implicit Euler at a fixed step, the
// stiff sprocket equations linearly implicit, deterministic.
#pragma once

#include "vcm/core/types.hpp"
#include "vcm/sim/vehicle_params.hpp"
#include "vcm/sim/world.hpp"

namespace vcm::sim {

/// Everything the plant knows. Only sim/, the drivers' sim backend and the scoring read it.
struct PlantState {
  double t = 0.0;
  Pose2 pose;               ///< reference point (footprint centre) on the ground
  double z = 0.0;           ///< terrain elevation under it [m]
  double vx = 0.0;          ///< body forward speed over ground [m/s]
  double vy = 0.0;          ///< body lateral speed [m/s]
  double wz = 0.0;          ///< body yaw rate [rad/s]
  double roll = 0.0;        ///< [rad], positive left side up
  double pitch = 0.0;       ///< [rad], positive nose down
  double omega_l = 0.0;     ///< left sprocket speed [rad/s]
  double omega_r = 0.0;     ///< right sprocket speed [rad/s]
  double v_l = 0.0;         ///< left track speed r_s*omega_l [m/s]
  double v_r = 0.0;         ///< right track speed [m/s]
  double v_ground_l = 0.0;  ///< V_P = vx - wz B/2 [m/s]
  double v_ground_r = 0.0;  ///< V_Q = vx + wz B/2 [m/s]
  double slip_l = 0.0;      ///< seed i_L = (V_L - V_P)/V_L, clamped to [-1, 1]; 0 if |V_L| small
  double slip_r = 0.0;      ///< seed i_R, likewise
  double slip_s = 0.0;      ///< seed i_s = vy/vx; 0 if |vx| small
  double thrust_l = 0.0;    ///< soil thrust on the left track [N]
  double thrust_r = 0.0;
  double drive_torque = 0.0;    ///< total drive torque after the lag [N m], signed by gear
  double brake_torque_l = 0.0;  ///< brake torque capacity, left [N m]
  double brake_torque_r = 0.0;
  double brake_cmd_l = 0.0;  ///< brake command after dead-band and hysteresis [0..1]
  double brake_cmd_r = 0.0;
  Gear gear = Gear::kNeutral;
  // Diagnostics of the last step (forces as applied by the implicit step).
  double normal_load_l = 0.0;  ///< normal load on the left track [N]
  double normal_load_r = 0.0;
  double rolling_l = 0.0;  ///< rolling resistance of the left track, along +x when positive [N]
  double rolling_r = 0.0;
  double turn_moment = 0.0;    ///< skid-steer lateral resistance moment M_r (opposes wz) [N m]
  double lateral_force = 0.0;  ///< lateral sliding force F_lat (body y) [N]
  double ax = 0.0;             ///< body forward acceleration over the last step [m/s^2]
};

class TrackedVehiclePlant {
 public:
  /// Throws std::invalid_argument if params.validate() fails. The world must outlive the plant.
  TrackedVehiclePlant(const VehicleParams& params, const World& world);

  /// Places the vehicle at rest at `pose` (elevation and attitude from the terrain), in `gear`.
  void reset(const Pose2& pose, Gear gear = Gear::kNeutral, double t = 0.0);

  /// Latches a drive-by-wire command (values are clamped to [0, 1]; NaN counts as 0 throttle and
  /// full brakes). A gear change is accepted only while |ground speed| < shift_max_speed_mps;
  /// otherwise the current gear is kept.
  void command(const DbwCommand& cmd);

  /// Advances by dt seconds (dt in (0, 0.01]; throws std::invalid_argument otherwise).
  void step(double dt);

  const PlantState& state() const { return state_; }
  const VehicleParams& params() const { return params_; }
  Footprint footprint() const { return {params_.length_m, params_.width_m}; }

 private:
  VehicleParams params_;
  const World& world_;
  PlantState state_;
  DbwCommand cmd_;
  double throttle_filtered_ = 0.0;
  double brake_hyst_l_ = 0.0;
  double brake_hyst_r_ = 0.0;
  double brake_lag_l_ = 0.0;  ///< brake command after the lag, left [0..1]
  double brake_lag_r_ = 0.0;
  // Filter coefficients 1 - exp(-dt/tau), cached for the last dt.
  double cached_dt_ = -1.0;
  double alpha_throttle_ = 1.0;
  double alpha_brake_ = 1.0;
};

}  // namespace vcm::sim
