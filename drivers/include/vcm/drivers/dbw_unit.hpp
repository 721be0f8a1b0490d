// The drive-by-wire unit's own logic (DESIGN.md section 6), without any I/O: what the unit on the
// throttle and the two brakes does with the frames it receives, its watchdog, its enable sequence,
// a driver's override and its faults. `vcm vehicle` runs it in front of the simulated plant; the
// module's side never sees it except through its reports.
//
// States: disabled (the actuators released), enabled (module commands applied), fault (latched:
// throttle 0, both brakes 1.0), override (the driver took over; the unit lets go).
//  - A command is applied only while enabled, when it decodes (CRC, ranges) and its counter
//    advanced (dbw::counter_advanced) from the last applied command's; the first command after an
//    enable is taken with any counter. After a burst of losses longer than the counter's window
//    the sequence is taken up again at the second of two commands received in a row with
//    consecutive counters, neither repeating the last applied counter (as AUTOSAR E2E
//    re-synchronises); a lone replayed, stale or reordered frame is always rejected. While not
//    enabled a valid command is ignored (counted, not rejected) but remembered for the enable
//    check.
//  - Enable: applied only while disabled, with no override standing (the driver's inputs below
//    the threshold) and zero throttle asked (the last valid command since the last disable, if
//    any, had throttle 0); its counter must have advanced from the last enable or disable frame's.
//    Otherwise refused with the reason. A disable is always applied (it is safe): from enabled,
//    fault or override to disabled, clearing a latched fault.
//  - Watchdog: enabled and no applied command for watchdog_s: fault (command timeout) at once.
//  - Override: any driver input above override_threshold for override_hold_s while enabled: the
//    unit goes to override and applies the driver's inputs; once the driver lets go it is
//    disabled (the module must enable again).
//  - Released (disabled, override): the driver's inputs are applied; with nobody at the pedals
//    (every input below the threshold) the parking brake holds (throttle 0, brakes released_brake).
//  - Report: the applied command, the state, the latched fault code, the engaged gear and the
//    unit's own counter; its override bit is set in override and while the driver presses
//    something with the unit disabled (the reason an enable would be refused); report_frame() is
//    meant to be called every report_period_s.
//
// Times are the unit's clock [s], non-decreasing across calls (an earlier time throws
// std::invalid_argument). Nothing throws on bad frames: they are counted by reason.
//
// Where the rules above leave room, the unit takes the safe side:
//  - The enable and disable frames share one counter sequence; the first of them is taken with
//    any counter. A disable whose counter did not advance is still applied, but the sequence
//    stays where it was: a replayed old disable must not open the way for a replayed enable.
//  - An enable counts (applied or refused) once its counter advanced; it is refused as well while
//    already enabled (it neither restarts the watchdog nor resets the command counter).
//  - The enable starts the watchdog clock (command_age() counts from it) and safe_stop is applied
//    until the first command.
//  - The watchdog is checked on every call with a time, receive() and inject_fault() too: a frame
//    arriving after the deadline finds the unit in fault and cannot rescue it. Within one tick
//    the watchdog comes before the override; there is no override out of a fault.
//  - inject_fault() enters fault from any state, disabled included (the enable is then refused
//    until a disable); a second fault while in fault keeps the first code. kNone throws.
//  - The enable check uses the driver's inputs of the last tick(); "throttle asked" follows the
//    commands that were applied or ignored (not those rejected for their counter).
#pragma once

#include <cstdint>
#include <limits>
#include <string>

#include "vcm/core/types.hpp"
#include "vcm/drivers/dbw_codec.hpp"

