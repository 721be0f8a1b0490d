// `vcm vehicle` and `vcm drive` as two processes on loopback: a short mission, and the faults of
// the module's side that must never leave the vehicle driving.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>

#include "vcm/drivers/mcap.hpp"
#include "wire_fixture.hpp"

namespace vcm::testing {
namespace {

// 50 m straight on gravel at 5 m/s, no obstacles: about 15 s of wall time.
constexpr const char* kStraight = R"(name: wire_straight
seed: 3
duration_s: 45
world:
  size_m: [200, 100]
  terrain: {default: gravel, regions: []}
  hills: []
  obstacles: []
start: {x: 20, y: 50, yaw_deg: 0}
mission:
  behavior: waypoints
  waypoints: [[70, 50]]
  speed_mps: 5.0
  goal_tolerance_m: 2.0
)";

// Longer, so that there is time to do something to it at speed.
constexpr const char* kLong = R"(name: wire_long
seed: 4
duration_s: 30
world:
  size_m: [400, 100]
  terrain: {default: gravel, regions: []}
  hills: []
  obstacles: []
start: {x: 20, y: 50, yaw_deg: 0}
mission:
  behavior: waypoints
  waypoints: [[380, 50]]
  speed_mps: 5.0
  goal_tolerance_m: 2.0
)";

double last_vx(const Csv& c) {
  return c.rows.empty() ? std::nan("") : c.num(c.rows.size() - 1, "vx");
}

// Waits until the vehicle runs at more than `speed` (vehicle.csv, being written).
bool at_speed(const std::filesystem::path& csv, double speed, double timeout_s) {
  return WireTest::wait_for(
      [&] {
        const Csv c = read_csv(csv);
        return !c.rows.empty() && last_vx(c) > speed;
      },
      timeout_s);
}

TEST_F(WireTest, ShortMissionCompletesOverTheWire) {
  write("m.yaml", kStraight);
  Child veh = vehicle("m.yaml", {"--seed", "3"});
  Child drv = drive("m.yaml");
  ASSERT_EQ(drv.wait(40.0), 0) << drv.err();
  ASSERT_EQ(veh.wait(10.0), 0) << veh.err();
  const nlohmann::json vs = read_json(dir_ / "veh/summary.json");
  const nlohmann::json ds = read_json(dir_ / "drv/drive.json");
  EXPECT_TRUE(vs["completed"].get<bool>()) << vs.dump(2);
  EXPECT_EQ(vs["reason"], "goal reached");
  EXPECT_EQ(vs["watchdog_trips"], 0);
  EXPECT_EQ(vs["frames_rejected"], 0);
  EXPECT_EQ(vs["dbw_faults"], 0);
  EXPECT_EQ(vs["collisions"], 0);
  EXPECT_LT(vs["cross_track_rms_m"].get<double>(), 0.5);
  EXPECT_TRUE(vs["controller"].is_null());
  EXPECT_TRUE(vs["derating_s"].is_null());
  EXPECT_TRUE(ds["mission_done"].get<bool>()) << ds.dump(2);
  EXPECT_EQ(ds["exit_reason"], "mission done");
  EXPECT_EQ(ds["frames_rejected"], 0);
  EXPECT_GT(ds["reports"].get<long>(), 200);
  EXPECT_TRUE(ds["failsafes"].empty()) << ds["failsafes"].dump();
  // The loop period is measured (its figures are in docs/BENCHMARKS.md, not asserted here).
  EXPECT_GT(ds["loop_period_ms_p50"].get<double>(), 0.0);
  // The longest period and step are over every step, with the time they began.
  EXPECT_GE(ds["loop_period_ms_max"].get<double>(), ds["loop_period_ms_p99"].get<double>());
  EXPECT_GE(ds["step_ms_max"].get<double>(), ds["step_ms_p99"].get<double>());
  const double run_s = ds["steps"].get<double>() * ds["control_period_s"].get<double>();
  for (const char* k : {"loop_period_ms_max_t_s", "step_ms_max_t_s"}) {
    EXPECT_GT(ds[k].get<double>(), 0.0) << k;
    EXPECT_LT(ds[k].get<double>(), run_s + 30.0) << k;  // within the run (and its set-up)
  }
  EXPECT_EQ(ds["percentile_steps"], ds["steps"]);  // a short run: all of them
  // Both processes' times on one clock: their origins seconds apart, not an epoch apart.
  EXPECT_NEAR(ds["clock_origin_s"].get<double>(), vs["clock_origin_s"].get<double>(), 60.0);
  EXPECT_GT(vs["loop_gap_ms_max"].get<double>(), 0.0);
  // The module's log has its own view only: no truth columns.
  const Csv log = read_csv(dir_ / "drv/log.csv");
  ASSERT_FALSE(log.rows.empty());
  for (const std::string& h : log.header) EXPECT_TRUE(h != "x" && h != "slip_l") << h;
  // vehicle.csv: the contract's columns, the unit enabled while it drove.
  const Csv v = read_csv(dir_ / "veh/vehicle.csv");
  for (const char* c : {"t", "x", "y", "yaw", "vx", "throttle", "brake_l", "brake_r", "gear",
                        "dbw_state", "cmd_age_ms", "event"}) {
    EXPECT_GE(v.col(c), 0);
  }
  int enabled = 0;
  for (size_t i = 0; i < v.rows.size(); ++i) enabled += v.str(i, "dbw_state") == "enabled";
  EXPECT_GT(enabled, 500);  // 10 ms rows: more than 5 s enabled
  // Held at the goal: both brakes on, standing.
  EXPECT_EQ(v.num(v.rows.size() - 1, "brake_l"), 1.0);
  EXPECT_EQ(v.num(v.rows.size() - 1, "brake_r"), 1.0);
  EXPECT_LT(std::abs(last_vx(v)), 0.1);
}

