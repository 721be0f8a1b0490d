// `vcm trial`: planning the runs, sharding, resuming, merging, and the report in a browser.
#include "vcm/app/trial.hpp"

#include <gtest/gtest.h>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "vcm/app/metrics.hpp"
#include "vcm/core/error.hpp"

namespace vcm::app {
namespace {

namespace fs = std::filesystem;

std::string slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// results.csv without the timing columns (summary_timing_keys(), found by the header's names).
std::string results_without_timings(const fs::path& dir) {
  std::istringstream in(slurp(dir / "results.csv"));
  std::string line, out;
  std::set<size_t> drop;
  bool header = true;
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::string cell;
    std::istringstream ls(line);
    while (std::getline(ls, cell, ',')) cells.push_back(cell);
    if (header) {
      for (size_t i = 0; i < cells.size(); ++i) {
        for (const std::string& k : summary_timing_keys()) {
          if (cells[i] == k) drop.insert(i);
        }
      }
      EXPECT_EQ(drop.size(), summary_timing_keys().size());
      header = false;
    }
    for (size_t i = 0; i < cells.size(); ++i) {
      if (!drop.count(i)) out += cells[i] + ",";
    }
    out += "\n";
  }
  return out;
}

class Trial : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("vcm_trial_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    // Two short missions.
    write("a.yaml",
          "name: short_a\nduration_s: 60\nworld: {size_m: [120, 60], terrain: {default: "
          "sandy_loam, regions: []}, hills: [], obstacles: [{x: 60, y: 40, radius_m: 1}]}\n"
          "start: {x: 10, y: 30, yaw_deg: 0}\nmission: {behavior: waypoints, waypoints: [[50, "
          "30], [80, 35]], speed_mps: 4}\n");
    write("b.yaml",
          "name: short_b\nduration_s: 60\nworld: {size_m: [120, 60], terrain: {default: mud, "
          "regions: []}, hills: [], obstacles: []}\nstart: {x: 10, y: 10, yaw_deg: 0}\n"
          "mission: {behavior: path, waypoints: [[60, 10], [70, 25]], speed_mps: 3}\n");
  }
  void TearDown() override { fs::remove_all(dir_); }
  void write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name) << text;
  }
  TrialOptions options(const std::string& out) {
    TrialOptions o;
    o.scenarios = {(dir_ / "a.yaml").string(), (dir_ / "b.yaml").string()};
    o.controllers = {"pid", "rule"};
    o.seed_first = 1;
    o.seed_last = 2;
    o.jobs = 2;
    o.out_dir = (dir_ / out).string();
    o.vcm_binary = VCM_BINARY;
    o.report = false;
    return o;
  }
  fs::path dir_;
};

TEST_F(Trial, ParsesSeedsShardsAndControllers) {
  uint64_t a = 0, b = 0;
  parse_seed_range("1-3", &a, &b);
  EXPECT_EQ(a, 1u);
  EXPECT_EQ(b, 3u);
  parse_seed_range("7", &a, &b);
  EXPECT_EQ(a, 7u);
  EXPECT_EQ(b, 7u);
  EXPECT_THROW(parse_seed_range("3-1", &a, &b), ConfigError);
  EXPECT_THROW(parse_seed_range("x", &a, &b), ConfigError);
  int i = 0, n = 0;
  parse_shard("2/4", &i, &n);
  EXPECT_EQ(i, 2);
  EXPECT_EQ(n, 4);
  EXPECT_THROW(parse_shard("5/4", &i, &n), ConfigError);
  EXPECT_THROW(parse_shard("0/4", &i, &n), ConfigError);
  EXPECT_THROW(parse_shard("2of4", &i, &n), ConfigError);
  EXPECT_EQ(expand_controllers({"pid", "rule", "pid"}), (std::vector<std::string>{"pid", "rule"}));
  EXPECT_THROW(expand_controllers({"lqr"}), ConfigError);
  EXPECT_THROW(expand_controllers({"rule:ipopt"}), ConfigError);
  TrialOptions o = options("x");
  o.map = "lidar";
  EXPECT_THROW(o.validate(), ConfigError);
}

TEST_F(Trial, PlansEveryRunOnceAndShardsPartitionThem) {
  const std::vector<RunSpec> all = plan_runs(options("x"));
  ASSERT_EQ(all.size(), 8u);  // 2 scenarios x 2 controllers x 2 seeds
  EXPECT_EQ(all.front().scenario, "short_a");
  EXPECT_EQ(all.front().dir, "runs/short_a/pid/seed-1");
  EXPECT_EQ(all.back().dir, "runs/short_b/rule/seed-2");
  size_t total = 0;
  std::set<std::string> dirs;
  for (int k = 1; k <= 3; ++k) {
    for (const RunSpec& r : shard_runs(all, k, 3)) {
      EXPECT_TRUE(dirs.insert(r.dir).second) << r.dir << " in two shards";
      ++total;
    }
  }
  EXPECT_EQ(total, all.size());
  // Two scenario files with one name are refused.
  TrialOptions o = options("x");
  o.scenarios.push_back(o.scenarios.front());
  EXPECT_THROW(plan_runs(o), ConfigError);
}

