#include "vcm/drivers/dbw_unit.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "vcm/core/events.hpp"
#include "vcm/core/validate.hpp"

namespace vcm::drivers::dbw {
namespace {

// Times compared against a deadline: a tick landing on it (up to rounding) counts as reached.
constexpr double kTimeEps = 1e-9;

double clamp01(double v) {
  if (std::isnan(v)) return 0.0;
  return std::clamp(v, 0.0, 1.0);
}

std::string ms(double s) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g ms", s * 1000.0);
  return buf;
}

std::string fraction(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f", v);
  return buf;
}

}  // namespace

const char* to_string(UnitState s) {
  switch (s) {
    case UnitState::kDisabled:
      return "disabled";
    case UnitState::kEnabled:
      return "enabled";
    case UnitState::kFault:
      return "fault";
    case UnitState::kOverride:
      return "override";
  }
  return "?";
}

void UnitOptions::validate() const {
  const check::Fields f("UnitOptions");
  f.require(check::positive(watchdog_s), "watchdog_s", "must be > 0");
  f.require(
      check::finite(override_threshold) && override_threshold >= 0.0 && override_threshold < 1.0,
      "override_threshold", "must be in [0, 1)");
  f.require(check::nonnegative(override_hold_s), "override_hold_s", "must be >= 0");
  f.require(check::fraction(released_brake), "released_brake", "must be in [0, 1]");
  f.require(check::positive(report_period_s), "report_period_s", "must be > 0");
}

Unit::Unit(const UnitOptions& options) : opt_(options) {
  opt_.validate();
}

void Unit::check_time(double t) {
  if (!std::isfinite(t)) throw std::invalid_argument("dbw::Unit: time must be finite");
  if (t < t_) {
    throw std::invalid_argument("dbw::Unit: time " + std::to_string(t) + " s is before " +
                                std::to_string(t_) + " s (times must not decrease)");
  }
  t_ = t;
}

void Unit::enter(UnitState s, const std::string& why) {
  state_ = s;
  join_event(&events_, why);
}

FrameResult Unit::reject(long* counter, const std::string& reason, std::string* why) {
  ++*counter;
  ++counters_.rejected;
  if (why) *why = reason;
  return FrameResult::kRejected;
}

FrameResult Unit::refuse(const std::string& reason, std::string* why) {
  ++counters_.refused;
  join_event(&events_, "enable refused: " + reason);
  if (why) *why = reason;
  return FrameResult::kRefused;
}

void Unit::latch(FaultCode code, const std::string& why) {
  if (state_ == UnitState::kFault) {
    join_event(&events_, why + " (" + to_string(code) + ") while the fault (" + to_string(fault_) +
                             ") stands");
    return;
  }
  fault_ = code;
  ++counters_.faults;
  enter(UnitState::kFault, why + ": fault (" + to_string(code) + ")");
}

void Unit::watchdog(double t) {
  if (state_ != UnitState::kEnabled) return;
  if (t - last_cmd_t_ >= opt_.watchdog_s - kTimeEps) {
    ++counters_.watchdog_trips;
    latch(FaultCode::kCommandTimeout, "watchdog: no valid command for " + ms(opt_.watchdog_s));
  }
}

bool Unit::driver_active() const {
  const double th = opt_.override_threshold;
  return driver_.throttle > th || driver_.brake_l > th || driver_.brake_r > th;
}

FrameResult Unit::receive(const CanFrame& frame, double t, std::string* why) {
  check_time(t);
  watchdog(t);
  const Decoded d = decode(frame);
  if (d.status != DecodeStatus::kOk) {
    return reject(&counters_.rejected_decode, std::string(to_string(d.status)) + ": " + d.reason,
                  why);
  }
  if (const auto* c = std::get_if<Command>(&d.message)) return on_command(*c, t, why);
  if (const auto* e = std::get_if<Enable>(&d.message)) return on_enable(*e, t, why);
  if (const auto* x = std::get_if<Disable>(&d.message)) return on_disable(*x, why);
  return reject(&counters_.rejected_foreign, "a report is the unit's own message", why);
}

FrameResult Unit::on_command(const Command& c, double t, std::string* why) {
  if (state_ != UnitState::kEnabled) {
    // Remembered for the enable check only: an ignored command never shifts the gear under a
    // driver or in a fault.
    throttle_asked_ = c.throttle > 0.0;
    ++counters_.ignored;
    if (why) *why = std::string("command ignored: the unit is ") + to_string(state_);
    return FrameResult::kIgnored;
  }
  // Out of the counter's window: rejected, unless it is the second of two received in a row
  // with consecutive counters (a fresh sequence after a burst of losses: the sequence is taken
  // up again there; a lone replayed, stale or reordered frame never does that).
  // Neither of the two may repeat the last applied counter (a replay of it).
  const auto offset = [&](uint8_t n) { return static_cast<uint8_t>((n - cmd_counter_) & 0x0F); };
  const bool resync = have_candidate_ && c.counter == ((candidate_ + 1) & 0x0F) &&
                      offset(candidate_) != 0 && offset(c.counter) != 0;
  if (have_cmd_counter_ && !counter_advanced(cmd_counter_, c.counter) && !resync) {
    have_candidate_ = true;
    candidate_ = c.counter;
    return reject(&counters_.rejected_counter,
                  "command counter " + std::to_string(c.counter) + " did not advance from " +
                      std::to_string(cmd_counter_),
                  why);
  }
  if (resync && have_cmd_counter_ && !counter_advanced(cmd_counter_, c.counter)) {
    ++counters_.resyncs;
  }
  have_candidate_ = false;
  have_cmd_counter_ = true;
  cmd_counter_ = c.counter;
  cmd_ = DbwCommand{c.throttle, c.brake_l, c.brake_r, c.gear};
  gear_ = c.gear;
  throttle_asked_ = c.throttle > 0.0;
  last_cmd_t_ = t;
  ++counters_.applied;
  if (why) why->clear();
  return FrameResult::kApplied;
}

