// Tests of the Simulator composition: determinism for a seed, exact time keeping on the physics
// grid, sensor sampling through the simulator, and option validation.
#include "vcm/sim/simulator.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

namespace vcm::sim {
namespace {

struct Streams {
  std::vector<PlantState> truth;
  std::vector<EncoderReading> enc;
  std::vector<GnssFix> gnss;
  std::vector<ImuReading> imu;
};

// 10 s of a fixed command (throttle and a light right brake: a gentle right turn), in 20 ms
// control steps, draining every sensor after each.
Streams run_fixed_command(uint64_t seed) {
  SimulatorOptions opt;
  opt.seed = seed;
  Simulator sim(WorldSpec{}, vehicle_preset("tracked_15t"), opt, Pose2{50.0, 60.0, 0.3});
  sim.command(DbwCommand{0.6, 0.0, 0.15, Gear::kForward});
  Streams s;
  for (int k = 0; k < 500; ++k) {
    sim.advance(0.02);
    s.truth.push_back(sim.truth());
    sim.encoders().drain(sim.now(), &s.enc);
    sim.gnss().drain(sim.now(), &s.gnss);
    sim.imu().drain(sim.now(), &s.imu);
  }
  return s;
}

void expect_same_truth(const PlantState& a, const PlantState& b, int k) {
  // Bitwise equal: the same inputs must give the same floating-point operations.
  EXPECT_EQ(a.t, b.t) << k;
  EXPECT_EQ(a.pose.x, b.pose.x) << k;
  EXPECT_EQ(a.pose.y, b.pose.y) << k;
  EXPECT_EQ(a.pose.yaw, b.pose.yaw) << k;
  EXPECT_EQ(a.vx, b.vx) << k;
  EXPECT_EQ(a.vy, b.vy) << k;
  EXPECT_EQ(a.wz, b.wz) << k;
  EXPECT_EQ(a.omega_l, b.omega_l) << k;
  EXPECT_EQ(a.omega_r, b.omega_r) << k;
  EXPECT_EQ(a.slip_l, b.slip_l) << k;
  EXPECT_EQ(a.slip_r, b.slip_r) << k;
  EXPECT_EQ(a.roll, b.roll) << k;
  EXPECT_EQ(a.pitch, b.pitch) << k;
}

TEST(Simulator, SameSeedGivesIdenticalTruthAndSensorStreams) {
  const Streams a = run_fixed_command(42);
  const Streams b = run_fixed_command(42);
  ASSERT_EQ(a.truth.size(), b.truth.size());
  for (size_t k = 0; k < a.truth.size(); ++k) expect_same_truth(a.truth[k], b.truth[k], k);
  // The run is not trivial: the vehicle moved.
  const PlantState& end = a.truth.back();
  EXPECT_GT(std::hypot(end.pose.x - 50.0, end.pose.y - 60.0), 2.0);

  ASSERT_EQ(a.enc.size(), b.enc.size());
  for (size_t i = 0; i < a.enc.size(); ++i) {
    EXPECT_EQ(a.enc[i].t, b.enc[i].t);
    EXPECT_EQ(a.enc[i].left_counts, b.enc[i].left_counts);
    EXPECT_EQ(a.enc[i].right_counts, b.enc[i].right_counts);
  }
  ASSERT_EQ(a.gnss.size(), b.gnss.size());
  for (size_t i = 0; i < a.gnss.size(); ++i) {
    EXPECT_EQ(a.gnss[i].t, b.gnss[i].t);
    EXPECT_EQ(a.gnss[i].x, b.gnss[i].x);
    EXPECT_EQ(a.gnss[i].y, b.gnss[i].y);
    EXPECT_EQ(a.gnss[i].has_velocity, b.gnss[i].has_velocity);
    EXPECT_EQ(a.gnss[i].speed_mps, b.gnss[i].speed_mps);
    EXPECT_EQ(a.gnss[i].course, b.gnss[i].course);
  }
  ASSERT_EQ(a.imu.size(), b.imu.size());
  for (size_t i = 0; i < a.imu.size(); ++i) {
    EXPECT_EQ(a.imu[i].t, b.imu[i].t);
    EXPECT_EQ(a.imu[i].yaw_rate, b.imu[i].yaw_rate);
    EXPECT_EQ(a.imu[i].roll, b.imu[i].roll);
    EXPECT_EQ(a.imu[i].pitch, b.imu[i].pitch);
  }
}

TEST(Simulator, SeedChangesTheSensorNoiseButNotTheTruth) {
  const Streams a = run_fixed_command(1);
  const Streams b = run_fixed_command(2);
  ASSERT_EQ(a.truth.size(), b.truth.size());
  for (size_t k = 0; k < a.truth.size(); ++k) expect_same_truth(a.truth[k], b.truth[k], k);
  ASSERT_EQ(a.gnss.size(), b.gnss.size());
  ASSERT_FALSE(a.gnss.empty());
  int gnss_differ = 0;
  for (size_t i = 0; i < a.gnss.size(); ++i) gnss_differ += a.gnss[i].x != b.gnss[i].x;
  EXPECT_EQ(gnss_differ, static_cast<int>(a.gnss.size()));
  ASSERT_EQ(a.imu.size(), b.imu.size());
  int imu_differ = 0;
  for (size_t i = 0; i < a.imu.size(); ++i) imu_differ += a.imu[i].yaw_rate != b.imu[i].yaw_rate;
  EXPECT_EQ(imu_differ, static_cast<int>(a.imu.size()));
}

TEST(Simulator, SensorsSampleAtTheirRatesFromTheStart) {
  const Streams a = run_fixed_command(3);
  // Defaults: encoders 50 Hz, IMU 100 Hz, GNSS 10 Hz with 0.1 s latency; first samples at t = 0.
  ASSERT_EQ(a.enc.size(), 501u);  // 0, 0.02, ..., 10
  ASSERT_EQ(a.imu.size(), 1001u);
  ASSERT_EQ(a.gnss.size(), 100u);  // epochs 0 .. 9.9 delivered by t = 10
  EXPECT_EQ(a.enc.front().t, 0.0);
  EXPECT_NEAR(a.enc.back().t, 10.0, 1e-9);
  EXPECT_NEAR(a.gnss.back().t, 9.9, 1e-9);
  // The encoders see the tracks turning forward.
  EXPECT_GT(a.enc.back().left_counts, 0);
  EXPECT_GT(a.enc.back().right_counts, 0);
}

TEST(Simulator, AdvanceLandsExactlyAndKeepsTheGrid) {
  SimulatorOptions opt;  // physics_dt_s = 0.001
  Simulator sim(WorldSpec{}, vehicle_preset("tracked_15t"), opt, Pose2{20.0, 20.0, 0.0});
  sim.command(DbwCommand{0.5, 0.0, 0.0, Gear::kForward});
  EXPECT_EQ(sim.now(), 0.0);
  sim.advance(0.0105);  // 10 grid steps and a short one of 0.5 ms
  EXPECT_EQ(sim.now(), 0.0105);
  EXPECT_EQ(sim.physics_steps(), 10u);
  sim.advance(0.3);  // back onto the grid at 0.011, on to 0.310, short step to 0.3105
  EXPECT_EQ(sim.now(), 0.0105 + 0.3);
  EXPECT_EQ(sim.physics_steps(), 310u);
  sim.advance(0.0);
  EXPECT_EQ(sim.now(), 0.0105 + 0.3);
  EXPECT_THROW(sim.advance(-0.01), std::invalid_argument);
  EXPECT_THROW(sim.advance(std::numeric_limits<double>::quiet_NaN()), std::invalid_argument);
}

TEST(Simulator, ManyControlStepsDoNotDrift) {
  SimulatorOptions opt;
  Simulator sim(WorldSpec{}, vehicle_preset("tracked_15t"), opt, Pose2{20.0, 20.0, 0.0});
  double t = 0.0;
  for (int k = 0; k < 1000; ++k) {  // 20 s in 20 ms steps: 0.02 is not a binary fraction
    sim.advance(0.02);
    t += 0.02;
    ASSERT_EQ(sim.now(), t) << k;
  }
  // Exactly 20 physics steps per control step: no short steps from rounding.
  EXPECT_EQ(sim.physics_steps(), 20000u);
  EXPECT_NEAR(sim.now(), 20.0, 1e-9);
}

TEST(Simulator, ValidatesOptions) {
  const VehicleParams v = vehicle_preset("tracked_15t");
  auto expect_field = [&](const SimulatorOptions& o, const std::string& field) {
    try {
      Simulator sim(WorldSpec{}, v, o, Pose2{});
      ADD_FAILURE() << "no exception for " << field;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  SimulatorOptions o;
  o.physics_dt_s = 0.0;
  expect_field(o, "physics_dt_s");
  o.physics_dt_s = 0.02;  // beyond the plant's largest step
  expect_field(o, "physics_dt_s");
  o = SimulatorOptions{};
  o.gnss.rate_hz = -1.0;
  expect_field(o, "GnssParams.rate_hz");
  o = SimulatorOptions{};
  o.imu.gyro_noise_radps = -1.0;
  expect_field(o, "ImuParams.gyro_noise_radps");
  o = SimulatorOptions{};
  o.encoders.counts_per_rev = 0.0;
  expect_field(o, "EncoderParams.counts_per_rev");
}

}  // namespace
}  // namespace vcm::sim
