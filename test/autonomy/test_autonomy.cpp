// Autonomy on hand-written fake devices: this executable links vcm_autonomy and nothing of the
// simulator (a CTest check reads its dynamic dependencies).
#include "vcm/app/autonomy.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>

#include "autonomy/fake_vehicle.hpp"
#include "vcm/core/error.hpp"
#include "vcm/core/units.hpp"

namespace vcm::app {
namespace {

using test::FakeDevices;
using test::FakeVehicle;

constexpr double kDt = 0.05;

Mission straight_east(double length = 80.0) {
  Mission m;
  m.behavior = Behavior::kWaypoints;
  m.waypoints = {{length, 0.0}};
  m.speed_mps = 3.0;
  m.goal_tolerance_m = 2.0;
  return m;
}

struct Rig {
  FakeVehicle car;
  FakeDevices dev{car};
  std::unique_ptr<Autonomy> autonomy;
  Rig(const Mission& m, AutonomyOptions o = {}, const std::string& controller = "rule") {
    o.controller = controller;
    Devices d;
    d.dbw = &dev.dbw;
    d.encoders = &dev.enc;
    d.gnss = &dev.gnss;
    d.imu = &dev.imu;
    autonomy = std::make_unique<Autonomy>(d, VehicleDescription{}, m, Pose2{}, o);
    autonomy->set_obstacles({std::make_shared<GridMap>(400, 100, 0.5, Vec2(-50, -25)), {}});
  }
  // Steps from the current time for `seconds`; calls f(record) after each step.
  template <class F>
  void run(double seconds, F f) {
    const long n = std::lround(seconds / kDt);
    for (long k = 0; k < n; ++k) {
      const double t = std::round(car.t / kDt) * kDt;
      const StepRecord& r = autonomy->step(t);
      if (std::getenv("AUT_DEBUG") && !r.event.empty()) {
        std::printf("%.2f x=%.1f v=%.2f %s | %s\n", t, car.pose.x, car.vx(), r.event.c_str(),
                    r.decision.reason.c_str());
      }
      f(r);
      car.advance(kDt);
    }
  }
  void run(double seconds) {
    run(seconds, [](const StepRecord&) {});
  }
};

TEST(Autonomy, RefusesMissingDevicesAndUnknownNames) {
  FakeVehicle car;
  FakeDevices dev(car);
  Devices d;
  d.dbw = &dev.dbw;
  EXPECT_THROW(Autonomy(d, VehicleDescription{}, straight_east(), Pose2{}, {}),
               std::invalid_argument);
  d.encoders = &dev.enc;
  d.gnss = &dev.gnss;
  d.imu = &dev.imu;
  AutonomyOptions o;
  o.controller = "lqr";
  EXPECT_THROW(Autonomy(d, VehicleDescription{}, straight_east(), Pose2{}, o), ConfigError);
  o = {};
  o.map = MapSource::kPerceived;  // without a laser and a camera
  EXPECT_THROW(Autonomy(d, VehicleDescription{}, straight_east(), Pose2{}, o),
               std::invalid_argument);
}

class AutonomyDrives : public ::testing::TestWithParam<std::string> {};

TEST_P(AutonomyDrives, AStraightMissionDrivesForwardToTheGoal) {
  Rig rig(straight_east(), {}, GetParam());
  bool held_at_start = false, went_auto = false;
  rig.run(60.0, [&](const StepRecord& r) {
    if (r.t == 0.0) held_at_start = r.decision.mode == Mode::kHold && !r.controller_ran;
    went_auto |= r.decision.mode == Mode::kAuto && r.controller_ran;
  });
  EXPECT_TRUE(held_at_start) << "no estimate at t = 0: the supervisor holds";
  EXPECT_TRUE(went_auto);
  EXPECT_GT(rig.car.pose.x, 70.0);
  EXPECT_LT(std::abs(rig.car.pose.y), 2.0);
  EXPECT_EQ(rig.autonomy->last().nav.state, planning::NavState::kDone);
  EXPECT_EQ(rig.autonomy->supervisor().holds(), 0);
}

INSTANTIATE_TEST_SUITE_P(Controllers, AutonomyDrives, ::testing::Values("pid", "rule"));

TEST(Autonomy, AutoIsCappedAtTheSemiAutonomousSpeedLimit) {
  Mission m = straight_east(145.0);  // the map's end: 150 m
  m.speed_mps = 15.0;                // 54 km/h asked
  Rig rig(m);
  const double cap = kSemiAutonomousSpeedLimit - 1.5 * AutonomyOptions().governor_margin_mps;
  double top = 0.0;
  long governed = 0, cruising = 0;
  rig.run(24.0, [&](const StepRecord& r) {
    top = std::max(top, r.guidance.setpoints.speed_mps);
    if (r.t > 12.0) {
      ++cruising;
      governed += r.governed;
    }
  });
  // The setpoint half a governor margin below the throttle cut, so that the controller holds
  // the speed and the governor does not cut it step after step.
  EXPECT_NEAR(top, cap, 1e-9);
  EXPECT_GT(rig.car.vx(), cap - 0.3);
  EXPECT_GT(cruising, 200);
  EXPECT_LE(governed, cruising / 20) << "governed " << governed << " of " << cruising;
}

TEST(Autonomy, AStaleGnssStreamHoldsWithItsReasonAndResumesWhenItReturns) {
  AutonomyOptions o;
  o.supervisor.gnss_max_age_s = 2.0;
  Rig rig(straight_east(140.0), o);
  rig.run(10.0);
  ASSERT_EQ(rig.autonomy->last().decision.mode, Mode::kAuto);
  ASSERT_GT(rig.car.vx(), 1.0);
  rig.car.gnss_on = false;
  std::string reason;
  double held_at = -1.0;
  rig.run(5.0, [&](const StepRecord& r) {
    if (held_at < 0.0 && r.decision.mode == Mode::kHold) {
      held_at = r.t;
      reason = r.decision.reason;
      EXPECT_FALSE(r.controller_ran);
      EXPECT_EQ(r.command.throttle, 0.0);
      EXPECT_EQ(r.command.brake_l, 1.0);
      EXPECT_EQ(r.command.brake_r, 1.0);
      EXPECT_NE(r.event.find("mode AUTO -> HOLD"), std::string::npos) << r.event;
    }
  });
  // Held once the newest fix is older than the limit (fixes every 0.1 s, steps every 0.05 s).
  EXPECT_NEAR(held_at, 10.0 + 2.0, 0.2);
  EXPECT_NE(reason.find("GNSS stale"), std::string::npos) << reason;
  EXPECT_EQ(rig.autonomy->supervisor().holds(), 1);
  EXPECT_LT(std::abs(rig.car.vx()), 0.05);  // stopped
  rig.car.gnss_on = true;
  const double x0 = rig.car.pose.x;
  rig.run(10.0);
  EXPECT_EQ(rig.autonomy->last().decision.mode, Mode::kAuto);
  EXPECT_GT(rig.car.pose.x, x0 + 5.0);
}

TEST(Autonomy, WithoutAutoResumeOnlyTheOperatorLeavesTheHold) {
  AutonomyOptions o;
  o.supervisor.gnss_max_age_s = 2.0;
  o.supervisor.auto_resume = false;
  Rig rig(straight_east(140.0), o);
  rig.run(6.0);
  ASSERT_EQ(rig.autonomy->last().decision.mode, Mode::kAuto);
  rig.car.gnss_on = false;
  rig.run(4.0);
  rig.car.gnss_on = true;
  rig.run(4.0);
  EXPECT_EQ(rig.autonomy->last().decision.mode, Mode::kHold);
  EXPECT_NE(rig.autonomy->last().decision.reason.find("the operator picks"), std::string::npos);
  ASSERT_TRUE(rig.autonomy->supervisor().request_mode(Mode::kAuto));
  rig.run(4.0);
  EXPECT_EQ(rig.autonomy->last().decision.mode, Mode::kAuto);
}

TEST(Autonomy, SilentEncodersHoldTheVehicle) {
  Rig rig(straight_east(140.0));
  rig.run(8.0);
  rig.car.encoders_on = false;
  std::string reason;
  rig.run(3.0, [&](const StepRecord& r) {
    if (reason.empty() && r.decision.mode == Mode::kHold) reason = r.decision.reason;
  });
  EXPECT_FALSE(reason.empty());
  EXPECT_NE(reason.find("encoders"), std::string::npos) << reason;
  EXPECT_LT(std::abs(rig.car.vx()), 0.05);
}

TEST(Autonomy, FixesFromTheFutureAreRefusedAndCounted) {
  Rig rig(straight_east(140.0));
  rig.run(5.0);
  rig.car.gnss_from_future = true;
  bool logged = false;
  rig.run(3.0, [&](const StepRecord& r) {
    logged |= r.event.find("refused: time of validity") != std::string::npos;
  });
  EXPECT_TRUE(logged);
  EXPECT_GT(rig.autonomy->supervisor().invalid_messages(), 20);
}

TEST(Autonomy, ALatchedExceptionHoldsThenTheMissionResumes) {
  // The goal lies behind the vehicle and its steering does not work: the orientation error stays
  // beyond 135 degrees, the rule controller's EXCEPTION latches after 10 s. The supervisor holds,
  // resets the controller once the vehicle stands, and the mission goes on: with the steering
  // repaired it reaches the goal.
  Mission m;
  m.behavior = Behavior::kPoint;
  m.waypoints = {{-40.0, 0.5}};
  m.speed_mps = 3.0;
  m.goal_tolerance_m = 2.0;
  Rig rig(m);
  rig.car.steering_works = false;
  bool latched = false, held_for_fault = false, resumed = false;
  rig.run(25.0, [&](const StepRecord& r) {
    latched |= r.control.reason.find("EXCEPTION persisted") != std::string::npos;
    if (r.decision.mode == Mode::kHold &&
        r.decision.reason.find("controller fault") != std::string::npos) {
      held_for_fault = true;
    }
    if (held_for_fault && r.decision.mode == Mode::kAuto && r.decision.restart_controller) {
      resumed = true;
    }
  });
  EXPECT_TRUE(latched);
  EXPECT_TRUE(held_for_fault);
  EXPECT_TRUE(resumed);
  EXPECT_FALSE(rig.autonomy->controller().fault()) << "reset on resuming";
  rig.car.steering_works = true;
  rig.run(60.0);
  EXPECT_EQ(rig.autonomy->last().nav.state, planning::NavState::kDone);
  EXPECT_LT((Vec2(rig.car.pose.x, rig.car.pose.y) - Vec2(-40.0, 0.5)).norm(), 3.0);
}

TEST(Autonomy, NoPathHoldsAndTheControllerDoesNotRun) {
  Rig rig(straight_east(60.0));
  rig.run(3.0);
  auto walled = std::make_shared<GridMap>(400, 100, 0.5, Vec2(-50, -25));
  walled->fill_polygon({{30, -25}, {31, -25}, {31, 25}, {30, 25}});
  rig.autonomy->set_obstacles({walled, {}});
  bool held = false;
  rig.run(6.0, [&](const StepRecord& r) {
    if (r.decision.mode == Mode::kHold) {
      held = true;
      EXPECT_FALSE(r.controller_ran);
      EXPECT_NE(r.decision.reason.find("no safe path"), std::string::npos) << r.decision.reason;
    }
  });
  EXPECT_TRUE(held);
  EXPECT_LT(rig.car.pose.x, 30.0 - 3.6);
}

}  // namespace
}  // namespace vcm::app

