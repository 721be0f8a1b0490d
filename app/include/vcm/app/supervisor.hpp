// The supervisor: owns the modes of DESIGN.md section 6 and every safe stop, and decides each
// control step, before any controller runs, whether the controller drives or the vehicle holds.
//
//   MANUAL  drive-by-wire released; nothing is commanded but the safe command
//   TELEOP  the operator drives (only where an operator station runs: teleop_enabled)
//   AUTO    the behaviours and a controller drive
//   HOLD    stop and hold: the safe command (idle, both brakes full: the same stop the
//           controllers make at a zero setpoint), held
//   ESTOP   both brakes full at once, latched until clear_estop() and a chosen mode
//
// Safe stops (AUTO -> HOLD, each with its reason): the estimate lost or not valid yet, a stale
// sensor stream (no valid message for longer than its limit: encoders, IMU, GNSS beyond the
// longest dead reckoning allowed), no safe path, a controller's fault (its latched EXCEPTION),
// the drive-by-wire unit not applying commands (no report, disabled, a fault), a temperature past
// its limit (the health monitor, in AUTO and TELEOP alike). A driver's
// override hands the vehicle back: MANUAL, with the reason. The operator's failsafes: in TELEOP
// no teleop message for teleop_timeout_s; in AUTO, once an operator has held control, the
// operator's link not heard for link_loss_s. No path and a stale map hold AUTO only (in TELEOP
// the operator drives on the video).
// With auto_resume (the simulator: nobody to pick the next mode) the supervisor goes back to the
// mode it was asked for once every cause is gone (a controller's fault after the vehicle has
// stood still for fault_settle_s, since only a reset clears it); without it, only the operator's
// request_mode() leaves HOLD. Units SI; times on the vehicle's clock [s].
#pragma once

#include <limits>
#include <optional>
#include <string>
#include <vector>

namespace vcm::app {

enum class Mode { kManual, kTeleop, kAuto, kHold, kEstop };
/// "MANUAL", "TELEOP", "AUTO", "HOLD", "ESTOP".
const char* to_string(Mode m);

/// AUTO and TELEOP: the vehicle is driven (by a controller or the operator).
bool drives(Mode m);

/// The sensor streams the supervisor watches.
enum class Stream { kEncoders, kImu, kGnss };
const char* to_string(Stream s);

struct SupervisorOptions {
  double encoders_max_age_s = 0.5;  ///< newest encoder reading older than this: stale [s]
  double imu_max_age_s = 0.5;       ///< newest IMU reading older than this: stale [s]
  double gnss_max_age_s = 60.0;     ///< the longest dead reckoning allowed without a fix [s]
  double future_tolerance_s = 0.5;  ///< a message stamped later than now + this is invalid [s]
  bool auto_resume = true;          ///< back to the requested mode when every cause is gone
  double fault_settle_s = 1.0;      ///< a faulted controller is reset after standing this long
  double standstill_mps = 0.1;      ///< |speed| below it: standing [m/s]
  bool teleop_enabled = false;      ///< an operator station runs: TELEOP may be asked for
  double teleop_timeout_s = 0.5;    ///< TELEOP: no operator command this long -> HOLD [s]
  double link_loss_s = 2.0;         ///< AUTO: the operator's link lost this long -> HOLD [s]
  /// Throws std::invalid_argument naming the bad field.
  void validate() const;
};

/// What the supervisor looks at, once per control step.
struct SupervisorInput {
  double t = 0.0;
  bool estimate_valid = false;
  bool estimate_lost = false;   ///< the estimator says lost (not merely uninitialised)
  std::string estimate_reason;  ///< the estimator's status reason
  double speed_mps = 0.0;       ///< the estimate's speed (0 when not valid)
  bool no_path = false;         ///< the behaviour has no safe path
  std::string no_path_reason;
  std::optional<std::string> controller_fault;  ///< the controller's latched fault
  bool dbw_ok = true;         ///< the drive-by-wire unit reports in time, enabled, no fault
  bool dbw_override = false;  ///< the driver has taken over
  std::string dbw_reason;     ///< why not ok
  bool health_stop = false;   ///< a temperature past its limit (the health monitor)
  std::string health_reason;  ///< which one
  bool map_ok = true;         ///< the obstacle map is fresh enough to drive on
  std::string map_reason;     ///< why not
  double teleop_age_s = std::numeric_limits<double>::infinity();  ///< the operator's last teleop
  bool link_watched = false;  ///< an operator has held control: AUTO needs the link
  double link_age_s = std::numeric_limits<double>::infinity();  ///< since the operator was heard
};

struct SupervisorDecision {
  Mode mode = Mode::kHold;
  bool drive = false;  ///< true: the controller runs this step
  /// Restart the controller before it runs (it starts driving again after a hold).
  bool restart_controller = false;
  std::string reason;  ///< why the vehicle holds (empty when it drives)
  std::string event;   ///< a mode change this step, with its reason; else empty
};

class Supervisor {
 public:
  /// Starts in HOLD with `requested` as the mode to go to (AUTO for a mission), or in MANUAL
  /// when that is the mode asked for (HOLD and ESTOP are taken as MANUAL). Throws
  /// std::invalid_argument on bad options.
  explicit Supervisor(const SupervisorOptions& options = {}, Mode requested = Mode::kAuto);

