// The simulated pan-tilt head (limits, slew rate, first-order arrival) and switched loads
// (nominal draw, over-current trip, latch, reset).
#include "vcm/sim/payloads.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "vcm/core/units.hpp"

namespace vcm::sim {
namespace {

PayloadsParams one_light() {
  PayloadsParams p;
  LoadParams l;
  l.name = "mast_light";
  l.current_a = 2.0;
  l.limit_a = 5.0;
  l.noise_a = 0.05;
  l.on = true;
  l.faults = {{1.0, 1.5, 8.0}, {3.0, 3.01, 9.0}};  // the second is shorter than trip_s (20 ms)
  p.loads.push_back(l);
  return p;
}

TEST(Payloads, PanTiltSlewsAtTheCommandedRateAndSettlesOnTheTarget) {
  PayloadsModel m(PayloadsParams{}, Rng(1));
  m.update(0.0);
  std::string why;
  ASSERT_TRUE(m.command_pan_tilt(deg_to_rad(30.0), deg_to_rad(-20.0), deg_to_rad(20.0), &why))
      << why;
  double prev_pan = 0.0, prev_tilt = 0.0, max_rate = 0.0;
  for (int k = 1; k <= 3000; ++k) {
    const double t = k * 0.001;
    m.update(t);
    max_rate = std::max({max_rate, std::abs(m.head().pan - prev_pan) / 0.001,
                         std::abs(m.head().tilt - prev_tilt) / 0.001});
    prev_pan = m.head().pan;
    prev_tilt = m.head().tilt;
    if (k == 500) {
      // 10 degrees of slew in 0.5 s, less the lag's rate x time constant (1 degree) at most.
      EXPECT_GT(rad_to_deg(m.head().pan), 8.9);
      EXPECT_LE(rad_to_deg(m.head().pan), 10.0 + 1e-9);
      EXPECT_LT(rad_to_deg(m.head().tilt), -8.9);
      EXPECT_TRUE(m.head().moving);
    }
  }
  EXPECT_LE(max_rate, deg_to_rad(20.0) + 1e-9);
  EXPECT_GT(max_rate, deg_to_rad(19.9));
  EXPECT_NEAR(rad_to_deg(m.head().pan), 30.0, 1e-3);
  EXPECT_NEAR(rad_to_deg(m.head().tilt), -20.0, 1e-3);
  EXPECT_FALSE(m.head().moving);
}

TEST(Payloads, PanTiltCommandsOutsideTheLimitsAreRefusedAndChangeNothing) {
  PayloadsModel m(PayloadsParams{}, Rng(1));
  m.update(0.0);
  std::string why;
  ASSERT_TRUE(m.command_pan_tilt(deg_to_rad(170.0), deg_to_rad(60.0), deg_to_rad(60.0), &why));
  const struct {
    double pan, tilt, rate;
    const char* says;
  } bad[] = {
      {175.0, 0.0, 30.0, "pan"},  {-171.0, 0.0, 30.0, "pan"}, {0.0, 61.0, 30.0, "tilt"},
      {0.0, -31.0, 30.0, "tilt"}, {0.0, 0.0, 0.0, "rate"},    {0.0, 0.0, 61.0, "rate"},
      {0.0, 0.0, -5.0, "rate"},   {NAN, 0.0, 30.0, "pan"},    {0.0, INFINITY, 30.0, "tilt"},
  };
  for (const auto& b : bad) {
    why.clear();
    EXPECT_FALSE(
        m.command_pan_tilt(deg_to_rad(b.pan), deg_to_rad(b.tilt), deg_to_rad(b.rate), &why));
    EXPECT_EQ(why.rfind(b.says, 0), 0u) << why;
    EXPECT_DOUBLE_EQ(m.head().target_pan, deg_to_rad(170.0));
    EXPECT_DOUBLE_EQ(m.head().target_tilt, deg_to_rad(60.0));
    EXPECT_DOUBLE_EQ(m.head().rate, deg_to_rad(60.0));
  }
  for (int k = 1; k <= 4000; ++k) m.update(k * 0.001);
  EXPECT_NEAR(rad_to_deg(m.head().pan), 170.0, 1e-3);  // the travel's end, reached
  EXPECT_NEAR(rad_to_deg(m.head().tilt), 60.0, 1e-3);
  PayloadsParams none;
  none.pan_tilt.fitted = false;
  PayloadsModel n(none, Rng(1));
  EXPECT_FALSE(n.command_pan_tilt(0.0, 0.0, 0.1, &why));
  EXPECT_EQ(why, "no pan-tilt head fitted");
}

TEST(Payloads, AnOverCurrentSwitchesTheLoadOffAndLatchesUntilReset) {
  PayloadsModel m(one_light(), Rng(2));
  std::string why;
  double worst_on = 0.0;
  bool tripped = false;
  double trip_t = -1.0;
  for (int k = 0; k <= 5000; ++k) {
    const double t = k * 0.001;
    m.update(t);
    const PayloadsModel::Load& l = m.loads()[0];
    if (t < 1.0) {
      ASSERT_TRUE(l.on);
      worst_on = std::max(worst_on, std::abs(l.current_a - 2.0));
    }
    if (!tripped && l.fault) {
      tripped = true;
      trip_t = t;
      const std::vector<std::string> ev = m.take_events();
      ASSERT_EQ(ev.size(), 1u);
      const std::string head = "mast_light: over-current ";
      ASSERT_EQ(ev[0].rfind(head, 0), 0u) << ev[0];
      EXPECT_NEAR(std::stod(ev[0].substr(head.size())), 8.0, 0.3) << ev[0];
      EXPECT_NE(ev[0].find("(limit 5.0 A): switched off, latched"), std::string::npos) << ev[0];
    }
    if (k == 2500) {
      // Latched: off, reading 0 A, "on" refused, after the fault's window ended.
      EXPECT_FALSE(l.on);
      EXPECT_TRUE(l.fault);
      EXPECT_EQ(l.current_a, 0.0);
      EXPECT_NEAR(l.fault_current_a, 8.0, 0.3);
      EXPECT_FALSE(m.command_load(0, true, &why));
      EXPECT_EQ(why, "mast_light: over-current fault latched (reset it or switch it off)");
      EXPECT_TRUE(m.reset_fault(0, &why));
      EXPECT_FALSE(m.loads()[0].fault);
      EXPECT_FALSE(m.loads()[0].on);  // a reset does not switch it on
      EXPECT_EQ(m.take_events(), std::vector<std::string>{"mast_light: fault cleared"});
      EXPECT_TRUE(m.command_load(0, true, &why)) << why;
    }
  }
  EXPECT_LT(worst_on, 0.3);  // 2 A +- 6 sigma of 0.05 A
  ASSERT_TRUE(tripped);
  // Over the limit from t = 1.0 for trip_s (20 ms).
  EXPECT_NEAR(trip_t, 1.02, 1.5e-3);
  // The 10 ms spike at t = 3 s is shorter than trip_s: it does not trip.
  EXPECT_TRUE(m.loads()[0].on);
  EXPECT_FALSE(m.loads()[0].fault);
  EXPECT_NEAR(m.loads()[0].current_a, 2.0, 0.3);
  EXPECT_TRUE(m.take_events().empty());
}

TEST(Payloads, SwitchingOffClearsTheLatchToo) {
  PayloadsModel m(one_light(), Rng(4));
  for (int k = 0; k <= 1100; ++k) m.update(k * 0.001);
  ASSERT_TRUE(m.loads()[0].fault);
  m.take_events();
  std::string why;
  EXPECT_TRUE(m.command_load(0, false, &why));
  EXPECT_FALSE(m.loads()[0].fault);
  EXPECT_EQ(m.take_events(), std::vector<std::string>{"mast_light: fault cleared"});
  // Switched on again inside the fault's window: it trips again.
  EXPECT_TRUE(m.command_load(0, true, &why));
  for (int k = 1101; k <= 1200; ++k) m.update(k * 0.001);
  EXPECT_TRUE(m.loads()[0].fault);
  EXPECT_FALSE(m.command_load(3, true, &why));
  EXPECT_EQ(why, "no load channel 3");
  EXPECT_EQ(m.find("mast_light"), std::optional<size_t>(0));
  EXPECT_FALSE(m.find("nothing"));
}

TEST(Payloads, BadParametersAreNamed) {
  auto message = [](const PayloadsParams& p) {
    try {
      p.validate();
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  PayloadsParams p = one_light();
  p.loads[0].name = "Mast Light";
  EXPECT_EQ(message(p).rfind("LoadParams.name", 0), 0u);
  p = one_light();
  p.loads.push_back(p.loads[0]);
  EXPECT_NE(message(p).find("appears twice"), std::string::npos);
  p = one_light();
  p.loads[0].limit_a = 1.0;  // below the nominal draw
  EXPECT_EQ(message(p).rfind("LoadParams.current_a", 0), 0u);
  p = one_light();
  p.loads[0].faults = {{2.0, 1.0, 8.0}};
  EXPECT_EQ(message(p).rfind("LoadParams.faults", 0), 0u);
  p = one_light();
  p.pan_tilt.pan_deg = 175.0;
  EXPECT_EQ(message(p).rfind("PanTiltParams.pan_deg", 0), 0u);
  p = one_light();
  p.pan_tilt.max_rate_dps = 0.0;
  EXPECT_EQ(message(p).rfind("PanTiltParams.max_rate_dps", 0), 0u);
  p = PayloadsParams{};
  for (int i = 0; i < 9; ++i) {
    LoadParams l;
    l.name = "l" + std::to_string(i);
    p.loads.push_back(l);
  }
  EXPECT_EQ(message(p).rfind("PayloadsParams.loads", 0), 0u);
}

}  // namespace
}  // namespace vcm::sim
