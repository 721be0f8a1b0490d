// The Controller interface: state estimate and guidance setpoints in, drive-by-wire command out.
// Every controller (pid, rule, mpc) implements it and runs against the same estimator and drivers.
#pragma once

#include <memory>
#include <string>
#include <utility>

#include "vcm/core/grid_map.hpp"
#include "vcm/core/types.hpp"

namespace vcm::control {

/// Setpoints from guidance. Speeds are signed along body x (negative: reverse).
struct Setpoints {
  double speed_mps = 0.0;  ///< desired body forward speed
  double heading = 0.0;    ///< desired yaw [rad], world ENU
  double curvature = 0.0;  ///< path curvature at the reference [1/m], CCW positive
};

struct ControlInput {
  double t = 0.0;      ///< [s]
  double dt = 0.05;    ///< control period [s]
  VehicleState state;  ///< the estimate (state.valid false: estimate lost)
  Setpoints setpoints;
  Gear engaged_gear = Gear::kNeutral;  ///< from the drive-by-wire feedback
  const Path* path = nullptr;          ///< reference path (may be null)
  const GridMap* map = nullptr;        ///< obstacle map with distance field (may be null)
};

enum class ControlStatus {
  kOk,
  kStopped,    ///< setpoint very small: full brake, controller reset
  kSafeStop,   ///< bad input (NaN, invalid estimate): safe command
  kException,  ///< the design's EXCEPTION (e.g. orientation error much too large)
  kFallback    ///< a fallback law produced the command
};
const char* to_string(ControlStatus s);

struct ControlOutput {
  DbwCommand command = DbwCommand::safe_stop();
  ControlStatus status = ControlStatus::kOk;
  std::string reason;  ///< why, when status is not kOk

  /// The safe command (idle throttle, full brakes, `gear`) with a status and its reason.
  static ControlOutput safe(Gear gear, ControlStatus status, std::string reason) {
    ControlOutput out;
    out.command = DbwCommand::safe_stop(gear);
    out.status = status;
    out.reason = std::move(reason);
    return out;
  }
};

class Controller {
 public:
  virtual ~Controller() = default;
  virtual std::string name() const = 0;
  /// One control step. Never throws on bad input data: returns a safe command with a status.
  virtual ControlOutput update(const ControlInput& in) = 0;
  /// Clears integrators and memories.
  virtual void reset() = 0;
};

}  // namespace vcm::control
