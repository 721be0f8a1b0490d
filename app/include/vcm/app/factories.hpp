// Controllers and estimators by their command-line names.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "vcm/control/controller.hpp"
#include "vcm/estimation/estimator.hpp"
#include "vcm/sim/simulator.hpp"

namespace vcm::app {

struct RunOptions;
struct Scenario;

/// Every name of the contract, and the ones this build has.
const std::vector<std::string>& controller_names();
const std::vector<std::string>& built_controller_names();
const std::vector<std::string>& estimator_names();
const std::vector<std::string>& built_estimator_names();

/// Throws NotBuiltError for a contract name this build lacks, ConfigError for an unknown name.
std::unique_ptr<control::Controller> make_controller(const RunOptions& options,
                                                     const Scenario& scenario);

/// `sim` is used only by the `truth` oracle; real estimators get sensor messages alone.
std::unique_ptr<estimation::Estimator> make_estimator(const RunOptions& options,
                                                      const Scenario& scenario,
                                                      const sim::Simulator& sim);

/// Folder of the controller gains, the estimator's tuning and the calibration tables:
/// $VCM_CONFIG_DIR, else the source tree's config/ when it exists, else the installed
/// share/vcm/config.
std::string config_dir();
/// Folder of the helper scripts (trial report): $VCM_SCRIPTS_DIR, else the source tree's
/// scripts/ when it exists, else the installed share/vcm/scripts.
std::string scripts_dir();

/// The truth as a VehicleState (for scoring and the `truth` oracle).
VehicleState truth_state(const sim::PlantState& p);

}  // namespace vcm::app
