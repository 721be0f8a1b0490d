// The drive-by-wire unit's logic: states, watchdog, enable sequence, counters, override, reports.
#include "vcm/drivers/dbw_unit.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

namespace vcm::drivers::dbw {
namespace {

CanFrame cmd(uint8_t counter, double throttle = 0.0, double brake_l = 0.0, double brake_r = 0.0,
             Gear gear = Gear::kForward) {
  return encode(Command{throttle, brake_l, brake_r, gear, counter});
}
CanFrame en(uint8_t counter) {
  return encode(Enable{counter});
}
CanFrame dis(uint8_t counter) {
  return encode(Disable{counter});
}

void expect_cmd(const DbwCommand& c, double throttle, double brake_l, double brake_r, Gear gear) {
  EXPECT_DOUBLE_EQ(c.throttle, throttle);
  EXPECT_DOUBLE_EQ(c.brake_l, brake_l);
  EXPECT_DOUBLE_EQ(c.brake_r, brake_r);
  EXPECT_EQ(c.gear, gear);
}

void expect_safe_stop(const DbwCommand& c) {
  EXPECT_EQ(c.throttle, 0.0);
  EXPECT_EQ(c.brake_l, 1.0);
  EXPECT_EQ(c.brake_r, 1.0);
}

Report decoded_report(const CanFrame& f) {
  const Decoded d = decode(f);
  EXPECT_EQ(d.status, DecodeStatus::kOk) << d.reason;
  EXPECT_EQ(f.id, kReportId);
  return std::get<Report>(d.message);
}

UnitOptions distinct_options() {
  UnitOptions o;
  o.released_brake = 0.8;  // tells the parking brake from a full brake
  return o;
}

TEST(DbwUnit, StateNames) {
  EXPECT_STREQ(to_string(UnitState::kDisabled), "disabled");
  EXPECT_STREQ(to_string(UnitState::kEnabled), "enabled");
  EXPECT_STREQ(to_string(UnitState::kFault), "fault");
  EXPECT_STREQ(to_string(UnitState::kOverride), "override");
}

TEST(DbwUnit, StartsDisabledHoldingTheParkingBrake) {
  Unit u(distinct_options());
  EXPECT_EQ(u.state(), UnitState::kDisabled);
  EXPECT_EQ(u.fault(), FaultCode::kNone);
  expect_cmd(u.applied(), 0.0, 0.8, 0.8, Gear::kNeutral);
  EXPECT_TRUE(std::isinf(u.command_age(0.0)));
  EXPECT_EQ(u.counters().applied, 0);
  EXPECT_EQ(u.counters().rejected, 0);
  EXPECT_EQ(u.take_events(), "");
}

TEST(DbwUnit, EnableAppliesSafeStopUntilTheFirstCommand) {
  Unit u(distinct_options());
  std::string why = "stale";
  EXPECT_EQ(u.receive(en(3), 1.0, &why), FrameResult::kApplied);
  EXPECT_EQ(why, "");
  EXPECT_EQ(u.state(), UnitState::kEnabled);
  expect_safe_stop(u.applied());
  EXPECT_NEAR(u.command_age(1.05), 0.05, 1e-12);
  EXPECT_EQ(u.counters().enables, 1);
  EXPECT_EQ(u.counters().applied, 1);
  EXPECT_EQ(u.take_events(), "enable: enabled (safe stop until the first command)");
  EXPECT_EQ(u.take_events(), "");

  EXPECT_EQ(u.receive(cmd(11, 0.25, 0.1, 0.2, Gear::kReverse), 1.01), FrameResult::kApplied);
  expect_cmd(u.applied(), 0.25, 0.1, 0.2, Gear::kReverse);
  EXPECT_NEAR(u.command_age(1.02), 0.01, 1e-12);
  EXPECT_EQ(u.counters().applied, 2);
}

TEST(DbwUnit, WatchdogTripsAtTheTimeoutNotBefore) {
  Unit u;
  ASSERT_EQ(u.receive(en(0), 0.0), FrameResult::kApplied);
  const double t0 = 0.0123;
  ASSERT_EQ(u.receive(cmd(1, 0.3, 0.0, 0.0), t0), FrameResult::kApplied);
  u.take_events();
  u.tick(t0 + 0.099);
  EXPECT_EQ(u.state(), UnitState::kEnabled);
  EXPECT_EQ(u.counters().watchdog_trips, 0);
  EXPECT_EQ(u.take_events(), "");
  u.tick(t0 + 0.1);
  EXPECT_EQ(u.state(), UnitState::kFault);
  EXPECT_EQ(u.fault(), FaultCode::kCommandTimeout);
  EXPECT_EQ(u.counters().watchdog_trips, 1);
  EXPECT_EQ(u.counters().faults, 1);
  expect_safe_stop(u.applied());
  EXPECT_EQ(u.take_events(), "watchdog: no valid command for 100 ms: fault (command timeout)");
  u.tick(t0 + 0.2);
  EXPECT_EQ(u.counters().watchdog_trips, 1) << "a latched fault does not trip again";
}

TEST(DbwUnit, WatchdogAtOneKilohertzTripsOnTheHundredthTick) {
  Unit u;
  ASSERT_EQ(u.receive(en(0), 0.0), FrameResult::kApplied);
  ASSERT_EQ(u.receive(cmd(1), 0.0), FrameResult::kApplied);
  for (int i = 1; i < 100; ++i) {
    u.tick(i * 0.001);
    ASSERT_EQ(u.state(), UnitState::kEnabled) << "tick " << i;
  }
  u.tick(100 * 0.001);
  EXPECT_EQ(u.state(), UnitState::kFault);
}

TEST(DbwUnit, WatchdogEventPrintsTheConfiguredTime) {
  UnitOptions o;
  o.watchdog_s = 0.25;
  Unit u(o);
  ASSERT_EQ(u.receive(en(0), 0.0), FrameResult::kApplied);
  u.take_events();
  u.tick(0.249);
  EXPECT_EQ(u.state(), UnitState::kEnabled);
  u.tick(0.25);
  EXPECT_EQ(u.take_events(), "watchdog: no valid command for 250 ms: fault (command timeout)");
}

TEST(DbwUnit, WatchdogStartsAtTheEnable) {
  Unit u;
  ASSERT_EQ(u.receive(en(0), 2.0), FrameResult::kApplied);
  u.tick(2.099);
  EXPECT_EQ(u.state(), UnitState::kEnabled);
  expect_safe_stop(u.applied());
  u.tick(2.1);
  EXPECT_EQ(u.state(), UnitState::kFault);
}

TEST(DbwUnit, CommandsKeepTheWatchdogFed) {
  Unit u;
  ASSERT_EQ(u.receive(en(0), 0.0), FrameResult::kApplied);
  uint8_t c = 0;
  for (int ms = 0; ms <= 2000; ++ms) {
    const double t = ms * 0.001;
    if (ms % 50 == 0) {
      c = static_cast<uint8_t>((c + 1) & 0x0f);
      ASSERT_EQ(u.receive(cmd(c, 0.2), t), FrameResult::kApplied);
    }
    u.tick(t);
    ASSERT_EQ(u.state(), UnitState::kEnabled) << t;
    ASSERT_LT(u.command_age(t), 0.1);
  }
  EXPECT_EQ(u.counters().applied, 1 + 41);
}

TEST(DbwUnit, LateCommandDoesNotRescueTheWatchdog) {
  Unit u;
  ASSERT_EQ(u.receive(en(0), 0.0), FrameResult::kApplied);
  ASSERT_EQ(u.receive(cmd(1), 0.0), FrameResult::kApplied);
  u.tick(0.099);
  // No tick at the deadline: the command arriving at it finds the unit faulted.
  EXPECT_EQ(u.receive(cmd(2, 0.4), 0.1), FrameResult::kIgnored);
  EXPECT_EQ(u.state(), UnitState::kFault);
  expect_safe_stop(u.applied());
}

TEST(DbwUnit, FaultIsLatchedUntilADisable) {
  Unit u;
  ASSERT_EQ(u.receive(en(0), 0.0), FrameResult::kApplied);
  ASSERT_EQ(u.receive(cmd(1, 0.5), 0.0), FrameResult::kApplied);
  u.tick(0.1);
  ASSERT_EQ(u.state(), UnitState::kFault);
  u.take_events();

  // Commands do not clear it: ignored, safe stop stays.
  EXPECT_EQ(u.receive(cmd(2, 0.0), 0.2), FrameResult::kIgnored);
  EXPECT_EQ(u.counters().ignored, 1);
  u.tick(5.0);
  EXPECT_EQ(u.state(), UnitState::kFault);
  expect_safe_stop(u.applied());

  std::string why;
  EXPECT_EQ(u.receive(en(1), 5.0, &why), FrameResult::kRefused);
  EXPECT_EQ(why, "fault stands (command timeout): disable first");
  EXPECT_EQ(u.counters().refused, 1);
  EXPECT_EQ(u.state(), UnitState::kFault);
  EXPECT_EQ(u.take_events(), "enable refused: fault stands (command timeout): disable first");

  EXPECT_EQ(u.receive(dis(2), 5.1), FrameResult::kApplied);
  EXPECT_EQ(u.state(), UnitState::kDisabled);
  EXPECT_EQ(u.fault(), FaultCode::kNone);
  EXPECT_EQ(u.take_events(), "disable: fault (command timeout) cleared: disabled");

  // Zero throttle asked since the disable (none at all): the enable is taken.
  EXPECT_EQ(u.receive(en(3), 5.2), FrameResult::kApplied);
  EXPECT_EQ(u.state(), UnitState::kEnabled);
  EXPECT_EQ(u.counters().enables, 2);
}

TEST(DbwUnit, EnableAfterAFaultRefusedWhileThrottleAsked) {
  Unit u;
  ASSERT_EQ(u.receive(en(0), 0.0), FrameResult::kApplied);
  u.tick(0.1);
  ASSERT_EQ(u.state(), UnitState::kFault);
  ASSERT_EQ(u.receive(dis(1), 0.2), FrameResult::kApplied);
  ASSERT_EQ(u.receive(cmd(5, 0.3), 0.21), FrameResult::kIgnored);
  std::string why;
  EXPECT_EQ(u.receive(en(2), 0.22, &why), FrameResult::kRefused);
  EXPECT_EQ(why, "the last command asked throttle: send zero first");
  EXPECT_EQ(u.state(), UnitState::kDisabled);
  ASSERT_EQ(u.receive(cmd(6, 0.0), 0.23), FrameResult::kIgnored);
  EXPECT_EQ(u.receive(en(3), 0.24), FrameResult::kApplied);
  EXPECT_EQ(u.state(), UnitState::kEnabled);
  EXPECT_EQ(u.counters().refused, 1);
}

TEST(DbwUnit, DisableForgetsTheThrottleAsked) {
  Unit u;
  ASSERT_EQ(u.receive(cmd(0, 0.4, 0.0, 0.0, Gear::kReverse), 0.0), FrameResult::kIgnored);
  EXPECT_EQ(u.applied().gear, Gear::kNeutral) << "an ignored command does not shift";
  EXPECT_EQ(u.receive(en(0), 0.01), FrameResult::kRefused);
  ASSERT_EQ(u.receive(dis(1), 0.02), FrameResult::kApplied);
  EXPECT_EQ(u.receive(en(2), 0.03), FrameResult::kApplied);
  EXPECT_EQ(u.applied().gear, Gear::kNeutral);
  expect_safe_stop(u.applied());
}

TEST(DbwUnit, EnableWhileEnabledIsRefusedAndDoesNotFeedTheWatchdog) {
  Unit u;
  ASSERT_EQ(u.receive(en(0), 0.0), FrameResult::kApplied);
  ASSERT_EQ(u.receive(cmd(4, 0.0, 0.3, 0.3), 0.0), FrameResult::kApplied);
  std::string why;
  EXPECT_EQ(u.receive(en(1), 0.05, &why), FrameResult::kRefused);
  EXPECT_EQ(why, "already enabled");
  expect_cmd(u.applied(), 0.0, 0.3, 0.3, Gear::kForward);
  EXPECT_EQ(u.receive(cmd(4), 0.06), FrameResult::kRejected) << "the command counter stays";
  u.tick(0.1);
  EXPECT_EQ(u.state(), UnitState::kFault);
}

TEST(DbwUnit, FirstControlFrameTakenWithAnyCounter) {
  for (int c = 0; c < 16; ++c) {
    Unit u;
    EXPECT_EQ(u.receive(en(static_cast<uint8_t>(c)), 0.0), FrameResult::kApplied) << c;
  }
  Unit u;
  EXPECT_EQ(u.receive(dis(9), 0.0), FrameResult::kApplied);
  EXPECT_EQ(u.receive(en(9), 0.0), FrameResult::kRejected) << "the disable set the sequence";
  EXPECT_EQ(u.receive(en(10), 0.0), FrameResult::kApplied);
}

TEST(DbwUnit, ReplayedEnableDoesNotReEnable) {
  Unit u;
  ASSERT_EQ(u.receive(en(1), 0.0), FrameResult::kApplied);
  ASSERT_EQ(u.receive(dis(2), 0.01), FrameResult::kApplied);
  std::string why;
  EXPECT_EQ(u.receive(en(1), 0.02, &why), FrameResult::kRejected);
  EXPECT_EQ(why, "enable counter 1 did not advance from 2");
  EXPECT_EQ(u.receive(en(2), 0.03), FrameResult::kRejected);
  EXPECT_EQ(u.state(), UnitState::kDisabled);
  EXPECT_EQ(u.counters().rejected_counter, 2);
  EXPECT_EQ(u.counters().rejected, 2);
  EXPECT_EQ(u.counters().enables, 1);
  EXPECT_EQ(u.receive(en(3), 0.04), FrameResult::kApplied);
  EXPECT_EQ(u.counters().enables, 2);
}

TEST(DbwUnit, StaleDisableIsAppliedButDoesNotReopenTheSequence) {
  Unit u;
  ASSERT_EQ(u.receive(en(4), 0.0), FrameResult::kApplied);
  ASSERT_EQ(u.receive(dis(5), 0.01), FrameResult::kApplied);
  ASSERT_EQ(u.receive(en(6), 0.02), FrameResult::kApplied);
  // A replay of the old disable: it is safe, so it is carried out...
  EXPECT_EQ(u.receive(dis(5), 0.03), FrameResult::kApplied);
  EXPECT_EQ(u.state(), UnitState::kDisabled);
  // ...but the replayed enable that followed it must not pass.
  EXPECT_EQ(u.receive(en(6), 0.04), FrameResult::kRejected);
  EXPECT_EQ(u.state(), UnitState::kDisabled);
  EXPECT_EQ(u.receive(en(7), 0.05), FrameResult::kApplied);
}

TEST(DbwUnit, DisableAlwaysAppliedFromEveryState) {
  UnitOptions o = distinct_options();
  {
    Unit u(o);
    ASSERT_EQ(u.receive(en(0), 0.0), FrameResult::kApplied);
    ASSERT_EQ(u.receive(cmd(0, 0.3), 0.0), FrameResult::kApplied);
    u.take_events();
    EXPECT_EQ(u.receive(dis(0), 0.01), FrameResult::kApplied) << "even a non-advanced counter";
    EXPECT_EQ(u.state(), UnitState::kDisabled);
    expect_cmd(u.applied(), 0.0, 0.8, 0.8, Gear::kForward);
    EXPECT_EQ(u.take_events(), "disable: enabled -> disabled");
  }
  {
    Unit u(o);
    ASSERT_EQ(u.receive(en(0), 0.0), FrameResult::kApplied);
    u.tick(0.0, {0.0, 0.5, 0.0});
    ASSERT_EQ(u.receive(cmd(0), 0.05), FrameResult::kApplied);
    u.tick(0.1, {0.0, 0.5, 0.0});
    ASSERT_EQ(u.state(), UnitState::kOverride);
    EXPECT_EQ(u.receive(dis(1), 0.1), FrameResult::kApplied);
    EXPECT_EQ(u.state(), UnitState::kDisabled);
    // Released: the driver still drives.
    expect_cmd(u.applied(), 0.0, 0.5, 0.0, Gear::kForward);
  }
  {
    Unit u(o);
    EXPECT_EQ(u.receive(dis(0), 0.0), FrameResult::kApplied);
    EXPECT_EQ(u.state(), UnitState::kDisabled);
    EXPECT_EQ(u.take_events(), "");
  }
}

TEST(DbwUnit, CommandReplayStaleAndReorderedRejected) {
  Unit u;
  ASSERT_EQ(u.receive(en(0), 0.0), FrameResult::kApplied);
  ASSERT_EQ(u.receive(cmd(3, 0.1), 0.0), FrameResult::kApplied);
  std::string why;
  EXPECT_EQ(u.receive(cmd(3, 0.9), 0.01, &why), FrameResult::kRejected);  // replay
  EXPECT_EQ(why, "command counter 3 did not advance from 3");
  EXPECT_EQ(u.receive(cmd(2, 0.9), 0.02), FrameResult::kRejected);  // stale
  EXPECT_EQ(u.receive(cmd(5, 0.2, 0.1, 0.1), 0.05), FrameResult::kApplied);
  EXPECT_EQ(u.receive(cmd(4, 0.9), 0.06), FrameResult::kRejected);  // reordered
  expect_cmd(u.applied(), 0.2, 0.1, 0.1, Gear::kForward);
  EXPECT_EQ(u.counters().rejected_counter, 3);
  EXPECT_EQ(u.counters().rejected, 3);
  EXPECT_EQ(u.counters().applied, 3);
  // Rejected commands do not feed the watchdog.
  EXPECT_EQ(u.receive(cmd(5, 0.2), 0.14), FrameResult::kRejected);
  u.tick(0.149);
  EXPECT_EQ(u.state(), UnitState::kEnabled);
  u.tick(0.15);
  EXPECT_EQ(u.state(), UnitState::kFault);
}

TEST(DbwUnit, CounterSevenAheadAcceptedEightAheadRejected) {
  Unit u;
  ASSERT_EQ(u.receive(en(0), 0.0), FrameResult::kApplied);
  ASSERT_EQ(u.receive(cmd(14), 0.0), FrameResult::kApplied);
  EXPECT_EQ(u.receive(cmd(5, 0.1), 0.01), FrameResult::kApplied);    // 14 + 7, wrapped
  EXPECT_EQ(u.receive(cmd(13, 0.2), 0.02), FrameResult::kRejected);  // 5 + 8
  EXPECT_DOUBLE_EQ(u.applied().throttle, 0.1);
  EXPECT_EQ(u.receive(cmd(6, 0.3), 0.03), FrameResult::kApplied);  // 5 + 1
  EXPECT_EQ(u.receive(cmd(15), 0.04), FrameResult::kRejected);     // 6 + 9
  EXPECT_EQ(u.receive(cmd(13), 0.05), FrameResult::kApplied);      // 6 + 7
  EXPECT_EQ(u.receive(cmd(0), 0.06), FrameResult::kApplied);       // 13 + 3, wrapped
  EXPECT_EQ(u.counters().rejected_counter, 2);
}

TEST(DbwUnit, AFreshSequenceAfterABurstOfLossesIsTakenUpAtItsSecondFrame) {
  Unit u;
  ASSERT_EQ(u.receive(en(0), 0.0), FrameResult::kApplied);
  ASSERT_EQ(u.receive(cmd(3, 0.1), 0.001), FrameResult::kApplied);
  // 8 frames lost (4..11): 12 is 9 ahead, out of the window; 13 follows it: taken up.
  EXPECT_EQ(u.receive(cmd(12, 0.2), 0.002), FrameResult::kRejected);
  EXPECT_EQ(u.receive(cmd(13, 0.3), 0.003), FrameResult::kApplied);
  EXPECT_EQ(u.counters().resyncs, 1);
  EXPECT_DOUBLE_EQ(u.applied().throttle, 0.3);
  EXPECT_EQ(u.receive(cmd(14, 0.4), 0.004), FrameResult::kApplied);
  EXPECT_EQ(u.counters().resyncs, 1);
}

TEST(DbwUnit, AReorderedFrameThenAReplayOfTheLastIsNotASequence) {
  Unit u;
  ASSERT_EQ(u.receive(en(0), 0.0), FrameResult::kApplied);
  ASSERT_EQ(u.receive(cmd(4, 0.1), 0.001), FrameResult::kApplied);
  ASSERT_EQ(u.receive(cmd(6, 0.2), 0.002), FrameResult::kApplied);
  EXPECT_EQ(u.receive(cmd(5, 0.9), 0.003), FrameResult::kRejected);  // late: one behind
  EXPECT_EQ(u.receive(cmd(6, 0.9), 0.004), FrameResult::kRejected);  // the last one again
  EXPECT_EQ(u.receive(cmd(7, 0.3), 0.005), FrameResult::kApplied);
  EXPECT_EQ(u.counters().resyncs, 0);
  EXPECT_EQ(u.counters().rejected_counter, 2);
  EXPECT_DOUBLE_EQ(u.applied().throttle, 0.3);
}

TEST(DbwUnit, FirstCommandAfterEachEnableTakenWithAnyCounter) {
  Unit u;
  ASSERT_EQ(u.receive(en(0), 0.0), FrameResult::kApplied);
  ASSERT_EQ(u.receive(cmd(4), 0.0), FrameResult::kApplied);
  ASSERT_EQ(u.receive(dis(1), 0.01), FrameResult::kApplied);
  ASSERT_EQ(u.receive(en(2), 0.02), FrameResult::kApplied);
  EXPECT_EQ(u.receive(cmd(4, 0.0, 0.4, 0.4), 0.03), FrameResult::kApplied);
  expect_cmd(u.applied(), 0.0, 0.4, 0.4, Gear::kForward);
  EXPECT_EQ(u.receive(cmd(4), 0.04), FrameResult::kRejected);
}

TEST(DbwUnit, CommandIgnoredWhileDisabledWithAnyCounter) {
  Unit u(distinct_options());
  for (int c : {5, 5, 2, 9}) {
    EXPECT_EQ(u.receive(cmd(static_cast<uint8_t>(c), 0.0, 0.1, 0.1), 0.0), FrameResult::kIgnored);
  }
  EXPECT_EQ(u.counters().ignored, 4);
  EXPECT_EQ(u.counters().rejected, 0);
  EXPECT_EQ(u.counters().applied, 0);
  expect_cmd(u.applied(), 0.0, 0.8, 0.8, Gear::kNeutral);  // an ignored command does not shift
}

TEST(DbwUnit, CorruptedAndForeignFramesRejectedAndNothingApplied) {
  Unit u;
  ASSERT_EQ(u.receive(en(0), 0.0), FrameResult::kApplied);
  ASSERT_EQ(u.receive(cmd(1, 0.2, 0.3, 0.4), 0.0), FrameResult::kApplied);
  const DbwCommand before = u.applied();
  std::string why;

  CanFrame bad_crc = cmd(2, 0.9, 0.0, 0.0);
  bad_crc.data[0] ^= 0x01;
  EXPECT_EQ(u.receive(bad_crc, 0.01, &why), FrameResult::kRejected);
  EXPECT_EQ(why, "bad checksum: CRC-8 does not match");

  CanFrame foreign = cmd(2, 0.9);
  foreign.id = 0x123;
  EXPECT_EQ(u.receive(foreign, 0.02, &why), FrameResult::kRejected);
  EXPECT_EQ(why, "foreign id: id 0x123 is not a drive-by-wire frame");

  CanFrame short_frame = cmd(2, 0.9);
  short_frame.dlc = 7;
  EXPECT_EQ(u.receive(short_frame, 0.03), FrameResult::kRejected);

  CanFrame over = cmd(2, 0.9);
  over.data[0] = 0x11;  // throttle 10001 / 10000
  over.data[1] = 0x27;
  over.data[7] = checksum(over.id, over.data);
  EXPECT_EQ(u.receive(over, 0.04), FrameResult::kRejected);

  EXPECT_EQ(u.counters().rejected_decode, 4);
  expect_cmd(u.applied(), before.throttle, before.brake_l, before.brake_r, before.gear);
  EXPECT_EQ(u.counters().applied, 2);
  // They do not feed the watchdog either.
  u.tick(0.1);
  EXPECT_EQ(u.state(), UnitState::kFault);

  // A corrupted disable is not a disable.
  CanFrame bad_dis = dis(1);
  bad_dis.data[6] ^= 0x02;
  EXPECT_EQ(u.receive(bad_dis, 0.2), FrameResult::kRejected);
  EXPECT_EQ(u.state(), UnitState::kFault);
  EXPECT_EQ(u.counters().rejected_decode, 5);
  EXPECT_EQ(u.counters().rejected, 5);
}

TEST(DbwUnit, CorruptedEnableDoesNotEnable) {
  Unit u;
  CanFrame f = en(1);
  f.data[7] ^= 0x80;
  EXPECT_EQ(u.receive(f, 0.0), FrameResult::kRejected);
  EXPECT_EQ(u.state(), UnitState::kDisabled);
  EXPECT_EQ(u.counters().rejected_decode, 1);
  // It did not take the control sequence either: the same counter is the first.
  EXPECT_EQ(u.receive(en(1), 0.0), FrameResult::kApplied);
}

TEST(DbwUnit, ReportSentToTheUnitIsForeign) {
  Unit u;
  std::string why;
  EXPECT_EQ(u.receive(encode(Report{}), 0.0, &why), FrameResult::kRejected);
  EXPECT_EQ(why, "a report is the unit's own message");
  EXPECT_EQ(u.counters().rejected_foreign, 1);
  EXPECT_EQ(u.counters().rejected_decode, 0);
  EXPECT_EQ(u.counters().rejected, 1);
  u.note_bad_datagram();
  EXPECT_EQ(u.counters().rejected_datagram, 1);
  EXPECT_EQ(u.counters().rejected, 2);
}

TEST(DbwUnit, ReportsCarryTheStateAndTheirCounter) {
  Unit u(distinct_options());
  int n = 0;
  auto report = [&](Gear engaged) {
    const Report r = decoded_report(u.report_frame(engaged));
    EXPECT_EQ(r.counter, n % 16);
    ++n;
    return r;
  };
  Report r = report(Gear::kNeutral);
  EXPECT_FALSE(r.enabled);
  EXPECT_FALSE(r.override_active);
  EXPECT_EQ(r.fault, FaultCode::kNone);
  EXPECT_DOUBLE_EQ(r.throttle, 0.0);
  EXPECT_DOUBLE_EQ(r.brake_l, 0.8);
  EXPECT_DOUBLE_EQ(r.brake_r, 0.8);
  EXPECT_EQ(r.gear, Gear::kNeutral);

  ASSERT_EQ(u.receive(en(0), 0.0), FrameResult::kApplied);
  ASSERT_EQ(u.receive(cmd(0, 0.4237, 0.1, 0.2), 0.0), FrameResult::kApplied);
  r = report(Gear::kReverse);
  EXPECT_TRUE(r.enabled);
  EXPECT_FALSE(r.override_active);
  EXPECT_DOUBLE_EQ(r.throttle, 0.425);  // 1/200 resolution
  EXPECT_DOUBLE_EQ(r.brake_l, 0.1);
  EXPECT_DOUBLE_EQ(r.brake_r, 0.2);
  EXPECT_EQ(r.gear, Gear::kReverse) << "the engaged gear, not the one asked for";

  u.tick(0.1);
  r = report(Gear::kForward);
  EXPECT_FALSE(r.enabled);
  EXPECT_EQ(r.fault, FaultCode::kCommandTimeout);
  EXPECT_DOUBLE_EQ(r.throttle, 0.0);
  EXPECT_DOUBLE_EQ(r.brake_l, 1.0);
  EXPECT_DOUBLE_EQ(r.brake_r, 1.0);

  ASSERT_EQ(u.receive(dis(1), 0.2), FrameResult::kApplied);
  ASSERT_EQ(u.receive(cmd(3, 0.0), 0.2), FrameResult::kIgnored);
  ASSERT_EQ(u.receive(en(2), 0.2), FrameResult::kApplied);
  ASSERT_EQ(u.receive(cmd(4, 0.0), 0.2), FrameResult::kApplied);
  u.tick(0.2, {0.6, 0.0, 0.3});
  ASSERT_EQ(u.receive(cmd(5, 0.0), 0.25), FrameResult::kApplied);
  u.tick(0.3, {0.6, 0.0, 0.3});
  ASSERT_EQ(u.state(), UnitState::kOverride);
  r = report(Gear::kForward);
  EXPECT_FALSE(r.enabled);
  EXPECT_TRUE(r.override_active);
  EXPECT_EQ(r.fault, FaultCode::kNone);
  EXPECT_DOUBLE_EQ(r.throttle, 0.6);
  EXPECT_DOUBLE_EQ(r.brake_l, 0.0);
  EXPECT_DOUBLE_EQ(r.brake_r, 0.3);

  while (n < 40) report(Gear::kNeutral);  // the counter wraps
}

TEST(DbwUnit, OverrideAfterTheHoldTimeOnly) {
  Unit u;
  ASSERT_EQ(u.receive(en(0), 0.0), FrameResult::kApplied);
  u.take_events();
  uint8_t c = 0;
  const DriverInput pressed{0.0, 0.5, 0.0};
  for (int ms = 0; ms <= 300; ++ms) {
    const double t = ms * 0.001;
    if (ms % 10 == 0 && ms <= 250) {
      c = static_cast<uint8_t>((c + 1) & 0x0f);
      ASSERT_EQ(u.receive(cmd(c, 0.3), t), FrameResult::kApplied) << t;
    }
    // A press of 50 ms, released, then held from 150 ms on.
    const bool press = (ms >= 10 && ms < 60) || ms >= 150;
    u.tick(t, press ? pressed : DriverInput{});
    if (ms < 250) {
      ASSERT_EQ(u.state(), UnitState::kEnabled) << t;
      ASSERT_DOUBLE_EQ(u.applied().throttle, 0.3) << "the module drives until the override";
    } else {
      ASSERT_EQ(u.state(), UnitState::kOverride) << t;
    }
  }
  EXPECT_EQ(u.counters().overrides, 1);
  EXPECT_EQ(u.take_events(), "override: driver brake_l 0.50 above 0.10 for 100 ms: override");
  expect_cmd(u.applied(), 0.0, 0.5, 0.0, Gear::kForward);
  // Commands are ignored while the driver has the controls.
  EXPECT_EQ(u.receive(cmd(static_cast<uint8_t>((c + 1) & 0x0f), 0.3), 0.3), FrameResult::kIgnored);
  expect_cmd(u.applied(), 0.0, 0.5, 0.0, Gear::kForward);
  // No watchdog in override.
  u.tick(1.0, pressed);
  EXPECT_EQ(u.state(), UnitState::kOverride);
  EXPECT_EQ(u.counters().watchdog_trips, 0);
}

TEST(DbwUnit, OverrideReleasesToDisabledAndEnableWaitsForThePedal) {
  Unit u(distinct_options());
  ASSERT_EQ(u.receive(en(0), 0.0), FrameResult::kApplied);
  ASSERT_EQ(u.receive(cmd(0, 0.0), 0.0), FrameResult::kApplied);
  u.tick(0.0, {0.7, 0.0, 0.0});
  ASSERT_EQ(u.receive(cmd(1, 0.0), 0.05), FrameResult::kApplied);
  u.tick(0.05, {0.7, 0.0, 0.0});
  ASSERT_EQ(u.state(), UnitState::kEnabled);
  u.tick(0.1, {0.7, 0.2, 0.0});
  ASSERT_EQ(u.state(), UnitState::kOverride);
  EXPECT_EQ(u.take_events(),
            "enable: enabled (safe stop until the first command); "
            "override: driver throttle 0.70, brake_l 0.20 above 0.10 for 100 ms: override");
  expect_cmd(u.applied(), 0.7, 0.2, 0.0, Gear::kForward);

  std::string why;
  EXPECT_EQ(u.receive(en(1), 0.11, &why), FrameResult::kRefused);
  EXPECT_EQ(why, "override stands: the driver has the controls");

  // At the threshold is not above it: released.
  u.tick(0.12, {0.1, 0.1, 0.1});
  EXPECT_EQ(u.state(), UnitState::kDisabled);
  EXPECT_EQ(u.take_events(),
            "enable refused: override stands: the driver has the controls; "
            "override: the driver let go: disabled");
  expect_cmd(u.applied(), 0.0, 0.8, 0.8, Gear::kForward);

  // The driver presses again while disabled: the enable is refused.
  u.tick(0.13, {0.0, 0.0, 0.35});
  EXPECT_EQ(u.state(), UnitState::kDisabled);
  expect_cmd(u.applied(), 0.0, 0.0, 0.35, Gear::kForward);
  EXPECT_EQ(u.receive(en(2), 0.14, &why), FrameResult::kRefused);
  EXPECT_EQ(why, "the driver's input is above 0.10 (throttle 0.00, brakes 0.00, 0.35)");
  u.tick(0.15, {});
  EXPECT_EQ(u.receive(en(3), 0.16), FrameResult::kApplied);
  EXPECT_EQ(u.state(), UnitState::kEnabled);
  EXPECT_EQ(u.counters().refused, 2);
  EXPECT_EQ(u.counters().overrides, 1);
}

TEST(DbwUnit, OverrideHoldRestartsAfterARelease) {
  Unit u;
  ASSERT_EQ(u.receive(en(0), 0.0), FrameResult::kApplied);
  u.tick(0.0, {0.5, 0.0, 0.0});
  u.tick(0.05, {0.0, 0.0, 0.0});
  u.tick(0.06, {0.5, 0.0, 0.0});
  u.tick(0.099, {0.5, 0.0, 0.0});
  EXPECT_EQ(u.state(), UnitState::kEnabled) << "the hold started again at 0.06";
  // The watchdog comes first at 0.1 (no command since the enable).
  u.tick(0.1, {0.5, 0.0, 0.0});
  EXPECT_EQ(u.state(), UnitState::kFault);
  EXPECT_EQ(u.counters().overrides, 0);
  u.tick(0.2, {0.5, 0.0, 0.0});
  EXPECT_EQ(u.state(), UnitState::kFault) << "no override out of a fault";
  expect_safe_stop(u.applied());
}

TEST(DbwUnit, ReleasedAppliesTheDriversClampedInputs) {
  Unit u(distinct_options());
  u.tick(0.0, {0.6, 0.0, 0.0});
  expect_cmd(u.applied(), 0.6, 0.0, 0.0, Gear::kNeutral);
  u.tick(0.01, {1.5, -0.2, std::numeric_limits<double>::quiet_NaN()});
  const DbwCommand a = u.applied();
  EXPECT_TRUE(a.valid());
  expect_cmd(a, 1.0, 0.0, 0.0, Gear::kNeutral);
  u.tick(0.02, {std::numeric_limits<double>::quiet_NaN(), 0.1, 0.05});
  expect_cmd(u.applied(), 0.0, 0.8, 0.8, Gear::kNeutral);
  EXPECT_EQ(u.state(), UnitState::kDisabled);
}

TEST(DbwUnit, InjectedFaultLatchesFromEveryState) {
  {
    Unit u;
    ASSERT_EQ(u.receive(en(0), 0.0), FrameResult::kApplied);
    ASSERT_EQ(u.receive(cmd(0, 0.5), 0.0), FrameResult::kApplied);
    u.take_events();
    u.inject_fault(FaultCode::kActuator, 0.01);
    EXPECT_EQ(u.state(), UnitState::kFault);
    EXPECT_EQ(u.fault(), FaultCode::kActuator);
    EXPECT_EQ(u.counters().faults, 1);
    EXPECT_EQ(u.counters().watchdog_trips, 0);
    expect_safe_stop(u.applied());
    EXPECT_EQ(u.take_events(), "fault injected: fault (actuator)");
    u.inject_fault(FaultCode::kInternal, 0.02);
    EXPECT_EQ(u.fault(), FaultCode::kActuator) << "the first fault stays latched";
    EXPECT_EQ(u.counters().faults, 1);
    EXPECT_EQ(u.take_events(), "fault injected (internal) while the fault (actuator) stands");
    u.tick(0.5);
    EXPECT_EQ(u.counters().watchdog_trips, 0);
    ASSERT_EQ(u.receive(dis(1), 0.6), FrameResult::kApplied);
    EXPECT_EQ(u.fault(), FaultCode::kNone);
  }
  {
    Unit u;
    u.inject_fault(FaultCode::kInternal, 0.0);
    EXPECT_EQ(u.state(), UnitState::kFault);
    expect_safe_stop(u.applied());
    EXPECT_EQ(u.receive(en(0), 0.01), FrameResult::kRefused);
    ASSERT_EQ(u.receive(dis(1), 0.02), FrameResult::kApplied);
    EXPECT_EQ(u.state(), UnitState::kDisabled);
    EXPECT_EQ(u.receive(en(2), 0.03), FrameResult::kApplied);
  }
  {
    Unit u;
    ASSERT_EQ(u.receive(en(0), 0.0), FrameResult::kApplied);
    u.tick(0.0, {0.9, 0.0, 0.0});
    ASSERT_EQ(u.receive(cmd(0), 0.05), FrameResult::kApplied);
    u.tick(0.1, {0.9, 0.0, 0.0});
    ASSERT_EQ(u.state(), UnitState::kOverride);
    u.inject_fault(FaultCode::kActuator, 0.11);
    EXPECT_EQ(u.state(), UnitState::kFault);
    expect_safe_stop(u.applied());
  }
  {
    Unit u;
    EXPECT_THROW(u.inject_fault(FaultCode::kNone, 0.0), std::invalid_argument);
    EXPECT_EQ(u.state(), UnitState::kDisabled);
    EXPECT_EQ(u.counters().faults, 0);
  }
}

TEST(DbwUnit, TimeGoingBackwardThrowsAndChangesNothing) {
  Unit u;
  ASSERT_EQ(u.receive(en(0), 1.0), FrameResult::kApplied);
  ASSERT_EQ(u.receive(cmd(0, 0.3, 0.0, 0.0), 1.0), FrameResult::kApplied);
  u.tick(1.05);
  u.take_events();
  const UnitCounters before = u.counters();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_THROW(u.receive(cmd(1, 0.9), 1.04), std::invalid_argument);
  EXPECT_THROW(u.receive(dis(1), 1.04), std::invalid_argument);
  EXPECT_THROW(u.tick(1.0, {0.9, 0.9, 0.9}), std::invalid_argument);
  EXPECT_THROW(u.inject_fault(FaultCode::kActuator, 0.5), std::invalid_argument);
  EXPECT_THROW(u.tick(nan), std::invalid_argument);
  EXPECT_THROW(u.tick(inf), std::invalid_argument);
  EXPECT_THROW(u.receive(cmd(1, 0.9), -inf), std::invalid_argument);
  EXPECT_EQ(u.state(), UnitState::kEnabled);
  expect_cmd(u.applied(), 0.3, 0.0, 0.0, Gear::kForward);
  EXPECT_EQ(u.counters().applied, before.applied);
  EXPECT_EQ(u.counters().rejected, before.rejected);
  EXPECT_EQ(u.counters().faults, before.faults);
  EXPECT_EQ(u.take_events(), "");
  // The same time again is fine, and the clock was not moved by the refused calls.
  EXPECT_EQ(u.receive(cmd(1, 0.4), 1.05), FrameResult::kApplied);
  u.tick(1.149);
  EXPECT_EQ(u.state(), UnitState::kEnabled);
}

TEST(DbwUnitOptions, ValidateNamesTheField) {
  auto message = [](UnitOptions o) -> std::string {
    try {
      o.validate();
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_EQ(message(UnitOptions{}), "");
  const double nan = std::numeric_limits<double>::quiet_NaN();
  UnitOptions o;
  o.watchdog_s = 0.0;
  EXPECT_EQ(message(o), "UnitOptions.watchdog_s: must be > 0");
  o = {};
  o.watchdog_s = nan;
  EXPECT_EQ(message(o), "UnitOptions.watchdog_s: must be > 0");
  o = {};
  o.override_threshold = 1.0;
  EXPECT_EQ(message(o), "UnitOptions.override_threshold: must be in [0, 1)");
  o = {};
  o.override_threshold = -0.1;
  EXPECT_EQ(message(o), "UnitOptions.override_threshold: must be in [0, 1)");
  o = {};
  o.override_hold_s = -0.01;
  EXPECT_EQ(message(o), "UnitOptions.override_hold_s: must be >= 0");
  o = {};
  o.released_brake = 1.2;
  EXPECT_EQ(message(o), "UnitOptions.released_brake: must be in [0, 1]");
  o = {};
  o.report_period_s = 0.0;
  EXPECT_EQ(message(o), "UnitOptions.report_period_s: must be > 0");
  EXPECT_THROW(Unit bad(o), std::invalid_argument);
}

// Random mixes of valid, corrupted and replayed frames and ticks, with a driver who sometimes
// takes over; the invariants hold after every step.
TEST(DbwUnitProperty, RandomFramesAndTicksKeepTheInvariants) {
  for (unsigned seed : {1u, 2u, 3u, 4u, 5u}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u01(0.0, 1.0);
    auto chance = [&](double p) { return u01(rng) < p; };
    Unit u;
    const double watchdog = u.options().watchdog_s;
    double t = 0.0;
    uint8_t cmd_c = 0, ctl_c = 0;
    std::vector<CanFrame> sent;
    DriverInput driver;
    long seen[4] = {0, 0, 0, 0};

    for (int step = 0; step < 20000; ++step) {
      // Mostly 1 kHz, sometimes a gap long enough for the watchdog.
      t += chance(0.01) ? 0.05 + 0.1 * u01(rng) : 0.001 * static_cast<int>(rng() % 4);
      if (chance(0.004)) driver = {0.2 + 0.8 * u01(rng), 0.0, 0.0};
      if (chance(0.003)) driver = {};
      u.tick(t, driver);
      if (u.state() == UnitState::kEnabled) {
        ASSERT_LT(u.command_age(t), watchdog) << "step " << step;
      }

      const int kind = static_cast<int>(rng() % 20);
      CanFrame f;
      if (kind < 12) {
        cmd_c = static_cast<uint8_t>((cmd_c + (chance(0.05) ? 8 : 1)) & 0x0f);
        const double th = chance(0.5) ? 0.0 : u01(rng);
        f = cmd(cmd_c, th, u01(rng), u01(rng), static_cast<Gear>(static_cast<int>(rng() % 3) - 1));
      } else if (kind < 13) {
        ctl_c = static_cast<uint8_t>((ctl_c + 1) & 0x0f);
        f = chance(0.8) ? en(ctl_c) : dis(ctl_c);
      } else if (kind < 18 && !sent.empty()) {
        f = sent[rng() % sent.size()];  // a replay
        if (chance(0.6)) {
          // Corrupted: one flipped bit (CRC-8 catches every single-bit error), or a length.
          if (chance(0.9)) {
            f.data[rng() % 8] ^= static_cast<uint8_t>(1u << (rng() % 8));
          } else {
            f.dlc = static_cast<uint8_t>(rng() % 8);
          }
        }
      } else if (chance(0.3)) {
        f = u.report_frame(Gear::kNeutral);  // the unit's own report, looped back
      } else {
        f.id = rng() & 0x7FF;
        for (auto& b : f.data) b = static_cast<uint8_t>(rng());
      }
      if (kind < 13) sent.push_back(f);

      const DbwCommand before = u.applied();
      const bool decodes = decode(f).status == DecodeStatus::kOk;
      const UnitCounters c0 = u.counters();
      const FrameResult r = u.receive(f, t);
      const DbwCommand after = u.applied();
      if (!decodes) {
        ASSERT_EQ(r, FrameResult::kRejected);
        ASSERT_EQ(u.counters().rejected_decode, c0.rejected_decode + 1);
        ASSERT_EQ(after.throttle, before.throttle) << "step " << step;
        ASSERT_EQ(after.brake_l, before.brake_l);
        ASSERT_EQ(after.brake_r, before.brake_r);
        ASSERT_EQ(after.gear, before.gear);
      }
      ++seen[static_cast<int>(u.state())];

      ASSERT_TRUE(after.valid()) << "step " << step;
      if (u.state() == UnitState::kFault) {
        ASSERT_EQ(after.throttle, 0.0);
        ASSERT_EQ(after.brake_l, 1.0);
        ASSERT_EQ(after.brake_r, 1.0);
        ASSERT_NE(u.fault(), FaultCode::kNone);
      } else {
        ASSERT_EQ(u.fault(), FaultCode::kNone);
      }
      const UnitCounters& k = u.counters();
      ASSERT_EQ(k.rejected,
                k.rejected_decode + k.rejected_counter + k.rejected_foreign + k.rejected_datagram);
      ASSERT_LE(k.watchdog_trips, k.faults);
      if (step % 20 == 0) {
        const double th = u.options().override_threshold;
        const bool driver_pressing =
            driver.throttle > th || driver.brake_l > th || driver.brake_r > th;
        const Report rep = decoded_report(u.report_frame(Gear::kNeutral));
        ASSERT_EQ(rep.enabled, u.state() == UnitState::kEnabled);
        ASSERT_EQ(rep.override_active, u.state() == UnitState::kOverride ||
                                           (u.state() == UnitState::kDisabled && driver_pressing));
        ASSERT_EQ(rep.fault, u.fault());
        ASSERT_NEAR(rep.throttle, after.throttle, 0.0025 + 1e-12);
      }
      u.take_events();
    }
    // The run went through every state and every kind of rejection.
    for (long n : seen) EXPECT_GT(n, 0);
    EXPECT_GT(u.counters().watchdog_trips, 0);
    EXPECT_GT(u.counters().overrides, 0);
    EXPECT_GT(u.counters().rejected_decode, 0);
    EXPECT_GT(u.counters().rejected_counter, 0);
    EXPECT_GT(u.counters().rejected_foreign, 0);
    EXPECT_GT(u.counters().applied, 100);
  }
}

}  // namespace
}  // namespace vcm::drivers::dbw
