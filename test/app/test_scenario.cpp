#include "vcm/app/scenario.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <string>

#include "vcm/app/mission_file.hpp"
#include "vcm/core/error.hpp"
#include "vcm/core/units.hpp"

namespace vcm::app {
namespace {

// Expects a ConfigError whose message contains every fragment.
void expect_config_error(const std::string& yaml, const std::vector<std::string>& fragments) {
  try {
    load_scenario_string(yaml, "test.yaml");
    FAIL() << "no error for:\n" << yaml;
  } catch (const ConfigError& e) {
    const std::string msg = e.what();
    for (const std::string& f : fragments) {
      EXPECT_NE(msg.find(f), std::string::npos) << "message '" << msg << "' lacks '" << f << "'";
    }
  }
}

TEST(Scenario, DefaultMatchesTheConfigFile) {
  const Scenario d = default_scenario();
  const Scenario f = load_scenario(std::string(VCM_SOURCE_DIR) + "/config/scenarios/default.yaml");
  EXPECT_EQ(d.name, "default");
  EXPECT_EQ(f.name, d.name);
  EXPECT_EQ(f.seed, d.seed);
  EXPECT_EQ(f.mission.waypoints.size(), d.mission.waypoints.size());
  EXPECT_EQ(f.world.circles.size(), d.world.circles.size());
  EXPECT_EQ(f.world.regions.size(), d.world.regions.size());
  EXPECT_GE(d.world.hills.size(), 1u);
  EXPECT_GE(d.world.circles.size(), 3u);
  EXPECT_GE(d.world.regions.size(), 2u);
}

TEST(Scenario, EmptyFileIsTheDefault) {
  const Scenario s = load_scenario_string("", "empty.yaml");
  const Scenario d = default_scenario();
  EXPECT_EQ(s.name, d.name);
  EXPECT_EQ(s.mission.waypoints.size(), d.mission.waypoints.size());
  EXPECT_EQ(s.source, "empty.yaml");
}

TEST(Scenario, OverridesOnTopOfTheDefault) {
  const Scenario s = load_scenario_string(R"(
name: custom
seed: 42
duration_s: 99
start: {x: 5, y: 6, yaw_deg: 90}
mission:
  behavior: path
  waypoints: [[50, 6], [50, 50]]
  speed_mps: 3.5
  goal_tolerance_m: 1.5
sensors:
  gnss: {rate_hz: 5, fix: rtk, outages: [[10, 20], [30, 31]]}
  imu: {rate_hz: 200}
  encoders: {rate_hz: 25}
)",
                                          "custom.yaml");
  EXPECT_EQ(s.name, "custom");
  EXPECT_EQ(s.seed, 42u);
  EXPECT_DOUBLE_EQ(s.duration_s, 99.0);
  EXPECT_DOUBLE_EQ(s.control_rate_hz, 20.0);
  EXPECT_DOUBLE_EQ(s.start.x, 5.0);
  EXPECT_NEAR(s.start.yaw, kPi / 2, 1e-12);
  EXPECT_EQ(s.mission.behavior, Behavior::kPath);
  ASSERT_EQ(s.mission.waypoints.size(), 2u);
  EXPECT_DOUBLE_EQ(s.mission.waypoints[1].y(), 50.0);
  EXPECT_DOUBLE_EQ(s.mission.speed_mps, 3.5);
  EXPECT_DOUBLE_EQ(s.mission.goal_tolerance_m, 1.5);
  EXPECT_DOUBLE_EQ(s.gnss.rate_hz, 5.0);
  EXPECT_EQ(s.gnss.fix, FixKind::kRtkFixed);
  // The fix kind without sigma_m sets the fix kind's default error.
  EXPECT_DOUBLE_EQ(s.gnss.sigma_m, sim::default_sigma_for_fix(FixKind::kRtkFixed));
  ASSERT_EQ(s.gnss.outages.size(), 2u);
  EXPECT_DOUBLE_EQ(s.gnss.outages[1].first, 30.0);
  EXPECT_DOUBLE_EQ(s.imu.rate_hz, 200.0);
  EXPECT_DOUBLE_EQ(s.encoders.rate_hz, 25.0);
  // Untouched keys keep the default's values.
  EXPECT_EQ(s.world.circles.size(), default_scenario().world.circles.size());
}

TEST(Scenario, WorldObstaclesOfEveryKind) {
  const Scenario s = load_scenario_string(R"(
world:
  size_m: [100, 80]
  terrain: {default: asphalt, regions: [{soil: mud, polygon: [[0, 0], [10, 0], [10, 10]]}]}
  hills: [{x: 50, y: 40, height_m: 3, radius_m: 20}]
  obstacles:
    - {x: 20, y: 30, radius_m: 1.5}
    - {polygon: [[60, 60], [70, 60], [70, 70]]}
    - {radius_m: 1.0, path: [[10, 70], [90, 70]], speed_mps: 2, loop: false}
start: {x: 5, y: 5}
mission: {waypoints: [[90, 10]]}
)",
                                          "w.yaml");
  EXPECT_DOUBLE_EQ(s.world.size_m.x(), 100.0);
  EXPECT_EQ(s.world.default_soil, "asphalt");
  ASSERT_EQ(s.world.regions.size(), 1u);
  EXPECT_EQ(s.world.regions[0].soil, "mud");
  ASSERT_EQ(s.world.hills.size(), 1u);
  EXPECT_DOUBLE_EQ(s.world.hills[0].height_m, 3.0);
  ASSERT_EQ(s.world.circles.size(), 1u);
  EXPECT_DOUBLE_EQ(s.world.circles[0].radius_m, 1.5);
  ASSERT_EQ(s.world.polygons.size(), 1u);
  EXPECT_EQ(s.world.polygons[0].polygon.size(), 3u);
  ASSERT_EQ(s.world.moving.size(), 1u);
  EXPECT_FALSE(s.world.moving[0].loop);
  EXPECT_DOUBLE_EQ(s.world.moving[0].speed_mps, 2.0);
}

