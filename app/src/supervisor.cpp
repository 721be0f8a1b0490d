#include "vcm/app/supervisor.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "vcm/core/validate.hpp"

namespace vcm::app {
namespace {

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f", v);
  return buf;
}

}  // namespace

bool drives(Mode m) {
  return m == Mode::kAuto || m == Mode::kTeleop;
}

const char* to_string(Mode m) {
  switch (m) {
    case Mode::kManual:
      return "MANUAL";
    case Mode::kTeleop:
      return "TELEOP";
    case Mode::kAuto:
      return "AUTO";
    case Mode::kHold:
      return "HOLD";
    case Mode::kEstop:
      return "ESTOP";
  }
  return "?";
}

const char* to_string(Stream s) {
  switch (s) {
    case Stream::kEncoders:
      return "encoders";
    case Stream::kImu:
      return "IMU";
    case Stream::kGnss:
      return "GNSS";
  }
  return "?";
}

void SupervisorOptions::validate() const {
  const check::Fields f("SupervisorOptions");
  f.require(check::positive(encoders_max_age_s), "encoders_max_age_s", "must be > 0");
  f.require(check::positive(imu_max_age_s), "imu_max_age_s", "must be > 0");
  f.require(check::positive(gnss_max_age_s), "gnss_max_age_s", "must be > 0");
  f.require(check::nonnegative(future_tolerance_s), "future_tolerance_s", "must be >= 0");
  f.require(check::nonnegative(fault_settle_s), "fault_settle_s", "must be >= 0");
  f.require(check::positive(standstill_mps), "standstill_mps", "must be > 0");
  f.require(check::positive(teleop_timeout_s), "teleop_timeout_s", "must be > 0");
  f.require(check::positive(link_loss_s), "link_loss_s", "must be > 0");
}

Supervisor::Supervisor(const SupervisorOptions& options, Mode requested)
    : opt_(options), requested_(requested) {
  opt_.validate();
  for (double& t : newest_) t = -std::numeric_limits<double>::infinity();
  if (requested_ == Mode::kHold || requested_ == Mode::kEstop) requested_ = Mode::kManual;
  hold_reason_ = "starting";
  // Waiting for the operator is MANUAL from the start (the drive-by-wire unit released), not a
  // hold on the way there.
  if (requested_ == Mode::kManual) mode_ = Mode::kManual;
}

bool Supervisor::saw(Stream s, double t_msg, double now) {
  if (!std::isfinite(t_msg) || !std::isfinite(now) || t_msg > now + opt_.future_tolerance_s) {
    ++invalid_;
    return false;
  }
  const int i = static_cast<int>(s);
  if (!seen_[i] || t_msg > newest_[i]) newest_[i] = t_msg;
  seen_[i] = true;
  return true;
}

double Supervisor::age(Stream s, double t) const {
  const int i = static_cast<int>(s);
  return seen_[i] ? t - newest_[i] : std::numeric_limits<double>::infinity();
}

std::vector<std::string> Supervisor::causes(const SupervisorInput& in) {
  std::vector<std::string> c;
  if (in.estimate_lost) {
    c.push_back("estimate lost: " + in.estimate_reason);
  } else if (!in.estimate_valid) {
    c.push_back("no valid estimate" +
                (in.estimate_reason.empty() ? std::string() : ": " + in.estimate_reason));
  }
  const struct {
    Stream s;
    double limit;
  } watch[] = {{Stream::kEncoders, opt_.encoders_max_age_s},
               {Stream::kImu, opt_.imu_max_age_s},
               {Stream::kGnss, opt_.gnss_max_age_s}};
  for (const auto& w : watch) {
    const double a = age(w.s, in.t);
    if (!(a <= w.limit)) {
      c.push_back(std::string(to_string(w.s)) + " stale: " +
                  (std::isfinite(a) ? "newest valid message " + num(a) + " s old"
                                    : std::string("no valid message yet")) +
                  " (limit " + num(w.limit) + " s)");
    }
  }
  // The mode the vehicle drives in, or is held on the way to.
  const Mode target = drives(mode_) ? mode_ : requested_;
  if (target == Mode::kTeleop) {
    if (!(in.teleop_age_s <= opt_.teleop_timeout_s)) {
      c.push_back(
          "no operator command for " +
          (std::isfinite(in.teleop_age_s) ? num(in.teleop_age_s) + " s" : std::string("ever")) +
          " in TELEOP (limit " + num(opt_.teleop_timeout_s) + " s)");
    }
  } else {
    if (in.no_path) c.push_back("no safe path: " + in.no_path_reason);
    if (!in.map_ok) c.push_back(in.map_reason.empty() ? "obstacle map not usable" : in.map_reason);
    if (in.link_watched && !(in.link_age_s <= opt_.link_loss_s)) {
      c.push_back("operator link lost: not heard for " +
                  (std::isfinite(in.link_age_s) ? num(in.link_age_s) + " s" : std::string("ever")) +
                  " (limit " + num(opt_.link_loss_s) + " s)");
    }
  }
  if (in.health_stop) c.push_back(in.health_reason.empty() ? "health: stop" : in.health_reason);
  if (!in.dbw_ok && !in.dbw_override) {
    c.push_back(in.dbw_reason.empty() ? "drive-by-wire unit not applying commands" : in.dbw_reason);
  }
  if (in.controller_fault) {
    if (!fault_pending_) fault_since_ = in.t;
    fault_pending_ = true;
    fault_reason_ = *in.controller_fault;
  }
  // A controller's fault stands until the controller is reset, which happens once the vehicle
  // has stood still for fault_settle_s since the fault (a fault never passes without a hold).
  const bool settled = standing_since_ >= 0.0 &&
                       in.t - std::max(standing_since_, fault_since_) >= opt_.fault_settle_s;
  if (fault_pending_ && !settled) {
    c.push_back("controller fault: " + fault_reason_ + " (reset after " + num(opt_.fault_settle_s) +
                " s standing)");
  }
  return c;
}