FrameResult Unit::on_enable(const Enable& e, double t, std::string* why) {
  if (have_ctl_counter_ && !counter_advanced(ctl_counter_, e.counter)) {
    return reject(&counters_.rejected_counter,
                  "enable counter " + std::to_string(e.counter) + " did not advance from " +
                      std::to_string(ctl_counter_),
                  why);
  }
  have_ctl_counter_ = true;
  ctl_counter_ = e.counter;
  switch (state_) {
    case UnitState::kFault:
      return refuse(std::string("fault stands (") + to_string(fault_) + "): disable first", why);
    case UnitState::kOverride:
      return refuse("override stands: the driver has the controls", why);
    case UnitState::kEnabled:
      return refuse("already enabled", why);
    case UnitState::kDisabled:
      break;
  }
  if (driver_active()) {
    return refuse("the driver's input is above " + fraction(opt_.override_threshold) +
                      " (throttle " + fraction(driver_.throttle) + ", brakes " +
                      fraction(driver_.brake_l) + ", " + fraction(driver_.brake_r) + ")",
                  why);
  }
  if (throttle_asked_) return refuse("the last command asked throttle: send zero first", why);
  cmd_ = DbwCommand::safe_stop(gear_);
  last_cmd_t_ = t;
  have_cmd_counter_ = false;
  have_candidate_ = false;
  ++counters_.enables;
  ++counters_.applied;
  enter(UnitState::kEnabled, "enable: enabled (safe stop until the first command)");
  if (why) why->clear();
  return FrameResult::kApplied;
}

FrameResult Unit::on_disable(const Disable& d, std::string* why) {
  if (!have_ctl_counter_ || counter_advanced(ctl_counter_, d.counter)) {
    have_ctl_counter_ = true;
    ctl_counter_ = d.counter;
  }
  throttle_asked_ = false;
  const UnitState was = state_;
  const FaultCode cleared = fault_;
  fault_ = FaultCode::kNone;
  cmd_ = DbwCommand::safe_stop(gear_);
  ++counters_.applied;
  if (was == UnitState::kFault) {
    enter(UnitState::kDisabled,
          std::string("disable: fault (") + to_string(cleared) + ") cleared: disabled");
  } else if (was != UnitState::kDisabled) {
    enter(UnitState::kDisabled, std::string("disable: ") + to_string(was) + " -> disabled");
  }
  if (why) why->clear();
  return FrameResult::kApplied;
}

void Unit::note_bad_datagram() {
  ++counters_.rejected_datagram;
  ++counters_.rejected;
}

void Unit::tick(double t, const DriverInput& driver) {
  check_time(t);
  driver_ = DriverInput{clamp01(driver.throttle), clamp01(driver.brake_l), clamp01(driver.brake_r)};
  const bool active = driver_active();
  if (active && !driver_on_) driver_since_ = t;
  driver_on_ = active;
  if (!active) driver_since_ = -1.0;

  watchdog(t);
  if (state_ == UnitState::kEnabled && active &&
      t - driver_since_ >= opt_.override_hold_s - kTimeEps) {
    const double th = opt_.override_threshold;
    std::string which;
    auto name = [&](const char* input, double v) {
      if (v <= th) return;
      if (!which.empty()) which += ", ";
      which += std::string(input) + " " + fraction(v);
    };
    name("throttle", driver_.throttle);
    name("brake_l", driver_.brake_l);
    name("brake_r", driver_.brake_r);
    ++counters_.overrides;
    enter(UnitState::kOverride, "override: driver " + which + " above " + fraction(th) + " for " +
                                    ms(opt_.override_hold_s) + ": override");
  } else if (state_ == UnitState::kOverride && !active) {
    enter(UnitState::kDisabled, "override: the driver let go: disabled");
  }
}

void Unit::inject_fault(FaultCode code, double t) {
  if (code == FaultCode::kNone) {
    throw std::invalid_argument("dbw::Unit::inject_fault: kNone is not a fault");
  }
  check_time(t);
  watchdog(t);
  latch(code, "fault injected");
}

DbwCommand Unit::applied() const {
  switch (state_) {
    case UnitState::kEnabled:
      return cmd_;
    case UnitState::kFault:
      return DbwCommand::safe_stop(gear_);
    case UnitState::kDisabled:
    case UnitState::kOverride:
      break;
  }
  if (driver_active()) return DbwCommand{driver_.throttle, driver_.brake_l, driver_.brake_r, gear_};
  return DbwCommand{0.0, opt_.released_brake, opt_.released_brake, gear_};
}

CanFrame Unit::report_frame(Gear engaged) {
  const DbwCommand a = applied();
  Report r;
  r.enabled = state_ == UnitState::kEnabled;
  // The driver has the controls: in override, or pressing while the unit is released.
  r.override_active =
      state_ == UnitState::kOverride || (state_ == UnitState::kDisabled && driver_active());
  r.fault = fault_;
  r.throttle = a.throttle;
  r.brake_l = a.brake_l;
  r.brake_r = a.brake_r;
  r.gear = engaged;
  r.counter = report_counter_;
  report_counter_ = static_cast<uint8_t>((report_counter_ + 1) & 0x0f);
  return encode(r);
}

double Unit::command_age(double t) const {
  if (!std::isfinite(last_cmd_t_)) return std::numeric_limits<double>::infinity();
  return t - last_cmd_t_;
}

std::string Unit::take_events() {
  std::string out;
  out.swap(events_);
  return out;
}

}  // namespace vcm::drivers::dbw
