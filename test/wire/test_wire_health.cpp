// The health monitor across the wire: the simulated vehicle's temperatures reach `vcm drive` in
// their CAN frames, which derates and, past a limit, holds with the reason.
#include <cmath>

#include "wire_fixture.hpp"

namespace vcm::testing {
namespace {

// 50 m straight on gravel in 65 deg C air with the transmission oil starting at `oil` deg C.
std::string hot_straight(double oil) {
  return std::string(R"(name: wire_hot
seed: 3
duration_s: 40
world:
  size_m: [200, 100]
  ambient_c: 65
  terrain: {default: gravel, regions: []}
  hills: []
  obstacles: []
start: {x: 20, y: 50, yaw_deg: 0}
thermal:
  initial_c: {transmission_oil: )") +
         std::to_string(oil) + R"(}
mission:
  behavior: waypoints
  waypoints: [[70, 50]]
  speed_mps: 5.0
  goal_tolerance_m: 2.0
)";
}

TEST_F(WireTest, TemperaturesCrossTheWireAndDerateTheMission) {
  write("m.yaml", hot_straight(120.0));  // half way from derating to the limit
  Child veh = vehicle("m.yaml");
  Child drv = drive("m.yaml");
  ASSERT_EQ(drv.wait(45.0), 0) << drv.err();
  ASSERT_EQ(veh.wait(10.0), 0) << veh.err();
  const nlohmann::json vs = read_json(dir_ / "veh/summary.json");
  const nlohmann::json ds = read_json(dir_ / "drv/drive.json");
  EXPECT_TRUE(vs["completed"].get<bool>()) << vs.dump(2);
  EXPECT_TRUE(vs["derating_s"].is_null());  // the monitor runs in the module
  ASSERT_TRUE(vs["temp_max_c"]["transmission_oil"].is_number()) << vs.dump(2);
  EXPECT_GE(vs["temp_max_c"]["transmission_oil"].get<double>(), 119.0);
  EXPECT_TRUE(vs["temp_max_c"]["computer"].is_null());
  EXPECT_GT(ds["derating_s"].get<double>(), 5.0) << ds.dump(2);
  EXPECT_EQ(ds["health_stops"], 0);
  ASSERT_FALSE(ds["health_events"].empty()) << ds.dump(2);
  EXPECT_NE(ds["health_events"][0]["event"].get<std::string>().find("transmission_oil"),
            std::string::npos);
  EXPECT_TRUE(ds["computer_temp"].is_string());
  // The derated limit held: 20 km/h x the factor at 120 C (0.65) is 3.6 m/s, the governor's
  // margin and its lag on top.
  EXPECT_LT(ds["speed_max_mps"].get<double>(), 5.56 * 0.66 + 0.6) << ds.dump(2);
}

TEST_F(WireTest, ATemperaturePastItsLimitHoldsWithTheReason) {
  write("m.yaml", hot_straight(126.0));
  Child veh = vehicle("m.yaml");
  Child drv = drive("m.yaml");
  // The module holds (no auto-resume on the vehicle) until told to stop.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  bool held = false;
  while (!held && std::chrono::steady_clock::now() < deadline) {
    usleep(500000);
    if (!std::filesystem::exists(dir_ / "drv/log.csv")) continue;
    const Csv log = read_csv(dir_ / "drv/log.csv");
    for (size_t i = 0; i < log.rows.size() && !held; ++i) {
      held = log.str(i, "mode") == "HOLD" &&
             log.str(i, "event").find("health: transmission_oil") != std::string::npos;
    }
  }
  drv.signal(SIGTERM);
  ASSERT_EQ(drv.wait(20.0), 0) << drv.err();
  veh.signal(SIGTERM);
  ASSERT_EQ(veh.wait(10.0), 0) << veh.err();
  EXPECT_TRUE(held) << "no HOLD with the health reason in log.csv";
  const nlohmann::json ds = read_json(dir_ / "drv/drive.json");
  EXPECT_GE(ds["health_stops"].get<int>(), 1) << ds.dump(2);
  const nlohmann::json vs = read_json(dir_ / "veh/summary.json");
  EXPECT_LT(vs["distance_m"].get<double>(), 5.0) << "held within the first reading";
}

}  // namespace
}  // namespace vcm::testing
