// SlipEstimator: initialisation, delayed and out-of-order messages, refused inputs, time-outs
// and statuses, slip convergence on a synthetic track, noslip, reset.
#include "vcm/estimation/slip_estimator.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <functional>
#include <stdexcept>
#include <vector>

#include "vcm/core/units.hpp"

namespace vcm::estimation {
namespace {

// Sensor messages of a vehicle that follows the seed model exactly: constant track speeds and
// slips, so the truth is known. Encoders 50 Hz (cumulative counts), IMU 100 Hz, GNSS 10 Hz.
struct Synth {
  double b = 2.5, r = 0.3, cpr = 4096;
  double v_l = 4.0, v_r = 4.0, slip_l = 0.1, slip_r = 0.1;
  double bias = 0.003;
  double gnss_noise = 0.0;  // deterministic +- pattern amplitude [m]
  Pose2 pose{10.0, 20.0, 0.3};
  double t = 0.0, ang_l = 0.0, ang_r = 0.0;
  int k = 0;  // 1 ms ticks
  // A 6-axis IMU: the specific force of the level body, the mean over each sample interval.
  bool six_axis = false;
  double accel_bias_x = 0.0;
  double dv_x = 0.0;  // change of the forward speed since the last IMU sample

  double vx() const { return 0.5 * (v_l * (1 - slip_l) + v_r * (1 - slip_r)); }
  double wz() const { return (v_r * (1 - slip_r) - v_l * (1 - slip_l)) / b; }

