#include "vcm/app/health_monitor.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "vcm/core/error.hpp"

namespace vcm::app {
namespace {

std::vector<HealthReading> reading(double t, HealthSensor s, double c) {
  HealthReading r;
  r.t = t;
  r[s] = c;
  return {r};
}

// The transmission's row of the shipped table: derate 115, limit 125, hysteresis 4, speed x0.3
// and throttle x0.7 at the limit.
TEST(HealthMonitor, TheSpeedAndThrottleFactorsFallLinearlyFromDerateToLimit) {
  HealthMonitor m;
  const HealthStatus& s = m.update(0.0, reading(0.0, HealthSensor::kTransOil, 110.0));
  EXPECT_EQ(s[HealthSensor::kTransOil].level, HealthLevel::kOk);
  EXPECT_DOUBLE_EQ(s.speed_factor, 1.0);
  EXPECT_FALSE(s.derated);
  m.update(1.0, reading(1.0, HealthSensor::kTransOil, 120.0));  // half way
  EXPECT_EQ(m.status()[HealthSensor::kTransOil].level, HealthLevel::kDerating);
  EXPECT_NEAR(m.status().speed_factor, 1.0 - 0.7 * 0.5, 1e-12);
  EXPECT_NEAR(m.status().throttle_ceiling, 1.0 - 0.3 * 0.5, 1e-12);
  EXPECT_TRUE(m.status().derated);
  EXPECT_NE(m.status().event.find("transmission_oil 120.0 C past 115.0 C: derating"),
            std::string::npos);
  EXPECT_FALSE(m.status().stop);
  // Brakes (derate 250, limit 400, x0.15 there) derate the speed only.
  m.update(2.0, reading(2.0, HealthSensor::kBrakeL, 325.0));
  EXPECT_NEAR(m.status()[HealthSensor::kBrakeL].speed_factor, 1.0 - 0.85 * 0.5, 1e-12);
  EXPECT_DOUBLE_EQ(m.status()[HealthSensor::kBrakeL].throttle_ceiling, 1.0);
  EXPECT_NEAR(m.derating_s(), 1.0, 1e-12);  // derated from t = 1 to 2
}

TEST(HealthMonitor, TheLimitRecoversOnlyWithTheHysteresis) {
  HealthMonitor m;
  m.update(0.0, reading(0.0, HealthSensor::kTransOil, 121.0));
  const double at_121 = m.status().speed_factor;
  // Cooling by less than the hysteresis (4 C) keeps the derated limit where it was.
  m.update(1.0, reading(1.0, HealthSensor::kTransOil, 118.0));
  EXPECT_DOUBLE_EQ(m.status().speed_factor, at_121);
  // Further: it follows 4 C behind.
  m.update(2.0, reading(2.0, HealthSensor::kTransOil, 116.0));
  EXPECT_NEAR(m.status().speed_factor, 1.0 - 0.7 * (120.0 - 115.0) / 10.0, 1e-12);
  // Below the derating threshold but within the hysteresis: still derating.
  m.update(3.0, reading(3.0, HealthSensor::kTransOil, 112.0));
  EXPECT_EQ(m.status()[HealthSensor::kTransOil].level, HealthLevel::kDerating);
  EXPECT_NEAR(m.status().speed_factor, 1.0 - 0.7 * 0.1, 1e-12);
  m.update(4.0, reading(4.0, HealthSensor::kTransOil, 110.9));
  EXPECT_EQ(m.status()[HealthSensor::kTransOil].level, HealthLevel::kOk);
  EXPECT_DOUBLE_EQ(m.status().speed_factor, 1.0);
  // Rising again, the factor falls at once.
  m.update(5.0, reading(5.0, HealthSensor::kTransOil, 117.0));
  EXPECT_NEAR(m.status().speed_factor, 1.0 - 0.7 * 0.2, 1e-12);
}

TEST(HealthMonitor, AtTheLimitItStopsUntilBackAtTheResumeTemperature) {
  HealthMonitor m;
  m.update(0.0, reading(0.0, HealthSensor::kCoolant, 110.0));
  EXPECT_TRUE(m.status().stop);
  EXPECT_EQ(m.stops(), 1);
  EXPECT_NE(m.status().stop_reason.find("health: coolant 110.0 C past its limit 110.0 C"),
            std::string::npos)
      << m.status().stop_reason;
  m.update(1.0, reading(1.0, HealthSensor::kCoolant, 104.0));  // below the limit, above resume
  EXPECT_TRUE(m.status().stop);
  m.update(2.0, reading(2.0, HealthSensor::kCoolant, 102.9));
  EXPECT_FALSE(m.status().stop);
  EXPECT_EQ(m.status()[HealthSensor::kCoolant].level, HealthLevel::kDerating);
  m.update(3.0, reading(3.0, HealthSensor::kCoolant, 111.0));
  EXPECT_EQ(m.stops(), 2);
}

TEST(HealthMonitor, AStaleSensorDeratesAndAnAbsentOneIsNotWatched) {
  HealthMonitor m;
  m.update(0.0, reading(0.0, HealthSensor::kElectronics, 50.0));
  m.update(4.0, {});
  EXPECT_DOUBLE_EQ(m.status().speed_factor, 1.0);
  m.update(5.5, {});
  EXPECT_EQ(m.status()[HealthSensor::kElectronics].level, HealthLevel::kStale);
  EXPECT_DOUBLE_EQ(m.status().speed_factor, 0.5);
  EXPECT_NE(m.status().event.find("electronics not heard for 5.5 s"), std::string::npos);
  EXPECT_FALSE(m.status().stop);
  EXPECT_EQ(m.status()[HealthSensor::kComputer].level, HealthLevel::kAbsent);
  // Heard again: back to normal.
  m.update(6.0, reading(6.0, HealthSensor::kElectronics, 50.0));
  EXPECT_DOUBLE_EQ(m.status().speed_factor, 1.0);
  // Not-a-number readings are no readings.
  m.update(7.0, reading(7.0, HealthSensor::kElectronics, std::nan("")));
  EXPECT_DOUBLE_EQ(m.status()[HealthSensor::kElectronics].temp_c, 50.0);
}

TEST(HealthMonitor, ASensorSilentPastItsLimitKeepsTheStop) {
  HealthMonitor m;
  m.update(0.0, reading(0.0, HealthSensor::kTransOil, 126.0));
  EXPECT_TRUE(m.status().stop);
  m.update(6.0, {});  // silent for 6 s > stale_s
  EXPECT_EQ(m.status()[HealthSensor::kTransOil].level, HealthLevel::kStale);
  EXPECT_TRUE(m.status().stop) << "a silent sensor last past its limit must not release the stop";
  EXPECT_NE(m.status().stop_reason.find("not heard"), std::string::npos) << m.status().stop_reason;
  m.update(7.0, reading(7.0, HealthSensor::kTransOil, 120.0));  // heard, still above resume
  EXPECT_TRUE(m.status().stop);
  EXPECT_EQ(m.stops(), 1) << "the same stop, not a new one";
  m.update(8.0, reading(8.0, HealthSensor::kTransOil, 114.0));
  EXPECT_FALSE(m.status().stop);
  // A sensor silent while merely derating does not stop.
  m.update(9.0, reading(9.0, HealthSensor::kCoolant, 105.0));
  m.update(15.0, reading(15.0, HealthSensor::kTransOil, 100.0));
  EXPECT_EQ(m.status()[HealthSensor::kCoolant].level, HealthLevel::kStale);
  EXPECT_FALSE(m.status().stop);
}

TEST(HealthMonitor, WithDeratingOffOnlyTheStopsRemain) {
  HealthTable t = default_health_table();
  t.derating = false;
  HealthMonitor m(t);
  m.update(0.0, reading(0.0, HealthSensor::kTransOil, 124.0));
  EXPECT_DOUBLE_EQ(m.status().speed_factor, 1.0);
  EXPECT_DOUBLE_EQ(m.status().throttle_ceiling, 1.0);
  EXPECT_FALSE(m.status().derated);
  m.update(1.0, reading(1.0, HealthSensor::kTransOil, 125.0));
  EXPECT_TRUE(m.status().stop);
  EXPECT_DOUBLE_EQ(m.derating_s(), 0.0);
}

std::string write(const std::string& name, const std::string& text) {
  const std::string p =
      (std::filesystem::temp_directory_path() / ("vcm_health_" + name + ".yaml")).string();
  std::ofstream(p) << text;
  return p;
}

TEST(HealthTable, TheShippedFileIsTheDefaultTable) {
  const HealthTable f =
      load_health_table(std::string(VCM_SOURCE_DIR) + "/config/health/tracked_15t.yaml");
  const HealthTable d = default_health_table();
  EXPECT_EQ(f.derating, d.derating);
  EXPECT_DOUBLE_EQ(f.stale_s, d.stale_s);
  EXPECT_DOUBLE_EQ(f.stale_speed_factor, d.stale_speed_factor);
  for (size_t i = 0; i < kHealthSensorCount; ++i) {
    SCOPED_TRACE(to_string(static_cast<HealthSensor>(i)));
    EXPECT_EQ(f.sensors[i].watched, d.sensors[i].watched);
    EXPECT_DOUBLE_EQ(f.sensors[i].derate_c, d.sensors[i].derate_c);
    EXPECT_DOUBLE_EQ(f.sensors[i].limit_c, d.sensors[i].limit_c);
    EXPECT_DOUBLE_EQ(f.sensors[i].hysteresis_c, d.sensors[i].hysteresis_c);
    EXPECT_DOUBLE_EQ(f.sensors[i].speed_factor_at_limit, d.sensors[i].speed_factor_at_limit);
    EXPECT_DOUBLE_EQ(f.sensors[i].throttle_at_limit, d.sensors[i].throttle_at_limit);
  }
}

TEST(HealthTable, BadTablesAreRefusedWithFileLineAndKey) {
  struct Case {
    const char* text;
    const char* expect;
  } cases[] = {
      {"sensors:\n  coolant: {derate_c: 103, limit_c: 100}\n", ":2:"},
      {"sensors:\n  coolant: {derate_c: 103, limit_c: 110, hysterisis_c: 3}\n", "hysterisis_c"},
      {"sensors:\n  coolnt: {derate_c: 103, limit_c: 110}\n", "coolnt"},
      {"sensors:\n  coolant: {limit_c: 110}\n", "needs derate_c and limit_c"},
      {"sensors:\n  brake_l: {derate_c: 300, limit_c: 400, speed_factor_at_limit: 0}\n",
       "speed_factor_at_limit"},
      {"stale_s: -1\nsensors: {}\n", "stale_s"},
      {"derating: maybe\nsensors: {}\n", "derating"},
      {"sensors:\n  coolant: {derate_c: 103, limit_c: 110, resume_c: 120}\n", "resume_c"},
  };
  int k = 0;
  for (const Case& c : cases) {
    const std::string p = write("bad" + std::to_string(k++), c.text);
    try {
      load_health_table(p);
      ADD_FAILURE() << "accepted: " << c.text;
    } catch (const ConfigError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(p), std::string::npos) << what;
      EXPECT_NE(what.find(c.expect), std::string::npos) << what;
    }
  }
}

TEST(ComputerTemperature, TheHottestThermalZoneOrWhyThereIsNone) {
  const auto root = std::filesystem::temp_directory_path() / "vcm_thermal_root";
  std::filesystem::remove_all(root);
  std::string why;
  EXPECT_FALSE(read_computer_temp_c(root.string(), &why));
  EXPECT_NE(why.find("not available"), std::string::npos) << why;
  std::filesystem::create_directories(root / "thermal_zone0");
  std::filesystem::create_directories(root / "thermal_zone1");
  std::filesystem::create_directories(root / "cooling_device0");
  EXPECT_FALSE(read_computer_temp_c(root.string(), &why));
  EXPECT_NE(why.find("no readable temperature"), std::string::npos) << why;
  std::ofstream(root / "thermal_zone0" / "temp") << "45500\n";
  std::ofstream(root / "thermal_zone1" / "temp") << "61250\n";
  std::ofstream(root / "cooling_device0" / "temp") << "99000\n";  // not a zone
  const auto c = read_computer_temp_c(root.string(), &why);
  ASSERT_TRUE(c);
  EXPECT_DOUBLE_EQ(*c, 61.25);
  std::ofstream(root / "thermal_zone1" / "temp") << "garbage\n";
  EXPECT_DOUBLE_EQ(*read_computer_temp_c(root.string()), 45.5);
  std::filesystem::remove_all(root);
}

TEST(HealthSummary, TheWorstLevelAndItsSensors) {
  HealthMonitor m;
  std::string state;
  EXPECT_EQ(health_summary(m.status(), &state), "ok");
  EXPECT_EQ(state, "ok");
  m.update(0.0, reading(0.0, HealthSensor::kTransOil, 118.24));
  EXPECT_EQ(health_summary(m.status(), &state), "derating: transmission_oil 118.2 C");
  EXPECT_EQ(state, "derating");
  m.update(1.0, reading(1.0, HealthSensor::kBrakeR, 401.0));
  EXPECT_EQ(health_summary(m.status(), &state), "stop: brake_r 401.0 C");
  EXPECT_EQ(state, "stop");
}

}  // namespace
}  // namespace vcm::app
