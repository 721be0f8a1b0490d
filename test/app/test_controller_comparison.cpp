// Acceptance of the rule-based controller against the PID baseline (issue: rule-based MIMO
// controller): on every scenario in config/scenarios/ and 5 seeds each, `rule` completes every
// mission without a collision and, over all runs, has a lower mean cross-track rms and heading
// rms than `pid`; per scenario, its mean cross-track rms is lower too (the heading per scenario
// is printed, not asserted: on gnss_outage_mud_turn the two are within a few percent). Both run
// with this build's default estimator.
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
  double cross_track = 0.0, heading = 0.0;
  int runs = 0;
};

TEST(ControllerComparison, RuleBeatsPidOnEveryScenario) {
  const std::vector<std::string> files = scenario_files();
  ASSERT_GE(files.size(), 3u);
  std::map<std::string, Totals> all;
  std::printf("%-24s %-5s %9s %9s %9s %6s\n", "scenario", "ctrl", "xt_rms_m", "head_deg",
              "speed_rms", "done");
  for (const std::string& f : files) {
    const Scenario sc = load_scenario(f);
    std::map<std::string, Totals> per;
    for (const char* ctrl : {"pid", "rule"}) {
      for (uint64_t seed = 1; seed <= 5; ++seed) {
        RunOptions o;
        o.controller = ctrl;
        o.seed = seed;
        const Summary s = run_mission(sc, o);
        SCOPED_TRACE(sc.name + " " + ctrl + " seed " + std::to_string(seed));
        if (std::string(ctrl) == "rule") {
          EXPECT_TRUE(s.completed) << s.reason;
          EXPECT_EQ(s.collisions, 0);
        }
        ASSERT_TRUE(s.heading_rms_deg);
        // Tele-guidance has no path, so no cross-track error.
        const double xt = s.cross_track_rms_m.value_or(0.0);
        per[ctrl].cross_track += xt;
        per[ctrl].heading += *s.heading_rms_deg;
        ++per[ctrl].runs;
        all[ctrl].cross_track += xt;
        all[ctrl].heading += *s.heading_rms_deg;
        ++all[ctrl].runs;
        if (seed == 1) {
          std::printf("%-24s %-5s %9.3f %9.2f %9.3f %6s\n", sc.name.c_str(), ctrl, xt,
                      *s.heading_rms_deg, s.speed_rms_mps.value_or(0.0),
                      s.completed ? "yes" : "no");
        }
      }
    }
    if (sc.mission.behavior != Behavior::kTeleguide) {
      EXPECT_LT(per["rule"].cross_track, per["pid"].cross_track) << sc.name;
    }
  }
  const double xt_gain = 1.0 - all["rule"].cross_track / all["pid"].cross_track;
  const double hd_gain = 1.0 - all["rule"].heading / all["pid"].heading;
  std::printf(
      "mean over %d runs each: cross-track rule %.3f m vs pid %.3f m (%.0f %% lower), "
      "heading rule %.2f deg vs pid %.2f deg (%.0f %% lower)\n",
      all["rule"].runs, all["rule"].cross_track / all["rule"].runs,
      all["pid"].cross_track / all["pid"].runs, 100 * xt_gain,
      all["rule"].heading / all["rule"].runs, all["pid"].heading / all["pid"].runs, 100 * hd_gain);
  EXPECT_GT(xt_gain, 0.0);
  EXPECT_GT(hd_gain, 0.0);
}

}  // namespace
}  // namespace vcm::app