  struct Batch {
    std::vector<EncoderReading> enc;
    std::vector<ImuReading> imu;
    std::vector<GnssFix> gnss;  // stamped with their time of validity
  };
  // Samples at the current instant, then advances by 1 ms.
  void sample(Batch* out) {
    if (k % 20 == 0) {
      const double per_rad = cpr / (2 * kPi);
      out->enc.push_back({t, static_cast<int64_t>(std::floor(ang_l * per_rad)),
                          static_cast<int64_t>(std::floor(ang_r * per_rad))});
    }
    if (k % 10 == 0) {
      ImuReading m{t, wz() + bias, 0.0, 0.0};
      if (six_axis) {
        m.six_axis = true;
        m.accel_x = dv_x / 0.01 + accel_bias_x;
        m.accel_y = wz() * vx();
        m.accel_z = kGravity;
      }
      dv_x = 0.0;
      out->imu.push_back(m);
    }
    if (k % 100 == 0) {
      GnssFix f;
      f.t = t;
      f.kind = FixKind::kDgps;
      const double s = (k / 100) % 2 == 0 ? 1.0 : -1.0;
      f.x = pose.x + s * gnss_noise;
      f.y = pose.y - s * gnss_noise;
      f.sigma_m = 0.3;
      f.hdop = 0.9;
      f.speed_mps = vx();
      f.course = pose.yaw;
      f.has_velocity = f.speed_mps > 0.5;
      out->gnss.push_back(f);
    }
    const double dt = 0.001;
    pose.x += dt * vx() * std::cos(pose.yaw);
    pose.y += dt * vx() * std::sin(pose.yaw);
    pose.yaw = wrap_angle(pose.yaw + dt * wz());
    ang_l += dt * v_l / r;
    ang_r += dt * v_r / r;
    t = (++k) * dt;
  }
  // Sets the slips of both tracks, the speed's change counted for the accelerometer.
  void set_slips(double l, double r) {
    const double before = vx();
    slip_l = l;
    slip_r = r;
    dv_x += vx() - before;
  }
  // Everything sampled in [t, t + duration).
  Batch run(double duration) {
    Batch b;
    const int n = static_cast<int>(std::lround(duration * 1000));
    for (int i = 0; i < n; ++i) sample(&b);
    return b;
  }
};

SlipEstimatorOptions options(bool slips = true) {
  SlipEstimatorOptions o;
  o.ekf.initial_yaw = 0.3;
  o.ekf.estimate_slips = slips;
  return o;
}

// Feeds a synthetic run in 50 ms control steps. GNSS fixes are delivered `latency` after their
// time of validity; `mutate` may change each fix as it is delivered.
void drive(SlipEstimator& est, Synth& s, double duration, double latency = 0.1,
           std::function<void(GnssFix&)> mutate = {}) {
  std::vector<GnssFix> pending;
  const int steps = static_cast<int>(std::lround(duration / 0.05));
  for (int i = 0; i < steps; ++i) {
    const Synth::Batch b = s.run(0.05);
    const double t = s.t;
    for (const auto& m : b.enc) est.add(m);
    for (const auto& m : b.imu) est.add(m);
    pending.insert(pending.end(), b.gnss.begin(), b.gnss.end());
    for (auto it = pending.begin(); it != pending.end();) {
      if (it->t + latency <= t + 1e-9) {
        GnssFix f = *it;
        if (mutate) mutate(f);
        est.add(f);
        it = pending.erase(it);
      } else {
        ++it;
      }
    }
    est.update(t);
  }
}

TEST(SlipEstimator, WaitsForTheFirstFixThenTracksTheTruth) {
  SlipEstimator est(options());
  Synth s;
  est.update(0.0);
  EXPECT_EQ(est.status(), EstimatorStatus::kUninitialised);
  EXPECT_FALSE(est.estimate().valid);
  EXPECT_NE(est.status_reason().find("GNSS"), std::string::npos);
  drive(est, s, 20.0);
  ASSERT_EQ(est.status(), EstimatorStatus::kOk) << est.status_reason();
  EXPECT_TRUE(est.status_reason().empty());
  const VehicleState e = est.estimate();
  EXPECT_TRUE(e.valid);
  EXPECT_NEAR(e.pose.x, s.pose.x, 0.05);
  EXPECT_NEAR(e.pose.y, s.pose.y, 0.05);
  EXPECT_NEAR(wrap_angle(e.pose.yaw - s.pose.yaw), 0.0, 0.005);
  // Slips from the GNSS speed (mean) and the gyro against the track speeds (difference).
  EXPECT_NEAR(e.slip_l, 0.1, 0.01);
  EXPECT_NEAR(e.slip_r, 0.1, 0.01);
  EXPECT_NEAR(e.vx, s.vx(), 0.03);
  EXPECT_NEAR(est.filter_state().x[kGyroBias], s.bias, 0.001);
  EXPECT_EQ(est.name(), "slip");
}

TEST(SlipEstimator, EstimatesDifferentSlipsInATurn) {
  SlipEstimator est(options());
  Synth s;
  s.v_l = 3.5;
  s.v_r = 4.5;
  s.slip_l = 0.02;
  s.slip_r = 0.12;
  drive(est, s, 30.0);
  ASSERT_EQ(est.status(), EstimatorStatus::kOk);
  EXPECT_NEAR(est.estimate().slip_l, 0.02, 0.01);
  EXPECT_NEAR(est.estimate().slip_r, 0.12, 0.01);
  EXPECT_NEAR(std::hypot(est.estimate().pose.x - s.pose.x, est.estimate().pose.y - s.pose.y), 0.0,
              0.05);
}

TEST(SlipEstimator, DelayedFixGivesTheSameEstimateAsAnOnTimeOne) {
  Synth a, b, c;
  for (Synth* s : {&a, &b, &c}) s->gnss_noise = 0.2;
  SlipEstimator on_time(options()), delayed(options()), naive(options());
  drive(on_time, a, 10.0, 0.0);
  drive(delayed, b, 10.0, 0.1);
  // A filter that took each fix as valid at its arrival: what the history is there to avoid.
  drive(naive, c, 10.0, 0.1, [](GnssFix& f) { f.t += 0.1; });
  // Bring all to the same time with the same last fix applied.
  const double t = a.t + 0.2;
  for (SlipEstimator* e : {&on_time, &delayed, &naive}) e->update(t);
  const EkfState& x1 = on_time.filter_state();
  const EkfState& x2 = delayed.filter_state();
  EXPECT_LT((x1.x - x2.x).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((x1.P - x2.P).cwiseAbs().maxCoeff(), 1e-12);
  const double naive_err =
      std::hypot(naive.filter_state().x[kX] - x1.x[kX], naive.filter_state().x[kY] - x1.x[kY]);
  EXPECT_GT(naive_err, 0.05);  // the test can tell a mishandled delay
  EXPECT_GT(delayed.diagnostics().replays, 90u);
}

TEST(SlipEstimator, ArrivalOrderDoesNotMatter) {
  Synth s;
  s.v_r = 4.3;
  const Synth::Batch b = s.run(3.0);
  std::vector<std::function<void(SlipEstimator&)>> msgs;
  for (const auto& m : b.enc) msgs.push_back([m](SlipEstimator& e) { e.add(m); });
  for (const auto& m : b.imu) msgs.push_back([m](SlipEstimator& e) { e.add(m); });
  for (const auto& m : b.gnss) msgs.push_back([m](SlipEstimator& e) { e.add(m); });
  SlipEstimator in_order(options()), reversed(options());
  for (auto& f : msgs) f(in_order);
  std::reverse(msgs.begin(), msgs.end());
  for (auto& f : msgs) f(reversed);
  in_order.update(3.0);
  reversed.update(3.0);
  EXPECT_LT((in_order.filter_state().x - reversed.filter_state().x).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(SlipEstimator, NonFiniteInputsAreRefusedWithAReason) {
  Synth a, b;
  SlipEstimator clean(options()), dirty(options());
  drive(clean, a, 2.0);
  drive(dirty, b, 2.0);
  dirty.add(ImuReading{b.t - 0.01, NAN, 0.0, 0.0});
  GnssFix f;
  f.t = b.t - 0.02;
  f.kind = FixKind::kDgps;
  f.x = INFINITY;
  dirty.add(f);
  dirty.add(EncoderReading{NAN, 0, 0});
  const EstimatorDiagnostics d = dirty.diagnostics();
  EXPECT_EQ(d.refused_nonfinite, 3u);
  EXPECT_NE(d.last_refusal.find("encoder"), std::string::npos);
  clean.update(b.t);
  dirty.update(b.t);
  EXPECT_EQ(clean.filter_state().x, dirty.filter_state().x);
  EXPECT_EQ(dirty.status(), EstimatorStatus::kOk);
  // A fix without a solution is refused too.
  GnssFix none;
  none.t = b.t;
  dirty.add(none);
  EXPECT_EQ(dirty.diagnostics().refused_implausible, 1u);
  EXPECT_THROW(dirty.update(NAN), std::invalid_argument);
  EXPECT_THROW(dirty.update(b.t - 1.0), std::invalid_argument);
}

// The estimate's pose covariance is the filter's (x, y, yaw) block, upper triangle row by row.
TEST(SlipEstimator, TheEstimateCarriesThePoseBlockOfTheFiltersCovariance) {
  SlipEstimator est(options());
  EXPECT_EQ(est.estimate().pose_cov, (std::array<double, 6>{}));  // nothing known yet
  Synth s;
  s.v_l = 3.5;
  s.v_r = 4.5;  // a turn: the position and yaw errors correlate
  drive(est, s, 10.0);
  drive(est, s, 5.0, 0.1, [](GnssFix& f) { f.t = -1.0; });  // an outage: they grow apart
  const auto& p = est.filter_state().P;
  const auto c = est.estimate().pose_cov;
  EXPECT_EQ(c[0], p(0, 0));
  EXPECT_EQ(c[1], p(0, 1));
  EXPECT_EQ(c[2], p(0, 2));
  EXPECT_EQ(c[3], p(1, 1));
  EXPECT_EQ(c[4], p(1, 2));
  EXPECT_EQ(c[5], p(2, 2));
  // Distinct entries, so that an exchange of two would show.
  EXPECT_NE(c[0], c[3]);
  EXPECT_NE(c[1], c[2]);
  EXPECT_NE(c[2], c[4]);
  EXPECT_NEAR(est.estimate().position_sigma_m, std::sqrt(std::max(c[0], c[3])), 1e-12);
}

TEST(SlipEstimator, GnssOutageDegradesAndRecovers) {
  SlipEstimator est(options());
  Synth s;
  drive(est, s, 5.0);
  ASSERT_EQ(est.status(), EstimatorStatus::kOk);
  const double sigma_fix = est.estimate().position_sigma_m;
  EXPECT_GT(sigma_fix, 0.0);
  EXPECT_LT(sigma_fix, 0.3);                                // DGPS fixes at 10 Hz
  drive(est, s, 0.8, 0.1, [](GnssFix& f) { f.t = -1.0; });  // refused: older than the history
  EXPECT_EQ(est.status(), EstimatorStatus::kOk);
  drive(est, s, 0.5, 0.1, [](GnssFix& f) { f.t = -1.0; });
  EXPECT_EQ(est.status(), EstimatorStatus::kDegraded);
  EXPECT_GT(est.estimate().position_sigma_m, sigma_fix);  // dead reckoning: it grows
  EXPECT_NE(est.status_reason().find("GNSS stale"), std::string::npos);
  EXPECT_TRUE(est.estimate().valid);  // dead reckoning is still usable
  EXPECT_GT(est.diagnostics().refused_too_old, 0u);
  drive(est, s, 1.0);
  EXPECT_EQ(est.status(), EstimatorStatus::kOk);
}

TEST(SlipEstimator, StaleEncodersOrImuLoseTheEstimate) {
  SlipEstimator est(options());
  Synth s;
  drive(est, s, 3.0);
  ASSERT_EQ(est.status(), EstimatorStatus::kOk);
  // Only GNSS and IMU for 0.5 s.
  Synth::Batch b = s.run(0.5);
  for (const auto& m : b.imu) est.add(m);
  for (const auto& m : b.gnss) est.add(m);
  est.update(s.t);
  EXPECT_EQ(est.status(), EstimatorStatus::kLost);
  EXPECT_NE(est.status_reason().find("encoders stale"), std::string::npos);
  EXPECT_FALSE(est.estimate().valid);
  // Encoders back, IMU silent.
  b = s.run(0.5);
  for (const auto& m : b.enc) est.add(m);
  for (const auto& m : b.gnss) est.add(m);
  est.update(s.t);
  EXPECT_EQ(est.status(), EstimatorStatus::kLost);
  EXPECT_NE(est.status_reason().find("IMU stale"), std::string::npos);
  drive(est, s, 1.0);
  EXPECT_EQ(est.status(), EstimatorStatus::kOk) << est.status_reason();
}

TEST(SlipEstimator, SlipNotUpdatedAtStandstill) {
  SlipEstimator est(options());
  Synth s;
  drive(est, s, 10.0);
  const double il = est.filter_state().x[kSlipL], ir = est.filter_state().x[kSlipR];
  s.v_l = s.v_r = 0.0;
  drive(est, s, 5.0);
  EXPECT_EQ(est.status(), EstimatorStatus::kOk);
  // The last moving interval ends within the first 20 ms; after it nothing changes the slips.
  EXPECT_NEAR(est.filter_state().x[kSlipL], il, 0.01);
  const double il2 = est.filter_state().x[kSlipL], ir2 = est.filter_state().x[kSlipR];
  drive(est, s, 5.0);
  EXPECT_EQ(est.filter_state().x[kSlipL], il2);
  EXPECT_EQ(est.filter_state().x[kSlipR], ir2);
  (void)ir;
  // Undefined slips are reported as 0, the seed's (and the plant's) convention.
  EXPECT_EQ(est.estimate().slip_l, 0.0);
  EXPECT_EQ(est.estimate().slip_r, 0.0);
}

TEST(SlipEstimator, ABrakingTracksSlipIsReportedHeldOnceItsSpeedNowIsBelowTheHoldSpeed) {
  // The last encoder interval's mean speed lags a track braking at 10 m/s^2 by 0.1-0.3 m/s at
  // the reporting time; the report weighs the slip (0.1 here) by the probability that the
  // speed extrapolated over the last two intervals is still above the hold speed (0.1 m/s).
  SlipEstimator est(options());
  Synth s;
  drive(est, s, 10.0);
  ASSERT_EQ(est.status(), EstimatorStatus::kOk);
  int early = 0, fast = 0, stopped = 0;
  double late = 0.0;  // the largest |slip| reported after the track stopped
  for (int ms = 0; ms < 600; ++ms) {
    Synth::Batch b;
    s.sample(&b);
    for (const auto& m : b.enc) est.add(m);
    for (const auto& m : b.imu) est.add(m);
    for (const auto& m : b.gnss) est.add(m);
    s.v_l = std::max(0.0, s.v_l - 0.01);  // 10 m/s^2 over each 1 ms tick
    if (ms % 5 != 4) continue;
    est.update(s.t);
    const double reported = est.estimate().slip_l;
    if (s.v_l > 0.3) {
      ++fast;
      early += !(reported > 0.07);  // the full slip, not yet held
    }
    if (s.v_l < 0.03) {
      ++stopped;
      late = std::max(late, std::abs(reported));
    }
  }
  EXPECT_GT(fast, 50);
  EXPECT_GT(stopped, 30);
  EXPECT_EQ(early, 0);
  // Held as soon as the track stops: the interval-mean speed alone reports the full (and, with
  // the gyro's patch speed against that lagging speed, up to 1) slip for 1-2 more samples.
  EXPECT_LE(late, 0.2);
}

// A pivot at full throttle: the slow inner track grips (slip -0.015) while the fast outer one
// spins with a slip that swings with its speed (the body's patch speed stays). The speed rule
// calls the slow track free and dead-reckons on the spinning one; the GNSS velocity finds the
// other choice.
struct Pivot {
  SlipEstimator est;
  Synth s;
  int ms = 0;
  explicit Pivot(bool by_gnss) : est(make(by_gnss)) {
    s.v_l = s.v_r = 2.0;
    s.slip_l = s.slip_r = 0.02;
    drive(est, s, 5.0);  // straight first: the filter converges
    s.v_r = 0.3;
    s.slip_r = -0.015;
  }
  static SlipEstimatorOptions make(bool by_gnss) {
    SlipEstimatorOptions o = options();
    o.ekf.free_track_by_gnss = by_gnss;
    return o;
  }
  // Runs `steps` 50 ms control steps; *sq_err (optional) gets the squared slip errors.
  void run(int steps, bool gnss, double* sq_err = nullptr, int* n = nullptr) {
    for (int k = 0; k < steps * 50; ++k, ++ms) {
      s.v_l = 3.5 + 1.0 * std::sin(2.0 * kPi * ms / 2000.0);
      s.slip_l = 1.0 - 1.925 / s.v_l;  // the left patch keeps 1.925 m/s
      Synth::Batch b;
      s.sample(&b);
      for (const auto& m : b.enc) est.add(m);
      for (const auto& m : b.imu) est.add(m);
      if (gnss) {
        for (const auto& m : b.gnss) est.add(m);
      }
      if (k % 50 != 49) continue;
      est.update(s.t);
      if (!sq_err) continue;
      const VehicleState e = est.estimate();
      *sq_err += std::pow(e.slip_l - s.slip_l, 2) + std::pow(e.slip_r - s.slip_r, 2);
      *n += 2;
    }
  }
};

TEST(SlipEstimator, TheGnssVelocityFindsWhichTrackGripsInAPivot) {
  double rms[2];
  for (int by_gnss = 0; by_gnss <= 1; ++by_gnss) {
    Pivot p(by_gnss);
    p.run(100, true);  // 5 s to settle, then 5 s scored
    double sq = 0.0;
    int n = 0, left_free = 0;
    for (int k = 0; k < 100; ++k) {
      p.run(1, true, &sq, &n);
      left_free += p.est.filter_state().free == 0;
    }
    rms[by_gnss] = std::sqrt(sq / n);
    EXPECT_EQ(p.est.status(), EstimatorStatus::kOk) << p.est.status_reason();
    if (by_gnss) {
      EXPECT_EQ(left_free, 100);  // the spinning left track is the free one
      EXPECT_GE(p.est.diagnostics().free_track_switches, 1u);
    } else {
      EXPECT_EQ(left_free, 0);  // the speed rule: the slow right track is
      EXPECT_EQ(p.est.diagnostics().free_track_switches, 0u);
    }
  }
  std::printf("pivot: slip rms %.4f with the GNSS choice, %.4f with the speed rule\n", rms[1],
              rms[0]);
  EXPECT_LT(rms[1], 0.02);
  EXPECT_GT(rms[0], 2.0 * rms[1]);
}

TEST(SlipEstimator, ArrivalOrderDoesNotMatterWithTheFreeTrackChoice) {
  // 4 s of the pivot (the GNSS picks the left track free and the speed rule proposes the right
  // one): the three filters and the choice replay to the same state in either order.
  Synth s;
  s.v_r = 0.3;
  s.slip_r = -0.015;
  Synth::Batch b;
  for (int ms = 0; ms < 4000; ++ms) {
    s.v_l = 3.5 + 1.0 * std::sin(2.0 * kPi * ms / 2000.0);
    s.slip_l = 1.0 - 1.925 / s.v_l;
    s.sample(&b);
  }
  std::vector<std::function<void(SlipEstimator&)>> msgs;
  for (const auto& m : b.enc) msgs.push_back([m](SlipEstimator& e) { e.add(m); });
  for (const auto& m : b.imu) msgs.push_back([m](SlipEstimator& e) { e.add(m); });
  for (const auto& m : b.gnss) msgs.push_back([m](SlipEstimator& e) { e.add(m); });
  SlipEstimatorOptions o = options();
  o.history_s = 5.0;  // all of it replayable
  SlipEstimator in_order(o), reversed(o);
  for (auto& f : msgs) f(in_order);
  std::reverse(msgs.begin(), msgs.end());
  for (auto& f : msgs) f(reversed);
  in_order.update(4.0);
  reversed.update(4.0);
  const EkfState& x1 = in_order.filter_state();
  const EkfState& x2 = reversed.filter_state();
  EXPECT_EQ(x1.free, 0);
  EXPECT_EQ(x2.free, x1.free);
  EXPECT_LT((x1.x - x2.x).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((x1.P - x2.P).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(in_order.estimate().slip_l, reversed.estimate().slip_l);
  EXPECT_EQ(in_order.diagnostics().free_track_switches, reversed.diagnostics().free_track_switches);
}

TEST(SlipEstimator, WithoutGnssTheSpeedRuleChoosesTheFreeTrack) {
  // A free-track filter without GNSS has nothing to bound its slip difference: through an
  // outage the speed rule decides, and the GNSS choice comes back with the fixes.
  Pivot p(true);
  p.run(60, true);
  ASSERT_EQ(p.est.filter_state().free, 0);
  p.run(20, false);  // 1 s without fixes
  EXPECT_EQ(p.est.status(), EstimatorStatus::kDegraded);
  EXPECT_EQ(p.est.filter_state().free, 1);  // the slow right track, by the speed rule
  p.run(20, true);
  EXPECT_EQ(p.est.status(), EstimatorStatus::kOk);
  EXPECT_EQ(p.est.filter_state().free, 0);
}

TEST(SlipEstimator, NoslipKeepsSlipsAtZeroAndDriftsOnSlip) {
  SlipEstimator est(options(false));
  Synth s;  // 10 % slip on both tracks
  drive(est, s, 10.0);
  EXPECT_EQ(est.name(), "noslip");
  EXPECT_EQ(est.estimate().slip_l, 0.0);
  EXPECT_EQ(est.estimate().slip_r, 0.0);
  EXPECT_EQ(est.filter_state().x[kSlipL], 0.0);
  // Its speed is the track speed: 10 % too fast.
  EXPECT_NEAR(est.estimate().vx, 4.0, 0.03);  // within one count per interval
}

TEST(SlipEstimator, ResetStartsOver) {
  SlipEstimator est(options());
  Synth s;
  drive(est, s, 2.0);
  est.add(ImuReading{s.t, NAN, 0, 0});
  ASSERT_TRUE(est.initialised());
  est.reset();
  EXPECT_FALSE(est.initialised());
  EXPECT_EQ(est.status(), EstimatorStatus::kUninitialised);
  EXPECT_EQ(est.diagnostics().refused_nonfinite, 0u);
  Synth s2;
  drive(est, s2, 2.0);
  EXPECT_EQ(est.status(), EstimatorStatus::kOk);
}

TEST(SlipEstimator, ResetKeepsTheHeadingAndRestartsFromTheNextFix) {
  SlipEstimator est(options());
  Synth s;
  s.v_l = 3.0;  // a left turn at about 0.16 rad/s: the heading leaves the initial 0.3
  drive(est, s, 5.0);
  ASSERT_EQ(est.status(), EstimatorStatus::kOk);
  ASSERT_GT(std::abs(wrap_angle(s.pose.yaw - 0.3)), 0.5);
  est.reset();
  EXPECT_FALSE(est.initialised());
  EXPECT_EQ(est.status(), EstimatorStatus::kUninitialised);
  // Fixes lost for 1 s (the gyro carries the heading), then the next one re-initialises.
  drive(est, s, 1.0, 0.1, [](GnssFix& f) { f.kind = FixKind::kNone; });
  EXPECT_FALSE(est.initialised());
  drive(est, s, 1.0);
  ASSERT_EQ(est.status(), EstimatorStatus::kOk) << est.status_reason();
  EXPECT_NEAR(wrap_angle(est.estimate().pose.yaw - s.pose.yaw), 0.0, 0.02);
  EXPECT_NEAR(est.estimate().pose.x, s.pose.x, 0.3);
  EXPECT_NEAR(est.estimate().pose.y, s.pose.y, 0.3);
}

TEST(SlipEstimator, InitialisesYawFromTheCourseWithoutAPrior) {
  SlipEstimatorOptions o = options();
  o.ekf.initial_yaw.reset();
  SlipEstimator est(o);
  Synth s;
  drive(est, s, 5.0);
  ASSERT_EQ(est.status(), EstimatorStatus::kOk);
  EXPECT_NEAR(wrap_angle(est.estimate().pose.yaw - s.pose.yaw), 0.0, 0.01);
}

// The ground changes under the tracks in a GNSS outage: the tracks keep their speed, the slip
// goes from 0.02 to 0.05 over 2 s (sandy loam to mud under this load), the body slows.
// Encoders and a yaw-rate gyro cannot see it (the filter holds the slip it knew); the
// accelerometer sees the body slow that the tracks do not. How fast the slip may follow is
// slip_mean_walk_with_accel: at 0.01/sqrt(s) it follows within seconds; at the shipped
// 0.002/sqrt(s) (chosen on generated ground, where it drifts less: docs/ESTIMATOR.md) a change
// of 0.03 in 2 s is a many-sigma event and is followed only part of the way in 26 s, and the
// drift is still below the gyro's.
TEST(SlipEstimator, AccelerometersSeeASlipChangeInAnOutage) {
  struct Result {
    double slip = 0.0, err = 0.0;
    uint64_t boosts = 0;
  };
  auto run = [](bool six_axis, double walk) {
    SlipEstimatorOptions o = options();
    o.ekf.use_accelerometers = true;
    o.ekf.slip_mean_walk_with_accel = walk;
    SlipEstimator est(o);
    Synth s;
    s.six_axis = six_axis;
    s.accel_bias_x = 0.004;  // a turn-on bias the GNSS phase lets the filter find
    s.slip_l = s.slip_r = 0.02;
    drive(est, s, 30.0);
    const auto lost = [](GnssFix& f) { f.kind = FixKind::kNone; };
    drive(est, s, 2.0, 0.1, lost);
    for (int i = 1; i <= 40; ++i) {  // 0.02 -> 0.05 over 2 s
      s.set_slips(0.02 + 0.00075 * i, 0.02 + 0.00075 * i);
      drive(est, s, 0.05, 0.1, lost);
    }
    drive(est, s, 26.0, 0.1, lost);
    Result r;
    r.slip = 0.5 * (est.estimate().slip_l + est.estimate().slip_r);
    r.err = std::hypot(est.estimate().pose.x - s.pose.x, est.estimate().pose.y - s.pose.y);
    r.boosts = est.diagnostics().slip_boosts;
    return r;
  };
  const Result gyro_only = run(false, 0.01), six = run(true, 0.01), shipped = run(true, 0.002);
  std::printf(
      "slip change in an outage: slip %.4f / %.4f / %.4f (truth 0.05), position error "
      "%.2f / %.2f / %.2f m (gyro only / 6-axis / 6-axis with the shipped walk)\n",
      gyro_only.slip, six.slip, shipped.slip, gyro_only.err, six.err, shipped.err);
  EXPECT_LT(shipped.err, gyro_only.err);
  EXPECT_GT(shipped.slip, gyro_only.slip);
  // The change detector saw the change; without accelerometers there is no link to watch.
  EXPECT_GE(shipped.boosts, 1u);
  EXPECT_EQ(gyro_only.boosts, 0u);
  // 30 s without GNSS at about 3.9 m/s, the last 26 s at 3 % slip more than the filter held:
  // about 3 m of drift with the gyro alone.
  EXPECT_NEAR(gyro_only.slip, 0.02, 0.005);
  EXPECT_GT(gyro_only.err, 2.0);
  EXPECT_NEAR(six.slip, 0.05, 0.008);
  EXPECT_LT(six.err, 0.3 * gyro_only.err);
}

// Laser odometry in a GNSS outage over a soil change: the motion over the ground every 0.1 s
// (1-sigma 1 cm per axis), and the slip follows the ground where encoders and gyro cannot.
TEST(SlipEstimator, LaserOdometrySeesASlipChangeInAnOutage) {
  auto run = [](bool odometry) {
    SlipEstimator est(options());
    Synth s;
    s.slip_l = s.slip_r = 0.05;
    drive(est, s, 20.0);
    const auto lost = [](GnssFix& f) { f.kind = FixKind::kNone; };
    Pose2 last = s.pose;
    double last_t = s.t;
    for (int i = 0; i < 200; ++i) {  // 20 s; the slip 0.05 -> 0.15 over the first 2 s
      if (i < 20) s.set_slips(0.05 + 0.005 * (i + 1), 0.05 + 0.005 * (i + 1));
      drive(est, s, 0.1, 0.1, lost);
      if (odometry) {
        MotionDelta d;
        d.t0 = last_t;
        d.t1 = s.t;
        const double c = std::cos(last.yaw), sn = std::sin(last.yaw);
        const double ex = s.pose.x - last.x, ey = s.pose.y - last.y;
        d.dx = c * ex + sn * ey;
        d.dy = -sn * ex + c * ey;
        d.dyaw = wrap_angle(s.pose.yaw - last.yaw);
        d.cov[0] = d.cov[4] = 1e-4;
        d.cov[8] = 1e-6;
        est.add(d);
      }
      last = s.pose;
      last_t = s.t;
    }
    return std::make_pair(
        0.5 * (est.estimate().slip_l + est.estimate().slip_r),
        std::hypot(est.estimate().pose.x - s.pose.x, est.estimate().pose.y - s.pose.y));
  };
  const auto [slip0, err0] = run(false);
  const auto [slip1, err1] = run(true);
  std::printf(
      "laser odometry in an outage: slip %.4f / %.4f (truth 0.15), position error %.2f / "
      "%.2f m (without / with)\n",
      slip0, slip1, err0, err1);
  EXPECT_NEAR(slip0, 0.05, 0.01);
  EXPECT_GT(err0, 5.0);
  EXPECT_NEAR(slip1, 0.15, 0.01);
  EXPECT_LT(err1, 0.1 * err0);
}

TEST(SlipEstimator, BadMotionDeltasAreRefusedWithAReason) {
  SlipEstimator est(options());
  Synth s;
  drive(est, s, 2.0);
  MotionDelta d;
  d.t0 = s.t - 0.1;
  d.t1 = s.t;
  d.dx = 0.4;
  d.cov[0] = d.cov[4] = 1e-4;
  d.cov[8] = 1e-6;
  MotionDelta nan = d;
  nan.dy = NAN;
  est.add(nan);
  EXPECT_EQ(est.diagnostics().refused_nonfinite, 1u);
  EXPECT_NE(est.diagnostics().last_refusal.find("non-finite"), std::string::npos);
  MotionDelta back = d;
  back.t0 = back.t1 + 0.1;  // t1 before t0
  est.add(back);
  MotionDelta longer = d;
  longer.t0 = d.t1 - 2.0;  // beyond max_motion_interval_s
  est.add(longer);
  MotionDelta singular = d;
  singular.cov[0] = singular.cov[1] = singular.cov[3] = singular.cov[4] = 1e-4;
  est.add(singular);
  EXPECT_EQ(est.diagnostics().refused_implausible, 3u);
  EXPECT_NE(est.diagnostics().last_refusal.find("positive definite"), std::string::npos);
  est.add(d);
  EXPECT_EQ(est.diagnostics().refused_implausible, 3u);
}

// After a reset that forgot the heading (a second reset before any fix), the filter restarts
// from the GNSS track, not from the mission's start heading (options().ekf.initial_yaw).
TEST(SlipEstimator, ARestartWithoutAHeadingTakesItFromTheGnssTrack) {
  for (bool backwards : {false, true}) {
    SCOPED_TRACE(backwards ? "backwards" : "forwards");
    SlipEstimator est(options());
    Synth s;
    if (backwards) s.v_l = s.v_r = -2.0;
    s.v_l *= 0.9;  // a gentle turn
    drive(est, s, 5.0);
    ASSERT_TRUE(est.initialised());
    est.reset();
    est.reset();  // the heading is forgotten
    ASSERT_GT(std::abs(wrap_angle(s.pose.yaw - 0.3)), 0.1);
    // Fixes without a course over ground: the chord between fixes and the gyro.
    const auto no_course = [](GnssFix& f) { f.has_velocity = false; };
    drive(est, s, 1.0, 0.1, no_course);
    EXPECT_FALSE(est.initialised());  // 1 s at 2-4 m/s: shorter than the 5 m chord
    drive(est, s, 4.0, 0.1, no_course);
    ASSERT_TRUE(est.initialised());
    EXPECT_NEAR(wrap_angle(est.estimate().pose.yaw - s.pose.yaw), 0.0, 0.05);
  }
}

TEST(SlipEstimatorOptions, ValidateNamesTheBadField) {
  SlipEstimatorOptions o;
  o.gnss_timeout_s = 0.0;
  try {
    o.validate();
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("gnss_timeout_s"), std::string::npos);
  }
  o = SlipEstimatorOptions{};
  o.ekf.sprocket_radius_m = NAN;
  EXPECT_THROW(SlipEstimator{o}, std::invalid_argument);
}

}  // namespace
}  // namespace vcm::estimation
