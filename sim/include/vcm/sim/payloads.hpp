// The simulated payloads (scenario key `payloads:`): a pan-tilt head that carries the operator's
// video camera, and switched loads with a current sense and an over-current trip.
//
// Head: each axis moves toward its target at the commanded rate (capped by max_rate_dps), and
// within rate x time_constant_s of it as a first-order lag (so it arrives without a step in
// speed); a command outside the travel is refused by command_pan_tilt, never clamped. Pan
// positive to the left, tilt positive up [rad].
// Loads: on, the current is current_a (or a fault window's current_a) plus Gaussian noise of
// noise_a; above limit_a for trip_s the switch opens and latches (an event says so); off reads 0.
// The latch clears on reset_fault() or command_load(off). Deterministic for a seed.
// Throws std::invalid_argument on bad parameters (naming the field).
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "vcm/sim/random.hpp"

namespace vcm::sim {

struct PanTiltParams {
  bool fitted = true;
  double pan_min_deg = -170.0, pan_max_deg = 170.0;
  double tilt_min_deg = -30.0, tilt_max_deg = 60.0;
  double max_rate_dps = 60.0;            ///< each axis [deg/s]
  double time_constant_s = 0.05;         ///< the first-order approach's, near the target
  double pan_deg = 0.0, tilt_deg = 0.0;  ///< where it starts
  void validate() const;
};

/// Between t0 and t1 [s] a switched-on load draws current_a [A] (a short, a stalled motor).
struct LoadFaultWindow {
  double t0 = 0.0, t1 = 0.0;
  double current_a = 0.0;
};

struct LoadParams {
  std::string name;        ///< [a-z0-9_], 1..20 characters (it goes on the wire)
  double current_a = 1.0;  ///< nominal draw when on [A]
  double limit_a = 5.0;    ///< trip level [A]
  double noise_a = 0.02;   ///< 1-sigma of the current sense [A]
  double trip_s = 0.02;    ///< over the limit this long: trips
  bool on = false;         ///< switched on at the start
  std::vector<LoadFaultWindow> faults;
  void validate() const;
};

struct PayloadsParams {
  PanTiltParams pan_tilt;
  std::vector<LoadParams> loads;  ///< at most 8 (the wire's channels); names unique
  void validate() const;
};

class PayloadsModel {
 public:
  struct Head {
    double pan = 0.0, tilt = 0.0;                ///< [rad]
    double target_pan = 0.0, target_tilt = 0.0;  ///< [rad]
    double rate = 0.0;                           ///< commanded slew rate [rad/s]
    bool moving = false;
  };
  struct Load {
    bool on = false;
    double current_a = 0.0;
    bool fault = false;
    double fault_current_a = 0.0;
    double over_since = -1.0;  ///< when the current went over the limit (-1: it is not)
  };

  PayloadsModel(const PayloadsParams& p, Rng rng);
  /// Advances to time t [s] (the first call sets the clock).
  void update(double t);
  /// False with *why (nothing changed) outside the travel, at a rate outside (0, max], or when
  /// no head is fitted.
  bool command_pan_tilt(double pan_rad, double tilt_rad, double rate_rad_s, std::string* why);
  /// False with *why for an index out of range, or "on" while the fault is latched.
  bool command_load(size_t i, bool on, std::string* why);
  bool reset_fault(size_t i, std::string* why);
  std::optional<size_t> find(const std::string& name) const;

  const Head& head() const { return head_; }
  const std::vector<Load>& loads() const { return loads_; }
  const PayloadsParams& params() const { return p_; }
  /// Trips and clears since the last call.
  std::vector<std::string> take_events();

 private:
  PayloadsParams p_;
  Rng rng_;
  Head head_;
  std::vector<Load> loads_;
  double t_ = 0.0;
  bool started_ = false;
  std::vector<std::string> events_;
};

}  // namespace vcm::sim