TEST(Scenario, VehicleOverrides) {
  const Scenario s = load_scenario_string("vehicle: {mass_kg: 12000}\n", "v.yaml");
  EXPECT_DOUBLE_EQ(s.vehicle.mass_kg, 12000.0);
  EXPECT_DOUBLE_EQ(s.vehicle.track_gauge_m, sim::vehicle_preset("tracked_15t").track_gauge_m);
  expect_config_error("vehicle: {mass_kgg: 1}\n", {"test.yaml:1", "vehicle.mass_kgg"});
}

TEST(Scenario, UnknownKeysNameFileLineAndKey) {
  expect_config_error("name: x\nbogus: 1\n", {"test.yaml:2", "bogus"});
  expect_config_error("mission:\n  speed_mps: 2\n  speeed: 3\n", {"test.yaml:3", "mission.speeed"});
  expect_config_error("world:\n  obstacles:\n    - {x: 1, y: 2, radius_m: 1, colour: red}\n",
                      {"test.yaml:3", "world.obstacles[0].colour"});
  expect_config_error("sensors:\n  gnss: {rate_hz: 10, rate: 3}\n",
                      {"test.yaml:2", "sensors.gnss.rate"});
  expect_config_error("start: {x: 1, y: 2, yaw: 3}\n", {"test.yaml:1", "start.yaw"});
}

TEST(Scenario, WrongTypesAndValues) {
  expect_config_error("duration_s: ten\n", {"test.yaml:1", "duration_s", "number"});
  expect_config_error("duration_s: -5\n", {"test.yaml:1", "duration_s", "> 0"});
  expect_config_error("mission: {waypoints: [[1, 2, 3]]}\n",
                      {"test.yaml:1", "mission.waypoints[0]"});
  expect_config_error("mission: {behavior: wander}\n", {"test.yaml:1", "wander", "waypoints"});
  expect_config_error("world: {terrain: {default: lava}}\n", {"test.yaml:1", "lava", "mud"});
  expect_config_error("sensors: {gnss: {fix: dgpss}}\n", {"test.yaml:1", "dgpss", "rtk"});
  expect_config_error("sensors: {gnss: {outages: [[5, 2]]}}\n", {"test.yaml:1", "t0 < t1"});
  expect_config_error("sensors: {gnss: {rate_hz: 0}}\n", {"test.yaml", "rate_hz"});
  expect_config_error("seed: -1\n", {"test.yaml:1", "seed"});
  expect_config_error("control_rate_hz: 0.5\n", {"test.yaml:1", "control_rate_hz"});
  expect_config_error("mission: {waypoints: [[1000, 10]]}\n", {"test.yaml", "outside the world"});
  expect_config_error("start: {x: -1}\n", {"test.yaml", "start"});
  expect_config_error("mission: {waypoints: []}\n", {"test.yaml", "needs at least one waypoint"});
  expect_config_error("world: {obstacles: [{polygon: [[0, 0], [1, 1]]}]}\n",
                      {"test.yaml:1", "3 points"});
}

