#include "vcm/app/vehicle.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>

#include "vcm/core/error.hpp"

namespace vcm::app {
namespace {

std::string write_tmp(const std::string& name, const std::string& text) {
  const std::string p = ::testing::TempDir() + name;
  std::ofstream(p) << text;
  return p;
}

TEST(VehicleDescription, ShippedPresetLoads) {
  const VehicleDescription v =
      load_vehicle_description(std::string(VCM_SOURCE_DIR) + "/config/vehicles/tracked_15t.yaml");
  EXPECT_EQ(v.name, "tracked_15t");
  EXPECT_DOUBLE_EQ(v.track_gauge_m, 2.5);
  EXPECT_NEAR(v.circumscribed_radius_m(), 3.6, 0.05);
}

TEST(VehicleDescription, BadFilesNameFileLineAndKey) {
  const std::string unknown = write_tmp("veh_unknown.yaml", "name: x\ngauge: 2\n");
  try {
    load_vehicle_description(unknown);
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find(unknown + ":2"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("gauge"), std::string::npos) << e.what();
  }
  const std::string bad = write_tmp("veh_bad.yaml", "name: x\ntrack_gauge_m: -1\n");
  try {
    load_vehicle_description(bad);
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find(bad + ":2"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("track_gauge_m"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace vcm::app