namespace vcm::drivers::dbw {

enum class UnitState : uint8_t { kDisabled, kEnabled, kFault, kOverride };
/// "disabled", "enabled", "fault", "override" (vehicle.csv's dbw_state).
const char* to_string(UnitState s);

struct UnitOptions {
  double watchdog_s = 0.1;          ///< no applied command this long while enabled: fault [s]
  double override_threshold = 0.1;  ///< a driver's input above this fraction counts [-]
  double override_hold_s = 0.1;     ///< for this long: override [s]
  double released_brake = 1.0;      ///< parking brake when released and nobody drives [-]
  double report_period_s = 0.02;    ///< 50 Hz
  /// Throws std::invalid_argument naming the field.
  void validate() const;
};

/// The driver's pedals and levers, fractions in [0, 1] (values outside are clamped).
struct DriverInput {
  double throttle = 0.0;
  double brake_l = 0.0;
  double brake_r = 0.0;
};

/// What became of one received frame.
enum class FrameResult : uint8_t {
  kApplied,   ///< a command applied, an enable or disable carried out
  kIgnored,   ///< a valid command while not enabled
  kRefused,   ///< a valid enable the unit refused (fault, override, throttle asked)
  kRejected,  ///< not decodable, a stale or replayed counter, or a frame the unit never takes
};

struct UnitCounters {
  long applied = 0;
  long ignored = 0;
  long refused = 0;
  long rejected = 0;           ///< frames_rejected: the sum of the next four
  long rejected_decode = 0;    ///< foreign id, length, CRC, value out of range
  long rejected_counter = 0;   ///< counter did not advance (replay, stale, reordered)
  long rejected_foreign = 0;   ///< a report (the unit's own message) sent to the unit
  long rejected_datagram = 0;  ///< transport-level garbage (note_bad_datagram)
  long watchdog_trips = 0;
  long faults = 0;  ///< entries into fault (watchdog trips included)
  long overrides = 0;
  long enables = 0;
  long resyncs = 0;  ///< command sequences taken up again after a burst of losses
};

class Unit {
 public:
  /// Throws std::invalid_argument on bad options.
  explicit Unit(const UnitOptions& options = {});

  /// A frame received at t. `why` (when given) gets the reason of a refusal or rejection.
  FrameResult receive(const CanFrame& frame, double t, std::string* why = nullptr);
  /// A datagram that did not even hold a frame (wrong size, extended id): counted as rejected.
  void note_bad_datagram();
  /// The unit's tick at t (1 kHz in `vcm vehicle`): watchdog and override detection.
  void tick(double t, const DriverInput& driver = {});
  /// An internal fault (an actuator that does not follow): latched like the watchdog's.
  void inject_fault(FaultCode code, double t);

  /// What the actuators get now.
  DbwCommand applied() const;
  UnitState state() const { return state_; }
  FaultCode fault() const { return fault_; }
  /// The report frame for now, with the engaged gear; advances the unit's counter.
  CanFrame report_frame(Gear engaged);
  /// Time since the last applied command [s] (infinity before the first).
  double command_age(double t) const;
  const UnitCounters& counters() const { return counters_; }
  /// Events since the last call ("; "-joined: state changes with their reasons), then cleared.
  std::string take_events();
  const UnitOptions& options() const { return opt_; }

 private:
  void check_time(double t);
  void enter(UnitState s, const std::string& why);
  FrameResult reject(long* counter, const std::string& reason, std::string* why);
  FrameResult refuse(const std::string& reason, std::string* why);
  void watchdog(double t);
  void latch(FaultCode code, const std::string& why);
  FrameResult on_command(const Command& c, double t, std::string* why);
  FrameResult on_enable(const Enable& e, double t, std::string* why);
  FrameResult on_disable(const Disable& d, std::string* why);
  bool driver_active() const;

  UnitOptions opt_;
  UnitState state_ = UnitState::kDisabled;
  FaultCode fault_ = FaultCode::kNone;
  DbwCommand cmd_ = DbwCommand::safe_stop();  ///< last applied module command
  DriverInput driver_;
  double t_ = -std::numeric_limits<double>::infinity();
  double last_cmd_t_ = -std::numeric_limits<double>::infinity();
  bool have_cmd_counter_ = false;
  uint8_t cmd_counter_ = 0;
  bool have_candidate_ = false;  ///< the last command refused for its counter
  uint8_t candidate_ = 0;
  bool have_ctl_counter_ = false;
  uint8_t ctl_counter_ = 0;
  bool throttle_asked_ = false;  ///< the last valid command since the last disable had throttle
  double driver_since_ = -1.0;   ///< since when a driver input stands above the threshold
  bool driver_on_ = false;       ///< a driver input stands above the threshold (driver_since_ set)
  Gear gear_ = Gear::kNeutral;   ///< the gear asked for last
  uint8_t report_counter_ = 0;
  UnitCounters counters_;
  std::string events_;
};

}  // namespace vcm::drivers::dbw
