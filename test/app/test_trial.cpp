// `vcm trial`: planning the runs, sharding, resuming, merging, and the report in a browser.
#include "vcm/app/trial.hpp"

#include <gtest/gtest.h>
#include <sys/wait.h>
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

// A CSV file's rows, each a vector of cells (quoted cells as csv_cell writes them).
std::vector<std::vector<std::string>> csv_rows(const std::string& text) {
  std::vector<std::vector<std::string>> rows(1);
  std::string cell;
  bool quoted = false;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (quoted) {
      if (c == '"' && i + 1 < text.size() && text[i + 1] == '"') {
        cell += '"';
        ++i;
      } else if (c == '"') {
        quoted = false;
      } else {
        cell += c;
      }
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      rows.back().push_back(cell);
      cell.clear();
    } else if (c == '\n') {
      rows.back().push_back(cell);
      cell.clear();
      rows.emplace_back();
    } else {
      cell += c;
    }
  }
  if (rows.back().empty()) rows.pop_back();
  return rows;
}

// stats.json without the comparisons of timing metrics (summary_timing_keys()).
nlohmann::json stats_without_timings(const fs::path& dir) {
  nlohmann::json j = nlohmann::json::parse(slurp(dir / "stats.json"));
  for (auto& c : j["comparisons"]) {
    for (const std::string& k : summary_timing_keys()) c["metrics"].erase(k);
  }
  return j;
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

  // Five shards merged last first: shard 5 holds only short_b's run 4, yet the merged plan keeps
  // the whole plan's order (trial.json lists the plan's scenarios).
  std::vector<std::string> five;
  for (int k = 5; k >= 1; --k) {
    TrialOptions s = options("five" + std::to_string(k));
    s.shard_index = k;
    s.shard_count = 5;
    EXPECT_EQ(run_trial(s).total, k <= 3 ? 2 : 1);
    five.push_back(s.out_dir);
  }
  EXPECT_EQ(merge_trials(five, (dir_ / "merged5").string(), false).total, 8);
  EXPECT_EQ(results_without_timings(dir_ / "merged5"), results_without_timings(dir_ / "whole"));
  EXPECT_EQ(slurp(dir_ / "merged5" / "trial.json"), slurp(dir_ / "whole" / "trial.json"));
}

// The trial as GNU parallel runs it on many machines (here: three local jobs), through the vcm
// binary: three shards, merged in another order, give the unsharded run's results.csv row for row
// and its stats.json. Excluded: the wall-clock measurements (summary_timing_keys(): the control
// step and perception times, the run's wall time), which differ between any two runs; with `pid`
// and `rule` nothing else depends on the wall clock (an MPC's time budget would).
TEST_F(Trial, ShardsUnderGnuParallelMergeIntoTheUnshardedResults) {
  if (std::system("command -v parallel > /dev/null 2>&1") != 0) {
    GTEST_SKIP() << "GNU parallel is not installed (scripts/dev installs Debian's parallel)";
  }
  auto sh = [&](const std::string& cmd) {
    const std::string full = "cd '" + dir_.string() + "' && " + cmd + " > out.txt 2> err.txt";
    const int st = std::system(full.c_str());
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  };
  const std::string trial = std::string("'") + VCM_BINARY +
                            "' trial --scenarios a.yaml b.yaml --controllers pid,rule --seeds 1-2 "
                            "--map truth --no-report --quiet";
  ASSERT_EQ(sh(trial + " --jobs 2 --out whole"), 0) << slurp(dir_ / "err.txt");
  ASSERT_EQ(sh("parallel --will-cite --jobs 3 --joblog joblog.tsv " + trial +
               " --jobs 1 --shard {}/3 --out shard-{} ::: 1 2 3"),
            0)
      << slurp(dir_ / "err.txt");
  // The job log: a header and one line per shard, each exit value 0 (column 7).
  const auto log = csv_rows([&] {
    std::string t = slurp(dir_ / "joblog.tsv");
    std::replace(t.begin(), t.end(), '\t', ',');
    return t;
  }());
  ASSERT_EQ(log.size(), 4u) << slurp(dir_ / "joblog.tsv");
  EXPECT_EQ(log[0][6], "Exitval");
  for (size_t i = 1; i < log.size(); ++i) EXPECT_EQ(log[i][6], "0") << slurp(dir_ / "joblog.tsv");
  // Shard sizes: runs k mod 3, of 8.
  EXPECT_EQ(csv_rows(slurp(dir_ / "shard-1" / "results.csv")).size(), 1u + 3u);
  EXPECT_EQ(csv_rows(slurp(dir_ / "shard-3" / "results.csv")).size(), 1u + 2u);
  ASSERT_EQ(sh(std::string("'") + VCM_BINARY +
               "' trial merge shard-3 shard-1 shard-2 --out merged --no-report --quiet"),
            0)
      << slurp(dir_ / "err.txt");

  const auto whole = csv_rows(slurp(dir_ / "whole" / "results.csv"));
  const auto merged = csv_rows(slurp(dir_ / "merged" / "results.csv"));
  ASSERT_EQ(whole.size(), 9u);  // header and 8 runs
  ASSERT_EQ(merged.size(), whole.size());
  ASSERT_EQ(merged[0], whole[0]);
  std::set<size_t> timing;
  for (size_t i = 0; i < whole[0].size(); ++i) {
    for (const std::string& k : summary_timing_keys()) {
      if (whole[0][i] == k) timing.insert(i);
    }
  }
  ASSERT_EQ(timing.size(), summary_timing_keys().size());
  size_t compared = 0;
  for (size_t r = 1; r < whole.size(); ++r) {
    ASSERT_EQ(merged[r].size(), whole[r].size()) << "row " << r;
    for (size_t i = 0; i < whole[r].size(); ++i) {
      if (timing.count(i)) continue;
      EXPECT_EQ(merged[r][i], whole[r][i]) << "row " << r << ", " << whole[0][i];
      ++compared;
    }
    EXPECT_EQ(whole[r][whole[0].size() - 1].rfind("runs/short_", 0), 0u);  // run_dir
  }
  EXPECT_EQ(compared, 8 * (whole[0].size() - timing.size()));
  // Every run completed and was scored: cross_track_rms_m is a number in every row.
  const size_t xt = static_cast<size_t>(
      std::find(whole[0].begin(), whole[0].end(), "cross_track_rms_m") - whole[0].begin());
  ASSERT_LT(xt, whole[0].size());
  for (size_t r = 1; r < whole.size(); ++r) {
    EXPECT_GT(std::stod(whole[r][xt]), 0.0) << "row " << r;
  }
  const nlohmann::json stats = stats_without_timings(dir_ / "whole");
  EXPECT_EQ(stats_without_timings(dir_ / "merged"), stats);
  ASSERT_EQ(stats["comparisons"].size(), 1u);
  EXPECT_EQ(stats["comparisons"][0]["controller"], "rule");
  EXPECT_EQ(stats["comparisons"][0]["metrics"]["cross_track_rms_m"]["n"], 4);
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
