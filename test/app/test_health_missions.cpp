// The health monitor on missions in 65 deg C air (config/scenarios/health/): derating keeps a
// long climb and a long descent going without a stop; without it the climb stops to cool.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "vcm/app/health_monitor.hpp"
#include "vcm/app/runtime.hpp"
#include "vcm/core/error.hpp"

namespace vcm::app {
namespace {

using Rows = std::vector<std::map<std::string, std::string>>;

Rows read_csv(const std::string& path) {
  std::ifstream f(path);
  std::string line;
  std::getline(f, line);
  std::vector<std::string> head;
  std::stringstream hs(line);
  for (std::string c; std::getline(hs, c, ',');) head.push_back(c);
  Rows rows;
  while (std::getline(f, line)) {
    std::map<std::string, std::string> r;
    std::stringstream ls(line);
    std::string c;
    for (size_t i = 0; i < head.size() && std::getline(ls, c, ','); ++i) r[head[i]] = c;
    rows.push_back(std::move(r));
  }
  return rows;
}

double num(const std::map<std::string, std::string>& r, const std::string& k) {
  return std::stod(r.at(k));
}

std::string out_dir(const std::string& name) {
  const auto p = std::filesystem::temp_directory_path() / ("vcm_health_" + name);
  std::filesystem::remove_all(p);
  return p.string();
}

// True when some row's event names both.
bool event_says(const std::string& dir, const std::string& a, const std::string& b) {
  for (const auto& r : read_csv(dir + "/log.csv")) {
    if (r.count("event") && r.at("event").find(a) != std::string::npos &&
        r.at("event").find(b) != std::string::npos) {
      return true;
    }
  }
  return false;
}

Summary run(const std::string& scenario, const std::string& dir, const std::string& table = "") {
  RunOptions o;
  o.out_dir = dir;
  o.health_config = table;
  return run_mission(
      load_scenario(std::string(VCM_SOURCE_DIR) + "/config/scenarios/health/" + scenario + ".yaml"),
      o);
}

std::string table_without_derating() {
  const std::string p = (std::filesystem::temp_directory_path() / "vcm_health_off.yaml").string();
  std::ifstream in(std::string(VCM_SOURCE_DIR) + "/config/health/tracked_15t.yaml");
  std::stringstream ss;
  ss << in.rdbuf();
  std::string text = ss.str();
  const size_t at = text.find("derating: true");
  EXPECT_NE(at, std::string::npos);
  text.replace(at, 14, "derating: false");
  std::ofstream(p) << text;
  return p;
}

TEST(HealthMissions, AHotClimbDeratesAsTheTableSaysAndCompletesWithoutAStop) {
  const std::string dir = out_dir("climb");
  const Summary s = run("hot_climb", dir);
  EXPECT_TRUE(s.completed) << s.reason;
  ASSERT_TRUE(s.derating_s && s.health_stops);
  EXPECT_GT(*s.derating_s, 30.0);
  EXPECT_EQ(*s.health_stops, 0);
  const HealthThreshold th = default_health_table()[HealthSensor::kTransOil];
  const Rows rows = read_csv(dir + "/log.csv");
  double hottest = 0.0, lowest_factor = 1.0;
  bool derated_past_threshold = false;
  for (const auto& r : rows) {
    const double temp = num(r, "temp_trans_oil"), f = num(r, "speed_factor");
    hottest = std::max(hottest, temp);
    lowest_factor = std::min(lowest_factor, f);
    // While the oil rises past derate_c, the factor is at most the table's at that temperature.
    const double table_f =
        1.0 - (1.0 - th.speed_factor_at_limit) *
                  std::clamp((temp - th.derate_c) / (th.limit_c - th.derate_c), 0.0, 1.0);
    EXPECT_LE(f, table_f + 1e-3) << "t " << r.at("t");
    if (temp > th.derate_c + 1.0 && f < 1.0) derated_past_threshold = true;
  }
  EXPECT_TRUE(derated_past_threshold);
  EXPECT_GT(hottest, th.derate_c);
  EXPECT_LT(hottest, th.limit_c);
  EXPECT_LT(lowest_factor, 0.8);
  // The vehicle keeps to the derated limit (the governor's margin above it, for its lag).
  for (const auto& r : rows) {
    if (r.at("mode") != "AUTO") continue;
    EXPECT_LE(num(r, "vx"), kSemiAutonomousSpeedLimit * num(r, "speed_factor") + 0.6)
        << "t " << r.at("t");
  }
  // Cooling on the easier grade near the top, the limit comes back, with the hysteresis: after
  // the hottest moment the factor is never above the table's 4 C further down, and below the
  // table's own at some point (it lags the cooling).
  size_t peak = 0;
  for (size_t i = 0; i < rows.size(); ++i) {
    if (num(rows[i], "temp_trans_oil") >= hottest) peak = i;
  }
  auto table_at = [&](double temp) {
    return 1.0 - (1.0 - th.speed_factor_at_limit) *
                     std::clamp((temp - th.derate_c) / (th.limit_c - th.derate_c), 0.0, 1.0);
  };
  bool lagged = false;
  for (size_t i = peak; i < rows.size(); ++i) {
    const double temp = num(rows[i], "temp_trans_oil"), f = num(rows[i], "speed_factor");
    EXPECT_LE(f, table_at(temp - th.hysteresis_c) + 1e-3) << "t " << rows[i].at("t");
    if (f < table_at(temp) - 0.01) lagged = true;
  }
  EXPECT_TRUE(lagged);
  EXPECT_DOUBLE_EQ(num(rows.back(), "speed_factor"), 1.0);
  EXPECT_LT(num(rows.back(), "temp_trans_oil"), th.derate_c - th.hysteresis_c);
}

TEST(HealthMissions, TheSameClimbWithoutDeratingStopsToCool) {
  const std::string dir = out_dir("climb_off");
  const Summary s = run("hot_climb", dir, table_without_derating());
  ASSERT_TRUE(s.derating_s && s.health_stops);
  EXPECT_DOUBLE_EQ(*s.derating_s, 0.0);
  EXPECT_GE(*s.health_stops, 1);
  EXPECT_TRUE(event_says(dir, "transmission_oil", "at its limit"));
}

TEST(HealthMissions, ALongDescentIsSlowedBeforeTheBrakesOverheat) {
  const std::string dir = out_dir("descent");
  const Summary s = run("hot_descent", dir);
  EXPECT_TRUE(s.completed) << s.reason;
  ASSERT_TRUE(s.derating_s && s.health_stops);
  EXPECT_GT(*s.derating_s, 0.0);
  EXPECT_EQ(*s.health_stops, 0);
  const HealthThreshold th = default_health_table()[HealthSensor::kBrakeL];
  double hottest = 0.0;
  bool slowed = false;
  for (const auto& r : read_csv(dir + "/log.csv")) {
    const double b = std::max(num(r, "temp_brake_l"), num(r, "temp_brake_r"));
    hottest = std::max(hottest, b);
    if (b > th.derate_c && num(r, "speed_factor") < 1.0) slowed = true;
  }
  EXPECT_TRUE(slowed);
  EXPECT_GT(hottest, th.derate_c);
  EXPECT_LT(hottest, th.limit_c);
}

TEST(HealthMissions, TheSameDescentWithoutDeratingStopsForItsBrakes) {
  const std::string dir = out_dir("descent_off");
  const Summary s = run("hot_descent", dir, table_without_derating());
  ASSERT_TRUE(s.health_stops);
  EXPECT_GE(*s.health_stops, 1);
  EXPECT_TRUE(event_says(dir, "brake_", "at its limit 400.0 C"));
}

TEST(HealthMissions, ABadTableIsRefusedBeforeTheRun) {
  const std::string p = (std::filesystem::temp_directory_path() / "vcm_health_bad.yaml").string();
  std::ofstream(p) << "sensors:\n  coolant: {derate_c: 103, limit_c: 90}\n";
  RunOptions o;
  o.health_config = p;
  EXPECT_THROW(run_mission(default_scenario(), o), ConfigError);
}

}  // namespace
}  // namespace vcm::app
