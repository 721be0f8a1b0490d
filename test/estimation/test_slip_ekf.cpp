// SlipEkf: the prediction against the seed model, corrections, gating, slip hold, noslip,
// covariance conditioning and the options' validation.
#include "vcm/estimation/slip_ekf.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <stdexcept>

#include <Eigen/Eigenvalues>

#include "vcm/core/kinematic_model.hpp"
#include "vcm/core/units.hpp"

namespace vcm::estimation {
namespace {

SlipEkfOptions quiet_options() {
  // No process noise: the covariance propagation is then exactly F P F'.
  SlipEkfOptions o;
  o.position_noise = o.position_noise_per_speed = 0.0;
  o.slip_mean_walk = o.slip_mean_walk_per_accel = o.slip_mean_walk_per_slip = 0.0;
  o.slip_diff_walk = o.side_slip_walk = o.gyro_noise_density = o.gyro_bias_walk = 0.0;
  o.attitude_walk = 0.0;
  o.gnss_bias_fraction = 0.0;  // the GNSS bias states held
  return o;
}

EkfState moving_state(const SlipEkf& f) {
  EkfState s = f.initial_state(0.0, 10.0, -5.0, 0.3, 0.7, 0.05, 0.04, -0.03);
  s.x[kSlipL] = 0.08;
  s.x[kSlipR] = 0.12;
  s.x[kSlipS] = 0.02;
  s.x[kGyroBias] = 0.004;
  return s;
}

EkfInput moving_input() {
  EkfInput u;
  u.v_l = 3.9;
  u.v_r = 4.4;
  u.gyro = 0.2;
  u.speed_sigma = 0.02;
  return u;
}

TEST(SlipEkf, PredictionIsTheSeedModelWithTheGyroDrivingYaw) {
  SlipEkfOptions o;
  o.project_on_slope = false;
  const SlipEkf f(o);
  EkfState s = moving_state(f);
  const EkfInput u = moving_input();
  const StateVec x0 = s.x;
  const double dt = 0.01;
  f.predict(s, u, dt);

  const SkidSteerKinematics kin(o.track_gauge_m);
  // The model's slips: the states plus the turn rise h d^2 / m (m = 0.1, d = 0.04).
  const double rise = o.slip_turn_rise * 0.04 * 0.04 / 0.1;
  KinematicInput ki{u.v_l,      u.v_r,     x0[kSlipL] + rise, x0[kSlipR] + rise,
                    x0[kSlipS], x0[kRoll], x0[kPitch]};
  const PoseVec p = kin.step(PoseVec(x0[kX], x0[kY], x0[kYaw]), ki, dt);
  EXPECT_NEAR(s.x[kX], p[0], 1e-12);
  EXPECT_NEAR(s.x[kY], p[1], 1e-12);
  // psi_dot = (w_g - b_g) cos(phi)/cos(theta): the seed's attitude equation, w_z from the gyro.
  const double yaw =
      x0[kYaw] + dt * (u.gyro - x0[kGyroBias]) * std::cos(x0[kRoll]) / std::cos(x0[kPitch]);
  EXPECT_NEAR(s.x[kYaw], yaw, 1e-12);
  // Random walks keep their means.
  for (int i : {kSlipL, kSlipR, kSlipS, kGyroBias, kRoll, kPitch}) EXPECT_EQ(s.x[i], x0[i]);
  EXPECT_DOUBLE_EQ(s.t, dt);
}

TEST(SlipEkf, SlopeProjectionScalesTheHorizontalMotionByCosPitch) {
  const SlipEkf flat([] {
    SlipEkfOptions o;
    o.project_on_slope = false;
    return o;
  }());
  const SlipEkf proj{SlipEkfOptions{}};
  EkfState a = moving_state(flat), b = moving_state(proj);
  a.x[kPitch] = b.x[kPitch] = 0.2;
  const double x0 = a.x[kX], y0 = a.x[kY];
  flat.predict(a, moving_input(), 0.01);
  proj.predict(b, moving_input(), 0.01);
  EXPECT_NEAR(b.x[kX] - x0, std::cos(0.2) * (a.x[kX] - x0), 1e-12);
  EXPECT_NEAR(b.x[kY] - y0, std::cos(0.2) * (a.x[kY] - y0), 1e-12);
}

TEST(SlipEkf, CovariancePropagatesWithTheJacobianOfTheStep) {
  const SlipEkf f(quiet_options());
  EkfState s = moving_state(f);
  s.P = StateCov::Identity() * 1e-2;
  const EkfInput u = moving_input();
  const double dt = 0.01;
  // Numerical Jacobian of one step.
  StateCov F;
  for (int j = 0; j < kStateDim; ++j) {
    const double h = 1e-6;
    EkfState p = s, m = s;
    p.x[j] += h;
    m.x[j] -= h;
    f.predict(p, u, dt);
    f.predict(m, u, dt);
    StateVec d = (p.x - m.x) / (2 * h);
    d[kYaw] = wrap_angle(p.x[kYaw] - m.x[kYaw]) / (2 * h);
    F.col(j) = d;
  }
  const StateCov expected = F * s.P * F.transpose();
  f.predict(s, u, dt);
  EXPECT_LT((s.P - expected).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(SlipEkf, PositionUpdateMovesTowardTheFixAndShrinksTheCovariance) {
  SlipEkfOptions o;
  o.gnss_bias_fraction = 0.0;  // the fixes' errors white: a plain 2-D position update
  const SlipEkf f{o};
  EkfState s = moving_state(f);  // position sigma 0.3, uncorrelated
  const double px = s.P(kX, kX);
  const double r = 0.5 * 0.5;
  const UpdateInfo info = f.update_position(s, moving_input(), 11.0, -5.0, 0.5);
  ASSERT_EQ(info.result, UpdateResult::kAccepted);
  // Scalar Kalman update: gain P/(P+R).
  EXPECT_NEAR(s.x[kX], 10.0 + px / (px + r) * 1.0, 1e-12);
  EXPECT_NEAR(s.x[kY], -5.0, 1e-12);
  EXPECT_NEAR(s.P(kX, kX), px * r / (px + r), 1e-12);
  EXPECT_NEAR(s.P(kY, kY), px * r / (px + r), 1e-12);
  EXPECT_NEAR(info.nis, 1.0 / (px + r), 1e-12);
  // Nothing else moved or lost certainty.
  EXPECT_DOUBLE_EQ(s.x[kYaw], 0.7);
  EXPECT_NEAR(s.P(kYaw, kYaw), 0.05 * 0.05, 1e-15);
}

// A vehicle standing still under fixes whose error is mostly a Gauss-Markov bias (0.4 m per
// axis, 30 s) plus white noise (0.15 m), the receiver reporting the total: the filter that takes
// the fixes as white averages them and believes its position to a few centimetres while it is
// off by the bias (mean position NEES far above 2); the one with the bias states keeps the
// bias's uncertainty (mean NEES near 2, the position's two degrees of freedom).
TEST(SlipEkf, GnssBiasStatesKeepThePositionConsistentUnderCorrelatedErrors) {
  constexpr double kBias = 0.4, kWhite = 0.15, kTau = 30.0, kDt = 0.1;
  const double reported = std::hypot(kBias, kWhite);
  auto mean_nees = [&](double fraction) {
    SlipEkfOptions o;
    o.gnss_bias_fraction = fraction;
    o.gnss_bias_tau_s = kTau;
    const SlipEkf f(o);
    double sum = 0.0;
    long n = 0;
    for (uint32_t seed = 1; seed <= 8; ++seed) {
      std::mt19937 rng(seed);
      std::normal_distribution<double> g(0.0, 1.0);
      const double a = std::exp(-kDt / kTau);
      Eigen::Vector2d bias(kBias * g(rng), kBias * g(rng));
      auto fix = [&] { return Eigen::Vector2d(bias + kWhite * Eigen::Vector2d(g(rng), g(rng))); };
      const Eigen::Vector2d z0 = fix();
      EkfState s = f.initial_state(0.0, z0.x(), z0.y(), reported, 0.0, 0.01, 0.0, 0.0);
      const EkfInput u;  // standing: tracks and gyro still
      for (int k = 1; k <= 6000; ++k) {
        bias = a * bias + kBias * std::sqrt(1.0 - a * a) * Eigen::Vector2d(g(rng), g(rng));
        f.predict(s, u, kDt);
        const Eigen::Vector2d z = fix();
        f.update_position(s, u, z.x(), z.y(), reported, true);
        if (k * kDt < 60.0) continue;                 // past the start
        const Eigen::Vector2d err(s.x[kX], s.x[kY]);  // the truth is at the origin
        sum += err.dot(s.P.block<2, 2>(kX, kX).ldlt().solve(err));
        ++n;
      }
    }
    return sum / static_cast<double>(n);
  };
  const double white = mean_nees(0.0);
  const double biased = mean_nees(kBias / reported);
  std::printf("mean position NEES: white %.1f, with the bias states %.2f\n", white, biased);
  EXPECT_GT(white, 20.0);  // over-confident
  EXPECT_GT(biased, 1.0);
  EXPECT_LT(biased, 3.5);
}

TEST(SlipEkf, VelocityUpdateCorrectsTheMeanSlip) {
  const SlipEkf f{SlipEkfOptions{}};
  EkfState s = f.initial_state(0.0, 0.0, 0.0, 0.3, 0.0, 0.01, 0.0, 0.0);
  EkfInput u;
  u.v_l = u.v_r = 4.0;
  // Ground speed 3.6 m/s east: slip 0.1 on both tracks; the filter starts at 0.
  const double p0 = s.P(kSlipL, kSlipL);
  const UpdateInfo info = f.update_velocity(s, u, 3.6, 0.0, 0.05);
  ASSERT_EQ(info.result, UpdateResult::kAccepted);
  EXPECT_GT(s.x[kSlipL], 0.05);
  EXPECT_LE(s.x[kSlipL], 0.1 + 1e-9);
  EXPECT_NEAR(s.x[kSlipL], s.x[kSlipR], 1e-12);
  EXPECT_LT(s.P(kSlipL, kSlipL), p0);
}

TEST(SlipEkf, OutlierIsRejectedByTheGateAndAcceptedWhenForced) {
  SlipEkfOptions o;
  o.gnss_bias_fraction = 0.0;  // the gate's arithmetic below for white fixes
  const SlipEkf f{o};
  EkfState s = moving_state(f);
  const EkfState before = s;
  const UpdateInfo info = f.update_position(s, moving_input(), 60.0, -5.0, 0.5);
  EXPECT_EQ(info.result, UpdateResult::kGated);
  EXPECT_GT(info.nis, f.gate(2));
  EXPECT_EQ(s.x, before.x);
  EXPECT_EQ(s.P, before.P);
  // A fix just inside the gate is applied.
  const double d = std::sqrt(0.95 * f.gate(2) * (0.09 + 0.25));
  EXPECT_EQ(f.update_position(s, moving_input(), 10.0 + d, -5.0, 0.5).result,
            UpdateResult::kAccepted);
  EkfState t = before;
  EXPECT_EQ(f.update_position(t, moving_input(), 60.0, -5.0, 0.5, true).result,
            UpdateResult::kAccepted);
  EXPECT_NEAR(t.x[kX], 10.0 + 0.09 / (0.09 + 0.25) * 50.0, 1e-9);
}

TEST(SlipEkf, GateThresholdsAreChiSquareQuantiles) {
  EXPECT_NEAR(chi2_quantile(0.95, 1), 3.841458820694124, 1e-9);
  EXPECT_NEAR(chi2_quantile(0.99, 1), 6.634896601021214, 1e-9);
  EXPECT_NEAR(chi2_quantile(0.95, 2), 5.991464547107979, 1e-9);
  EXPECT_THROW(chi2_quantile(1.0, 1), std::invalid_argument);
  EXPECT_THROW(chi2_quantile(0.9, 3), std::invalid_argument);
}

TEST(SlipEkf, SlipsAreHeldAtStandstill) {
  const SlipEkf f{SlipEkfOptions{}};
  EkfState s = moving_state(f);
  EkfInput u;  // both tracks stopped
  u.gyro = 0.004;
  const double il = s.x[kSlipL], ir = s.x[kSlipR], is = s.x[kSlipS];
  const double pl = s.P(kSlipL, kSlipL), pr = s.P(kSlipR, kSlipR), ps = s.P(kSlipS, kSlipS);
  for (int k = 0; k < 200; ++k) {
    f.predict(s, u, 0.01);
    f.update_yaw_rate(s, u, 0.0);
    f.update_position(s, u, 10.0, -5.0, 0.3);
    f.update_velocity(s, u, 0.0, 0.0, 0.05);
  }
  EXPECT_EQ(s.x[kSlipL], il);
  EXPECT_EQ(s.x[kSlipR], ir);
  EXPECT_EQ(s.x[kSlipS], is);
  // No process noise on them either (the corrections may only shrink the correlations).
  EXPECT_LE(s.P(kSlipL, kSlipL), pl + 1e-15);
  EXPECT_LE(s.P(kSlipR, kSlipR), pr + 1e-15);
  EXPECT_LE(s.P(kSlipS, kSlipS), ps + 1e-15);
  // The stationary yaw-rate constraint measured the gyro bias (the gyro read 0 with b = 0.004).
  EXPECT_LT(std::abs(s.x[kGyroBias]), 0.001);
}

TEST(SlipEkf, OnlyTheStationaryTracksSlipIsHeld) {
  const SlipEkf f{SlipEkfOptions{}};
  EkfState s = moving_state(f);
  EkfInput u;
  u.v_l = 0.0;  // pivot on the left track: w_z = V_R (1 - i_R)/b, plus the gyro bias
  u.v_r = 2.0;
  u.gyro = 2.0 * (1.0 - 0.12) / 2.5 + 0.004;
  const double il = s.x[kSlipL], ir = s.x[kSlipR];
  f.predict(s, u, 0.1);
  EXPECT_EQ(f.update_velocity(s, u, 0.5, 0.5, 0.05).result, UpdateResult::kAccepted);
  EXPECT_EQ(s.x[kSlipL], il);
  EXPECT_NE(s.x[kSlipR], ir);
}

TEST(SlipEkf, ALockedTracksPatchSpeedComesFromTheOtherTrackAndTheGyro) {
  SlipEkfOptions o;
  o.project_on_slope = false;
  const SlipEkf f(o);
  EkfState s = moving_state(f);
  s.x[kRoll] = s.x[kPitch] = s.x[kSlipS] = 0.0;
  EkfInput u;
  u.v_l = 0.0;  // locked; its contact patch still slides with the body
  u.v_r = 3.0;
  u.gyro = 0.5;
  ASSERT_EQ(f.free_track(u), 0);  // the speed rule's choice
  f.set_free_track(s, u, 0);
  // Rigid body: V_P = V_Q - w_z b, so V_x = V_R (1 - i_R) - w_z b/2 (not V_R (1 - i_R)/2).
  const double wz = u.gyro - s.x[kGyroBias];
  const double vx = u.v_r * (1.0 - s.x[kSlipR]) - 0.5 * wz * o.track_gauge_m;
  EXPECT_NEAR(f.body_velocity(s, u).vx, vx, 1e-12);
  const double x0 = s.x[kX], y0 = s.x[kY], yaw = s.x[kYaw];
  f.predict(s, u, 0.001);
  EXPECT_NEAR(s.x[kX] - x0, 0.001 * vx * std::cos(yaw), 1e-6);
  EXPECT_NEAR(s.x[kY] - y0, 0.001 * vx * std::sin(yaw), 1e-6);
  // The yaw-rate constraint defines that patch speed: nothing to correct.
  EXPECT_EQ(f.update_yaw_rate(s, u, 0.5).result, UpdateResult::kSkipped);
  // A slow (free) track reports its slip from that patch speed, clamped like the plant's.
  u.v_l = 0.4;
  double il = 0.0, ir = 0.0;
  f.track_slips(s, u, &il, &ir);
  const double patch = u.v_r * (1.0 - s.x[kSlipR]) - wz * o.track_gauge_m;
  EXPECT_NEAR(il, std::clamp((u.v_l - patch) / u.v_l, -1.0, 1.0), 1e-12);
  EXPECT_NEAR(ir, s.x[kSlipR], 1e-12);
  u.v_l = 0.05;  // below slip_hold_speed_mps: the seed's convention 0
  f.track_slips(s, u, &il, &ir);
  EXPECT_EQ(il, 0.0);
}

TEST(SlipEkf, ATrackThatStopsBeingFreeRestartsItsSlipFromItsPatchSpeed) {
  SlipEkfOptions o;
  o.slip_turn_rise = 0.0;  // the state is then the slip itself
  const SlipEkf f(o);
  EkfState s = moving_state(f);
  const EkfInput u = moving_input();
  f.set_free_track(s, u, 0);
  EXPECT_EQ(s.free, 0);
  EXPECT_EQ(s.x[kSlipL], 0.08);  // becoming free: the slip is held as it is
  const double wz = u.gyro - s.x[kGyroBias];
  const double patch = u.v_r * (1.0 - s.x[kSlipR]) - wz * o.track_gauge_m;
  s.P(kSlipL, kX) = s.P(kX, kSlipL) = 0.01;
  f.set_free_track(s, u, -1);
  EXPECT_EQ(s.free, -1);
  EXPECT_NEAR(s.x[kSlipL], (u.v_l - patch) / u.v_l, 1e-12);
  EXPECT_EQ(s.P(kSlipL, kSlipL), o.initial_slip_sigma * o.initial_slip_sigma);
  EXPECT_EQ(s.P(kSlipL, kX), 0.0);
  // noslip has no free track.
  SlipEkfOptions n;
  n.estimate_slips = false;
  const SlipEkf g(n);
  EkfState t = moving_state(g);
  g.set_free_track(t, u, 1);
  EXPECT_EQ(t.free, -1);
}

TEST(SlipEkf, WithoutGnssATrackTheRatioProposesBecomesFreeOnlyIfItSlides) {
  SlipEkfOptions o;
  o.project_on_slope = false;
  o.slip_turn_rise = 0.0;  // the states are the slips
  o.free_track_slide_slip = -0.3;
  const SlipEkf f(o);
  EkfState none = moving_state(f);
  none.x[kSlipL] = 0.02;
  none.x[kSlipR] = 0.05;
  EkfInput u = moving_input();
  u.v_l = 2.0;  // half the right track's speed: the ratio rule proposes the left
  u.v_r = 4.0;
  const double b = o.track_gauge_m, bias = none.x[kGyroBias];
  // The gyro rate at which the left patch moves at V_L (1 - slip), the right track at its slip.
  auto gyro_for = [&](double slip_l) {
    return (u.v_r * (1.0 - 0.05) - u.v_l * (1.0 - slip_l)) / b + bias;
  };
  ASSERT_EQ(f.free_track(u), 0);
  // A braked inner track that grips (its slip near 0): not free.
  u.gyro = gyro_for(0.02);
  EXPECT_EQ(f.free_track(none, u), -1);
  EkfState gripping = none;
  gripping.x[kSlipL] = -0.25;  // nor at a slip above free_track_slide_slip
  EXPECT_EQ(f.free_track(gripping, u), -1);
  // One that slides (its patch 60 % faster than its belt) becomes free.
  EkfState slid = none;
  slid.x[kSlipL] = -0.6;
  u.gyro = gyro_for(-0.6);
  EXPECT_EQ(f.free_track(slid, u), 0);
  // A free track stays free while the ratio proposes it, whatever its patch speed says.
  EkfState left = none;
  f.set_free_track(left, u, 0);
  u.gyro = gyro_for(0.02);
  double il = 0.0, ir = 0.0;
  f.track_slips(left, u, &il, &ir);
  ASSERT_NEAR(il, 0.02, 1e-9);
  EXPECT_EQ(f.free_track(left, u), 0);
  // ... and not once the ratio does not.
  u.v_l = 3.5;
  EXPECT_EQ(f.free_track(left, u), -1);
  // A track below free_track_speed_mps is free whatever its slip.
  u.v_l = 0.3;
  EXPECT_EQ(f.free_track(none, u), 0);
  // free_track_slide_slip 1 (the default): the ratio alone.
  SlipEkfOptions r = o;
  r.free_track_slide_slip = 1.0;
  const SlipEkf g(r);
  u.v_l = 2.0;
  u.gyro = gyro_for(0.02);
  EXPECT_EQ(g.free_track(none, u), 0);
}

TEST(SlipEkf, TheVelocityLikelihoodPrefersTheChoiceThatExplainsTheFix) {
  SlipEkfOptions o;
  o.project_on_slope = false;
  const SlipEkf f(o);
  EkfState none = moving_state(f);
  none.x[kRoll] = none.x[kPitch] = none.x[kSlipS] = 0.0;
  EkfInput u = moving_input();
  u.v_l = 0.8;  // a braked left track
  EkfState left = none;
  f.set_free_track(left, u, 0);
  // The body still moves as the right track's patch says: V_x = V_R (1 - i_R) - w_z b/2.
  const double vx = f.body_velocity(left, u).vx;
  ASSERT_GT(std::abs(vx - f.body_velocity(none, u).vx), 0.5);
  const double yaw = none.x[kYaw];
  const double ve = vx * std::cos(yaw), vn = vx * std::sin(yaw);
  const double l_left = f.velocity_log_likelihood(left, u, ve, vn, 0.05);
  const double l_none = f.velocity_log_likelihood(none, u, ve, vn, 0.05);
  EXPECT_TRUE(std::isfinite(l_left));
  EXPECT_GT(l_left, l_none + 10.0);
  // The same velocity measured from the "none" model's own speed reverses the preference.
  const double vx0 = f.body_velocity(none, u).vx;
  EXPECT_GT(f.velocity_log_likelihood(none, u, vx0 * std::cos(yaw), vx0 * std::sin(yaw), 0.05),
            f.velocity_log_likelihood(left, u, vx0 * std::cos(yaw), vx0 * std::sin(yaw), 0.05));
}

TEST(SlipEkf, YawRateConstraintCorrectsTheSlipDifferenceNotTheMean) {
  const SlipEkf f{SlipEkfOptions{}};
  EkfState s = f.initial_state(0.0, 0.0, 0.0, 0.3, 0.0, 0.01, 0.0, 0.0);
  EkfInput u;
  u.v_l = 3.0;
  u.v_r = 4.0;
  // Model yaw rate with zero slips: (4 - 3)/2.5 = 0.4 rad/s; the gyro says 0.2.
  const StateVec x0 = s.x;
  EXPECT_EQ(f.update_yaw_rate(s, u, 0.2, true).result, UpdateResult::kAccepted);
  const double d = s.x[kSlipR] - s.x[kSlipL];
  EXPECT_GT(d, 0.02);  // the outer (right) track slips more
  EXPECT_NEAR(s.x[kSlipL] + s.x[kSlipR], 0.0, 1e-12);
  for (int i : {kX, kY, kYaw, kSlipS, kRoll, kPitch}) EXPECT_EQ(s.x[i], x0[i]);
}

TEST(SlipEkf, TurnRiseIsHOverTheMeanTimesTheDifferenceSquaredWithItsJacobian) {
  SlipEkfOptions o;
  o.slip_turn_rise = 0.1;
  o.slip_turn_rise_min_slip = 0.02;
  const SlipEkf f(o);
  EkfState s = moving_state(f);  // i_L 0.08, i_R 0.12 (m 0.1, d 0.04); tracks 3.9 and 4.4 m/s
  const EkfInput u = moving_input();
  double l = 0.0, r = 0.0;
  Eigen::Matrix2d E;
  f.effective_slips(s.x, -1, u, &l, &r, &E);
  EXPECT_NEAR(l, 0.08 + 0.1 * 0.0016 / 0.1, 1e-12);
  EXPECT_NEAR(r, 0.12 + 0.1 * 0.0016 / 0.1, 1e-12);
  // E against central differences of the states.
  const double h = 1e-6;
  for (int j = 0; j < 2; ++j) {
    StateVec xp = s.x, xm = s.x;
    xp[kSlipL + j] += h;
    xm[kSlipL + j] -= h;
    double lp, rp, lm, rm;
    f.effective_slips(xp, -1, u, &lp, &rp);
    f.effective_slips(xm, -1, u, &lm, &rm);
    EXPECT_NEAR(E(0, j), (lp - lm) / (2 * h), 1e-6) << j;
    EXPECT_NEAR(E(1, j), (rp - rm) / (2 * h), 1e-6) << j;
  }
  EXPECT_GT(E(1, 1), 1.0);  // a larger right slip widens the difference and raises the mean
  // Below the floor, c fades to 0 with the mean: h m / floor^2.
  s.x[kSlipL] = -0.015;
  s.x[kSlipR] = 0.035;  // m 0.01, d 0.05
  f.effective_slips(s.x, -1, u, &l, &r);
  EXPECT_NEAR(l, -0.015 + 0.1 * 0.01 / (0.02 * 0.02) * 0.0025, 1e-12);
  // The rise is at most the mean itself.
  s.x[kSlipL] = -0.1;
  s.x[kSlipR] = 0.2;  // m 0.05, d 0.3: h d^2 / m = 0.18 > 0.05
  f.effective_slips(s.x, -1, u, &l, &r);
  EXPECT_NEAR(l, -0.1 + 0.05, 1e-12);
  EXPECT_NEAR(r, 0.2 + 0.05, 1e-12);
  // No rise with a stopped or a free track, or with the option off.
  s.x[kSlipL] = 0.08;
  s.x[kSlipR] = 0.12;
  EkfInput braked = u;
  braked.v_l = 0.3;  // free: below 0.5 m/s while the other runs
  f.effective_slips(s.x, 0, braked, &l, &r);
  EXPECT_EQ(l, 0.08);
  EXPECT_EQ(r, 0.12);
  o.slip_turn_rise = 0.0;
  SlipEkf(o).effective_slips(s.x, -1, u, &l, &r);
  EXPECT_EQ(l, 0.08);
  EXPECT_EQ(r, 0.12);
}

TEST(SlipEkf, YawRateConstraintMovesTheMeanSlipAlongTheTurnRise) {
  // A steady turn on mud: base slips 0.03/0.05 (m 0.04, d 0.02). The gyro reads less yaw rate
  // than the model: the difference widens, the base mean stays (consider update) and the
  // model's mean slip climbs by h (d'^2 - d^2) / m.
  SlipEkfOptions o;
  o.slip_turn_rise = 0.11;
  const SlipEkf f(o);
  EkfState s = f.initial_state(0.0, 0.0, 0.0, 0.3, 0.0, 0.01, 0.0, 0.0);
  s.x[kSlipL] = 0.03;
  s.x[kSlipR] = 0.05;
  EkfInput u;
  u.v_l = 3.5;
  u.v_r = 4.0;
  double l0, r0;
  f.effective_slips(s.x, -1, u, &l0, &r0);
  const double wz0 = (u.v_r * (1 - r0) - u.v_l * (1 - l0)) / o.track_gauge_m;
  ASSERT_EQ(f.update_yaw_rate(s, u, wz0 - 0.05, true).result, UpdateResult::kAccepted);
  const double m = 0.5 * (s.x[kSlipL] + s.x[kSlipR]), d = s.x[kSlipR] - s.x[kSlipL];
  EXPECT_NEAR(m, 0.04, 1e-12);  // the base mean: untouched
  EXPECT_GT(d, 0.03);           // the difference: wider
  double l, r;
  f.effective_slips(s.x, -1, u, &l, &r);
  EXPECT_NEAR(0.5 * (l + r) - 0.04, 0.11 * d * d / 0.04, 1e-12);
  EXPECT_GT(0.5 * (l + r) - 0.5 * (l0 + r0), 0.11 * (0.03 * 0.03 - 0.02 * 0.02) / 0.04);
}

TEST(SlipEkf, NoslipKeepsTheSlipsAtZero) {
  SlipEkfOptions o;
  o.estimate_slips = false;
  const SlipEkf f(o);
  EkfState s = f.initial_state(0.0, 0.0, 0.0, 0.3, 0.0, 0.01, 0.0, 0.0);
  EkfInput u;
  u.v_l = 3.0;
  u.v_r = 4.0;
  u.gyro = 0.25;
  for (int k = 0; k < 100; ++k) {
    f.predict(s, u, 0.01);
    f.update_yaw_rate(s, u, 0.25);
    f.update_velocity(s, u, 3.0, 0.4, 0.05, true);
    f.update_position(s, u, s.x[kX] + 0.1, s.x[kY], 0.3);
    ASSERT_TRUE(f.condition(s));
  }
  for (int i : {kSlipL, kSlipR, kSlipS}) {
    EXPECT_EQ(s.x[i], 0.0);
    EXPECT_EQ(s.P.row(i).norm(), 0.0);
  }
  // In motion, noslip does not apply the track-model yaw-rate constraint.
  EXPECT_EQ(f.update_yaw_rate(s, u, 0.25).result, UpdateResult::kSkipped);
}

TEST(SlipEkf, SlipsAreClampedToTheirPhysicalRange) {
  const SlipEkf f{SlipEkfOptions{}};
  EkfState s = f.initial_state(0.0, 0.0, 0.0, 0.3, 0.0, 0.01, 0.0, 0.0);
  s.P(kSlipL, kSlipL) = s.P(kSlipR, kSlipR) = 100.0;
  EkfInput u;
  u.v_l = u.v_r = 4.0;
  f.update_velocity(s, u, -30.0, 0.0, 0.05, true);  // would need i = 8.5
  EXPECT_LE(s.x[kSlipL], f.options().slip_max);
  EXPECT_LE(s.x[kSlipR], f.options().slip_max);
}

TEST(SlipEkf, ConditionRepairsANonPositiveDefiniteCovariance) {
  const SlipEkf f{SlipEkfOptions{}};
  EkfState s = moving_state(f);
  s.P(kX, kY) = s.P(kY, kX) = 1.0;  // |corr| > 1
  s.P(kYaw, kX) = 0.3;              // asymmetric
  ASSERT_TRUE(f.condition(s));
  EXPECT_EQ(s.P, s.P.transpose());
  Eigen::SelfAdjointEigenSolver<StateCov> es(s.P);
  EXPECT_GE(es.eigenvalues().minCoeff(), SlipEkf::kMinVariance * 0.5);
  s.P(0, 0) = NAN;
  EXPECT_FALSE(f.condition(s));
}

TEST(SlipEkf, GnssSigmaFromTheFixKindAndHdop) {
  const SlipEkf f{SlipEkfOptions{}};
  GnssFix g;
  g.kind = FixKind::kDgps;
  g.sigma_m = 0.3;
  EXPECT_DOUBLE_EQ(*f.gnss_sigma(g), 0.3);  // the receiver's own estimate
  g.sigma_m = 0.0;
  g.hdop = 2.0;
  EXPECT_DOUBLE_EQ(*f.gnss_sigma(g), 1.0);  // DGPS 0.5 m x HDOP 2
  g.kind = FixKind::kRtkFixed;
  g.hdop = 0.1;
  EXPECT_DOUBLE_EQ(*f.gnss_sigma(g), f.options().gnss_sigma_floor_m);
  g.kind = FixKind::kNone;
  EXPECT_FALSE(f.gnss_sigma(g).has_value());
}

TEST(SlipEkfOptions, ValidateNamesTheBadField) {
  auto message = [](auto mutate) {
    SlipEkfOptions o;
    mutate(o);
    try {
      o.validate();
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(message([](SlipEkfOptions& o) { o.track_gauge_m = 0.0; }).find("track_gauge_m"),
            std::string::npos);
  EXPECT_NE(message([](SlipEkfOptions& o) { o.slip_max = 2.0; }).find("slip_max"),
            std::string::npos);
  EXPECT_NE(message([](SlipEkfOptions& o) { o.gate_probability = 1.0; }).find("gate_probability"),
            std::string::npos);
  EXPECT_NE(message([](SlipEkfOptions& o) { o.initial_yaw = NAN; }).find("initial_yaw"),
            std::string::npos);
  EXPECT_NE(message([](SlipEkfOptions& o) { o.slip_turn_rise = -0.1; }).find("slip_turn_rise"),
            std::string::npos);
  EXPECT_NE(message([](SlipEkfOptions& o) {
              o.slip_turn_rise_min_slip = 0.0;
            }).find("slip_turn_rise_min_slip"),
            std::string::npos);
  EXPECT_NE(message([](SlipEkfOptions& o) {
              o.free_track_slide_slip = -1.5;
            }).find("free_track_slide_slip"),
            std::string::npos);
  EXPECT_EQ(message([](SlipEkfOptions&) {}), "");
  SlipEkfOptions bad;
  bad.counts_per_rev = -1.0;
  EXPECT_THROW(SlipEkf{bad}, std::invalid_argument);
}

}  // namespace
}  // namespace vcm::estimation
