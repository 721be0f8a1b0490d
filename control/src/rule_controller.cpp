#include "vcm/control/rule_controller.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "vcm/core/units.hpp"
#include "vcm/core/validate.hpp"
#include "vcm/core/yaml_config.hpp"

namespace vcm::control {
namespace {

using check::nonnegative;
using check::positive;

double sat(double v) {
  return std::clamp(v, -1.0, 1.0);
}

}  // namespace

void RuleControllerOptions::validate() const {
  const check::Fields f("RuleControllerOptions");
  auto require = [&](bool ok, const char* field, const char* what) { f.require(ok, field, what); };
  require(positive(max_speed_mps), "max_speed_mps", "must be finite and > 0");
  require(nonnegative(very_small_speed_mps) && very_small_speed_mps < max_speed_mps,
          "very_small_speed_mps", "must be in [0, max_speed_mps)");
  require(nonnegative(overspeed_little_mps), "overspeed_little_mps", "must be >= 0");
  require(std::isfinite(overspeed_much_mps) && overspeed_much_mps >= overspeed_little_mps,
          "overspeed_much_mps", "must be >= overspeed_little_mps");
  require(nonnegative(speed_kp), "speed_kp", "must be >= 0");
  require(nonnegative(speed_ki), "speed_ki", "must be >= 0");
  require(nonnegative(speed_kd), "speed_kd", "must be >= 0");
  require(nonnegative(throttle_integral_min) && throttle_integral_min <= 1.0,
          "throttle_integral_min", "must be in [0, 1]");
  require(std::isfinite(throttle_integral_max) && throttle_integral_max >= throttle_integral_min &&
              throttle_integral_max <= 1.0,
          "throttle_integral_max", "must be in [throttle_integral_min, 1]");
  require(nonnegative(overspeed_brake_kp), "overspeed_brake_kp", "must be >= 0");
  require(positive(exception_error_rad) && exception_error_rad <= kPi, "exception_error_rad",
          "must be in (0, pi]");
  require(nonnegative(exception_persist_s), "exception_persist_s", "must be >= 0");
  require(nonnegative(orient_kp), "orient_kp", "must be >= 0");
  require(nonnegative(orient_ki), "orient_ki", "must be >= 0");
  require(nonnegative(orient_kd), "orient_kd", "must be >= 0");
  require(positive(schedule_speed_ref_mps), "schedule_speed_ref_mps", "must be > 0");
  require(positive(schedule_speed_min_mps), "schedule_speed_min_mps", "must be > 0");
  require(positive(schedule_factor_min), "schedule_factor_min", "must be > 0");
  require(std::isfinite(schedule_factor_max) && schedule_factor_max >= schedule_factor_min,
          "schedule_factor_max", "must be >= schedule_factor_min");
  require(nonnegative(schedule_error_gain), "schedule_error_gain", "must be >= 0");
  require(positive(schedule_error_ref_rad), "schedule_error_ref_rad", "must be > 0");
  require(nonnegative(orient_integral_max) && orient_integral_max <= 1.0, "orient_integral_max",
          "must be in [0, 1]");
  require(nonnegative(integrator_reset_error_rad), "integrator_reset_error_rad", "must be >= 0");
  require(nonnegative(smc_lambda), "smc_lambda", "must be >= 0");
  require(nonnegative(smc_gain) && smc_gain <= 1.0, "smc_gain", "must be in [0, 1]");
  require(positive(smc_boundary), "smc_boundary", "must be > 0");
  require(std::isfinite(mixing_factor) && mixing_factor >= 1.0, "mixing_factor", "must be >= 1");
  require(positive(max_state_age_s), "max_state_age_s", "must be > 0");
}

RuleController::RuleController(RuleControllerOptions options)
    : Controller(
          InputLimits{(options.validate(), options).max_state_age_s, 10.0 * options.max_speed_mps}),
      opt_(std::move(options)) {}

void RuleController::reset_integrators() {
  speed_int_ = 0.0;
  orient_int_ = 0.0;
  prev_speed_err_ = 0.0;
  have_prev_ = false;
}

void RuleController::reset() {
  reset_integrators();
  exception_since_.reset();
  exception_latched_ = false;
}

std::optional<std::string> RuleController::do_check() const {
  if (!opt_.throttle_table) return std::string("throttle calibration table not loaded");
  if (!opt_.brake_table) return std::string("brake calibration table not loaded");
  return std::nullopt;
}

std::optional<std::string> RuleController::fault() const {
  if (!exception_latched_) return std::nullopt;
  return std::string("EXCEPTION persisted: orientation error beyond ") +
         std::to_string(rad_to_deg(opt_.exception_error_rad)) + " deg for " +
         std::to_string(opt_.exception_persist_s) + " s";
}

int RuleController::speed_direction(double speed_setpoint) {
  return speed_setpoint < 0.0 ? -1 : 1;
}

double RuleController::truncate_setpoint(double sp) const {
  return std::clamp(sp, -opt_.max_speed_mps, opt_.max_speed_mps);
}

RuleController::SpeedOutput RuleController::speed_control(double sp, double v, double dt) {
  SpeedOutput out;
  const double e = sp - v;  // positive: too slow
  const double de = have_prev_ ? (e - prev_speed_err_) / dt : 0.0;
  prev_speed_err_ = e;
  have_prev_ = true;
  if (e >= -opt_.overspeed_little_mps) {
    // Slower than desired, or a little bit too fast: PID on the throttle.
    speed_int_ = std::clamp(speed_int_ + opt_.speed_ki * e * dt, opt_.throttle_integral_min,
                            opt_.throttle_integral_max);
    out.throttle = clamp01(opt_.speed_kp * e + speed_int_ + opt_.speed_kd * de);
    out.branch = SpeedOutput::kPid;
  } else if (e < -opt_.overspeed_much_mps) {
    // Much too fast: throttle 0, P brake on the over-speed beyond the band.
    out.mean_brake = clamp01(opt_.overspeed_brake_kp * (-e - opt_.overspeed_much_mps));
    out.branch = SpeedOutput::kBrake;
  } else {
    // Between the bands the design sets neither: coast, integrator held.
    out.branch = SpeedOutput::kCoast;
  }
  return out;
}

double RuleController::speed_factor(double v) const {
  return std::clamp(
      opt_.schedule_speed_ref_mps / std::max(std::abs(v), opt_.schedule_speed_min_mps),
      opt_.schedule_factor_min, opt_.schedule_factor_max);
}

RuleController::OrientationGains RuleController::schedule_gains(double v, double error) const {
  const double f = speed_factor(v);
  const double g =
      1.0 + opt_.schedule_error_gain * std::min(std::abs(error) / opt_.schedule_error_ref_rad, 1.0);
  return {opt_.orient_kp * f * g, opt_.orient_ki, opt_.orient_kd * f};
}

double RuleController::orientation_control(double e, double e_rate, double v, double dt) {
  const OrientationGains g = schedule_gains(v, e);
  if (std::abs(e) > opt_.integrator_reset_error_rad) {
    orient_int_ = 0.0;
  } else {
    orient_int_ = std::clamp(orient_int_ + g.ki * e * dt, -opt_.orient_integral_max,
                             opt_.orient_integral_max);
  }
  if (opt_.law == OrientationLaw::kSlidingMode) {
    const double s = e_rate + opt_.smc_lambda * e;
    return sat(opt_.smc_gain * speed_factor(v) * sat(s / opt_.smc_boundary) + orient_int_);
  }
  return sat(g.kp * e + orient_int_ + g.kd * e_rate);
}

RuleController::Brakes RuleController::mix_brakes(double mean, double oc) const {
  Brakes b;
  if (mean > opt_.mixing_factor * std::abs(oc)) {
    // Slowing down dominates: steer differentially around the mean brake.
    b.left = mean + oc;
    b.right = mean - oc;
    b.mixed = true;
  } else {
    // Orientation only: brake the track on the side to turn to.
    b.left = std::max(oc, 0.0);
    b.right = std::max(-oc, 0.0);
  }
  return b;
}

ControlOutput RuleController::do_update(const ControlInput& in) {
  // Inputs validation is Controller::update()'s. The design's "reset controller" clears the
  // integrators (on_bad_input()); a latched EXCEPTION stays latched until reset() (a bad sample
  // or a stop must not release it).
  const VehicleState& s = in.state;
  // Speed direction and setpoint truncation.
  const int dir = speed_direction(in.setpoints.speed_mps);
  const double sp = truncate_setpoint(in.setpoints.speed_mps);
  const Gear gear = dir > 0 ? Gear::kForward : Gear::kReverse;
  if (std::abs(sp) < opt_.very_small_speed_mps) {
    reset_integrators();
    return ControlOutput::safe(in.engaged_gear == Gear::kNeutral ? gear : in.engaged_gear,
                               ControlStatus::kStopped, "speed setpoint very small");
  }
  if (exception_latched_) {
    return ControlOutput::safe(in.engaged_gear, ControlStatus::kException,
                               "EXCEPTION persisted: braking to a stop");
  }
  if (in.engaged_gear != gear) {
    // Gear changes only at standstill: stop first, the drive-by-wire shifts when stopped.
    reset_integrators();
    return ControlOutput::safe(gear, ControlStatus::kStopped,
                               std::string("stopping to engage ") + to_string(gear));
  }
  ControlOutput out;
  // Speed controller, along the direction of travel.
  const SpeedOutput so = speed_control(std::abs(sp), dir * s.vx, in.dt);
  out.command.throttle = (*opt_.throttle_table)(so.throttle);
  // Orientation controller: the error of the direction of travel.
  const double yaw_travel = dir > 0 ? s.pose.yaw : wrap_angle(s.pose.yaw + kPi);
  const double e = wrap_angle(in.setpoints.heading - yaw_travel);
  if (std::abs(e) > opt_.exception_error_rad) {
    if (!exception_since_) exception_since_ = in.t;
    if (in.t - *exception_since_ >= opt_.exception_persist_s) exception_latched_ = true;
    out.status = ControlStatus::kException;
    out.reason = "EXCEPTION: orientation error " + std::to_string(rad_to_deg(e)) + " deg exceeds " +
                 std::to_string(rad_to_deg(opt_.exception_error_rad)) + " deg";
  } else {
    exception_since_.reset();
  }
  if (exception_latched_) {
    return ControlOutput::safe(in.engaged_gear, ControlStatus::kException,
                               "EXCEPTION persisted: braking to a stop");
  }
  const double w_des = in.setpoints.curvature * std::abs(s.vx);
  const double oc = orientation_control(e, w_des - s.wz, std::abs(s.vx), in.dt);
  Brakes b = mix_brakes(so.mean_brake, oc);
  if (dir < 0) std::swap(b.left, b.right);  // going backwards
  out.command.brake_l = (*opt_.brake_table)(clamp01(b.left));
  out.command.brake_r = (*opt_.brake_table)(clamp01(b.right));
  out.command.gear = gear;
  return out;
}

void RuleController::do_take_over(const ControlInput& in, const DbwCommand& applied) {
  reset();
  if (!opt_.throttle_table || !opt_.brake_table) return;
  const VehicleState& s = in.state;
  const int dir = speed_direction(in.setpoints.speed_mps);
  const double sp = std::abs(truncate_setpoint(in.setpoints.speed_mps));
  if (sp < opt_.very_small_speed_mps) return;
  // Speed: the throttle demand that was applied, less this step's P term.
  const double e = sp - dir * s.vx;
  const double throttle =
      applied.throttle > 0.0 ? opt_.throttle_table->inverse(applied.throttle) : 0.0;
  speed_int_ = std::clamp(throttle - opt_.speed_kp * e, opt_.throttle_integral_min,
                          opt_.throttle_integral_max);
  prev_speed_err_ = e;
  have_prev_ = true;
  // Orientation: the applied differential as the orientation control, less the law's own terms.
  const double yaw_travel = dir > 0 ? s.pose.yaw : wrap_angle(s.pose.yaw + kPi);
  const double err = wrap_angle(in.setpoints.heading - yaw_travel);
  if (std::abs(err) > opt_.integrator_reset_error_rad) return;
  double bl = opt_.brake_table->inverse(applied.brake_l);
  double br = opt_.brake_table->inverse(applied.brake_r);
  if (dir < 0) std::swap(bl, br);
  // Both tracks braked: mixed around a mean; one: the orientation control alone.
  const double oc = std::min(bl, br) > 0.0 ? 0.5 * (bl - br) : bl - br;
  const double v = std::abs(s.vx);
  const double e_rate = in.setpoints.curvature * v - s.wz;
  double law = 0.0;
  if (opt_.law == OrientationLaw::kSlidingMode) {
    law =
        opt_.smc_gain * speed_factor(v) * sat((e_rate + opt_.smc_lambda * err) / opt_.smc_boundary);
  } else {
    const OrientationGains g = schedule_gains(v, err);
    law = g.kp * err + g.kd * e_rate;
  }
  orient_int_ = std::clamp(oc - law, -opt_.orient_integral_max, opt_.orient_integral_max);
}

// ---- YAML ----

void load_calibration(const std::string& path, RuleControllerOptions* o) {
  load_calibration_tables(path, &o->throttle_table, &o->brake_table);
}

void load_calibration_tables(const std::string& path, std::optional<CalibrationTable>* throttle,
                             std::optional<CalibrationTable>* brake) {
  const YAML::Node root = load_yaml_file(path);
  YamlMap m(root, path, "");
  YAML::Node th = m.take_required("throttle");
  YAML::Node br = m.take_required("brake");
  (void)m.take("vehicle");
  (void)m.take("soil");
  (void)m.take("generated_by");
  (void)m.take("identification");
  (void)m.take("track_model");  // the MPC's track-speed model (read in mpc/)
  m.finish();
  *throttle = CalibrationTable::from_yaml(th, path, "throttle");
  *brake = CalibrationTable::from_yaml(br, path, "brake");
}

RuleControllerOptions rule_options_from_yaml(const YAML::Node& node, const std::string& file,
                                             RuleControllerOptions o) {
  YamlMap m(node, file, "");
  m.get("max_speed_mps", &o.max_speed_mps);
  m.get("very_small_speed_mps", &o.very_small_speed_mps);
  m.get("overspeed_little_mps", &o.overspeed_little_mps);
  m.get("overspeed_much_mps", &o.overspeed_much_mps);
  m.get("speed_kp", &o.speed_kp);
  m.get("speed_ki", &o.speed_ki);
  m.get("speed_kd", &o.speed_kd);
  m.get("throttle_integral_min", &o.throttle_integral_min);
  m.get("throttle_integral_max", &o.throttle_integral_max);
  m.get("overspeed_brake_kp", &o.overspeed_brake_kp);
  if (YAML::Node n = m.take("law"); n.IsDefined()) {
    const std::string s = yaml_string(n, file, "law");
    if (s == "pid") {
      o.law = OrientationLaw::kPid;
    } else if (s == "sliding_mode") {
      o.law = OrientationLaw::kSlidingMode;
    } else {
      throw ConfigError(yaml_where(n, file, "law") + ": unknown law '" + s +
                        "' (expected pid or sliding_mode)");
    }
  }
  auto deg = [&](const char* key, double* out) {
    if (!m.has(key)) return;  // keep the base value exactly (no deg-rad round trip)
    double d = 0.0;
    m.get(key, &d);
    *out = deg_to_rad(d);
  };
  deg("exception_error_deg", &o.exception_error_rad);
  m.get("exception_persist_s", &o.exception_persist_s);
  m.get("orient_kp", &o.orient_kp);
  m.get("orient_ki", &o.orient_ki);
  m.get("orient_kd", &o.orient_kd);
  m.get("schedule_speed_ref_mps", &o.schedule_speed_ref_mps);
  m.get("schedule_speed_min_mps", &o.schedule_speed_min_mps);
  m.get("schedule_factor_min", &o.schedule_factor_min);
  m.get("schedule_factor_max", &o.schedule_factor_max);
  m.get("schedule_error_gain", &o.schedule_error_gain);
  deg("schedule_error_ref_deg", &o.schedule_error_ref_rad);
  m.get("orient_integral_max", &o.orient_integral_max);
  deg("integrator_reset_error_deg", &o.integrator_reset_error_rad);
  m.get("smc_lambda", &o.smc_lambda);
  m.get("smc_gain", &o.smc_gain);
  m.get("smc_boundary", &o.smc_boundary);
  m.get("mixing_factor", &o.mixing_factor);
  m.get("max_state_age_s", &o.max_state_age_s);
  if (YAML::Node n = m.take("calibration"); n.IsDefined()) {
    load_calibration(yaml_file_path(n, file, "calibration"), &o);
  }
  m.finish();
  validate_from_yaml(o, node, file);
  return o;
}

RuleControllerOptions load_rule_options(const std::string& path) {
  return rule_options_from_yaml(load_yaml_file(path), path);
}

}  // namespace vcm::control
