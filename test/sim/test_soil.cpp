// Soil table and the Janosi-Hanamoto thrust law.
#include <cmath>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

#include "vcm/core/units.hpp"
#include "vcm/sim/soil.hpp"

namespace vcm::sim {
namespace {

// The tracked_15t patch: one track, half of 15 t, 0.6 m x 3.8 m.
constexpr double kW = 0.5 * 15000.0 * kGravity;
constexpr double kA = 0.6 * 3.8;
constexpr double kL = 3.8;

TEST(Soil, NamesResolveInTableOrder) {
  const std::vector<std::string> expected = {
      "dry_sand", "sandy_loam", "clay", "heavy_clay", "mud", "grass", "gravel", "asphalt", "snow"};
  EXPECT_EQ(soil_names(), expected);
  for (const std::string& n : expected) EXPECT_EQ(soil_by_name(n).name, n);
}

TEST(Soil, UnknownNameThrowsListingValidNames) {
  try {
    soil_by_name("quicksand");
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("quicksand"), std::string::npos) << what;
    EXPECT_NE(what.find("sandy_loam"), std::string::npos) << what;
    EXPECT_NE(what.find("asphalt"), std::string::npos) << what;
  }
}

TEST(Soil, WongTableValuesInSiUnits) {
  const Soil& s = soil_by_name("sandy_loam");
  EXPECT_DOUBLE_EQ(s.cohesion_pa, 1720.0);
  EXPECT_NEAR(s.friction_angle, deg_to_rad(29.0), 1e-12);
  EXPECT_DOUBLE_EQ(s.k_c, 5270.0);       // 5.27 kN/m^(n+1)
  EXPECT_DOUBLE_EQ(s.k_phi, 1515000.0);  // 1515 kN/m^(n+2)
  EXPECT_DOUBLE_EQ(s.n, 0.7);
  const Soil& hc = soil_by_name("heavy_clay");
  EXPECT_DOUBLE_EQ(hc.cohesion_pa, 68950.0);
  EXPECT_NEAR(hc.friction_angle, deg_to_rad(34.0), 1e-12);
  EXPECT_NEAR(soil_by_name("snow").friction_angle, deg_to_rad(19.7), 1e-12);
  EXPECT_DOUBLE_EQ(soil_by_name("dry_sand").shear_modulus_m, 0.010);
}

TEST(Soil, AsphaltIsFrictionLimitedAndMudIsTheSlipperiest) {
  const Soil& asphalt = soil_by_name("asphalt");
  EXPECT_EQ(asphalt.cohesion_pa, 0.0);
  EXPECT_NEAR(std::tan(asphalt.friction_angle), 0.8, 1e-3);
  EXPECT_LE(asphalt.shear_modulus_m, 0.01);
  EXPECT_NEAR(asphalt.rolling_coeff, 0.03, 1e-12);
  const Soil& mud = soil_by_name("mud");
  for (const std::string& n : soil_names()) {
    if (n == "mud") continue;
    const Soil& s = soil_by_name(n);
    SCOPED_TRACE(n);
    EXPECT_LT(track_thrust_max(mud, kW, kA), track_thrust_max(s, kW, kA));
    EXPECT_GT(mud.shear_modulus_m, s.shear_modulus_m);
    EXPECT_GT(mud.rolling_coeff, s.rolling_coeff);
    EXPECT_LT(mud.mu_t, s.mu_t);
    EXPECT_GE(s.rolling_coeff, 0.03);
  }
  EXPECT_GE(mud.rolling_coeff, 0.15);
}

class SoilThrust : public ::testing::TestWithParam<std::string> {};

TEST_P(SoilThrust, HasTheJanosiHanamotoShape) {
  const Soil& soil = soil_by_name(GetParam());
  const double fmax = kA * soil.cohesion_pa + kW * std::tan(soil.friction_angle);
  EXPECT_NEAR(track_thrust_max(soil, kW, kA), fmax, 1e-9 * fmax);
  // Value at full slip against the closed form.
  const double k = soil.shear_modulus_m;
  const double f1 = fmax * (1.0 - k / kL * (1.0 - std::exp(-kL / k)));
  EXPECT_NEAR(track_thrust(soil, 1.0, kW, kA, kL), f1, 1e-9 * fmax);
  // L/K >= 47 for every soil: full slip gives >= 97% of the saturation value.
  EXPECT_GT(f1, 0.97 * fmax);
  // Odd and strictly monotone on [-1, 1], bounded by the saturation value.
  double prev = -2.0 * fmax;
  for (int i = -1000; i <= 1000; ++i) {
    const double s = i / 1000.0;
    const double f = track_thrust(soil, s, kW, kA, kL);
    ASSERT_GT(f, prev) << "s = " << s;
    ASSERT_LT(std::fabs(f), fmax);
    ASSERT_NEAR(track_thrust(soil, -s, kW, kA, kL), -f, 1e-9 * fmax);
    prev = f;
  }
  // Steep at small slip: half of the saturation within a few K/L of slip.
  EXPECT_GT(track_thrust(soil, 3.0 * k / kL, kW, kA, kL), 0.5 * fmax);
}

TEST_P(SoilThrust, IsContinuousAtZeroSlipWithTheSeriesSlope) {
  const Soil& soil = soil_by_name(GetParam());
  const double fmax = track_thrust_max(soil, kW, kA);
  const double slope0 = fmax * kL / (2.0 * soil.shear_modulus_m);  // dF/ds at s = 0
  EXPECT_EQ(track_thrust(soil, 0.0, kW, kA, kL), 0.0);
  EXPECT_NEAR(track_thrust_per_slip(soil, 0.0, kW, kA, kL), slope0, 1e-12 * slope0);
  for (double s : {1e-15, 1e-10, 1e-7}) {
    EXPECT_NEAR(track_thrust(soil, s, kW, kA, kL), slope0 * s, 1e-3 * slope0 * s) << s;
  }
  // Across the switch between the series and the closed form (x = |s| L / K = 1e-3).
  const double s_switch = 1e-3 * soil.shear_modulus_m / kL;
  const double below = track_thrust_per_slip(soil, s_switch * (1.0 - 1e-9), kW, kA, kL);
  const double above = track_thrust_per_slip(soil, s_switch * (1.0 + 1e-9), kW, kA, kL);
  EXPECT_NEAR(below, above, 1e-8 * slope0);
  // The secant slope equals F/s.
  EXPECT_NEAR(track_thrust_per_slip(soil, 0.3, kW, kA, kL) * 0.3,
              track_thrust(soil, 0.3, kW, kA, kL), 1e-9 * fmax);
}

INSTANTIATE_TEST_SUITE_P(AllSoils, SoilThrust, ::testing::ValuesIn(soil_names()),
                         [](const ::testing::TestParamInfo<std::string>& info) {
                           return info.param;
                         });

TEST(Soil, NegativeLoadGivesOnlyCohesion) {
  const Soil& clay = soil_by_name("clay");
  EXPECT_DOUBLE_EQ(track_thrust_max(clay, -1000.0, kA), kA * clay.cohesion_pa);
}

}  // namespace
}  // namespace vcm::sim
