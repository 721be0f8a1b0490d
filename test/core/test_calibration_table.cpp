// Tests of CalibrationTable: interpolation and inverse against hand-worked values, round trips,
// clamping, decreasing tables, rejection of bad tables, and YAML reading with file and line.
#include "vcm/core/calibration_table.hpp"

#include <gtest/gtest.h>

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <functional>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "vcm/core/error.hpp"

namespace vcm {
namespace {

// x:   0    0.2   0.5   1.0
// y:   0    0.1   0.6   1.0      slopes 0.5, 5/3, 0.8
CalibrationTable throttle_table() {
  return CalibrationTable({0.0, 0.2, 0.5, 1.0}, {0.0, 0.1, 0.6, 1.0});
}

std::string config_error_message(const std::function<void()>& fn) {
  try {
    fn();
  } catch (const ConfigError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no ConfigError";
  return {};
}

bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

TEST(CalibrationTable, DefaultIsIdentityOnUnitInterval) {
  const CalibrationTable t;
  EXPECT_DOUBLE_EQ(t(0.3), 0.3);
  EXPECT_DOUBLE_EQ(t.inverse(0.7), 0.7);
  EXPECT_EQ(t(1.5), 1.0);
  EXPECT_EQ(t(-0.5), 0.0);
  EXPECT_TRUE(t.increasing());
}

TEST(CalibrationTable, InterpolatesLinearlyBetweenPoints) {
  const CalibrationTable t = throttle_table();
  EXPECT_EQ(t(0.0), 0.0);
  EXPECT_EQ(t(0.2), 0.1);  // knots exactly
  EXPECT_EQ(t(0.5), 0.6);
  EXPECT_EQ(t(1.0), 1.0);
  EXPECT_NEAR(t(0.1), 0.05, 1e-15);   // 0 + 0.1 * 0.5
  EXPECT_NEAR(t(0.35), 0.35, 1e-15);  // 0.1 + 0.15 * 5/3 = 0.35
  EXPECT_NEAR(t(0.75), 0.8, 1e-15);   // 0.6 + 0.25 * 0.8
  EXPECT_NEAR(t.inverse(0.05), 0.1, 1e-15);
  EXPECT_NEAR(t.inverse(0.35), 0.35, 1e-15);
  EXPECT_NEAR(t.inverse(0.8), 0.75, 1e-15);
  EXPECT_NEAR(t.inverse(0.6), 0.5, 1e-15);
}

TEST(CalibrationTable, InverseRoundTrips) {
  const CalibrationTable t = throttle_table();
  for (int i = 0; i <= 1000; ++i) {
    const double x = i / 1000.0;
    EXPECT_NEAR(t.inverse(t(x)), x, 1e-12) << x;
    EXPECT_NEAR(t(t.inverse(x)), x, 1e-12) << x;
  }
}

TEST(CalibrationTable, ClampsAtTheEnds) {
  const CalibrationTable t({-1.0, 0.0, 2.0}, {10.0, 20.0, 25.0});
  EXPECT_EQ(t(-5.0), 10.0);
  EXPECT_EQ(t(3.0), 25.0);
  EXPECT_EQ(t(std::numeric_limits<double>::infinity()), 25.0);
  EXPECT_EQ(t.inverse(0.0), -1.0);
  EXPECT_EQ(t.inverse(100.0), 2.0);
  EXPECT_NEAR(t(1.0), 22.5, 1e-12);
}

TEST(CalibrationTable, DecreasingTable) {
  // x: 0 1 2, y: 10 4 0 -> f(0.5) = 7, f(1.5) = 2; inverse(7) = 0.5, inverse(2) = 1.5.
  const CalibrationTable t({0.0, 1.0, 2.0}, {10.0, 4.0, 0.0});
  EXPECT_FALSE(t.increasing());
  EXPECT_NEAR(t(0.5), 7.0, 1e-12);
  EXPECT_NEAR(t(1.5), 2.0, 1e-12);
  EXPECT_NEAR(t.inverse(7.0), 0.5, 1e-12);
  EXPECT_NEAR(t.inverse(2.0), 1.5, 1e-12);
  EXPECT_NEAR(t.inverse(4.0), 1.0, 1e-12);
  // Clamping: above the largest y is the x of y = 10, below the smallest the x of y = 0.
  EXPECT_EQ(t.inverse(11.0), 0.0);
  EXPECT_EQ(t.inverse(-1.0), 2.0);
  EXPECT_EQ(t(-1.0), 10.0);
  EXPECT_EQ(t(3.0), 0.0);
  for (int i = 0; i <= 200; ++i) {
    const double x = i / 100.0;
    EXPECT_NEAR(t.inverse(t(x)), x, 1e-12);
  }
}

TEST(CalibrationTable, RejectsBadTables) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  using V = std::vector<double>;
  EXPECT_THROW(CalibrationTable(V{0, 0.5, 1}, V{0, 0.6, 0.4}), std::invalid_argument);  // y turns
  EXPECT_THROW(CalibrationTable(V{0, 0.5, 1}, V{0, 0.5, 0.5}), std::invalid_argument);  // y flat
  EXPECT_THROW(CalibrationTable(V{0, 0.5, 1}, V{0, 0, 1}), std::invalid_argument);  // flat start
  EXPECT_THROW(CalibrationTable(V{0, 0.5, 0.5}, V{0, 0.5, 1}), std::invalid_argument);  // x dup
  EXPECT_THROW(CalibrationTable(V{0, 0.6, 0.5}, V{0, 0.5, 1}), std::invalid_argument);  // x down
  EXPECT_THROW(CalibrationTable(V{1, 0.5, 0}, V{0, 0.5, 1}), std::invalid_argument);  // x reversed
  EXPECT_THROW(CalibrationTable(V{0, 0.5, 1}, V{0, 1}), std::invalid_argument);       // sizes
  EXPECT_THROW(CalibrationTable(V{0}, V{0}), std::invalid_argument);                  // too short
  EXPECT_THROW(CalibrationTable(V{}, V{}), std::invalid_argument);
  EXPECT_THROW(CalibrationTable(V{0, nan, 1}, V{0, 0.5, 1}), std::invalid_argument);
  EXPECT_THROW(CalibrationTable(V{0, 0.5, 1}, V{0, nan, 1}), std::invalid_argument);
  EXPECT_THROW(CalibrationTable(V{0, 0.5, inf}, V{0, 0.5, 1}), std::invalid_argument);
  EXPECT_NO_THROW(CalibrationTable(V{0, 1}, V{1, 0}));
}

TEST(CalibrationTable, FromYaml) {
  const YAML::Node n = YAML::Load("x: [0, 0.5, 1]\ny: [0, 0.3, 1]\n");
  const CalibrationTable t = CalibrationTable::from_yaml(n, "throttle.yaml");
  EXPECT_EQ(t.x(), (std::vector<double>{0, 0.5, 1}));
  EXPECT_EQ(t.y(), (std::vector<double>{0, 0.3, 1}));
  EXPECT_NEAR(t(0.25), 0.15, 1e-15);
}

TEST(CalibrationTable, FromYamlUnknownKeyNamesFileLineAndKey) {
  const YAML::Node n = YAML::Load("x: [0, 0.5, 1]\ny: [0, 0.3, 1]\nslope: 2\n");
  const std::string msg =
      config_error_message([&] { CalibrationTable::from_yaml(n, "throttle.yaml"); });
  EXPECT_TRUE(contains(msg, "throttle.yaml:3:")) << msg;  // the unknown key is on line 3
  EXPECT_TRUE(contains(msg, "slope")) << msg;
}

TEST(CalibrationTable, FromYamlMissingKeyNamesFileLineAndKey) {
  const YAML::Node n = YAML::Load("\nx: [0, 0.5, 1]\n");
  const std::string msg =
      config_error_message([&] { CalibrationTable::from_yaml(n, "brake.yaml"); });
  EXPECT_TRUE(contains(msg, "brake.yaml:2:")) << msg;  // the map starts on line 2
  EXPECT_TRUE(contains(msg, "'y'")) << msg;
}

TEST(CalibrationTable, FromYamlBadTableIsAConfigError) {
  const YAML::Node n = YAML::Load("x: [0, 0.5, 1]\ny: [0, 0.7, 0.6]\n");
  const std::string msg =
      config_error_message([&] { CalibrationTable::from_yaml(n, "brake.yaml"); });
  EXPECT_TRUE(contains(msg, "brake.yaml:1:")) << msg;
  const YAML::Node s = YAML::Load("x: [0, 0.5, 1]\ny: [0, fast, 1]\n");
  const std::string msg2 =
      config_error_message([&] { CalibrationTable::from_yaml(s, "brake.yaml"); });
  EXPECT_TRUE(contains(msg2, "brake.yaml:2:")) << msg2;
  EXPECT_TRUE(contains(msg2, "y[1]")) << msg2;
}

class CalibrationFile : public ::testing::Test {
 protected:
  std::string write(const std::string& name, const std::string& text) {
    const std::string path = ::testing::TempDir() + "/" + name;
    std::ofstream(path) << text;
    return path;
  }
};

TEST_F(CalibrationFile, LoadReadsTheTopLevelMap) {
  const std::string path = write("vcm_cal_ok.yaml", "# throttle map\nx: [0, 1]\ny: [0.1, 0.9]\n");
  const CalibrationTable t = CalibrationTable::load(path);
  EXPECT_NEAR(t(0.5), 0.5, 1e-15);
  EXPECT_NEAR(t.inverse(0.1), 0.0, 1e-15);
}

TEST_F(CalibrationFile, LoadUnknownKeyNamesFileAndLine) {
  const std::string path =
      write("vcm_cal_unknown.yaml", "# throttle map\nx: [0, 1]\ny: [0.1, 0.9]\nxx: [1]\n");
  const std::string msg = config_error_message([&] { CalibrationTable::load(path); });
  EXPECT_TRUE(contains(msg, path + ":4:")) << msg;
  EXPECT_TRUE(contains(msg, "xx")) << msg;
}

TEST_F(CalibrationFile, LoadMissingKeyNamesFileAndLine) {
  const std::string path = write("vcm_cal_missing.yaml", "# throttle map\n\ny: [0.1, 0.9]\n");
  const std::string msg = config_error_message([&] { CalibrationTable::load(path); });
  EXPECT_TRUE(contains(msg, path + ":3:")) << msg;
  EXPECT_TRUE(contains(msg, "'x'")) << msg;
}

TEST_F(CalibrationFile, LoadMissingFileNamesIt) {
  const std::string path = ::testing::TempDir() + "/vcm_no_such_calibration.yaml";
  const std::string msg = config_error_message([&] { CalibrationTable::load(path); });
  EXPECT_TRUE(contains(msg, path)) << msg;
}

}  // namespace
}  // namespace vcm
