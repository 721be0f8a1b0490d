// The runtime loop: drivers -> estimator -> behaviour/guidance -> controller -> drivers, at the
// control rate on simulated time, with scoring against the truth and the log/summary outputs.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>

#include "vcm/app/metrics.hpp"
#include "vcm/app/recording.hpp"
#include "vcm/app/scenario.hpp"

namespace vcm::app {

struct RunOptions {
  std::string controller = "rule";        ///< pid, rule, mpc
  std::string solver = "ipopt";           ///< with controller mpc only
  std::string estimator = "slip";         ///< slip, noslip, truth (the oracle)
  std::string estimator_config;           ///< tuning YAML; empty: config/estimator/slip.yaml
  bool laser_odometry = false;            ///< laser odometry into the estimator
  std::string health_config;              ///< the health table; empty: the shipped one
  std::string map = "truth";              ///< truth | perceived (laser + stereo into the grid)
  std::optional<uint64_t> seed;           ///< overrides the scenario's seed
  std::optional<double> control_rate_hz;  ///< overrides the scenario's control_rate_hz
  double physics_dt_s = 0.001;
  std::string out_dir;  ///< empty: write no files
  /// An MCAP recording of the run (record.path empty: none), with the truth on /vcm/truth.
  RecordOptions record;
  /// Called about once per simulated second with (sim time, duration).
  std::function<void(double, double)> progress;

  /// Throws ConfigError naming the option and the valid values; NotBuiltError for a value that
  /// the interface knows but this build does not have yet.
  void validate() const;
};

/// The default controller and estimator of this build (the best that is built).
RunOptions default_run_options();

/// Runs one mission. Throws ConfigError / NotBuiltError on bad options (before simulating), and
/// std::runtime_error when the output folder cannot be written.
Summary run_mission(const Scenario& scenario, const RunOptions& options);

}  // namespace vcm::app
