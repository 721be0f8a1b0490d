// Cost of one controller update on a realistic input: moving at 3.8 m/s towards a 4 m/s setpoint
// on a gentle curve, 0.05 rad of heading error, identity calibration tables. The target for
// the rule-based controller is at most 2 microseconds per update.
// Run: build/bench/bench_control --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include "vcm/control/controller.hpp"
#include "vcm/control/pid_controller.hpp"
#include "vcm/control/rule_controller.hpp"
#include "vcm/core/calibration_table.hpp"

namespace {

vcm::control::ControlInput realistic_input() {
  vcm::control::ControlInput in;
  in.t = 100.0;
  in.dt = 0.05;
  in.state.t = in.t;
  in.state.valid = true;
  in.state.pose = vcm::Pose2{120.0, 80.0, 0.70};
  in.state.vx = 3.8;
  in.state.wz = 0.03;
  in.state.v_l = 3.76;
  in.state.v_r = 3.84;
  in.setpoints.speed_mps = 4.0;
  in.setpoints.heading = 0.75;
  in.setpoints.curvature = 0.01;
  in.engaged_gear = vcm::Gear::kForward;
  return in;
}

// Advances the clock each step so that the state never goes stale and the controllers' memories
// (integrators, derivative, exception timer) evolve as in a run.
void run_updates(benchmark::State& state, vcm::control::Controller& c) {
  vcm::control::ControlInput in = realistic_input();
  vcm::control::ControlStatus status = vcm::control::ControlStatus::kOk;
  for (auto _ : state) {
    in.t += in.dt;
    in.state.t = in.t;
    vcm::control::ControlOutput out = c.update(in);
    benchmark::DoNotOptimize(out.command.throttle);
    benchmark::DoNotOptimize(out.command.brake_l);
    benchmark::DoNotOptimize(out.command.brake_r);
    status = out.status;
  }
  // Timing a refusal or a safe stop would flatter the controller.
  if (status != vcm::control::ControlStatus::kOk) {
    state.SkipWithError("the benchmark input did not give status ok");
  }
}

void BM_RuleControllerUpdate(benchmark::State& state) {
  vcm::control::RuleControllerOptions o;
  o.throttle_table = vcm::CalibrationTable();
  o.brake_table = vcm::CalibrationTable();
  vcm::control::RuleController c(o);
  run_updates(state, c);
}
BENCHMARK(BM_RuleControllerUpdate);

void BM_RuleControllerUpdateSlidingMode(benchmark::State& state) {
  vcm::control::RuleControllerOptions o;
  o.law = vcm::control::OrientationLaw::kSlidingMode;
  o.throttle_table = vcm::CalibrationTable();
  o.brake_table = vcm::CalibrationTable();
  vcm::control::RuleController c(o);
  run_updates(state, c);
}
BENCHMARK(BM_RuleControllerUpdateSlidingMode);

void BM_PidControllerUpdate(benchmark::State& state) {
  vcm::control::PidController c;
  run_updates(state, c);
}
BENCHMARK(BM_PidControllerUpdate);

}  // namespace

BENCHMARK_MAIN();
