// Scoring of a run against the truth, and the summary.json record (DESIGN.md section 3).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace vcm::app {

/// Root-mean-square accumulator.
class Rms {
 public:
  void add(double v) {
    sum2_ += v * v;
    ++n_;
  }
  size_t count() const { return n_; }
  /// Empty when nothing was added.
  std::optional<double> value() const;

 private:
  double sum2_ = 0.0;
  size_t n_ = 0;
};

/// How a controller keeps guidance's speed setpoint: over the steps whose setpoint is at least
/// kMinSetpointMps in magnitude, the mean of v / setpoint (1: on the setpoint; also backwards,
/// both negative) and the share of steps more than kOverFraction above it. The setpoint and v
/// are of the same step, so a vehicle slowing after a step down of the setpoint counts as above
/// it until it has slowed.
class SpeedTracking {
 public:
  static constexpr double kMinSetpointMps = 0.5;
  static constexpr double kOverFraction = 0.1;
  /// setpoint and v [m/s], signed (forward positive). Non-finite values are skipped.
  void add(double setpoint_mps, double v_mps);
  size_t count() const { return n_; }
  /// Empty when no step counted.
  std::optional<double> ratio_mean() const;
  std::optional<double> overspeed_share() const;

 private:
  double ratio_sum_ = 0.0;
  size_t over_ = 0;
  size_t n_ = 0;
};

/// The p-th percentile (0..100) by linear interpolation between order statistics; empty input
/// gives an empty result.
std::optional<double> percentile(std::vector<double> values, double p);

/// The keys of summary.json. std::nullopt is written as null ("does not apply").
struct Summary {
  std::string scenario;
  std::string controller;
  std::optional<std::string> solver;  ///< only with --controller mpc
  std::string estimator;
  uint64_t seed = 0;
  bool completed = false;
  std::string reason;
  double sim_time_s = 0.0;
  double distance_m = 0.0;
  int waypoints_reached = 0;
  int waypoints_total = 0;
  std::optional<double> cross_track_rms_m;
  std::optional<double> cross_track_max_m;
  std::optional<double> heading_rms_deg;
  std::optional<double> speed_rms_mps;
  int collisions = 0;
  std::optional<double> min_clearance_m;
  std::optional<double> est_position_rms_m;
  std::optional<double> est_heading_rms_deg;
  std::optional<double> est_slip_rms;
  std::optional<double> ctrl_ms_p50;
  std::optional<double> ctrl_ms_p99;
  std::optional<double> ctrl_ms_max;
  int fallbacks = 0;
  int exceptions = 0;
  double wall_time_s = 0.0;
  // --map perceived only (null with --map truth), after the contract's keys.
  std::optional<double> perception_precision;  ///< mean over the snapshots of the run
  std::optional<double> perception_recall;     ///< likewise
  std::optional<double> perception_ms_p50;     ///< one frame pair (laser + stereo) into the grid
  std::optional<double> perception_ms_p99;
  /// The supervisor's safe stops: entries into HOLD while driving.
  int holds = 0;
  /// --laser-odometry only (null without): scan pairs registered, degenerate (flat or
  /// featureless ground), failed.
  std::optional<long> laser_odometry_ok;
  std::optional<long> laser_odometry_degenerate;
  std::optional<long> laser_odometry_failed;
  /// --controller auto only (null otherwise): the selector's switches, and the share of the
  /// time driven in which an MPC candidate drove.
  std::optional<int> switches;
  std::optional<double> auto_mpc_share;
  /// The health monitor (DESIGN.md section 6; null where none runs): time derated [s] and stops
  /// for a temperature past its limit.
  std::optional<double> derating_s;
  std::optional<int> health_stops;
  /// SpeedTracking over the scored steps in which the vehicle is driven (AUTO, TELEOP; null
  /// without a setpoint of 0.5 m/s or more): the mean of the true forward speed over the
  /// setpoint, and the share of steps 10 % above it.
  std::optional<double> speed_ratio_mean;
  std::optional<double> overspeed_share;
};

/// Keys whose values are timings (they differ between otherwise identical runs).
const std::vector<std::string>& summary_timing_keys();

/// summary.json text (one object, keys in the contract's order, 2-space indent, newline).
std::string summary_to_json(const Summary& s);

/// A short human-readable table of the summary, for stdout.
std::string summary_table(const Summary& s);

}  // namespace vcm::app
