// What the vehicle-side runtime knows of the vehicle it drives: its geometry, from
// config/vehicles/NAME.yaml (or, under the simulator, from the simulated vehicle's description).
// Units SI.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "vcm/control/controller.hpp"
#include "vcm/drivers/devices.hpp"
#include "vcm/estimation/estimator.hpp"

namespace vcm::app {

struct VehicleDescription {
  std::string name = "tracked_15t";
  double track_gauge_m = 2.5;  ///< between the track centre lines [m]
  double length_m = 6.5;       ///< footprint [m]
  double width_m = 3.2;        ///< footprint [m]
  /// The sprocket encoders, for devices that do not report them (the wire) [counts/rev], [m].
  double encoder_counts_per_rev = 4096.0;
  double sprocket_radius_m = 0.35;
  /// The GNSS receiver's errors are correlated in time (code multipath: every real receiver);
  /// the estimator then keeps its GNSS bias states. false: white errors whose sigma the
  /// receiver reports truly (the simulator's `errors: ideal` receiver).
  bool gnss_errors_correlated = true;
  /// Throws std::invalid_argument naming the bad field.
  void validate() const;
  /// Radius of the circle around the footprint [m].
  double circumscribed_radius_m() const;
};

/// Reads config/vehicles/NAME.yaml (keys: name, track_gauge_m, length_m, width_m,
/// encoder_counts_per_rev, sprocket_radius_m, gnss_errors_correlated). Throws
/// ConfigError with file, line and key.
VehicleDescription load_vehicle_description(const std::string& path);

/// Folder of the controller gains, the estimator's tuning, the vehicle descriptions and the
/// calibration tables: $VCM_CONFIG_DIR, else the source tree's config/ when it exists, else the
/// installed share/vcm/config.
std::string config_dir();

/// Every controller name of the contract, and the ones this build has.
const std::vector<std::string>& controller_names();
const std::vector<std::string>& built_controller_names();
/// The estimators Autonomy can build ("truth" is the simulation harness's oracle).
const std::vector<std::string>& estimator_names();
const std::vector<std::string>& built_estimator_names();

/// Throws ConfigError ("FLAG V: unknown value (expected a|b)") unless v is in `valid`, and
/// NotBuiltError unless it is in `built`.
void require_name(const std::string& flag, const std::string& v,
                  const std::vector<std::string>& valid, const std::vector<std::string>& built);

/// The named controller with its gains from config_dir(). Throws ConfigError / NotBuiltError.
std::unique_ptr<control::Controller> make_controller(const std::string& name,
                                                     const std::string& solver,
                                                     const VehicleDescription& vehicle);

/// The controller of TELEOP: the rule controller of rule.yaml with its setpoints truncated at
/// max_speed_mps (the mode's limit) instead of 20 km/h.
std::unique_ptr<control::Controller> make_teleop_controller(double max_speed_mps);

/// slip or noslip, tuned from config_file (empty: config_dir()/estimator/slip.yaml), with the
/// vehicle's gauge, the encoders' resolution and sprocket radius, and the declared start
/// heading. Throws ConfigError (a bad tuning file names its file, line and key) /
/// NotBuiltError.
std::unique_ptr<estimation::Estimator> make_estimator(const std::string& name,
                                                      const VehicleDescription& vehicle,
                                                      const drivers::Encoders& encoders,
                                                      double initial_yaw,
                                                      const std::string& config_file = {});

}  // namespace vcm::app
