// Mission payloads: a pan-tilt head (a camera or sensor head; the operator's video camera sits on
// it) and switched loads (a mast, a light, a generic load), as the runtime and the operator station
// see them. Backends: `sim` (vcm/drivers/sim_payloads.hpp, the simulator's head and loads) and
// `wire` (vcm/drivers/payload_wire.hpp, the frames 0x080-0x08F of config/dbw/vcm_dbw.dbc).
//
// Angles: pan about the vehicle's z axis (up), positive to the left (counter-clockwise, REP-103),
// 0 straight ahead; tilt positive up, 0 level. Units SI inside (rad, rad/s, A); degrees only in the
// operator's messages. A command outside the head's limits or to a load that does not exist is
// refused with a status (nothing changes); nothing here throws but validate().
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace vcm::drivers {

/// The pan-tilt head's travel and speed.
struct PanTiltLimits {
  double pan_min_rad = -2.9670597283903604;    ///< -170 deg
  double pan_max_rad = 2.9670597283903604;     ///< +170 deg
  double tilt_min_rad = -0.5235987755982988;   ///< -30 deg
  double tilt_max_rad = 1.0471975511965976;    ///< +60 deg
  double max_rate_rad_s = 1.0471975511965976;  ///< 60 deg/s, each axis
  /// Throws std::invalid_argument naming the field.
  void validate() const;
};

/// Where the head is to go and how fast each axis may slew (the commanded rate; the head's own
/// max_rate_rad_s caps it).
struct PanTiltCommand {
  double pan_rad = 0.0;
  double tilt_rad = 0.0;
  double rate_rad_s = 0.5235987755982988;  ///< 30 deg/s; in (0, max_rate_rad_s]
};

/// The head as it reports.
struct PanTiltState {
  double t = 0.0;                        ///< when it was reported, on the reader's clock [s]
  bool available = false;                ///< a head is fitted and reporting
  double pan_rad = 0.0, tilt_rad = 0.0;  ///< where it is
  PanTiltCommand command;                ///< the last command taken
  bool moving = false;                   ///< not yet at the command
};

/// One switched load (a relay or solid-state switch with a current sense).
struct LoadState {
  std::string name;
  bool on = false;               ///< switched on now
  double current_a = 0.0;        ///< measured current [A]
  double limit_a = 0.0;          ///< over-current trip level [A]
  bool fault = false;            ///< over-current tripped: switched off, latched until reset or off
  double fault_current_a = 0.0;  ///< the current that tripped it [A] (0 when no fault)
};

struct PayloadState {
  double t = 0.0;  ///< [s], the reader's clock
  PanTiltState pan_tilt;
  std::vector<LoadState> loads;  ///< in channel order
};

enum class PayloadStatus { kOk, kOutOfRange, kUnknownLoad, kFaulted, kNotAvailable };
const char* to_string(PayloadStatus s);

/// What became of a command: kOk, or why nothing was changed.
struct PayloadResult {
  PayloadStatus status = PayloadStatus::kOk;
  std::string message;  ///< empty when kOk
  bool ok() const { return status == PayloadStatus::kOk; }
};

/// kOk, or kOutOfRange naming the field and the valid range (angles and rates finite, within the
/// limits; rate in (0, max_rate_rad_s]).
PayloadResult check_limits(const PanTiltCommand& c, const PanTiltLimits& limits);

/// The payloads. command_*() act at once (or queue the frame), state() is the newest report.
/// Semantics every backend keeps (test/drivers/test_payload_conformance.cpp):
///  - a pan-tilt command outside the limits is refused (kOutOfRange), the head keeps its course;
///  - a load that over-currents is switched off by the switch itself and reports fault with the
///    current that tripped it; "on" is then refused (kFaulted) until reset_fault() or an "off"
///    clears the latch; the load stays off until switched on again.
class Payloads {
 public:
  virtual ~Payloads() = default;
  virtual PayloadResult command_pan_tilt(const PanTiltCommand& c) = 0;
  /// By name; kUnknownLoad for a name that is not one of state().loads.
  virtual PayloadResult command_load(const std::string& name, bool on) = 0;
  virtual PayloadResult reset_fault(const std::string& name) = 0;
  virtual PayloadState state() const = 0;
  virtual const PanTiltLimits& limits() const = 0;
  /// Over-current trips and clears since the last call ("mast_light: over-current 7.9 A (limit
  /// 5.0 A): switched off, latched"), appended to *out.
  virtual void take_events(std::vector<std::string>* out) = 0;
};

}  // namespace vcm::drivers