namespace vcm::app {
namespace {

// An estimator whose filter blows up again and again: lost, whatever it is given, until it has
// been reset `heals_after` times.
class BlowingEstimator final : public estimation::Estimator {
 public:
  explicit BlowingEstimator(int heals_after) : heals_after_(heals_after) {}
  std::string name() const override { return "blowing"; }
  void add(const EncoderReading&) override {}
  void add(const GnssFix& f) override { fix_ = f; }
  void add(const ImuReading&) override {}
  void update(double t) override { t_ = t; }
  VehicleState estimate() const override {
    VehicleState s;
    s.t = t_;
    s.pose = Pose2{fix_.x, fix_.y, 0.0};
    s.valid = status() == estimation::EstimatorStatus::kOk;
    return s;
  }
  estimation::EstimatorStatus status() const override {
    return resets_ >= heals_after_ ? estimation::EstimatorStatus::kOk
                                   : estimation::EstimatorStatus::kLost;
  }
  std::string status_reason() const override {
    return resets_ >= heals_after_ ? "" : "covariance or state not finite";
  }
  void reset() override { ++resets_; }
  int resets() const { return resets_; }

 private:
  int heals_after_;
  int resets_ = 0;
  GnssFix fix_;
  double t_ = 0.0;
};

TEST(Autonomy, AnEstimateLostAgainDuringItsRecoveryIsResetAgain) {
  FakeVehicle car;
  FakeDevices dev(car);
  Devices d{&dev.dbw, &dev.enc, &dev.gnss, &dev.imu, nullptr, nullptr};
  auto est = std::make_unique<BlowingEstimator>(3);
  const BlowingEstimator* e = est.get();
  AutonomyOptions o;
  o.estimate_retry_s = 2.0;
  Autonomy a(d, VehicleDescription{}, straight_east(60.0), Pose2{}, o, std::move(est));
  a.set_obstacles({std::make_shared<GridMap>(400, 100, 0.5, Vec2(-50, -25)), {}});
  int again = 0;
  bool drove = false;
  for (int k = 0; k < 200; ++k) {  // 10 s
    const StepRecord& r = a.step(k * kDt);
    again += r.event.find("estimate still lost") != std::string::npos;
    drove |= r.controller_ran;
    car.advance(kDt);
  }
  EXPECT_EQ(e->resets(), 3);  // the first loss, then every 2 s until it heals
  EXPECT_EQ(again, 2);
  EXPECT_TRUE(drove) << "healed after its third reset, the mission went on";
}

// The vehicle with an operator station, waiting in MANUAL; the operator's teleop fed each step.
struct TeleopRig : Rig {
  static AutonomyOptions options() {
    AutonomyOptions o;
    o.supervisor.teleop_enabled = true;
    o.supervisor.auto_resume = false;
    o.start_mode = Mode::kManual;
    return o;
  }
  explicit TeleopRig(const Mission& m) : Rig(m, options()) {}
  double drive = 0.0, turn = 0.0;
  bool sending = true;
  template <class F>
  void drive_for(double seconds, F f) {
    run(seconds, [&](const StepRecord& r) {
      OperatorInput in;
      in.drive = drive;
      in.turn = turn;
      if (sending)
        in.teleop_t = r.t;
      else
        in.teleop_t = last_sent;
      if (sending) last_sent = r.t;
      autonomy->set_operator(in);
      f(r);
    });
  }
  double last_sent = -1e9;
};

TEST(Autonomy, TeleopFullForwardIsGovernedAtSixtyKmh) {
  TeleopRig rig(straight_east(2000.0));
  // A vehicle that would go faster than the mode allows, still accelerating at 2.4 m/s^2 at the
  // limit (the 15-tonne vehicle: under 1).
  rig.car.top_speed = 20.0;
  rig.drive_for(1.0, [](const StepRecord&) {});
  std::string why;
  ASSERT_TRUE(rig.autonomy->supervisor().request_mode(Mode::kTeleop, &why)) << why;
  rig.drive = 1.0;
  double top = 0.0, sp_top = 0.0;
  long governed = 0;
  rig.drive_for(30.0, [&](const StepRecord& r) {
    top = std::max(top, rig.car.vx());
    sp_top = std::max(sp_top, r.guidance.setpoints.speed_mps);
    governed += r.governed;
    EXPECT_NE(r.decision.mode, Mode::kHold) << r.decision.reason;
  });
  EXPECT_NEAR(sp_top, kTeleopSpeedLimit, 1e-9) << "full drive asks for the mode's limit";
  EXPECT_LE(top, kTeleopSpeedLimit) << "the true speed at or below 60 km/h";
  EXPECT_GT(top, kTeleopSpeedLimit - 1.0) << "and near it";
  EXPECT_GT(governed, 0);
}

TEST(Autonomy, TeleopTurnsLeftForAPositiveTurnAndHoldsTheHeadingWhenLetGo) {
  TeleopRig rig(straight_east(2000.0));
  rig.drive_for(1.0, [](const StepRecord&) {});
  ASSERT_TRUE(rig.autonomy->supervisor().request_mode(Mode::kTeleop));
  rig.drive = 0.3;  // 18 km/h
  rig.drive_for(8.0, [](const StepRecord&) {});
  const double yaw0 = rig.car.pose.yaw;
  rig.turn = 1.0;
  rig.drive_for(3.0, [](const StepRecord&) {});
  const double turned = wrap_angle(rig.car.pose.yaw - yaw0);
  EXPECT_GT(turned, 0.3) << "left, at up to 0.5 rad/s for 3 s";
  EXPECT_LT(turned, 1.5 + 0.2);
  rig.turn = 0.0;
  rig.drive_for(1.0, [](const StepRecord&) {});  // the turn let go: it settles
  const double yaw1 = rig.car.pose.yaw;
  rig.drive_for(5.0, [](const StepRecord&) {});
  EXPECT_LT(std::abs(wrap_angle(rig.car.pose.yaw - yaw1)), deg_to_rad(5.0)) << "heading held";
}

TEST(Autonomy, TeleopWithoutCommandsFor500msHolds) {
  TeleopRig rig(straight_east(2000.0));
  rig.drive_for(1.0, [](const StepRecord&) {});
  ASSERT_TRUE(rig.autonomy->supervisor().request_mode(Mode::kTeleop));
  rig.drive = 0.5;
  rig.drive_for(5.0, [](const StepRecord&) {});
  ASSERT_EQ(rig.autonomy->supervisor().mode(), Mode::kTeleop);
  rig.sending = false;
  const double stop_t = rig.last_sent;
  double hold_t = -1.0;
  rig.drive_for(6.0, [&](const StepRecord& r) {
    if (hold_t < 0.0 && r.decision.mode == Mode::kHold) hold_t = r.t;
  });
  ASSERT_GT(hold_t, 0.0);
  EXPECT_GT(hold_t - stop_t, 0.5 - 1e-9);
  EXPECT_LE(hold_t - stop_t, 0.5 + kDt + 1e-9);
  EXPECT_LT(std::abs(rig.car.vx()), 0.1) << "stopped and held";
  EXPECT_EQ(rig.autonomy->supervisor().mode(), Mode::kHold) << "until the operator chooses";
}

TEST(Autonomy, TeleopBackwardsReversesAndKeepsTheHeading) {
  TeleopRig rig(straight_east(2000.0));
  rig.car.reverse_works = true;
  rig.drive_for(1.0, [](const StepRecord&) {});
  ASSERT_TRUE(rig.autonomy->supervisor().request_mode(Mode::kTeleop));
  rig.drive = -0.2;  // 12 km/h backwards
  bool exception = false;
  rig.drive_for(10.0, [&](const StepRecord& r) {
    exception |= r.control.status == control::ControlStatus::kException;
  });
  EXPECT_FALSE(exception);
  EXPECT_LT(rig.car.vx(), -1.0) << "backwards";
  EXPECT_EQ(rig.car.gear, Gear::kReverse);
  EXPECT_LT(std::abs(wrap_angle(rig.car.pose.yaw)), deg_to_rad(5.0)) << "the heading held";
}

}  // namespace
}  // namespace vcm::app
