// Planner benchmarks on the MovingAI maps (../shared/data/movingai) with ompl::tools::Benchmark.
// Point robot (radius 0), 1 cell = 1 m, start and goal at cell centres, budget 1 s per run.
//
//   build/bench/bench_planning --benchmark_format=json          # default: a subset
//
// Environment:
//   VCM_DATA_DIR            data folder (default: <source>/../shared/data)
//   VCM_PLANNING_LOG_DIR    write OMPL .log files (one per problem) and table.md there
//   VCM_PLANNING_PROBLEMS   problems per map, spread evenly over the .scen file (default 20);
//                           "all" runs every line (the full run: hours)
//   VCM_PLANNING_STRIDE     k > 0: every k-th .scen line instead (lines k/2, k/2 + k, ...);
//                           overrides VCM_PLANNING_PROBLEMS
//   VCM_PLANNING_PLANNERS   comma list (default rrtconnect,rrtstar,informedrrtstar,bitstar,prmstar)
//   VCM_PLANNING_MAPS       comma list of map base names (default: all six)
//   VCM_PLANNING_TIME       budget per run [s] (default 1)
//   VCM_PLANNING_GUIDANCE   grid (default: guided sampling + the grid path as a candidate),
//                           sampler (guided sampling only: every returned path is OMPL's own),
//                           none (plain OMPL sampling)
//   VCM_PLANNING_RANGE      OMPL extension range [m] (default 0: the library's default)
// Each (map, planner) is one Google Benchmark with counters success (exact and valid),
// ompl_own (the named planner's own path was found and valid, returned or not), from_grid
// (share where the grid guide path won), t_med_ms, t_max_ms, len_med, len_max (length / .scen
// optimum over solved problems). Every returned path and every OMPL-own path is checked by the
// planner's checker AND by an independent checker (independent_path_check.hpp: an exact walk of
// all blocked cells near each segment); "invalid" counts paths that either rejects. The table is
// printed on stderr at the end.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "independent_path_check.hpp"
#include "vcm/planning/collision.hpp"
#include "vcm/planning/map_io.hpp"
#include "vcm/planning/ompl_benchmark.hpp"

namespace {

namespace fs = std::filesystem;
namespace vp = vcm::planning;

std::string env(const char* name, const std::string& fallback) {
  const char* v = std::getenv(name);
  return v && *v ? std::string(v) : fallback;
}

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string t;
  while (std::getline(ss, t, ',')) {
    if (!t.empty()) out.push_back(t);
  }
  return out;
}

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double pos = q * (v.size() - 1);
  const size_t i = static_cast<size_t>(pos);
  const double f = pos - i;
  return i + 1 < v.size() ? v[i] * (1 - f) + v[i + 1] * f : v[i];
}

struct Row {
  std::string map, planner, guidance;
  int n = 0, solved = 0, from_grid = 0, ompl_own = 0, invalid = 0;
  double t_med = 0, t_p99 = 0, t_max = 0, len_med = 0, len_max = 0, len_min = 0;
  double own_len_med = 0, own_len_max = 0;
};
std::vector<Row> g_rows;