// `vcm drive --record`: the recording of a run over the wire replays to the same estimate, bit
// for bit (no truth in it: the replay's scores are null).
TEST_F(WireTest, ARecordingOfTheModuleReplaysToTheSameEstimate) {
  write("m.yaml", kStraight);
  Child veh = vehicle("m.yaml", {"--seed", "3", "--record", (dir_ / "veh.mcap").string()});
  Child drv = drive("m.yaml", {"--record", (dir_ / "drv.mcap").string()});
  ASSERT_EQ(drv.wait(40.0), 0) << drv.err();
  ASSERT_EQ(veh.wait(10.0), 0) << veh.err();
  const nlohmann::json ds = read_json(dir_ / "drv/drive.json");
  EXPECT_TRUE(ds["mission_done"].get<bool>()) << ds.dump(2);
  Child rep(dir_, "replay",
            {"replay", (dir_ / "drv.mcap").string(), "--out", (dir_ / "rep").string()});
  ASSERT_EQ(rep.wait(60.0), 0) << rep.err();
  const nlohmann::json rs = read_json(dir_ / "rep/summary.json");
  EXPECT_EQ(rs["source"], "drive");
  EXPECT_TRUE(rs["estimate_identical"].get<bool>()) << rs.dump(2);
  EXPECT_EQ(rs["steps"].get<long>(), ds["steps"].get<long>());
  EXPECT_FALSE(rs["truth"].get<bool>());
  EXPECT_TRUE(rs["est_position_rms_m"].is_null());

  // The vehicle's recording: its sensors before the wire, the applied commands, the truth.
  namespace mcap = drivers::mcap;
  const mcap::File vf = mcap::read_file((dir_ / "veh.mcap").string());
  const mcap::File df = mcap::read_file((dir_ / "drv.mcap").string());
  ASSERT_EQ(vf.metadata.size(), 1u);
  EXPECT_EQ(vf.metadata[0].second.at("source"), "vehicle");
  for (const char* topic : {"/vcm/encoders", "/vcm/imu", "/vcm/gnss", "/vcm/health",
                            "/vcm/dbw/applied", "/vcm/truth", "/tf"}) {
    EXPECT_NE(vf.channel(topic), nullptr) << topic;
  }
  auto messages = [](const mcap::File& f, const char* topic) {
    std::vector<nlohmann::json> out;
    const mcap::ChannelInfo* ch = f.channel(topic);
    if (!ch) return out;
    for (const mcap::Message& m : f.messages) {
      if (m.channel_id == ch->id) out.push_back(nlohmann::json::parse(m.data));
    }
    return out;
  };
  // Every fix the module took is one the vehicle's receiver gave (NMEA keeps about 1 cm), in
  // the same order, the module's clock a constant offset from the vehicle's (its start).
  const auto vfix = messages(vf, "/vcm/gnss");
  const auto dfix = messages(df, "/vcm/gnss");
  ASSERT_GT(dfix.size(), 100u);
  size_t matched = 0, from = 0;
  double offset_min = 1e9, offset_max = -1e9;
  for (const auto& d : dfix) {
    for (size_t i = from; i < vfix.size(); ++i) {
      const auto& v = vfix[i];
      if (std::hypot(v["x"].get<double>() - d["x"].get<double>(),
                     v["y"].get<double>() - d["y"].get<double>()) < 0.05) {
        ++matched;
        from = i + 1;
        const double off = d["t"].get<double>() - v["t"].get<double>();
        offset_min = std::min(offset_min, off);
        offset_max = std::max(offset_max, off);
        break;
      }
    }
  }
  EXPECT_EQ(matched, dfix.size());
  EXPECT_LT(offset_max - offset_min, 0.02);
  // The truth at the end is where the module's estimate ended (within the estimate's error).
  const auto truth = messages(vf, "/vcm/truth");
  const auto est = messages(df, "/vcm/estimate");
  ASSERT_FALSE(truth.empty());
  ASSERT_FALSE(est.empty());
  EXPECT_LT(std::hypot(truth.back()["x"].get<double>() - est.back()["x"].get<double>(),
                       truth.back()["y"].get<double>() - est.back()["y"].get<double>()),
            1.0);
  // The commands the unit applied reached full throttle and ended braked, as the module's did.
  const auto applied = messages(vf, "/vcm/dbw/applied");
  double max_throttle = 0.0;
  for (const auto& a : applied) max_throttle = std::max(max_throttle, a["throttle"].get<double>());
  EXPECT_GT(max_throttle, 0.3);
  EXPECT_EQ(applied.back()["throttle"].get<double>(), 0.0);
  // Replay refuses the vehicle's recording: it has no estimate to step by.
  Child bad(dir_, "replay_vehicle",
            {"replay", (dir_ / "veh.mcap").string(), "--out", (dir_ / "rep2").string()});
  EXPECT_EQ(bad.wait(30.0), 2);
  EXPECT_NE(bad.err().find("a recording of vcm vehicle"), std::string::npos) << bad.err();
}

