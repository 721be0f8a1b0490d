// Planner benchmarks with ompl::tools::Benchmark, behind core types (OMPL stays in planning/).
// Each problem is one OMPL experiment; its results go to `<log_dir>/<experiment>_<line>.log` in
// OMPL's benchmark log format (readable by ompl_benchmark_statistics.py). Each run also records
// the vcm properties `vcm_valid BOOLEAN` (the path passes GridCollisionChecker::path_free),
// `vcm_length REAL` [m], `vcm_time_ms REAL` (wall time of the run), `vcm_from_grid BOOLEAN` (the
// grid path won), `vcm_ompl_solved BOOLEAN` (the named OMPL planner found a valid exact path of
// its own, returned or not) and `vcm_ompl_length REAL` [m].
#pragma once

#include <string>
#include <vector>

#include "vcm/core/types.hpp"
#include "vcm/planning/collision.hpp"
#include "vcm/planning/planner.hpp"

namespace vcm::planning {

struct BenchmarkProblem {
  Vec2 start = Vec2::Zero();  ///< [m], map frame
  Vec2 goal = Vec2::Zero();
  double optimal_length = 0.0;  ///< reference length [m] (MovingAI: 8-connected optimum)
  int id = 0;                   ///< e.g. the .scen line
};

struct BenchmarkRun {
  std::string planner;
  int problem_id = 0;
  bool solved = false;   ///< exact solution within the budget
  bool valid = false;    ///< the returned path passed path_free
  std::string source;    ///< "ompl" or "grid"
  double time_ms = 0.0;  ///< wall time of the run, measured around solve()
  double length_m = 0.0;
  double optimal_length = 0.0;
  Path path;  ///< the returned path (empty when not solved)
  /// The named OMPL planner's own exact solution (after simplification), whether or not it was
  /// the one returned: found within its share of the budget, passed path_free, its length, path.
  bool ompl_solved = false;
  bool ompl_valid = false;
  double ompl_length_m = 0.0;
  Path ompl_path;
};

struct OmplBenchmarkOptions {
  std::vector<std::string> planners = {"rrtconnect"};  ///< OMPL planner names (not "astar")
  PlannerOptions base;  ///< budget, guidance, ...; `planner` is overwritten per run
  int runs = 1;         ///< runs per planner and problem
  std::string log_dir;  ///< folder for the .log files (created); empty: no files
  std::string experiment = "vcm";

  /// Throws std::invalid_argument naming the bad field.
  void validate() const;
};

/// Runs every planner on every problem (start and goal yaw 0) and returns one record per run.
std::vector<BenchmarkRun> run_ompl_benchmark(const GridCollisionChecker& checker,
                                             const std::vector<BenchmarkProblem>& problems,
                                             const OmplBenchmarkOptions& options);

}  // namespace vcm::planning
