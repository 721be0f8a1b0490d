// Conformance suite: properties every Controller must have, run on the same fixtures for each
// controller in kControllers. To add a controller, add one line to that list.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <memory>
#include <ostream>
#include <string>
#include <utility>
#include <vector>

#include "vcm/control/controller.hpp"
#include "vcm/control/pid_controller.hpp"
#include "vcm/control/rule_controller.hpp"
#include "vcm/core/units.hpp"
#include "vcm/mpc/mpc_controller.hpp"

namespace vcm::control {
namespace {

struct ControllerCase {
  std::string label;  ///< the test case's name
  std::string name;   ///< Controller::name()
  std::function<std::unique_ptr<Controller>()> make;
  /// take_over(): how far beyond its own step change the first command may move from the
  /// applied one (pid, rule: 10 % of the range; the MPC: its rate limits over one OCP stage,
  /// 0.2 for the throttle and 0.4 for the brakes with the default options).
  double takeover_throttle = 0.1, takeover_brake = 0.1;
};

// gtest prints the parameter with the test's name: the label, not the bytes.
void PrintTo(const ControllerCase& c, std::ostream* os) {
  *os << c.label;
}

std::unique_ptr<Controller> make_mpc(const std::string& backend) {
  mpc::MpcControllerOptions o;  // identity tables, the shipped track model
  o.backend = backend;
  o.throttle_table = CalibrationTable();
  o.brake_table = CalibrationTable();
  o.budget_fraction = 20.0;  // 1 s: a loaded machine must not make the runs differ
  return std::make_unique<mpc::MpcController>(std::move(o));
}

const std::vector<ControllerCase>& controllers() {
  static const std::vector<ControllerCase> kControllers = {
      {"pid", "pid", [] { return std::make_unique<PidController>(); }},
      {"rule", "rule",
       [] {
         RuleControllerOptions o;  // identity calibration tables on [0, 1]
         o.throttle_table = CalibrationTable();
         o.brake_table = CalibrationTable();
         return std::make_unique<RuleController>(std::move(o));
       }},
      {"mpc_ipopt", "mpc", [] { return make_mpc("ipopt"); }, 0.2, 0.4},
      {"mpc_nlopt", "mpc", [] { return make_mpc("nlopt"); }, 0.2, 0.4},
  };
  return kControllers;
}

// A straight eastbound reference through the origin, for controllers that read the path.
const Path& reference_path() {
  static const Path p = [] {
    Path path;
    path.points = {{-200.0, 0.0}, {200.0, 0.0}};
    return path;
  }();
  return p;
}

ControlInput make_input(double vx, double yaw, double wz, double v_sp, double heading_sp,
                        double t = 0.0) {
  ControlInput in;
  in.t = t;
  in.dt = 0.05;
  in.state.t = t;
  in.state.valid = true;
  in.state.pose = Pose2{0.0, 0.5, yaw};
  in.state.vx = vx;
  in.state.wz = wz;
  in.state.v_l = vx - 0.5 * wz * 2.5;
  in.state.v_r = vx + 0.5 * wz * 2.5;
  in.setpoints.speed_mps = v_sp;
  in.setpoints.heading = heading_sp;
  in.engaged_gear = Gear::kForward;
  in.path = &reference_path();
  return in;
}

// A grid of ordinary and extreme states and setpoints (unwrapped angles, reverse and very high
// speeds, fast spins), visited in order by one controller so that its memory is exercised too.
std::vector<ControlInput> state_grid() {
  std::vector<ControlInput> grid;
  double t = 0.0;
  for (double vx : {-20.0, -1.0, 0.0, 0.5, 5.0, 30.0}) {
    for (double yaw : {-kPi, -1.0, 0.0, 2.0, kPi}) {
      for (double wz : {-3.0, 0.0, 3.0}) {
        for (double v_sp : {-5.0, 0.0, 0.03, 1.0, 5.0, 100.0}) {
          for (double h : {-10.0, -3.0, 0.0, 1.5, 3.1, 10.0}) {
            grid.push_back(make_input(vx, yaw, wz, v_sp, h, t));
            t += 0.05;
          }
        }
      }
    }
  }
  return grid;
}

// A short drive: accelerating while turning, with a varying heading setpoint.
std::vector<ControlInput> drive_sequence() {
  std::vector<ControlInput> seq;
  for (int k = 0; k < 200; ++k) {
    const double t = 0.05 * k;
    seq.push_back(make_input(0.02 * k, 0.3 * std::sin(0.2 * t), 0.1 * std::cos(0.2 * t), 4.0,
                             0.5 * std::sin(0.1 * t), t));
  }
  return seq;
}

void expect_same(const ControlOutput& a, const ControlOutput& b, const std::string& where) {
  EXPECT_DOUBLE_EQ(a.command.throttle, b.command.throttle) << where;
  EXPECT_DOUBLE_EQ(a.command.brake_l, b.command.brake_l) << where;
  EXPECT_DOUBLE_EQ(a.command.brake_r, b.command.brake_r) << where;
  EXPECT_EQ(a.command.gear, b.command.gear) << where;
  EXPECT_EQ(a.status, b.status) << where;
}

class ControllerConformance : public ::testing::TestWithParam<ControllerCase> {
 protected:
  std::unique_ptr<Controller> make() const { return GetParam().make(); }
};

TEST_P(ControllerConformance, NameMatches) {
  EXPECT_EQ(make()->name(), GetParam().name);
}

TEST_P(ControllerConformance, CommandsAreAlwaysValid) {
  auto c = make();
  size_t k = 0;
  for (const ControlInput& in : state_grid()) {
    const ControlOutput out = c->update(in);
    ASSERT_TRUE(out.command.valid())
        << "input " << k << ": vx " << in.state.vx << " yaw " << in.state.pose.yaw << " wz "
        << in.state.wz << " v_sp " << in.setpoints.speed_mps << " h " << in.setpoints.heading
        << " -> " << out.command.throttle << " " << out.command.brake_l << " "
        << out.command.brake_r;
    ++k;
  }
}

TEST_P(ControllerConformance, ForwardSetpointSelectsForwardGear) {
  auto c = make();
  for (const ControlInput& in : state_grid()) {
    if (in.setpoints.speed_mps < 0.5) continue;  // clearly forward setpoints only
    const ControlOutput out = c->update(in);
    if (out.status == ControlStatus::kOk) {
      EXPECT_EQ(out.command.gear, Gear::kForward)
          << "vx " << in.state.vx << " v_sp " << in.setpoints.speed_mps;
    }
  }
  // From rest, aligned with the heading, a forward setpoint must give forward drive.
  auto fresh = make();
  const ControlOutput out = fresh->update(make_input(0.0, 0.0, 0.0, 3.0, 0.0));
  EXPECT_EQ(out.status, ControlStatus::kOk);
  EXPECT_EQ(out.command.gear, Gear::kForward);
  EXPECT_GT(out.command.throttle, 0.0);
}

TEST_P(ControllerConformance, ABackwardsSetpointNeverDrivesForwards) {
  // Moving forwards or standing in forward gear, told to go backwards: no forward drive (a
  // controller that reverses stops first and asks for reverse; one that cannot, stops).
  for (double vx : {0.0, 1.5}) {
    auto c = make();
    const ControlOutput out = c->update(make_input(vx, kPi, 0.0, -2.0, 0.0));
    EXPECT_TRUE(out.command.gear != Gear::kForward || out.command.throttle == 0.0)
        << "vx " << vx << ": forward gear with throttle " << out.command.throttle;
  }
}

TEST_P(ControllerConformance, BadInputGivesTheSafeCommand) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<std::pair<std::string, ControlInput>> bad;
  const ControlInput good = make_input(2.0, 0.1, 0.05, 3.0, 0.2);
  auto add = [&](const std::string& what, const std::function<void(ControlInput&)>& f) {
    ControlInput in = good;
    f(in);
    bad.emplace_back(what, in);
  };
  add("invalid estimate", [](ControlInput& in) { in.state.valid = false; });
  add("NaN vx", [&](ControlInput& in) { in.state.vx = nan; });
  add("NaN wz", [&](ControlInput& in) { in.state.wz = nan; });
  add("NaN yaw", [&](ControlInput& in) { in.state.pose.yaw = nan; });
  add("NaN speed setpoint", [&](ControlInput& in) { in.setpoints.speed_mps = nan; });
  add("NaN heading setpoint", [&](ControlInput& in) { in.setpoints.heading = nan; });
  add("inf vx", [](ControlInput& in) { in.state.vx = std::numeric_limits<double>::infinity(); });
  add("NaN dt", [&](ControlInput& in) { in.dt = nan; });
  auto c = make();
  for (const auto& [what, in] : bad) {
    // Also after some ordinary steps, so that memory is not an excuse.
    for (int k = 0; k < 5; ++k) c->update(good);
    ControlOutput out;
    EXPECT_NO_THROW(out = c->update(in)) << what;
    EXPECT_EQ(out.status, ControlStatus::kSafeStop) << what;
    EXPECT_EQ(out.command.throttle, 0.0) << what;
    EXPECT_EQ(out.command.brake_l, 1.0) << what;
    EXPECT_EQ(out.command.brake_r, 1.0) << what;
    EXPECT_TRUE(out.command.valid()) << what;
  }
}

TEST_P(ControllerConformance, ResetMatchesAFreshController) {
  auto used = make();
  for (const ControlInput& in : drive_sequence()) used->update(in);
  used->reset();
  auto fresh = make();
  // The same few steps after reset() and on a fresh controller (taken from late in the drive,
  // near the setpoint, so that a saturated command does not hide a left-over integral).
  const std::vector<ControlInput> seq = drive_sequence();
  for (size_t k = 150; k < 155; ++k) {
    expect_same(used->update(seq[k]), fresh->update(seq[k]), "step " + std::to_string(k));
  }
}

TEST_P(ControllerConformance, ResetMakesADifference) {
  // Guards the test above: the drive leaves memory behind that changes the next output.
  auto used = make();
  for (const ControlInput& in : drive_sequence()) used->update(in);
  auto fresh = make();
  const ControlInput in = drive_sequence()[150];
  const ControlOutput a = used->update(in), b = fresh->update(in);
  EXPECT_TRUE(a.command.throttle != b.command.throttle || a.command.brake_l != b.command.brake_l ||
              a.command.brake_r != b.command.brake_r)
      << "no memory after 200 steps: the reset test proves nothing for this controller";
}

TEST_P(ControllerConformance, Deterministic) {
  auto a = make();
  auto b = make();
  const std::vector<ControlInput> seq = drive_sequence();
  for (size_t k = 0; k < seq.size(); ++k) {
    expect_same(a->update(seq[k]), b->update(seq[k]), "step " + std::to_string(k));
  }
  auto c = make();
  auto d = make();
  size_t k = 0;
  for (const ControlInput& in : state_grid()) {
    if (k++ % 7 != 0) continue;  // a thinned grid keeps slow controllers affordable
    expect_same(c->update(in), d->update(in), "grid " + std::to_string(k));
  }
}

// Bumpless transfer: a fresh controller that takes over from another's command continues it.
// The other is the same controller, driven to step 150 of the drive; the newcomer's first
// command may differ from the applied one by the driven controller's own step change plus 10 %
// of the range (the MPC: its rate limits), per channel.
TEST_P(ControllerConformance, TakeOverContinuesTheAppliedCommand) {
  const std::vector<ControlInput> seq = drive_sequence();
  auto driven = make();
  ControlOutput applied;
  for (size_t k = 0; k <= 150; ++k) applied = driven->update(seq[k]);
  const ControlOutput own = driven->update(seq[151]);
  auto incoming = make();
  incoming->take_over(seq[151], applied.command);
  const ControlOutput first = incoming->update(seq[151]);
  const double et = GetParam().takeover_throttle, eb = GetParam().takeover_brake;
  const auto bound = [](double own_next, double applied_v, double extra) {
    return std::abs(own_next - applied_v) + extra;
  };
  const DbwCommand& a = applied.command;
  const DbwCommand& o = own.command;
  EXPECT_LE(std::abs(first.command.throttle - a.throttle), bound(o.throttle, a.throttle, et));
  EXPECT_LE(std::abs(first.command.brake_l - a.brake_l), bound(o.brake_l, a.brake_l, eb));
  EXPECT_LE(std::abs(first.command.brake_r - a.brake_r), bound(o.brake_r, a.brake_r, eb));
  // Guards the bound: started afresh instead, the newcomer jumps beyond it.
  auto fresh = make();
  const ControlOutput cold = fresh->update(seq[151]);
  const bool jumps =
      std::abs(cold.command.throttle - a.throttle) > bound(o.throttle, a.throttle, et) ||
      std::abs(cold.command.brake_l - a.brake_l) > bound(o.brake_l, a.brake_l, eb) ||
      std::abs(cold.command.brake_r - a.brake_r) > bound(o.brake_r, a.brake_r, eb);
  EXPECT_TRUE(jumps) << "a cold start is bumpless here too: the test proves nothing";
}

TEST_P(ControllerConformance, TakeOverOnABadInputOnlyRestarts) {
  const std::vector<ControlInput> seq = drive_sequence();
  auto c = make();
  ControlInput bad = seq[10];
  bad.state.vx = std::numeric_limits<double>::quiet_NaN();
  c->take_over(bad, DbwCommand{0.5, 0.0, 0.0, Gear::kForward});
  DbwCommand invalid{2.0, 0.0, 0.0, Gear::kForward};
  c->take_over(seq[10], invalid);
  auto fresh = make();
  expect_same(c->update(seq[10]), fresh->update(seq[10]), "after refused take-overs");
}

INSTANTIATE_TEST_SUITE_P(Controllers, ControllerConformance, ::testing::ValuesIn(controllers()),
                         [](const ::testing::TestParamInfo<ControllerCase>& info) {
                           return info.param.label;
                         });

}  // namespace
}  // namespace vcm::control