// The selector drives over the wire as any controller does (its table's default, the MPC, on
// a straight path), and drive.json counts its switches.
TEST_F(WireTest, ShortMissionCompletesWithTheControllerSelector) {
  write("m.yaml", kStraight);
  Child veh = vehicle("m.yaml", {"--seed", "4"});
  Child drv = drive("m.yaml", {"--controller", "auto"});
  ASSERT_EQ(drv.wait(40.0), 0) << drv.err();
  ASSERT_EQ(veh.wait(10.0), 0) << veh.err();
  const nlohmann::json vs = read_json(dir_ / "veh/summary.json");
  const nlohmann::json ds = read_json(dir_ / "drv/drive.json");
  EXPECT_TRUE(vs["completed"].get<bool>()) << vs.dump(2);
  EXPECT_EQ(vs["collisions"], 0);
  EXPECT_EQ(ds["controller"], "auto");
  ASSERT_TRUE(ds["switches"].is_number()) << ds.dump(2);
  EXPECT_TRUE(ds["failsafes"].empty()) << ds["failsafes"].dump();
  const Csv log = read_csv(dir_ / "drv/log.csv");
  bool chose = false;
  for (size_t i = 0; i < log.rows.size() && !chose; ++i) {
    chose = log.str(i, "event").find("auto: mpc:ipopt drives") != std::string::npos;
  }
  EXPECT_TRUE(chose) << "the selector's first choice is in the log";
}

// The controller's process frozen or killed at speed: the unit's watchdog stops the vehicle.
class WireSignal : public WireTest, public ::testing::WithParamInterface<int> {};

TEST_P(WireSignal, ControllerGoneAtSpeedTheUnitBrakesWithin100ms) {
  write("m.yaml", kLong);
  Child veh = vehicle("m.yaml");
  Child drv = drive("m.yaml");
  ASSERT_TRUE(at_speed(dir_ / "veh/vehicle.csv", 4.0, 25.0)) << drv.err() << veh.err();
  drv.signal(GetParam());
  usleep(3000000);
  veh.signal(SIGTERM);
  ASSERT_EQ(veh.wait(10.0), 0) << veh.err();
  drv.signal(SIGKILL);
  drv.wait(5.0);

  const Csv v = read_csv(dir_ / "veh/vehicle.csv");
  size_t trip = v.rows.size();
  for (size_t i = 0; i < v.rows.size(); ++i) {
    if (v.str(i, "dbw_state") == "fault") {
      trip = i;
      break;
    }
  }
  ASSERT_LT(trip, v.rows.size()) << "the watchdog never tripped";
  // The trip row comes at most one 10 ms row after the trip, which is at 100 ms of silence.
  const double age = v.num(trip, "cmd_age_ms");
  EXPECT_GE(age, 100.0);
  EXPECT_LE(age, 111.0);
  EXPECT_NE(v.str(trip, "event").find("watchdog"), std::string::npos) << v.str(trip, "event");
  EXPECT_GT(v.num(trip, "vx"), 3.0);  // it was driving
  // From the trip on: throttle 0, both brakes full, latched; the vehicle stops and stays.
  double stopped_at = -1.0;
  for (size_t i = trip; i < v.rows.size(); ++i) {
    ASSERT_EQ(v.str(i, "dbw_state"), "fault") << "row " << i;
    ASSERT_EQ(v.num(i, "throttle"), 0.0);
    ASSERT_EQ(v.num(i, "brake_l"), 1.0);
    ASSERT_EQ(v.num(i, "brake_r"), 1.0);
    if (std::abs(v.num(i, "vx")) < 0.05 && stopped_at < 0.0) stopped_at = v.num(i, "t");
    if (stopped_at >= 0.0) {
      EXPECT_LT(std::abs(v.num(i, "vx")), 0.05) << "moved again, row " << i;
    }
  }
  ASSERT_GE(stopped_at, 0.0) << "never stopped";
  EXPECT_LT(stopped_at - v.num(trip, "t"), 2.5);
  const nlohmann::json vs = read_json(dir_ / "veh/summary.json");
  EXPECT_EQ(vs["watchdog_trips"], 1);
  EXPECT_FALSE(vs["completed"].get<bool>());
}

INSTANTIATE_TEST_SUITE_P(StopAndKill, WireSignal, ::testing::Values(SIGSTOP, SIGKILL),
                         [](const ::testing::TestParamInfo<int>& i) {
                           return std::string(i.param == SIGSTOP ? "SIGSTOP" : "SIGKILL");
                         });

