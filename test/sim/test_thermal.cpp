#include "vcm/sim/thermal.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <vector>

namespace vcm::sim {
namespace {

// A plant state driving with a constant sprocket power (both sprockets at omega, the drive
// torque split between them) and the given brake torques.
PlantState driving(double t, double power_w, double omega = 10.0, double brake_nm = 0.0,
                   double speed = 3.5) {
  PlantState s;
  s.t = t;
  s.omega_l = s.omega_r = omega;
  s.drive_torque = power_w / omega;  // 0.5 T (omega_l + omega_r) = T omega
  s.brake_torque_l = s.brake_torque_r = brake_nm;
  s.vx = speed;
  return s;
}

void run(ThermalModel* m, double t0, double t1, double power_w, double brake_nm = 0.0,
         double omega = 10.0) {
  const VehicleParams v;
  for (double t = t0; t <= t1 + 1e-9; t += 0.1) m->update(driving(t, power_w, omega, brake_nm), v);
}

TEST(Thermal, TheTransmissionSettlesWhereItsHeatMeetsItsCooler) {
  ThermalParams p;
  ThermalInitial init;
  init.trans_oil_c = 100.0;  // above its thermostat: the cooler is fully open
  ThermalModel m(p, 40.0, init);
  const double sprocket_w = 250e3;
  run(&m, 0.0, 3000.0, sprocket_w);  // more than 20 time constants
  const double heat =
      p.trans_churning_w + (1.0 - p.trans_efficiency) * sprocket_w / p.trans_efficiency;
  const double expected = 40.0 + heat / (p.trans_bypass_ua_w_per_k + p.trans_cooler_ua_w_per_k);
  EXPECT_NEAR(m.temperature(HealthSensor::kTransOil), expected, 0.05);
  EXPECT_NEAR(m.engine_power_w(), sprocket_w / p.trans_efficiency, 1e-6);
}

TEST(Thermal, ABrakeHeatsAtItsFrictionPowerAndCoolsFasterWithSpeed) {
  ThermalParams p;
  ThermalInitial init;
  init.brake_l_c = init.brake_r_c = 100.0;
  ThermalModel m(p, 25.0, init);
  const VehicleParams v;
  // 5 kN m at 10 rad/s: 50 kW into each brake; over one second the rise is (P - losses) / C,
  // the losses UA(3.5 m/s) (T - Ta).
  m.update(driving(0.0, 0.0, 10.0, 5000.0), v);
  m.update(driving(1.0, 0.0, 10.0, 5000.0), v);
  EXPECT_NEAR(m.brake_power_w(0), 50e3, 1.0);
  const double ua = p.brake_ua_w_per_k + 3.5 * p.brake_ua_per_mps_w_per_k;
  EXPECT_NEAR(m.temperature(HealthSensor::kBrakeL) - 100.0,
              (50e3 - ua * (100.0 - 25.0)) / p.brake_capacity_j_per_k, 0.01);
  // Released, the brake cools towards the ambient, faster at speed.
  ThermalModel slow(p, 25.0, init), fast(p, 25.0, init);
  for (double t = 0.0; t <= 60.0; t += 0.1) {
    slow.update(driving(t, 0.0, 0.0, 0.0, 0.0), v);
    fast.update(driving(t, 0.0, 0.0, 0.0, 10.0), v);
  }
  EXPECT_LT(fast.temperature(HealthSensor::kBrakeL), slow.temperature(HealthSensor::kBrakeL) - 5.0);
  EXPECT_GT(fast.temperature(HealthSensor::kBrakeL), 25.0);
}

TEST(Thermal, AHotterAmbientGivesAHotterEquilibrium) {
  ThermalParams p;
  ThermalModel cool(p, 25.0), hot(p, 65.0);
  run(&cool, 0.0, 3000.0, 300e3);
  run(&hot, 0.0, 3000.0, 300e3);
  // Everything with its thermostat open settles 40 K hotter.
  EXPECT_NEAR(hot.temperature(HealthSensor::kTransOil) - cool.temperature(HealthSensor::kTransOil),
              40.0, 0.1);
  EXPECT_NEAR(
      hot.temperature(HealthSensor::kElectronics) - cool.temperature(HealthSensor::kElectronics),
      40.0, 0.5);
  EXPECT_TRUE(std::isnan(hot.temperature(HealthSensor::kComputer)));
}

TEST(Thermal, TheCoolantThermostatHoldsItWarmAtIdle) {
  ThermalParams p;
  ThermalModel m(p, 10.0);
  run(&m, 0.0, 3000.0, 0.0);
  const double c = m.temperature(HealthSensor::kCoolant);
  EXPECT_GT(c, p.thermostat_open_c - 1.0);  // the bypass alone keeps it near the thermostat
  EXPECT_LT(c, p.thermostat_full_c);
}

TEST(Thermal, BadParametersAndAmbientsAreRefused) {
  ThermalParams p;
  EXPECT_THROW(ThermalModel(p, 66.0), std::invalid_argument);
  EXPECT_THROW(ThermalModel(p, std::nan("")), std::invalid_argument);
  p.trans_efficiency = 1.5;
  EXPECT_THROW(ThermalModel(p, 25.0), std::invalid_argument);
  ThermalInitial init;
  init.coolant_c = 900.0;
  EXPECT_THROW(ThermalModel(ThermalParams{}, 25.0, init), std::invalid_argument);
  ThermalModel m(ThermalParams{}, 25.0);
  const VehicleParams v;
  m.update(driving(5.0, 0.0), v);
  EXPECT_THROW(m.update(driving(4.0, 0.0), v), std::invalid_argument);
}

TEST(HealthSensor, ReadingsComeAtTheRateQuantised) {
  HealthSensorParams hp;
  hp.rate_hz = 2.0;
  hp.resolution_c = 0.5;
  HealthSensorModel sensor(hp);
  ThermalInitial init;
  init.coolant_c = 90.2;
  ThermalModel m(ThermalParams{}, 30.0, init);
  const VehicleParams v;
  std::vector<HealthReading> out;
  for (double t = 0.0; t <= 10.0 + 1e-9; t += 0.01) {
    const PlantState s = driving(t, 0.0, 0.0);
    m.update(s, v);
    sensor.update(s, m);
  }
  sensor.drain(10.0, &out);
  ASSERT_EQ(out.size(), 21u);  // 0, 0.5, ..., 10
  EXPECT_NEAR(out[1].t - out[0].t, 0.5, 1e-6);
  EXPECT_DOUBLE_EQ(out[0][HealthSensor::kCoolant], 90.0);
  for (const HealthReading& r : out) {
    EXPECT_DOUBLE_EQ(std::fmod(r[HealthSensor::kTransOil], 0.5), 0.0);
    EXPECT_TRUE(std::isnan(r[HealthSensor::kComputer]));
    EXPECT_DOUBLE_EQ(r.ambient_c, 30.0);
  }
}

}  // namespace
}  // namespace vcm::sim
