// A 90-degree corner on mud with `--controller mpc --solver ipopt`, in process: the MPC takes it
// while moving. Criteria (from the true state in log.csv, dt = 0.05 s): the mission completes;
// "pivoting" (|vx| < 0.3 m/s while |wz| > 0.1 rad/s) lasts at most 0.5 s; standing still
// (|vx| < 0.3 m/s once the vehicle has first reached 1 m/s, to the end) at most 0.5 s (on mud a
// stopped vehicle that tries to pivot hardly turns: the driven track spins); fallback steps at
// most 10 % of all steps. With the two corner terms off (the MPC before them) the same mission
// stalls at the corner, which the second test shows, so the criteria can fail.
//
// The budget is raised (budget_fraction 20 in a copy of config/) so that the result does not
// depend on the machine's load.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "vcm/app/runtime.hpp"
#include "vcm/app/scenario.hpp"

namespace vcm::app {
namespace {

namespace fs = std::filesystem;

// Sandy loam for the first 22 m (the start, where a track on mud would spin up), then mud: a
// 47 m straight at 4 m/s, a 90-degree left corner, 50 m north.
const char* kMudCorner =
    "name: mud_corner\nseed: 1\nduration_s: 60\n"
    "world: {size_m: [100, 100], terrain: {default: mud, regions: [{soil: sandy_loam, "
    "polygon: [[0, 0], [22, 0], [22, 40], [0, 40]]}]}, hills: [], obstacles: []}\n"
    "start: {x: 8, y: 20, yaw_deg: 0}\n"
    "mission: {behavior: path, waypoints: [[55, 20], [55, 70]], speed_mps: 4.0, "
    "goal_tolerance_m: 2.0}\n";

struct CornerRun {
  Summary summary;
  int steps = 0;
  double pivot_s = 0.0;  ///< |vx| < 0.3 m/s while |wz| > 0.1 rad/s
  double stand_s = 0.0;  ///< |vx| < 0.3 m/s after first reaching 1 m/s
};

class MpcCorner : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("vcm_mpc_corner_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    cfg_ = dir_ / "cfg";
    fs::copy(VCM_SOURCE_DIR "/config", cfg_, fs::copy_options::recursive);
    ::setenv("VCM_CONFIG_DIR", cfg_.string().c_str(), 1);
    edit_mpc_yaml("budget_fraction", "20.0");
  }
  void TearDown() override {
    ::unsetenv("VCM_CONFIG_DIR");
    fs::remove_all(dir_);
  }
  // Replaces the value of a top-level key of the copied mpc.yaml.
  void edit_mpc_yaml(const std::string& key, const std::string& value) const {
    const fs::path f = cfg_ / "controllers" / "mpc.yaml";
    std::stringstream ss;
    ss << std::ifstream(f).rdbuf();
    const std::string text = ss.str();
    const std::regex re("(^|\n)" + key + ":[^\n#]*");
    ASSERT_TRUE(std::regex_search(text, re)) << key;
    std::ofstream(f) << std::regex_replace(text, re, "$1" + key + ": " + value + " ");
  }
  CornerRun run() const {
    RunOptions o;
    o.controller = "mpc";
    o.solver = "ipopt";
    o.out_dir = (dir_ / "out").string();
    CornerRun r;
    r.summary = run_mission(load_scenario_string(kMudCorner, "mud_corner"), o);
    std::ifstream log(dir_ / "out" / "log.csv");
    std::string line;
    std::getline(log, line);
    std::vector<std::string> head;
    {
      std::stringstream hs(line);
      for (std::string c; std::getline(hs, c, ',');) head.push_back(c);
    }
    auto col = [&](const char* name) {
      for (size_t i = 0; i < head.size(); ++i) {
        if (head[i] == name) return i;
      }
      ADD_FAILURE() << "no column " << name;
      return size_t{0};
    };
    const size_t ivx = col("vx"), iwz = col("wz");
    bool moving = false;
    while (std::getline(log, line)) {
      std::vector<std::string> f;
      std::stringstream ls(line);
      for (std::string c; std::getline(ls, c, ',');) f.push_back(c);
      if (f.size() <= std::max(ivx, iwz)) continue;
      ++r.steps;
      const double vx = std::stod(f[ivx]), wz = std::stod(f[iwz]);
      if (std::abs(vx) < 0.3 && std::abs(wz) > 0.1) r.pivot_s += 0.05;
      moving = moving || std::abs(vx) > 1.0;
      if (moving && std::abs(vx) < 0.3) r.stand_s += 0.05;
    }
    return r;
  }
  fs::path dir_, cfg_;
};

TEST_F(MpcCorner, OnMudTheCornerIsTakenWhileMoving) {
  const CornerRun r = run();
  const Summary& s = r.summary;
  std::printf("mpc: completed %d in %.1f s, pivot %.2f s, standing %.2f s, fallbacks %d of %d\n",
              s.completed, s.sim_time_s, r.pivot_s, r.stand_s, s.fallbacks, r.steps);
  ASSERT_GT(r.steps, 100);
  EXPECT_TRUE(s.completed) << s.reason;
  EXPECT_LE(r.pivot_s, 0.5);
  EXPECT_LE(r.stand_s, 0.5);
  EXPECT_LE(s.fallbacks, 0.10 * r.steps);
}

TEST_F(MpcCorner, WithoutTheCornerTermsTheMpcStallsAtTheCorner) {
  edit_mpc_yaml("w_turn_limit", "0.0");
  edit_mpc_yaml("w_speed_floor", "0.0");
  const CornerRun r = run();
  const Summary& s = r.summary;
  std::printf(
      "mpc without the corner terms: completed %d in %.1f s, pivot %.2f s, "
      "standing %.2f s, fallbacks %d of %d\n",
      s.completed, s.sim_time_s, r.pivot_s, r.stand_s, s.fallbacks, r.steps);
  EXPECT_GT(r.stand_s, 5.0);
  EXPECT_GT(s.fallbacks, 0.10 * r.steps);
}

}  // namespace
}  // namespace vcm::app
