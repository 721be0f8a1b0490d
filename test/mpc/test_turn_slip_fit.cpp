// TurnSlipFit: the online fit of the slip difference a turn makes, i_R - i_L = delta + kappa r.
#include "vcm/mpc/turn_slip_fit.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <stdexcept>
#include <string>

namespace vcm::mpc {
namespace {

constexpr double kDt = 0.05;

// Weaves at mean track speed v for t_s seconds (the track-speed difference a sine of period
// 4 s, |r| up to r_max), the slips following delta + kappa r with measurement noise; feeds the
// fit.
void weave(TurnSlipFit* fit, double delta, double kappa, double t_s, double v = 3.0,
           double r_max = 0.4, double noise = 0.0, unsigned seed = 1) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  const int n = static_cast<int>(t_s / kDt);
  const double vs = std::hypot(v, fit->options().v_soft_mps);
  for (int i = 0; i < n; ++i) {
    const double r = r_max * std::sin(2.0 * M_PI * i * kDt / 4.0);
    const double d = r * vs;
    const double di = delta + kappa * r;
    const double im = 0.05;
    fit->add(im - 0.5 * di + noise * n01(rng), im + 0.5 * di + noise * n01(rng), v - 0.5 * d,
             v + 0.5 * d, kDt);
  }
}

TEST(TurnSlipFit, RecoversTheSlipDifferenceOfATurn) {
  TurnSlipFitOptions weak;
  weak.prior_weight = 1e-9;
  TurnSlipFit exact(weak);
  weave(&exact, 0.02, 0.55, 20.0);
  EXPECT_NEAR(exact.gain(), 0.55, 1e-6);
  EXPECT_NEAR(exact.offset(), 0.02, 1e-5);  // delta keeps its fixed, negligible prior
  // With the shipped prior and the estimator's noise (0.01 per track), after 30 s of weaving.
  TurnSlipFit fit;
  weave(&fit, 0.02, 0.55, 30.0, 3.0, 0.4, 0.01, 7);
  EXPECT_NEAR(fit.gain(), 0.55, 0.03);
  EXPECT_NEAR(fit.offset(), 0.02, 0.01);
}

TEST(TurnSlipFit, WithoutTurnsThePriorStands) {
  TurnSlipFit fit;
  EXPECT_EQ(fit.gain(), fit.options().prior_gain);
  weave(&fit, 0.03, 0.7, 60.0, 3.0, 0.0);  // straight: r = 0
  EXPECT_NEAR(fit.gain(), fit.options().prior_gain, 1e-9);
  EXPECT_NEAR(fit.offset(), 0.03, 1e-3);  // the offset is seen
  EXPECT_LT(fit.excitation(), 1e-12);
}

TEST(TurnSlipFit, SlowSamplesAndSpinningTurnsAreSkipped) {
  TurnSlipFit fit;
  weave(&fit, 0.0, 0.5, 20.0, 0.8);  // below min_speed_mps
  EXPECT_EQ(fit.gain(), fit.options().prior_gain);
  EXPECT_EQ(fit.excitation(), 0.0);
  // Every sample beyond max_ratio (a spinning track) is skipped.
  fit.add(0.0, 0.9, 2.0, 4.0, kDt);  // r = 2 / 3.04
  EXPECT_EQ(fit.excitation(), 0.0);
  fit.add(0.0, 0.1, 2.9, 3.1, kDt);  // r = 0.066: taken
  EXPECT_GT(fit.excitation(), 0.0);
  // Non-finite samples change nothing.
  const double g = fit.gain(), e = fit.excitation();
  fit.add(NAN, 0.1, 3.0, 3.0, kDt);
  fit.add(0.0, 0.1, 3.0, INFINITY, kDt);
  fit.add(0.0, 0.1, 3.0, 3.0, -kDt);
  EXPECT_EQ(fit.gain(), g);
  EXPECT_EQ(fit.excitation(), e);
}

TEST(TurnSlipFit, TheGainIsClampedAndForgets) {
  TurnSlipFit fit;
  weave(&fit, 0.0, 1.3, 20.0);
  EXPECT_EQ(fit.gain(), fit.options().gain_max);
  // The ground changes to a firmer one: the fit follows within a few forgetting times.
  weave(&fit, 0.0, 0.15, 40.0);
  EXPECT_NEAR(fit.gain(), 0.15, 0.03);
  fit.reset();
  EXPECT_EQ(fit.gain(), fit.options().prior_gain);
  EXPECT_EQ(fit.excitation(), 0.0);
}

TEST(TurnSlipFit, RatioIsTheTrackSpeedDifferenceOverTheSoftenedSpeed) {
  const TurnSlipFit fit;
  EXPECT_NEAR(fit.ratio(2.0, 4.0), 2.0 / std::hypot(3.0, 0.5), 1e-12);
  EXPECT_NEAR(fit.ratio(-0.2, 0.2), 0.4 / 0.5, 1e-12);  // a pivot: finite
}

TEST(TurnSlipFitOptions, BadFieldsAreNamed) {
  auto named = [](TurnSlipFitOptions o, const std::string& field) {
    try {
      o.validate();
    } catch (const std::invalid_argument& e) {
      return std::string(e.what()).find(field) != std::string::npos;
    }
    return false;
  };
  TurnSlipFitOptions o;
  o.tau_s = 0.0;
  EXPECT_TRUE(named(o, "tau_s"));
  o = {};
  o.gain_max = 1.0;
  EXPECT_TRUE(named(o, "gain_max"));
  o = {};
  o.prior_gain = 0.9;  // above gain_max
  EXPECT_TRUE(named(o, "prior_gain"));
  o = {};
  o.max_ratio = NAN;
  EXPECT_TRUE(named(o, "max_ratio"));
  EXPECT_THROW(TurnSlipFit{o}, std::invalid_argument);
}

}  // namespace
}  // namespace vcm::mpc
