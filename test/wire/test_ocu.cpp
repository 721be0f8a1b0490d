// The operator station against `vcm vehicle` and `vcm drive --ocu` on loopback: the page in
// Debian's chromium (playwright-core), a Foxglove client we did not write (@foxglove/ws-protocol),
// bad input on the socket, and the simulated radio's range. The clients are the scripts of
// test/ocu/ (npm packages pinned there); these tests skip when node, the packages or chromium are
// missing.
#include <cmath>

#include "vcm/core/mission.hpp"
#include "wire_fixture.hpp"

namespace vcm::testing {
namespace {

// Open gravel, no obstacles, time for a mission and tele-operation.
constexpr const char* kOpen = R"(name: ocu_open
seed: 5
duration_s: 120
world:
  size_m: [400, 200]
  terrain: {default: gravel, regions: []}
  hills: []
  obstacles: []
start: {x: 20, y: 100, yaw_deg: 0}
mission:
  behavior: waypoints
  waypoints: [[380, 100]]
  speed_mps: 5.0
)";

// The station at the start; its radio reaches 40 m (video 20 m), so driving away leaves it.
const std::string kRange =
    std::string(kOpen) + "operator_station: {x: 20, y: 100, video_range_m: 20, data_range_m: 40}\n";

class OcuTest : public WireTest {
 protected:
  void SetUp() override {
    WireTest::SetUp();
    const std::filesystem::path d = VCM_OCU_TEST_DIR;
    if (std::system("node --version > /dev/null 2>&1") != 0) GTEST_SKIP() << "node not found";
    if (!std::filesystem::exists(d / "node_modules/ws") ||
        !std::filesystem::exists(d / "node_modules/@foxglove/ws-protocol") ||
        !std::filesystem::exists(d / "node_modules/playwright-core")) {
      GTEST_SKIP() << "npm packages missing: run `npm ci` in " << d.string();
    }
  }
  std::string ocu_addr() const { return "127.0.0.1:" + std::to_string(port_ + 3); }
  Child vehicle_with_video(const std::string& scenario) {
    return Child(dir_, "vehicle",
                 {"vehicle", "--scenario", (dir_ / scenario).string(), "--listen", vehicle_addr(),
                  "--out", (dir_ / "veh").string(), "--no-cameras"});
  }
  Child drive_ocu(std::vector<std::string> extra = {}) {
    std::vector<std::string> a = {
        "drive", "--vehicle", vehicle_addr(),  "--map", "none",
        "--ocu", ocu_addr(),  "--no-realtime", "--out", (dir_ / "drv").string()};
    a.insert(a.end(), extra.begin(), extra.end());
    return Child(dir_, "drive", a);
  }
  // Runs a script of test/ocu with node; its exit code.
  int node(const std::string& name, const std::string& script, std::vector<std::string> args,
           double timeout_s) {
    args.insert(args.begin(), (std::filesystem::path(VCM_OCU_TEST_DIR) / script).string());
    Child c(dir_, name, args, "node");
    const int rc = c.wait(timeout_s);
    node_err_ = c.err() + c.out();
    return rc;
  }
  // Ends both processes the way an operator does (SIGINT), and waits for their files.
  void stop(Child& drv, Child& veh) {
    drv.signal(SIGINT);
    EXPECT_EQ(drv.wait(20.0), 0) << drv.err();
    veh.signal(SIGINT);
    EXPECT_EQ(veh.wait(20.0), 0) << veh.err();
  }
  std::string node_err_;
};

bool has_chromium() {
  const char* env = std::getenv("CHROMIUM");
  return std::filesystem::exists(env ? env : "/usr/bin/chromium");
}

// The t of the first log.csv row at or after t0 whose column `col` is `value` (NaN: none).
double first_at(const Csv& log, double t0, const std::string& col, const std::string& value) {
  for (size_t i = 0; i < log.rows.size(); ++i) {
    if (log.num(i, "t") >= t0 && log.str(i, col) == value) return log.num(i, "t");
  }
  return std::nan("");
}

double step_t(const nlohmann::json& j, const std::string& name) {
  for (const auto& s : j["steps"]) {
    if (s["name"] == name && s["t"].is_number()) return s["t"].get<double>();
  }
  return std::nan("");
}

TEST_F(OcuTest, PageShowsVideoDrivesAClickedMissionAndEstopLatches) {
  if (!has_chromium()) GTEST_SKIP() << "chromium not found (Debian package chromium)";
  write("m.yaml", kOpen);
  Child veh = vehicle_with_video("m.yaml");
  Child drv = drive_ocu();
  const std::string shot = (dir_ / "page.png").string();
  const int rc =
      node("page", "page_test.mjs",
           {"http://" + ocu_addr() + "/", "auto", (dir_ / "auto.json").string(), shot}, 110.0);
  stop(drv, veh);
  ASSERT_EQ(rc, 0) << node_err_ << slurp_file(dir_ / "auto.json");
  const nlohmann::json r = read_json(dir_ / "auto.json");
  // The health row: the state's level, and the vehicle's temperatures as they came over the wire.
  EXPECT_EQ(r["steps"][0]["health_text"], "ok") << r.dump(1);
  EXPECT_NE(r["steps"][0]["temps_text"].get<std::string>().find("coolant "), std::string::npos)
      << r.dump(1);
  // The video flows: frames of the 10 Hz camera shown as they come, fresh ones and not a
  // backlog. The rate and age targets are measured alone by bench/ocu_video.sh; here, with other
  // tests sharing the cores, the newest-wins slot may drop some, so this holds only what a
  // working stream gives under load: at least half the frames, none older than half a second.
  EXPECT_GE(r["video_fps"].get<double>(), 5.0) << r.dump(1);
  EXPECT_GE(r["frame_age_count"].get<int>(), 15);
  EXPECT_LT(r["frame_age_ms_p95"].get<double>(), 500.0) << r.dump(1);
  // The clicked mission, driven to its end at or below 20 km/h (the truth, vehicle.csv).
  const Csv v = read_csv(dir_ / "veh/vehicle.csv");
  // The vehicle passed within the goal tolerance (2 m, and 0.5 m of estimate error) of each
  // clicked waypoint.
  double vmax = 0.0;
  std::vector<double> closest(r["waypoints"].size(), 1e9);
  for (size_t i = 0; i < v.rows.size(); ++i) {
    vmax = std::max(vmax, std::abs(v.num(i, "vx")));
    for (size_t k = 0; k < closest.size(); ++k) {
      closest[k] =
          std::min(closest[k], std::hypot(v.num(i, "x") - r["waypoints"][k][0].get<double>(),
                                          v.num(i, "y") - r["waypoints"][k][1].get<double>()));
    }
  }
  EXPECT_LE(vmax, kSemiAutonomousSpeedLimit);
  for (size_t k = 0; k < closest.size(); ++k) EXPECT_LT(closest[k], 2.5) << "waypoint " << k;
  // A heading pointed on the map: tele-guidance on it, turned to within 15 degrees in 12 s.
  EXPECT_EQ(r["teleguide_behavior"], "teleguide");
  EXPECT_LT(std::abs(r["teleguide_heading_error_deg"].get<double>()), 15.0) << r.dump(1);
  EXPECT_GT(r["teleguide_speed_mps"].get<double>(), 1.0);
  // ESTOP: at the step it was taken, both brakes full and no throttle; latched until cleared,
  // and the page says why the vehicle stands.
  EXPECT_TRUE(r["estop_latched_after_2s"].get<bool>());
  EXPECT_NE(r["reason_on_page"].get<std::string>().find("ESTOP"), std::string::npos)
      << r["reason_on_page"];
  EXPECT_TRUE(r["auto_refused_while_estop"].get<bool>());
  const Csv log = read_csv(dir_ / "drv/log.csv");
  const double pressed = step_t(r, "estop pressed"), cleared = step_t(r, "estop cleared");
  const double t_e = first_at(log, pressed - 0.2, "mode", "ESTOP");
  ASSERT_FALSE(std::isnan(t_e));
  EXPECT_LT(t_e - pressed, 0.3) << "ESTOP taken late";
  for (size_t i = 0; i < log.rows.size(); ++i) {
    const double t = log.num(i, "t");
    if (t < t_e || t >= cleared - 0.3) continue;
    ASSERT_EQ(log.str(i, "mode"), "ESTOP") << "at t=" << t;
    EXPECT_EQ(log.num(i, "brake_l"), 1.0);
    EXPECT_EQ(log.num(i, "brake_r"), 1.0);
    EXPECT_EQ(log.num(i, "throttle"), 0.0);
  }
  // The screenshot for docs/ is taken from a run like this one.
  EXPECT_TRUE(std::filesystem::exists(shot));
}

TEST_F(OcuTest, TeleopWithTheKeysThenThePageClosedHolds) {
  if (!has_chromium()) GTEST_SKIP() << "chromium not found (Debian package chromium)";
  write("m.yaml", kOpen);
  Child veh = vehicle_with_video("m.yaml");
  Child drv = drive_ocu();
  setenv("TELEOP_S", "20", 1);
  const int rc =
      node("page", "page_test.mjs",
           {"http://" + ocu_addr() + "/", "teleop", (dir_ / "teleop.json").string()}, 80.0);
  unsetenv("TELEOP_S");
  // The vehicle is left alone: it must hold by itself.
  usleep(4000000);
  stop(drv, veh);
  ASSERT_EQ(rc, 0) << node_err_ << slurp_file(dir_ / "teleop.json");
  const nlohmann::json r = read_json(dir_ / "teleop.json");
  const Csv v = read_csv(dir_ / "veh/vehicle.csv");
  double vmax = 0.0;
  for (size_t i = 0; i < v.rows.size(); ++i) vmax = std::max(vmax, std::abs(v.num(i, "vx")));
  EXPECT_GT(vmax, 8.0) << "full forward with the arrow key: the vehicle moved";
  EXPECT_EQ(r["gamepad_drive_shown"], "1.00") << "the stick read";
  EXPECT_GT(r["gamepad_speed_mps"].get<double>(), 1.0) << "the gamepad drove";
  EXPECT_LE(vmax, kTeleopSpeedLimit) << "TELEOP's 60 km/h";
  // The page closed in TELEOP: HOLD within 0.5 s of the last command (the page's state is up to a
  // step old and its last teleop up to 50 ms before the close), then standing.
  const Csv log = read_csv(dir_ / "drv/log.csv");
  const double closed = step_t(r, "closing the page");
  const double t_hold = first_at(log, closed, "mode", "HOLD");
  ASSERT_FALSE(std::isnan(t_hold)) << "no HOLD after the page closed";
  EXPECT_LE(t_hold - closed, 0.5 + 0.15);
  EXPECT_GE(t_hold - closed, 0.3) << "HOLD before the operator's timeout";
  const nlohmann::json ds = read_json(dir_ / "drv/drive.json");
  bool said = false;
  for (const auto& f : ds["failsafes"]) {
    said = said || f["reason"].get<std::string>().find("no operator command") != std::string::npos;
  }
  EXPECT_TRUE(said) << ds["failsafes"].dump();
  EXPECT_LT(std::abs(v.num(v.rows.size() - 1, "vx")), 0.1) << "stopped after the hold";
}

TEST_F(OcuTest, FoxgloveClientListsChannelsAndReceivesStateAndCamera) {
  write("m.yaml", kOpen);
  Child veh = vehicle_with_video("m.yaml");
  Child drv = drive_ocu();
  usleep(1500000);
  const int rc = node("foxglove", "foxglove_client.mjs", {"ws://" + ocu_addr() + "/", "15"}, 30.0);
  stop(drv, veh);
  EXPECT_EQ(rc, 0) << node_err_;
}

TEST_F(OcuTest, BadInputIsRefusedWithItsReasonAndChangesNothing) {
  write("m.yaml", kOpen);
  Child veh = vehicle("m.yaml");
  Child drv = drive_ocu();
  usleep(1500000);
  const int rc = node("bad", "ws_operator.mjs",
                      {"ws://" + ocu_addr() + "/", "bad", (dir_ / "bad.json").string()}, 60.0);
  stop(drv, veh);
  ASSERT_EQ(rc, 0) << node_err_ << slurp_file(dir_ / "bad.json");
  const nlohmann::json r = read_json(dir_ / "bad.json");
  EXPECT_EQ(r["checks"].size(), 22u) << "every case the script makes";
  EXPECT_EQ(r["foreign_origin"], 403);
  // Nothing of it reached the vehicle: the unit was never enabled.
  const Csv v = read_csv(dir_ / "veh/vehicle.csv");
  for (size_t i = 0; i < v.rows.size(); ++i) ASSERT_NE(v.str(i, "dbw_state"), "enabled");
  const nlohmann::json ds = read_json(dir_ / "drv/drive.json");
  EXPECT_GE(ds["ocu"]["refused"].get<long>(), 21);
}

TEST_F(OcuTest, DrivingOutOfTheRadiosRangeHolds) {
  write("m.yaml", kRange);
  Child veh = vehicle_with_video("m.yaml");
  Child drv = drive_ocu({"--mission", (dir_ / "m.yaml").string()});
  usleep(1000000);
  const int rc = node("link", "ws_operator.mjs",
                      {"ws://" + ocu_addr() + "/", "link", (dir_ / "link.json").string()}, 60.0);
  usleep(3000000);
  stop(drv, veh);
  ASSERT_EQ(rc, 0) << node_err_ << slurp_file(dir_ / "link.json");
  const nlohmann::json r = read_json(dir_ / "link.json");
  // The video went first (20 m), then everything (40 m).
  ASSERT_TRUE(r["video_lost_at_m"].is_number()) << r.dump(1);
  EXPECT_NEAR(r["video_lost_at_m"].get<double>(), 20.0, 3.0);
  EXPECT_GT(r["frames_at_video_loss"].get<int>(), 10);
  EXPECT_LE(r["frames_total"].get<int>(), r["frames_at_video_loss"].get<int>() + 2);
  EXPECT_LE(r["last_distance_m"].get<double>(), 40.5);
  const nlohmann::json ds = read_json(dir_ / "drv/drive.json");
  bool said = false;
  for (const auto& f : ds["failsafes"]) {
    said = said || f["reason"].get<std::string>().find("operator link lost") != std::string::npos;
  }
  EXPECT_TRUE(said) << ds["failsafes"].dump();
  // Held about link_loss_s beyond the range: 40 m + 2 s at 5 m/s + the stop, and standing.
  const Csv v = read_csv(dir_ / "veh/vehicle.csv");
  const double x_end = v.num(v.rows.size() - 1, "x") - 20.0;
  EXPECT_GT(x_end, 40.0);
  EXPECT_LT(x_end, 60.0);
  EXPECT_LT(std::abs(v.num(v.rows.size() - 1, "vx")), 0.1);
}

TEST_F(OcuTest, AClientThatStopsReadingIsDroppedForAndBlocksNobody) {
  if (std::system("python3 --version > /dev/null 2>&1") != 0) GTEST_SKIP() << "python3 not found";
  write("m.yaml", kOpen);
  Child veh = vehicle_with_video("m.yaml");
  Child drv = drive_ocu();
  usleep(1500000);
  const std::string port = std::to_string(port_ + 3);
  Child slow(dir_, "slow",
             {(std::filesystem::path(VCM_OCU_TEST_DIR) / "slow_client.py").string(), "127.0.0.1",
              port, "3.5", (dir_ / "slow.json").string()},
             "python3");
  usleep(2500000);  // it has stopped reading: another client is served all the same
  const int rc = node("foxglove", "foxglove_client.mjs", {"ws://" + ocu_addr() + "/", "5"}, 20.0);
  EXPECT_EQ(rc, 0) << node_err_;
  EXPECT_EQ(slow.wait(30.0), 0) << slow.err();
  stop(drv, veh);
  const nlohmann::json r = read_json(dir_ / "slow.json");
  ASSERT_FALSE(r["before"].empty());
  ASSERT_FALSE(r["after"].empty()) << "served again once it reads";
  const long last_before = r["before"].back().get<long>();
  const long last_after = r["after"].back().get<long>();
  // 3.5 s at 20 Hz went by: the newest state, not the 70 it missed one after the other.
  EXPECT_GE(last_after - last_before, 60) << r.dump();
  // In the 2 s it reads again: 40 new states and what the kernel's buffers held (256 kB sent,
  // 64 kB received: some 20 states among the video); a backlog replayed would add the 70 missed.
  EXPECT_LT(r["after"].size(), 90u) << "a backlog was replayed: " << r.dump();
  EXPECT_TRUE(r["closed_by_server"].get<bool>()) << "a client that never reads again is closed";
  const nlohmann::json ds = read_json(dir_ / "drv/drive.json");
  EXPECT_GT(ds["ocu"]["dropped_slow"].get<long>(), 50) << ds["ocu"].dump();
}

// The station 1.3 km away (still within the 2 km of data, beyond the 800 m of video): 59 ms of
// latency each way, longer than the state's period, and the state still comes at 20 Hz.
TEST_F(OcuTest, StateReachesAStationFarAwayAtItsRate) {
  std::string sc = kOpen;
  sc += "operator_station: {x: -1280, y: 100}\n";
  write("m.yaml", sc);
  Child veh = vehicle_with_video("m.yaml");
  Child drv = drive_ocu({"--mission", (dir_ / "m.yaml").string()});
  usleep(2000000);
  const int rc = node("far", "ws_operator.mjs",
                      {"ws://" + ocu_addr() + "/", "far", (dir_ / "far.json").string()}, 20.0);
  stop(drv, veh);
  ASSERT_EQ(rc, 0) << node_err_ << slurp_file(dir_ / "far.json");
  const nlohmann::json r = read_json(dir_ / "far.json");
  // 20 Hz less the link's losses at that distance (6 %), and a 3 s count's jitter; a latency
  // that held every state back would leave one or two a second.
  const double loss = r["link"]["loss"].get<double>();
  EXPECT_GT(r["state_hz"].get<double>(), 0.85 * 20.0 * (1.0 - loss)) << r.dump(1);
  EXPECT_GT(r["link"]["distance_m"].get<double>(), 1290.0);
  EXPECT_GT(r["link"]["latency_ms"].get<double>(), 55.0);
  EXPECT_FALSE(r["link"]["video"].get<bool>());
  EXPECT_TRUE(r["link"]["data"].get<bool>());
}

}  // namespace
}  // namespace vcm::testing
