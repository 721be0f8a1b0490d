// The estimator's tuning from YAML (config/estimator/slip.yaml): process and measurement noise,
// bounds, hold and free-track thresholds, gating, initial uncertainties, history and health
// limits. Units are those of the option fields (slip_ekf.hpp, slip_estimator.hpp): SI, angles in
// rad, noise densities per sqrt(s).
//
// The vehicle's geometry (track gauge, sprocket radius, encoder resolution), estimate_slips
// (`--estimator slip|noslip`) and initial_yaw (the mission's start heading) are not in the file:
// the runtime sets them from the scenario.
//
// Throws ConfigError "FILE:LINE:COL: KEY: ..." on a wrong type or an unknown key, and
// "FILE: ..." naming the field when the loaded options fail validate(); nothing is half-applied.
#pragma once

#include <map>
#include <string>

#include "vcm/estimation/slip_estimator.hpp"

namespace YAML {
class Node;
}

namespace vcm::estimation {

/// Reads the keys present in `node` (a map; every key optional) over `base`.
SlipEstimatorOptions slip_estimator_options_from_yaml(const YAML::Node& node,
                                                      const std::string& file,
                                                      SlipEstimatorOptions base = {});
SlipEstimatorOptions load_slip_estimator_options(const std::string& path);

/// Every key the file may hold, with its value in `o` (booleans and integers as 0/1 and their
/// value): for logging a run's tuning and for checking a file against the defaults.
std::map<std::string, double> slip_estimator_tuning(const SlipEstimatorOptions& o);

}  // namespace vcm::estimation
