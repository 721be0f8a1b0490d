#include "vcm/app/metrics.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include <nlohmann/json.hpp>

namespace vcm::app {
namespace {

TEST(Metrics, Rms) {
  Rms r;
  EXPECT_FALSE(r.value().has_value());
  r.add(3.0);
  r.add(-4.0);
  // sqrt((9 + 16) / 2)
  EXPECT_NEAR(*r.value(), std::sqrt(12.5), 1e-12);
  EXPECT_EQ(r.count(), 2u);
}

TEST(Metrics, SpeedTrackingIsTheMeanRatioToTheSetpointAndTheShareFarAboveIt) {
  SpeedTracking t;
  EXPECT_FALSE(t.ratio_mean());
  EXPECT_FALSE(t.overspeed_share());
  t.add(0.4, 3.0);  // below the setpoint that counts: a stop, a creep
  t.add(-0.2, 1.0);
  t.add(std::nan(""), 1.0);
  t.add(2.0, std::numeric_limits<double>::infinity());
  EXPECT_EQ(t.count(), 0u);
  t.add(2.0, 2.0);    // 1.0
  t.add(2.0, 2.3);    // 1.15: above by more than 10 %
  t.add(2.0, 2.19);   // 1.095: not
  t.add(-1.0, -0.5);  // backwards at half the setpoint: 0.5
  ASSERT_EQ(t.count(), 4u);
  EXPECT_NEAR(*t.ratio_mean(), (1.0 + 1.15 + 1.095 + 0.5) / 4.0, 1e-12);
  EXPECT_NEAR(*t.overspeed_share(), 0.25, 1e-12);
}

TEST(Metrics, Percentile) {
  EXPECT_FALSE(percentile({}, 50).has_value());
  EXPECT_DOUBLE_EQ(*percentile({5.0}, 99), 5.0);
  // Sorted 1..5: p50 is the middle, p100 the max, p25 the second.
  EXPECT_DOUBLE_EQ(*percentile({5, 1, 4, 2, 3}, 50), 3.0);
  EXPECT_DOUBLE_EQ(*percentile({5, 1, 4, 2, 3}, 100), 5.0);
  EXPECT_DOUBLE_EQ(*percentile({5, 1, 4, 2, 3}, 25), 2.0);
  // Interpolated: position 0.99 * 3 = 2.97 between 3 and 4.
  EXPECT_NEAR(*percentile({1, 2, 3, 4}, 99), 3.97, 1e-12);
}

TEST(Metrics, SummaryJsonHasEveryContractKeyInOrderAndNulls) {
  Summary s;
  s.scenario = "x";
  s.controller = "pid";
  s.estimator = "truth";
  s.cross_track_rms_m = 0.5;
  const auto j = nlohmann::ordered_json::parse(summary_to_json(s));
  const std::vector<std::string> keys = {
      "scenario", "controller", "solver", "estimator", "seed", "completed", "reason", "sim_time_s",
      "distance_m", "waypoints_reached", "waypoints_total", "cross_track_rms_m",
      "cross_track_max_m", "heading_rms_deg", "speed_rms_mps", "collisions", "min_clearance_m",
      "est_position_rms_m", "est_heading_rms_deg", "est_slip_rms", "ctrl_ms_p50", "ctrl_ms_p99",
      "ctrl_ms_max", "fallbacks", "exceptions", "wall_time_s",
      // after the contract's keys: perception (null: not perceived), the supervisor's holds,
      // laser odometry (null: not used), the controller selector (null: another controller),
      // the health monitor (null: none ran), the speed tracking (null: no setpoint to keep)
      "perception_precision", "perception_recall", "perception_ms_p50", "perception_ms_p99",
      "holds", "laser_odometry_ok", "laser_odometry_degenerate", "laser_odometry_failed",
      "switches", "auto_mpc_share", "derating_s", "health_stops", "speed_ratio_mean",
      "overspeed_share"};
  ASSERT_EQ(j.size(), keys.size());
  size_t i = 0;
  for (auto it = j.begin(); it != j.end(); ++it, ++i) EXPECT_EQ(it.key(), keys[i]);
  EXPECT_TRUE(j["solver"].is_null());
  EXPECT_TRUE(j["laser_odometry_ok"].is_null());
  EXPECT_TRUE(j["switches"].is_null());
  EXPECT_TRUE(j["auto_mpc_share"].is_null());
  EXPECT_TRUE(j["derating_s"].is_null());
  EXPECT_TRUE(j["health_stops"].is_null());
  EXPECT_TRUE(j["speed_ratio_mean"].is_null());
  EXPECT_TRUE(j["overspeed_share"].is_null());
  EXPECT_TRUE(j["est_slip_rms"].is_null());
  EXPECT_TRUE(j["min_clearance_m"].is_null());
  EXPECT_TRUE(j["perception_precision"].is_null());
  EXPECT_TRUE(j["perception_ms_p99"].is_null());
  EXPECT_DOUBLE_EQ(j["cross_track_rms_m"].get<double>(), 0.5);
  EXPECT_FALSE(j["completed"].get<bool>());
}

TEST(Metrics, NonFiniteBecomesNull) {
  Summary s;
  s.min_clearance_m = std::numeric_limits<double>::infinity();
  const auto j = nlohmann::json::parse(summary_to_json(s));
  EXPECT_TRUE(j["min_clearance_m"].is_null());
}

}  // namespace
}  // namespace vcm::app
