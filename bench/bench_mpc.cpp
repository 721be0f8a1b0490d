// One MPC solve per backend for horizons N in {10, 20, 40}, warm (from the shifted previous
// solution, as in closed loop) and cold, on a path-tracking sequence: the vehicle 1.5 m left of
// a straight path at 3 m/s, heading 10 degrees off, each next problem one control period (50 ms)
// along the previous solution. Reports the median and p99 of the solve wall time (counters
// median_ms, p99_ms) and the mean iterations.
//   build/bench/bench_mpc --benchmark_format=json
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "vcm/mpc/ocp.hpp"
#include "vcm/mpc/solver.hpp"

namespace {

using namespace vcm::mpc;

OcpParameters straight(const Ocp& ocp, const StateVec& s0, const InputVec& u_prev) {
  OcpParameters p;
  const int n = ocp.horizon();
  p.resize(n);
  p.s0 = s0;
  p.u_prev = u_prev;
  p.slip_l = 0.06;
  p.slip_r = 0.04;
  p.v_ref = 4.0;
  for (int k = 0; k < n; ++k) {
    const double x = s0(0) + 3.5 * ocp.options().step_s * (k + 1);
    p.ref_point[k] = Eigen::Vector2d(x, 0.0);
    p.obs_point[k] = Eigen::Vector2d(x, s0(1));
  }
  return p;
}

double percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  const double idx = q / 100.0 * (v.size() - 1);
  const size_t i = static_cast<size_t>(idx);
  const double f = idx - i;
  return i + 1 < v.size() ? (1 - f) * v[i] + f * v[i + 1] : v[i];
}

void BM_MpcSolve(benchmark::State& state, const std::string& backend, bool warm) {
  OcpOptions oo;
  oo.horizon = static_cast<int>(state.range(0));
  oo.step_s = 0.2;  // as config/controllers/mpc.yaml
  oo.w_cross_track = 4.0;
  oo.w_heading = 1.0;
  const Ocp ocp(oo, TrackModel{});
  SolverOptions so;
  so.tolerance = 1e-4;  // as config/controllers/mpc.yaml
  so.acceptable_tolerance = 1e-3;
  so.time_budget_s = 1.0;  // measure, do not cut
  auto solver = make_solver(backend, ocp, so);
  StateVec s0;
  s0 << 0.0, 1.5, 0.17, 3.0, 3.0;
  InputVec u_prev(0.3, 0.0, 0.0);
  SolveResult prev = solver->solve(straight(ocp, s0, u_prev), nullptr);
  std::vector<double> ms;
  double iters = 0.0;
  int step = 0;
  for (auto _ : state) {
    // The next problem: 50 ms along the previous plan (restart the sequence every 100 steps).
    if (++step % 100 == 0) {
      prev = solver->solve(straight(ocp, s0, InputVec(0.3, 0.0, 0.0)), nullptr);
    }
    const WarmStart w = shift_solution(prev, 0.05, oo.step_s);
    const OcpParameters p = straight(ocp, w.primal.states[0], prev.solution.inputs[0]);
    const SolveResult r = solver->solve(p, warm ? &w : nullptr);
    state.SetIterationTime(r.solve_time_ms * 1e-3);
    ms.push_back(r.solve_time_ms);
    iters += r.iterations;
    prev = r;
  }
  state.counters["median_ms"] = percentile(ms, 50.0);
  state.counters["p99_ms"] = percentile(ms, 99.0);
  state.counters["iterations"] = iters / std::max<size_t>(ms.size(), 1);
}

}  // namespace

BENCHMARK_CAPTURE(BM_MpcSolve, ipopt_warm, std::string("ipopt"), true)
    ->Arg(10)
    ->Arg(20)
    ->Arg(40)
    ->UseManualTime()
    ->Iterations(400)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_MpcSolve, ipopt_cold, std::string("ipopt"), false)
    ->Arg(10)
    ->Arg(20)
    ->Arg(40)
    ->UseManualTime()
    ->Iterations(200)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_MpcSolve, nlopt_warm, std::string("nlopt"), true)
    ->Arg(10)
    ->Arg(20)
    ->Arg(40)
    ->UseManualTime()
    ->Iterations(200)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_MpcSolve, nlopt_cold, std::string("nlopt"), false)
    ->Arg(10)
    ->Arg(20)
    ->Arg(40)
    ->UseManualTime()
    ->Iterations(100)
    ->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
