// The conventional baseline, `--controller pid`: PID from speed error to throttle with a
// proportional over-speed brake, PID from heading error to differential brake, forwards and
// backwards (a gear change stops first). No gain scheduling, no rule switching: the reference the
// rule-based and MPC controllers are compared to. Its throttle and brakes go through the same
// identified calibration tables as the rule controller's when they are loaded
// (config/controllers/pid.yaml), so that a comparison compares the control laws.
#pragma once

#include <optional>
#include <string>

#include <yaml-cpp/yaml.h>

#include "vcm/control/controller.hpp"
#include "vcm/core/calibration_table.hpp"

namespace vcm::control {

struct PidGains {
  double kp = 0.0, ki = 0.0, kd = 0.0;
};

struct PidControllerOptions {
  PidGains speed{0.25, 0.05, 0.0};     ///< [1/(m/s)] to throttle fraction
  double throttle_integral_max = 0.6;  ///< anti-windup clamp of the integral contribution
  double overspeed_band_mps = 0.5;     ///< brake only beyond this over-speed
  double overspeed_brake_gain = 0.3;   ///< brake fraction per m/s beyond the band
  PidGains heading{1.6, 0.05, 0.4};    ///< [1/rad] to differential brake fraction
  double heading_integral_max = 0.2;
  double stop_speed_mps = 0.05;  ///< setpoints below this: full brake
  double max_speed_mps = 5.556;  ///< semi-autonomous limit, 20 km/h
  /// Linear demand -> actuator command (empty: the demand is sent as it is).
  std::optional<CalibrationTable> throttle_table;
  std::optional<CalibrationTable> brake_table;
  /// Throws std::invalid_argument naming the bad field.
  void validate() const;
};

/// Reads PidControllerOptions from YAML (config/controllers/pid.yaml): every key optional,
/// unknown keys are ConfigErrors with file and line; `speed_kp`, `heading_kd`, ...;
/// `calibration: FILE` (relative to the YAML file) for the tables.
PidControllerOptions pid_options_from_yaml(const YAML::Node& node, const std::string& file,
                                           PidControllerOptions base = {});
PidControllerOptions load_pid_options(const std::string& path);

class PidController final : public Controller {
 public:
  explicit PidController(const PidControllerOptions& options = {});
  std::string name() const override { return "pid"; }
  void reset() override;

 private:
  ControlOutput do_update(const ControlInput& in) override;
  /// Presets both integrators so that this step's command continues the applied one (each
  /// within its clamp).
  void do_take_over(const ControlInput& in, const DbwCommand& applied) override;
  PidControllerOptions opt_;
  double speed_int_ = 0.0;
  double heading_int_ = 0.0;
  double prev_speed_err_ = 0.0;
  bool have_prev_ = false;
};

}  // namespace vcm::control
