// Tests of the rule-based MIMO controller, one or more per branch of the design's
// pseudocode. Hand-worked numbers use the defaults of RuleControllerOptions unless a test says
// otherwise: max speed 5.5556 m/s; very small setpoint 0.1 m/s; over-speed bands 0.3 (little) and
// 0.8 m/s (much); speed kp 0.35, ki 0.12, kd 0; throttle integral clamp [0, 1]; over-speed brake
// 0.4 per m/s; orientation kp 1.2, ki 0.15, kd 0.6 at the schedule's reference speed 4 m/s
// (speed factor f = clamp(4 / max(|v|, 1), 0.6, 2), error factor g = 1 + min(|e| / 0.785, 1));
// orientation integral clamp 0.5; integrator reset above 0.1745 rad; EXCEPTION above 2.356 rad;
// mixing factor 2; and a control period of 0.05 s.
#include "vcm/control/rule_controller.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "vcm/core/error.hpp"
#include "vcm/core/units.hpp"
#include "vcm/core/yaml_config.hpp"

namespace vcm::control {
namespace {

constexpr double kDt = 0.05;
constexpr double kTol = 1e-12;
const double kNaN = std::numeric_limits<double>::quiet_NaN();

RuleControllerOptions identity_options() {
  RuleControllerOptions o;
  // The hand-worked numbers below use these orientation gains (not the tuned defaults).
  o.orient_ki = 0.15;
  o.orient_kd = 0.6;
  o.throttle_table = CalibrationTable();
  o.brake_table = CalibrationTable();
  return o;
}

ControlInput input(double v_sp, double vx, double heading_sp = 0.0, double yaw = 0.0,
                   double wz = 0.0, Gear engaged = Gear::kForward, double t = 0.0) {
  ControlInput in;
  in.t = t;
  in.dt = kDt;
  in.state.t = t;
  in.state.valid = true;
  in.state.pose = Pose2{10.0, 20.0, yaw};
  in.state.vx = vx;
  in.state.wz = wz;
  in.setpoints.speed_mps = v_sp;
  in.setpoints.heading = heading_sp;
  in.engaged_gear = engaged;
  return in;
}

// Scheduled proportional orientation gain at speed v and error e (the law of schedule_gains with
// the defaults), for the hand-worked expectations.
double kp_at(double v, double e) {
  const double f = std::clamp(4.0 / std::max(std::abs(v), 1.0), 0.6, 2.0);
  return 1.2 * f * (1.0 + std::min(std::abs(e) / 0.785, 1.0));
}

void expect_full_stop(const ControlOutput& out, const std::string& where = "") {
  EXPECT_EQ(out.command.throttle, 0.0) << where;
  EXPECT_EQ(out.command.brake_l, 1.0) << where;
  EXPECT_EQ(out.command.brake_r, 1.0) << where;
}

TEST(RuleController, Name) {
  EXPECT_EQ(RuleController(identity_options()).name(), "rule");
}

// ---------------------------------------------------------------------------------------------
// Very small setpoint: full brake, idle throttle, reset.

TEST(RuleController, VerySmallSetpointGivesFullBrakeIdleAndReset) {
  RuleController c(identity_options());
  // 50 steps at e = 3 - 1 = 2 m/s and 0.1 rad at 1 m/s: speed integral 50*0.12*2*0.05 = 0.6,
  // orientation integral 50*0.15*0.1*0.05 = 0.0375.
  for (int k = 0; k < 50; ++k) c.update(input(3.0, 1.0, 0.1));
  EXPECT_NEAR(c.speed_integral(), 0.6, kTol);
  EXPECT_NEAR(c.orientation_integral(), 0.0375, kTol);
  for (double v_sp : {0.05, 0.0, -0.05, 0.0999}) {
    const ControlOutput out = c.update(input(v_sp, 1.0, 0.1));
    expect_full_stop(out, std::to_string(v_sp));
    EXPECT_EQ(out.status, ControlStatus::kStopped) << v_sp;
    EXPECT_EQ(out.command.gear, Gear::kForward) << v_sp;  // the engaged gear is kept
    EXPECT_FALSE(out.reason.empty());
    EXPECT_EQ(c.speed_integral(), 0.0);
    EXPECT_EQ(c.orientation_integral(), 0.0);
  }
  // At the threshold it drives, as a fresh controller: e = 0.1, throttle 0.35*0.1 + 0.12*0.1*0.05.
  const ControlOutput out = c.update(input(0.1, 0.0));
  EXPECT_EQ(out.status, ControlStatus::kOk);
  EXPECT_NEAR(out.command.throttle, 0.035 + 0.0006, kTol);
}

TEST(RuleController, VerySmallSetpointInNeutralSelectsTheSetpointsGear) {
  RuleController c(identity_options());
  const ControlOutput out = c.update(input(0.0, 0.0, 0.0, 0.0, 0.0, Gear::kNeutral));
  expect_full_stop(out);
  EXPECT_EQ(out.status, ControlStatus::kStopped);
  EXPECT_EQ(out.command.gear, Gear::kForward);
  const ControlOutput rev = c.update(input(-0.05, 0.0, 0.0, 0.0, 0.0, Gear::kReverse));
  EXPECT_EQ(rev.status, ControlStatus::kStopped);
  EXPECT_EQ(rev.command.gear, Gear::kReverse);
}

// ---------------------------------------------------------------------------------------------
// Speed controller.

TEST(RuleController, BelowSetpointGivesPidThrottleAndNoBrake) {
  RuleController c(identity_options());
  // e = 2: integral 0.12*2*0.05 = 0.012, throttle 0.35*2 + 0.012 = 0.712.
  ControlOutput out = c.update(input(3.0, 1.0));
  EXPECT_EQ(out.status, ControlStatus::kOk);
  EXPECT_TRUE(out.reason.empty());
  EXPECT_NEAR(out.command.throttle, 0.712, kTol);
  EXPECT_EQ(out.command.brake_l, 0.0);
  EXPECT_EQ(out.command.brake_r, 0.0);
  EXPECT_EQ(out.command.gear, Gear::kForward);
  // Same error: integral 0.024, throttle 0.724.
  out = c.update(input(3.0, 1.0));
  EXPECT_NEAR(out.command.throttle, 0.724, kTol);
  // e = 1: integral 0.024 + 0.006 = 0.030, throttle 0.35 + 0.03.
  out = c.update(input(3.0, 2.0));
  EXPECT_NEAR(out.command.throttle, 0.38, kTol);
  EXPECT_NEAR(c.speed_integral(), 0.03, kTol);
}

TEST(RuleController, SpeedDerivativeTerm) {
  RuleControllerOptions o = identity_options();
  o.speed_kd = 0.01;
  RuleController c(o);
  // First step has no derivative: 0.35*2 + 0.012.
  EXPECT_NEAR(c.update(input(3.0, 1.0)).command.throttle, 0.712, kTol);
  // e 2 -> 1: de = -20 /s, throttle 0.35 + 0.018 - 0.2 = 0.168.
  EXPECT_NEAR(c.update(input(3.0, 2.0)).command.throttle, 0.168, kTol);
}

TEST(RuleController, ALittleTooFastStillUsesThePidThrottle) {
  RuleController c(identity_options());
  for (int k = 0; k < 10; ++k) c.update(input(3.0, 1.0));  // integral 10*0.012 = 0.12
  // e = -0.2 (within 0.3): integral 0.12 - 0.12*0.2*0.05 = 0.1188, throttle -0.07 + 0.1188.
  const ControlOutput out = c.update(input(3.0, 3.2));
  EXPECT_NEAR(out.command.throttle, 0.0488, kTol);
  EXPECT_EQ(out.command.brake_l, 0.0);
  EXPECT_EQ(out.command.brake_r, 0.0);
  EXPECT_NEAR(c.speed_integral(), 0.1188, kTol);
}

TEST(RuleController, SpeedBandsSelectTheBranch) {
  // Bands exactly representable: little 0.25, much 0.75; setpoint 2 m/s.
  RuleControllerOptions o = identity_options();
  o.overspeed_little_mps = 0.25;
  o.overspeed_much_mps = 0.75;
  RuleController c(o);
  for (int k = 0; k < 10; ++k) c.speed_control(2.0, 1.0, kDt);  // integral 10*0.12*1*0.05
  ASSERT_NEAR(c.speed_integral(), 0.06, kTol);
  // e = -0.25, on the edge of "a little bit too fast": still PID, 0.06 - 0.0015 - 0.0875 < 0.
  RuleController::SpeedOutput s = c.speed_control(2.0, 2.25, kDt);
  EXPECT_EQ(s.branch, RuleController::SpeedOutput::kPid);
  EXPECT_EQ(s.throttle, 0.0);
  EXPECT_EQ(s.mean_brake, 0.0);
  const double held = c.speed_integral();
  EXPECT_NEAR(held, 0.0585, kTol);
  // Between the bands: coast, no throttle, no brake, integrator held.
  for (double v : {2.5, 2.75}) {
    s = c.speed_control(2.0, v, kDt);
    EXPECT_EQ(s.branch, RuleController::SpeedOutput::kCoast) << v;
    EXPECT_EQ(s.throttle, 0.0) << v;
    EXPECT_EQ(s.mean_brake, 0.0) << v;
    EXPECT_EQ(c.speed_integral(), held) << v;
  }
  // Much too fast: e = -1, mean brake 0.4*(1 - 0.75) = 0.1, throttle 0.
  s = c.speed_control(2.0, 3.0, kDt);
  EXPECT_EQ(s.branch, RuleController::SpeedOutput::kBrake);
  EXPECT_EQ(s.throttle, 0.0);
  EXPECT_NEAR(s.mean_brake, 0.1, kTol);
  EXPECT_EQ(c.speed_integral(), held);
  // Far too fast: 0.4*(8 - 0.75) = 2.9, truncated to 1.
  s = c.speed_control(2.0, 10.0, kDt);
  EXPECT_EQ(s.mean_brake, 1.0);
}

TEST(RuleController, CoastBandThroughUpdate) {
  RuleController c(identity_options());
  for (int k = 0; k < 10; ++k) c.update(input(3.0, 1.0));  // integral 0.12
  // e = -0.5, between 0.3 and 0.8: nothing commanded, the integral is held.
  const ControlOutput out = c.update(input(3.0, 3.5));
  EXPECT_EQ(out.status, ControlStatus::kOk);
  EXPECT_EQ(out.command.throttle, 0.0);
  EXPECT_EQ(out.command.brake_l, 0.0);
  EXPECT_EQ(out.command.brake_r, 0.0);
  EXPECT_NEAR(c.speed_integral(), 0.12, kTol);
}

TEST(RuleController, MuchTooFastBrakesProportionallyOnTheOverSpeed) {
  RuleController c(identity_options());
  // e = 3 - 4.3 = -1.3: mean brake 0.4*(1.3 - 0.8) = 0.2 on both tracks (no heading error).
  ControlOutput out = c.update(input(3.0, 4.3));
  EXPECT_EQ(out.status, ControlStatus::kOk);
  EXPECT_EQ(out.command.throttle, 0.0);
  EXPECT_NEAR(out.command.brake_l, 0.2, kTol);
  EXPECT_NEAR(out.command.brake_r, 0.2, kTol);
  // Another gain: 0.6*(1.3 - 0.8) = 0.3.
  RuleControllerOptions o = identity_options();
  o.overspeed_brake_kp = 0.6;
  RuleController c2(o);
  out = c2.update(input(3.0, 4.3));
  EXPECT_NEAR(out.command.brake_l, 0.3, kTol);
  // 0.4*(5 - 0.8) = 1.68: the mean brake is truncated to 100 %.
  out = c.update(input(3.0, 8.0));
  EXPECT_EQ(out.command.brake_l, 1.0);
  EXPECT_EQ(out.command.brake_r, 1.0);
  EXPECT_EQ(out.command.throttle, 0.0);
}

TEST(RuleController, ThrottleIntegralIsClampedToItsBounds) {
  {
    RuleController c(identity_options());                           // default clamp [0, 1]
    for (int k = 0; k < 1000; ++k) c.speed_control(3.0, 1.0, kDt);  // +0.012 per step
    EXPECT_EQ(c.speed_integral(), 1.0);
    EXPECT_EQ(c.speed_control(3.0, 1.0, kDt).throttle, 1.0);        // 0.7 + 1 truncated
    for (int k = 0; k < 1000; ++k) c.speed_control(3.0, 3.2, kDt);  // -0.0012 per step
    EXPECT_EQ(c.speed_integral(), 0.0);
  }
  RuleControllerOptions o = identity_options();
  o.throttle_integral_min = 0.1;
  o.throttle_integral_max = 0.6;
  RuleController c(o);
  for (int k = 0; k < 1000; ++k) c.speed_control(3.0, 1.0, kDt);
  EXPECT_EQ(c.speed_integral(), 0.6);
  for (int k = 0; k < 1000; ++k) c.speed_control(3.0, 3.2, kDt);
  EXPECT_EQ(c.speed_integral(), 0.1);
  // e = -0.2 at the lower clamp: throttle -0.07 + 0.1 = 0.03.
  EXPECT_NEAR(c.speed_control(3.0, 3.2, kDt).throttle, 0.03, kTol);
}

TEST(RuleController, SetpointIsTruncatedToMaxSpeed) {
  RuleController c(identity_options());
  const double vmax = 20.0 / 3.6;
  EXPECT_EQ(c.truncate_setpoint(50.0), vmax);
  EXPECT_EQ(c.truncate_setpoint(-50.0), -vmax);
  EXPECT_EQ(c.truncate_setpoint(3.0), 3.0);
  EXPECT_EQ(c.truncate_setpoint(-3.0), -3.0);
  // Through update: e = 5.5556 - 5 = 0.5556, throttle 0.35 e + 0.12 e 0.05 = 0.356 e.
  const ControlOutput out = c.update(input(50.0, 5.0));
  EXPECT_EQ(out.status, ControlStatus::kOk);
  EXPECT_NEAR(out.command.throttle, 0.356 * (vmax - 5.0), kTol);
}

TEST(RuleController, ThrottleIsTruncatedTo100Percent) {
  RuleController c(identity_options());
  // e = 5: 0.35*5 + 0.03 = 1.78 -> 1.
  EXPECT_EQ(c.update(input(5.0, 0.0)).command.throttle, 1.0);
}

// ---------------------------------------------------------------------------------------------
// Orientation controller.

TEST(RuleController, GainScheduleOverSpeedAndError) {
  RuleController c(identity_options());
  auto g = c.schedule_gains(4.0, 0.0);  // reference speed, no error: nominal gains
  EXPECT_NEAR(g.kp, 1.2, kTol);
  EXPECT_NEAR(g.ki, 0.15, kTol);
  EXPECT_NEAR(g.kd, 0.6, kTol);
  g = c.schedule_gains(2.0, 0.0);  // f = 4/2 = 2
  EXPECT_NEAR(g.kp, 2.4, kTol);
  EXPECT_NEAR(g.kd, 1.2, kTol);
  EXPECT_NEAR(g.ki, 0.15, kTol);
  g = c.schedule_gains(-2.0, 0.0);  // |v|
  EXPECT_NEAR(g.kp, 2.4, kTol);
  g = c.schedule_gains(5.0, 0.0);  // f = 0.8
  EXPECT_NEAR(g.kp, 0.96, kTol);
  EXPECT_NEAR(g.kd, 0.48, kTol);
  g = c.schedule_gains(8.0, 0.0);  // 0.5 clamped to f_min 0.6
  EXPECT_NEAR(g.kp, 0.72, kTol);
  EXPECT_NEAR(g.kd, 0.36, kTol);
  for (double v : {0.0, 0.5, 1.0}) {  // v held at v_min 1: f = 4, clamped to f_max 2
    g = c.schedule_gains(v, 0.0);
    EXPECT_NEAR(g.kp, 2.4, kTol) << v;
    EXPECT_NEAR(g.kd, 1.2, kTol) << v;
  }
  // Error factor g = 1 + min(|e| / 0.785, 1); kd does not depend on the error.
  g = c.schedule_gains(4.0, 0.3925);  // half of e_ref: 1.5
  EXPECT_NEAR(g.kp, 1.8, kTol);
  EXPECT_NEAR(g.kd, 0.6, kTol);
  EXPECT_NEAR(c.schedule_gains(4.0, -0.3925).kp, 1.8, kTol);
  EXPECT_NEAR(c.schedule_gains(4.0, 0.785).kp, 2.4, kTol);
  EXPECT_NEAR(c.schedule_gains(4.0, 2.0).kp, 2.4, kTol);  // capped at 1 + k_e
  EXPECT_NEAR(c.schedule_gains(8.0, 1.0).kp, 1.2 * 0.6 * 2.0, kTol);
  // Another error gain: 1 + 0.5*0.5 = 1.25.
  RuleControllerOptions o = identity_options();
  o.schedule_error_gain = 0.5;
  EXPECT_NEAR(RuleController(o).schedule_gains(4.0, 0.3925).kp, 1.5, kTol);
}

TEST(RuleController, PidOrientationLaw) {
  RuleController c(identity_options());
  // e = 0.1 at 4 m/s, no rate error: kp 1.2*(1 + 0.1/0.785), integral 0.15*0.1*0.05 = 0.00075.
  EXPECT_NEAR(c.orientation_control(0.1, 0.0, 4.0, kDt), kp_at(4.0, 0.1) * 0.1 + 0.00075, kTol);
  EXPECT_NEAR(c.orientation_integral(), 0.00075, kTol);
  // Rate term alone: kd 0.6*f(2) = 1.2, times 0.1 rad/s; integral unchanged by e = 0.
  RuleController d(identity_options());
  EXPECT_NEAR(d.orientation_control(0.0, 0.1, 2.0, kDt), 0.12, kTol);
  EXPECT_NEAR(d.orientation_control(0.0, -0.1, 2.0, kDt), -0.12, kTol);
  // Saturates at +-1.
  EXPECT_EQ(d.orientation_control(0.0, 5.0, 2.0, kDt), 1.0);
  EXPECT_EQ(d.orientation_control(0.0, -5.0, 2.0, kDt), -1.0);
}

TEST(RuleController, YawRateErrorUsesCurvatureTimesSpeed) {
  RuleController c(identity_options());
  ControlInput in = input(4.0, 4.0);
  in.setpoints.curvature = 0.05;  // w_des = 0.05*4 = 0.2 rad/s, w = 0: oc = 0.6*0.2 = 0.12
  ControlOutput out = c.update(in);
  EXPECT_NEAR(out.command.brake_l, 0.12, kTol);
  EXPECT_EQ(out.command.brake_r, 0.0);
  // Turning CCW faster than wanted: w = 0.3, rate error -0.1 -> brake the right track 0.06.
  in.state.wz = 0.3;
  out = c.update(in);
  EXPECT_EQ(out.command.brake_l, 0.0);
  EXPECT_NEAR(out.command.brake_r, 0.06, kTol);
}

TEST(RuleController, OrientationIntegralIsClamped) {
  RuleController c(identity_options());
  // +0.15*0.1*0.05 = 0.00075 per step: reaches 0.5 after 667 steps.
  for (int k = 0; k < 1000; ++k) c.orientation_control(0.1, 0.0, 4.0, kDt);
  EXPECT_EQ(c.orientation_integral(), 0.5);
  EXPECT_NEAR(c.orientation_control(0.1, 0.0, 4.0, kDt), kp_at(4.0, 0.1) * 0.1 + 0.5, kTol);
  for (int k = 0; k < 2000; ++k) c.orientation_control(-0.1, 0.0, 4.0, kDt);
  EXPECT_EQ(c.orientation_integral(), -0.5);
  RuleControllerOptions o = identity_options();
  o.orient_integral_max = 0.2;
  RuleController d(o);
  for (int k = 0; k < 1000; ++k) d.orientation_control(0.1, 0.0, 4.0, kDt);
  EXPECT_EQ(d.orientation_integral(), 0.2);
  for (int k = 0; k < 1000; ++k) d.orientation_control(-0.1, 0.0, 4.0, kDt);
  EXPECT_EQ(d.orientation_integral(), -0.2);
}

TEST(RuleController, OrientationIntegratorResetsAboveTenDegrees) {
  RuleController c(identity_options());
  for (int k = 0; k < 100; ++k) c.orientation_control(0.1, 0.0, 4.0, kDt);
  ASSERT_NEAR(c.orientation_integral(), 0.075, kTol);  // 100*0.00075
  // 0.2 rad > 0.1745 rad: integrator reset, the output is the proportional term alone.
  EXPECT_NEAR(c.orientation_control(0.2, 0.0, 4.0, kDt), kp_at(4.0, 0.2) * 0.2, kTol);
  EXPECT_EQ(c.orientation_integral(), 0.0);
  // Back below 10 degrees it integrates again from zero: 0.15*0.17*0.05.
  c.orientation_control(0.17, 0.0, 4.0, kDt);
  EXPECT_NEAR(c.orientation_integral(), 0.001275, kTol);
  // Negative errors reset as well.
  c.orientation_control(-0.2, 0.0, 4.0, kDt);
  EXPECT_EQ(c.orientation_integral(), 0.0);
  // The threshold is a parameter (0.25, exact): at it integrate, above it reset.
  RuleControllerOptions o = identity_options();
  o.integrator_reset_error_rad = 0.25;
  RuleController d(o);
  d.orientation_control(0.25, 0.0, 4.0, kDt);
  EXPECT_NEAR(d.orientation_integral(), 0.15 * 0.25 * 0.05, kTol);
  d.orientation_control(0.2501, 0.0, 4.0, kDt);
  EXPECT_EQ(d.orientation_integral(), 0.0);
  // Through update, a 0.3 rad heading error clears a wound integrator.
  RuleController e(identity_options());
  for (int k = 0; k < 100; ++k) e.update(input(4.0, 4.0, 0.1));
  ASSERT_NEAR(e.orientation_integral(), 0.075, kTol);
  e.update(input(4.0, 4.0, 0.3));
  EXPECT_EQ(e.orientation_integral(), 0.0);
}

TEST(RuleController, SlidingModeLaw) {
  RuleControllerOptions o = identity_options();
  o.law = OrientationLaw::kSlidingMode;
  // s = e_dot + 1.5 e; output 0.8 * f(v) * sat(s / 0.15) + integral.
  auto smc = [&](double e, double e_rate, double v) {
    RuleController c(o);
    return c.orientation_control(e, e_rate, v, kDt);
  };
  // Outside the boundary layer: the full switching gain, with the sign of s.
  EXPECT_NEAR(smc(0.0, 0.5, 4.0), 0.8, kTol);
  EXPECT_NEAR(smc(0.0, -0.5, 4.0), -0.8, kTol);
  EXPECT_NEAR(smc(0.0, 0.15, 4.0), 0.8, kTol);  // on its edge
  // Inside: linear, s/0.15 = 0.075/0.15 = 0.5 -> 0.4; -0.03/0.15 -> -0.16.
  EXPECT_NEAR(smc(0.0, 0.075, 4.0), 0.4, kTol);
  EXPECT_NEAR(smc(0.0, -0.03, 4.0), -0.16, kTol);
  // The error term: e = 0.02, s = 0.03 -> 0.8*0.2 = 0.16, plus integral 0.15*0.02*0.05.
  EXPECT_NEAR(smc(0.02, 0.0, 4.0), 0.16 + 0.00015, kTol);
  // e and e_dot cancel on the surface: s = -0.15 + 1.5*0.1 = 0, integral 0.00075 only.
  EXPECT_NEAR(smc(0.1, -0.15, 4.0), 0.00075, kTol);
  // Scheduled on speed like kd: f(8) = 0.6 -> 0.48; f(2) = 2 -> 1.6, saturated to 1.
  EXPECT_NEAR(smc(0.0, 0.5, 8.0), 0.48, kTol);
  EXPECT_EQ(smc(0.0, 0.5, 2.0), 1.0);
  EXPECT_EQ(smc(0.0, -0.5, 2.0), -1.0);
  // Through update: e = 0.05 at 4 m/s, s = 0.075 -> 0.4 + 0.15*0.05*0.05 on the left brake,
  // where the PID law gives kp(4, 0.05)*0.05 + the same integral.
  RuleController c(o);
  const ControlOutput out = c.update(input(4.0, 4.0, 0.05));
  EXPECT_NEAR(out.command.brake_l, 0.4 + 0.000375, kTol);
  EXPECT_EQ(out.command.brake_r, 0.0);
  RuleController pid(identity_options());
  EXPECT_NEAR(pid.update(input(4.0, 4.0, 0.05)).command.brake_l, kp_at(4.0, 0.05) * 0.05 + 0.000375,
              kTol);
}

// ---------------------------------------------------------------------------------------------
// EXCEPTION.

TEST(RuleController, MuchTooLargeOrientationErrorRaisesTheException) {
  RuleControllerOptions o = identity_options();
  o.exception_persist_s = 1.0;
  RuleController c(o);
  // e = 2.5 rad > 2.356 at 3 m/s: EXCEPTION, but the command is still computed: throttle
  // 0.35*1 + 0.006, orientation control saturated to 1 on the left brake (mean brake 0).
  ControlOutput out = c.update(input(4.0, 3.0, 2.5, 0.0, 0.0, Gear::kForward, 0.0));
  EXPECT_EQ(out.status, ControlStatus::kException);
  EXPECT_NE(out.reason.find("EXCEPTION"), std::string::npos) << out.reason;
  EXPECT_NE(out.reason.find("orientation error"), std::string::npos) << out.reason;
  EXPECT_NEAR(out.command.throttle, 0.356, kTol);
  EXPECT_EQ(out.command.brake_l, 1.0);
  EXPECT_EQ(out.command.brake_r, 0.0);
  EXPECT_FALSE(c.exception_latched());
  // Negative errors too; not yet persisted at 0.99 s.
  out = c.update(input(4.0, 3.0, -2.5, 0.0, 0.0, Gear::kForward, 0.99));
  EXPECT_EQ(out.status, ControlStatus::kException);
  EXPECT_EQ(out.command.brake_r, 1.0);
  EXPECT_FALSE(c.exception_latched());
  // Persisted for 1 s: latched safe stop.
  out = c.update(input(4.0, 3.0, 2.5, 0.0, 0.0, Gear::kForward, 1.0));
  EXPECT_EQ(out.status, ControlStatus::kException);
  expect_full_stop(out);
  EXPECT_EQ(out.command.gear, Gear::kForward);
  EXPECT_TRUE(c.exception_latched());
  // Latched: even with the error gone, it keeps braking.
  out = c.update(input(4.0, 3.0, 0.0, 0.0, 0.0, Gear::kForward, 1.05));
  EXPECT_EQ(out.status, ControlStatus::kException);
  expect_full_stop(out);
  EXPECT_FALSE(out.reason.empty());
  // reset() clears it: a fresh controller's output.
  c.reset();
  EXPECT_FALSE(c.exception_latched());
  out = c.update(input(4.0, 3.0, 0.0, 0.0, 0.0, Gear::kForward, 1.1));
  EXPECT_EQ(out.status, ControlStatus::kOk);
  EXPECT_NEAR(out.command.throttle, 0.356, kTol);
}

TEST(RuleController, ExceptionMustPersistWithoutInterruption) {
  RuleControllerOptions o = identity_options();
  o.exception_persist_s = 1.0;
  RuleController c(o);
  EXPECT_EQ(c.update(input(4.0, 3.0, 2.5, 0.0, 0.0, Gear::kForward, 0.0)).status,
            ControlStatus::kException);
  // Error back within bounds at 0.5 s: the timer restarts.
  EXPECT_EQ(c.update(input(4.0, 3.0, 2.0, 0.0, 0.0, Gear::kForward, 0.5)).status,
            ControlStatus::kOk);
  EXPECT_EQ(c.update(input(4.0, 3.0, 2.5, 0.0, 0.0, Gear::kForward, 0.6)).status,
            ControlStatus::kException);
  // 1.2 s after the first, but only 0.6 s after the restart: not latched.
  const ControlOutput out = c.update(input(4.0, 3.0, 2.5, 0.0, 0.0, Gear::kForward, 1.2));
  EXPECT_EQ(out.status, ControlStatus::kException);
  EXPECT_FALSE(c.exception_latched());
  EXPECT_GT(out.command.throttle, 0.0);
  EXPECT_TRUE(c.update(input(4.0, 3.0, 2.5, 0.0, 0.0, Gear::kForward, 1.6)).status ==
              ControlStatus::kException);
  EXPECT_TRUE(c.exception_latched());  // 1.6 - 0.6 = 1 s
}

TEST(RuleController, ExceptionThresholdAndWrapping) {
  RuleController c(identity_options());
  // Either side of 2.356 rad.
  EXPECT_EQ(c.update(input(4.0, 3.0, 2.35)).status, ControlStatus::kOk);
  EXPECT_EQ(c.update(input(4.0, 3.0, 2.36)).status, ControlStatus::kException);
  EXPECT_EQ(c.update(input(4.0, 3.0, -2.36)).status, ControlStatus::kException);
  // The threshold is a parameter: 1 rad.
  RuleControllerOptions o = identity_options();
  o.exception_error_rad = 1.0;
  RuleController d(o);
  EXPECT_EQ(d.update(input(4.0, 3.0, 0.99)).status, ControlStatus::kOk);
  EXPECT_EQ(d.update(input(4.0, 3.0, 1.01)).status, ControlStatus::kException);
  // 2*pi - 0.1 wraps to -0.1: small, no exception, brake right.
  const ControlOutput out = c.update(input(4.0, 4.0, 2.0 * kPi - 0.1));
  EXPECT_EQ(out.status, ControlStatus::kOk);
  EXPECT_EQ(out.command.brake_l, 0.0);
  EXPECT_GT(out.command.brake_r, 0.0);
}

// ---------------------------------------------------------------------------------------------
// Brake mixing, swap, truncation.

TEST(RuleController, MixBrakesBothBranches) {
  RuleController c(identity_options());
  // Mean 0.5 > 2*0.2: mixed, left = mean + oc, right = mean - oc.
  RuleController::Brakes b = c.mix_brakes(0.5, 0.2);
  EXPECT_TRUE(b.mixed);
  EXPECT_NEAR(b.left, 0.7, kTol);
  EXPECT_NEAR(b.right, 0.3, kTol);
  b = c.mix_brakes(0.5, -0.2);
  EXPECT_TRUE(b.mixed);
  EXPECT_NEAR(b.left, 0.3, kTol);
  EXPECT_NEAR(b.right, 0.7, kTol);
  // Mean 0.3 <= 0.4: orientation only, the brake on the side to turn to; the mean is dropped.
  b = c.mix_brakes(0.3, 0.2);
  EXPECT_FALSE(b.mixed);
  EXPECT_EQ(b.left, 0.2);
  EXPECT_EQ(b.right, 0.0);
  b = c.mix_brakes(0.3, -0.2);
  EXPECT_FALSE(b.mixed);
  EXPECT_EQ(b.left, 0.0);
  EXPECT_EQ(b.right, 0.2);
  // "Exceeds twice": equality is not enough.
  EXPECT_FALSE(c.mix_brakes(0.4, 0.2).mixed);
  // No orientation control and no mean brake: nothing.
  b = c.mix_brakes(0.0, 0.0);
  EXPECT_EQ(b.left, 0.0);
  EXPECT_EQ(b.right, 0.0);
  // The factor is a parameter: with 3, 0.5 > 0.6 fails.
  RuleControllerOptions o = identity_options();
  o.mixing_factor = 3.0;
  EXPECT_FALSE(RuleController(o).mix_brakes(0.5, 0.2).mixed);
  EXPECT_TRUE(RuleController(o).mix_brakes(0.7, 0.2).mixed);
}

TEST(RuleController, MixingThroughUpdate) {
  // Over-speed 3 vs 4.3 m/s: mean 0.2. Small error 0.02: oc = kp(4.3, 0.02)*0.02 + 0.00015
  // = 0.0230 < 0.1: mixed, 0.2 +- oc.
  {
    RuleController c(identity_options());
    const double oc = kp_at(4.3, 0.02) * 0.02 + 0.15 * 0.02 * 0.05;
    const ControlOutput out = c.update(input(3.0, 4.3, 0.02));
    EXPECT_EQ(out.command.throttle, 0.0);
    EXPECT_NEAR(out.command.brake_l, 0.2 + oc, kTol);
    EXPECT_NEAR(out.command.brake_r, 0.2 - oc, kTol);
  }
  // Error 0.15: oc = kp(4.3, 0.15)*0.15 + 0.001125 = 0.2006 > 0.1: orientation only.
  {
    RuleController c(identity_options());
    const double oc = kp_at(4.3, 0.15) * 0.15 + 0.15 * 0.15 * 0.05;
    const ControlOutput out = c.update(input(3.0, 4.3, 0.15));
    EXPECT_EQ(out.command.throttle, 0.0);
    EXPECT_NEAR(out.command.brake_l, oc, kTol);
    EXPECT_EQ(out.command.brake_r, 0.0);
  }
}

TEST(RuleController, BrakesAreTruncatedTo100Percent) {
  RuleController c(identity_options());
  // Over-speed 3 vs 8 m/s: mean 1 (truncated). e = 0.1: oc = kp(8, 0.1)*0.1 + 0.00075 = 0.0819:
  // mixed, left 1.0819 -> 1, right 1 - oc.
  const double oc = kp_at(8.0, 0.1) * 0.1 + 0.00075;
  const ControlOutput out = c.update(input(3.0, 8.0, 0.1));
  EXPECT_EQ(out.command.brake_l, 1.0);
  EXPECT_NEAR(out.command.brake_r, 1.0 - oc, kTol);
  EXPECT_TRUE(out.command.valid());
  // The truncation comes before the table: with a brake table defined up to a demand of 2
  // (y = d/2), the truncated left demand gives 0.5, not 1.0819/2.
  RuleControllerOptions o = identity_options();
  o.brake_table = CalibrationTable({0.0, 2.0}, {0.0, 1.0});
  RuleController d(o);
  const ControlOutput half = d.update(input(3.0, 8.0, 0.1));
  EXPECT_NEAR(half.command.brake_l, 0.5, kTol);
  EXPECT_NEAR(half.command.brake_r, (1.0 - oc) / 2.0, kTol);
}

// ---------------------------------------------------------------------------------------------
// Speed direction, reverse, gear changes.

TEST(RuleController, SpeedDirection) {
  EXPECT_EQ(RuleController::speed_direction(2.0), 1);
  EXPECT_EQ(RuleController::speed_direction(0.0), 1);
  EXPECT_EQ(RuleController::speed_direction(-0.01), -1);
}

TEST(RuleController, GoingBackwardsSwapsTheBrakesAndUsesTheTailHeading) {
  // Forward at 1 m/s, e = 0.1: oc = kp(1, 0.1)*0.1 + 0.00075 (f = 2) on the left brake.
  const double oc = kp_at(1.0, 0.1) * 0.1 + 0.00075;
  RuleController fwd(identity_options());
  const ControlOutput f = fwd.update(input(2.0, 1.0, 0.1, 0.0));
  EXPECT_EQ(f.command.gear, Gear::kForward);
  EXPECT_NEAR(f.command.brake_l, oc, kTol);
  EXPECT_EQ(f.command.brake_r, 0.0);
  // Backwards at 1 m/s, yaw 0: the direction of travel is yaw + pi, so a heading setpoint of
  // pi + 0.1 is the same 0.1 rad error; the same control, on the other (right) brake.
  // Speed along the travel: setpoint 2, speed 1: throttle 0.356 as forwards.
  RuleController rev(identity_options());
  const ControlOutput r = rev.update(input(-2.0, -1.0, kPi + 0.1, 0.0, 0.0, Gear::kReverse));
  EXPECT_EQ(r.status, ControlStatus::kOk);
  EXPECT_EQ(r.command.gear, Gear::kReverse);
  EXPECT_NEAR(r.command.throttle, 0.356, kTol);
  EXPECT_NEAR(f.command.throttle, 0.356, kTol);
  EXPECT_EQ(r.command.brake_l, 0.0);
  EXPECT_NEAR(r.command.brake_r, oc, kTol);
  // Same with an arbitrary yaw: yaw 1, setpoint wrap(1 + pi + 0.1).
  RuleController rev2(identity_options());
  const ControlOutput r2 =
      rev2.update(input(-2.0, -1.0, wrap_angle(1.0 + kPi + 0.1), 1.0, 0.0, Gear::kReverse));
  EXPECT_NEAR(r2.command.brake_r, oc, 1e-9);
  EXPECT_EQ(r2.command.brake_l, 0.0);
  // Pointing the nose where the tail should go is a half-turn error: EXCEPTION.
  RuleController rev3(identity_options());
  EXPECT_EQ(rev3.update(input(-2.0, -1.0, 0.0, 0.0, 0.0, Gear::kReverse)).status,
            ControlStatus::kException);
}

TEST(RuleController, GoingBackwardsSwapsTheMixedBrakes) {
  // Reverse over-speed 3 vs 4.3 m/s: mean 0.2; e = 0.02 on the travel heading: mixed, swapped.
  const double oc = kp_at(4.3, 0.02) * 0.02 + 0.15 * 0.02 * 0.05;
  RuleController c(identity_options());
  const ControlOutput out = c.update(input(-3.0, -4.3, kPi + 0.02, 0.0, 0.0, Gear::kReverse));
  EXPECT_EQ(out.command.throttle, 0.0);
  EXPECT_NEAR(out.command.brake_l, 0.2 - oc, kTol);
  EXPECT_NEAR(out.command.brake_r, 0.2 + oc, kTol);
}

TEST(RuleController, GearChangesOnlyThroughAStop) {
  RuleController c(identity_options());
  for (int k = 0; k < 20; ++k) c.update(input(3.0, 1.0, 0.1));
  ASSERT_GT(c.speed_integral(), 0.0);
  // Reverse setpoint while in forward gear (still rolling forwards): full brakes, reverse gear
  // commanded (the drive-by-wire shifts at standstill), controller reset.
  ControlOutput out = c.update(input(-2.0, 1.5, 0.0, 0.0, 0.0, Gear::kForward));
  expect_full_stop(out);
  EXPECT_EQ(out.command.gear, Gear::kReverse);
  EXPECT_NE(out.reason.find("engage"), std::string::npos) << out.reason;
  EXPECT_EQ(c.speed_integral(), 0.0);
  EXPECT_EQ(c.orientation_integral(), 0.0);
  // Still not shifted: still braking.
  out = c.update(input(-2.0, 0.2, 0.0, 0.0, 0.0, Gear::kForward));
  expect_full_stop(out);
  EXPECT_EQ(out.command.gear, Gear::kReverse);
  // Shifted: drives backwards (travel heading pi, setpoint pi): e = 2 - 0 -> throttle 0.712.
  out = c.update(input(-2.0, 0.0, kPi, 0.0, 0.0, Gear::kReverse));
  EXPECT_EQ(out.status, ControlStatus::kOk);
  EXPECT_EQ(out.command.gear, Gear::kReverse);
  EXPECT_NEAR(out.command.throttle, 0.35 * 2.0 + 0.012, kTol);
  // And back: forward setpoint in reverse gear.
  out = c.update(input(2.0, -0.5, 0.0, 0.0, 0.0, Gear::kReverse));
  expect_full_stop(out);
  EXPECT_EQ(out.command.gear, Gear::kForward);
  // From neutral (start-up): engage forward first.
  RuleController n(identity_options());
  out = n.update(input(2.0, 0.0, 0.0, 0.0, 0.0, Gear::kNeutral));
  expect_full_stop(out);
  EXPECT_EQ(out.command.gear, Gear::kForward);
}

// ---------------------------------------------------------------------------------------------
// Calibration tables.

TEST(RuleController, BothCalibrationTablesAreApplied) {
  RuleControllerOptions o;
  o.orient_ki = 0.15;  // the gains of the hand-worked numbers
  o.orient_kd = 0.6;
  o.throttle_table = CalibrationTable({0.0, 1.0}, {0.1, 1.0});         // 0.1 + 0.9 d
  o.brake_table = CalibrationTable({0.0, 0.5, 1.0}, {0.0, 0.8, 1.0});  // 1.6 d, then ...
  const CalibrationTable& th = *o.throttle_table;
  const CalibrationTable& br = *o.brake_table;
  RuleController c(o);
  // Throttle demand 0.712 (e = 2): 0.1 + 0.9*0.712 = 0.7408; brakes 0 -> 0.
  ControlOutput out = c.update(input(3.0, 1.0));
  EXPECT_NEAR(out.command.throttle, 0.7408, kTol);
  EXPECT_NEAR(out.command.throttle, th(0.712), kTol);
  EXPECT_EQ(out.command.brake_l, 0.0);
  // Brake demand: oc at e = 0.1, 4 m/s = kp(4, 0.1)*0.1 + 0.00075 = 0.1360 -> 1.6*0.1360.
  RuleController d(o);
  const double oc = kp_at(4.0, 0.1) * 0.1 + 0.00075;
  out = d.update(input(4.0, 4.0, 0.1));
  EXPECT_NEAR(out.command.brake_l, 1.6 * oc, kTol);
  EXPECT_NEAR(out.command.brake_l, br(oc), kTol);
  EXPECT_EQ(out.command.brake_r, 0.0);
  EXPECT_NEAR(out.command.throttle, 0.1, kTol);  // demand 0 -> table(0)
  // On the second segment: over-speed 3 vs 5.3: mean 0.4*(2.3 - 0.8) = 0.6 -> 0.8 + 0.4*0.1.
  RuleController e(o);
  out = e.update(input(3.0, 5.3));
  EXPECT_NEAR(out.command.brake_l, 0.84, kTol);
  EXPECT_NEAR(out.command.brake_r, 0.84, kTol);
  // The safe command bypasses the tables: idle is 0, full brake 1.
  out = e.update(input(0.0, 0.0));
  expect_full_stop(out);
}

// ---------------------------------------------------------------------------------------------
// Inputs validation.

TEST(RuleController, InputValidationRefusesWithAReasonAndTheSafeCommand) {
  struct Case {
    std::string what;
    std::string reason;  // a substring of the expected reason
    std::function<void(ControlInput&)> f;
  };
  const std::vector<Case> cases = {
      {"invalid estimate", "not valid", [](ControlInput& in) { in.state.valid = false; }},
      {"NaN x", "non-finite", [](ControlInput& in) { in.state.pose.x = kNaN; }},
      {"NaN y", "non-finite", [](ControlInput& in) { in.state.pose.y = kNaN; }},
      {"NaN yaw", "non-finite", [](ControlInput& in) { in.state.pose.yaw = kNaN; }},
      {"NaN vx", "non-finite", [](ControlInput& in) { in.state.vx = kNaN; }},
      {"inf wz", "non-finite",
       [](ControlInput& in) { in.state.wz = std::numeric_limits<double>::infinity(); }},
      {"NaN dt", "control period", [](ControlInput& in) { in.dt = kNaN; }},
      {"zero dt", "control period", [](ControlInput& in) { in.dt = 0.0; }},
      {"dt 2 s", "control period", [](ControlInput& in) { in.dt = 2.0; }},
      {"stale state", "stale", [](ControlInput& in) { in.state.t = in.t - 0.6; }},
      {"NaN state time", "stale", [](ControlInput& in) { in.state.t = kNaN; }},
      {"NaN speed setpoint", "setpoints", [](ControlInput& in) { in.setpoints.speed_mps = kNaN; }},
      {"NaN heading setpoint", "setpoints", [](ControlInput& in) { in.setpoints.heading = kNaN; }},
      {"NaN curvature", "setpoints", [](ControlInput& in) { in.setpoints.curvature = kNaN; }},
      {"speed setpoint 60 m/s", "out of range",
       [](ControlInput& in) { in.setpoints.speed_mps = 60.0; }},
      {"speed setpoint -60 m/s", "out of range",
       [](ControlInput& in) { in.setpoints.speed_mps = -60.0; }},
  };
  for (const Case& k : cases) {
    RuleController c(identity_options());
    ControlInput good = input(3.0, 1.0, 0.1, 0.0, 0.0, Gear::kForward, 10.0);
    for (int i = 0; i < 5; ++i) c.update(good);
    ASSERT_GT(c.speed_integral(), 0.0);
    ControlInput bad = good;
    k.f(bad);
    ASSERT_TRUE(c.validate_input(bad).has_value()) << k.what;
    EXPECT_NE(c.validate_input(bad)->find(k.reason), std::string::npos)
        << k.what << ": " << *c.validate_input(bad);
    ControlOutput out;
    EXPECT_NO_THROW(out = c.update(bad)) << k.what;
    EXPECT_EQ(out.status, ControlStatus::kSafeStop) << k.what;
    EXPECT_EQ(out.reason, *c.validate_input(bad)) << k.what;
    expect_full_stop(out, k.what);
    EXPECT_EQ(out.command.gear, Gear::kForward) << k.what;
    // Refusal resets the controller: nothing wound up is left for when the input recovers.
    EXPECT_EQ(c.speed_integral(), 0.0) << k.what;
    EXPECT_EQ(c.orientation_integral(), 0.0) << k.what;
  }
}

TEST(RuleController, InputValidationAcceptsTheEdges) {
  RuleController c(identity_options());
  ControlInput in = input(3.0, 1.0, 0.0, 0.0, 0.0, Gear::kForward, 10.0);
  EXPECT_FALSE(c.validate_input(in).has_value());
  in.state.t = 9.5;  // exactly max_state_age_s old
  EXPECT_FALSE(c.validate_input(in).has_value());
  in.state.t = 9.49;
  EXPECT_TRUE(c.validate_input(in).has_value());
  in.state.t = 10.0;
  in.setpoints.speed_mps = 50.0;  // absurd is 10x MaxSpeed; 50 is truncated, not refused
  EXPECT_FALSE(c.validate_input(in).has_value());
  EXPECT_EQ(c.update(in).status, ControlStatus::kOk);
  in.setpoints.speed_mps = -50.0;
  EXPECT_FALSE(c.validate_input(in).has_value());
  in.setpoints.heading = 10.0;  // unwrapped headings are fine
  EXPECT_FALSE(c.validate_input(in).has_value());
}

TEST(RuleController, MissingCalibrationTablesAreRefused) {
  RuleControllerOptions no_throttle = identity_options();
  no_throttle.throttle_table.reset();
  RuleControllerOptions no_brake = identity_options();
  no_brake.brake_table.reset();
  const std::vector<std::pair<RuleControllerOptions, std::string>> cases = {
      {RuleControllerOptions(), "throttle calibration table not loaded"},
      {no_throttle, "throttle calibration table not loaded"},
      {no_brake, "brake calibration table not loaded"},
  };
  for (const auto& [o, reason] : cases) {
    RuleController c(o);
    const ControlOutput out = c.update(input(3.0, 1.0, 0.0, 0.0, 0.0, Gear::kReverse));
    EXPECT_EQ(out.status, ControlStatus::kSafeStop) << reason;
    EXPECT_EQ(out.reason, reason);
    expect_full_stop(out, reason);
    EXPECT_EQ(out.command.gear, Gear::kReverse);  // the safe command keeps the engaged gear
  }
}

TEST(RuleController, ResetClearsEverything) {
  RuleController c(identity_options());
  for (int k = 0; k < 50; ++k) c.update(input(3.0, 1.0, 0.1));
  c.reset();
  EXPECT_EQ(c.speed_integral(), 0.0);
  EXPECT_EQ(c.orientation_integral(), 0.0);
  RuleController fresh(identity_options());
  const ControlOutput a = c.update(input(3.0, 2.0, 0.1)), b = fresh.update(input(3.0, 2.0, 0.1));
  EXPECT_EQ(a.command.throttle, b.command.throttle);
  EXPECT_EQ(a.command.brake_l, b.command.brake_l);
  EXPECT_EQ(a.command.brake_r, b.command.brake_r);
}

// ---------------------------------------------------------------------------------------------
// Options.

TEST(RuleControllerOptions, DefaultsAreValid) {
  EXPECT_NO_THROW(RuleControllerOptions().validate());
  EXPECT_NO_THROW(identity_options().validate());
}

TEST(RuleControllerOptions, ValidateNamesEachBadField) {
  using Mut = std::function<void(RuleControllerOptions&)>;
  const std::vector<std::pair<std::string, Mut>> cases = {
      {"max_speed_mps", [](auto& o) { o.max_speed_mps = 0.0; }},
      {"max_speed_mps", [](auto& o) { o.max_speed_mps = kNaN; }},
      {"very_small_speed_mps", [](auto& o) { o.very_small_speed_mps = -0.1; }},
      {"very_small_speed_mps", [](auto& o) { o.very_small_speed_mps = o.max_speed_mps; }},
      {"overspeed_little_mps", [](auto& o) { o.overspeed_little_mps = -0.1; }},
      {"overspeed_much_mps", [](auto& o) { o.overspeed_much_mps = 0.2; }},
      {"overspeed_much_mps", [](auto& o) { o.overspeed_much_mps = kNaN; }},
      {"speed_kp", [](auto& o) { o.speed_kp = -1.0; }},
      {"speed_ki", [](auto& o) { o.speed_ki = -1.0; }},
      {"speed_kd", [](auto& o) { o.speed_kd = kNaN; }},
      {"throttle_integral_min", [](auto& o) { o.throttle_integral_min = -0.1; }},
      {"throttle_integral_min", [](auto& o) { o.throttle_integral_min = 1.5; }},
      {"throttle_integral_max", [](auto& o) { o.throttle_integral_max = 1.5; }},
      {"throttle_integral_max",
       [](auto& o) {
         o.throttle_integral_min = 0.5;
         o.throttle_integral_max = 0.4;
       }},
      {"overspeed_brake_kp", [](auto& o) { o.overspeed_brake_kp = -0.4; }},
      {"exception_error_rad", [](auto& o) { o.exception_error_rad = 0.0; }},
      {"exception_error_rad", [](auto& o) { o.exception_error_rad = 4.0; }},
      {"exception_persist_s", [](auto& o) { o.exception_persist_s = -1.0; }},
      {"orient_kp", [](auto& o) { o.orient_kp = -1.0; }},
      {"orient_ki", [](auto& o) { o.orient_ki = -1.0; }},
      {"orient_kd", [](auto& o) { o.orient_kd = -1.0; }},
      {"schedule_speed_ref_mps", [](auto& o) { o.schedule_speed_ref_mps = 0.0; }},
      {"schedule_speed_min_mps", [](auto& o) { o.schedule_speed_min_mps = 0.0; }},
      {"schedule_factor_min", [](auto& o) { o.schedule_factor_min = 0.0; }},
      {"schedule_factor_max", [](auto& o) { o.schedule_factor_max = 0.5; }},
      {"schedule_error_gain", [](auto& o) { o.schedule_error_gain = -1.0; }},
      {"schedule_error_ref_rad", [](auto& o) { o.schedule_error_ref_rad = 0.0; }},
      {"orient_integral_max", [](auto& o) { o.orient_integral_max = 1.5; }},
      {"orient_integral_max", [](auto& o) { o.orient_integral_max = -0.1; }},
      {"integrator_reset_error_rad", [](auto& o) { o.integrator_reset_error_rad = -1.0; }},
      {"smc_lambda", [](auto& o) { o.smc_lambda = -1.0; }},
      {"smc_gain", [](auto& o) { o.smc_gain = 1.5; }},
      {"smc_boundary", [](auto& o) { o.smc_boundary = 0.0; }},
      {"mixing_factor", [](auto& o) { o.mixing_factor = 0.5; }},
      {"max_state_age_s", [](auto& o) { o.max_state_age_s = 0.0; }},
  };
  for (const auto& [field, mutate] : cases) {
    RuleControllerOptions o = identity_options();
    mutate(o);
    try {
      o.validate();
      ADD_FAILURE() << field << ": accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_EQ(std::string(e.what()).rfind("RuleControllerOptions." + field + ": ", 0), 0u)
          << field << ": " << e.what();
    }
    EXPECT_THROW(RuleController{o}, std::invalid_argument) << field;
  }
}

// ---------------------------------------------------------------------------------------------
// YAML.

std::filesystem::path temp_dir(const std::string& name) {
  auto p = std::filesystem::temp_directory_path() /
           ("vcm_test_rule_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return p;
}

void write(const std::filesystem::path& p, const std::string& text) {
  std::filesystem::create_directories(p.parent_path());
  std::ofstream(p) << text;
}

std::string config_error(const std::function<void()>& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "(no ConfigError)";
}

TEST(RuleControllerYaml, EveryKeyIsRead) {
  const std::string text =
      "max_speed_mps: 5.0\n"
      "very_small_speed_mps: 0.2\n"
      "overspeed_little_mps: 0.4\n"
      "overspeed_much_mps: 0.9\n"
      "speed_kp: 0.5\n"
      "speed_ki: 0.2\n"
      "speed_kd: 0.01\n"
      "throttle_integral_min: 0.05\n"
      "throttle_integral_max: 0.8\n"
      "overspeed_brake_kp: 0.45\n"
      "law: sliding_mode\n"
      "exception_error_deg: 90\n"
      "exception_persist_s: 4\n"
      "orient_kp: 1.5\n"
      "orient_ki: 0.2\n"
      "orient_kd: 0.7\n"
      "schedule_speed_ref_mps: 3.0\n"
      "schedule_speed_min_mps: 1.5\n"
      "schedule_factor_min: 0.5\n"
      "schedule_factor_max: 2.5\n"
      "schedule_error_gain: 0.75\n"
      "schedule_error_ref_deg: 30\n"
      "orient_integral_max: 0.4\n"
      "integrator_reset_error_deg: 5\n"
      "smc_lambda: 2.0\n"
      "smc_gain: 0.7\n"
      "smc_boundary: 0.2\n"
      "mixing_factor: 2.5\n"
      "max_state_age_s: 0.25\n";
  const RuleControllerOptions o =
      rule_options_from_yaml(load_yaml_string(text, "rule.yaml"), "rule.yaml");
  EXPECT_EQ(o.max_speed_mps, 5.0);
  EXPECT_EQ(o.very_small_speed_mps, 0.2);
  EXPECT_EQ(o.overspeed_little_mps, 0.4);
  EXPECT_EQ(o.overspeed_much_mps, 0.9);
  EXPECT_EQ(o.speed_kp, 0.5);
  EXPECT_EQ(o.speed_ki, 0.2);
  EXPECT_EQ(o.speed_kd, 0.01);
  EXPECT_EQ(o.throttle_integral_min, 0.05);
  EXPECT_EQ(o.throttle_integral_max, 0.8);
  EXPECT_EQ(o.overspeed_brake_kp, 0.45);
  EXPECT_EQ(o.law, OrientationLaw::kSlidingMode);
  EXPECT_NEAR(o.exception_error_rad, kPi / 2.0, kTol);
  EXPECT_EQ(o.exception_persist_s, 4.0);
  EXPECT_EQ(o.orient_kp, 1.5);
  EXPECT_EQ(o.orient_ki, 0.2);
  EXPECT_EQ(o.orient_kd, 0.7);
  EXPECT_EQ(o.schedule_speed_ref_mps, 3.0);
  EXPECT_EQ(o.schedule_speed_min_mps, 1.5);
  EXPECT_EQ(o.schedule_factor_min, 0.5);
  EXPECT_EQ(o.schedule_factor_max, 2.5);
  EXPECT_EQ(o.schedule_error_gain, 0.75);
  EXPECT_NEAR(o.schedule_error_ref_rad, kPi / 6.0, kTol);
  EXPECT_EQ(o.orient_integral_max, 0.4);
  EXPECT_NEAR(o.integrator_reset_error_rad, kPi / 36.0, kTol);
  EXPECT_EQ(o.smc_lambda, 2.0);
  EXPECT_EQ(o.smc_gain, 0.7);
  EXPECT_EQ(o.smc_boundary, 0.2);
  EXPECT_EQ(o.mixing_factor, 2.5);
  EXPECT_EQ(o.max_state_age_s, 0.25);
  EXPECT_FALSE(o.throttle_table.has_value());
  EXPECT_FALSE(o.brake_table.has_value());
}

TEST(RuleControllerYaml, AbsentKeysKeepTheBase) {
  const RuleControllerOptions d;
  RuleControllerOptions o =
      rule_options_from_yaml(load_yaml_string("{}", "rule.yaml"), "rule.yaml");
  EXPECT_EQ(o.max_speed_mps, d.max_speed_mps);
  EXPECT_EQ(o.law, OrientationLaw::kPid);
  // Exactly: an absent _deg key must not round-trip the value through degrees.
  EXPECT_EQ(o.exception_error_rad, d.exception_error_rad);
  EXPECT_EQ(o.schedule_error_ref_rad, d.schedule_error_ref_rad);
  EXPECT_EQ(o.integrator_reset_error_rad, d.integrator_reset_error_rad);
  // A base with tables keeps them; a key overrides only itself.
  RuleControllerOptions base = identity_options();
  base.speed_kp = 0.9;
  o = rule_options_from_yaml(load_yaml_string("law: pid\nspeed_ki: 0.3\n", "rule.yaml"),
                             "rule.yaml", base);
  EXPECT_EQ(o.speed_kp, 0.9);
  EXPECT_EQ(o.speed_ki, 0.3);
  EXPECT_EQ(o.law, OrientationLaw::kPid);
  EXPECT_TRUE(o.throttle_table.has_value());
  EXPECT_TRUE(o.brake_table.has_value());
}

TEST(RuleControllerYaml, UnknownKeyIsAConfigErrorWithFileAndLine) {
  const std::string msg = config_error([] {
    rule_options_from_yaml(load_yaml_string("speed_kp: 0.3\nspeed_kpp: 0.4\n", "rule.yaml"),
                           "rule.yaml");
  });
  EXPECT_NE(msg.find("rule.yaml:2:1"), std::string::npos) << msg;
  EXPECT_NE(msg.find("speed_kpp"), std::string::npos) << msg;
  // A radian key where degrees are expected is unknown too.
  const std::string rad = config_error([] {
    rule_options_from_yaml(load_yaml_string("exception_error_rad: 2\n", "rule.yaml"), "rule.yaml");
  });
  EXPECT_NE(rad.find("rule.yaml:1:1"), std::string::npos) << rad;
  EXPECT_NE(rad.find("exception_error_rad"), std::string::npos) << rad;
}

TEST(RuleControllerYaml, BadValuesAreConfigErrors) {
  const std::string law = config_error([] {
    rule_options_from_yaml(load_yaml_string("speed_kp: 0.3\nlaw: bang_bang\n", "rule.yaml"),
                           "rule.yaml");
  });
  EXPECT_NE(law.find("rule.yaml:2"), std::string::npos) << law;
  EXPECT_NE(law.find("bang_bang"), std::string::npos) << law;
  EXPECT_NE(law.find("sliding_mode"), std::string::npos) << law;
  const std::string type = config_error([] {
    rule_options_from_yaml(load_yaml_string("\nspeed_kp: fast\n", "rule.yaml"), "rule.yaml");
  });
  EXPECT_NE(type.find("rule.yaml:2"), std::string::npos) << type;
  EXPECT_NE(type.find("speed_kp"), std::string::npos) << type;
  // Out of range: the validate() message, with the file.
  const std::string range = config_error([] {
    rule_options_from_yaml(load_yaml_string("smc_gain: 1.5\n", "rule.yaml"), "rule.yaml");
  });
  EXPECT_NE(range.find("rule.yaml"), std::string::npos) << range;
  EXPECT_NE(range.find("smc_gain"), std::string::npos) << range;
  // Degrees are converted before validation: 200 deg > pi.
  const std::string deg = config_error([] {
    rule_options_from_yaml(load_yaml_string("exception_error_deg: 200\n", "rule.yaml"),
                           "rule.yaml");
  });
  EXPECT_NE(deg.find("exception_error_rad"), std::string::npos) << deg;
}

TEST(RuleControllerYaml, CalibrationPathIsRelativeToTheFile) {
  const auto dir = temp_dir("calib");
  write(dir / "controllers" / "rule.yaml",
        "speed_kp: 0.4\ncalibration: ../calibration/tables.yaml\n");
  write(dir / "calibration" / "tables.yaml",
        "vehicle: tracked_15t\n"
        "generated_by: test\n"
        "throttle: {x: [0, 1], y: [0.1, 1]}\n"
        "brake: {x: [0, 0.5, 1], y: [0, 0.8, 1], description: test table}\n");
  const RuleControllerOptions o = load_rule_options((dir / "controllers" / "rule.yaml").string());
  EXPECT_EQ(o.speed_kp, 0.4);
  ASSERT_TRUE(o.throttle_table.has_value());
  ASSERT_TRUE(o.brake_table.has_value());
  EXPECT_NEAR((*o.throttle_table)(0.5), 0.55, kTol);
  EXPECT_NEAR((*o.brake_table)(0.25), 0.4, kTol);
  EXPECT_NEAR((*o.brake_table)(0.75), 0.9, kTol);
  // The loaded controller drives with them: e = 2 with kp 0.4 gives the throttle demand
  // 0.4*2 + 0.12*2*0.05 = 0.812, commanded as 0.1 + 0.9*0.812.
  RuleController c(o);
  EXPECT_NEAR(c.update(input(3.0, 1.0)).command.throttle, 0.1 + 0.9 * 0.812, kTol);

  // A missing calibration file names the resolved path.
  write(dir / "controllers" / "missing.yaml", "calibration: nowhere.yaml\n");
  const std::string missing =
      config_error([&] { load_rule_options((dir / "controllers" / "missing.yaml").string()); });
  EXPECT_NE(missing.find("nowhere.yaml"), std::string::npos) << missing;
  // An unknown key inside the calibration file names that file.
  write(dir / "controllers" / "bad.yaml", "calibration: bad_tables.yaml\n");
  write(dir / "controllers" / "bad_tables.yaml",
        "throttle: {x: [0, 1], y: [0, 1]}\nbrake: {x: [0, 1], y: [0, 1]}\nsteering: 1\n");
  const std::string bad =
      config_error([&] { load_rule_options((dir / "controllers" / "bad.yaml").string()); });
  EXPECT_NE(bad.find("bad_tables.yaml:3"), std::string::npos) << bad;
  EXPECT_NE(bad.find("steering"), std::string::npos) << bad;
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace vcm::control

namespace vcm::control {
namespace {

// A latched EXCEPTION is released by reset() only: a bad sample, a very small setpoint or a
// gear change in between must not let the vehicle drive on.
TEST(RuleControllerLatch, SurvivesBadSamplesStopsAndGearChanges) {
  RuleControllerOptions o = identity_options();
  o.exception_persist_s = 1.0;
  RuleController c(o);
  // 2.6 rad of error (> 135 deg) for 1.2 s latches.
  for (int k = 0; k <= 24; ++k) c.update(input(3.0, 3.0, 2.6, 0.0, 0.0, Gear::kForward, k * kDt));
  ASSERT_TRUE(c.exception_latched());
  ControlInput bad = input(3.0, 3.0, 2.6, 0.0, 0.0, Gear::kForward, 1.25);
  bad.state.valid = false;
  EXPECT_EQ(c.update(bad).status, ControlStatus::kSafeStop);
  c.update(input(0.0, 0.0, 2.6, 0.0, 0.0, Gear::kForward, 1.3));    // very small setpoint
  c.update(input(-2.0, 0.0, 2.6, 0.0, 0.0, Gear::kForward, 1.35));  // asks for reverse
  // Back to a valid forward input with a small error: still latched, still stopped.
  const ControlOutput out = c.update(input(3.0, 3.0, 0.0, 0.0, 0.0, Gear::kForward, 1.4));
  EXPECT_TRUE(c.exception_latched());
  EXPECT_EQ(out.status, ControlStatus::kException);
  expect_full_stop(out);
  c.reset();
  EXPECT_FALSE(c.exception_latched());
  EXPECT_GT(c.update(input(3.0, 2.0, 0.0, 0.0, 0.0, Gear::kForward, 1.45)).command.throttle, 0.0);
}

TEST(RuleControllerLatch, LatchesAtNegativeTimesToo) {
  RuleControllerOptions o = identity_options();
  o.exception_persist_s = 1.0;
  RuleController c(o);
  // From t = -5 s to -3.5 s: 1.5 s of EXCEPTION.
  for (int k = 0; k <= 30; ++k) {
    c.update(input(3.0, 3.0, 2.6, 0.0, 0.0, Gear::kForward, -5.0 + k * kDt));
  }
  EXPECT_TRUE(c.exception_latched());
}

TEST(RuleControllerLatch, StateFromTheFutureIsRefused) {
  RuleController c(identity_options());
  ControlInput in = input(3.0, 3.0);
  in.state.t = in.t + 1.0;  // 1 s ahead of the controller's clock (limit 0.5 s)
  const ControlOutput out = c.update(in);
  EXPECT_EQ(out.status, ControlStatus::kSafeStop);
  EXPECT_NE(out.reason.find("future"), std::string::npos) << out.reason;
}

TEST(RuleControllerLatch, StoppingToShiftIsAStopWithItsReason) {
  RuleController c(identity_options());
  const ControlOutput out = c.update(input(-2.0, 0.0, 0.0, 0.0, 0.0, Gear::kForward));
  EXPECT_EQ(out.status, ControlStatus::kStopped);
  EXPECT_EQ(out.command.gear, Gear::kReverse);
  EXPECT_NE(out.reason.find("engage R"), std::string::npos) << out.reason;
  expect_full_stop(out);
}

}  // namespace
}  // namespace vcm::control
