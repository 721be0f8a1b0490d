// The cost of `--record` (docs/RECORDING.md): the default mission on the true map (the cheapest
// run, where the recording's share is largest) with and without an MCAP recording (record:0/1;
// camera frames: none, there is no stereo pair on the true map; process_cpu_ms counts the
// recorder's I/O thread too), and a replay of that recording
// with the recorded estimator. Run: build/bench/bench_recording --benchmark_format=json
#include <benchmark/benchmark.h>
#include <sys/resource.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "vcm/app/replay.hpp"
#include "vcm/app/runtime.hpp"
#include "vcm/app/scenario.hpp"

namespace {

// CPU time of the whole process, every thread (the recorder writes from a thread of its own) [s].
double process_cpu_s() {
  rusage u{};
  ::getrusage(RUSAGE_SELF, &u);
  return u.ru_utime.tv_sec + u.ru_stime.tv_sec + 1e-6 * (u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

std::string temp_path(const std::string& name) {
  return (std::filesystem::temp_directory_path() /
          ("vcm_bench_recording_" + std::to_string(::getpid()) + "_" + name))
      .string();
}

void BM_MissionDefaultTruthMap(benchmark::State& state) {
  const vcm::app::Scenario sc = vcm::app::default_scenario();
  vcm::app::RunOptions opt;  // --map truth, no CSV
  const std::string file = temp_path("mission.mcap");
  if (state.range(0) == 1) opt.record.path = file;
  double sim_s = 0.0;
  const double cpu0 = process_cpu_s();
  for (auto _ : state) {
    const vcm::app::Summary s = vcm::app::run_mission(sc, opt);
    benchmark::DoNotOptimize(s.distance_m);
    sim_s += s.sim_time_s;
  }
  state.counters["process_cpu_ms"] =
      1e3 * (process_cpu_s() - cpu0) / static_cast<double>(state.iterations());
  if (state.range(0) == 1) {
    state.counters["file_bytes"] = static_cast<double>(std::filesystem::file_size(file));
  }
  std::filesystem::remove(file);
  state.counters["realtime_factor"] = benchmark::Counter(sim_s, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_MissionDefaultTruthMap)
    ->ArgName("record")
    ->Arg(0)
    ->Arg(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_ReplayDefault(benchmark::State& state) {
  const vcm::app::Scenario sc = vcm::app::default_scenario();
  vcm::app::RunOptions opt;
  const std::string file = temp_path("replay.mcap");
  opt.record.path = file;
  vcm::app::run_mission(sc, opt);
  vcm::app::ReplayOptions ro;
  ro.file = file;
  ro.out_dir = temp_path("replay_out");
  double sim_s = 0.0;
  for (auto _ : state) {
    const vcm::app::ReplaySummary s = vcm::app::run_replay(ro);
    if (s.estimate_mismatches != 0) state.SkipWithError("the estimate was not reproduced");
    sim_s += s.sim_time_s;
  }
  std::filesystem::remove(file);
  std::filesystem::remove_all(ro.out_dir);
  state.counters["realtime_factor"] = benchmark::Counter(sim_s, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_ReplayDefault)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