void Supervisor::enter(Mode m, const std::string& reason, SupervisorDecision* d) {
  if (m == mode_) return;
  if (m == Mode::kHold && drives(mode_)) ++holds_;
  const std::string e = std::string("mode ") + to_string(mode_) + " -> " + to_string(m) +
                        (reason.empty() ? "" : ": " + reason);
  d->event += (d->event.empty() ? "" : "; ") + e;
  mode_ = m;
}

void Supervisor::log_change(Mode from, const std::string& reason) {
  if (from == mode_) return;
  pending_event_ += (pending_event_.empty() ? "" : "; ") + std::string("mode ") + to_string(from) +
                    " -> " + to_string(mode_) + ": " + reason;
}

SupervisorDecision Supervisor::decide(const SupervisorInput& in) {
  SupervisorDecision d;
  d.event = std::move(pending_event_);
  pending_event_.clear();
  const bool standing = std::abs(in.speed_mps) < opt_.standstill_mps;
  if (!standing) {
    standing_since_ = -1.0;
  } else if (standing_since_ < 0.0) {
    standing_since_ = in.t;
  }
  if (estop_latched_ || mode_ == Mode::kEstop || mode_ == Mode::kManual) {
    d.mode = mode_;
    d.reason = mode_ == Mode::kManual ? "MANUAL: drive-by-wire released" : hold_reason_;
    return d;
  }
  if (in.dbw_override) {
    hold_reason_ = "driver override: the driver has the vehicle";
    if (drives(mode_)) failsafe_ = true;
    enter(Mode::kManual, hold_reason_, &d);
    requested_ = Mode::kManual;
    d.mode = mode_;
    d.reason = hold_reason_;
    return d;
  }
  const std::vector<std::string> c = causes(in);
  if (!c.empty()) {
    std::string why = c.front();
    for (size_t i = 1; i < c.size(); ++i) why += "; " + c[i];
    hold_reason_ = why;
    if (drives(mode_)) failsafe_ = true;
    enter(Mode::kHold, why, &d);
    d.mode = mode_;
    d.reason = why;
    return d;
  }
  if (mode_ == Mode::kHold) {
    if (operator_hold_) {
      d.mode = mode_;
      d.reason = "held by the operator";
      return d;
    }
    if (!opt_.auto_resume && failsafe_) {
      d.mode = mode_;
      d.reason = "held after: " + hold_reason_ + " (the operator picks the next mode)";
      return d;
    }
    enter(requested_, "cause gone (" + hold_reason_ + ")", &d);
    fault_pending_ = false;
    d.restart_controller = true;
  }
  d.mode = mode_;
  d.drive = drives(mode_);
  if (d.drive && restart_pending_) d.restart_controller = true;
  restart_pending_ = false;
  if (!d.drive) d.reason = std::string(to_string(mode_)) + ": not driving";
  return d;
}

bool Supervisor::request_mode(Mode m, std::string* why, const std::string& reason) {
  auto refuse = [&](const std::string& w) {
    if (why) *why = w;
    return false;
  };
  if (estop_latched_) return refuse("ESTOP is latched: clear it first");
  if (m == Mode::kTeleop && !opt_.teleop_enabled) {
    return refuse("TELEOP needs the operator station (vcm drive --ocu)");
  }
  const Mode from = mode_;
  if (m == Mode::kEstop) {
    estop("requested");
    return true;
  }
  if (m == Mode::kHold) {
    hold_reason_ = reason;
    if (drives(mode_)) ++holds_;
    mode_ = Mode::kHold;
    operator_hold_ = true;
    log_change(from, reason);
    return true;
  }
  requested_ = m;
  operator_hold_ = false;
  failsafe_ = false;  // the operator's choice: go there once the causes are gone
  if (m == Mode::kManual) {
    mode_ = Mode::kManual;
    log_change(from, reason);
    return true;
  }
  // AUTO, TELEOP: from HOLD or MANUAL the next decide() goes there when no cause stands; from the
  // other driving mode at once (the controller restarts).
  if (mode_ == m) return true;
  if (drives(mode_)) {
    mode_ = m;
    restart_pending_ = true;
    log_change(from, "the operator asks for " + std::string(to_string(m)));
    return true;
  }
  if (mode_ == Mode::kManual) mode_ = Mode::kHold;
  hold_reason_ = std::string("going to ") + to_string(m);
  log_change(from, "the operator asks for " + std::string(to_string(m)));
  return true;
}

void Supervisor::estop(const std::string& reason) {
  const Mode from = mode_;
  estop_latched_ = true;
  mode_ = Mode::kEstop;
  hold_reason_ = "ESTOP: " + reason;
  log_change(from, hold_reason_);
}

void Supervisor::clear_estop() {
  estop_latched_ = false;
  if (mode_ == Mode::kEstop) {
    mode_ = Mode::kManual;
    hold_reason_ = "ESTOP cleared";
    log_change(Mode::kEstop, "ESTOP cleared: the operator chooses the next mode");
  }
}

}  // namespace vcm::app
