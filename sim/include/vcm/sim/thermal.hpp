// The vehicle's temperatures: lumped thermal masses that heat with the work the drivetrain does
// and cool towards the ambient air. Each mass m follows
//
//   C_m dT_m/dt = Q_m - UA_m (T_m - T_ambient)
//
//   engine coolant    Q = heat fraction x engine power + idle heat; UA = bypass + radiator x the
//                     thermostat's opening (closed below thermostat_open_c, open at _full_c)
//   transmission oil  Q = (1 - efficiency) x engine power + churning; UA = bypass + oil cooler x
//                     its thermostat's opening (likewise)
//   each brake        Q = brake torque x |sprocket speed| (the friction power); UA grows with speed
//   electronics box   Q = the electronics' dissipation; UA = the box's fan
//
// with engine power = sprocket power / transmission efficiency. Values and their sources:
// docs/PLANT.md "Temperatures". Units: deg C, W, J/K, W/K, s. Deterministic.
#pragma once

#include <array>
#include <deque>
#include <optional>
#include <vector>

#include "vcm/core/sensor_messages.hpp"
#include "vcm/sim/plant.hpp"

namespace vcm::sim {

struct ThermalParams {
  // Engine coolant (with the block's share of the engine's mass)
  double coolant_capacity_j_per_k = 400e3;
  double coolant_heat_fraction = 0.6;  ///< of the engine's brake power, into the coolant
  double engine_idle_heat_w = 12e3;
  double radiator_ua_w_per_k = 4000.0;  ///< thermostat open, fan on
  double coolant_bypass_ua_w_per_k = 100.0;
  double thermostat_open_c = 82.0;  ///< starts opening
  double thermostat_full_c = 92.0;  ///< fully open
  // Transmission oil (with the housing)
  double trans_capacity_j_per_k = 120e3;
  double trans_efficiency = 0.78;  ///< sprocket power / engine power (converter range)
  double trans_churning_w = 1500.0;
  double trans_cooler_ua_w_per_k = 880.0;  ///< thermostat open
  double trans_bypass_ua_w_per_k = 60.0;
  double trans_thermostat_open_c = 80.0;
  double trans_thermostat_full_c = 90.0;
  // Brakes, per side (the disc pack)
  double brake_capacity_j_per_k = 23e3;
  double brake_ua_w_per_k = 25.0;          ///< standing
  double brake_ua_per_mps_w_per_k = 15.0;  ///< added per m/s of ground speed
  // Electronics box
  double electronics_capacity_j_per_k = 20e3;
  double electronics_heat_w = 150.0;
  double electronics_ua_w_per_k = 15.0;
  /// Throws std::invalid_argument naming the first field that is not finite or out of range.
  void validate() const;
};

/// The temperatures at the start: given ones where set, else a vehicle warmed up at idle in
/// `ambient_c` (coolant at its thermostat, the oil warm, brakes and electronics near ambient).
struct ThermalInitial {
  std::optional<double> coolant_c, trans_oil_c, brake_l_c, brake_r_c, electronics_c;
};

class ThermalModel {
 public:
  /// Throws std::invalid_argument on bad parameters, an ambient outside [-40, 65] deg C or an
  /// initial temperature outside [-40, 400] deg C.
  ThermalModel(const ThermalParams& p, double ambient_c, const ThermalInitial& initial = {});
  /// Advances to the plant state s (its time s.t; the first call only starts the clock).
  /// `vehicle` gives the sprocket radius. Throws std::invalid_argument on a time going back.
  void update(const PlantState& s, const VehicleParams& vehicle);

  double temperature(HealthSensor h) const;  ///< NaN for kComputer (not simulated)
  double ambient_c() const { return ambient_; }
  const ThermalParams& params() const { return p_; }
  /// The heat flows of the last update [W] (for tests and docs).
  double engine_power_w() const { return engine_power_; }
  double brake_power_w(int side) const { return brake_power_[side]; }

 private:
  ThermalParams p_;
  double ambient_;
  double coolant_, trans_, brake_[2], elec_;
  double engine_power_ = 0.0;
  double brake_power_[2] = {0.0, 0.0};
  bool started_ = false;
  double t_ = 0.0;
};

/// The vehicle's temperature sensors, read by its engine and transmission controllers and sent on
/// the bus: every temperature of the model at rate_hz, quantised to resolution_c.
struct HealthSensorParams {
  double rate_hz = 1.0;
  double resolution_c = 0.1;
  void validate() const;
};

class HealthSensorModel {
 public:
  explicit HealthSensorModel(const HealthSensorParams& p);
  void update(const PlantState& s, const ThermalModel& thermal);
  /// Moves the readings due at or before t into *out.
  void drain(double t, std::vector<HealthReading>* out);
  const HealthSensorParams& params() const { return p_; }

 private:
  HealthSensorParams p_;
  bool started_ = false;
  double next_t_ = 0.0;
  std::deque<HealthReading> queue_;
};

}  // namespace vcm::sim
