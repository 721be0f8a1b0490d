#include "vcm/app/controller_selector.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <utility>

#include "vcm/app/mission_file.hpp"
#include "vcm/core/units.hpp"
#include "vcm/core/validate.hpp"
#include "vcm/core/yaml_config.hpp"
#include "vcm/mpc/mpc_controller.hpp"

namespace vcm::app {
namespace {

constexpr ConditionVar kVars[] = {
    ConditionVar::kSpeed,           ConditionVar::kSlipMax,      ConditionVar::kSlipMean,
    ConditionVar::kPositionSigma,   ConditionVar::kNoFix,        ConditionVar::kTurnAhead,
    ConditionVar::kCrossTrack,      ConditionVar::kHeadingError, ConditionVar::kMpcFallbackShare,
    ConditionVar::kMpcFailureShare, ConditionVar::kMpcSolveMs};

bool is_mpc(const std::string& name) {
  return name.rfind("mpc:", 0) == 0;
}

bool passes_at_once(control::ControlStatus s) {
  return s == control::ControlStatus::kStopped || s == control::ControlStatus::kSafeStop ||
         s == control::ControlStatus::kException;
}

// One step of a condition's hysteresis: holds once past the threshold, until past the release.
bool update_latch(const NumericCondition& nc, double v, bool on) {
  if (nc.above) return on ? v > nc.release : v > nc.threshold;
  return on ? v < nc.release : v < nc.threshold;
}

void check_numeric(const check::Fields& f, const NumericCondition& c, const std::string& k) {
  f.require(check::finite(c.threshold) && check::finite(c.release), k, "must be finite");
  f.require(
      c.above ? c.release <= c.threshold : c.release >= c.threshold, k + ".release",
      c.above ? "must be <= the threshold of 'above'" : "must be >= the threshold of 'below'");
}

// The numeric conditions of a `when` (or hold_when) map, each {above|below: X, release: Y}.
std::vector<NumericCondition> parse_numeric(YamlMap* w, const std::string& path) {
  std::vector<NumericCondition> out;
  for (ConditionVar v : kVars) {
    const std::string key = to_string(v);
    if (!w->has(key)) continue;
    const YAML::Node cn = w->take(key);
    const std::string cp = w->child_path(key);
    YamlMap c(cn, path, cp);
    NumericCondition nc;
    nc.var = v;
    const bool above = c.has("above"), below = c.has("below");
    double a = NAN, b = NAN, rel = NAN;
    c.get("above", &a);
    c.get("below", &b);
    c.get("release", &rel);
    c.finish();  // an unknown key (a misspelt 'above') is named first
    if (above == below) {
      throw ConfigError(yaml_where(cn, path, cp) +
                        ": needs exactly one of 'above' and 'below' (and an optional 'release')");
    }
    nc.above = above;
    nc.threshold = above ? a : b;
    nc.release = std::isnan(rel) ? nc.threshold : rel;
    out.push_back(nc);
  }
  return out;
}

std::string describe(const NumericCondition& c, double value) {
  char buf[120];
  std::snprintf(buf, sizeof buf, "%s %.3g %s %.3g", to_string(c.var), value, c.above ? ">" : "<",
                c.threshold);
  return buf;
}

}  // namespace

const char* to_string(ConditionVar v) {
  switch (v) {
    case ConditionVar::kSpeed:
      return "speed_mps";
    case ConditionVar::kSlipMax:
      return "slip_max";
    case ConditionVar::kSlipMean:
      return "slip_mean";
    case ConditionVar::kPositionSigma:
      return "position_sigma_m";
    case ConditionVar::kNoFix:
      return "no_fix_s";
    case ConditionVar::kTurnAhead:
      return "turn_ahead_deg";
    case ConditionVar::kCrossTrack:
      return "cross_track_m";
    case ConditionVar::kHeadingError:
      return "heading_error_deg";
    case ConditionVar::kMpcFallbackShare:
      return "mpc_fallback_share";
    case ConditionVar::kMpcFailureShare:
      return "mpc_failure_share";
    case ConditionVar::kMpcSolveMs:
      return "mpc_solve_ms";
  }
  return "?";
}

double RunningCondition::value(ConditionVar v) const {
  switch (v) {
    case ConditionVar::kSpeed:
      return speed_mps;
    case ConditionVar::kSlipMax:
      return slip_max;
    case ConditionVar::kSlipMean:
      return slip_mean;
    case ConditionVar::kPositionSigma:
      return position_sigma_m;
    case ConditionVar::kNoFix:
      return no_fix_s;
    case ConditionVar::kTurnAhead:
      return turn_ahead_deg;
    case ConditionVar::kCrossTrack:
      return cross_track_m;
    case ConditionVar::kHeadingError:
      return heading_error_deg;
    case ConditionVar::kMpcFallbackShare:
      return mpc_fallback_share;
    case ConditionVar::kMpcFailureShare:
      return mpc_failure_share;
    case ConditionVar::kMpcSolveMs:
      return mpc_solve_ms;
  }
  return 0.0;
}

const std::vector<std::string>& selector_candidates() {
  static const std::vector<std::string> v = {"rule:pid", "rule:sliding_mode", "mpc:ipopt",
                                             "mpc:nlopt"};
  return v;
}

void SelectorTable::validate() const {
  const check::Fields f("SelectorTable");
  const auto& names = selector_candidates();
  const auto known = [&](const std::string& n) {
    return std::find(names.begin(), names.end(), n) != names.end();
  };
  f.require(known(default_controller), "default",
            "unknown controller '" + default_controller +
                "' (expected rule:pid, rule:sliding_mode, mpc:ipopt or mpc:nlopt)");
  f.require(check::nonnegative(min_dwell_s), "min_dwell_s", "must be >= 0");
  f.require(check::nonnegative(transfer_tau_s), "transfer_tau_s", "must be >= 0");
  f.require(check::positive(window_s) && window_s <= 60.0, "window_s", "must be in (0, 60]");
  f.require(check::positive(lookahead_m), "lookahead_m", "must be > 0");
  f.require(check::nonnegative(confirm_s), "confirm_s", "must be >= 0");
  for (const NumericCondition& c : hold_when) {
    check_numeric(f, c, std::string("hold_when.") + to_string(c.var));
  }
  for (size_t i = 0; i < rules.size(); ++i) {
    const SelectorRule& r = rules[i];
    const std::string at = "rules[" + std::to_string(i) + "] (" + r.name + ")";
    f.require(!r.name.empty(), at + ".name", "must not be empty");
    f.require(known(r.use), at + ".use",
              "unknown controller '" + r.use +
                  "' (expected rule:pid, rule:sliding_mode, mpc:ipopt or mpc:nlopt)");
    f.require(!r.numeric.empty() || !r.behaviors.empty() || r.has_path.has_value(), at + ".when",
              "has no condition (a rule that always holds is the default)");
    for (const NumericCondition& c : r.numeric) {
      check_numeric(f, c, at + ".when." + to_string(c.var));
    }
    for (size_t j = 0; j < i; ++j) {
      f.require(rules[j].name != r.name, at + ".name", "repeats rule " + std::to_string(j));
    }
  }
}

std::vector<std::string> SelectorTable::controllers() const {
  std::vector<std::string> v = {default_controller};
  for (const SelectorRule& r : rules) {
    if (std::find(v.begin(), v.end(), r.use) == v.end()) v.push_back(r.use);
  }
  return v;
}

SelectorTable load_selector_table(const std::string& path) {
  const YAML::Node root = load_yaml_file(path);
  YamlMap m(root, path, "");
  SelectorTable t;
  m.get("default", &t.default_controller);
  m.get("min_dwell_s", &t.min_dwell_s);
  m.get("transfer_tau_s", &t.transfer_tau_s);
  m.get("window_s", &t.window_s);
  m.get("lookahead_m", &t.lookahead_m);
  m.get("confirm_s", &t.confirm_s);
  const YAML::Node rules = m.take("rules");
  if (const YAML::Node hn = m.take("hold_when"); hn.IsDefined() && !hn.IsNull()) {
    YamlMap h(hn, path, "hold_when");
    t.hold_when = parse_numeric(&h, path);
    h.finish();
  }
  m.finish();
  if (rules.IsDefined() && !rules.IsNull()) {
    if (!rules.IsSequence()) {
      throw ConfigError(yaml_where(rules, path, "rules") + ": must be a list of rules");
    }
    for (size_t i = 0; i < rules.size(); ++i) {
      const YAML::Node rn = rules[i];
      const std::string rp = "rules[" + std::to_string(i) + "]";
      YamlMap r(rn, path, rp);
      SelectorRule rule;
      rule.line = rn.Mark().line + 1;
      if (!r.has("name")) throw ConfigError(yaml_where(rn, path, rp) + ": missing key 'name'");
      r.get("name", &rule.name);
      if (!r.has("use")) throw ConfigError(yaml_where(rn, path, rp) + ": missing key 'use'");
      r.get("use", &rule.use);
      const YAML::Node wn = r.take_required("when");
      r.finish();
      YamlMap w(wn, path, rp + ".when");
      rule.numeric = parse_numeric(&w, path);
      if (w.has("behavior")) {
        const YAML::Node bn = w.take("behavior");
        const std::string bp = w.child_path("behavior");
        if (!bn.IsSequence()) {
          throw ConfigError(yaml_where(bn, path, bp) +
                            ": must be a list of behaviours (waypoints, path, point, teleguide)");
        }
        for (size_t j = 0; j < bn.size(); ++j) {
          rule.behaviors.push_back(parse_behavior(bn[j], path, bp));
        }
      }
      if (w.has("has_path")) {
        bool hp = false;
        w.get("has_path", &hp);
        rule.has_path = hp;
      }
      w.finish();
      SelectorTable one;
      one.rules.push_back(rule);
      try {
        one.validate();
      } catch (const std::invalid_argument& e) {
        throw ConfigError(yaml_where(rn, path, rp) + ": " + e.what());
      }
      for (const SelectorRule& earlier : t.rules) {
        if (earlier.name == rule.name) {
          throw ConfigError(yaml_where(rn, path, rp) + ": name '" + rule.name +
                            "' repeats the rule of line " + std::to_string(earlier.line));
        }
      }
      t.rules.push_back(std::move(rule));
    }
  }
  validate_from_yaml(t, root, path);
  return t;
}

double turn_ahead(const Path& path, const PathProgress& progress, double lookahead_m) {
  const auto& p = path.points;
  if (p.size() < 3) return 0.0;
  double worst = 0.0;
  double along = 0.0;
  Vec2 from = progress.reference;
  for (size_t i = progress.segment + 1; i + 1 < p.size(); ++i) {
    along += (p[i] - from).norm();
    if (along > lookahead_m) break;
    const Vec2 a = p[i] - p[i - 1], b = p[i + 1] - p[i];
    if (a.norm() > 1e-9 && b.norm() > 1e-9) {
      const double turn = std::abs(wrap_angle(std::atan2(b.y(), b.x()) - std::atan2(a.y(), a.x())));
      worst = std::max(worst, turn);
    }
    from = p[i];
  }
  return worst;
}

SwitchingController::SwitchingController(SelectorTable table, Candidates candidates)
    : table_(std::move(table)), cand_(std::move(candidates)) {
  table_.validate();
  for (const std::string& n : table_.controllers()) {
    const auto it = cand_.find(n);
    if (it == cand_.end() || !it->second) {
      throw std::invalid_argument("SwitchingController: the table uses '" + n +
                                  "' and no such candidate was given");
    }
    drive_s_[n] = 0.0;
  }
  reset();
}

void SwitchingController::reset() {
  for (auto& [n, c] : cand_) c->reset();
  active_ = table_.default_controller;
  active_rule_ = "default";
  latched_.assign(table_.rules.size(), {});
  for (size_t i = 0; i < table_.rules.size(); ++i) {
    latched_[i].assign(table_.rules[i].numeric.size(), false);
  }
  hold_latched_.assign(table_.hold_when.size(), false);
  holds_since_.assign(table_.rules.size(), NAN);
  prev_sigma_ = fix_t_ = NAN;
  active_rule_index_ = -1;
  window_.clear();
  restart();
}

void SwitchingController::restart() {
  for (auto& [n, c] : cand_) c->restart();
  have_last_ = false;
  offset_pending_ = false;
  off_throttle_ = off_brake_l_ = off_brake_r_ = 0.0;
  last_switch_t_ = -1e300;
  last_status_ = control::ControlStatus::kOk;
}

void SwitchingController::on_bad_input() {
  // The active candidate saw nothing of this step; it restarts as after a hold.
  cand_.at(active_)->restart();
  have_last_ = false;
  offset_pending_ = false;
  off_throttle_ = off_brake_l_ = off_brake_r_ = 0.0;
}

std::optional<std::string> SwitchingController::fault() const {
  return cand_.at(active_)->fault();
}

const control::Controller& SwitchingController::candidate(const std::string& name) const {
  const auto it = cand_.find(name);
  if (it == cand_.end()) {
    throw std::invalid_argument("SwitchingController: no candidate '" + name + "'");
  }
  return *it->second;
}

RunningCondition SwitchingController::measure(const control::ControlInput& in) {
  RunningCondition c;
  const VehicleState& s = in.state;
  c.speed_mps = std::abs(s.vx);
  c.slip_max = std::max(std::abs(s.slip_l), std::abs(s.slip_r));
  c.slip_mean = std::abs(0.5 * (s.slip_l + s.slip_r));
  c.position_sigma_m = s.position_sigma_m;
  // A fix shrinks the sigma; dead reckoning only grows it.
  if (std::isnan(fix_t_) || !(s.position_sigma_m >= prev_sigma_ - 1e-9)) fix_t_ = in.t;
  prev_sigma_ = s.position_sigma_m;
  c.no_fix_s = in.t - fix_t_;
  c.has_path = in.path && in.path->points.size() >= 2 && in.progress;
  if (c.has_path) {
    c.turn_ahead_deg = rad_to_deg(turn_ahead(*in.path, *in.progress, table_.lookahead_m));
    c.cross_track_m = std::abs(in.progress->cross_track_m);
  }
  const double yaw_travel =
      in.setpoints.speed_mps < 0.0 ? wrap_angle(s.pose.yaw + kPi) : s.pose.yaw;
  c.heading_error_deg = std::abs(rad_to_deg(wrap_angle(in.setpoints.heading - yaw_travel)));
  c.behavior = in.behavior;
  // The MPC's statistics over the window (steps it did not drive count as no fallback).
  while (!window_.empty() && window_.front().t < in.t - table_.window_s) window_.pop_front();
  long n = 0, fb = 0, fail = 0;
  std::vector<double>& ms = solve_ms_;  // reused: no allocation per step
  ms.clear();
  for (const MpcStep& w : window_) {
    ++n;
    if (w.mpc && w.fallback) ++fb;
    if (w.mpc && w.failure) ++fail;
    if (w.mpc) ms.push_back(w.time_ms);
  }
  const double dn = static_cast<double>(std::max(n, 1L));
  c.mpc_fallback_share = static_cast<double>(fb) / dn;
  c.mpc_failure_share = static_cast<double>(fail) / dn;
  if (!ms.empty()) {
    const size_t k = std::min(ms.size() - 1, static_cast<size_t>(0.9 * ms.size()));
    std::nth_element(ms.begin(), ms.begin() + static_cast<long>(k), ms.end());
    c.mpc_solve_ms = ms[k];
  }
  return c;
}

int SwitchingController::select(const RunningCondition& c, double t) {
  int chosen = -1;
  for (size_t i = 0; i < table_.rules.size(); ++i) {
    const SelectorRule& r = table_.rules[i];
    // Every latch is updated each step, whether or not an earlier rule wins.
    bool holds = true;
    for (size_t j = 0; j < r.numeric.size(); ++j) {
      const NumericCondition& nc = r.numeric[j];
      const double v = c.value(nc.var);
      const bool on = update_latch(nc, v, latched_[i][j]);
      latched_[i][j] = on;
      holds = holds && on;
    }
    if (!r.behaviors.empty()) {
      holds = holds && c.behavior &&
              std::find(r.behaviors.begin(), r.behaviors.end(), *c.behavior) != r.behaviors.end();
    }
    if (r.has_path) holds = holds && c.has_path == *r.has_path;
    if (!holds) {
      holds_since_[i] = NAN;
    } else if (std::isnan(holds_since_[i])) {
      holds_since_[i] = t;
    }
    // A rule that drives already needs no confirmation to go on, nor the first choice.
    const bool confirmed = holds && (t - holds_since_[i] >= table_.confirm_s - 1e-9 ||
                                     static_cast<int>(i) == active_rule_index_ || !have_last_);
    if (confirmed && chosen < 0) chosen = static_cast<int>(i);
  }
  return chosen;
}

bool SwitchingController::held(const RunningCondition& c) {
  bool any = false;
  for (size_t j = 0; j < table_.hold_when.size(); ++j) {
    const NumericCondition& nc = table_.hold_when[j];
    hold_latched_[j] = update_latch(nc, c.value(nc.var), hold_latched_[j]);
    any = any || hold_latched_[j];
  }
  return any;
}

control::ControlOutput SwitchingController::do_update(const control::ControlInput& in) {
  cond_ = measure(in);
  const int rule = select(cond_, in.t);
  const bool hold = held(cond_);
  const std::string& want = rule >= 0 ? table_.rules[rule].use : table_.default_controller;
  static const std::string kDefault = "default";
  const std::string& want_rule = rule >= 0 ? table_.rules[rule].name : kDefault;
  std::string event;
  // No switch within the dwell, nor while the last command was changing gear or stopping, nor
  // while a hold_when condition holds.
  const bool settled =
      !have_last_ || (last_cmd_.gear == in.engaged_gear && !passes_at_once(last_status_) && !hold);
  if (want != active_ && in.t - last_switch_t_ >= table_.min_dwell_s && settled) {
    std::string why;
    if (rule >= 0) {
      why = "rule " + want_rule;
      for (size_t j = 0; j < table_.rules[rule].numeric.size(); ++j) {
        const NumericCondition& nc = table_.rules[rule].numeric[j];
        why += (j == 0 ? ": " : ", ") + describe(nc, cond_.value(nc.var));
      }
      if (!table_.rules[rule].behaviors.empty() && cond_.behavior) {
        why += std::string(table_.rules[rule].numeric.empty() ? ": " : ", ") + "behavior " +
               to_string(*cond_.behavior);
      }
    } else {
      why = "rule " + active_rule_ + " ended";
    }
    if (have_last_) {
      event = "auto: " + active_ + " -> " + want + " (" + why + ")";
      cand_.at(want)->take_over(in, last_cmd_);
      ++switches_;
    } else {
      // Nothing driven since the start or a hold: a choice, not a switch.
      event = "auto: " + want + " drives (" + why + ")";
      cand_.at(want)->restart();
    }
    active_ = want;
    last_switch_t_ = in.t;
    offset_pending_ = have_last_;
  }
  if (want == active_) {
    active_rule_ = want_rule;
    active_rule_index_ = rule;
  }
  if (event.empty() && !have_last_) {
    event = "auto: " + active_ + " drives (" +
            (active_rule_ == "default" ? std::string("default") : "rule " + active_rule_) + ")";
  }

  control::ControlOutput out = cand_.at(active_)->update(in);
  drive_s_[active_] += in.dt;
  bool failure = false;
  if (const auto* m = dynamic_cast<const mpc::MpcController*>(cand_.at(active_).get())) {
    failure = m->drive() == mpc::MpcController::Drive::kShifted ||
              (m->drive() == mpc::MpcController::Drive::kRule &&
               m->handover() == mpc::MpcController::Handover::kSolverFailures);
  }
  window_.push_back({in.t, is_mpc(active_), out.status == control::ControlStatus::kFallback,
                     failure, out.time_ms});

  // Bumpless transfer: the incoming controller's commands carry the difference to the applied
  // command, decaying; a stop or safe command passes at once.
  if (passes_at_once(out.status) || out.command.gear != last_cmd_.gear) {
    offset_pending_ = false;
    off_throttle_ = off_brake_l_ = off_brake_r_ = 0.0;
  } else {
    if (offset_pending_) {
      off_throttle_ = last_cmd_.throttle - out.command.throttle;
      off_brake_l_ = last_cmd_.brake_l - out.command.brake_l;
      off_brake_r_ = last_cmd_.brake_r - out.command.brake_r;
      offset_pending_ = false;
    } else {
      const double a = table_.transfer_tau_s > 0.0 ? std::exp(-in.dt / table_.transfer_tau_s) : 0.0;
      off_throttle_ *= a;
      off_brake_l_ *= a;
      off_brake_r_ *= a;
    }
    out.command.throttle = std::clamp(out.command.throttle + off_throttle_, 0.0, 1.0);
    out.command.brake_l = std::clamp(out.command.brake_l + off_brake_l_, 0.0, 1.0);
    out.command.brake_r = std::clamp(out.command.brake_r + off_brake_r_, 0.0, 1.0);
  }
  last_cmd_ = out.command;
  last_status_ = out.status;
  have_last_ = true;
  if (!event.empty()) out.event = event + (out.event.empty() ? "" : "; " + out.event);
  return out;
}

}  // namespace vcm::app
