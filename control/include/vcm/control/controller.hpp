// The Controller interface: state estimate and guidance setpoints in, drive-by-wire command out.
// Every controller (pid, rule, mpc) implements it and runs against the same estimator and drivers.
//
// Controller::update() is the one public entry: it checks the input once (finite values, a valid
// estimate that is neither stale nor from the future, a sane control period and setpoints,
// whatever the backend itself needs), times the step, and only then calls the backend's
// do_update(); a command the backend returns out of range becomes the safe command.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <utility>

#include "vcm/core/grid_map.hpp"
#include "vcm/core/mission.hpp"
#include "vcm/core/path_tracker.hpp"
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
  /// Changes exactly when *path is replaced (a new plan), so a controller rebuilds what it
  /// derived from the path only then.
  uint64_t path_revision = 0;
  /// The estimate's projection onto *path this step (null without a path).
  const PathProgress* progress = nullptr;
  const GridMap* map = nullptr;  ///< obstacle map with distance field (may be null)
  /// The behaviour in force (empty where no mission drives: tele-operation, tests).
  std::optional<Behavior> behavior;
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
  std::string reason;    ///< why, when status is not kOk
  double time_ms = 0.0;  ///< wall time of the step, measured by Controller::update()
  /// A note for the log that is not a status (a switch of the controller selector); usually
  /// empty.
  std::string event;

  /// The safe command (idle throttle, full brakes, `gear`) with a status and its reason.
  static ControlOutput safe(Gear gear, ControlStatus status, std::string reason) {
    ControlOutput out;
    out.command = DbwCommand::safe_stop(gear);
    out.status = status;
    out.reason = std::move(reason);
    return out;
  }
};

/// What Controller::update() accepts before the backend runs.
struct InputLimits {
  double max_state_age_s = 0.5;  ///< older estimates are stale; newer by as much: from the future
  double max_speed_setpoint_mps = 55.6;  ///< |speed setpoint| beyond it is out of range
  /// Throws std::invalid_argument naming the bad field.
  void validate() const;
};

class Controller {
 public:
  virtual ~Controller() = default;
  virtual std::string name() const = 0;

  /// One control step. Never throws on bad input data: returns the safe command (idle, full
  /// brakes, the engaged gear) with kSafeStop and the reason, and clears the backend's memory of
  /// the last command (on_bad_input()).
  ControlOutput update(const ControlInput& in);

  /// Clears integrators and memories.
  virtual void reset() = 0;
  /// Before driving again after a stop that did not go through update() (the supervisor's
  /// hold): clears what belongs to the last command (integrators, applied input, warm start).
  /// May keep what was learnt of the terrain. Default: reset().
  virtual void restart() { reset(); }
  /// Bumpless transfer: this controller takes over from another whose last command was
  /// `applied`, on the input of the step it first drives. It presets what it can from that
  /// command (integrators, the last applied input) after restart(), so that its first command
  /// continues the applied one. An input that check_input() refuses, or an invalid `applied`,
  /// only restarts it. Never throws.
  void take_over(const ControlInput& in, const DbwCommand& applied);
  /// Why the controller refuses to drive until reset() (a latched EXCEPTION), if it does.
  virtual std::optional<std::string> fault() const { return std::nullopt; }

  const InputLimits& input_limits() const { return limits_; }
  /// The checks of update(): empty when `in` is usable, else the reason.
  std::optional<std::string> check_input(const ControlInput& in) const;

 protected:
  /// Throws std::invalid_argument on bad limits.
  explicit Controller(const InputLimits& limits = {});
  /// The backend's step, on an input that passed check_input().
  virtual ControlOutput do_update(const ControlInput& in) = 0;
  /// What the backend itself needs (its calibration tables): empty when ready, else the reason.
  virtual std::optional<std::string> do_check() const { return std::nullopt; }
  /// take_over() on a usable input and a valid command. Default: restart().
  virtual void do_take_over(const ControlInput& in, const DbwCommand& applied) {
    (void)in;
    (void)applied;
    restart();
  }
  /// Called when update() refuses an input. Default: reset().
  virtual void on_bad_input() { reset(); }

 private:
  InputLimits limits_;
};

}  // namespace vcm::control
