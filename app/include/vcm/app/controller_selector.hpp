// `--controller auto`: a controller that picks, step by step, which of its candidate
// controllers drives, from the running condition.
//
// Each step it measures the running condition (speed, the tracks' slips, the estimate's
// position sigma, the largest turn of the path ahead, the tracking error, the MPC's recent
// fallbacks, solver failures and solve times, the behaviour in force), takes the first rule of its
// table (config/controllers/auto.yaml) whose conditions all hold, and lets that rule's controller
// drive; none holds: the table's default. A numeric condition has a threshold and a release
// (hysteresis): `{above: A, release: R}` holds once the value exceeds A and until it falls
// below R. No switch comes sooner than min_dwell_s after the last one, nor while a gear change
// is under way.
//
// Bumpless transfer: at a switch the incoming controller takes over from the command applied
// last (Controller::take_over(): integrators preset, the MPC's last input), and the difference
// between that command and the incoming controller's first one is added to its commands,
// decaying with transfer_tau_s; a stop, safe or EXCEPTION command of the incoming controller
// passes at once. Every switch is in the output's event ("auto: rule:pid -> mpc:ipopt (rule
// teleguide ended)").
//
// Units SI; angles in the table in degrees. load_selector_table() throws ConfigError with file
// and line; the constructor throws std::invalid_argument; update() never throws.
#pragma once

#include <cmath>
#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "vcm/control/controller.hpp"

namespace vcm::app {

/// The measured quantities a rule can test.
enum class ConditionVar {
  kSpeed,             ///< speed_mps: |body forward speed| [m/s]
  kSlipMax,           ///< slip_max: the larger |track slip| [-]
  kSlipMean,          ///< slip_mean: |mean of the track slips| [-]
  kPositionSigma,     ///< position_sigma_m: the estimate's position 1-sigma [m]
  kNoFix,             ///< no_fix_s: time since the position sigma last fell (a fix) [s]
  kTurnAhead,         ///< turn_ahead_deg: the largest turn at a path vertex within lookahead_m
  kCrossTrack,        ///< cross_track_m: |cross-track error| against the reference path [m]
  kHeadingError,      ///< heading_error_deg: |heading setpoint - yaw of travel| [deg]
  kMpcFallbackShare,  ///< mpc_fallback_share: MPC steps on a fallback / steps, over window_s
  kMpcFailureShare,   ///< mpc_failure_share: MPC steps whose solve failed / steps, over window_s
  kMpcSolveMs,        ///< mpc_solve_ms: the MPC's 90th-percentile step time over window_s [ms]
};
/// The YAML name of a variable ("speed_mps").
const char* to_string(ConditionVar v);

struct NumericCondition {
  ConditionVar var = ConditionVar::kSpeed;
  bool above = true;       ///< true: holds above threshold; false: below
  double threshold = 0.0;  ///< enters here
  double release = 0.0;    ///< leaves here (<= threshold for above, >= for below)
};

struct SelectorRule {
  std::string name;
  std::string use;  ///< the candidate it selects (selector_candidates())
  std::vector<NumericCondition> numeric;
  std::vector<Behavior> behaviors;  ///< the rule holds only under one of these; empty: any
  std::optional<bool> has_path;     ///< the rule holds only with (without) a reference path
  int line = 0;                     ///< the rule's line in its file (0: not from a file)
};

struct SelectorTable {
  std::string default_controller = "mpc:ipopt";
  double min_dwell_s = 3.0;     ///< no switch sooner after the last one [s]
  double transfer_tau_s = 0.5;  ///< the transfer offset's time constant [s]
  double window_s = 5.0;        ///< the MPC statistics' window, at most 60 [s]
  double lookahead_m = 20.0;    ///< turn_ahead_deg looks this far along the path [m]
  /// A rule's conditions must have held this long without a break before it is taken (a
  /// one-sample spike of an estimate does not switch) [s]
  double confirm_s = 0.25;
  std::vector<SelectorRule> rules;  ///< in order: the first that holds wins
  /// While any of these holds no switch is made (a sharp corner close ahead: the incoming
  /// controller would start inside it); the first choice is not held.
  std::vector<NumericCondition> hold_when;
  /// Throws std::invalid_argument naming the bad field (rules by their index and name).
  void validate() const;
  /// The candidates the table uses: the default first, then the rules' in order, each once.
  std::vector<std::string> controllers() const;
};

/// The candidates a table may name: rule:pid, rule:sliding_mode, mpc:ipopt, mpc:nlopt.
const std::vector<std::string>& selector_candidates();

/// Reads config/controllers/auto.yaml (keys: default, min_dwell_s, transfer_tau_s, window_s,
/// lookahead_m, confirm_s, hold_when: {VAR: {above|below: X, release: Y}}, rules: [{name, use,
/// when: {VAR: {above|below: X, release: Y}, behavior: [..], has_path: bool}}]). Throws ConfigError
/// "FILE:LINE:COL: KEY: what; expected ...".
SelectorTable load_selector_table(const std::string& path);

/// The running condition of one step.
struct RunningCondition {
  double speed_mps = 0.0;
  double slip_max = 0.0;
  double slip_mean = 0.0;
  double position_sigma_m = 0.0;
  double no_fix_s = 0.0;
  double turn_ahead_deg = 0.0;
  double cross_track_m = 0.0;
  double heading_error_deg = 0.0;
  double mpc_fallback_share = 0.0;
  double mpc_failure_share = 0.0;
  double mpc_solve_ms = 0.0;
  bool has_path = false;
  std::optional<Behavior> behavior;
  double value(ConditionVar v) const;
};

/// The largest turn [rad] at a vertex of `path` within `lookahead_m` along it from `progress`.
double turn_ahead(const Path& path, const PathProgress& progress, double lookahead_m);

class SwitchingController final : public control::Controller {
 public:
  using Candidates = std::map<std::string, std::unique_ptr<control::Controller>>;
  /// `candidates` must hold every controller the table names. Throws std::invalid_argument.
  SwitchingController(SelectorTable table, Candidates candidates);
  std::string name() const override { return "auto"; }
  /// Resets every candidate; the default drives again, the conditions' latches cleared.
  void reset() override;
  /// Restarts every candidate (keeps what they learnt); the driving one stays, the transfer
  /// offset and the dwell are cleared.
  void restart() override;
  std::optional<std::string> fault() const override;