TEST_F(WireTest, TwentyPercentOfCommandsLostTheMissionStillCompletes) {
  write("m.yaml", kStraight);
  ProxyFaults f;
  f.drop = 0.2;
  f.seed = 7;
  // And bursts of 12 in a row (past the counter's window of 7) every 1.5 s: recovered before the
  // watchdog's 100 ms.
  f.burst_every = 300;
  f.burst_len = 12;
  FaultProxy proxy(static_cast<uint16_t>(port_ + 3), port_, f);
  ASSERT_TRUE(proxy.ok());
  Child veh = vehicle("m.yaml");
  Child drv = drive("m.yaml", {"--can", "udp://127.0.0.1:" + std::to_string(port_ + 3)});
  ASSERT_EQ(drv.wait(40.0), 0) << drv.err();
  ASSERT_EQ(veh.wait(10.0), 0) << veh.err();
  const ProxyCounts pc = proxy.counts();
  EXPECT_GT(pc.dropped, 400);
  EXPECT_GE(pc.burst, 12 * 6);
  const nlohmann::json vs = read_json(dir_ / "veh/summary.json");
  EXPECT_TRUE(vs["completed"].get<bool>()) << vs.dump(2);
  EXPECT_EQ(vs["watchdog_trips"], 0);
  EXPECT_GE(vs["resyncs"].get<long>(), 1);  // bursts past the counter's window were taken up
}

TEST_F(WireTest, SilenceOf100msTripsTheWatchdogAndTheModuleHolds) {
  write("m.yaml", kLong);
  FaultProxy proxy(static_cast<uint16_t>(port_ + 3), port_, ProxyFaults{});
  Child veh = vehicle("m.yaml");
  Child drv = drive("m.yaml", {"--can", "udp://127.0.0.1:" + std::to_string(port_ + 3)});
  ASSERT_TRUE(at_speed(dir_ / "veh/vehicle.csv", 4.0, 25.0)) << drv.err();
  proxy.blackout(true);
  usleep(250000);
  proxy.blackout(false);
  usleep(2500000);
  drv.signal(SIGTERM);
  EXPECT_EQ(drv.wait(10.0), 0) << drv.err();
  veh.signal(SIGTERM);
  ASSERT_EQ(veh.wait(10.0), 0) << veh.err();
  const nlohmann::json vs = read_json(dir_ / "veh/summary.json");
  EXPECT_EQ(vs["watchdog_trips"], 1);
  // The module saw the fault in the reports and held, saying why; it did not resume.
  const nlohmann::json ds = read_json(dir_ / "drv/drive.json");
  ASSERT_FALSE(ds["failsafes"].empty()) << ds.dump(2);
  EXPECT_EQ(ds["failsafes"][0]["mode"], "HOLD");
  EXPECT_NE(ds["failsafes"][0]["reason"].get<std::string>().find("command timeout"),
            std::string::npos)
      << ds["failsafes"][0]["reason"];
  EXPECT_EQ(ds["mode_changes"].back()["mode"], "HOLD");
  EXPECT_EQ(ds["exit_reason"], "stopped by a signal");
  EXPECT_NE(drv.err().find("HOLD"), std::string::npos);
}

TEST_F(WireTest, BadFramesAreRejectedCountedAndNeverApplied) {
  write("m.yaml", kStraight);
  ProxyFaults f;
  f.corrupt = 0.03;
  f.replay = 0.03;
  f.stale = 0.03;
  f.reorder = 0.02;
  f.foreign = 0.03;
  f.truncate = 0.03;
  f.seed = 11;
  // Replays and reorders count as rejected only while the unit is enabled: start them then.
  FaultProxy proxy(static_cast<uint16_t>(port_ + 3), port_, ProxyFaults{});
  Child veh = vehicle("m.yaml");
  Child drv = drive("m.yaml", {"--can", "udp://127.0.0.1:" + std::to_string(port_ + 3)});
  ASSERT_TRUE(at_speed(dir_ / "veh/vehicle.csv", 1.0, 25.0)) << drv.err();
  proxy.set_faults(f);
  // No more bad frames once the goal is reached: the vehicle stops counting soon after.
  EXPECT_TRUE(wait_for(
      [&] {
        return slurp_file(dir_ / "veh/vehicle.csv").find("goal reached") != std::string::npos;
      },
      40.0));
  proxy.set_faults(ProxyFaults{});
  ASSERT_EQ(drv.wait(40.0), 0) << drv.err();
  ASSERT_EQ(veh.wait(10.0), 0) << veh.err();
  const ProxyCounts pc = proxy.counts();
  for (long n : {pc.corrupt, pc.replay, pc.stale, pc.reorder, pc.foreign, pc.truncate}) {
    EXPECT_GT(n, 5);
  }
  const nlohmann::json vs = read_json(dir_ / "veh/summary.json");
  // Every bad frame rejected and counted, each exactly once; the mission unharmed.
  EXPECT_EQ(vs["frames_rejected"].get<long>(), pc.injected_bad()) << vs.dump(2);
  EXPECT_TRUE(vs["completed"].get<bool>());
  EXPECT_EQ(vs["watchdog_trips"], 0);
  const Csv v = read_csv(dir_ / "veh/vehicle.csv");
  for (size_t i = 0; i < v.rows.size(); ++i) {
    ASSERT_NE(v.num(i, "throttle"), FaultProxy::kPoison) << "a bad frame was applied, row " << i;
  }
}

