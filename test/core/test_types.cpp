// Tests of the core value types and unit helpers.
#include "vcm/core/types.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "vcm/core/units.hpp"

namespace vcm {
namespace {

TEST(Gear, ToString) {
  EXPECT_STREQ(to_string(Gear::kReverse), "R");
  EXPECT_STREQ(to_string(Gear::kNeutral), "N");
  EXPECT_STREQ(to_string(Gear::kForward), "F");
  EXPECT_EQ(static_cast<int>(Gear::kReverse), -1);  // the sign of the drive direction
  EXPECT_EQ(static_cast<int>(Gear::kForward), 1);
}

TEST(DbwCommand, DefaultAndSafeStopAreFullBrakesIdleThrottle) {
  const DbwCommand d;
  EXPECT_EQ(d.throttle, 0.0);
  EXPECT_EQ(d.brake_l, 1.0);
  EXPECT_EQ(d.brake_r, 1.0);
  EXPECT_EQ(d.gear, Gear::kNeutral);
  EXPECT_TRUE(d.valid());
  const DbwCommand s = DbwCommand::safe_stop(Gear::kForward);
  EXPECT_EQ(s.throttle, 0.0);
  EXPECT_EQ(s.brake_l, 1.0);
  EXPECT_EQ(s.brake_r, 1.0);
  EXPECT_EQ(s.gear, Gear::kForward);
}

TEST(DbwCommand, ValidChecksEveryField) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_TRUE((DbwCommand{0.0, 0.0, 0.0, Gear::kReverse}).valid());
  EXPECT_TRUE((DbwCommand{1.0, 1.0, 1.0, Gear::kForward}).valid());
  EXPECT_FALSE((DbwCommand{1.01, 0.0, 0.0, Gear::kForward}).valid());
  EXPECT_FALSE((DbwCommand{-0.01, 0.0, 0.0, Gear::kForward}).valid());
  EXPECT_FALSE((DbwCommand{0.5, nan, 0.0, Gear::kForward}).valid());
  EXPECT_FALSE((DbwCommand{0.5, 0.0, 2.0, Gear::kForward}).valid());
  EXPECT_FALSE((DbwCommand{0.5, 0.0, -1.0, Gear::kForward}).valid());
  EXPECT_FALSE((DbwCommand{std::numeric_limits<double>::infinity(), 0, 0, Gear::kForward}).valid());
  EXPECT_FALSE((DbwCommand{0.5, 0.0, 0.0, static_cast<Gear>(2)}).valid());
}

TEST(Path, Length) {
  Path p;
  EXPECT_TRUE(p.empty());
  EXPECT_EQ(p.length(), 0.0);
  p.points = {Vec2(0, 0)};
  EXPECT_EQ(p.length(), 0.0);
  p.points = {Vec2(0, 0), Vec2(3, 4), Vec2(3, 10), Vec2(3, 10)};  // 5 + 6 + 0
  EXPECT_DOUBLE_EQ(p.length(), 11.0);
}

TEST(Clock, AdvancesAndResets) {
  Clock c;
  EXPECT_EQ(c.now(), 0.0);
  c.advance(0.5);
  c.advance(0.25);
  EXPECT_EQ(c.now(), 0.75);
  c.reset(10.0);
  EXPECT_EQ(c.now(), 10.0);
}

TEST(Units, Conversions) {
  EXPECT_DOUBLE_EQ(deg_to_rad(180.0), kPi);
  EXPECT_DOUBLE_EQ(rad_to_deg(kPi / 2), 90.0);
  EXPECT_DOUBLE_EQ(kmh_to_mps(36.0), 10.0);
  EXPECT_DOUBLE_EQ(mps_to_kmh(kmh_to_mps(20.0)), 20.0);
  EXPECT_EQ(clamp01(-0.2), 0.0);
  EXPECT_EQ(clamp01(1.3), 1.0);
  EXPECT_EQ(clamp01(0.4), 0.4);
}

TEST(Units, WrapAngleIntoHalfOpenInterval) {
  EXPECT_DOUBLE_EQ(wrap_angle(0.0), 0.0);
  EXPECT_DOUBLE_EQ(wrap_angle(kPi), kPi);   // (-pi, pi]: pi stays
  EXPECT_DOUBLE_EQ(wrap_angle(-kPi), kPi);  // -pi maps to pi
  EXPECT_NEAR(wrap_angle(1.5 * kPi), -0.5 * kPi, 1e-12);
  EXPECT_NEAR(wrap_angle(-1.5 * kPi), 0.5 * kPi, 1e-12);
  EXPECT_NEAR(wrap_angle(-7.0), -7.0 + 2 * kPi, 1e-12);
  EXPECT_NEAR(wrap_angle(100.0), 100.0 - 32 * kPi, 1e-12);
  for (int i = -1000; i <= 1000; ++i) {
    const double a = 0.037 * i;
    const double w = wrap_angle(a);
    EXPECT_GT(w, -kPi);
    EXPECT_LE(w, kPi);
    EXPECT_NEAR(std::remainder(a - w, 2 * kPi), 0.0, 1e-12);
  }
}

}  // namespace
}  // namespace vcm
