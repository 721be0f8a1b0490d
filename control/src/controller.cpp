#include "vcm/control/controller.hpp"

#include <chrono>
#include <cmath>

#include "vcm/core/validate.hpp"

namespace vcm::control {

const char* to_string(ControlStatus s) {
  switch (s) {
    case ControlStatus::kOk:
      return "ok";
    case ControlStatus::kStopped:
      return "stopped";
    case ControlStatus::kSafeStop:
      return "safe_stop";
    case ControlStatus::kException:
      return "exception";
    case ControlStatus::kFallback:
      return "fallback";
  }
  return "?";
}

void InputLimits::validate() const {
  const check::Fields f("InputLimits");
  f.require(check::positive(max_state_age_s), "max_state_age_s", "must be > 0");
  f.require(check::positive(max_speed_setpoint_mps), "max_speed_setpoint_mps", "must be > 0");
}

Controller::Controller(const InputLimits& limits) : limits_(limits) {
  limits_.validate();
}

std::optional<std::string> Controller::check_input(const ControlInput& in) const {
  if (auto why = do_check()) return why;
  const VehicleState& s = in.state;
  if (!s.valid) return std::string("state estimate not valid");
  const double fields[] = {s.pose.x, s.pose.y, s.pose.yaw, s.vx,     s.vy,     s.wz,    s.roll,
                           s.pitch,  s.v_l,    s.v_r,      s.slip_l, s.slip_r, s.slip_s};
  for (double v : fields) {
    if (!std::isfinite(v)) return std::string("state estimate has non-finite values");
  }
  if (!(std::isfinite(in.t) && std::isfinite(in.dt) && in.dt > 0.0 && in.dt <= 1.0)) {
    return std::string("control period not in (0, 1] s");
  }
  if (!std::isfinite(s.t) || in.t - s.t > limits_.max_state_age_s) {
    return std::string("state estimate is stale");
  }
  if (s.t - in.t > limits_.max_state_age_s) {
    return std::string("state estimate is from the future (clock mismatch)");
  }
  const Setpoints& sp = in.setpoints;
  if (!(std::isfinite(sp.speed_mps) && std::isfinite(sp.heading) && std::isfinite(sp.curvature))) {
    return std::string("setpoints have non-finite values");
  }
  if (std::abs(sp.speed_mps) > limits_.max_speed_setpoint_mps) {
    return std::string("speed setpoint out of range");
  }
  if (in.path && in.progress && in.progress->segment + 1 >= in.path->points.size()) {
    return std::string("path progress does not belong to the path");
  }
  return std::nullopt;
}

void Controller::take_over(const ControlInput& in, const DbwCommand& applied) {
  if (check_input(in) || !applied.valid()) {
    restart();
    return;
  }
  do_take_over(in, applied);
}

ControlOutput Controller::update(const ControlInput& in) {
  const auto t0 = std::chrono::steady_clock::now();
  ControlOutput out;
  if (auto why = check_input(in)) {
    on_bad_input();
    out = ControlOutput::safe(in.engaged_gear, ControlStatus::kSafeStop, *why);
  } else {
    out = do_update(in);
    if (!out.command.valid()) {
      on_bad_input();
      out = ControlOutput::safe(in.engaged_gear, ControlStatus::kException,
                                "controller " + name() + " returned an invalid command");
    }
  }
  out.time_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace vcm::control