  const SelectorTable& table() const { return table_; }
  /// The candidate driving now.
  const std::string& active() const { return active_; }
  const control::Controller& candidate(const std::string& name) const;
  /// Switches since construction.
  int switches() const { return switches_; }
  /// Control time each candidate drove [s].
  const std::map<std::string, double>& drive_time_s() const { return drive_s_; }
  /// The condition measured at the last step.
  const RunningCondition& condition() const { return cond_; }
  /// The rule that picked the driving candidate ("default" when none held).
  const std::string& active_rule() const { return active_rule_; }

 private:
  control::ControlOutput do_update(const control::ControlInput& in) override;
  void on_bad_input() override;
  RunningCondition measure(const control::ControlInput& in);
  /// The first rule that has held for confirm_s at t (updating the latches); -1: none.
  int select(const RunningCondition& c, double t);
  /// True while a hold_when condition holds (updating its latches).
  bool held(const RunningCondition& c);

  struct MpcStep {
    double t = 0.0;
    bool mpc = false;  ///< an MPC candidate drove
    bool fallback = false;
    bool failure = false;  ///< the MPC's solve failed (its shifted solution or the rule drove)
    double time_ms = 0.0;
  };

  SelectorTable table_;
  Candidates cand_;
  std::string active_;
  std::string active_rule_ = "default";
  int active_rule_index_ = -1;  ///< the rule that picked the driving candidate (-1: default)
  std::vector<std::vector<bool>> latched_;  ///< per rule, per numeric condition
  std::vector<bool> hold_latched_;          ///< per hold_when condition
  std::vector<double> holds_since_;         ///< per rule: when its conditions began to hold
  double prev_sigma_ = NAN;                 ///< the position sigma of the last step [m]
  double fix_t_ = NAN;                      ///< when the position sigma last fell [s]
  RunningCondition cond_;
  std::deque<MpcStep> window_;
  std::vector<double> solve_ms_;  ///< scratch for the solve-time percentile
  double last_switch_t_ = -1e300;
  bool have_last_ = false;
  DbwCommand last_cmd_;
  control::ControlStatus last_status_ = control::ControlStatus::kOk;
  double off_throttle_ = 0.0, off_brake_l_ = 0.0, off_brake_r_ = 0.0;
  bool offset_pending_ = false;  ///< the first step of the incoming controller sets the offset
  int switches_ = 0;
  std::map<std::string, double> drive_s_;
};

}  // namespace vcm::app
