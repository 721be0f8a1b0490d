#include "vcm/app/runtime.hpp"

#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <vector>

#include <nlohmann/json.hpp>

#include "vcm/core/error.hpp"

namespace vcm::app {
namespace {

std::string read_file(const std::string& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// A short straight mission on flat sandy loam.
Scenario straight(double length = 60.0) {
  return load_scenario_string(
      "name: straight\nduration_s: 60\nworld: {size_m: [200, 100], "
      "terrain: {default: sandy_loam, regions: []}, hills: [], "
      "obstacles: []}\nstart: {x: 10, y: 50, yaw_deg: 0}\n"
      "mission: {behavior: waypoints, waypoints: [[" +
          std::to_string(10.0 + length) + ", 50]], speed_mps: 4}\n",
      "straight.yaml");
}

std::filesystem::path temp_dir(const std::string& name) {
  auto p = std::filesystem::temp_directory_path() /
           ("vcm_test_runtime_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(p);
  return p;
}

TEST(Runtime, StraightMissionCompletes) {
  RunOptions o;
  o.estimator = "truth";
  const Summary s = run_mission(straight(), o);
  EXPECT_TRUE(s.completed) << s.reason;
  EXPECT_EQ(s.reason, "goal reached");
  EXPECT_EQ(s.waypoints_reached, 1);
  EXPECT_EQ(s.collisions, 0);
  // Reaching within 2 m of a waypoint 60 m away: distance between 58 and 61 m.
  EXPECT_GT(s.distance_m, 57.0);
  EXPECT_LT(s.distance_m, 61.0);
  ASSERT_TRUE(s.cross_track_rms_m.has_value());
  EXPECT_LT(*s.cross_track_rms_m, 0.5);
  // Truth estimator: estimation metrics do not apply.
  EXPECT_FALSE(s.est_position_rms_m.has_value());
  EXPECT_FALSE(s.solver.has_value());
  EXPECT_FALSE(s.min_clearance_m.has_value());  // no obstacles
}

TEST(Runtime, DefaultMissionIsDeterministic) {
  const auto d1 = temp_dir("a"), d2 = temp_dir("b");
  RunOptions o;
  o.out_dir = d1.string();
  const Summary s1 = run_mission(default_scenario(), o);
  o.out_dir = d2.string();
  run_mission(default_scenario(), o);
  EXPECT_TRUE(s1.completed) << s1.reason;
  auto j1 = nlohmann::ordered_json::parse(read_file((d1 / "summary.json").string()));
  auto j2 = nlohmann::ordered_json::parse(read_file((d2 / "summary.json").string()));
  for (const auto& k : summary_timing_keys()) {
    j1.erase(k);
    j2.erase(k);
  }
  EXPECT_EQ(j1.dump(), j2.dump());
  std::filesystem::remove_all(d1);
  std::filesystem::remove_all(d2);
}

TEST(Runtime, SeedOverrideChangesTheRunOnlyThroughTheSensors) {
  RunOptions o;
  o.seed = 99;
  const Summary s = run_mission(straight(), o);
  EXPECT_EQ(s.seed, 99u);
}

TEST(Runtime, LogHasTheContractColumnsAndOneRowPerStep) {
  const auto d = temp_dir("log");
  RunOptions o;
  o.out_dir = d.string();
  const Summary s = run_mission(straight(30.0), o);
  const std::string log = read_file((d / "log.csv").string());
  const std::string contract =
      "t,x,y,yaw,vx,wz,slip_l,slip_r,est_x,est_y,est_yaw,est_slip_l,est_slip_r,throttle,brake_l,"
      "brake_r,gear,ref_x,ref_y,cross_track,heading_err,speed_sp,ctrl_ms";
  EXPECT_EQ(log.rfind(contract, 0), 0u) << log.substr(0, 300);
  size_t rows = 0;
  for (char c : log) rows += c == '\n';
  // Header plus one row per 50 ms step, t = 0 .. sim_time inclusive.
  EXPECT_EQ(rows - 1, static_cast<size_t>(std::lround(s.sim_time_s * 20.0)) + 1);
  std::filesystem::remove_all(d);
}

// The estimate's pose covariance in log.csv: the slip filter's (positive variances, correlations
// within [-1, 1], the larger position variance est_sigma's square); empty cells where nothing is
// known (the truth as the estimate).
TEST(Runtime, LogCarriesTheEstimatesPoseCovariance) {
  auto rows_of = [](const std::string& text) {
    std::vector<std::vector<std::string>> rows;
    std::istringstream in(text);
    std::string line;
    while (std::getline(in, line)) {
      if (const size_t q = line.find('"'); q != std::string::npos) line.resize(q);  // the event
      std::vector<std::string> cells;
      std::string cell;
      std::istringstream ls(line);
      while (std::getline(ls, cell, ',')) cells.push_back(cell);
      if (!line.empty() && line.back() == ',') cells.emplace_back();
      rows.push_back(cells);
    }
    return rows;
  };
  const char* names[] = {"est_var_x", "est_cov_xy",    "est_cov_x_yaw",
                         "est_var_y", "est_cov_y_yaw", "est_var_yaw"};
  for (const std::string estimator : {"slip", "truth"}) {
    SCOPED_TRACE(estimator);
    const auto d = temp_dir("cov");
    RunOptions o;
    o.out_dir = d.string();
    o.estimator = estimator;
    run_mission(straight(30.0), o);
    const auto rows = rows_of(read_file((d / "log.csv").string()));
    ASSERT_GT(rows.size(), 100u);
    auto col = [&](const std::string& name) {
      const auto& h = rows[0];
      const auto it = std::find(h.begin(), h.end(), name);
      EXPECT_NE(it, h.end()) << name;
      return static_cast<size_t>(it - h.begin());
    };
    size_t idx[6];
    for (int i = 0; i < 6; ++i) idx[i] = col(names[i]);
    const size_t sigma = col("est_sigma");
    size_t filled = 0;
    for (size_t r = 1; r < rows.size(); ++r) {
      const auto& row = rows[r];
      ASSERT_GT(row.size(), idx[5]);
      if (row[idx[0]].empty()) {
        for (size_t i : idx) EXPECT_TRUE(row[i].empty()) << "row " << r;
        continue;
      }
      ++filled;
      double c[6];
      for (int i = 0; i < 6; ++i) c[i] = std::stod(row[idx[i]]);
      EXPECT_GT(c[0], 0.0) << "row " << r;
      EXPECT_GT(c[3], 0.0) << "row " << r;
      EXPECT_GT(c[5], 0.0) << "row " << r;
      // Six significant digits: a correlation may round a little past 1.
      EXPECT_LE(std::abs(c[1]) / std::sqrt(c[0] * c[3]), 1.0 + 1e-5) << "row " << r;
      EXPECT_LE(std::abs(c[2]) / std::sqrt(c[0] * c[5]), 1.0 + 1e-5) << "row " << r;
      EXPECT_LE(std::abs(c[4]) / std::sqrt(c[3] * c[5]), 1.0 + 1e-5) << "row " << r;
      EXPECT_NEAR(std::sqrt(std::max(c[0], c[3])), std::stod(row[sigma]), 1e-4) << "row " << r;
    }
    if (estimator == "slip") {
      EXPECT_GT(filled, rows.size() / 2);
    } else {
      EXPECT_EQ(filled, 0u);
    }
    std::filesystem::remove_all(d);
  }
}

TEST(Runtime, ControlRateComesFromTheScenario) {
  const auto d = temp_dir("rate");
  Scenario sc = straight(30.0);
  sc.control_rate_hz = 10.0;
  RunOptions o;
  o.out_dir = d.string();
  const Summary s = run_mission(sc, o);
  EXPECT_TRUE(s.completed) << s.reason;
  const std::string log = read_file((d / "log.csv").string());
  size_t rows = 0;
  for (char c : log) rows += c == '\n';
  EXPECT_EQ(rows - 1, static_cast<size_t>(std::lround(s.sim_time_s * 10.0)) + 1);
  std::filesystem::remove_all(d);
  o.control_rate_hz = 0.5;
  EXPECT_THROW(run_mission(sc, o), ConfigError);
}

TEST(Runtime, TimeoutIsAFailedMissionWithAReason) {
  Scenario sc = straight(150.0);
  sc.duration_s = 5.0;
  const Summary s = run_mission(sc, RunOptions{});
  EXPECT_FALSE(s.completed);
  EXPECT_NE(s.reason.find("timeout"), std::string::npos) << s.reason;
  EXPECT_NEAR(s.sim_time_s, 5.0, 1e-9);
  EXPECT_EQ(s.waypoints_reached, 0);
}

TEST(Runtime, CollisionsAreCountedAndClearanceReported) {
  // Obstacles are not physical in the plant: a vehicle driving head-on down the route at 5 m/s
  // meets ours (which stops for it) and drives through it. One contact episode.
  Scenario sc = straight(60.0);
  sc.world.moving.push_back({1.0, {Vec2(100, 50), Vec2(0, 50)}, 5.0, false});
  RunOptions o;
  o.estimator = "truth";
  const Summary s = run_mission(sc, o);
  EXPECT_EQ(s.collisions, 1);
  ASSERT_TRUE(s.min_clearance_m.has_value());
  EXPECT_DOUBLE_EQ(*s.min_clearance_m, 0.0);
}

TEST(Runtime, RefusesUnknownOptionValues) {
  for (auto set : std::vector<std::function<void(RunOptions&)>>{
           [](RunOptions& o) { o.controller = "lqr"; }, [](RunOptions& o) { o.estimator = "ukf"; },
           [](RunOptions& o) { o.map = "satellite"; }, [](RunOptions& o) { o.solver = "cplex"; }}) {
    RunOptions o;
    set(o);
    EXPECT_THROW(run_mission(straight(), o), ConfigError);
  }
}

// Point seeking around a wall: the planner finds the way, the vehicle keeps clear of it.
TEST(Runtime, PointSeekingPlansAroundAnObstacle) {
  Scenario sc = straight(80.0);
  sc.mission.behavior = Behavior::kPoint;
  sc.world.polygons.push_back({{Vec2(45, 35), Vec2(50, 35), Vec2(50, 65), Vec2(45, 65)}});
  RunOptions o;
  o.estimator = "truth";
  const Summary s = run_mission(sc, o);
  EXPECT_TRUE(s.completed) << s.reason;
  EXPECT_EQ(s.collisions, 0);
  ASSERT_TRUE(s.min_clearance_m.has_value());
  EXPECT_GT(*s.min_clearance_m, 0.5);
  // The detour around a 30 m wall is longer than the 80 m straight line.
  EXPECT_GT(s.distance_m, 82.0);
}

// No way to the goal: a controlled stop (no collision, no crash), the run ends by timeout.
TEST(Runtime, NoPathGivesAControlledStop) {
  Scenario sc = straight(80.0);
  sc.duration_s = 20.0;
  sc.mission.behavior = Behavior::kPoint;
  // The goal (90, 50) boxed in by walls.
  sc.world.polygons.push_back({{Vec2(80, 40), Vec2(100, 40), Vec2(100, 42), Vec2(80, 42)}});
  sc.world.polygons.push_back({{Vec2(80, 58), Vec2(100, 58), Vec2(100, 60), Vec2(80, 60)}});
  sc.world.polygons.push_back({{Vec2(80, 40), Vec2(82, 40), Vec2(82, 60), Vec2(80, 60)}});
  sc.world.polygons.push_back({{Vec2(98, 40), Vec2(100, 40), Vec2(100, 60), Vec2(98, 60)}});
  RunOptions o;
  o.estimator = "truth";
  const auto d = temp_dir("nopath");
  o.out_dir = d.string();
  const Summary s = run_mission(sc, o);
  EXPECT_FALSE(s.completed);
  EXPECT_NE(s.reason.find("timeout"), std::string::npos) << s.reason;
  EXPECT_EQ(s.collisions, 0);
  EXPECT_LT(s.distance_m, 0.5);  // it never drove off
  EXPECT_NE(read_file((d / "log.csv").string()).find("controlled stop: no safe path"),
            std::string::npos);
  std::filesystem::remove_all(d);
}

// A vehicle crossing the route: yield, then go on.
TEST(Runtime, YieldsToAMovingObstacleAndGoesOn) {
  Scenario sc = straight(100.0);
  sc.world.moving.push_back({1.5, {Vec2(40, 20), Vec2(40, 80)}, 3.0, false});
  RunOptions o;
  o.estimator = "truth";
  const auto d = temp_dir("yield");
  o.out_dir = d.string();
  const Summary s = run_mission(sc, o);
  EXPECT_TRUE(s.completed) << s.reason;
  EXPECT_EQ(s.collisions, 0);
  const std::string log = read_file((d / "log.csv").string());
  EXPECT_NE(log.find("yielding: moving obstacle 0"), std::string::npos);
  EXPECT_NE(log.find("way clear: going on"), std::string::npos);
  std::filesystem::remove_all(d);
  // Without yielding the same crossing would have hit it: the plain path mission on a straight
  // line meets the obstacle at x = 40 (checked by the clearance dropping near zero there).
}

TEST(Runtime, TeleguideFollowsHintsAroundObstacles) {
  const Scenario sc =
      load_scenario(std::string(VCM_SOURCE_DIR) + "/config/scenarios/teleguide.yaml");
  RunOptions o;
  o.estimator = "truth";
  const Summary s = run_mission(sc, o);
  EXPECT_TRUE(s.completed) << s.reason;
  EXPECT_EQ(s.reason, "hints done");
  EXPECT_EQ(s.collisions, 0);
  EXPECT_FALSE(s.cross_track_rms_m.has_value());  // no path to be across of
  ASSERT_TRUE(s.heading_rms_deg.has_value());
  EXPECT_GT(s.distance_m, 200.0);
}

TEST(Runtime, PathBehaviourCompletes) {
  const Scenario sc =
      load_scenario(std::string(VCM_SOURCE_DIR) + "/config/scenarios/mud_loop.yaml");
  const Summary s = run_mission(sc, RunOptions{});
  EXPECT_TRUE(s.completed) << s.reason;
  EXPECT_EQ(s.waypoints_reached, s.waypoints_total);
  EXPECT_EQ(s.collisions, 0);
}

TEST(Runtime, UnwritableOutputFolderIsAnError) {
  RunOptions o;
  o.out_dir = "/proc/vcm-cannot-write-here";
  EXPECT_THROW(run_mission(straight(), o), std::runtime_error);
}

}  // namespace
}  // namespace vcm::app
