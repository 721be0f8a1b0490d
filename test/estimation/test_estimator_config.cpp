// config/estimator/slip.yaml into SlipEstimatorOptions: defaults, overrides, and the errors.
#include <gtest/gtest.h>

#include <string>

#include "vcm/core/error.hpp"
#include "vcm/core/yaml_config.hpp"
#include "vcm/estimation/estimator_config.hpp"

namespace vcm::estimation {
namespace {

const std::string kShipped = std::string(VCM_SOURCE_DIR) + "/config/estimator/slip.yaml";

SlipEstimatorOptions parse(const std::string& text) {
  return slip_estimator_options_from_yaml(load_yaml_string(text, "tuning.yaml"), "tuning.yaml");
}

std::string error_of(const std::string& text) {
  try {
    parse(text);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(EstimatorConfig, ShippedFileHoldsEveryKeyAtItsDefault) {
  const SlipEstimatorOptions loaded = load_slip_estimator_options(kShipped);
  EXPECT_EQ(slip_estimator_tuning(loaded), slip_estimator_tuning(SlipEstimatorOptions{}));
  const YAML::Node file = load_yaml_file(kShipped);
  for (const auto& [key, value] : slip_estimator_tuning(loaded)) {
    EXPECT_TRUE(file[key].IsDefined()) << key << " is not in " << kShipped;
  }
}

TEST(EstimatorConfig, EachKeyOverridesItsFieldAndOnlyThat) {
  const SlipEstimatorOptions o = parse(
      "side_slip_walk: 0.001\nhistory_s: 2.5\nmax_messages: 100\nproject_on_slope: false\n"
      "gate_force_after: 3\n");
  const SlipEstimatorOptions d;
  EXPECT_EQ(o.ekf.side_slip_walk, 0.001);
  EXPECT_EQ(o.history_s, 2.5);
  EXPECT_EQ(o.max_messages, 100u);
  EXPECT_FALSE(o.ekf.project_on_slope);
  EXPECT_EQ(o.ekf.gate_force_after, 3);
  auto a = slip_estimator_tuning(o), b = slip_estimator_tuning(d);
  for (const char* k :
       {"side_slip_walk", "history_s", "max_messages", "project_on_slope", "gate_force_after"}) {
    EXPECT_NE(a[k], b[k]) << k;
    a.erase(k);
    b.erase(k);
  }
  EXPECT_EQ(a, b);
  // Not tuning: the scenario's geometry and the run's choice of estimator stay as given.
  EXPECT_EQ(o.ekf.track_gauge_m, d.ekf.track_gauge_m);
  EXPECT_TRUE(o.ekf.estimate_slips);
  EXPECT_FALSE(o.ekf.initial_yaw.has_value());
}

TEST(EstimatorConfig, AnEmptyFileGivesTheDefaults) {
  EXPECT_EQ(slip_estimator_tuning(parse("")), slip_estimator_tuning(SlipEstimatorOptions{}));
}

TEST(EstimatorConfig, UnknownKeyNamesFileLineAndKey) {
  const std::string e = error_of("side_slip_walk: 0.001\nside_slip_wlak: 0.002\n");
  EXPECT_NE(e.find("tuning.yaml:2"), std::string::npos) << e;
  EXPECT_NE(e.find("side_slip_wlak"), std::string::npos) << e;
}

TEST(EstimatorConfig, GeometryIsNotTuning) {
  // The track gauge comes from the scenario; a copy in the tuning file would disagree with it.
  const std::string e = error_of("track_gauge_m: 2.6\n");
  EXPECT_NE(e.find("track_gauge_m"), std::string::npos) << e;
}

TEST(EstimatorConfig, WrongTypeNamesFileLineAndKey) {
  const std::string e = error_of("gyro_bias_walk: fast\n");
  EXPECT_NE(e.find("tuning.yaml:1"), std::string::npos) << e;
  EXPECT_NE(e.find("gyro_bias_walk"), std::string::npos) << e;
}

TEST(EstimatorConfig, OutOfRangeValueNamesFileAndField) {
  std::string e = error_of("history_s: 1\nfree_track_ratio: 1.5\n");
  EXPECT_NE(e.find("tuning.yaml:2"), std::string::npos) << e;
  EXPECT_NE(e.find("free_track_ratio"), std::string::npos) << e;
  e = error_of("gnss_timeout_s: -1\n");
  EXPECT_NE(e.find("tuning.yaml:1"), std::string::npos) << e;
  EXPECT_NE(e.find("gnss_timeout_s"), std::string::npos) << e;
  e = error_of("max_messages: 5\n");
  EXPECT_NE(e.find("tuning.yaml:1"), std::string::npos) << e;
  EXPECT_NE(e.find("max_messages"), std::string::npos) << e;
}

TEST(EstimatorConfig, MissingFileNamesIt) {
  try {
    load_slip_estimator_options("/nonexistent/slip.yaml");
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/slip.yaml"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace vcm::estimation
