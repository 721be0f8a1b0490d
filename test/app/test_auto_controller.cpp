// `--controller auto` end to end: a mission with many switches, through `vcm sim` and `vcm trial`.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "vcm_command.hpp"

namespace vcm {
namespace {

namespace fs = std::filesystem;
using vcm::testing::slurp;

class AutoController : public vcm::testing::VcmCommandTest {
 protected:
  void SetUp() override {
    VcmCommandTest::SetUp();
    cfg_ = dir_ / "cfg";
    fs::copy(VCM_SOURCE_DIR "/config", cfg_, fs::copy_options::recursive);
    ::setenv("VCM_CONFIG_DIR", cfg_.string().c_str(), 1);
  }
  void TearDown() override {
    ::unsetenv("VCM_CONFIG_DIR");
    VcmCommandTest::TearDown();
  }
  void table(const std::string& text) const {
    std::ofstream(cfg_ / "controllers" / "auto.yaml") << text;
  }
  fs::path cfg_;
};

// A zig-zag of short legs: the corners ahead and the speed change all the time.
const char* kZigZag =
    "name: zigzag\nseed: 3\nduration_s: 90\n"
    "world: {size_m: [130, 60], terrain: {default: sandy_loam, regions: []}, hills: [], "
    "obstacles: []}\n"
    "start: {x: 5, y: 20, yaw_deg: 0}\n"
    "mission: {behavior: waypoints, waypoints: [[25, 20], [40, 32], [60, 20], [75, 32], "
    "[95, 20], [110, 32]], speed_mps: 3.5, goal_tolerance_m: 2.5}\n";

// A table that switches among three candidates by the corner ahead and the speed.
const char* kChattyTable =
    "default: rule:pid\nmin_dwell_s: 1.0\nconfirm_s: 0.25\ntransfer_tau_s: 0.5\n"
    "rules:\n"
    "  - name: corner\n    use: mpc:ipopt\n"
    "    when: {turn_ahead_deg: {above: 30, release: 20}}\n"
    "  - name: fast\n    use: rule:sliding_mode\n"
    "    when: {speed_mps: {above: 3.0, release: 2.5}}\n";

std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> f;
  std::string cur;
  bool quoted = false;
  for (char c : line) {
    if (c == '"') {
      quoted = !quoted;
    } else if (c == ',' && !quoted) {
      f.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  f.push_back(cur);
  return f;
}

TEST_F(AutoController, EverySwitchOfAChattyMissionKeepsTheTransferBound) {
  write("z.yaml", kZigZag);
  table(kChattyTable);
  const auto r = run("sim --quiet --scenario z.yaml --controller auto --map truth --out z");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(slurp(dir_ / "z" / "summary.json"));
  EXPECT_TRUE(j["completed"].get<bool>()) << j.dump();
  EXPECT_EQ(j["collisions"].get<int>(), 0);
  EXPECT_EQ(j["controller"], "auto");
  ASSERT_TRUE(j["switches"].is_number()) << j.dump();
  const int switches = j["switches"].get<int>();
  EXPECT_GE(switches, 6) << "the table should switch at every corner";
  const double share = j["auto_mpc_share"].get<double>();
  EXPECT_GT(share, 0.05);
  EXPECT_LT(share, 0.95);

  // The log: one event per switch, and at each the bound of the transfer.
  std::istringstream log(slurp(dir_ / "z" / "log.csv"));
  std::string line;
  std::getline(log, line);
  const std::vector<std::string> head = split_csv(line);
  const auto col = [&](const char* name) {
    const auto it = std::find(head.begin(), head.end(), name);
    EXPECT_NE(it, head.end()) << name;
    return static_cast<size_t>(it - head.begin());
  };
  const size_t ct = col("throttle"), cl = col("brake_l"), cr = col("brake_r"), ce = col("event");
  std::vector<std::array<double, 3>> u;
  std::vector<size_t> at;  // rows of the switches
  const std::regex kSwitch("auto: [a-z_]+:[a-z_]+ -> ");
  while (std::getline(log, line)) {
    const std::vector<std::string> f = split_csv(line);
    ASSERT_GT(f.size(), ce);
    u.push_back({std::stod(f[ct]), std::stod(f[cl]), std::stod(f[cr])});
    if (std::regex_search(f[ce], kSwitch)) {
      at.push_back(u.size() - 1);
    }
  }
  EXPECT_EQ(static_cast<int>(at.size()), switches);
  int checked = 0;
  for (size_t k : at) {
    if (k < 2 || k + 1 >= u.size()) continue;
    for (int c = 0; c < 3; ++c) {
      const double d_out = std::abs(u[k - 1][c] - u[k - 2][c]);
      const double d_in = std::abs(u[k + 1][c] - u[k][c]);
      EXPECT_LE(std::abs(u[k][c] - u[k - 1][c]), std::min(d_out, d_in) + 0.1 + 1e-4)
          << "switch at row " << k << ", channel " << c;
    }
    ++checked;
  }
  EXPECT_GE(checked, 6);
}

TEST_F(AutoController, ATrialRunsAutoBesideAFixedController) {
  write("z.yaml", kZigZag);
  table(kChattyTable);
  const auto r =
      run("trial --quiet --no-report --scenarios z.yaml --controllers rule,auto --seeds 1 "
          "--jobs 1 --out t");
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string csv = slurp(dir_ / "t" / "results.csv");
  std::istringstream in(csv);
  std::string line;
  std::getline(in, line);
  const std::vector<std::string> head = split_csv(line);
  const size_t cc = std::find(head.begin(), head.end(), "controller") - head.begin();
  const size_t cs = std::find(head.begin(), head.end(), "switches") - head.begin();
  ASSERT_LT(cs, head.size()) << line;
  int rows = 0;
  while (std::getline(in, line)) {
    const std::vector<std::string> f = split_csv(line);
    ++rows;
    if (f[cc] == "auto") {
      EXPECT_GE(std::stoi(f[cs]), 1) << line;
    } else {
      EXPECT_EQ(f[cc], "rule");
      EXPECT_TRUE(f[cs].empty() || f[cs] == "null") << "no selector, no switches: " << line;
    }
  }
  EXPECT_EQ(rows, 2);
}

TEST_F(AutoController, ABadTableStopsTheRunWithFileAndLine) {
  table(
      "default: mpc:ipopt\nrules:\n  - name: a\n    use: rule:pid\n"
      "    when: {speed_mps: {abve: 2}}\n");
  const auto r = run("sim --quiet --controller auto --out x");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("controllers/auto.yaml:5:"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("abve"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir_ / "x" / "summary.json"));
}

}  // namespace
}  // namespace vcm