TEST_F(Trial, RunsResumesAndMergedShardsEqualTheWholeRun) {
  const TrialSummary whole = run_trial(options("whole"));
  EXPECT_EQ(whole.total, 8);
  EXPECT_EQ(whole.ran, 8);
  EXPECT_EQ(whole.failed, 0);
  const std::string csv = slurp(dir_ / "whole" / "results.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 9);  // header and 8 rows
  EXPECT_TRUE(fs::exists(dir_ / "whole" / "stats.json"));
  EXPECT_TRUE(fs::exists(dir_ / "whole" / "scenarios" / "short_a.json"));
  // The runs use the true map (TrialOptions::map), not vcm sim's default perceived one.
  const auto run1 = nlohmann::json::parse(
      slurp(dir_ / "whole" / "runs" / "short_a" / "pid" / "seed-1" / "summary.json"));
  EXPECT_TRUE(run1["perception_precision"].is_null());

  // Resuming: nothing runs again; a run removed is the only one that runs, and it gives the
  // same result as before.
  const std::string before = results_without_timings(dir_ / "whole");
  TrialSummary again = run_trial(options("whole"));
  EXPECT_EQ(again.resumed, 8);
  EXPECT_EQ(again.ran, 0);
  fs::remove_all(dir_ / "whole" / "runs" / "short_b" / "rule" / "seed-1");
  again = run_trial(options("whole"));
  EXPECT_EQ(again.resumed, 7);
  EXPECT_EQ(again.ran, 1);
  EXPECT_EQ(results_without_timings(dir_ / "whole"), before);

  // Two shards, merged, give the same results as the whole run (timings aside).
  TrialOptions s1 = options("shard1"), s2 = options("shard2");
  s1.shard_index = 1;
  s1.shard_count = 2;
  s2.shard_index = 2;
  s2.shard_count = 2;
  EXPECT_EQ(run_trial(s1).total, 4);
  EXPECT_EQ(run_trial(s2).total, 4);
  const TrialSummary merged = merge_trials({(dir_ / "shard1").string(), (dir_ / "shard2").string()},
                                           (dir_ / "merged").string(), false);
  EXPECT_EQ(merged.total, 8);
  EXPECT_EQ(results_without_timings(dir_ / "merged"), results_without_timings(dir_ / "whole"));
  EXPECT_EQ(slurp(dir_ / "merged" / "trial.json"), slurp(dir_ / "whole" / "trial.json"));
}

TEST_F(Trial, AFailedRunIsReportedWithItsReason) {
  TrialOptions o = options("fail");
  o.vcm_binary = "/bin/false";  // every run's process fails
  o.seed_last = 1;
  const TrialSummary s = run_trial(o);
  EXPECT_EQ(s.failed, 4);
  const std::string csv = slurp(dir_ / "fail" / "results.csv");
  EXPECT_NE(csv.find("run failed"), std::string::npos) << csv;
  EXPECT_NE(csv.find("exited with code 1"), std::string::npos) << csv;
}

TEST_F(Trial, ReportRendersInHeadlessChromiumWithEveryImage) {
  if (!fs::exists("/usr/bin/chromium")) {
    GTEST_SKIP() << "Debian's chromium is not installed (scripts/dev installs it)";
  }
  TrialOptions o = options("report");
  o.report = true;
  o.seed_last = 1;
  // A solver-timing file as bench_mpc --benchmark_format=json writes it.
  write("bench.json",
        R"({"context": {"date": "2026-12-13", "num_cpus": 2, "mhz_per_cpu": 2096},
            "benchmarks": [
              {"name": "BM_Solve/ipopt/20", "run_type": "iteration", "iterations": 100,
               "real_time": 6.1, "cpu_time": 6.0, "time_unit": "ms", "p99_ms": 13.0},
              {"name": "BM_Solve/nlopt/20", "run_type": "iteration", "iterations": 100,
               "real_time": 5.2, "cpu_time": 5.1, "time_unit": "ms", "p99_ms": 12.0}]})");
  o.bench_json = {(dir_ / "bench.json").string()};
  const TrialSummary s = run_trial(o);
  ASSERT_EQ(s.report, o.out_dir + "/report.html") << s.report;
  const fs::path dom = dir_ / "dom.html";
  const std::string cmd =
      "timeout 120 /usr/bin/chromium --headless --no-sandbox --disable-gpu --disable-quic "
      "--no-first-run --disable-background-networking --disable-component-update --disable-sync "
      "--user-data-dir='" +
      (dir_ / "chromium").string() +
      "' --virtual-time-budget=10000 "
      "--dump-dom 'file://" +
      s.report + "' > '" + dom.string() + "' 2>/dev/null";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  const std::string html = slurp(dom);
  const size_t at = html.find("id=\"image-check\"");
  ASSERT_NE(at, std::string::npos) << html.substr(0, 500);
  const std::string tag = html.substr(at, html.find('>', at) - at);
  auto attr = [&](const std::string& name) {
    const size_t p = tag.find(name + "=\"");
    if (p == std::string::npos) return -1;
    return std::atoi(tag.c_str() + p + name.size() + 2);
  };
  // Two trajectory plots, the box plots, the timing histogram and the benchmark plot at least.
  EXPECT_GE(attr("data-total"), 9) << tag;
  EXPECT_NE(html.find("BM_Solve/ipopt/20"), std::string::npos);
  EXPECT_EQ(attr("data-loaded"), attr("data-total")) << tag;
}

}  // namespace
}  // namespace vcm::app
