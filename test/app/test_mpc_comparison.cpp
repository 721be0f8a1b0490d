// Acceptance of the nonlinear MPC against the rule-based controller: on every scenario
// in config/scenarios/ and 5 seeds each, `mpc --solver ipopt` completes every mission without a
// collision, its mean cross-track rms is at least 30 % below rule's, its mean heading rms is below
// rule's, and its ctrl_ms_p99 stays under the budget (half the 50 ms control period). NLopt's
// figures are printed beside them.
//
// DISABLED in CI: it runs many closed-loop missions with the MPC, and its timing assertion
// (ctrl_ms_p99 under the budget) needs a core to itself. It passes pinned to one core
// (docs/MPC.md has the table):
//   taskset -c 1 build/test/test_app --gtest_also_run_disabled_tests
//       --gtest_filter='*MpcComparison*'   (one command line)
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "scenario_files.hpp"
#include "vcm/app/runtime.hpp"
#include "vcm/app/scenario.hpp"

namespace vcm::app {
namespace {

using vcm::testing::scenario_files;

struct Totals {
  double cross_track = 0.0, heading = 0.0, p99_max = 0.0;
  int runs = 0, path_runs = 0, fallbacks = 0;
};

TEST(MpcComparison, DISABLED_MpcIpoptBeatsRuleOnEveryScenario) {
  const std::vector<std::string> files = scenario_files();
  ASSERT_GE(files.size(), 3u);
  std::map<std::string, Totals> all;
  std::printf("%-24s %-11s %9s %9s %9s %9s %6s\n", "scenario", "ctrl", "xt_rms_m", "head_deg",
              "p99_ms", "fallback", "done");
  for (const std::string& f : files) {
    const Scenario sc = load_scenario(f);
    for (const char* id : {"rule", "mpc/ipopt", "mpc/nlopt"}) {
      const std::string s_id = id;
      for (uint64_t seed = 1; seed <= 5; ++seed) {
        RunOptions o;
        o.controller = s_id == "rule" ? "rule" : "mpc";
        o.solver = s_id == "mpc/nlopt" ? "nlopt" : "ipopt";
        o.seed = seed;
        const Summary s = run_mission(sc, o);
        SCOPED_TRACE(sc.name + " " + s_id + " seed " + std::to_string(seed));
        ASSERT_TRUE(s.heading_rms_deg);  // cross-track: none without a path (teleguide)
        if (s_id == "mpc/ipopt") {
          EXPECT_TRUE(s.completed) << s.reason;
          EXPECT_EQ(s.collisions, 0);
          EXPECT_LT(s.ctrl_ms_p99.value_or(1e9), 25.0);
        }
        Totals& t = all[s_id];
        if (s.cross_track_rms_m) {
          t.cross_track += *s.cross_track_rms_m;
          ++t.path_runs;
        }
        t.heading += *s.heading_rms_deg;
        t.p99_max = std::max(t.p99_max, s.ctrl_ms_p99.value_or(0.0));
        t.fallbacks += s.fallbacks;
        ++t.runs;
        std::printf("%-24s %-11s %9.3f %9.2f %9.2f %9d %6s\n", sc.name.c_str(), id,
                    s.cross_track_rms_m.value_or(-1.0), *s.heading_rms_deg,
                    s.ctrl_ms_p99.value_or(0.0), s.fallbacks, s.completed ? "yes" : "no");
      }
    }
  }
  for (const auto& [id, t] : all) {
    std::printf(
        "mean over %d runs: %-10s cross-track %.3f m, heading %.2f deg, worst p99 %.2f ms, "
        "fallbacks %d\n",
        t.runs, id.c_str(), t.cross_track / std::max(t.path_runs, 1), t.heading / t.runs, t.p99_max,
        t.fallbacks);
  }
  EXPECT_LT(all["mpc/ipopt"].cross_track, 0.7 * all["rule"].cross_track);
  EXPECT_LT(all["mpc/ipopt"].heading, all["rule"].heading);
}

}  // namespace
}  // namespace vcm::app
