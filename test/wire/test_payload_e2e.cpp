// The payloads end to end on loopback: `vcm vehicle` serves the scenario's simulated pan-tilt head
// and switched loads on the wire (frames 0x080-0x084), `vcm drive --ocu` works them from the
// operator's channels. The clients are test/ocu's scripts (npm packages pinned there); these
// tests skip when node, the packages or chromium are missing.
#include <cmath>
#include <cstdio>

#include "wire_fixture.hpp"

namespace vcm::testing {
namespace {

// Open gravel; a tree 20 m ahead of the camera; the mast light over-currents from t = 10 s.
constexpr const char* kPayloads = R"(name: payloads
seed: 3
duration_s: 60
world:
  size_m: [200, 200]
  terrain: {default: gravel, regions: []}
  hills: []
  obstacles: [{x: 42, y: 100.25, radius_m: 1.5}]
start: {x: 20, y: 100, yaw_deg: 0}
mission:
  behavior: waypoints
  waypoints: [[150, 100]]
  speed_mps: 3.0
payloads:
  pan_tilt: {max_rate_dps: 60}
  loads:
    - {name: mast_light, current_a: 2.0, limit_a: 5.0, on: true, faults: [[10, 25, 8.0]]}
    - {name: winch, current_a: 10.0, limit_a: 30.0}
)";

class PayloadE2eTest : public WireTest {
 protected:
  void SetUp() override {
    WireTest::SetUp();
    const std::filesystem::path d = VCM_OCU_TEST_DIR;
    if (std::system("node --version > /dev/null 2>&1") != 0) GTEST_SKIP() << "node not found";
    if (!std::filesystem::exists(d / "node_modules/ws") ||
        !std::filesystem::exists(d / "node_modules/playwright-core")) {
      GTEST_SKIP() << "npm packages missing: run `npm ci` in " << d.string();
    }
  }
  std::string ocu_addr() const { return "127.0.0.1:" + std::to_string(port_ + 3); }
  Child vehicle_with(const std::vector<std::string>& extra) {
    std::vector<std::string> a = {
        "vehicle",      "--scenario", (dir_ / "p.yaml").string(), "--listen",
        vehicle_addr(), "--out",      (dir_ / "veh").string(),    "--no-cameras"};
    a.insert(a.end(), extra.begin(), extra.end());
    return Child(dir_, "vehicle", a);
  }
  Child drive_ocu() {
    return Child(dir_, "drive",
                 {"drive", "--vehicle", vehicle_addr(), "--map", "none", "--ocu", ocu_addr(),
                  "--no-realtime", "--out", (dir_ / "drv").string()});
  }
  int node(const std::string& name, std::vector<std::string> args, double timeout_s) {
    Child c(dir_, name, args, "node");
    const int rc = c.wait(timeout_s);
    node_err_ = c.err() + c.out();
    return rc;
  }
  void stop(Child& drv, Child& veh) {
    drv.signal(SIGINT);
    EXPECT_EQ(drv.wait(20.0), 0) << drv.err();
    veh.signal(SIGINT);
    EXPECT_EQ(veh.wait(20.0), 0) << veh.err();
  }
  std::string script(const char* name) const {
    return (std::filesystem::path(VCM_OCU_TEST_DIR) / name).string();
  }
  // True when some row's event column holds `what`.
  static bool has_event(const Csv& c, const std::string& col, const std::string& what) {
    for (size_t i = 0; i < c.rows.size(); ++i) {
      if (c.str(i, col).find(what) != std::string::npos) return true;
    }
    return false;
  }
  std::string node_err_;
};

TEST_F(PayloadE2eTest, PanTiltFromTheOperatorMovesTheHeadAndAnOverCurrentSwitchesTheLoadOff) {
  write("p.yaml", kPayloads);
  Child veh = vehicle_with({"--no-video"});
  Child drv = drive_ocu();
  usleep(1500000);
  const int rc =
      node("payload",
           {script("ws_payload.mjs"), "ws://" + ocu_addr() + "/", (dir_ / "payload.json").string()},
           45.0);
  stop(drv, veh);
  ASSERT_EQ(rc, 0) << node_err_ << slurp_file(dir_ / "payload.json");
  const nlohmann::json r = read_json(dir_ / "payload.json");
  EXPECT_EQ(r["checks"].size(), 15u) << "every case the script makes";
  // The loads, as the vehicle named them on the wire.
  EXPECT_TRUE(r["first"]["pan_tilt"].get<bool>());
  ASSERT_EQ(r["first"]["loads"].size(), 2u);
  EXPECT_NEAR(r["first"]["loads"][0]["current_a"].get<double>(), 2.0, 0.15);
  EXPECT_DOUBLE_EQ(r["first"]["loads"][0]["limit_a"].get<double>(), 5.0);
  // The refused commands changed nothing.
  EXPECT_DOUBLE_EQ(r["after_bad"]["cmd_pan_deg"].get<double>(), 0.0);
  EXPECT_DOUBLE_EQ(r["after_bad"]["pan_deg"].get<double>(), 0.0);
  EXPECT_FALSE(r["after_bad"]["winch_on"].get<bool>());
  // The head reached the command: 30 deg at 40 deg/s in 0.75 s, plus the lag and the
  // reports' periods (wall time, with other processes on the cores).
  EXPECT_NEAR(r["reached"]["pan_deg"].get<double>(), 30.0, 0.1);
  EXPECT_NEAR(r["reached"]["tilt_deg"].get<double>(), 10.0, 0.1);
  EXPECT_DOUBLE_EQ(r["reached"]["cmd_pan_deg"].get<double>(), 30.0);
  ASSERT_TRUE(r["reach_ms"].is_number());
  std::printf("measured: the head at the command %.0f ms after it was sent\n",
              r["reach_ms"].get<double>());
  EXPECT_GT(r["reach_ms"].get<double>(), 600.0);  // not faster than the slew rate allows
  EXPECT_LT(r["reach_ms"].get<double>(), 2500.0);
  EXPECT_DOUBLE_EQ(r["after_second"]["cmd_pan_deg"].get<double>(), 30.0);  // B's not taken
  EXPECT_NEAR(r["winch"]["current_a"].get<double>(), 10.0, 0.2);
  // The over-current: off, latched, with the current that tripped it; still so in ESTOP.
  EXPECT_FALSE(r["fault"]["on"].get<bool>());
  EXPECT_DOUBLE_EQ(r["fault"]["current_a"].get<double>(), 0.0);
  EXPECT_NEAR(r["fault"]["fault_current_a"].get<double>(), 8.0, 0.2);
  EXPECT_TRUE(r["last"]["loads"][0]["fault"].get<bool>());
  bool warned = false;
  for (const auto& l : r["logs"]) {
    warned = warned || (l["message"].get<std::string>().find("mast_light: over-current ") !=
                            std::string::npos &&
                        l["level"].get<int>() == 3);
  }
  EXPECT_TRUE(warned) << r["logs"].dump(1);
  // And in both processes' files: the module's log.csv, the vehicle's vehicle.csv.
  const Csv log = read_csv(dir_ / "drv/log.csv");
  EXPECT_TRUE(has_event(log, "event", "mast_light: over-current"));
  EXPECT_TRUE(has_event(log, "event", "payload: pan-tilt to 30.0 / 10.0 deg at 40.0 deg/s"));
  const Csv v = read_csv(dir_ / "veh/vehicle.csv");
  EXPECT_TRUE(has_event(v, "event", "mast_light: over-current"));
  // The ESTOP stopped the payload commands before they reached the wire: the head stayed.
  EXPECT_NEAR(r["last"]["cmd_pan_deg"].get<double>(), 30.0, 1e-9);
  const nlohmann::json vs = read_json(dir_ / "veh/summary.json");
  EXPECT_EQ(vs["frames_rejected"].get<long>(), 0);
  const nlohmann::json ds = read_json(dir_ / "drv/drive.json");
  EXPECT_GT(ds["payload_frames_in"].get<long>(), 100);  // 20 + 2 x 10 + 10 frames a second
  EXPECT_EQ(ds["payload_frames_rejected"].get<long>(), 0);
}

bool has_chromium() {
  const char* env = std::getenv("CHROMIUM");
  return std::filesystem::exists(env ? env : "/usr/bin/chromium");
}

TEST_F(PayloadE2eTest, ThePagesPanelPansTheHeadAndTheVideoFollows) {
  if (!has_chromium()) GTEST_SKIP() << "chromium not found (Debian package chromium)";
  write("p.yaml", kPayloads);
  Child veh = vehicle_with({});
  Child drv = drive_ocu();
  usleep(1500000);
  const int rc = node("page",
                      {script("page_payload.mjs"), "http://" + ocu_addr() + "/",
                       (dir_ / "page.json").string(), (dir_ / "page.png").string()},
                      45.0);
  stop(drv, veh);
  ASSERT_EQ(rc, 0) << node_err_ << slurp_file(dir_ / "page.json");
  const nlohmann::json r = read_json(dir_ / "page.json");
  EXPECT_TRUE(r["panel_visible"].get<bool>());
  EXPECT_EQ(r["load_rows"], nlohmann::json::array({"mast_light", "winch"}));
  // Two presses of the left button: 30 degrees left.
  EXPECT_NEAR(r["head"]["pan_deg"].get<double>(), 30.0, 0.1);
  EXPECT_NEAR(r["head"]["cmd_pan_deg"].get<double>(), 30.0, 1e-9);
  // The tree 20 m ahead: at the image's centre before, 30 degrees to the right after (fx = 400
  // px at 640 px and 77.3 degrees: 231 px), in the video the page shows.
  ASSERT_TRUE(r["before"].is_object()) << r.dump(1);
  ASSERT_TRUE(r["after"].is_object()) << r.dump(1);
  const double w = r["before"]["width"].get<double>();
  std::printf("measured: the tree at column %.1f before, %.1f after the pan (width %.0f px)\n",
              r["before"]["column"].get<double>(), r["after"]["column"].get<double>(), w);
  const double fx = 0.5 * w / std::tan(0.5 * 77.3 * M_PI / 180.0);
  EXPECT_NEAR(r["before"]["column"].get<double>(), 0.5 * (w - 1), 8.0);
  EXPECT_NEAR(r["after"]["column"].get<double>(),
              0.5 * (w - 1) + fx * std::tan(30.0 * M_PI / 180.0), 10.0);
  // The fault on its row, with the reset button; the switch shows it off.
  EXPECT_EQ(r["fault_text"].get<std::string>().rfind("OVER-CURRENT ", 0), 0u);
  EXPECT_TRUE(r["reset_visible"].get<bool>());
  EXPECT_FALSE(r["switch_on"].get<bool>());
}

}  // namespace
}  // namespace vcm::testing