TEST_F(WireTest, VehicleGoneTheModuleHoldsAndExitsWhenTold) {
  write("m.yaml", kLong);
  Child veh = vehicle("m.yaml");
  Child drv = drive("m.yaml");
  ASSERT_TRUE(at_speed(dir_ / "veh/vehicle.csv", 3.0, 25.0)) << drv.err();
  veh.signal(SIGKILL);
  veh.wait(5.0);
  usleep(1500000);
  EXPECT_TRUE(drv.running()) << "vcm drive must wait to be told";
  drv.signal(SIGTERM);
  ASSERT_EQ(drv.wait(10.0), 0) << drv.err();
  const nlohmann::json ds = read_json(dir_ / "drv/drive.json");
  ASSERT_FALSE(ds["failsafes"].empty()) << ds.dump(2);
  EXPECT_EQ(ds["failsafes"][0]["mode"], "HOLD");
  EXPECT_NE(ds["failsafes"][0]["reason"].get<std::string>().find("no report"), std::string::npos)
      << ds["failsafes"][0]["reason"];
  EXPECT_NE(drv.err().find("no report from the drive-by-wire unit"), std::string::npos)
      << drv.err();
}

TEST_F(WireTest, AStoppedProcessIsItsOwnLongestGapOnTheSharedClock) {
  write("m.yaml", kLong);
  Child veh = vehicle("m.yaml");
  Child drv = drive("m.yaml");
  ASSERT_TRUE(at_speed(dir_ / "veh/vehicle.csv", 3.0, 25.0)) << drv.err();
  auto mono = [] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
        .count();
  };
  // The module stands 0.4 s (the unit's watchdog trips and the module holds), then the vehicle.
  const double drv_stop = mono();
  drv.signal(SIGSTOP);
  usleep(400000);
  drv.signal(SIGCONT);
  usleep(1500000);
  const double veh_stop = mono();
  veh.signal(SIGSTOP);
  usleep(400000);
  veh.signal(SIGCONT);
  usleep(1000000);
  drv.signal(SIGTERM);
  ASSERT_EQ(drv.wait(10.0), 0) << drv.err();
  veh.signal(SIGTERM);
  ASSERT_EQ(veh.wait(10.0), 0) << veh.err();
  const nlohmann::json ds = read_json(dir_ / "drv/drive.json");
  const nlohmann::json vs = read_json(dir_ / "veh/summary.json");
  // Each process's longest gap is its own stop, at the time it was stopped on the one clock.
  EXPECT_GE(ds["loop_period_ms_max"].get<double>(), 390.0) << ds.dump(2);
  EXPECT_NEAR(ds["clock_origin_s"].get<double>() + ds["loop_period_ms_max_t_s"].get<double>(),
              drv_stop, 0.1);
  EXPECT_GE(vs["loop_gap_ms_max"].get<double>(), 390.0) << vs.dump(2);
  EXPECT_NEAR(vs["clock_origin_s"].get<double>() + vs["loop_gap_max_t_s"].get<double>(), veh_stop,
              0.1);
  EXPECT_GE(vs["watchdog_trips"].get<int>(), 1);  // the module's stop, as the unit saw it
  // Every long gap is kept: each process's list holds its own stop and not the other's.
  auto gaps_near = [](const nlohmann::json& s, double when, double min_ms) {
    int n = 0;
    for (const auto& g : s["long_gaps"]) {
      const double t = s["clock_origin_s"].get<double>() + g["t_s"].get<double>();
      if (std::abs(t - when) < 0.1 && g["ms"].get<double>() >= min_ms) ++n;
    }
    return n;
  };
  EXPECT_EQ(gaps_near(ds, drv_stop, 390.0), 1) << ds["long_gaps"].dump();
  EXPECT_EQ(gaps_near(ds, veh_stop, 100.0), 0) << ds["long_gaps"].dump();
  EXPECT_EQ(gaps_near(vs, veh_stop, 390.0), 1) << vs["long_gaps"].dump();
  EXPECT_EQ(gaps_near(vs, drv_stop, 100.0), 0) << vs["long_gaps"].dump();
  EXPECT_EQ(ds["long_gaps_total"].get<long>(), static_cast<long>(ds["long_gaps"].size()));
  EXPECT_DOUBLE_EQ(ds["long_gap_threshold_ms"].get<double>(),
                   1.5 * 1e3 * ds["control_period_s"].get<double>());
  EXPECT_DOUBLE_EQ(vs["long_gap_threshold_ms"].get<double>(), 20.0);
}

