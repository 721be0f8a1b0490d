// Physical parameters of the simulated tracked vehicle (the plant), with the tracked_15t preset.
// Sources and reasoning for every value: docs/PLANT.md.
#pragma once

#include <string>

namespace YAML {
class Node;
}

namespace vcm::sim {

struct VehicleParams {
  std::string name = "tracked_15t";
  // Body
  double mass_kg = 15000.0;
  double yaw_inertia = 66000.0;  ///< I_z [kg m^2]
  double length_m = 6.5;         ///< footprint length (hull) [m]
  double width_m = 3.1;          ///< footprint width (over tracks) [m]
  double cg_height_m = 1.1;      ///< h [m]
  // Tracks
  double track_gauge_m = 2.5;       ///< B, between track centre lines [m]
  double track_width_m = 0.6;       ///< b, width of one track [m]
  double contact_length_m = 3.8;    ///< L [m]
  double sprocket_radius_m = 0.35;  ///< r_s [m]
  double sprocket_inertia = 400.0;  ///< J per side incl. reflected driveline [kg m^2]
  // Drivetrain (ideal automatic transmission: constant torque, then constant power)
  double engine_power_w = 300e3;              ///< P_max at the sprockets
  double max_drive_torque_nm = 36e3;          ///< total sprocket torque at full throttle, low speed
  double top_speed_mps = 16.667;              ///< governed track speed, forward (60 km/h)
  double reverse_speed_mps = 4.167;           ///< governed track speed, reverse (15 km/h)
  double throttle_lag_s = 0.3;                ///< first-order lag of engine torque
  double throttle_deadband = 0.05;            ///< commands below give no torque
  double driveline_drag_nm_per_radps = 10.0;  ///< viscous loss per sprocket [N m s/rad]
  double shift_max_speed_mps = 0.3;           ///< gear changes only below this ground speed
  // Brakes (per sprocket)
  double max_brake_torque_nm = 25e3;
  double brake_lag_s = 0.15;
  double brake_deadband = 0.05;
  double brake_hysteresis = 0.03;  ///< backlash width on the command
  // Regularisation
  double slip_min_speed_mps = 0.05;      ///< speed below which slip is regularised
  double friction_min_speed_mps = 0.01;  ///< regularising speed of tanh(v/v_f) friction [m/s]
  double brake_min_speed_radps = 0.01;   ///< omega_eps of the brake's tanh(omega/omega_eps) [rad/s]

  /// Throws std::invalid_argument naming the first field that is not finite or out of range.
  void validate() const;
};

/// Preset by name ("tracked_15t"). Throws std::invalid_argument naming the valid presets.
VehicleParams vehicle_preset(const std::string& name);

/// Applies overrides from a YAML map of field names (the struct's names) on top of `base`.
/// Unknown keys are ConfigErrors with file, line and key; `path` is the key path for messages.
VehicleParams vehicle_from_yaml(const YAML::Node& node, const std::string& file,
                                const std::string& path, VehicleParams base);

}  // namespace vcm::sim
