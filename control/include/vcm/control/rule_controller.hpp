// The rule-based MIMO speed and orientation controller of the original design (Figure 4-7),
// `--controller rule`. Each step of the design's pseudocode is a named function below, so that
// each branch can be tested on its own; update() runs them in the design's order:
//
//   validate inputs -> speed direction -> truncate setpoint -> very small setpoint: full brake,
//   idle, reset -> speed controller (PID throttle | coast | P brake on over-speed) -> throttle
//   calibration -> orientation error -> EXCEPTION if much too large -> scheduled orientation gains
//   -> integrator clamp and 10-degree reset -> orientation law (PID or sliding mode) -> brake
//   mixing -> swap when going backwards -> truncate to 100 % -> brake calibration.
//
// Units SI; yaw CCW positive (REP-103); a positive orientation control turns the vehicle CCW
// (brakes the left track when going forwards). Commands are fractions in [0, 1].
#pragma once

#include <optional>
#include <string>

#include "vcm/control/controller.hpp"
#include "vcm/core/calibration_table.hpp"

namespace YAML {
class Node;
}

namespace vcm::control {

enum class OrientationLaw { kPid, kSlidingMode };

struct RuleControllerOptions {
  // Speed
  double max_speed_mps = 20.0 / 3.6;   ///< MaxSpeed: setpoints are truncated to it
  double very_small_speed_mps = 0.1;   ///< |setpoint| below: full brake, idle, reset
  double overspeed_little_mps = 0.3;   ///< "a little bit too fast": PID throttle still acts
  double overspeed_much_mps = 0.8;     ///< "much too fast": throttle 0, P brake
  double speed_kp = 0.35;              ///< throttle per m/s of speed error
  double speed_ki = 0.12;              ///< throttle per m of integrated error
  double speed_kd = 0.0;               ///< throttle per m/s^2
  double throttle_integral_min = 0.0;  ///< integrator contribution clamp, 0 %
  double throttle_integral_max = 1.0;  ///< ... 100 %
  double overspeed_brake_kp = 0.4;     ///< mean brake per m/s beyond overspeed_much_mps
  // Orientation
  OrientationLaw law = OrientationLaw::kPid;
  double exception_error_rad = 2.356;   ///< 135 deg: "much too large" -> EXCEPTION
  double exception_persist_s = 10.0;    ///< EXCEPTION held this long: brake to a stop
  double orient_kp = 1.2;               ///< nominal brake fraction per rad at speed_ref
  double orient_ki = 0.03;              ///< per rad s
  double orient_kd = 0.8;               ///< per rad/s of yaw-rate error
  double schedule_speed_ref_mps = 4.0;  ///< speed at which the nominal gains hold
  double schedule_speed_min_mps = 1.0;  ///< below it the speed factor is held
  double schedule_factor_min = 0.6;     ///< clamp of the speed factor
  double schedule_factor_max = 2.0;
  double schedule_error_gain = 1.0;            ///< kp grows by this factor at |e| >= error_ref
  double schedule_error_ref_rad = 0.785;       ///< 45 deg
  double orient_integral_max = 0.5;            ///< integrator contribution clamp, 50 %
  double integrator_reset_error_rad = 0.1745;  ///< 10 deg: reset the integrator above it
  double smc_lambda = 1.5;                     ///< sliding surface s = e_dot + lambda e [1/s]
  double smc_gain = 0.8;                       ///< switching gain (brake fraction)
  double smc_boundary = 0.15;                  ///< boundary layer width of s [rad/s]
  // Mixing
  double mixing_factor = 2.0;  ///< mean brake > factor * |orientation|: mix both
  // Validation
  double max_state_age_s = 0.5;  ///< older estimates are stale
  // Calibration tables (commanded linear demand -> actuator command). Empty: not loaded, and
  // the controller refuses to drive (safe command) until they are.
  std::optional<CalibrationTable> throttle_table;
  std::optional<CalibrationTable> brake_table;