TEST_F(WireTest, DriverOverrideMidMissionHandsBackToManual) {
  std::string sc = kLong;
  sc += "driver:\n  presses: [{t: 8.0, duration_s: 1.0, pedal: brake, level: 0.7}]\n";
  write("m.yaml", sc);
  Child veh = vehicle("m.yaml");
  Child drv = drive("m.yaml");
  ASSERT_TRUE(wait_for(
      [&] {
        const Csv c = read_csv(dir_ / "veh/vehicle.csv");
        return !c.rows.empty() && c.num(c.rows.size() - 1, "t") > 11.0;
      },
      30.0))
      << veh.err();
  drv.signal(SIGTERM);
  EXPECT_EQ(drv.wait(10.0), 0) << drv.err();
  veh.signal(SIGTERM);
  ASSERT_EQ(veh.wait(10.0), 0);
  const nlohmann::json vs = read_json(dir_ / "veh/summary.json");
  EXPECT_EQ(vs["overrides"], 1);
  EXPECT_EQ(vs["dbw_faults"], 0);
  const nlohmann::json ds = read_json(dir_ / "drv/drive.json");
  ASSERT_FALSE(ds["failsafes"].empty()) << ds.dump(2);
  EXPECT_EQ(ds["failsafes"][0]["mode"], "MANUAL");
  EXPECT_NE(ds["failsafes"][0]["reason"].get<std::string>().find("driver override"),
            std::string::npos);
  // The unit let go at the override and stayed released (the module does not take it back).
  const Csv v = read_csv(dir_ / "veh/vehicle.csv");
  bool overridden = false;
  for (size_t i = 0; i < v.rows.size(); ++i) {
    if (v.str(i, "dbw_state") == "override") {
      // The unit let go: the driver's 0.7 on both levers, no throttle.
      EXPECT_EQ(v.num(i, "brake_l"), 0.7) << "row " << i;
      EXPECT_EQ(v.num(i, "brake_r"), 0.7) << "row " << i;
      EXPECT_EQ(v.num(i, "throttle"), 0.0) << "row " << i;
      overridden = true;
    }
    if (overridden) {
      EXPECT_NE(v.str(i, "dbw_state"), "enabled") << "row " << i;
    }
  }
  EXPECT_TRUE(overridden);
}

TEST_F(WireTest, EnableRefusedWhileTheDriverPressesAPedal) {
  std::string sc = kStraight;
  sc += "driver:\n  presses: [{t: 0.0, duration_s: 20.0, pedal: brake, level: 0.5}]\n";
  write("m.yaml", sc);
  Child veh = vehicle("m.yaml");
  Child drv = drive("m.yaml");
  ASSERT_TRUE(wait_for([&] { return drv.err().find("enable refused") != std::string::npos; }, 15.0))
      << drv.err();
  drv.signal(SIGTERM);
  EXPECT_EQ(drv.wait(10.0), 0);
  veh.signal(SIGTERM);
  ASSERT_EQ(veh.wait(10.0), 0);
  EXPECT_NE(drv.err().find("enable refused (driver override stands): MANUAL"), std::string::npos)
      << drv.err();
  const nlohmann::json vs = read_json(dir_ / "veh/summary.json");
  EXPECT_EQ(vs["enables"], 0);
  const Csv v = read_csv(dir_ / "veh/vehicle.csv");
  for (size_t i = 0; i < v.rows.size(); ++i) ASSERT_NE(v.str(i, "dbw_state"), "enabled");
}

TEST_F(WireTest, AFaultLatchedBeforeTheRunIsNotClearedWithoutBeingAsked) {
  write("m.yaml", kLong);
  Child veh = vehicle("m.yaml");
  {
    Child first = drive("m.yaml", {}, "drv1");
    ASSERT_TRUE(at_speed(dir_ / "veh/vehicle.csv", 2.0, 25.0)) << first.err();
    first.signal(SIGKILL);  // the unit's watchdog latches a fault
    first.wait(5.0);
  }
  usleep(1500000);
  Child second = drive("m.yaml", {}, "drv2");
  ASSERT_TRUE(
      wait_for([&] { return second.err().find("fault stands") != std::string::npos; }, 15.0))
      << second.err();
  second.signal(SIGTERM);
  EXPECT_EQ(second.wait(10.0), 0);
  const double t_clear = read_csv(dir_ / "veh/vehicle.csv").rows.size() * 0.01;
  Child third = drive("m.yaml", {"--clear-dbw-fault"}, "drv3");
  ASSERT_TRUE(wait_for(
      [&] {
        const Csv c = read_csv(dir_ / "veh/vehicle.csv");
        return !c.rows.empty() && c.str(c.rows.size() - 1, "dbw_state") == "enabled";
      },
      15.0))
      << third.err();
  third.signal(SIGTERM);
  EXPECT_EQ(third.wait(15.0), 0) << third.err();
  veh.signal(SIGTERM);
  ASSERT_EQ(veh.wait(10.0), 0);
  // Between the fault and the third run the unit stayed in fault: the second run never enabled.
  const Csv v = read_csv(dir_ / "veh/vehicle.csv");
  size_t trip = 0;
  while (trip < v.rows.size() && v.str(trip, "dbw_state") != "fault") ++trip;
  ASSERT_LT(trip, v.rows.size());
  for (size_t i = trip; i < v.rows.size() && v.num(i, "t") < t_clear; ++i) {
    ASSERT_EQ(v.str(i, "dbw_state"), "fault") << "row " << i;
  }
  const nlohmann::json vs = read_json(dir_ / "veh/summary.json");
  EXPECT_EQ(vs["watchdog_trips"], 1);
  EXPECT_EQ(vs["enables"], 2);
  EXPECT_NE(third.err().find("clearing the unit's latched fault"), std::string::npos);
}

