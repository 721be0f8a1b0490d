// What the operator station and the vehicle-side runtime say to each other (docs/OCU.md), in
// plain structs: the runtime hands snapshots over, the server hands the operator's requests back.
// Units SI, world frame ENU, yaw in rad; times on the module's clock [s] unless named *_unix.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "vcm/core/mission.hpp"
#include "vcm/core/sensor_messages.hpp"
#include "vcm/core/types.hpp"

namespace vcm::ocu {

/// The operator link as the server sees it (and, when simulated, the radio's conditions).
struct LinkState {
  double rtt_ms = std::numeric_limits<double>::quiet_NaN();  ///< the last ping's round trip
  double heard_age_s =
      std::numeric_limits<double>::infinity();  ///< since the operator's last frame
  bool simulated = false;  ///< a simulated radio sits between the vehicle and the station
  double distance_m = std::numeric_limits<double>::quiet_NaN();  ///< vehicle to station (simulated)
  bool data = true;                                              ///< data passes
  bool video = true;                                             ///< video passes
  double loss = 0.0;        ///< fraction of unreliable messages lost
  double latency_ms = 0.0;  ///< one way
};

/// The vehicle's state for /vcm/state (vcm.State), one per control step.
struct StateSnapshot {
  double t = 0.0;
  std::string mode;       ///< MANUAL | TELEOP | AUTO | HOLD | ESTOP
  std::string reason;     ///< why it does not drive ("" when it does)
  std::string dbw_state;  ///< enabled | disabled | fault | override | no_report
  double x = 0.0, y = 0.0, yaw = 0.0;
  double speed_mps = 0.0, yaw_rate = 0.0, slip_l = 0.0, slip_r = 0.0;
  bool est_valid = false;
  double speed_limit_mps = 0.0;  ///< the mode's limit, derated (0 where the mode does not drive)
  /// The health monitor: "ok", "derating", "stale" or "stop"; what it says; its factors; the
  /// newest temperatures [deg C] by HealthSensor (NaN: none).
  std::string health = "ok";
  std::string health_reason;
  double speed_factor = 1.0, throttle_ceiling = 1.0;
  static_assert(kHealthSensorCount == 6, "temps_c's initialiser lists every sensor");
  std::array<double, kHealthSensorCount> temps_c{NAN, NAN, NAN, NAN, NAN, NAN};
  std::string gnss_fix = "none";
  double gnss_age_s = std::numeric_limits<double>::infinity();
  DbwCommand command;  ///< what was sent
  std::string behavior;
  std::string mission_state;
  bool estop_latched = false;
  double teleop_age_s = std::numeric_limits<double>::infinity();  ///< the operator's last teleop
  std::string event;  ///< this step's events, "; "-joined
};

/// For /vcm/path (vcm.Paths). The breadcrumb trail is the server's, from the states.
struct PathsSnapshot {
  double t = 0.0;
  std::vector<Vec2> planned;  ///< the path being tracked
  std::vector<Vec2> mission;  ///< the mission's waypoints
};

/// One switched load for /vcm/payload.
struct PayloadLoad {
  std::string name;
  bool on = false;
  double current_a = 0.0;  ///< [A]
  double limit_a = 0.0;    ///< the trip level [A]
  bool fault = false;      ///< over-current, latched
  double fault_current_a = 0.0;
};

/// The payloads for /vcm/payload (vcm.Payload); angles [rad], pan positive to the left, tilt up.
struct PayloadSnapshot {
  double t = 0.0;
  bool pan_tilt = false;  ///< a head reports
  double pan = 0.0, tilt = 0.0;
  double cmd_pan = 0.0, cmd_tilt = 0.0, cmd_rate = 0.0;  ///< the last command taken [rad, rad/s]
  bool moving = false;
  std::vector<PayloadLoad> loads;
};

/// /vcm/teleop: fractions of the mode's speed limit and of the top yaw rate (left positive).
struct Teleop {
  double drive = 0.0;
  double turn = 0.0;
  double t = -std::numeric_limits<double>::infinity();  ///< when it was received [s]
  uint32_t client = 0;                                  ///< who sent it (0: nobody yet)
};

/// A /vcm/command the server has checked for form and sender; the runtime decides the rest
/// and answers with Server::reply().
struct OperatorRequest {
  enum class Kind { kMode, kEstop, kClearEstop, kMission, kPanTilt, kLoad, kResetFault };
  Kind kind = Kind::kMode;
  uint32_t client = 0;
  std::string mode;  ///< kMode: MANUAL | TELEOP | AUTO | HOLD
  Mission mission;   ///< kMission: parsed and checked on the server's thread
  /// kPanTilt (/vcm/payload_command): where the head is to go [rad] and how fast [rad/s].
  double pan = 0.0, tilt = 0.0, rate = 0.0;
  std::string load;  ///< kLoad, kResetFault: the load's name
  bool on = false;   ///< kLoad
  double t = 0.0;    ///< when it was received [s]
};

/// The operator as the server sees it.
struct OperatorLink {
  uint32_t operator_client = 0;  ///< who holds control (0: nobody)
  bool ever = false;             ///< somebody has held control since the start
  double heard_t = -std::numeric_limits<double>::infinity();  ///< the operator's last frame [s]
  LinkState state;
};

/// Status levels of the Foxglove protocol.
enum class Level { kInfo = 0, kWarning = 1, kError = 2 };

}  // namespace vcm::ocu
