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
  /// Throws std::invalid_argument naming the bad field (or an unknown vehicle or soil).
  void validate() const;
};

struct IdentifyResult {
  CalibrationTable throttle;
  CalibrationTable brake;
  std::vector<double> throttle_cmd, steady_speed_mps;  ///< the raw sweep
  std::vector<double> brake_cmd, decel_mps2;
};

IdentifyResult identify_calibration(const IdentifyOptions& options);

/// The calibration file (as read by control::load_calibration), with the raw sweeps.
std::string calibration_yaml(const IdentifyResult& result, const IdentifyOptions& options);

}  // namespace vcm::app
