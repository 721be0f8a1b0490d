// TrackModelAdapter: the online fit of the track-speed difference model's k_d and c_d scales.
#include "vcm/mpc/track_model_adapter.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <stdexcept>
#include <string>

namespace vcm::mpc {
namespace {

constexpr double kKd = 0.83, kCd = 0.83, kVeps = 0.5, kDt = 0.05;

// Drives a difference model with scales (sk, sc) for t_s seconds at 3 m/s under random brake
// differences (held 0.5 s), feeding the fit; returns the final D.
double drive(TrackModelAdapter* fit, double sk, double sc, double t_s, std::mt19937* rng,
             double d0 = 0.0, double noise = 0.0) {
  std::uniform_real_distribution<double> pick(-0.6, 0.6);
  std::normal_distribution<double> meas(0.0, 1.0);
  double d = d0, db = 0.0;
  const int n = static_cast<int>(t_s / kDt);
  for (int i = 0; i < n; ++i) {
    if (i % 10 == 0) db = pick(*rng);
    const double next = d + kDt * (sk * kKd * db * std::tanh(3.0 / kVeps) - sc * kCd * d);
    fit->add(d + noise * meas(*rng), 3.0, db, next + noise * meas(*rng), kDt);
    d = next;
  }
  return d;
}

TEST(TrackModelAdapter, RecoversTheScalesOfAFasterSoil) {
  // Noise-free data and a negligible prior: the least-squares fit is exact.
  TrackModelAdapterOptions weak;
  weak.prior_weight = 1e-9;
  TrackModelAdapter exact(weak, kKd, kCd, kVeps);
  std::mt19937 rng(3);
  drive(&exact, 4.0, 0.5, 20.0, &rng);
  EXPECT_NEAR(exact.scales()(0), 4.0, 1e-4);
  EXPECT_NEAR(exact.scales()(1), 0.5, 1e-4);
  // The default prior (0.05 against ~0.4 of information per forgetting time here) pulls the
  // k_d scale towards 1, by less than a fifth of the way.
  TrackModelAdapter fit({}, kKd, kCd, kVeps);
  std::mt19937 rng2(3);
  drive(&fit, 4.0, 0.5, 20.0, &rng2);
  EXPECT_GT(fit.scales()(0), 1.0 + 0.8 * 3.0);
  EXPECT_LT(fit.scales()(0), 4.0);
  EXPECT_NEAR(fit.scales()(1), 0.5, 0.1);
}

TEST(TrackModelAdapter, MeasurementNoiseOfTheEncodersStillGivesTheScales) {
  TrackModelAdapter fit({}, kKd, kCd, kVeps);
  std::mt19937 rng(5);
  drive(&fit, 4.0, 0.5, 20.0, &rng, 0.0, 0.005);  // 5 mm/s on D
  EXPECT_NEAR(fit.scales()(0), 4.0, 0.8);         // within the prior's shrinkage and the noise
  EXPECT_NEAR(fit.scales()(1), 0.5, 0.15);
}

TEST(TrackModelAdapter, WithoutExcitationTheIdentifiedValuesStand) {
  TrackModelAdapter fit({}, kKd, kCd, kVeps);
  for (int i = 0; i < 400; ++i) fit.add(0.0, 3.0, 0.0, 0.0, kDt);  // straight, no brake
  EXPECT_NEAR(fit.scales()(0), 1.0, 1e-12);
  EXPECT_NEAR(fit.scales()(1), 1.0, 1e-12);
}

TEST(TrackModelAdapter, ForgetsAnOldSoil) {
  TrackModelAdapter fit({}, kKd, kCd, kVeps);
  std::mt19937 rng(7);
  const double d = drive(&fit, 6.0, 0.4, 15.0, &rng);
  ASSERT_GT(fit.scales()(0), 5.0);
  drive(&fit, 1.0, 1.0, 45.0, &rng, d);  // 9 forgetting times on firm soil
  EXPECT_NEAR(fit.scales()(0), 1.0, 0.1);
  EXPECT_NEAR(fit.scales()(1), 1.0, 0.1);
}

TEST(TrackModelAdapter, ScalesAreClampedAndBadSamplesIgnored) {
  TrackModelAdapter fit({}, kKd, kCd, kVeps);
  std::mt19937 rng(9);
  drive(&fit, 40.0, 0.05, 20.0, &rng);
  EXPECT_DOUBLE_EQ(fit.scales()(0), 12.0);
  EXPECT_DOUBLE_EQ(fit.scales()(1), 0.2);
  fit.reset();
  EXPECT_DOUBLE_EQ(fit.scales()(0), 1.0);
  // Non-finite, non-positive dt and slow samples change nothing.
  fit.add(std::nan(""), 3.0, 0.5, 1.0, kDt);
  fit.add(0.0, 3.0, 0.5, 1.0, 0.0);
  fit.add(0.0, 0.5, 0.5, 1.0, kDt);  // below min_speed_mps
  EXPECT_DOUBLE_EQ(fit.scales()(0), 1.0);
  EXPECT_DOUBLE_EQ(fit.scales()(1), 1.0);
}

TEST(TrackModelAdapter, BadOptionsAreNamed) {
  auto what = [](TrackModelAdapterOptions o) {
    try {
      TrackModelAdapter f(o, kKd, kCd, kVeps);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  TrackModelAdapterOptions o;
  o.tau_s = 0.0;
  EXPECT_NE(what(o).find("tau_s"), std::string::npos);
  o = {};
  o.kd_scale_max = 0.5;
  EXPECT_NE(what(o).find("kd_scale_max"), std::string::npos);
  o = {};
  o.cd_scale_min = 1.5;
  EXPECT_NE(what(o).find("cd_scale_min"), std::string::npos);
  EXPECT_THROW(TrackModelAdapter({}, -1.0, kCd, kVeps), std::invalid_argument);
}

}  // namespace
}  // namespace vcm::mpc