TEST_F(WireTest, PerceivedMapFromTheSensorStream) {
  // A tree 6 m beside the route: the laser and the stereo pair come over the stream.
  std::string sc = kStraight;
  sc.replace(sc.find("obstacles: []"), 13, "obstacles: [{x: 45, y: 56, radius_m: 1.0}]");
  write("m.yaml", sc);
  std::vector<std::string> a = {
      "vehicle",      "--scenario", (dir_ / "m.yaml").string(), "--listen",
      vehicle_addr(), "--out",      (dir_ / "veh").string()};
  Child veh(dir_, "vehicle", a);
  Child drv = drive("m.yaml", {}, "drv", "perceived");
  ASSERT_EQ(drv.wait(40.0), 0) << drv.err();
  // The module's goal is its estimate's: the truth may stop just outside the tolerance (the
  // vehicle would then wait for its duration). What is tested here is the stream.
  if (veh.wait(5.0) != 0) veh.signal(SIGTERM);
  ASSERT_EQ(veh.wait(10.0), 0) << veh.err();
  const nlohmann::json vs = read_json(dir_ / "veh/summary.json");
  const nlohmann::json ds = read_json(dir_ / "drv/drive.json");
  EXPECT_TRUE(ds["mission_done"].get<bool>()) << ds.dump(2);
  EXPECT_GE(vs["distance_m"].get<double>(), 45.0);
  EXPECT_EQ(vs["collisions"], 0);
  // A record may meet the module on its way out (it has stopped reading): at most one.
  EXPECT_LE(vs["stream_dropped"].get<long>(), 1);
  // Laser at 10 Hz and stereo at 5 Hz while the module ran, all but 5 % of them received.
  const double ran_s = ds["steps"].get<double>() * ds["control_period_s"].get<double>();
  EXPECT_GE(ds["records"].get<double>(), 0.95 * 15.0 * ran_s - 3.0) << ds.dump(2);
  EXPECT_EQ(ds["records_rejected"], 0);
  EXPECT_GT(ds["perception_fused"].get<long>(), 100);
  EXPECT_TRUE(ds["failsafes"].empty()) << ds["failsafes"].dump();  // the map stayed fresh
  EXPECT_EQ(vs["watchdog_trips"], 0);
}

// The kernel's own impairment: both processes in a network namespace of their own whose loopback
// delays every packet by 5 +- 2 ms and loses 5 % of them (TCP included). Needs unshare and the
// netem qdisc; skips, saying which is missing, where they are not.
TEST_F(WireTest, NetemDelayAndLossInANetworkNamespace) {
  const std::string probe =
      "unshare -n sh -c 'ip link set lo up && tc qdisc add dev lo root netem delay 5ms' "
      "> probe.txt 2>&1";
  const std::string cd = "cd '" + dir_.string() + "' && ";
  if (std::system((cd + probe).c_str()) != 0) {
    GTEST_SKIP() << "no network namespace with tc netem here: " << slurp_file(dir_ / "probe.txt");
  }
  write("m.yaml", kStraight);
  const std::string vcm = VCM_BINARY;
  const std::string addr = "127.0.0.1:" + std::to_string(port_);
  const std::string script =
      "ip link set lo up && tc qdisc add dev lo root netem delay 5ms 2ms loss 5% && "
      "('" +
      vcm + "' vehicle --scenario m.yaml --listen " + addr +
      " --out veh --no-cameras --quiet > vehicle.err 2>&1 &) && sleep 0.5 && "
      "timeout 60 '" +
      vcm + "' drive --vehicle " + addr +
      " --mission m.yaml --map none --out drv > drive.err 2>&1; sleep 2";
  const int rc = std::system((cd + "unshare -n sh -c \"" + script + "\"").c_str());
  ASSERT_EQ(rc, 0) << slurp_file(dir_ / "drive.err");
  const nlohmann::json vs = read_json(dir_ / "veh/summary.json");
  const nlohmann::json ds = read_json(dir_ / "drv/drive.json");
  EXPECT_TRUE(vs["completed"].get<bool>()) << vs.dump(2);
  EXPECT_EQ(vs["watchdog_trips"], 0);
  EXPECT_EQ(ds["exit_reason"], "mission done");
}

TEST_F(WireTest, WithoutAMissionTheModuleWaitsInManual) {
  write("m.yaml", kStraight);
  Child veh = vehicle("m.yaml");
  std::vector<std::string> a = {"drive", "--vehicle", vehicle_addr(),         "--map",
                                "none",  "--out",     (dir_ / "drv").string()};
  Child drv(dir_, "drive", a);
  usleep(2500000);
  EXPECT_TRUE(drv.running()) << drv.err();
  drv.signal(SIGTERM);
  EXPECT_EQ(drv.wait(10.0), 0) << drv.err();
  veh.signal(SIGTERM);
  ASSERT_EQ(veh.wait(10.0), 0);
  // Never enabled, never moved; the module's log says MANUAL throughout.
  const nlohmann::json vs = read_json(dir_ / "veh/summary.json");
  EXPECT_EQ(vs["enables"], 0);
  EXPECT_LT(vs["distance_m"].get<double>(), 0.01);
  const Csv log = read_csv(dir_ / "drv/log.csv");
  ASSERT_GT(log.rows.size(), 30u);
  for (size_t i = 0; i < log.rows.size(); ++i) ASSERT_EQ(log.str(i, "mode"), "MANUAL") << i;
  const nlohmann::json ds = read_json(dir_ / "drv/drive.json");
  EXPECT_TRUE(ds["mission"].is_null());
  EXPECT_TRUE(ds["failsafes"].empty());
}

