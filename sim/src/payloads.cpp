#include "vcm/sim/payloads.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>
#include <stdexcept>

#include "vcm/core/units.hpp"
#include "vcm/core/validate.hpp"

namespace vcm::sim {
namespace {

// One axis: at most rate * dt toward the target, a first-order lag of time constant tau near it.
double slew(double x, double target, double rate, double tau, double dt) {
  const double err = target - x;
  const double lag = tau > 0.0 ? err * (1.0 - std::exp(-dt / tau)) : err;
  const double cap = rate * dt;
  return x + std::clamp(lag, -cap, cap);
}

std::string fmt(const char* f, double a, double b) {
  char buf[96];
  std::snprintf(buf, sizeof buf, f, a, b);
  return buf;
}

}  // namespace

void PanTiltParams::validate() const {
  const check::Fields f("PanTiltParams");
  f.require(check::in_range(pan_min_deg, -180.0, 0.0), "pan_min_deg", "must be in [-180, 0]");
  f.require(check::in_range(pan_max_deg, 0.0, 180.0), "pan_max_deg", "must be in [0, 180]");
  f.require(check::in_range(tilt_min_deg, -90.0, 0.0), "tilt_min_deg", "must be in [-90, 0]");
  f.require(check::in_range(tilt_max_deg, 0.0, 90.0), "tilt_max_deg", "must be in [0, 90]");
  f.require(check::positive(max_rate_dps) && max_rate_dps <= 180.0, "max_rate_dps",
            "must be in (0, 180]");
  f.require(check::in_range(time_constant_s, 0.0, 1.0), "time_constant_s", "must be in [0, 1]");
  f.require(check::in_range(pan_deg, pan_min_deg, pan_max_deg), "pan_deg",
            "must be within [pan_min_deg, pan_max_deg]");
  f.require(check::in_range(tilt_deg, tilt_min_deg, tilt_max_deg), "tilt_deg",
            "must be within [tilt_min_deg, tilt_max_deg]");
}

void LoadParams::validate() const {
  const check::Fields f("LoadParams");
  const bool name_ok =
      !name.empty() && name.size() <= 20 && std::all_of(name.begin(), name.end(), [](char c) {
        return (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_';
      });
  f.require(name_ok, "name", "must be 1..20 characters of [a-z0-9_]");
  f.require(check::in_range(current_a, 0.0, 100.0), "current_a", "must be in [0, 100]");
  f.require(check::positive(limit_a) && limit_a <= 100.0, "limit_a", "must be in (0, 100]");
  f.require(current_a < limit_a, "current_a", "must be below limit_a");
  f.require(check::in_range(noise_a, 0.0, 10.0), "noise_a", "must be in [0, 10]");
  f.require(check::in_range(trip_s, 0.0, 10.0), "trip_s", "must be in [0, 10]");
  for (const LoadFaultWindow& w : faults) {
    f.require(check::nonnegative(w.t0) && check::finite(w.t1) && w.t1 > w.t0, "faults",
              "each [t0, t1, current_a] needs 0 <= t0 < t1");
    f.require(check::in_range(w.current_a, 0.0, 1000.0), "faults",
              "current_a must be in [0, 1000]");
  }
}

void PayloadsParams::validate() const {
  pan_tilt.validate();
  const check::Fields f("PayloadsParams");
  f.require(loads.size() <= 8, "loads", "at most 8 (the wire's channels)");
  std::set<std::string> names;
  for (const LoadParams& l : loads) {
    l.validate();
    f.require(names.insert(l.name).second, "loads", "name '" + l.name + "' appears twice");
  }
}

PayloadsModel::PayloadsModel(const PayloadsParams& p, Rng rng)
    : p_((p.validate(), p)), rng_(rng), loads_(p.loads.size()) {
  head_.pan = head_.target_pan = deg_to_rad(p_.pan_tilt.pan_deg);
  head_.tilt = head_.target_tilt = deg_to_rad(p_.pan_tilt.tilt_deg);
  head_.rate = deg_to_rad(p_.pan_tilt.max_rate_dps);
  for (size_t i = 0; i < loads_.size(); ++i) loads_[i].on = p_.loads[i].on;
}

void PayloadsModel::update(double t) {
  if (!started_) {
    started_ = true;
    t_ = t;
  }
  const double dt = t - t_;
  if (!(dt >= 0.0)) return;
  t_ = t;
  if (p_.pan_tilt.fitted) {
    const double tau = p_.pan_tilt.time_constant_s;
    head_.pan = slew(head_.pan, head_.target_pan, head_.rate, tau, dt);
    head_.tilt = slew(head_.tilt, head_.target_tilt, head_.rate, tau, dt);
    head_.moving = std::abs(head_.target_pan - head_.pan) > 1e-4 ||
                   std::abs(head_.target_tilt - head_.tilt) > 1e-4;
  }
  for (size_t i = 0; i < loads_.size(); ++i) {
    Load& l = loads_[i];
    const LoadParams& lp = p_.loads[i];
    if (!l.on) {
      l.current_a = 0.0;
      l.over_since = -1.0;
      continue;
    }
    double draw = lp.current_a;
    for (const LoadFaultWindow& w : lp.faults) {
      if (t >= w.t0 && t < w.t1) draw = w.current_a;
    }
    l.current_a = std::max(0.0, draw + lp.noise_a * rng_.normal());
    if (l.current_a <= lp.limit_a) {
      l.over_since = -1.0;
      continue;
    }
    if (l.over_since < 0.0) l.over_since = t;
    if (t - l.over_since >= lp.trip_s - 1e-9) {
      l.on = false;
      l.fault = true;
      l.fault_current_a = l.current_a;
      l.over_since = -1.0;
      events_.push_back(lp.name + fmt(": over-current %.1f A (limit %.1f A): switched off, latched",
                                      l.fault_current_a, lp.limit_a));
      l.current_a = 0.0;
    }
  }
}

bool PayloadsModel::command_pan_tilt(double pan, double tilt, double rate, std::string* why) {
  const PanTiltParams& h = p_.pan_tilt;
  auto refuse = [&](std::string w) {
    if (why) *why = std::move(w);
    return false;
  };
  if (!h.fitted) return refuse("no pan-tilt head fitted");
  if (!check::in_range(pan, deg_to_rad(h.pan_min_deg), deg_to_rad(h.pan_max_deg))) {
    return refuse(fmt("pan outside [%.0f, %.0f] deg", h.pan_min_deg, h.pan_max_deg));
  }
  if (!check::in_range(tilt, deg_to_rad(h.tilt_min_deg), deg_to_rad(h.tilt_max_deg))) {
    return refuse(fmt("tilt outside [%.0f, %.0f] deg", h.tilt_min_deg, h.tilt_max_deg));
  }
  if (!check::positive(rate) || rate > deg_to_rad(h.max_rate_dps) + 1e-9) {
    return refuse(fmt("rate outside (%.0f, %.0f] deg/s", 0.0, h.max_rate_dps));
  }
  head_.target_pan = pan;
  head_.target_tilt = tilt;
  head_.rate = rate;
  return true;
}

bool PayloadsModel::command_load(size_t i, bool on, std::string* why) {
  if (i >= loads_.size()) {
    if (why) *why = "no load channel " + std::to_string(i);
    return false;
  }
  Load& l = loads_[i];
  if (on && l.fault) {
    if (why) *why = p_.loads[i].name + ": over-current fault latched (reset it or switch it off)";
    return false;
  }
  if (!on && l.fault) {
    l.fault = false;
    l.fault_current_a = 0.0;
    events_.push_back(p_.loads[i].name + ": fault cleared");
  }
  l.on = on;
  if (!on) l.current_a = 0.0;
  return true;
}

bool PayloadsModel::reset_fault(size_t i, std::string* why) {
  if (i >= loads_.size()) {
    if (why) *why = "no load channel " + std::to_string(i);
    return false;
  }
  Load& l = loads_[i];
  if (l.fault) events_.push_back(p_.loads[i].name + ": fault cleared");
  l.fault = false;
  l.fault_current_a = 0.0;
  return true;
}

std::optional<size_t> PayloadsModel::find(const std::string& name) const {
  for (size_t i = 0; i < p_.loads.size(); ++i) {
    if (p_.loads[i].name == name) return i;
  }
  return std::nullopt;
}

std::vector<std::string> PayloadsModel::take_events() {
  std::vector<std::string> out;
  out.swap(events_);
  return out;
}

}  // namespace vcm::sim
