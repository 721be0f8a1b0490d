#include "vcm/app/factories.hpp"

#include <cstdlib>
#include <filesystem>
#include "vcm/app/runtime.hpp"
#include "vcm/app/scenario.hpp"

#include "vcm/control/pid_controller.hpp"
#include "vcm/control/rule_controller.hpp"
#include "vcm/core/error.hpp"
#include "vcm/estimation/estimator_config.hpp"
#include "vcm/estimation/slip_estimator.hpp"
#include "vcm/mpc/mpc_controller.hpp"

namespace vcm::app {
namespace {

// `--estimator truth`: an oracle that hands the controllers the plant's true state. It exists to
// separate control from estimation in trials; it is not an estimator a vehicle could run.
class TruthOracle final : public estimation::Estimator {
 public:
  explicit TruthOracle(const sim::Simulator& sim) : sim_(sim) {}
  std::string name() const override { return "truth"; }
  void add(const EncoderReading&) override {}
  void add(const GnssFix&) override {}
  void add(const ImuReading&) override {}
  void update(double) override { state_ = truth_state(sim_.truth()); }
  VehicleState estimate() const override { return state_; }
  estimation::EstimatorStatus status() const override {
    return state_.valid ? estimation::EstimatorStatus::kOk
                        : estimation::EstimatorStatus::kUninitialised;
  }
  void reset() override { state_ = VehicleState{}; }

 private:
  const sim::Simulator& sim_;
  VehicleState state_;
};

}  // namespace

const std::vector<std::string>& controller_names() {
  static const std::vector<std::string> v = {"pid", "rule", "mpc"};
  return v;
}
const std::vector<std::string>& built_controller_names() {
  static const std::vector<std::string> v = {"pid", "rule", "mpc"};
  return v;
}
const std::vector<std::string>& estimator_names() {
  static const std::vector<std::string> v = {"slip", "noslip", "truth"};
  return v;
}
const std::vector<std::string>& built_estimator_names() {
  static const std::vector<std::string> v = {"slip", "noslip", "truth"};
  return v;
}

VehicleState truth_state(const sim::PlantState& p) {
  VehicleState s;
  s.t = p.t;
  s.pose = p.pose;
  s.vx = p.vx;
  s.vy = p.vy;
  s.wz = p.wz;
  s.roll = p.roll;
  s.pitch = p.pitch;
  s.v_l = p.v_l;
  s.v_r = p.v_r;
  s.slip_l = p.slip_l;
  s.slip_r = p.slip_r;
  s.slip_s = p.slip_s;
  s.valid = true;
  return s;
}

std::string config_dir() {
  if (const char* env = std::getenv("VCM_CONFIG_DIR"); env && *env) return env;
  if (std::filesystem::exists(VCM_CONFIG_DIR)) return VCM_CONFIG_DIR;
  return VCM_INSTALLED_CONFIG_DIR;
}

std::string scripts_dir() {
  if (const char* env = std::getenv("VCM_SCRIPTS_DIR"); env && *env) return env;
  if (std::filesystem::exists(VCM_SCRIPTS_DIR)) return VCM_SCRIPTS_DIR;
  return VCM_INSTALLED_SCRIPTS_DIR;
}

std::unique_ptr<control::Controller> make_controller(const RunOptions& o, const Scenario& sc) {
  if (o.controller == "pid") return std::make_unique<control::PidController>();
  if (o.controller == "mpc") {
    // Tables and track model from config/calibration (via mpc.yaml), the fallback from
    // rule.yaml; the track gauge is the vehicle's geometry (as the estimator gets it).
    mpc::MpcControllerOptions mo = mpc::load_mpc_options(config_dir() + "/controllers/mpc.yaml");
    mo.backend = o.solver;
    mo.ocp.track_gauge_m = sc.vehicle.track_gauge_m;
    try {
      return std::make_unique<mpc::MpcController>(std::move(mo));
    } catch (const std::invalid_argument& e) {
      throw ConfigError(sc.source + ": --controller mpc: " + e.what());
    }
  }
  if (o.controller == "rule") {
    return std::make_unique<control::RuleController>(
        control::load_rule_options(config_dir() + "/controllers/rule.yaml"));
  }
  throw NotBuiltError("--controller " + o.controller + " is not built yet");
}

std::unique_ptr<estimation::Estimator> make_estimator(const RunOptions& o, const Scenario& sc,
                                                      const sim::Simulator& sim) {
  if (o.estimator == "truth") return std::make_unique<TruthOracle>(sim);
  if (o.estimator == "slip" || o.estimator == "noslip") {
    // Tuning from config/estimator/slip.yaml; the estimator knows the vehicle's geometry and its
    // sensors' resolution, and the mission's declared start heading (the operator's initial
    // alignment), never the plant's state.
    estimation::SlipEstimatorOptions eo =
        estimation::load_slip_estimator_options(config_dir() + "/estimator/slip.yaml");
    eo.ekf.track_gauge_m = sc.vehicle.track_gauge_m;
    eo.ekf.sprocket_radius_m = sc.vehicle.sprocket_radius_m;
    eo.ekf.counts_per_rev = sc.encoders.counts_per_rev;
    eo.ekf.estimate_slips = o.estimator == "slip";
    eo.ekf.initial_yaw = sc.start.yaw;
    try {
      return std::make_unique<estimation::SlipEstimator>(eo);
    } catch (const std::invalid_argument& e) {
      throw ConfigError(sc.source + ": --estimator " + o.estimator + ": " + e.what());
    }
  }
  throw NotBuiltError("--estimator " + o.estimator + " is not built yet");
}

}  // namespace vcm::app