TEST_F(WireTest, NoVehicleIsAClearError) {
  write("m.yaml", kStraight);
  Child drv = drive("m.yaml");
  EXPECT_EQ(drv.wait(20.0), 1);
  EXPECT_NE(drv.err().find("127.0.0.1:" + std::to_string(port_ + 1)), std::string::npos)
      << drv.err();
}

// The module's GNSS from gpsd (--gnss gpsd://HOST:PORT): Debian's gpsd reads the vehicle's NMEA
// stream as its device, and the module reads gpsd's JSON instead of the stream; gpsd restarted
// mid-mission.
TEST_F(WireTest, ShortMissionCompletesWithTheGnssFromGpsd) {
  const std::string gpsd = std::filesystem::exists("/usr/sbin/gpsd") ? "/usr/sbin/gpsd" : "";
  if (gpsd.empty()) GTEST_SKIP() << "gpsd is not installed (scripts/dev installs Debian's gpsd)";
  write("m.yaml", kStraight);
  Child veh = vehicle("m.yaml", {"--seed", "3"});
  const std::string nmea = "127.0.0.1:" + std::to_string(port_ + 1);
  const std::string url = "gpsd://127.0.0.1:" + std::to_string(port_ + 3);
  // The vehicle's receiver is listening once a connection is taken.
  ASSERT_TRUE(wait_for(
      [&] {
        const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
        sockaddr_in a{};
        a.sin_family = AF_INET;
        a.sin_port = htons(static_cast<uint16_t>(port_ + 1));
        a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
        const bool ok = ::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
        ::close(fd);
        return ok;
      },
      10.0));
  // gpsd in the foreground (-N), opening its device at once (-n), read-only (-b: it sends the
  // receiver nothing), on the test's fourth port.
  const std::vector<std::string> gpsd_args = {
      "-N", "-n", "-b", "-S", std::to_string(port_ + 3), "tcp://" + nmea};
  auto g = std::make_unique<Child>(dir_, "gpsd", gpsd_args, gpsd);
  Child drv = drive("m.yaml", {"--gnss", url});
  // At speed, gpsd stops and starts again half a second later: the module says so, dead
  // reckons, reconnects by itself and completes the mission.
  ASSERT_TRUE(at_speed(dir_ / "veh/vehicle.csv", 2.0, 20.0));
  g->signal(SIGTERM);
  g->wait(5.0);
  usleep(500000);
  g = std::make_unique<Child>(dir_, "gpsd2", gpsd_args, gpsd);
  ASSERT_EQ(drv.wait(40.0), 0) << drv.err();
  ASSERT_EQ(veh.wait(10.0), 0) << veh.err();
  g->signal(SIGTERM);
  g->wait(5.0);
  const std::string said = drv.err();
  EXPECT_NE(said.find("GNSS: " + url + ": connection "), std::string::npos) << said;
  EXPECT_NE(said.find("device streams up again"), std::string::npos) << said;
  const nlohmann::json vs = read_json(dir_ / "veh/summary.json");
  const nlohmann::json ds = read_json(dir_ / "drv/drive.json");
  EXPECT_TRUE(vs["completed"].get<bool>()) << vs.dump(2);
  EXPECT_EQ(vs["reason"], "goal reached");
  EXPECT_EQ(vs["collisions"], 0);
  EXPECT_LT(vs["cross_track_rms_m"].get<double>(), 0.5);
  EXPECT_TRUE(ds["mission_done"].get<bool>()) << ds.dump(2);
  EXPECT_TRUE(ds["failsafes"].empty()) << ds["failsafes"].dump();
  EXPECT_EQ(ds["gnss_source"], url);
  // The receiver's 10 Hz over the mission's 10 s or more, through gpsd, but for the gap.
  EXPECT_GT(ds["gnss_fixes"].get<long>(), 70) << ds.dump(2);
}

TEST_F(WireTest, BadAddressesAreBadArguments) {
  Child a(dir_, "a", {"vehicle", "--listen", "nowhere", "--out", (dir_ / "a").string()});
  EXPECT_EQ(a.wait(10.0), 2);
  EXPECT_NE(a.err().find("HOST:PORT"), std::string::npos) << a.err();
  Child b(dir_, "b", {"drive", "--vehicle", "127.0.0.1:99999", "--out", (dir_ / "b").string()});
  EXPECT_EQ(b.wait(10.0), 2);
  EXPECT_NE(b.err().find("port"), std::string::npos) << b.err();
  Child c(dir_, "c", {"drive", "--can", "tcp://x", "--out", (dir_ / "c").string()});
  EXPECT_EQ(c.wait(10.0), 2);
  EXPECT_NE(c.err().find("can"), std::string::npos) << c.err();
  Child d(dir_, "d",
          {"drive", "--gnss", "gpsd://gps.example:2947", "--out", (dir_ / "d").string()});
  EXPECT_EQ(d.wait(10.0), 2);
  EXPECT_NE(d.err().find("--gnss"), std::string::npos) << d.err();
}

}  // namespace
}  // namespace vcm::testing