TEST(Scenario, PayloadsAreReadAndCheckedWithFileAndLine) {
  EXPECT_FALSE(load_scenario_string("name: x\n", "test.yaml").payloads);
  const Scenario s = load_scenario_string(
      "payloads:\n"
      "  pan_tilt: {pan_max_deg: 120, max_rate_dps: 45}\n"
      "  loads:\n"
      "    - {name: mast_light, current_a: 2.0, limit_a: 5.0, on: true, faults: [[10, 12, 8]]}\n"
      "    - {name: winch, current_a: 10, limit_a: 30, trip_s: 0.1}\n",
      "test.yaml");
  ASSERT_TRUE(s.payloads);
  EXPECT_DOUBLE_EQ(s.payloads->pan_tilt.pan_max_deg, 120.0);
  EXPECT_DOUBLE_EQ(s.payloads->pan_tilt.pan_min_deg, -170.0);
  EXPECT_DOUBLE_EQ(s.payloads->pan_tilt.max_rate_dps, 45.0);
  ASSERT_EQ(s.payloads->loads.size(), 2u);
  EXPECT_EQ(s.payloads->loads[0].name, "mast_light");
  EXPECT_TRUE(s.payloads->loads[0].on);
  ASSERT_EQ(s.payloads->loads[0].faults.size(), 1u);
  EXPECT_DOUBLE_EQ(s.payloads->loads[0].faults[0].t1, 12.0);
  EXPECT_DOUBLE_EQ(s.payloads->loads[0].faults[0].current_a, 8.0);
  EXPECT_DOUBLE_EQ(s.payloads->loads[1].trip_s, 0.1);
  EXPECT_FALSE(s.payloads->loads[1].on);
  expect_config_error("payloads:\n  mast: 1\n", {"test.yaml:2", "payloads.mast"});
  expect_config_error("payloads:\n  pan_tilt: {pan_max_deg: 120, yaw: 1}\n",
                      {"test.yaml:2", "payloads.pan_tilt.yaw"});
  expect_config_error("payloads:\n  pan_tilt:\n    tilt_max_deg: 100\n",
                      {"test.yaml:3", "payloads.pan_tilt.tilt_max_deg", "[0, 90]"});
  expect_config_error("payloads:\n  loads:\n    - {name: light, amps: 2}\n",
                      {"test.yaml:3", "payloads.loads[0].amps"});
  expect_config_error("payloads:\n  loads:\n    - {name: Light}\n",
                      {"test.yaml:3", "payloads.loads[0].name", "[a-z0-9_]"});
  expect_config_error("payloads:\n  loads:\n    - {name: l, current_a: 6, limit_a: 5}\n",
                      {"test.yaml:3", "payloads.loads[0].current_a", "below limit_a"});
  expect_config_error("payloads:\n  loads:\n    - {name: l, faults: [[5, 2, 8]]}\n",
                      {"test.yaml:3", "payloads.loads[0].faults", "t0 < t1"});
  expect_config_error("payloads:\n  loads:\n    - {name: l, faults: [[5, 8]]}\n",
                      {"test.yaml:3", "payloads.loads[0].faults[0]"});
  expect_config_error("payloads:\n  loads:\n    - {name: l}\n    - {name: l}\n",
                      {"test.yaml", "appears twice"});
  expect_config_error("payloads:\n  loads: {name: l}\n", {"test.yaml:2", "expected a list"});
}

TEST(Scenario, MalformedYamlNamesFileAndLine) {
  expect_config_error("name: x\nmission: {speed_mps: 3\n", {"test.yaml:", "syntax"});
  try {
    load_scenario("/nonexistent/vcm/scenario.yaml");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/vcm/scenario.yaml"), std::string::npos);
  }
}

TEST(Scenario, SpeedIsCappedAtTheSemiAutonomousLimit) {
  const Scenario s = load_scenario_string("mission: {speed_mps: 12}\n", "fast.yaml");
  EXPECT_NEAR(s.mission.speed_mps, 20.0 / 3.6, 1e-12);
}

TEST(Scenario, HintsInDegrees) {
  const Scenario s = load_scenario_string(
      "mission: {behavior: teleguide, hints: [[0, 90, 2], [10, -45, 3]]}\n", "tg.yaml");
  ASSERT_EQ(s.mission.hints.size(), 2u);
  EXPECT_NEAR(s.mission.hints[0].heading, kPi / 2, 1e-12);
  EXPECT_NEAR(s.mission.hints[1].heading, -kPi / 4, 1e-12);
  EXPECT_DOUBLE_EQ(s.mission.hints[1].speed_mps, 3.0);
}

TEST(Scenario, HintsOutOfTimeOrderAreRefusedByTheScenarioAndTheMissionLoader) {
  const char* yaml = "mission: {behavior: teleguide, hints: [[0, 0, 4], [25, 45, 4], [4, 0, 4]]}\n";
  expect_config_error(yaml, {"test.yaml", "hints[2]", "time order"});
  const std::string path = ::testing::TempDir() + "/vcm_hints_order.yaml";
  std::ofstream(path) << yaml;
  try {
    load_mission_file(path);
    ADD_FAILURE() << "the mission file loader accepted hints out of time order";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("time order"), std::string::npos) << e.what();
  }
}

TEST(Scenario, ShippedScenariosLoad) {
  for (const char* name : {"default", "mud_loop", "sloped_traverse"}) {
    SCOPED_TRACE(name);
    const Scenario s =
        load_scenario(std::string(VCM_SOURCE_DIR) + "/config/scenarios/" + name + ".yaml");
    EXPECT_EQ(s.name, name);
    EXPECT_FALSE(s.mission.waypoints.empty());
  }
}

}  // namespace
}  // namespace vcm::app