  /// Throws std::invalid_argument naming the first bad field.
  void validate() const;
};

/// Reads RuleControllerOptions from YAML (config/controllers/rule.yaml): every key optional,
/// unknown keys are ConfigErrors with file and line; `law: pid|sliding_mode`; angles in keys that
/// end in _deg; `calibration: FILE` (relative to the YAML file) with throttle and brake tables.
RuleControllerOptions rule_options_from_yaml(const YAML::Node& node, const std::string& file,
                                             RuleControllerOptions base = {});
RuleControllerOptions load_rule_options(const std::string& path);

/// Loads {throttle: {x, y}, brake: {x, y}} into the options' tables. Throws ConfigError.
void load_calibration(const std::string& path, RuleControllerOptions* options);
/// The same file's two tables (shared with the PID baseline). Throws ConfigError.
void load_calibration_tables(const std::string& path, std::optional<CalibrationTable>* throttle,
                             std::optional<CalibrationTable>* brake);

class RuleController final : public Controller {
 public:
  /// Throws std::invalid_argument if options.validate() fails.
  explicit RuleController(RuleControllerOptions options);
  std::string name() const override { return "rule"; }
  void reset() override;
  /// The latched EXCEPTION, until reset().
  std::optional<std::string> fault() const override;

  // ---- The design's steps, public so that each can be tested alone. ----
  /// Inputs validation (Controller::check_input()): empty when usable, else the reason.
  std::optional<std::string> validate_input(const ControlInput& in) const {
    return check_input(in);
  }
  /// +1 forwards, -1 backwards, from the sign of the speed setpoint.
  static int speed_direction(double speed_setpoint);
  /// Truncates |setpoint| to MaxSpeed, keeping its sign.
  double truncate_setpoint(double speed_setpoint) const;

  struct SpeedOutput {
    double throttle = 0.0;    ///< linear demand, before calibration
    double mean_brake = 0.0;  ///< linear demand, before calibration
    enum Branch { kPid, kCoast, kBrake } branch = kPid;
  };
  /// Speed controller on |v| against |setpoint| (both along the direction of travel).
  SpeedOutput speed_control(double speed_abs_setpoint, double speed_abs, double dt);

  struct OrientationGains {
    double kp = 0.0, ki = 0.0, kd = 0.0;
  };
  /// "Compute variable orientation control parameters": kp = kp0 * f(v) * g(|e|),
  /// f(v) = clamp(v_ref / max(|v|, v_min), f_min, f_max), g(e) = 1 + k_e min(|e|/e_ref, 1);
  /// kd = kd0 * f(v); ki = ki0.
  OrientationGains schedule_gains(double speed_abs, double error) const;
  /// f(v) of the gain schedule (also scales the sliding-mode gain).
  double speed_factor(double speed_abs) const;
  /// Orientation control in [-1, 1] (positive: turn CCW), with the integrator rules.
  double orientation_control(double error, double yaw_rate_error, double speed_abs, double dt);

  struct Brakes {
    double left = 0.0, right = 0.0;
    bool mixed = false;  ///< true: mean brake and orientation mixed
  };
  /// Brake mixing rule (before the backward swap and the truncation).
  Brakes mix_brakes(double mean_brake, double orientation) const;

  double speed_integral() const { return speed_int_; }
  double orientation_integral() const { return orient_int_; }
  bool exception_latched() const { return exception_latched_; }
  const RuleControllerOptions& options() const { return opt_; }

 private:
  ControlOutput do_update(const ControlInput& in) override;
  std::optional<std::string> do_check() const override;
  /// Presets the speed integrator to the applied throttle's demand less the P term, and, where
  /// the orientation error is within the integrator's band, the orientation integrator to the
  /// applied brake difference less the law's other terms (both within their clamps).
  void do_take_over(const ControlInput& in, const DbwCommand& applied) override;
  void on_bad_input() override { reset_integrators(); }
  void reset_integrators();
  RuleControllerOptions opt_;
  double speed_int_ = 0.0;   ///< integrator contribution to the throttle demand
  double orient_int_ = 0.0;  ///< integrator contribution to the orientation control
  double prev_speed_err_ = 0.0;
  bool have_prev_ = false;
  std::optional<double> exception_since_;  ///< start of the current EXCEPTION episode [s]
  bool exception_latched_ = false;
};

}  // namespace vcm::control
