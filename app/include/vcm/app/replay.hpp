// `vcm replay FILE.mcap`: a recording's device messages (vcm/drivers/replay.hpp) fed again, step
// by step at the recorded times and as fast as the machine goes, to the vehicle-side runtime
// (Autonomy: the estimator, the behaviours and the controllers). Open loop: the recorded
// commands drove the vehicle; the controllers' outputs are only compared with them. With the
// recording's estimator and tuning it reproduces the recorded estimate bit for bit (laser
// odometry aside: scans are not recorded). The behaviours see no obstacle map.
#pragma once

#include <optional>
#include <string>

namespace vcm::app {

struct ReplayOptions {
  std::string file;                             ///< the MCAP recording
  std::optional<std::string> estimator;         ///< slip | noslip; unset: the recording's
  std::optional<std::string> controller;        ///< unset: the recording's
  std::optional<std::string> solver;            ///< unset: the recording's
  std::optional<std::string> estimator_config;  ///< unset: the recording's (empty: default)
  std::string out_dir = "vcm-out";              ///< log.csv and summary.json
  /// Throws ConfigError naming the option.
  void validate() const;
};

struct ReplaySummary {
  std::string file, source, scenario, estimator, controller, recorded_estimator;
  long steps = 0;
  long estimate_mismatches = 0;  ///< steps whose estimate differs from the recorded one
  std::optional<double> first_mismatch_t;
  bool truth = false;  ///< the recording has the simulator's truth
  std::optional<double> est_position_rms_m, est_heading_rms_deg, est_slip_rms;
  /// The recorded estimate scored the same way (truth recordings only).
  std::optional<double> recorded_est_position_rms_m, recorded_est_heading_rms_deg,
      recorded_est_slip_rms;
  /// The replayed controller's command against the recorded one, over the steps both drove.
  std::optional<double> throttle_diff_rms, brake_l_diff_rms, brake_r_diff_rms;
  long gear_differs = 0;
  double sim_time_s = 0.0;
  double wall_time_s = 0.0;
};
std::string replay_summary_to_json(const ReplaySummary& s);

/// Throws ConfigError naming the file (and offset) for a bad recording or bad options,
/// std::runtime_error when the outputs cannot be written.
ReplaySummary run_replay(const ReplayOptions& options);

}  // namespace vcm::app
