#include "vcm/app/controller_selector.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <thread>

#include "vcm/app/vehicle.hpp"
#include "vcm/core/error.hpp"
#include "vcm/core/units.hpp"
#include "vcm/mpc/mpc_controller.hpp"

namespace vcm::app {
namespace {

namespace fs = std::filesystem;
using control::ControlInput;
using control::ControlOutput;
using control::ControlStatus;

// A candidate that sends a fixed command and records what the selector asked of it.
class Fake final : public control::Controller {
 public:
  Fake(std::string name, DbwCommand cmd) : cmd_(cmd), name_(std::move(name)) {}
  std::string name() const override { return name_; }
  void reset() override { ++resets; }
  void restart() override { ++restarts; }
  DbwCommand cmd_;
  ControlStatus status = ControlStatus::kOk;
  int resets = 0, restarts = 0, takeovers = 0, updates = 0;
  DbwCommand took;
  double sleep_ms = 0.0;

 private:
  ControlOutput do_update(const ControlInput&) override {
    ++updates;
    if (sleep_ms > 0.0) {
      std::this_thread::sleep_for(std::chrono::duration<double, std::milli>(sleep_ms));
    }
    ControlOutput o;
    o.command = cmd_;
    o.status = status;
    return o;
  }
  void do_take_over(const ControlInput&, const DbwCommand& applied) override {
    ++takeovers;
    took = applied;
  }
  std::string name_;
};

struct Rig {
  Path path;
  PathProgress progress;
  ControlInput in;
  Rig() {
    path.points = {Vec2(0, 0), Vec2(100, 0)};
    progress.segment = 0;
    progress.reference = Vec2(0, 0);
    in.dt = 0.05;
    in.state.valid = true;
    in.state.vx = 3.0;
    in.engaged_gear = Gear::kForward;
    in.setpoints.speed_mps = 3.0;
    in.path = &path;
    in.progress = &progress;
    in.behavior = Behavior::kWaypoints;
  }
  ControlInput& at(double t) {
    in.t = t;
    in.state.t = t;
    return in;
  }
};

const DbwCommand kA{0.3, 0.0, 0.0, Gear::kForward};
const DbwCommand kB{0.7, 0.2, 0.5, Gear::kForward};

struct Selector {
  Fake* a = nullptr;
  Fake* b = nullptr;
  std::unique_ptr<SwitchingController> sel;
  // `a` is the default (rule:pid), `b` (mpc:ipopt) is picked by `rule`.
  explicit Selector(SelectorRule rule, double dwell = 1.0) {
    SelectorTable t;
    t.default_controller = "rule:pid";
    t.min_dwell_s = dwell;
    t.confirm_s = 0.0;
    t.transfer_tau_s = 0.5;
    t.window_s = 1.0;
    rule.name = rule.name.empty() ? "r" : rule.name;
    rule.use = "mpc:ipopt";
    t.rules.push_back(rule);
    SwitchingController::Candidates c;
    auto fa = std::make_unique<Fake>("rule:pid", kA);
    auto fb = std::make_unique<Fake>("mpc:ipopt", kB);
    a = fa.get();
    b = fb.get();
    c["rule:pid"] = std::move(fa);
    c["mpc:ipopt"] = std::move(fb);
    sel = std::make_unique<SwitchingController>(std::move(t), std::move(c));
  }
};

SelectorRule above(ConditionVar v, double a, double release) {
  SelectorRule r;
  r.numeric.push_back({v, true, a, release});
  return r;
}

// Sets the input so that `v` measures `value`.
void set_value(Rig* rig, ConditionVar v, double value) {
  VehicleState& s = rig->in.state;
  switch (v) {
    case ConditionVar::kSpeed:
      s.vx = value;
      break;
    case ConditionVar::kSlipMax:
      s.slip_l = value;
      s.slip_r = 0.0;
      break;
    case ConditionVar::kSlipMean:
      s.slip_l = s.slip_r = value;
      break;
    case ConditionVar::kPositionSigma:
      s.position_sigma_m = value;
      break;
    case ConditionVar::kTurnAhead: {
      // A corner 10 m ahead turning by `value` degrees.
      const double r = deg_to_rad(value);
      rig->path.points = {Vec2(0, 0), Vec2(10, 0), Vec2(10 + 30 * std::cos(r), 30 * std::sin(r))};
      break;
    }
    case ConditionVar::kCrossTrack:
      rig->progress.cross_track_m = -value;
      break;
    case ConditionVar::kHeadingError:
      rig->in.setpoints.heading = deg_to_rad(value);
      break;
    default:
      FAIL() << "not set by this helper";
  }
}

class SelectorRuleTest : public ::testing::TestWithParam<ConditionVar> {};

// For each variable: the rule switches once the value exceeds the threshold, holds while it is
// above the release, switches back below the release, and never within the dwell.
TEST_P(SelectorRuleTest, SwitchesWhereItsConditionSaysAndNotBeforeItsDwell) {
  const ConditionVar v = GetParam();
  const double thr = v == ConditionVar::kSpeed ? 4.0 : v == ConditionVar::kTurnAhead ? 40.0 : 0.3;
  const double rel = 0.5 * thr;
  Selector s(above(v, thr, rel), 1.0);
  Rig rig;
  set_value(&rig, v, 0.25 * thr);
  double t = 0.0;
  auto step = [&] {
    const ControlOutput o = s.sel->update(rig.at(t));
    t += 0.05;
    return o;
  };
  for (int i = 0; i < 40; ++i) step();
  EXPECT_EQ(s.sel->active(), "rule:pid");
  EXPECT_EQ(s.sel->switches(), 0);
  // Above the threshold: b drives from this very step.
  set_value(&rig, v, 1.2 * thr);
  ControlOutput o = step();
  EXPECT_EQ(s.sel->active(), "mpc:ipopt") << to_string(v);
  EXPECT_EQ(s.sel->switches(), 1);
  EXPECT_EQ(s.b->takeovers, 1);
  EXPECT_DOUBLE_EQ(s.b->took.throttle, kA.throttle) << "takes over from the applied command";
  EXPECT_NE(o.event.find("auto: rule:pid -> mpc:ipopt (rule r: "), std::string::npos) << o.event;
  EXPECT_NE(o.event.find(to_string(v)), std::string::npos) << o.event;
  // Between release and threshold it stays; below the release it wants a, but the dwell (1 s
  // from the switch) holds b until it has passed.
  set_value(&rig, v, 0.75 * thr);
  for (int i = 0; i < 5; ++i) step();
  EXPECT_EQ(s.sel->active(), "mpc:ipopt") << "hysteresis: above the release";
  set_value(&rig, v, 0.4 * thr);
  const double switched_at = t - 6 * 0.05;
  while (t < switched_at + 1.0 - 1e-9) {
    step();
    EXPECT_EQ(s.sel->active(), "mpc:ipopt") << "within the dwell at t " << t;
  }
  for (int i = 0; i < 2; ++i) step();
  EXPECT_EQ(s.sel->active(), "rule:pid");
  EXPECT_EQ(s.sel->switches(), 2);
  EXPECT_EQ(s.sel->active_rule(), "default");
}

INSTANTIATE_TEST_SUITE_P(EveryMeasuredVariable, SelectorRuleTest,
                         ::testing::Values(ConditionVar::kSpeed, ConditionVar::kSlipMax,
                                           ConditionVar::kSlipMean, ConditionVar::kPositionSigma,
                                           ConditionVar::kTurnAhead, ConditionVar::kCrossTrack,
                                           ConditionVar::kHeadingError),
                         [](const auto& info) { return std::string(to_string(info.param)); });

TEST(ControllerSelector, NoSwitchWhileAHoldConditionHolds) {
  SelectorTable t;
  t.default_controller = "rule:pid";
  t.min_dwell_s = 0.0;
  t.confirm_s = 0.0;
  t.hold_when.push_back({ConditionVar::kTurnAhead, true, 30.0, 30.0});
  SelectorRule r;
  r.name = "slip";
  r.use = "mpc:ipopt";
  r.numeric.push_back({ConditionVar::kSlipMax, true, 0.3, 0.2});
  t.rules.push_back(r);
  SwitchingController::Candidates c;
  c["rule:pid"] = std::make_unique<Fake>("rule:pid", kA);
  c["mpc:ipopt"] = std::make_unique<Fake>("mpc:ipopt", kB);
  SwitchingController sel(std::move(t), std::move(c));
  Rig rig;
  set_value(&rig, ConditionVar::kTurnAhead, 60.0);  // a corner 10 m ahead
  rig.in.state.slip_l = 0.5;
  // The first choice is not held.
  sel.update(rig.at(0.0));
  EXPECT_EQ(sel.active(), "mpc:ipopt");
  rig.in.state.slip_l = 0.0;
  for (int i = 1; i < 10; ++i) sel.update(rig.at(0.05 * i));
  EXPECT_EQ(sel.active(), "mpc:ipopt") << "held: the corner is ahead";
  EXPECT_EQ(sel.switches(), 0);
  rig.progress.segment = 1;  // past the corner
  rig.progress.reference = rig.path.points[1];
  sel.update(rig.at(0.5));
  EXPECT_EQ(sel.active(), "rule:pid");
  EXPECT_EQ(sel.switches(), 1);
}

TEST(ControllerSelector, AOneSampleSpikeDoesNotSwitchAConfirmedConditionDoes) {
  SelectorTable t;
  t.default_controller = "rule:pid";
  t.min_dwell_s = 0.0;
  t.confirm_s = 0.25;
  SelectorRule r;
  r.name = "dr";
  r.use = "mpc:ipopt";
  r.numeric.push_back({ConditionVar::kPositionSigma, true, 0.5, 0.3});
  t.rules.push_back(r);
  SwitchingController::Candidates c;
  c["rule:pid"] = std::make_unique<Fake>("rule:pid", kA);
  c["mpc:ipopt"] = std::make_unique<Fake>("mpc:ipopt", kB);
  SwitchingController sel(std::move(t), std::move(c));
  Rig rig;
  // The first choice needs no confirmation.
  rig.in.state.position_sigma_m = 0.8;
  sel.update(rig.at(0.0));
  EXPECT_EQ(sel.active(), "mpc:ipopt");
  sel.reset();
  rig.in.state.position_sigma_m = 0.05;
  double t0 = 0.0;
  for (int i = 0; i < 5; ++i, t0 += 0.05) sel.update(rig.at(t0));
  EXPECT_EQ(sel.active(), "rule:pid");
  rig.in.state.position_sigma_m = 6.7;  // one sample
  sel.update(rig.at(t0));
  t0 += 0.05;
  rig.in.state.position_sigma_m = 0.05;
  for (int i = 0; i < 10; ++i, t0 += 0.05) sel.update(rig.at(t0));
  EXPECT_EQ(sel.active(), "rule:pid");
  EXPECT_EQ(sel.switches(), 0);
  // Held: the switch comes 0.25 s (5 steps) after the condition began.
  rig.in.state.position_sigma_m = 0.8;
  int steps = 0;
  while (sel.active() == "rule:pid" && steps < 20) {
    sel.update(rig.at(t0));
    t0 += 0.05;
    ++steps;
  }
  EXPECT_EQ(steps, 6);
  EXPECT_EQ(sel.active(), "mpc:ipopt");
}

TEST(ControllerSelector, NoFixCountsTheTimeTheSigmaHasNotFallen) {
  Selector s(above(ConditionVar::kNoFix, 1.0, 0.0), 0.0);
  Rig rig;
  double t = 0.0, sigma = 0.3;
  // Converging after the first fix: the sigma falls every step.
  for (int i = 0; i < 20; ++i, t += 0.05, sigma *= 0.95) {
    rig.in.state.position_sigma_m = sigma;
    s.sel->update(rig.at(t));
    EXPECT_DOUBLE_EQ(s.sel->condition().no_fix_s, 0.0);
  }
  // An outage: the sigma grows; after 1 s the rule holds.
  const double t_loss = t - 0.05;
  while (t < t_loss + 1.5) {
    sigma += 0.01;
    rig.in.state.position_sigma_m = sigma;
    s.sel->update(rig.at(t));
    EXPECT_NEAR(s.sel->condition().no_fix_s, t - t_loss, 1e-9);
    EXPECT_EQ(s.sel->active(), s.sel->condition().no_fix_s > 1.0 ? "mpc:ipopt" : "rule:pid")
        << t - t_loss;
    t += 0.05;
  }
  EXPECT_EQ(s.sel->active(), "mpc:ipopt");
  // A fix: the sigma falls, the condition is released.
  rig.in.state.position_sigma_m = 0.05;
  s.sel->update(rig.at(t));
  EXPECT_DOUBLE_EQ(s.sel->condition().no_fix_s, 0.0);
  EXPECT_EQ(s.sel->active(), "rule:pid");
}

TEST(ControllerSelector, BelowConditionsHoldBelowTheirThreshold) {
  SelectorRule r;
  r.numeric.push_back({ConditionVar::kSpeed, false, 1.0, 2.0});
  Selector s(r, 0.0);
  Rig rig;
  rig.in.state.vx = 3.0;
  s.sel->update(rig.at(0.0));
  EXPECT_EQ(s.sel->active(), "rule:pid");
  rig.in.state.vx = 0.5;
  s.sel->update(rig.at(0.05));
  EXPECT_EQ(s.sel->active(), "mpc:ipopt");
  rig.in.state.vx = 1.5;
  s.sel->update(rig.at(0.1));
  EXPECT_EQ(s.sel->active(), "mpc:ipopt") << "below the release";
  rig.in.state.vx = 2.5;
  s.sel->update(rig.at(0.15));
  EXPECT_EQ(s.sel->active(), "rule:pid");
}

TEST(ControllerSelector, BehaviourAndPathRules) {
  SelectorRule r;
  r.behaviors = {Behavior::kTeleguide};
  Selector s(r, 0.0);
  Rig rig;
  s.sel->update(rig.at(0.0));
  EXPECT_EQ(s.sel->active(), "rule:pid");
  rig.in.behavior = Behavior::kTeleguide;
  s.sel->update(rig.at(0.05));
  EXPECT_EQ(s.sel->active(), "mpc:ipopt");
  rig.in.behavior.reset();  // no behaviour known: the rule does not hold
  s.sel->update(rig.at(0.1));
  EXPECT_EQ(s.sel->active(), "rule:pid");

  SelectorRule p;
  p.has_path = false;
  Selector q(p, 0.0);
  Rig rig2;
  q.sel->update(rig2.at(0.0));
  EXPECT_EQ(q.sel->active(), "rule:pid");
  rig2.in.path = nullptr;
  rig2.in.progress = nullptr;
  q.sel->update(rig2.at(0.05));
  EXPECT_EQ(q.sel->active(), "mpc:ipopt");
}

TEST(ControllerSelector, TheMpcFallbackShareIsCountedOverItsWindowAndForgotten) {
  // Default mpc (b); the rule hands to a while the MPC falls back on more than 30 % of steps.
  SelectorTable t;
  t.default_controller = "mpc:ipopt";
  t.min_dwell_s = 0.0;
  t.confirm_s = 0.0;
  t.window_s = 1.0;
  SelectorRule r;
  r.name = "mpc_failing";
  r.use = "rule:pid";
  r.numeric.push_back({ConditionVar::kMpcFallbackShare, true, 0.3, 0.05});
  t.rules.push_back(r);
  SwitchingController::Candidates c;
  auto fa = std::make_unique<Fake>("rule:pid", kA);
  auto fb = std::make_unique<Fake>("mpc:ipopt", kB);
  Fake* b = fb.get();
  c["rule:pid"] = std::move(fa);
  c["mpc:ipopt"] = std::move(fb);
  SwitchingController sel(std::move(t), std::move(c));
  Rig rig;
  double t0 = 0.0;
  for (int i = 0; i < 20; ++i, t0 += 0.05) sel.update(rig.at(t0));
  EXPECT_EQ(sel.active(), "mpc:ipopt");
  b->status = ControlStatus::kFallback;
  int steps = 0;
  while (sel.active() == "mpc:ipopt" && steps < 40) {
    sel.update(rig.at(t0));
    t0 += 0.05;
    ++steps;
  }
  EXPECT_EQ(sel.active(), "rule:pid");
  // 20 steps in the 1 s window: more than 6 of them fallbacks before the switch.
  EXPECT_GE(steps, 7);
  EXPECT_LE(steps, 8);
  EXPECT_GT(sel.condition().mpc_fallback_share, 0.3);
  // The rule controller drives: no MPC step, the share decays to 0 within the window.
  steps = 0;
  while (sel.active() == "rule:pid" && steps < 40) {
    sel.update(rig.at(t0));
    t0 += 0.05;
    ++steps;
  }
  EXPECT_EQ(sel.active(), "mpc:ipopt");
  EXPECT_GE(steps, 15) << "back only once the window has (nearly) forgotten the fallbacks";
  EXPECT_LE(steps, 21);
}

// A real MPC whose budget no solve can meet: its failures (the shifted solution, then the rule
// controller after K of them) are counted; its hand-overs would only be fallbacks.
TEST(ControllerSelector, TheMpcFailureShareCountsOnlyItsSolverFailures) {
  SelectorTable t;
  t.default_controller = "mpc:ipopt";
  t.min_dwell_s = 0.0;
  t.confirm_s = 0.0;
  t.window_s = 1.0;
  SelectorRule r;
  r.name = "mpc_failing";
  r.use = "rule:pid";
  r.numeric.push_back({ConditionVar::kMpcFailureShare, true, 0.3, 0.05});
  t.rules.push_back(r);
  mpc::MpcControllerOptions mo;
  mo.throttle_table = CalibrationTable();
  mo.brake_table = CalibrationTable();
  mo.budget_fraction = 1e-6;  // 50 ns: every solve times out
  SwitchingController::Candidates c;
  c["rule:pid"] = std::make_unique<Fake>("rule:pid", kA);
  c["mpc:ipopt"] = std::make_unique<mpc::MpcController>(mo);
  SwitchingController sel(std::move(t), std::move(c));
  Rig rig;
  double t0 = 0.0;
  int steps = 0;
  while (sel.active() == "mpc:ipopt" && steps < 40) {
    sel.update(rig.at(t0));
    t0 += 0.05;
    ++steps;
  }
  EXPECT_EQ(sel.active(), "rule:pid");
  EXPECT_GT(sel.condition().mpc_failure_share, 0.3);
  EXPECT_LE(steps, 9) << "more than 30 % of a 1 s window failed";

  // A path too short for the MPC: its hand-over to the rule controller is a fallback, no failure.
  SelectorTable t2 = sel.table();
  SwitchingController::Candidates c2;
  c2["rule:pid"] = std::make_unique<Fake>("rule:pid", kA);
  mo.budget_fraction = 0.5;
  c2["mpc:ipopt"] = std::make_unique<mpc::MpcController>(mo);
  SwitchingController sel2(std::move(t2), std::move(c2));
  Rig rig2;
  rig2.in.path = nullptr;
  rig2.in.progress = nullptr;
  for (int i = 0; i < 30; ++i) sel2.update(rig2.at(0.05 * i));
  EXPECT_EQ(sel2.active(), "mpc:ipopt");
  EXPECT_GT(sel2.condition().mpc_fallback_share, 0.9);
  EXPECT_DOUBLE_EQ(sel2.condition().mpc_failure_share, 0.0);
}

TEST(ControllerSelector, TheMpcSolveTimeIsItsOwnStepTime) {
  SelectorTable t;
  t.default_controller = "mpc:ipopt";
  t.min_dwell_s = 0.0;
  t.confirm_s = 0.0;
  t.window_s = 0.5;
  SelectorRule r;
  r.name = "slow";
  r.use = "rule:pid";
  r.numeric.push_back({ConditionVar::kMpcSolveMs, true, 3.0, 1.0});
  t.rules.push_back(r);
  SwitchingController::Candidates c;
  c["rule:pid"] = std::make_unique<Fake>("rule:pid", kA);
  auto fb = std::make_unique<Fake>("mpc:ipopt", kB);
  Fake* b = fb.get();
  c["mpc:ipopt"] = std::move(fb);
  SwitchingController sel(std::move(t), std::move(c));
  Rig rig;
  double t0 = 0.0;
  for (int i = 0; i < 5; ++i, t0 += 0.05) sel.update(rig.at(t0));
  EXPECT_EQ(sel.active(), "mpc:ipopt");
  EXPECT_LT(sel.condition().mpc_solve_ms, 3.0);
  b->sleep_ms = 6.0;
  int steps = 0;
  while (sel.active() == "mpc:ipopt" && steps < 30) {
    sel.update(rig.at(t0));
    t0 += 0.05;
    ++steps;
  }
  EXPECT_EQ(sel.active(), "rule:pid");
  EXPECT_GE(sel.condition().mpc_solve_ms, 3.0);
}

TEST(ControllerSelector, BumplessTransferContinuesTheAppliedCommandAndDecays) {
  Selector s(above(ConditionVar::kSlipMax, 0.3, 0.2), 0.0);
  Rig rig;
  double t = 0.0;
  DbwCommand prev = s.sel->update(rig.at(t)).command;
  EXPECT_DOUBLE_EQ(prev.throttle, kA.throttle);
  rig.in.state.slip_l = 0.5;
  t += 0.05;
  ControlOutput o = s.sel->update(rig.at(t));
  ASSERT_EQ(s.sel->active(), "mpc:ipopt");
  // The switch step applies the command of the step before; then the offset decays.
  EXPECT_DOUBLE_EQ(o.command.throttle, kA.throttle);
  EXPECT_DOUBLE_EQ(o.command.brake_r, kA.brake_r);
  double off_prev = std::abs(o.command.brake_r - kB.brake_r);
  for (int i = 0; i < 80; ++i) {
    t += 0.05;
    o = s.sel->update(rig.at(t));
    const double off = std::abs(o.command.brake_r - kB.brake_r);
    EXPECT_LT(off, off_prev + 1e-12);
    // Incoming step change 0, outgoing 0: the bound is 0.1 per step.
    EXPECT_LE(std::abs(o.command.throttle - prev.throttle), 0.1 + 1e-12);
    EXPECT_LE(std::abs(o.command.brake_r - prev.brake_r), 0.1 + 1e-12);
    off_prev = off;
    prev = o.command;
  }
  EXPECT_NEAR(o.command.brake_r, kB.brake_r, 1e-3) << "after 8 time constants";
}

TEST(ControllerSelector, AStopOrSafeCommandOfTheIncomingControllerPassesAtOnce) {
  Selector s(above(ConditionVar::kSlipMax, 0.3, 0.2), 0.0);
  Rig rig;
  s.sel->update(rig.at(0.0));
  s.b->status = ControlStatus::kSafeStop;
  s.b->cmd_ = DbwCommand::safe_stop(Gear::kForward);
  rig.in.state.slip_l = 0.5;
  const ControlOutput o = s.sel->update(rig.at(0.05));
  ASSERT_EQ(s.sel->active(), "mpc:ipopt");
  EXPECT_DOUBLE_EQ(o.command.brake_l, 1.0);
  EXPECT_DOUBLE_EQ(o.command.brake_r, 1.0);
  EXPECT_DOUBLE_EQ(o.command.throttle, 0.0);
}

TEST(ControllerSelector, NoSwitchWhileAGearChangeIsUnderWay) {
  Selector s(above(ConditionVar::kSlipMax, 0.3, 0.2), 0.0);
  Rig rig;
  s.a->status = ControlStatus::kStopped;
  s.a->cmd_ = DbwCommand::safe_stop(Gear::kReverse);
  s.sel->update(rig.at(0.0));
  rig.in.state.slip_l = 0.5;
  s.sel->update(rig.at(0.05));
  EXPECT_EQ(s.sel->active(), "rule:pid") << "stopping to engage a gear";
  s.a->status = ControlStatus::kOk;
  s.a->cmd_ = kA;
  s.sel->update(rig.at(0.1));  // a drives again in the engaged gear
  s.sel->update(rig.at(0.15));
  EXPECT_EQ(s.sel->active(), "mpc:ipopt");
}

TEST(ControllerSelector, RestartAfterAHoldIsAChoiceNotASwitch) {
  Selector s(above(ConditionVar::kSlipMax, 0.3, 0.2), 0.0);
  Rig rig;
  s.sel->update(rig.at(0.0));
  s.sel->restart();
  rig.in.state.slip_l = 0.5;
  const ControlOutput o = s.sel->update(rig.at(0.05));
  EXPECT_EQ(s.sel->active(), "mpc:ipopt");
  EXPECT_EQ(s.sel->switches(), 0);
  EXPECT_EQ(s.b->takeovers, 0) << "nothing was applied to take over from";
  EXPECT_DOUBLE_EQ(o.command.throttle, kB.throttle);
  EXPECT_NE(o.event.find("auto: mpc:ipopt drives"), std::string::npos) << o.event;
}

TEST(ControllerSelector, BadInputGivesTheSafeCommandAndRestartsTheActiveCandidate) {
  Selector s(above(ConditionVar::kSlipMax, 0.3, 0.2), 0.0);
  Rig rig;
  s.sel->update(rig.at(0.0));
  const int before = s.a->restarts;
  rig.in.state.vx = NAN;
  const ControlOutput o = s.sel->update(rig.at(0.05));
  EXPECT_EQ(o.status, ControlStatus::kSafeStop);
  EXPECT_EQ(s.a->restarts, before + 1);
}

TEST(ControllerSelector, TurnAheadLooksOnlyAsFarAsItsLookahead) {
  Path p;
  p.points = {Vec2(0, 0), Vec2(30, 0), Vec2(30, 30)};  // 90 deg at 30 m
  PathProgress pr;
  pr.segment = 0;
  pr.reference = Vec2(0, 0);
  EXPECT_DOUBLE_EQ(turn_ahead(p, pr, 20.0), 0.0);
  EXPECT_NEAR(rad_to_deg(turn_ahead(p, pr, 40.0)), 90.0, 1e-9);
  pr.reference = Vec2(15, 0);
  EXPECT_NEAR(rad_to_deg(turn_ahead(p, pr, 20.0)), 90.0, 1e-9);
  pr.segment = 1;
  pr.reference = Vec2(30, 5);
  EXPECT_DOUBLE_EQ(turn_ahead(p, pr, 100.0), 0.0) << "the corner is behind";
}

// ---- the table file ----

std::string write_table(const std::string& name, const std::string& text) {
  const fs::path dir = fs::path(::testing::TempDir()) / "vcm_selector";
  fs::create_directories(dir);
  const fs::path p = dir / name;
  std::ofstream(p) << text;
  return p.string();
}

TEST(SelectorTable, TheShippedTableLoadsAndNamesOnlyCandidates) {
  const SelectorTable t = load_selector_table(config_dir() + "/controllers/auto.yaml");
  EXPECT_FALSE(t.rules.empty());
  for (const std::string& c : t.controllers()) {
    EXPECT_NE(std::find(selector_candidates().begin(), selector_candidates().end(), c),
              selector_candidates().end())
        << c;
  }
  for (const SelectorRule& r : t.rules) EXPECT_GT(r.line, 0) << r.name;
}

TEST(SelectorTable, ABadTableIsRefusedWithFileAndLine) {
  struct Case {
    const char* text;
    const char* where;  // FILE:LINE must appear, with this after it
    const char* what;
  };
  const Case cases[] = {
      {"default: mpc:ipopt\nrules:\n  - name: a\n    use: rule:fuzzy\n    when: {has_path: "
       "false}\n",
       ":3:", "unknown controller 'rule:fuzzy'"},
      {"rules:\n  - name: a\n    use: rule:pid\n    when: {speed: {above: 1}}\n", ":4:", "speed"},
      {"rules:\n  - name: a\n    use: rule:pid\n    when: {speed_mps: {above: 1, release: 2}}\n",
       ":2:", "release: must be <= the threshold"},
      {"rules:\n  - name: a\n    use: rule:pid\n    when: {speed_mps: {above: 1, below: 0}}\n",
       ":4:", "exactly one of 'above' and 'below'"},
      {"rules:\n  - name: a\n    use: rule:pid\n    when: {behavior: [dancing]}\n",
       ":4:", "unknown behavior 'dancing'"},
      {"rules:\n  - name: a\n    use: rule:pid\n    when: {}\n", ":2:", "has no condition"},
      {"rules:\n  - name: a\n    use: rule:pid\n    when: {has_path: false}\n    dwell: 3\n",
       ":5:", "dwell"},
      {"min_dwell_s: -1\n", ":1:", "min_dwell_s: must be >= 0"},
      {"confirm_s: -0.1\n", ":1:", "confirm_s: must be >= 0"},
      {"window_s: 120\n", ":1:", "window_s: must be in (0, 60]"},
      {"hold_when: {turn_ahead: {above: 30}}\n", ":1:", "turn_ahead"},
      {"default: pid\n", ":1:", "unknown controller 'pid'"},
      {"rules: {name: a}\n", ":1:", "must be a list of rules"},
      {"rules:\n  - name: a\n    use: rule:pid\n    when: {has_path: false}\n  - name: a\n"
       "    use: rule:pid\n    when: {has_path: true}\n",
       ":5:", "repeats the rule of line 2"},
      {"rules:\n  - use: rule:pid\n    when: {has_path: false}\n", ":2:", "missing key 'name'"},
  };
  int i = 0;
  for (const Case& c : cases) {
    const std::string file = write_table("bad" + std::to_string(i++) + ".yaml", c.text);
    try {
      load_selector_table(file);
      ADD_FAILURE() << "accepted: " << c.text;
    } catch (const ConfigError& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find(file + c.where), std::string::npos) << m;
      EXPECT_NE(m.find(c.what), std::string::npos) << m;
    }
  }
}

TEST(SelectorTable, ATableThatNamesAMissingCandidateIsMisuse) {
  SelectorTable t;
  t.default_controller = "mpc:nlopt";
  SwitchingController::Candidates c;
  c["rule:pid"] = std::make_unique<Fake>("rule:pid", kA);
  EXPECT_THROW(SwitchingController(t, std::move(c)), std::invalid_argument);
}

}  // namespace
}  // namespace vcm::app
