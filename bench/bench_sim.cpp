// Simulator speed: simulated seconds per wall-clock second for whole missions (the target is at
// least 200x real time on one core for the default scenario with the baseline), and the cost of
// the parts on the hot path. Run: build/bench/bench_sim --benchmark_format=json
#include <benchmark/benchmark.h>

#include <string>

#include "vcm/app/runtime.hpp"
#include "vcm/app/scenario.hpp"
#include "vcm/control/pid_controller.hpp"
#include "vcm/sim/plant.hpp"
#include "vcm/sim/simulator.hpp"

namespace {

void run_scenario(benchmark::State& state, const vcm::app::Scenario& sc,
                  const std::string& controller = "pid") {
  double sim_s = 0.0;
  vcm::app::RunOptions opt;  // no files
  opt.controller = controller;
  opt.estimator = "truth";
  for (auto _ : state) {
    const vcm::app::Summary s = vcm::app::run_mission(sc, opt);
    benchmark::DoNotOptimize(s.distance_m);
    sim_s += s.sim_time_s;
  }
  // Simulated seconds per wall second (the iteration rate times the mission length).
  state.counters["realtime_factor"] = benchmark::Counter(sim_s, benchmark::Counter::kIsRate);
}

void BM_MissionDefault(benchmark::State& state) {
  run_scenario(state, vcm::app::default_scenario());
}
BENCHMARK(BM_MissionDefault)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_MissionDefaultRule(benchmark::State& state) {
  run_scenario(state, vcm::app::default_scenario(), "rule");
}
BENCHMARK(BM_MissionDefaultRule)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_MissionMudLoop(benchmark::State& state) {
  run_scenario(state, vcm::app::load_scenario(std::string(VCM_SOURCE_DIR) +
                                              "/config/scenarios/mud_loop.yaml"));
}
BENCHMARK(BM_MissionMudLoop)->Unit(benchmark::kMillisecond)->UseRealTime();

// One physics step of the plant (1 ms) while driving and turning on sandy loam.
void BM_PlantStep(benchmark::State& state) {
  vcm::sim::WorldSpec ws;
  ws.size_m = {1000.0, 1000.0};
  vcm::sim::World world(ws);
  vcm::sim::TrackedVehiclePlant plant(vcm::sim::vehicle_preset("tracked_15t"), world);
  plant.reset({500.0, 500.0, 0.0}, vcm::Gear::kForward);
  plant.command({0.6, 0.3, 0.0, vcm::Gear::kForward});
  for (int i = 0; i < 5000; ++i) plant.step(0.001);
  for (auto _ : state) {
    plant.step(0.001);
    benchmark::DoNotOptimize(plant.state().vx);
  }
}
BENCHMARK(BM_PlantStep);

// One 50 ms control period of the simulator: 50 plant steps plus the sensor models.
void BM_SimulatorControlPeriod(benchmark::State& state) {
  const vcm::app::Scenario sc = vcm::app::default_scenario();
  vcm::sim::SimulatorOptions so;
  so.encoders = sc.encoders;
  so.gnss = sc.gnss;
  so.imu = sc.imu;
  vcm::sim::Simulator sim(sc.world, sc.vehicle, so, sc.start);
  sim.command({0.5, 0.0, 0.1, vcm::Gear::kForward});
  std::vector<vcm::EncoderReading> e;
  std::vector<vcm::GnssFix> g;
  std::vector<vcm::ImuReading> im;
  for (auto _ : state) {
    sim.advance(0.05);
    e.clear();
    g.clear();
    im.clear();
    sim.encoders().drain(sim.now(), &e);
    sim.gnss().drain(sim.now(), &g);
    sim.imu().drain(sim.now(), &im);
    benchmark::DoNotOptimize(e.data());
  }
}
BENCHMARK(BM_SimulatorControlPeriod)->Unit(benchmark::kMicrosecond);

void BM_PidUpdate(benchmark::State& state) {
  vcm::control::PidController c;
  vcm::control::ControlInput in;
  in.state.valid = true;
  in.state.vx = 3.0;
  in.setpoints.speed_mps = 4.0;
  in.setpoints.heading = 0.2;
  for (auto _ : state) {
    in.state.vx += 1e-9;
    benchmark::DoNotOptimize(c.update(in));
  }
}
BENCHMARK(BM_PidUpdate);

}  // namespace

BENCHMARK_MAIN();
