#include "vcm/control/pid_controller.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "vcm/core/units.hpp"
#include "vcm/core/validate.hpp"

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
  // The baseline drives forwards only; negative setpoints are treated as a stop.
  const double v_sp = std::min(in.setpoints.speed_mps, opt_.max_speed_mps);
  if (v_sp < opt_.stop_speed_mps) {
    reset();
    out.command = DbwCommand::safe_stop(Gear::kForward);
    out.status = ControlStatus::kStopped;
    out.reason = "speed setpoint below stop threshold";
    return out;
  }
  const double dt = in.dt;
  // Speed loop.
  const double e = v_sp - s.vx;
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
  // Heading loop: positive error (target to the left, CCW) brakes the left track.
  const double eh = wrap_angle(in.setpoints.heading - s.pose.yaw);
  heading_int_ = std::clamp(heading_int_ + opt_.heading.ki * eh * dt, -opt_.heading_integral_max,
                            opt_.heading_integral_max);
  const double u = opt_.heading.kp * eh + heading_int_ - opt_.heading.kd * s.wz;
  out.command.throttle = throttle;
  out.command.brake_l = clamp01(brake_mean + std::max(0.0, u));
  out.command.brake_r = clamp01(brake_mean + std::max(0.0, -u));
  out.command.gear = Gear::kForward;
  return out;
}

}  // namespace vcm::control