  /// A message of `s` with time of validity t_msg arrived at `now`. Returns false (and counts
  /// it) when it is invalid: not finite, or from the future beyond future_tolerance_s.
  bool saw(Stream s, double t_msg, double now);
  /// Age of the newest valid message of s at t (infinite before the first).
  double age(Stream s, double t) const;

  /// The decision for this step.
  SupervisorDecision decide(const SupervisorInput& in);

  /// The operator's request (reported as an event by the next decide()). An operator's HOLD
  /// lasts until the next request; ESTOP is left only by clear_estop(). Returns false (and
  /// changes nothing) when refused, with the reason in *why.
  /// `reason` goes to the mode change's event.
  bool request_mode(Mode m, std::string* why = nullptr,
                    const std::string& reason = "requested by the operator");
  void estop(const std::string& reason);
  void clear_estop();

  Mode mode() const { return mode_; }
  Mode requested() const { return requested_; }
  /// Entries into HOLD from a driving mode, since construction.
  int holds() const { return holds_; }
  /// Messages refused by saw().
  long invalid_messages() const { return invalid_; }
  const SupervisorOptions& options() const { return opt_; }

 private:
  /// Every safe-stop cause standing now (empty: none).
  std::vector<std::string> causes(const SupervisorInput& in);
  void enter(Mode m, const std::string& reason, SupervisorDecision* d);
  /// A change made outside decide() (the operator's requests): reported by the next decide().
  void log_change(Mode from, const std::string& reason);

  SupervisorOptions opt_;
  Mode mode_ = Mode::kHold;
  Mode requested_ = Mode::kAuto;
  double newest_[3];
  bool seen_[3] = {false, false, false};
  long invalid_ = 0;
  int holds_ = 0;
  bool estop_latched_ = false;
  bool fault_pending_ = false;  ///< a controller's fault stands: reset it to resume
  double fault_since_ = 0.0;    ///< when the standing fault was first seen [s]
  bool operator_hold_ = false;  ///< HOLD requested by the operator: only the operator leaves it
  std::string pending_event_;
  std::string fault_reason_;
  bool failsafe_ = false;         ///< a failsafe held the vehicle since the operator last chose
  bool restart_pending_ = false;  ///< AUTO <-> TELEOP asked while driving: restart the controller
  double standing_since_ = -1.0;  ///< start of the current standstill [s], < 0: moving
  std::string hold_reason_;
};

}  // namespace vcm::app
