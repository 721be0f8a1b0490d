// A/B field trials (`vcm trial`): scenarios x controllers x seeds, each run as its own `vcm sim`
// process (so that a crash or a solver that is not thread-safe stays inside one run), several
// at a time, resumable, shardable. Outputs in DIR:
//   runs/<scenario>/<controller>/seed-<N>/{log.csv, summary.json}   one folder per run
//   results.csv      one row per run: every summary.json key, then run_dir
//   stats.json       paired comparisons of every controller against the first one
//   scenarios/<name>.json   the scenario's geometry, for the report's trajectory plots
//   report.html      self-contained report (scripts/trial_report.py, matplotlib)
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace vcm::app {

struct TrialOptions {
  std::vector<std::string> scenarios;    ///< scenario files
  std::vector<std::string> controllers;  ///< pid, rule, mpc (every solver), mpc:ipopt, ...
  uint64_t seed_first = 1;
  uint64_t seed_last = 1;
  int jobs = 0;  ///< parallel runs; 0: the number of cores
  std::string out_dir;
  int shard_index = 1;  ///< this shard, 1..shard_count
  int shard_count = 1;
  /// The obstacle map of every run: truth (default: an A/B trial compares controllers, and the
  /// perceived map costs about half real time per run) or perceived.
  std::string map = "truth";
  std::string vcm_binary;  ///< the program that runs one mission; empty: this executable
  bool progress = false;   ///< progress on stderr
  bool report = true;      ///< write report.html
  /// Google Benchmark JSON files (e.g. bench_mpc --benchmark_format=json) copied into DIR/bench/
  /// and shown in the report.
  std::vector<std::string> bench_json;
  /// Throws ConfigError naming the bad option.
  void validate() const;
};

/// One run of the trial.
struct RunSpec {
  std::string scenario_file;
  std::string scenario;    ///< the scenario's name
  std::string controller;  ///< pid, rule, mpc
  std::optional<std::string> solver;
  std::string label;  ///< controller or controller:solver
  uint64_t seed = 1;
  std::string dir;  ///< relative to the trial folder
};

/// "1-3" or "7" -> first and last seed. Throws ConfigError.
void parse_seed_range(const std::string& text, uint64_t* first, uint64_t* last);
/// "2/4" -> index 2 of 4. Throws ConfigError.
void parse_shard(const std::string& text, int* index, int* count);
/// Controller labels after expansion: "mpc" becomes one label per built solver. Throws
/// ConfigError on an unknown name, NotBuiltError on one this build lacks.
std::vector<std::string> expand_controllers(const std::vector<std::string>& names);

/// Every run of the trial in a fixed order (scenario, controller, seed), before sharding.
/// Loads every scenario (ConfigError on a bad file or two scenarios with one name).
std::vector<RunSpec> plan_runs(const TrialOptions& options);
/// The runs of this shard: run k (0-based, in plan order) belongs to shard (k mod N) + 1.
std::vector<RunSpec> shard_runs(const std::vector<RunSpec>& all, int index, int count);

struct TrialSummary {
  int total = 0;    ///< runs of this shard
  int resumed = 0;  ///< already in the folder, not run again
  int ran = 0;
  int failed = 0;  ///< the run's process failed (no summary.json)
  double wall_time_s = 0.0;
  std::string report;  ///< path of report.html, or why it was not written
};

/// Runs the trial (the missing runs of this shard), then writes results.csv, stats.json and the
/// report. Throws ConfigError / NotBuiltError on bad options, std::runtime_error on I/O errors.
TrialSummary run_trial(const TrialOptions& options);

/// Writes results.csv and stats.json for the runs found in `dir`: the runs listed in its
/// trial.json (written by run_trial and merge_trials), in plan order. A run without a
/// summary.json is a failed run (its error.txt gives the reason). The first controller of
/// trial.json is the baseline of the paired comparisons.
void write_results(const std::string& dir);

/// Merges the run folders of several trial folders (shards) into `out` and writes its results
/// and report. Throws std::runtime_error when two folders hold the same run with different
/// summaries.
TrialSummary merge_trials(const std::vector<std::string>& dirs, const std::string& out,
                          bool report = true);

/// Writes report.html with scripts/trial_report.py; returns its path or why it was not written.
std::string write_report(const std::string& dir);

}  // namespace vcm::app
