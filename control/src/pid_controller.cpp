#include "vcm/control/pid_controller.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "vcm/control/rule_controller.hpp"
#include "vcm/core/units.hpp"
#include "vcm/core/validate.hpp"
#include "vcm/core/yaml_config.hpp"

namespace vcm::control {
namespace {

using check::nonnegative;

bool gains_ok(const PidGains& g) {
  return nonnegative(g.kp) && nonnegative(g.ki) && nonnegative(g.kd);
}

}  // namespace

void PidControllerOptions::validate() const {
  const check::Fields f("PidControllerOptions");
  auto require = [&](bool ok, const char* field, const char* what) { f.require(ok, field, what); };
  auto nonneg = [](double v) { return nonnegative(v); };
  require(gains_ok(speed), "speed", "gains must be finite and >= 0");
  require(gains_ok(heading), "heading", "gains must be finite and >= 0");
  require(nonneg(throttle_integral_max) && throttle_integral_max <= 1.0, "throttle_integral_max",
          "must be in [0, 1]");
  require(nonneg(heading_integral_max) && heading_integral_max <= 1.0, "heading_integral_max",
          "must be in [0, 1]");
  require(nonneg(overspeed_band_mps), "overspeed_band_mps", "must be >= 0");
  require(nonneg(overspeed_brake_gain), "overspeed_brake_gain", "must be >= 0");
  require(nonneg(stop_speed_mps), "stop_speed_mps", "must be >= 0");
  require(std::isfinite(max_speed_mps) && max_speed_mps > 0.0, "max_speed_mps", "must be > 0");
}

PidController::PidController(const PidControllerOptions& options)
    : Controller(InputLimits{0.5, 10.0 * ((options.validate(), options).max_speed_mps)}),
      opt_(options) {}

void PidController::reset() {
  speed_int_ = 0.0;
  heading_int_ = 0.0;
  prev_speed_err_ = 0.0;
  have_prev_ = false;
}

ControlOutput PidController::do_update(const ControlInput& in) {
  ControlOutput out;
  const VehicleState& s = in.state;
  // Backwards for a negative setpoint: the loops act along the direction of travel.
  const int dir = in.setpoints.speed_mps < 0.0 ? -1 : 1;
  const Gear gear = dir > 0 ? Gear::kForward : Gear::kReverse;
  const double v_sp = std::min(std::abs(in.setpoints.speed_mps), opt_.max_speed_mps);
  if (v_sp < opt_.stop_speed_mps) {
    reset();
    out.command = DbwCommand::safe_stop(in.engaged_gear == Gear::kNeutral ? gear : in.engaged_gear);
    out.status = ControlStatus::kStopped;
    out.reason = "speed setpoint below stop threshold";
    return out;
  }
  if (in.engaged_gear != gear) {
    // A gear change only at standstill: stop first, the drive-by-wire shifts when stopped.
    reset();
    out.command = DbwCommand::safe_stop(gear);
    out.status = ControlStatus::kStopped;
    out.reason = std::string("stopping to engage ") + to_string(gear);
    return out;
  }
  const double dt = in.dt;
  // Speed loop.
  const double e = v_sp - dir * s.vx;
  const double de = have_prev_ ? (e - prev_speed_err_) / dt : 0.0;
  prev_speed_err_ = e;
  have_prev_ = true;
  double throttle = 0.0, brake_mean = 0.0;
  if (e >= -opt_.overspeed_band_mps) {
    speed_int_ = std::clamp(speed_int_ + opt_.speed.ki * e * dt, 0.0, opt_.throttle_integral_max);
    throttle = clamp01(opt_.speed.kp * e + speed_int_ + opt_.speed.kd * de);
  } else {
    speed_int_ = std::max(0.0, speed_int_ + opt_.speed.ki * e * dt);
    brake_mean = clamp01(opt_.overspeed_brake_gain * (-e - opt_.overspeed_band_mps));
  }
  // Heading loop on the direction of travel: positive error (target to the left, CCW) brakes
  // the left track going forwards, the right one going backwards.
  const double yaw_travel = dir > 0 ? s.pose.yaw : wrap_angle(s.pose.yaw + kPi);
  const double eh = wrap_angle(in.setpoints.heading - yaw_travel);
  heading_int_ = std::clamp(heading_int_ + opt_.heading.ki * eh * dt, -opt_.heading_integral_max,
                            opt_.heading_integral_max);
  const double u = opt_.heading.kp * eh + heading_int_ - opt_.heading.kd * s.wz;
  double bl = clamp01(brake_mean + std::max(0.0, u));
  double br = clamp01(brake_mean + std::max(0.0, -u));
  if (dir < 0) std::swap(bl, br);
  out.command.throttle = opt_.throttle_table ? (*opt_.throttle_table)(throttle) : throttle;
  out.command.brake_l = opt_.brake_table ? (*opt_.brake_table)(bl) : bl;
  out.command.brake_r = opt_.brake_table ? (*opt_.brake_table)(br) : br;
  out.command.gear = gear;
  return out;
}

void PidController::do_take_over(const ControlInput& in, const DbwCommand& applied) {
  reset();
  const VehicleState& s = in.state;
  const int dir = in.setpoints.speed_mps < 0.0 ? -1 : 1;
  const double v_sp = std::min(std::abs(in.setpoints.speed_mps), opt_.max_speed_mps);
  if (v_sp < opt_.stop_speed_mps) return;
  const auto demand = [](const std::optional<CalibrationTable>& t, double c) {
    return t ? t->inverse(c) : c;
  };
  const double e = v_sp - dir * s.vx;
  const double th = applied.throttle > 0.0 ? demand(opt_.throttle_table, applied.throttle) : 0.0;
  speed_int_ = std::clamp(th - opt_.speed.kp * e, 0.0, opt_.throttle_integral_max);
  prev_speed_err_ = e;
  have_prev_ = true;
  double bl = demand(opt_.brake_table, applied.brake_l);
  double br = demand(opt_.brake_table, applied.brake_r);
  if (dir < 0) std::swap(bl, br);
  const double yaw_travel = dir > 0 ? s.pose.yaw : wrap_angle(s.pose.yaw + kPi);
  const double eh = wrap_angle(in.setpoints.heading - yaw_travel);
  heading_int_ = std::clamp((bl - br) - opt_.heading.kp * eh + opt_.heading.kd * s.wz,
                            -opt_.heading_integral_max, opt_.heading_integral_max);
}

PidControllerOptions pid_options_from_yaml(const YAML::Node& node, const std::string& file,
                                           PidControllerOptions o) {
  YamlMap m(node, file, "");
  m.get("speed_kp", &o.speed.kp);
  m.get("speed_ki", &o.speed.ki);
  m.get("speed_kd", &o.speed.kd);
  m.get("throttle_integral_max", &o.throttle_integral_max);
  m.get("overspeed_band_mps", &o.overspeed_band_mps);
  m.get("overspeed_brake_gain", &o.overspeed_brake_gain);
  m.get("heading_kp", &o.heading.kp);
  m.get("heading_ki", &o.heading.ki);
  m.get("heading_kd", &o.heading.kd);
  m.get("heading_integral_max", &o.heading_integral_max);
  m.get("stop_speed_mps", &o.stop_speed_mps);
  m.get("max_speed_mps", &o.max_speed_mps);
  if (YAML::Node n = m.take("calibration"); n.IsDefined()) {
    load_calibration_tables(yaml_file_path(n, file, "calibration"), &o.throttle_table,
                            &o.brake_table);
  }
  m.finish();
  validate_from_yaml(o, node, file);
  return o;
}

PidControllerOptions load_pid_options(const std::string& path) {
  return pid_options_from_yaml(load_yaml_file(path), path);
}

}  // namespace vcm::control