void run_case(benchmark::State& state, const std::string& map_name, const std::string& planner) {
  const std::string data = env("VCM_DATA_DIR", std::string(VCM_SOURCE_DIR) + "/../shared/data");
  const fs::path dir = fs::path(data) / "movingai";
  const fs::path map_file = dir / (map_name + ".map");
  if (!fs::exists(map_file)) {
    state.SkipWithError(("no MovingAI data at " + dir.string()).c_str());
    return;
  }
  const vcm::GridMap map = vp::load_movingai_map(map_file.string());
  const std::vector<vp::ScenProblem> scen =
      vp::load_movingai_scen((dir / (map_name + ".map.scen")).string());
  const std::string per_map = env("VCM_PLANNING_PROBLEMS", "20");
  const size_t stride = std::stoul(env("VCM_PLANNING_STRIDE", "0"));
  std::vector<vp::BenchmarkProblem> problems;
  auto add = [&](size_t i) {
    const vp::ScenProblem& s = scen[std::min(i, scen.size() - 1)];
    problems.push_back({s.start(), s.goal(), s.optimal_length, s.line});
  };
  if (stride > 0) {
    for (size_t i = stride / 2; i < scen.size(); i += stride) add(i);
  } else {
    const size_t want = per_map == "all" ? scen.size() : std::stoul(per_map);
    for (size_t k = 0; k < want && k < scen.size(); ++k) {
      // Evenly spread over the file (which is ordered by bucket = length / 4).
      add(want >= scen.size() ? k : (k * scen.size() + scen.size() / 2) / want);
    }
  }
  const vp::GridCollisionChecker checker(map, {});
  vp::OmplBenchmarkOptions opt;
  opt.planners = {planner};
  opt.base.time_limit_s = std::stod(env("VCM_PLANNING_TIME", "1"));
  const std::string guidance = env("VCM_PLANNING_GUIDANCE", "grid");
  if (guidance != "grid" && guidance != "sampler" && guidance != "none") {
    state.SkipWithError("VCM_PLANNING_GUIDANCE must be grid, sampler or none");
    return;
  }
  opt.base.guidance = guidance == "none" ? vp::Guidance::kNone : vp::Guidance::kGrid;
  opt.base.guide_candidate = guidance == "grid";
  opt.base.seed = 1;
  opt.base.range_m = std::stod(env("VCM_PLANNING_RANGE", "0"));
  const std::string log_dir = env("VCM_PLANNING_LOG_DIR", "");
  if (!log_dir.empty()) opt.log_dir = (fs::path(log_dir) / map_name / planner).string();
  opt.experiment = map_name;
  std::vector<vp::BenchmarkRun> runs;
  for (auto _ : state) runs = vp::run_ompl_benchmark(checker, problems, opt);
  Row row{map_name, planner, guidance};
  std::vector<double> times, ratios, own_ratios;
  std::map<int, const vp::BenchmarkProblem*> by_id;
  for (const vp::BenchmarkProblem& p : problems) by_id[p.id] = &p;
  for (const vp::BenchmarkRun& r : runs) {
    ++row.n;
    times.push_back(r.time_ms);
    const vp::BenchmarkProblem& pb = *by_id.at(r.problem_id);
    // The independent checker, on every path the planner produced.
    const bool indep =
        r.solved && vcm::bench::path_violation(map, r.path, pb.start, pb.goal).empty();
    const bool own_indep =
        r.ompl_solved && vcm::bench::path_violation(map, r.ompl_path, pb.start, pb.goal).empty();
    if ((r.solved && !(r.valid && indep)) || (r.ompl_solved && r.ompl_valid != own_indep)) {
      ++row.invalid;
      std::cerr << "INVALID path: " << map_name << " " << planner << " line " << r.problem_id
                << "\n";
    }
    if (r.solved && r.valid && indep) {
      ++row.solved;
      if (r.source == "grid") ++row.from_grid;
      ratios.push_back(r.optimal_length > 0 ? r.length_m / r.optimal_length : 1.0);
    }
    if (r.ompl_solved && r.ompl_valid && own_indep) {
      ++row.ompl_own;
      own_ratios.push_back(r.optimal_length > 0 ? r.ompl_length_m / r.optimal_length : 1.0);
    }
  }
  row.t_med = quantile(times, 0.5);
  row.t_p99 = quantile(times, 0.99);
  row.t_max = times.empty() ? 0 : *std::max_element(times.begin(), times.end());
  row.len_med = quantile(ratios, 0.5);
  row.len_max = ratios.empty() ? 0 : *std::max_element(ratios.begin(), ratios.end());
  row.len_min = ratios.empty() ? 0 : *std::min_element(ratios.begin(), ratios.end());
  row.own_len_med = quantile(own_ratios, 0.5);
  row.own_len_max =
      own_ratios.empty() ? 0 : *std::max_element(own_ratios.begin(), own_ratios.end());
  state.counters["problems"] = row.n;
  state.counters["success"] = row.n ? static_cast<double>(row.solved) / row.n : 0.0;
  state.counters["ompl_own"] = row.n ? static_cast<double>(row.ompl_own) / row.n : 0.0;
  state.counters["invalid"] = row.invalid;
  state.counters["from_grid"] = row.solved ? static_cast<double>(row.from_grid) / row.solved : 0.0;
  state.counters["t_med_ms"] = row.t_med;
  state.counters["t_max_ms"] = row.t_max;
  state.counters["len_med"] = row.len_med;
  state.counters["len_max"] = row.len_max;
  g_rows.push_back(row);
}

std::string table() {
  std::ostringstream os;
  os << "| map | planner | guidance | problems | success | OMPL own success | grid path won "
        "| invalid | time median [ms] | time p99 [ms] | time max [ms] | length/opt median "
        "| length/opt min | length/opt max | OMPL own length/opt median | OMPL own length/opt max "
        "|\n"
     << "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n"
     << std::fixed;
  for (const Row& r : g_rows) {
    os << "| " << r.map << " | " << r.planner << " | " << r.guidance << " | " << r.n << " | "
       << std::setprecision(1) << (r.n ? 100.0 * r.solved / r.n : 0.0) << " % | "
       << (r.n ? 100.0 * r.ompl_own / r.n : 0.0) << " % | "
       << (r.solved ? 100.0 * r.from_grid / r.solved : 0.0) << " % | " << r.invalid << " | "
       << r.t_med << " | " << r.t_p99 << " | " << r.t_max << " | " << std::setprecision(3)
       << r.len_med << " | " << r.len_min << " | " << r.len_max << " | " << r.own_len_med << " | "
       << r.own_len_max << " |\n";
  }
  return os.str();
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  const std::vector<std::string> maps = split(
      env("VCM_PLANNING_MAPS", "arena,den312d,Berlin_0_256,random512-10-0,8room_000,maze512-1-0"));
  const std::vector<std::string> planners =
      split(env("VCM_PLANNING_PLANNERS", "rrtconnect,rrtstar,informedrrtstar,bitstar,prmstar"));
  for (const std::string& m : maps) {
    for (const std::string& p : planners) {
      benchmark::RegisterBenchmark(("BM_Plan/" + m + "/" + p).c_str(),
                                   [m, p](benchmark::State& st) { run_case(st, m, p); })
          ->Iterations(1)
          ->Unit(benchmark::kMillisecond);
    }
  }
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  const std::string t = table();
  std::cerr << "\n" << t;
  const std::string log_dir = env("VCM_PLANNING_LOG_DIR", "");
  if (!log_dir.empty()) {
    fs::create_directories(log_dir);
    std::ofstream(fs::path(log_dir) / "table.md") << t;
  }
  return 0;
}
