// What the simulation harness adds to the vehicle-side factories (vehicle.hpp): the truth
// oracle, the simulated vehicle's description, and the scripts folder.
#pragma once

#include <memory>
#include <string>

#include "vcm/app/vehicle.hpp"
#include "vcm/estimation/estimator.hpp"
#include "vcm/sim/simulator.hpp"

namespace vcm::app {

/// `--estimator truth`: an oracle that hands the controllers the plant's true state. It exists to
/// separate control from estimation in trials; it is not an estimator a vehicle could run.
std::unique_ptr<estimation::Estimator> make_truth_oracle(const sim::Simulator& sim);

/// The simulated vehicle as the vehicle-side runtime knows it: its geometry, and whether its GNSS
/// receiver's errors are correlated in time.
VehicleDescription describe(const sim::VehicleParams& vehicle, const std::string& name,
                            const sim::GnssParams& gnss);

/// Folder of the helper scripts (trial report): $VCM_SCRIPTS_DIR, else the source tree's
/// scripts/ when it exists, else the installed share/vcm/scripts.
std::string scripts_dir();

/// The truth as a VehicleState (for scoring and the `truth` oracle).
VehicleState truth_state(const sim::PlantState& p);

}  // namespace vcm::app
