// Tests of the seed's slip-aware skid-steer kinematic model (vcm/core/kinematic_model.hpp):
// hand-worked numbers for each seed equation, REP-103 sign of the yaw rate, Jacobians and the
// Euler step against central finite differences, and the slip definitions at standstill.
#include "vcm/core/kinematic_model.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <utility>

#include "vcm/core/units.hpp"

namespace vcm {
namespace {

constexpr double kB = 2.5;  // track gauge b [m]

KinematicInput input(double v_l, double v_r, double i_l = 0.0, double i_r = 0.0, double i_s = 0.0,
                     double roll = 0.0, double pitch = 0.0) {
  KinematicInput u;
  u.v_l = v_l;
  u.v_r = v_r;
  u.slip_l = i_l;
  u.slip_r = i_r;
  u.slip_s = i_s;
  u.roll = roll;
  u.pitch = pitch;
  return u;
}

TEST(SkidSteerKinematics, RejectsBadTrackGauge) {
  EXPECT_THROW(SkidSteerKinematics(0.0), std::invalid_argument);
  EXPECT_THROW(SkidSteerKinematics(-2.5), std::invalid_argument);
  EXPECT_THROW(SkidSteerKinematics(std::numeric_limits<double>::quiet_NaN()),
               std::invalid_argument);
  EXPECT_THROW(SkidSteerKinematics(std::numeric_limits<double>::infinity()), std::invalid_argument);
  EXPECT_EQ(SkidSteerKinematics(kB).track_gauge(), kB);
}

TEST(SkidSteerKinematics, StraightWithoutSlip) {
  // V_L = V_R = 5, no slip: V_x = (5 + 5)/2 = 5, w_z = (5 - 5)/2.5 = 0, V_y = 0 * 5 = 0.
  const SkidSteerKinematics m(kB);
  const BodyVelocity v = m.body_velocity(input(5.0, 5.0));
  EXPECT_DOUBLE_EQ(v.vx, 5.0);
  EXPECT_DOUBLE_EQ(v.vy, 0.0);
  EXPECT_DOUBLE_EQ(v.wz, 0.0);
  // Heading north (psi = pi/2): x_dot = 5 cos(pi/2) = 0, y_dot = 5 sin(pi/2) = 5.
  const PoseVec r = m.pose_rate(PoseVec(1.0, 2.0, kPi / 2), input(5.0, 5.0));
  EXPECT_NEAR(r[0], 0.0, 1e-12);
  EXPECT_NEAR(r[1], 5.0, 1e-12);
  EXPECT_NEAR(r[2], 0.0, 1e-12);
}

TEST(SkidSteerKinematics, TurningIsCounterClockwiseWhenTheRightTrackIsFaster) {
  // V_L = 4, V_R = 6, b = 2.5, no slip: V_x = (4 + 6)/2 = 5;
  // REP-103 w_z = (V_R - V_L)/b = (6 - 4)/2.5 = +0.8 rad/s (left turn, CCW). The seed's z-down
  // form (V_L - V_R)/b would give -0.8.
  const SkidSteerKinematics m(kB);
  const BodyVelocity v = m.body_velocity(input(4.0, 6.0));
  EXPECT_DOUBLE_EQ(v.vx, 5.0);
  EXPECT_DOUBLE_EQ(v.wz, 0.8);
  EXPECT_DOUBLE_EQ(v.vy, 0.0);
  // Mirror: the left track faster turns clockwise.
  EXPECT_DOUBLE_EQ(m.body_velocity(input(6.0, 4.0)).wz, -0.8);
  // Level ground: psi_dot = w_z.
  EXPECT_DOUBLE_EQ(m.pose_rate(PoseVec::Zero(), input(4.0, 6.0))[2], 0.8);
}

TEST(SkidSteerKinematics, TrackSlipsReduceTheGroundSpeeds) {
  // V_L = 4, V_R = 6, i_L = 0.1, i_R = 0.2:
  //   V_P = 4 (1 - 0.1) = 3.6, V_Q = 6 (1 - 0.2) = 4.8,
  //   V_x = (3.6 + 4.8)/2 = 4.2, w_z = (4.8 - 3.6)/2.5 = 0.48.
  const SkidSteerKinematics m(kB);
  const BodyVelocity v = m.body_velocity(input(4.0, 6.0, 0.1, 0.2));
  EXPECT_NEAR(v.vx, 4.2, 1e-12);
  EXPECT_NEAR(v.wz, 0.48, 1e-12);
  EXPECT_NEAR(v.vy, 0.0, 1e-12);
  // Negative slip (braking skid, the ground faster than the track): i_L = -0.25 on V_L = 4
  // gives V_P = 5; with V_R = 5 and no slip: V_x = 5, w_z = 0.
  const BodyVelocity b = m.body_velocity(input(4.0, 5.0, -0.25, 0.0));
  EXPECT_NEAR(b.vx, 5.0, 1e-12);
  EXPECT_NEAR(b.wz, 0.0, 1e-12);
}

TEST(SkidSteerKinematics, SideSlipAndWorldFrameRates) {
  // As above (V_x = 4.2, w_z = 0.48) with i_s = 0.05: V_y = 0.05 * 4.2 = 0.21.
  // At psi = 0.5 (cos 0.5 = 0.8775825619, sin 0.5 = 0.4794255386):
  //   x_dot = 4.2 cos - 0.21 sin = 3.6858467599 - 0.1006793631 = 3.5851673968,
  //   y_dot = 4.2 sin + 0.21 cos = 2.0135872621 + 0.1842923380 = 2.1978796001.
  const SkidSteerKinematics m(kB);
  const KinematicInput u = input(4.0, 6.0, 0.1, 0.2, 0.05);
  const BodyVelocity v = m.body_velocity(u);
  EXPECT_NEAR(v.vy, 0.21, 1e-12);
  const PoseVec r = m.pose_rate(PoseVec(10.0, -3.0, 0.5), u);
  EXPECT_NEAR(r[0], 3.5851673968, 1e-9);
  EXPECT_NEAR(r[1], 2.1978796001, 1e-9);
  EXPECT_NEAR(r[2], 0.48, 1e-12);
  // The position does not enter the rates.
  EXPECT_EQ(m.pose_rate(PoseVec(-100.0, 55.0, 0.5), u), r);
}

TEST(SkidSteerKinematics, YawRateOnPitchAndRoll) {
  // psi_dot = w_z cos(phi)/cos(theta) with w_z = 0.48, phi = 0.1, theta = 0.2:
  //   0.48 * 0.9950041653 / 0.9800665778 = 0.48 * 1.0152413 = 0.4873158723.
  const SkidSteerKinematics m(kB);
  const KinematicInput u = input(4.0, 6.0, 0.1, 0.2, 0.0, 0.1, 0.2);
  EXPECT_NEAR(m.pose_rate(PoseVec::Zero(), u)[2], 0.4873158723, 1e-9);
  // The attitude changes only the yaw rate, not the body velocity.
  const BodyVelocity v = m.body_velocity(u);
  EXPECT_NEAR(v.vx, 4.2, 1e-12);
  EXPECT_NEAR(v.wz, 0.48, 1e-12);
  // Roll alone reduces psi_dot by cos(phi); pitch alone increases it by 1/cos(theta).
  EXPECT_NEAR(m.pose_rate(PoseVec::Zero(), input(4.0, 6.0, 0, 0, 0, 0.3, 0.0))[2],
              0.8 * std::cos(0.3), 1e-12);
  EXPECT_NEAR(m.pose_rate(PoseVec::Zero(), input(4.0, 6.0, 0, 0, 0, 0.0, -0.3))[2],
              0.8 / std::cos(0.3), 1e-12);
}

// u = [V_L, V_R, i_L, i_R, i_s] as a vector, and back.
Eigen::Matrix<double, 5, 1> to_vec(const KinematicInput& u) {
  Eigen::Matrix<double, 5, 1> v;
  v << u.v_l, u.v_r, u.slip_l, u.slip_r, u.slip_s;
  return v;
}
KinematicInput from_vec(const Eigen::Matrix<double, 5, 1>& v, const KinematicInput& base) {
  KinematicInput u = base;
  u.v_l = v[0];
  u.v_r = v[1];
  u.slip_l = v[2];
  u.slip_r = v[3];
  u.slip_s = v[4];
  return u;
}

struct RandomCase {
  PoseVec s;
  KinematicInput u;
};

RandomCase random_case(std::mt19937_64& gen) {
  std::uniform_real_distribution<double> speed(-8.0, 16.0), slip(-0.4, 0.6), side(-0.3, 0.3),
      ang(-0.4, 0.4), yaw(-3.0, 3.0), pos(-100.0, 100.0);
  RandomCase c;
  c.s = PoseVec(pos(gen), pos(gen), yaw(gen));
  c.u = input(speed(gen), speed(gen), slip(gen), slip(gen), side(gen), ang(gen), ang(gen));
  return c;
}

// Central differences with h = 1e-6: truncation error ~h^2 |f'''| ~ 1e-11 for these O(10)
// functions and rounding ~eps |f| / h ~ 2e-9, so 1e-7 separates a correct Jacobian from any
// wrong entry (an error in a term is at least ~1e-2 here).
constexpr double kH = 1e-6;
constexpr double kJacTol = 1e-7;

TEST(SkidSteerKinematics, JacobiansMatchCentralDifferences) {
  const SkidSteerKinematics m(kB);
  std::mt19937_64 gen(12345);
  for (int trial = 0; trial < 200; ++trial) {
    const RandomCase c = random_case(gen);
    const KinematicJacobians j = m.jacobians(c.s, c.u);
    for (int k = 0; k < 3; ++k) {
      PoseVec sp = c.s, sm = c.s;
      sp[k] += kH;
      sm[k] -= kH;
      const PoseVec d = (m.pose_rate(sp, c.u) - m.pose_rate(sm, c.u)) / (2 * kH);
      for (int i = 0; i < 3; ++i) {
        EXPECT_NEAR(j.df_ds(i, k), d[i], kJacTol)
            << "df_ds(" << i << "," << k << ") trial " << trial;
      }
    }
    const auto uv = to_vec(c.u);
    for (int k = 0; k < 5; ++k) {
      auto up = uv, um = uv;
      up[k] += kH;
      um[k] -= kH;
      const PoseVec d =
          (m.pose_rate(c.s, from_vec(up, c.u)) - m.pose_rate(c.s, from_vec(um, c.u))) / (2 * kH);
      for (int i = 0; i < 3; ++i) {
        EXPECT_NEAR(j.df_du(i, k), d[i], kJacTol)
            << "df_du(" << i << "," << k << ") trial " << trial;
      }
    }
  }
}

TEST(SkidSteerKinematics, StepIsExplicitEulerWithWrappedYaw) {
  const SkidSteerKinematics m(kB);
  const KinematicInput u = input(4.0, 6.0, 0.1, 0.2, 0.05);
  const PoseVec s(10.0, -3.0, 0.5);
  const double dt = 0.1;
  // s + dt f(s, u) = (10 + 0.35851673968, -3 + 0.21978796001, 0.5 + 0.048).
  const PoseVec n = m.step(s, u, dt);
  EXPECT_NEAR(n[0], 10.35851673968, 1e-10);
  EXPECT_NEAR(n[1], -2.78021203999, 1e-10);
  EXPECT_NEAR(n[2], 0.548, 1e-12);
  // Crossing +pi: psi = 3.1 + 0.1 * 0.8 = 3.18 -> 3.18 - 2 pi = -3.10318530718.
  const PoseVec w = m.step(PoseVec(0.0, 0.0, 3.1), input(4.0, 6.0), 0.1);
  EXPECT_NEAR(w[2], 3.18 - 2 * kPi, 1e-12);
  // And -pi maps to +pi (the range is (-pi, pi]).
  const PoseVec q = m.step(PoseVec(0.0, 0.0, -kPi), input(5.0, 5.0), 0.1);
  EXPECT_NEAR(q[2], kPi, 1e-12);
}

TEST(SkidSteerKinematics, StepJacobiansMatchCentralDifferences) {
  const SkidSteerKinematics m(kB);
  std::mt19937_64 gen(777);
  const double dt = 0.05;
  for (int trial = 0; trial < 100; ++trial) {
    RandomCase c = random_case(gen);
    c.s[2] = std::clamp(c.s[2], -2.5, 2.5);  // keep psi_next away from the wrap at +-pi
    KinematicJacobians j;
    const PoseVec n = m.step(c.s, c.u, dt, &j);
    EXPECT_EQ(n, m.step(c.s, c.u, dt));  // asking for the Jacobian does not change the step
    for (int k = 0; k < 3; ++k) {
      PoseVec sp = c.s, sm = c.s;
      sp[k] += kH;
      sm[k] -= kH;
      const PoseVec d = (m.step(sp, c.u, dt) - m.step(sm, c.u, dt)) / (2 * kH);
      for (int i = 0; i < 3; ++i) {
        EXPECT_NEAR(j.df_ds(i, k), d[i], kJacTol) << "ds(" << i << "," << k << ")";
      }
    }
    const auto uv = to_vec(c.u);
    for (int k = 0; k < 5; ++k) {
      auto up = uv, um = uv;
      up[k] += kH;
      um[k] -= kH;
      const PoseVec d =
          (m.step(c.s, from_vec(up, c.u), dt) - m.step(c.s, from_vec(um, c.u), dt)) / (2 * kH);
      for (int i = 0; i < 3; ++i) {
        EXPECT_NEAR(j.df_du(i, k), d[i], kJacTol) << "du(" << i << "," << k << ")";
      }
    }
    // d s_next/d s is I + dt df/ds: the diagonal is exactly 1.
    EXPECT_EQ(j.df_ds(0, 0), 1.0);
    EXPECT_EQ(j.df_ds(1, 1), 1.0);
    EXPECT_EQ(j.df_ds(2, 2), 1.0);
  }
}

TEST(SkidSteerKinematics, SlipRatioIsEmptyAtStandstill) {
  using M = SkidSteerKinematics;
  EXPECT_FALSE(M::slip_ratio(0.0, 0.0).has_value());
  EXPECT_FALSE(M::slip_ratio(0.0, 1.0).has_value());
  EXPECT_FALSE(M::slip_ratio(0.099, 0.0).has_value());  // |V| < min_speed = 0.1
  EXPECT_FALSE(M::slip_ratio(-0.099, 0.0).has_value());
  EXPECT_FALSE(M::slip_ratio(0.5, 0.0, 1.0).has_value());  // custom min_speed
  EXPECT_FALSE(M::side_slip(0.0, 0.3).has_value());
  EXPECT_FALSE(M::side_slip(-0.05, 0.01).has_value());
  EXPECT_FALSE(M::side_slip(0.5, 0.1, 1.0).has_value());
}

TEST(SkidSteerKinematics, SlipRatioFollowsTheSeedOtherwise) {
  using M = SkidSteerKinematics;
  // i = (V - V_ground)/V, bit for bit.
  for (auto [v, vg] : {std::pair{4.0, 3.6}, std::pair{6.0, 4.8}, std::pair{2.0, 3.0},
                       std::pair{-4.0, -3.6}, std::pair{0.1, 0.0}, std::pair{5.0, 0.0}}) {
    const auto i = M::slip_ratio(v, vg);
    ASSERT_TRUE(i.has_value()) << v;
    EXPECT_EQ(*i, (v - vg) / v) << v;
  }
  EXPECT_NEAR(*M::slip_ratio(4.0, 3.6), 0.1, 1e-15);
  EXPECT_NEAR(*M::slip_ratio(2.0, 3.0), -0.5, 1e-15);   // braking: ground faster than track
  EXPECT_NEAR(*M::slip_ratio(-4.0, -3.6), 0.1, 1e-15);  // reverse drive slips positively too
  EXPECT_EQ(*M::slip_ratio(5.0, 0.0), 1.0);             // spinning in place
  EXPECT_EQ(*M::slip_ratio(0.5, 0.25, 0.2), 0.5);
  EXPECT_EQ(*M::side_slip(4.2, 0.21), 0.21 / 4.2);
  EXPECT_EQ(*M::side_slip(-2.0, 0.5), -0.25);
}

TEST(SkidSteerKinematics, TrackGroundSpeedsInvertTheModel) {
  // V_x = 4.2, w_z = 0.48, b = 2.5: V_P = 4.2 - 0.48 * 1.25 = 3.6, V_Q = 4.2 + 0.6 = 4.8, and
  // the seed slips (4 - 3.6)/4 = 0.1, (6 - 4.8)/6 = 0.2 recover the inputs.
  const SkidSteerKinematics m(kB);
  double vp = 0.0, vq = 0.0;
  m.track_ground_speeds(4.2, 0.48, &vp, &vq);
  EXPECT_NEAR(vp, 3.6, 1e-12);
  EXPECT_NEAR(vq, 4.8, 1e-12);
  EXPECT_NEAR(*SkidSteerKinematics::slip_ratio(4.0, vp), 0.1, 1e-12);
  EXPECT_NEAR(*SkidSteerKinematics::slip_ratio(6.0, vq), 0.2, 1e-12);
  // Round trip from random inputs.
  std::mt19937_64 gen(5);
  std::uniform_real_distribution<double> speed(0.5, 15.0), slip(-0.3, 0.5);
  for (int i = 0; i < 100; ++i) {
    const KinematicInput u = input(speed(gen), speed(gen), slip(gen), slip(gen));
    const BodyVelocity v = m.body_velocity(u);
    m.track_ground_speeds(v.vx, v.wz, &vp, &vq);
    EXPECT_NEAR(vp, u.v_l * (1 - u.slip_l), 1e-12);
    EXPECT_NEAR(vq, u.v_r * (1 - u.slip_r), 1e-12);
  }
  // Spot turn: V_x = 0, w_z = 1 -> the tracks' ground speeds are -+1.25.
  m.track_ground_speeds(0.0, 1.0, &vp, &vq);
  EXPECT_DOUBLE_EQ(vp, -1.25);
  EXPECT_DOUBLE_EQ(vq, 1.25);
}

}  // namespace
}  // namespace vcm
