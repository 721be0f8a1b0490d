#include "vcm/app/vehicle.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>

#include "vcm/app/controller_selector.hpp"
#include "vcm/control/pid_controller.hpp"
#include "vcm/control/rule_controller.hpp"
#include "vcm/core/error.hpp"
#include "vcm/core/validate.hpp"
#include "vcm/core/yaml_config.hpp"
#include "vcm/estimation/estimator_config.hpp"
#include "vcm/estimation/slip_estimator.hpp"
#include "vcm/mpc/mpc_controller.hpp"

namespace vcm::app {

void VehicleDescription::validate() const {
  const check::Fields f("VehicleDescription");
  f.require(!name.empty(), "name", "must not be empty");
  f.require(check::positive(track_gauge_m), "track_gauge_m", "must be > 0");
  f.require(check::positive(length_m), "length_m", "must be > 0");
  f.require(check::positive(width_m) && width_m >= track_gauge_m, "width_m",
            "must be > 0 and at least track_gauge_m");
  f.require(check::positive(encoder_counts_per_rev), "encoder_counts_per_rev", "must be > 0");
  f.require(check::positive(sprocket_radius_m), "sprocket_radius_m", "must be > 0");
}

double VehicleDescription::circumscribed_radius_m() const {
  return std::hypot(0.5 * length_m, 0.5 * width_m);
}

VehicleDescription load_vehicle_description(const std::string& path) {
  const YAML::Node root = load_yaml_file(path);
  YamlMap m(root, path, "");
  VehicleDescription v;
  m.get("name", &v.name);
  m.get("track_gauge_m", &v.track_gauge_m);
  m.get("length_m", &v.length_m);
  m.get("width_m", &v.width_m);
  m.get("encoder_counts_per_rev", &v.encoder_counts_per_rev);
  m.get("sprocket_radius_m", &v.sprocket_radius_m);
  m.get("gnss_errors_correlated", &v.gnss_errors_correlated);
  m.finish();
  validate_from_yaml(v, root, path);
  return v;
}

std::string config_dir() {
  if (const char* env = std::getenv("VCM_CONFIG_DIR"); env && *env) return env;
  if (std::filesystem::exists(VCM_CONFIG_DIR)) return VCM_CONFIG_DIR;
  return VCM_INSTALLED_CONFIG_DIR;
}

const std::vector<std::string>& controller_names() {
  static const std::vector<std::string> v = {"pid", "rule", "mpc", "auto"};
  return v;
}
const std::vector<std::string>& built_controller_names() {
  static const std::vector<std::string> v = {"pid", "rule", "mpc", "auto"};
  return v;
}
const std::vector<std::string>& estimator_names() {
  static const std::vector<std::string> v = {"slip", "noslip", "truth"};
  return v;
}
void require_name(const std::string& flag, const std::string& v,
                  const std::vector<std::string>& valid, const std::vector<std::string>& built) {
  auto join = [](const std::vector<std::string>& set) {
    std::string out;
    for (const auto& s : set) out += (out.empty() ? "" : "|") + s;
    return out;
  };
  if (std::find(valid.begin(), valid.end(), v) == valid.end()) {
    throw ConfigError(flag + " " + v + ": unknown value (expected " + join(valid) + ")");
  }
  if (std::find(built.begin(), built.end(), v) == built.end()) {
    throw NotBuiltError(flag + " " + v +
                        " is not built yet (available in this build: " + join(built) + ")");
  }
}

const std::vector<std::string>& built_estimator_names() {
  static const std::vector<std::string> v = {"slip", "noslip", "truth"};
  return v;
}

std::unique_ptr<control::Controller> make_controller(const std::string& name,
                                                     const std::string& solver,
                                                     const VehicleDescription& vehicle) {
  if (name == "pid") {
    return std::make_unique<control::PidController>(
        control::load_pid_options(config_dir() + "/controllers/pid.yaml"));
  }
  if (name == "mpc") {
    // Tables and track model from config/calibration (via mpc.yaml), the fallback from
    // rule.yaml; the track gauge is the vehicle's geometry (as the estimator gets it).
    mpc::MpcControllerOptions mo = mpc::load_mpc_options(config_dir() + "/controllers/mpc.yaml");
    mo.backend = solver;
    mo.ocp.track_gauge_m = vehicle.track_gauge_m;
    try {
      return std::make_unique<mpc::MpcController>(std::move(mo));
    } catch (const std::invalid_argument& e) {
      throw ConfigError(vehicle.name + ": --controller mpc: " + e.what());
    }
  }
  if (name == "rule") {
    return std::make_unique<control::RuleController>(
        control::load_rule_options(config_dir() + "/controllers/rule.yaml"));
  }
  if (name == "auto") {
    const std::string file = config_dir() + "/controllers/auto.yaml";
    SelectorTable table = load_selector_table(file);
    SwitchingController::Candidates cand;
    for (const std::string& c : table.controllers()) {
      if (c == "rule:pid" || c == "rule:sliding_mode") {
        control::RuleControllerOptions o =
            control::load_rule_options(config_dir() + "/controllers/rule.yaml");
        o.law =
            c == "rule:pid" ? control::OrientationLaw::kPid : control::OrientationLaw::kSlidingMode;
        cand[c] = std::make_unique<control::RuleController>(std::move(o));
      } else {
        cand[c] = make_controller("mpc", c.substr(4), vehicle);
      }
    }
    try {
      return std::make_unique<SwitchingController>(std::move(table), std::move(cand));
    } catch (const std::invalid_argument& e) {
      throw ConfigError(file + ": " + e.what());
    }
  }
  throw NotBuiltError("--controller " + name + " is not built yet");
}

std::unique_ptr<control::Controller> make_teleop_controller(double max_speed_mps) {
  control::RuleControllerOptions o =
      control::load_rule_options(config_dir() + "/controllers/rule.yaml");
  o.max_speed_mps = max_speed_mps;
  return std::make_unique<control::RuleController>(o);
}

std::unique_ptr<estimation::Estimator> make_estimator(const std::string& name,
                                                      const VehicleDescription& vehicle,
                                                      const drivers::Encoders& encoders,
                                                      double initial_yaw,
                                                      const std::string& config_file) {
  if (name == "slip" || name == "noslip") {
    // Tuning from config/estimator/slip.yaml; the estimator knows the vehicle's geometry and its
    // sensors' resolution, and the mission's declared start heading (the operator's initial
    // alignment), never the plant's state.
    estimation::SlipEstimatorOptions eo = estimation::load_slip_estimator_options(
        config_file.empty() ? config_dir() + "/estimator/slip.yaml" : config_file);
    eo.ekf.track_gauge_m = vehicle.track_gauge_m;
    eo.ekf.sprocket_radius_m = encoders.sprocket_radius_m();
    eo.ekf.counts_per_rev = encoders.counts_per_rev();
    eo.ekf.estimate_slips = name == "slip";
    eo.ekf.initial_yaw = initial_yaw;
    // A receiver whose errors are white and truly reported needs no bias states.
    if (!vehicle.gnss_errors_correlated) eo.ekf.gnss_bias_fraction = 0.0;
    try {
      return std::make_unique<estimation::SlipEstimator>(eo);
    } catch (const std::invalid_argument& e) {
      throw ConfigError(vehicle.name + ": --estimator " + name + ": " + e.what());
    }
  }
  throw NotBuiltError("--estimator " + name + " is not built in the vehicle-side runtime");
}

}  // namespace vcm::app
