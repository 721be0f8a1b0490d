// MpcController: options from config/controllers/mpc.yaml, the fallback chain (shifted previous
// solution, then the rule controller after K failures, released when the MPC solves again),
// obstacle safety, gear handling, for both backends.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "vcm/control/rule_controller.hpp"
#include "vcm/core/error.hpp"
#include "vcm/core/units.hpp"
#include "vcm/mpc/mpc_controller.hpp"

namespace vcm::mpc {
namespace {

using control::ControlInput;
using control::ControlOutput;
using control::ControlStatus;

const Path& straight() {
  static const Path p = [] {
    Path path;
    path.points = {{-50.0, 0.0}, {300.0, 0.0}};
    return path;
  }();
  return p;
}

ControlInput input(double t, double y, double yaw, double v) {
  ControlInput in;
  in.t = t;
  in.dt = 0.05;
  in.state.t = t;
  in.state.valid = true;
  in.state.pose = Pose2{0.0, y, yaw};
  in.state.vx = v;
  in.state.v_l = in.state.v_r = v;
  in.setpoints.speed_mps = 4.0;
  in.engaged_gear = Gear::kForward;
  in.path = &straight();
  return in;
}

MpcControllerOptions shipped(const std::string& backend) {
  MpcControllerOptions o =
      load_mpc_options(std::string(VCM_SOURCE_DIR) + "/config/controllers/mpc.yaml");
  o.backend = backend;
  o.budget_fraction = 20.0;  // machine-independent unless a test sets a budget
  // The first, cold solve runs to convergence (these tests check what a solution does); the
  // per-step iteration limit of the shipped file has tests of its own.
  o.step_max_iterations = 0;
  return o;
}

class MpcControllerTest : public ::testing::TestWithParam<std::string> {};

TEST_P(MpcControllerTest, SolvesAndSteersTowardsThePath) {
  MpcController c(shipped(GetParam()));
  // 1 m left of the path: the right track is braked more than the left.
  const ControlOutput out = c.update(input(0.0, 1.0, 0.0, 3.0));
  EXPECT_EQ(out.status, ControlStatus::kOk) << out.reason << " " << c.last_result().brief();
  EXPECT_GT(out.command.brake_r, out.command.brake_l);
  EXPECT_EQ(out.command.gear, Gear::kForward);
  EXPECT_TRUE(converged(c.last_result().status));
}

TEST_P(MpcControllerTest, FailuresFallBackToTheShiftedSolutionThenToTheRuleController) {
  MpcControllerOptions o = shipped(GetParam());
  o.max_failures = 3;
  MpcController c(o);
  ControlOutput out = c.update(input(0.0, 0.5, 0.0, 3.0));
  ASSERT_EQ(out.status, ControlStatus::kOk) << out.reason;
  // An impossible budget makes every solve time out.
  MpcControllerOptions tight = o;
  tight.budget_fraction = 1e-6;  // 50 ns: every solve times out
  MpcController f(tight);
  // First step: no previous solution, so the rule controller drives at once.
  out = f.update(input(0.0, 0.5, 0.0, 3.0));
  EXPECT_EQ(out.status, ControlStatus::kFallback);
  EXPECT_NE(out.reason.find("no previous solution: rule controller"), std::string::npos)
      << out.reason;
  EXPECT_TRUE(f.rule_active());
  // With a previous solution, failures use it until K of them.
  MpcController g(o);
  ASSERT_EQ(g.update(input(0.0, 0.5, 0.0, 3.0)).status, ControlStatus::kOk);
  // The budget is a fraction of the control period: dt = 1e-9 s gives 20 ns, a timeout.
  for (int k = 1; k <= 4; ++k) {
    ControlInput in = input(0.05 * k, 0.5, 0.0, 3.0);
    in.dt = 1e-9;
    out = g.update(in);
    EXPECT_EQ(out.status, ControlStatus::kFallback) << k;
    EXPECT_EQ(g.failures(), k);
    if (k < 3) {
      EXPECT_NE(out.reason.find("shifted previous solution"), std::string::npos) << out.reason;
      EXPECT_FALSE(g.rule_active());
    } else {
      EXPECT_NE(out.reason.find("consecutive failures: rule controller"), std::string::npos)
          << out.reason;
      EXPECT_TRUE(g.rule_active());
    }
    EXPECT_TRUE(out.command.valid());
  }
  // The MPC solves again: released, counted as ok.
  out = g.update(input(0.3, 0.5, 0.0, 3.0));
  EXPECT_EQ(out.status, ControlStatus::kOk) << out.reason;
  EXPECT_FALSE(g.rule_active());
  EXPECT_EQ(g.failures(), 0);
}

TEST_P(MpcControllerTest, WithAPerStepIterationLimitTheSolveContinuesAcrossSteps) {
  // Four iterations per step are far too few for a cold start (about 14): without the
  // continuation every step would start cold again and never converge.
  MpcControllerOptions o = shipped(GetParam());
  o.step_max_iterations = 4;
  o.usable_violation = 0.0;  // an unconverged iterate is never driven here
  MpcController c(o);
  const int per_iteration = GetParam() == "nlopt" ? 5 : 1;
  int first_ok = -1;
  for (int k = 0; k < 40 && first_ok < 0; ++k) {
    const ControlOutput out = c.update(input(0.05 * k, 0.5, 0.0, 3.0));
    EXPECT_LE(c.last_result().iterations, 4 * per_iteration) << k << " " << c.last_result().brief();
    EXPECT_TRUE(out.command.valid());
    if (out.status == ControlStatus::kOk) {
      first_ok = k;
      EXPECT_TRUE(converged(c.last_result().status)) << c.last_result().brief();
    } else {
      EXPECT_EQ(out.status, ControlStatus::kFallback) << out.reason;
      EXPECT_EQ(c.last_result().status, SolveStatus::kMaxIterations) << c.last_result().brief();
    }
  }
  EXPECT_GT(first_ok, 0) << "the first, cold solve cannot converge in four iterations";
  EXPECT_GE(first_ok, 0) << "never converged: the stopped iterates were not continued";
  EXPECT_EQ(c.unconverged_steps(), 0);
}

TEST_P(MpcControllerTest, AnUnconvergedIterateWithinTheViolationBoundIsDriven) {
  // The same steps for two controllers with one iteration per step: one drives the stopped
  // iterates that violate the constraints by at most 1e-3, the other falls back on them.
  MpcControllerOptions o = shipped(GetParam());
  o.step_max_iterations = 1;
  o.usable_violation = 1e-3;
  MpcController drives(o);
  o.usable_violation = 0.0;
  MpcController refuses(o);
  int driven = 0, refused = 0;
  for (int k = 0; k < 60; ++k) {
    const ControlInput in = input(0.05 * k, 0.5 - 0.005 * k, 0.0, 3.0);
    const ControlOutput a = drives.update(in);
    const SolveResult& r = drives.last_result();
    if (!converged(r.status) && r.violation <= 1e-3 && r.status == SolveStatus::kMaxIterations) {
      EXPECT_EQ(a.status, ControlStatus::kOk) << k << " " << a.reason;
      for (int j = 0; j < kNu; ++j) {
        EXPECT_GE(r.solution.inputs[0](j), 0.0);
        EXPECT_LE(r.solution.inputs[0](j), 1.0);
      }
      ++driven;
    }
    const ControlOutput b = refuses.update(in);
    if (!converged(refuses.last_result().status)) {
      EXPECT_EQ(b.status, ControlStatus::kFallback) << k << " " << b.reason;
      ++refused;
    }
  }
  EXPECT_GT(driven, 0);
  EXPECT_EQ(drives.unconverged_steps(), driven);
  EXPECT_GT(refused, 0);
  EXPECT_EQ(refuses.unconverged_steps(), 0);
}

// The OCP's own model as the plant, one control period per step, from 1 m left of the path.
// Its slips are held, so the controllers under test hold them too (turn_slip_model off).
struct ModelLoop {
  Ocp model{OcpOptions{}, TrackModel{}};
  OcpParameters p;
  StateVec s;
  ModelLoop() {
    p.resize(model.horizon());
    s << 0.0, 1.0, 0.0, 3.0, 3.0;
  }
  ControlInput input_at(double t) const {
    ControlInput in = input(t, s(1), s(2), 0.5 * (s(3) + s(4)));
    in.state.pose.x = s(0);
    in.state.v_l = s(3);
    in.state.v_r = s(4);
    return in;
  }
  void advance(const InputVec& u, double dt) {
    s = s + (dt / model.options().step_s) * (model.step(s, u, p) - s);
  }
};

TEST_P(MpcControllerTest, SolvingAheadTakesTheSolutionLaunchedByTheStepBefore) {
  MpcControllerOptions o = shipped(GetParam());
  o.turn_slip_model = false;  // the plant holds its slips
  o.solve_ahead = true;
  MpcController ahead(o);
  o.solve_ahead = false;
  MpcController now(o);
  ModelLoop loop;
  double worst = 0.0;
  for (int k = 0; k < 100; ++k) {
    const ControlInput in = loop.input_at(0.05 * k);
    const ControlOutput a = ahead.update(in);
    const ControlOutput b = now.update(in);
    ASSERT_EQ(a.status, ControlStatus::kOk) << k << " " << a.reason;
    ASSERT_EQ(b.status, ControlStatus::kOk) << k << " " << b.reason;
    EXPECT_EQ(ahead.ahead_steps(), k) << "the first step solves; every later one takes";
    // The launched solve starts from the state one period ahead: 3 m/s east, 0.15 m.
    if (k == 0) {
      EXPECT_NEAR(ahead.last_parameters().s0(0), in.state.pose.x + 0.05 * in.state.vx, 0.01);
    }
    worst = std::max(worst, (ahead.last_demands() - now.last_demands()).cwiseAbs().maxCoeff());
    loop.advance(ahead.last_demands(), 0.05);
  }
  // The model is the plant, so the predicted state is the state: the same commands as solving
  // in the step, to the solver's tolerance.
  EXPECT_LT(worst, 0.005);  // without the prediction: 0.06
  EXPECT_LT(std::abs(loop.s(1)), 0.1) << "brought back to the path";
}

TEST_P(MpcControllerTest, SolvingAheadPredictsReversingInTheTravelFrame) {
  // Facing west, reversing east along the path from 1 m left of it. The OCP's model runs in the
  // travel frame (the vehicle turned by pi, its tracks swapped), and so does this plant; the
  // estimate given to the controllers is the world frame's.
  MpcControllerOptions o = shipped(GetParam());
  o.turn_slip_model = false;  // the plant holds its slips
  o.solve_ahead = true;
  MpcController ahead(o);
  o.solve_ahead = false;
  MpcController now(o);
  ModelLoop loop;  // travel frame: eastbound at 3 m/s
  auto world = [&](double t) {
    const StateVec& st = loop.s;
    ControlInput in = input(t, st(1), wrap_angle(st(2) + kPi), -0.5 * (st(3) + st(4)));
    in.state.pose.x = st(0);
    in.state.v_l = -st(4);
    in.state.v_r = -st(3);
    in.setpoints.speed_mps = -2.0;
    in.engaged_gear = Gear::kReverse;
    return in;
  };
  double worst = 0.0;
  for (int k = 0; k < 100; ++k) {
    const ControlInput in = world(0.05 * k);
    const ControlOutput a = ahead.update(in);
    const ControlOutput b = now.update(in);
    ASSERT_EQ(a.status, ControlStatus::kOk) << k << " " << a.reason;
    ASSERT_EQ(b.status, ControlStatus::kOk) << k << " " << b.reason;
    EXPECT_EQ(a.command.gear, Gear::kReverse);
    worst = std::max(worst, (ahead.last_demands() - now.last_demands()).cwiseAbs().maxCoeff());
    loop.advance(ahead.last_demands(), 0.05);
  }
  EXPECT_EQ(ahead.ahead_steps(), 99);
  EXPECT_LT(worst, 0.005);
  EXPECT_LT(std::abs(loop.s(1)), 0.1) << "brought back to the path";
}

TEST_P(MpcControllerTest, ASolveAheadIsNotTakenAfterARestartOrForAnotherPath) {
  MpcControllerOptions o = shipped(GetParam());
  o.solve_ahead = true;
  MpcController c(o);
  ModelLoop loop;
  ASSERT_EQ(c.update(loop.input_at(0.0)).status, ControlStatus::kOk);
  c.restart();
  ASSERT_EQ(c.update(loop.input_at(0.05)).status, ControlStatus::kOk);
  EXPECT_EQ(c.ahead_steps(), 0) << "launched before the restart";
  ControlInput in = loop.input_at(0.10);
  in.path_revision = 1;
  ASSERT_EQ(c.update(in).status, ControlStatus::kOk);
  EXPECT_EQ(c.ahead_steps(), 0) << "launched for another path";
  in = loop.input_at(0.20);  // a step missed: launched for 0.15 s
  in.path_revision = 1;
  ASSERT_EQ(c.update(in).status, ControlStatus::kOk);
  EXPECT_EQ(c.ahead_steps(), 0) << "launched for another time";
  in = loop.input_at(0.25);
  in.path_revision = 1;
  ASSERT_EQ(c.update(in).status, ControlStatus::kOk);
  EXPECT_EQ(c.ahead_steps(), 1);
  // A hand-over launches nothing: the step after it solves.
  in = loop.input_at(0.30);
  in.path_revision = 1;
  in.state.slip_l = 0.9;  // spinning: the rule controller
  EXPECT_EQ(c.update(in).status, ControlStatus::kFallback);
  in = loop.input_at(0.35);
  in.path_revision = 1;
  ASSERT_EQ(c.update(in).status, ControlStatus::kOk);
  EXPECT_EQ(c.ahead_steps(), 1);
}

TEST_P(MpcControllerTest, ObstacleThatCannotBeClearedGivesTheSafeCommand) {
  MpcController c(shipped(GetParam()));
  // A wall across the path 3 m ahead, the vehicle at speed: the clearance cannot be kept.
  GridMap map(200, 80, 0.5, Vec2(-20.0, -20.0));
  map.fill_polygon({{3.0, -20.0}, {4.0, -20.0}, {4.0, 20.0}, {3.0, 20.0}});
  map.compute_distance_field();
  ControlInput in = input(0.0, 0.0, 0.0, 4.0);
  in.map = &map;
  ControlOutput out;
  EXPECT_NO_THROW(out = c.update(in));
  EXPECT_EQ(out.status, ControlStatus::kSafeStop) << out.reason;
  EXPECT_EQ(out.command.throttle, 0.0);
  EXPECT_EQ(out.command.brake_l, 1.0);
  EXPECT_EQ(out.command.brake_r, 1.0);
  EXPECT_NE(out.reason.find("obstacle"), std::string::npos);
}

TEST_P(MpcControllerTest, ReverseSetpointStopsToEngageReverseThenDrivesBackwards) {
  MpcController c(shipped(GetParam()));
  ControlInput in = input(0.0, 0.0, kPi, 0.0);  // facing west, path runs east
  in.setpoints.speed_mps = -2.0;
  ControlOutput out = c.update(in);
  EXPECT_EQ(out.status, ControlStatus::kStopped) << out.reason;
  EXPECT_EQ(out.command.gear, Gear::kReverse);
  EXPECT_EQ(out.command.brake_l, 1.0);
  in.engaged_gear = Gear::kReverse;
  in.t = in.state.t = 0.05;
  out = c.update(in);
  EXPECT_EQ(out.status, ControlStatus::kOk) << out.reason;
  EXPECT_EQ(out.command.gear, Gear::kReverse);
  EXPECT_GT(out.command.throttle, 0.0);
}

TEST_P(MpcControllerTest, DisturbanceObserverRaisesThrottleWhenTheModelOverpredicts) {
  // The tracks stay at 3 m/s with a setpoint of 3.2 m/s: the identified model overpredicts the
  // acceleration (as on mud), so d_V turns negative and the throttle demand ends higher than
  // without the observer.
  auto run = [&](double tau, double* dist) {
    MpcControllerOptions o = shipped(GetParam());
    o.disturbance_tau_s = tau;
    MpcController c(o);
    ControlOutput out;
    for (int i = 0; i < 40; ++i) {
      ControlInput in = input(0.05 * i, 0.0, 0.0, 3.0);
      in.setpoints.speed_mps = 3.2;
      out = c.update(in);
    }
    EXPECT_EQ(out.status, ControlStatus::kOk) << out.reason;
    *dist = c.disturbance();
    return out.command.throttle;
  };
  double d_on = 0.0, d_off = 0.0;
  const double thr_on = run(1.0, &d_on), thr_off = run(0.0, &d_off);
  EXPECT_EQ(d_off, 0.0);
  EXPECT_LT(d_on, -0.2);
  EXPECT_GT(thr_on, thr_off + 0.05);
}

TEST_P(MpcControllerTest, ObserverIsHeldAtStandstill) {
  MpcController c(shipped(GetParam()));
  for (int i = 0; i < 20; ++i) c.update(input(0.05 * i, 0.0, 0.0, 0.0));
  EXPECT_EQ(c.disturbance(), 0.0);
}

TEST_P(MpcControllerTest, StallWatchdogHandsOverToTheRuleControllerForAWhile) {
  MpcControllerOptions o = shipped(GetParam());
  o.stall_time_s = 0.5;
  o.stall_handover_s = 1.0;
  MpcController c(o);
  // Not moving although the setpoint is 4 m/s.
  ControlOutput out;
  int first_stall = -1;
  for (int i = 0; i < 12 && first_stall < 0; ++i) {
    out = c.update(input(0.05 * i, 0.0, 0.0, 0.0));
    if (out.reason.find("stalled") != std::string::npos) first_stall = i;
  }
  ASSERT_GE(first_stall, 9) << "not before stall_time_s: " << out.reason;
  EXPECT_EQ(out.status, ControlStatus::kFallback);
  // The hand-over lasts stall_handover_s, whatever the state does meanwhile.
  const double t0 = 0.05 * first_stall;
  out = c.update(input(t0 + 0.9, 0.0, 0.0, 3.0));
  EXPECT_NE(out.reason.find("stalled"), std::string::npos) << out.reason;
  out = c.update(input(t0 + 1.05, 0.0, 0.0, 3.0));
  EXPECT_EQ(out.status, ControlStatus::kOk) << out.reason;
}

TEST_P(MpcControllerTest, FarOffThePathTheRuleControllerBringsItBackWithHysteresis) {
  MpcController c(shipped(GetParam()));  // max_cross_track_m 3, max_heading_error 60 deg
  ControlOutput out = c.update(input(0.0, 4.0, 0.0, 3.0));
  EXPECT_EQ(out.status, ControlStatus::kFallback);
  EXPECT_NE(out.reason.find("off the path (4.0 m"), std::string::npos) << out.reason;
  out = c.update(input(0.05, 2.0, 0.0, 3.0));  // below 3 m but above half of it
  EXPECT_NE(out.reason.find("off the path"), std::string::npos) << out.reason;
  out = c.update(input(0.10, 1.0, 0.0, 3.0));
  EXPECT_EQ(out.status, ControlStatus::kOk) << out.reason;
  // Turned 90 degrees away on the path.
  out = c.update(input(0.15, 0.0, kPi / 2, 3.0));
  EXPECT_NE(out.reason.find("off the path (0.0 m, 90 deg)"), std::string::npos) << out.reason;
}

TEST_P(MpcControllerTest, TheHandOverToTheRuleControllerContinuesTheLastCommand) {
  const MpcControllerOptions o = shipped(GetParam());
  MpcController c(o);
  ControlOutput out;
  double t = 0.0;
  for (int k = 0; k < 20; ++k, t += 0.05) {
    out = c.update(input(t, 0.0, 0.0, 3.0));
    ASSERT_EQ(out.status, ControlStatus::kOk) << out.reason;
  }
  const double mpc_throttle = out.command.throttle;
  // Off the path: the rule controller drives, its integrator preset from the command sent.
  const ControlInput off = input(t, 4.0, 0.0, 3.0);
  out = c.update(off);
  ASSERT_EQ(out.status, ControlStatus::kFallback);
  ASSERT_NE(out.reason.find("off the path"), std::string::npos) << out.reason;
  EXPECT_NEAR(out.command.throttle, mpc_throttle, 0.02);
  // A rule controller started afresh would not continue it (a test that can tell the two).
  control::RuleControllerOptions ro = o.rule;
  ro.throttle_table = o.throttle_table;
  ro.brake_table = o.brake_table;
  control::RuleController fresh(ro);
  EXPECT_GT(std::abs(fresh.update(off).command.throttle - mpc_throttle), 0.05);
}

TEST_P(MpcControllerTest, ASpinningTrackHandsOverToTheRuleController) {
  const MpcControllerOptions o = shipped(GetParam());
  ASSERT_EQ(o.max_model_slip, 0.8);
  MpcController c(o);
  ControlInput in = input(0.0, 0.0, 0.0, 3.0);
  in.state.slip_r = 0.85;
  ControlOutput out = c.update(in);
  EXPECT_EQ(out.status, ControlStatus::kFallback);
  EXPECT_NE(out.reason.find("track slip 0.85 beyond the model's range"), std::string::npos)
      << out.reason;
  in.t = in.state.t = 0.05;
  in.state.slip_r = 0.3;
  out = c.update(in);
  EXPECT_EQ(out.status, ControlStatus::kOk) << out.reason;
}

TEST_P(MpcControllerTest, PastTheEndOfThePathTheRuleControllerSteers) {
  MpcController c(shipped(GetParam()));
  Path path;
  path.points = {{-50.0, 0.0}, {-2.0, 0.0}};  // ends 2 m behind the vehicle
  ControlInput in = input(0.0, 0.0, 0.0, 3.0);
  in.path = &path;
  const ControlOutput out = c.update(in);
  EXPECT_EQ(out.status, ControlStatus::kFallback);
  EXPECT_NE(out.reason.find("past the end of the reference path"), std::string::npos) << out.reason;
}

TEST_P(MpcControllerTest, OvershootingAVertexCountsAsOffThePath) {
  // A corner at the origin (east, then north), the vehicle 4 m past it on the first leg's
  // extension: the normal offset to both legs' closest points is small, the distance is not.
  MpcController c(shipped(GetParam()));
  Path path;
  path.points = {{-50.0, 0.0}, {0.0, 0.0}, {0.0, 50.0}};
  ControlInput in = input(0.0, 0.0, 0.0, 3.0);
  in.state.pose.x = -5.0;
  in.path = &path;
  ASSERT_EQ(c.update(in).status, ControlStatus::kOk);
  in.t = in.state.t = 0.05;
  in.state.pose.x = 4.0;
  const ControlOutput out = c.update(in);
  EXPECT_NE(out.reason.find("off the path (4.0 m"), std::string::npos) << out.reason;
}

TEST_P(MpcControllerTest, TheStagePassingACornerIsPulledToItsVertex) {
  MpcController c(shipped(GetParam()));  // corners: turns of 30 deg or more
  Path path;
  // A 10 deg kink at x = 2 (not a corner), a 90 deg corner at x = 6.
  path.points = {{-50.0, 0.0}, {2.0, 0.0}, {6.0, 0.7}, {6.0, 50.0}};
  ControlInput in = input(0.0, 0.0, 0.0, 3.0);
  in.path = &path;
  c.update(in);
  const OcpParameters& p = c.last_parameters();
  int on = 0;
  for (size_t k = 0; k < p.corner_on.size(); ++k) {
    if (p.corner_on[k] == 0.0) continue;
    ++on;
    EXPECT_NEAR(p.corner_point[k].x(), 6.0, 1e-12);
    EXPECT_NEAR(p.corner_point[k].y(), 0.7, 1e-12);
  }
  EXPECT_EQ(on, 1);
}

TEST_P(MpcControllerTest, ANewPathRevisionInTheSameObjectIsFollowed) {
  // A new plan in the same Path object, told by its revision; the next leg can have as many
  // points as the last.
  MpcController c(shipped(GetParam()));
  Path path;
  path.points = {{-50.0, 0.0}, {300.0, 0.0}};  // eastbound
  ControlInput in = input(0.0, 0.0, 0.0, 3.0);
  in.path = &path;
  ASSERT_EQ(c.update(in).status, ControlStatus::kOk);
  path.points = {{0.0, -100.0}, {0.0, 250.0}};  // northbound through the vehicle, same length
  in.path_revision = 1;
  in.t = in.state.t = 0.05;
  const ControlOutput out = c.update(in);
  EXPECT_NE(out.reason.find("off the path (0.0 m, 90 deg)"), std::string::npos) << out.reason;
}

TEST_P(MpcControllerTest, PastAVertexTheNextLegIsTheReference) {
  // 0.5 m past a 127 deg corner on the first leg's extension: the vertex is the nearest point
  // of both legs, and the next leg's heading is the reference (the first leg's would read 0 deg
  // and let the MPC drive on straight).
  MpcController c(shipped(GetParam()));
  Path path;
  path.points = {{-50.0, 0.0}, {0.0, 0.0}, {-30.0, 40.0}};
  ControlInput in = input(0.0, 0.0, 0.0, 1.0);
  in.state.pose.x = 0.5;
  in.path = &path;
  const ControlOutput out = c.update(in);
  EXPECT_NE(out.reason.find("off the path (0.5 m, 127 deg)"), std::string::npos) << out.reason;
}

TEST_P(MpcControllerTest, OnAClosedPathTheStartIsNotTheEnd) {
  // A closed square: its first and last points coincide where the vehicle starts. The start
  // must project on the first segment (eastbound), not on the last one (southbound).
  MpcController c(shipped(GetParam()));
  Path path;
  path.points = {{0.0, 0.0}, {50.0, 0.0}, {50.0, 50.0}, {0.0, 50.0}, {0.0, 0.0}};
  ControlInput in = input(0.0, 0.0, 0.0, 3.0);
  in.path = &path;
  const ControlOutput out = c.update(in);
  EXPECT_EQ(out.status, ControlStatus::kOk) << out.reason;
}

TEST_P(MpcControllerTest, DeadReckoningDiscountsTheCrossTrackWeights) {
  MpcController c(shipped(GetParam()));  // from 0.5 m as (0.5 / sigma)^2, not below 0.5
  ControlInput in = input(0.0, 1.0, 0.0, 3.0);
  in.state.position_sigma_m = 0.3;  // with GNSS
  c.update(in);
  EXPECT_DOUBLE_EQ(c.last_parameters().cross_track_scale, 1.0);
  in.t = in.state.t = 0.05;
  in.state.position_sigma_m = 0.6;
  c.update(in);
  EXPECT_NEAR(c.last_parameters().cross_track_scale, 0.25 / 0.36, 1e-12);
  in.t = in.state.t = 0.10;
  in.state.position_sigma_m = 3.0;
  c.update(in);
  EXPECT_DOUBLE_EQ(c.last_parameters().cross_track_scale, 0.5);
}

// Runs the controller for t_s against a track-speed difference D_dot = gain k_d db - c_d D (a soil
// where D responds `gain` times faster than identified) on the straight path, 2 m off it so
// that it steers. Feeds `reference` (when given) with the same samples the controller sees;
// returns the controller's fitted scales.
Eigen::Vector2d fitted_after(MpcController* c, const MpcControllerOptions& o, double gain,
                             double t_s, TrackModelAdapter* reference = nullptr) {
  double d = 0.0, y = 2.0, yaw = 0.0, d_prev = 0.0, db_prev = 0.0, t_prev = 0.0;
  const TrackModel& m = o.track_model;
  for (double t = 0.0; t < t_s; t += 0.05) {
    ControlInput in = input(t, y, yaw, 3.0);
    in.state.v_l = 3.0 - 0.5 * d;
    in.state.v_r = 3.0 + 0.5 * d;
    // The controller sees the last step's response at this update.
    if (reference && t > 0.0) reference->add(d_prev, 3.0, db_prev, d, t - t_prev);
    c->update(in);
    const InputVec& u = c->last_demands();
    d_prev = d;
    db_prev = u(1) - u(2);
    t_prev = t;
    d += 0.05 * (gain * m.k_d * db_prev * std::tanh(3.0 / m.v_eps) - m.c_d * d);
    yaw += 0.05 * d / 2.5;
    y += 0.05 * 3.0 * std::sin(yaw);
  }
  return c->track_model_scales();
}

TEST_P(MpcControllerTest, AdaptsTheTrackModelToTheMeasuredDifferenceResponse) {
  const MpcControllerOptions o = shipped(GetParam());
  ASSERT_TRUE(o.adapt_track_model);
  MpcController c(o);
  EXPECT_DOUBLE_EQ(c.track_model_scales()(0), 1.0);
  // The controller's fit is the adapter's on the same samples (TrackModelAdapter's own tests
  // check the fit), and the OCP gets its scales.
  TrackModelAdapter reference(o.adapt, o.track_model.k_d, o.track_model.c_d, o.track_model.v_eps);
  const Eigen::Vector2d sc = fitted_after(&c, o, 5.0, 10.0, &reference);
  EXPECT_NEAR(sc(0), reference.scales()(0), 1e-9);
  EXPECT_NEAR(sc(1), reference.scales()(1), 1e-9);
  EXPECT_GT(sc(0), 1.5) << sc.transpose();  // steering 2 m back: some excitation, prior-weighted
  EXPECT_DOUBLE_EQ(c.last_parameters().k_d_scale, sc(0));
  EXPECT_DOUBLE_EQ(c.last_parameters().c_d_scale, sc(1));
  c.reset();  // forgets the soil
  EXPECT_DOUBLE_EQ(c.track_model_scales()(0), 1.0);
  MpcControllerOptions off = o;
  off.adapt_track_model = false;
  MpcController fixed(off);
  EXPECT_DOUBLE_EQ(fitted_after(&fixed, off, 5.0, 10.0)(0), 1.0);
  EXPECT_DOUBLE_EQ(fixed.last_parameters().k_d_scale, 1.0);
}

TEST_P(MpcControllerTest, TheTurnsSlipDifferenceIsFittedAndGoesWithThePlannedTrackSpeeds) {
  const MpcControllerOptions o = shipped(GetParam());
  ASSERT_TRUE(o.turn_slip_model);
  MpcController c(o);
  EXPECT_DOUBLE_EQ(c.turn_slip_gain(), o.turn_slip.prior_gain);
  // A weave at 3 m/s whose slips follow i_R - i_L = 0.01 + 0.5 r: the controller's fit is a
  // TurnSlipFit's on the same samples (its own tests check the fit).
  TurnSlipFit reference(o.turn_slip);
  ControlInput in;
  for (int i = 0; i < 200; ++i) {
    const double d = 0.9 * std::sin(2.0 * kPi * i * 0.05 / 4.0);
    in = input(0.05 * i, 0.2, 0.0, 3.0);
    in.state.v_l = 3.0 - 0.5 * d;
    in.state.v_r = 3.0 + 0.5 * d;
    const double di = 0.01 + 0.5 * reference.ratio(in.state.v_l, in.state.v_r);
    in.state.slip_l = 0.05 - 0.5 * di;
    in.state.slip_r = 0.05 + 0.5 * di;
    c.update(in);
    reference.add(in.state.slip_l, in.state.slip_r, in.state.v_l, in.state.v_r, in.dt);
  }
  EXPECT_NEAR(c.turn_slip_gain(), reference.gain(), 1e-12);
  EXPECT_NEAR(c.turn_slip_gain(), 0.5, 0.02);  // 10 s of weaving against the prior's pull
  // The OCP holds what is not the turn's and gets kappa V / V_s; its yaw rate at the present
  // state is the estimated slips' (the last step's).
  const OcpParameters& p = c.last_parameters();
  const double kappa = c.turn_slip_gain(), r = reference.ratio(in.state.v_l, in.state.v_r);
  EXPECT_NEAR(p.slip_r - p.slip_l, in.state.slip_r - in.state.slip_l - kappa * r, 1e-12);
  EXPECT_NEAR(p.slip_r + p.slip_l, in.state.slip_r + in.state.slip_l, 1e-12);
  EXPECT_NEAR(p.yaw_slip_gain, kappa * 3.0 / std::hypot(3.0, o.turn_slip.v_soft_mps), 1e-12);
  const Ocp ocp(o.ocp, o.track_model);
  OcpParameters held = p;
  held.slip_l = in.state.slip_l;
  held.slip_r = in.state.slip_r;
  held.yaw_slip_gain = 0.0;
  EXPECT_NEAR(ocp.yaw_rate(p.s0, p), ocp.yaw_rate(p.s0, held), 1e-12);
  // Off: the slips are held as estimated.
  MpcControllerOptions off = o;
  off.turn_slip_model = false;
  MpcController fixed(off);
  fixed.update(in);
  EXPECT_EQ(fixed.turn_slip_gain(), 0.0);
  EXPECT_EQ(fixed.last_parameters().yaw_slip_gain, 0.0);
  EXPECT_DOUBLE_EQ(fixed.last_parameters().slip_r, in.state.slip_r);
  c.reset();  // forgets the ground
  EXPECT_DOUBLE_EQ(c.turn_slip_gain(), o.turn_slip.prior_gain);
}

TEST_P(MpcControllerTest, AYawThatCrossesPiChangesNothingButItsRepresentation) {
  // West along y = 0 with the yaw weaving across +-pi (the estimate wraps it to (-pi, pi]),
  // against the same drive turned by 90 degrees (south, no wrap): the MPC is invariant to the
  // rotation, so the commands agree step for step, with the shipped per-step iteration limit.
  static const Path west{{Vec2(0.0, 0.0), Vec2(-300.0, 0.0)}};
  static const Path south{{Vec2(0.0, 0.0), Vec2(0.0, -300.0)}};
  MpcControllerOptions o = shipped(GetParam());
  o.step_max_iterations =
      load_mpc_options(std::string(VCM_SOURCE_DIR) + "/config/controllers/mpc.yaml")
          .step_max_iterations;
  ASSERT_GT(o.step_max_iterations, 0);
  MpcController a(o), b(o);
  int wrapped = 0;
  for (int i = 0; i < 40; ++i) {
    const double t = 0.05 * i, psi = kPi + 0.03 * std::sin(2.0 * kPi * t / 0.5);
    ControlInput ia = input(t, 0.4, wrap_angle(psi), 3.0);
    ia.state.pose.x = -3.0 * t;
    ia.path = &west;
    ControlInput ib = ia;  // turned by +90 degrees: (x, y) -> (-y, x)
    ib.state.pose = Pose2{-ia.state.pose.y, ia.state.pose.x, wrap_angle(psi + 0.5 * kPi)};
    ib.path = &south;
    wrapped += ia.state.pose.yaw < 0.0;
    const ControlOutput ca = a.update(ia), cb = b.update(ib);
    ASSERT_EQ(ca.status, cb.status) << "step " << i << ": " << ca.reason << " / " << cb.reason;
    EXPECT_NEAR(ca.command.throttle, cb.command.throttle, 1e-3) << "step " << i;
    EXPECT_NEAR(ca.command.brake_l, cb.command.brake_l, 1e-3) << "step " << i;
    EXPECT_NEAR(ca.command.brake_r, cb.command.brake_r, 1e-3) << "step " << i;
  }
  EXPECT_GE(wrapped, 10);
  EXPECT_LE(wrapped, 30);
}

TEST_P(MpcControllerTest, PastASharpCornersVertexTheCrossTrackIsTheDistanceToTheReference) {
  // East for 20 m, then back west-north-west (a 158-degree turn). At 4 m/s 3 m before the
  // vertex, the nominal trajectory runs on past it, where its points project onto the start of
  // the next leg (clamped there: the search window never goes back): the cross-track normal
  // must point from that reference to the point, not be the next leg's normal, which would
  // let a plan follow that leg's line backwards, away from the corner, at no cost.
  static const Path corner{{Vec2(0.0, 0.0), Vec2(20.0, 0.0), Vec2(0.0, 8.0)}};
  MpcController c(shipped(GetParam()));
  ControlInput in = input(0.0, 0.5, 0.0, 4.0);
  in.state.pose.x = 17.0;
  in.path = &corner;
  c.update(in);
  const OcpParameters& p = c.last_parameters();
  const Vec2 t1(1.0, 0.0), t2 = (corner.points[2] - corner.points[1]).normalized();
  int on_first = 0, on_next = 0;
  for (size_t k = 0; k < p.ref_point.size(); ++k) {
    const Vec2& n = p.ref_normal[k];
    EXPECT_NEAR(n.norm(), 1.0, 1e-12) << "stage " << k;
    if (std::abs(p.ref_point[k].y()) < 1e-9 && p.ref_point[k].x() < 20.0) {
      ++on_first;  // inside the first leg: its normal
      EXPECT_NEAR(n.dot(t1), 0.0, 1e-9) << "stage " << k;
      EXPECT_GT(n.y(), 0.0) << "stage " << k;
    } else {
      ++on_next;
      EXPECT_GT(std::abs(n.dot(t2)), 0.5) << "stage " << k << ": the next leg's normal";
    }
  }
  EXPECT_GE(on_first, 1);
  EXPECT_GE(on_next, 10);
}

INSTANTIATE_TEST_SUITE_P(Backends, MpcControllerTest, ::testing::ValuesIn(solver_names()),
                         [](const ::testing::TestParamInfo<std::string>& i) { return i.param; });

// The ground as the turn limit reads it: 10 s of a driving slip through the low-pass, on a path
// with a 90-degree corner 10 m ahead.
struct GroundCase {
  double slip;
  bool pivot;
};

OcpParameters drive_towards_a_corner(MpcController* c, double slip, int steps) {
  static const Path path = [] {
    Path p;
    p.points = {{-50.0, 0.0}, {10.0, 0.0}, {10.0, 60.0}};
    return p;
  }();
  for (int i = 0; i < steps; ++i) {
    ControlInput in = input(0.05 * i, 0.0, 0.0, 3.0);
    in.path = &path;
    in.state.slip_l = in.state.slip_r = slip;
    c->update(in);
  }
  return c->last_parameters();
}

TEST_P(MpcControllerTest, OnMudNoPivotAndTheCornerAheadSetsASpeedFloor) {
  const MpcControllerOptions o = shipped(GetParam());
  MpcController c(o);
  // Mud at 4 m/s: the driving slip is about 0.035 (docs/PLANT.md).
  const OcpParameters p = drive_towards_a_corner(&c, 0.035, 200);
  EXPECT_NEAR(c.ground_slip(), 0.035, 0.035 * 0.01);
  const double x = c.ground_slip() * o.contact_length_m / o.ground_shear_modulus_m;
  EXPECT_NEAR(c.traction_use(), 1.0 - (1.0 - std::exp(-x)) / x, 1e-12);
  EXPECT_FALSE(c.pivot_allowed());
  EXPECT_EQ(p.turn_rate_rest, 0.0);
  EXPECT_DOUBLE_EQ(p.turn_curvature, 1.0 / o.min_turn_radius_m);
  // The floor: sqrt(2 f_r g R dpsi) for the largest heading change over the horizon.
  double dpsi = 0.0;
  for (double th : p.ref_heading) dpsi = std::max(dpsi, std::abs(th - 0.0));
  ASSERT_GT(dpsi, 1.0);  // the horizon sees the corner
  EXPECT_NEAR(p.speed_floor,
              std::min(4.0, std::sqrt(2.0 * o.turn_decel_mps2 * o.min_turn_radius_m * dpsi)), 1e-9);
}

TEST_P(MpcControllerTest, OnFirmGroundAPivotIsAllowedAndThereIsNoFloor) {
  const MpcControllerOptions o = shipped(GetParam());
  MpcController c(o);
  const OcpParameters p = drive_towards_a_corner(&c, 0.002, 100);  // sandy loam
  EXPECT_TRUE(c.pivot_allowed());
  EXPECT_DOUBLE_EQ(p.turn_rate_rest, o.pivot_rate_radps);
  EXPECT_EQ(p.speed_floor, 0.0);
}

TEST_P(MpcControllerTest, InACornerOnMudTheOuterTrackMaySpinUpWithoutAHandOver) {
  MpcController c(shipped(GetParam()));  // max_model_slip 0.8, turn_max_model_slip 0.95
  drive_towards_a_corner(&c, 0.035, 100);
  ASSERT_GT(c.last_parameters().speed_floor, 0.0);
  static const Path corner = [] {
    Path p;
    p.points = {{-50.0, 0.0}, {10.0, 0.0}, {10.0, 60.0}};
    return p;
  }();
  ControlInput in = input(5.0, 0.0, 0.0, 3.0);
  in.path = &corner;
  in.state.slip_r = 0.9;
  c.update(in);
  EXPECT_NE(c.handover(), MpcController::Handover::kSpinningTrack) << c.drive_reason();
  // On the straight with no corner ahead the same slip hands over (the limit of 0.95 holds only
  // from a corner until the slip is back below max_model_slip).
  in.path = &straight();
  in.state.slip_r = 0.3;
  for (double t : {5.05, 5.10}) {  // the first still sees the corner's floor of the last solve
    in.t = in.state.t = t;
    c.update(in);
  }
  in.t = in.state.t = 5.15;
  in.state.slip_r = 0.9;
  c.update(in);
  EXPECT_EQ(c.handover(), MpcController::Handover::kSpinningTrack) << c.drive_reason();
}

TEST(MpcOptions, YamlIsStrictAndBadValuesNameTheField) {
  EXPECT_NO_THROW(load_mpc_options(std::string(VCM_SOURCE_DIR) + "/config/controllers/mpc.yaml"));
  MpcControllerOptions o;
  o.max_failures = 0;
  try {
    o.validate();
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("max_failures"), std::string::npos);
  }
  o = MpcControllerOptions{};
  o.backend = "cplex";
  EXPECT_THROW(MpcController{o}, std::invalid_argument);
}

}  // namespace
}  // namespace vcm::mpc
