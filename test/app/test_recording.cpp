// `vcm sim --record` and `vcm replay` end to end: the recording does not change the run, a reader
// we did not write (@mcap/core, node) opens it, replay reproduces the recorded estimate bit for
// bit, another estimator is scored against the recorded truth, bad files exit 2 naming the file.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "vcm/drivers/mcap.hpp"
#include "vcm_command.hpp"

namespace {

namespace fs = std::filesystem;
using Result = vcm::testing::CommandResult;
using vcm::testing::slurp;

class Recording : public vcm::testing::VcmCommandTest {
 protected:
  // The default mission on the true map (under a second), recorded.
  void record(const std::string& extra = "") {
    const Result r = run("sim --quiet --map truth --seed 4 --out rec --record rec.mcap " + extra);
    ASSERT_EQ(r.code, 0) << r.err;
  }
  static std::vector<std::string> split(const std::string& line) {
    std::vector<std::string> out;
    std::stringstream ss(line);
    std::string item;
    while (std::getline(ss, item, ',')) out.push_back(item);
    return out;
  }
};

nlohmann::ordered_json without_timings(const fs::path& p) {
  auto j = nlohmann::ordered_json::parse(slurp(p));
  for (const char* k : {"ctrl_ms_p50", "ctrl_ms_p99", "ctrl_ms_max", "wall_time_s",
                        "perception_ms_p50", "perception_ms_p99"}) {
    j.erase(k);
  }
  return j;
}

TEST_F(Recording, DoesNotChangeTheRun) {
  record();
  ASSERT_EQ(run("sim --quiet --map truth --seed 4 --out plain").code, 0);
  EXPECT_EQ(without_timings(dir_ / "rec" / "summary.json").dump(),
            without_timings(dir_ / "plain" / "summary.json").dump());
  EXPECT_EQ(slurp(dir_ / "rec" / "log.csv").size(), slurp(dir_ / "plain" / "log.csv").size());
  EXPECT_GT(fs::file_size(dir_ / "rec.mcap"), 100000u);
}

TEST_F(Recording, PerceivedMapRunWithCameraIsUnchangedToo) {
  const std::string sc = std::string(VCM_SOURCE_DIR) + "/config/scenarios/straight_at_speed.yaml";
  Result r = run("sim --quiet --scenario " + sc + " --out rec --record rec.mcap");
  ASSERT_EQ(r.code, 0) << r.err;
  r = run("sim --quiet --scenario " + sc + " --out plain");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(without_timings(dir_ / "rec" / "summary.json").dump(),
            without_timings(dir_ / "plain" / "summary.json").dump());
  const vcm::drivers::mcap::File f = vcm::drivers::mcap::read_file((dir_ / "rec.mcap").string());
  const auto* cam = f.channel("/vcm/camera/left");
  ASSERT_NE(cam, nullptr);
  EXPECT_EQ(f.schemas.at(cam->schema_id).name, "foxglove.RawImage");
  long frames = 0;
  for (const auto& m : f.messages) frames += m.channel_id == cam->id;
  const auto s = nlohmann::json::parse(slurp(dir_ / "rec" / "summary.json"));
  // 1 Hz by default: one frame per simulated second, give or take the ends.
  EXPECT_NEAR(frames, s["sim_time_s"].get<double>(), 2.0);
  // The laser scans likewise, as point clouds of float32 x, y, z.
  const auto* laser = f.channel("/vcm/laser");
  ASSERT_NE(laser, nullptr);
  EXPECT_EQ(f.schemas.at(laser->schema_id).name, "foxglove.PointCloud");
  long scans = 0;
  for (const auto& m : f.messages) {
    if (m.channel_id != laser->id) continue;
    ++scans;
    const auto pc = nlohmann::json::parse(m.data);
    ASSERT_EQ(pc["point_stride"], 12);
    ASSERT_EQ(pc["fields"].size(), 3u);
    const std::string b64 = pc["data"].get<std::string>();
    const size_t pad =
        b64.empty() ? 0 : (b64.back() == '=') + (b64.size() > 1 && b64[b64.size() - 2] == '=');
    const size_t bytes = b64.size() / 4 * 3 - pad;
    EXPECT_EQ(bytes % 12, 0u);
    EXPECT_GT(bytes / 12, 1000u);  // a 32 x 1024 scan among the trees and the ground
  }
  EXPECT_NEAR(scans, s["sim_time_s"].get<double>(), 2.0);
}

TEST_F(Recording, OpensWithAReaderWeDidNotWrite) {
  const fs::path d = VCM_OCU_TEST_DIR;
  if (std::system("node --version > /dev/null 2>&1") != 0) GTEST_SKIP() << "node not found";
  if (!fs::exists(d / "node_modules/@mcap/core") ||
      !fs::exists(d / "node_modules/@foxglove/schemas")) {
    GTEST_SKIP() << "@mcap/core or @foxglove/schemas not installed (npm ci in test/ocu)";
  }
  record();
  const std::string topics =
      "/vcm/encoders /vcm/imu /vcm/gnss /vcm/dbw/feedback /vcm/dbw/command /vcm/estimate "
      "/vcm/state /vcm/log /tf /vcm/location /vcm/truth /vcm/health /vcm/map /vcm/path";
  const std::string cmd = "cd '" + d.string() + "' && node mcap_check.mjs '" +
                          (dir_ / "rec.mcap").string() + "' " + topics + " > '" +
                          (dir_ / "node.json").string() + "' 2>&1";
  const int rc = std::system(cmd.c_str());
  const std::string out = slurp(dir_ / "node.json");
  ASSERT_EQ(rc, 0) << out;
  const auto j = nlohmann::json::parse(out);
  EXPECT_TRUE(j["errors"].empty()) << out;
  EXPECT_GT(j["chunks"].get<int>(), 1) << out;
  EXPECT_EQ(j["schemas"]["foxglove.FrameTransform"], "foxglove");
  EXPECT_EQ(j["schemas"]["foxglove.LocationFix"], "foxglove");
  EXPECT_EQ(j["schemas"]["foxglove.Log"], "foxglove");
  EXPECT_EQ(j["schemas"]["vcm.Estimate"], "in file");
  // The estimate and the truth once per control step, the IMU at its 100 Hz.
  EXPECT_EQ(j["channels"]["/vcm/estimate"], j["channels"]["/vcm/truth"]);
  const auto s = nlohmann::json::parse(slurp(dir_ / "rec" / "summary.json"));
  EXPECT_NEAR(j["channels"]["/vcm/imu"].get<double>(), 100.0 * s["sim_time_s"].get<double>(), 5.0);
}

TEST_F(Recording, ReplayReproducesTheEstimateBitForBit) {
  record();
  const Result r = run("replay rec.mcap --out rep");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto s = nlohmann::json::parse(slurp(dir_ / "rep" / "summary.json"));
  EXPECT_TRUE(s["estimate_identical"].get<bool>()) << s.dump(2);
  EXPECT_EQ(s["estimator"], "slip");
  // Every recorded estimate against the replayed log.csv, value by value (17 digits round-trip).
  const vcm::drivers::mcap::File f = vcm::drivers::mcap::read_file((dir_ / "rec.mcap").string());
  const auto* est = f.channel("/vcm/estimate");
  ASSERT_NE(est, nullptr);
  std::ifstream log(dir_ / "rep" / "log.csv");
  std::string line;
  std::getline(log, line);
  const std::vector<std::string> head = split(line);
  ASSERT_EQ(head[1], "est_x");
  long n = 0;
  for (const auto& m : f.messages) {
    if (m.channel_id != est->id) continue;
    ASSERT_TRUE(std::getline(log, line)) << "replay has fewer steps than the recording";
    const auto e = nlohmann::json::parse(m.data);
    const std::vector<std::string> c = split(line);
    ASSERT_GE(c.size(), 10u);
    ASSERT_EQ(std::stod(c[0]), e["step_t"].get<double>());
    const char* keys[] = {"x", "y", "yaw", "vx", "wz", "slip_l", "slip_r", "position_sigma_m"};
    for (int k = 0; k < 8; ++k) {
      if (e[keys[k]].is_null()) continue;
      ASSERT_EQ(std::stod(c[1 + k]), e[keys[k]].get<double>()) << keys[k] << " at t = " << c[0];
    }
    ASSERT_EQ(c[9] == "1", e["valid"].get<bool>());
    ++n;
  }
  EXPECT_FALSE(std::getline(log, line)) << "replay has more steps than the recording";
  EXPECT_EQ(n, s["steps"].get<long>());
  EXPECT_GT(n, 1000);
  // The recorded estimate scored on the recorded truth: the figures of the run itself.
  const auto sim = nlohmann::json::parse(slurp(dir_ / "rec" / "summary.json"));
  EXPECT_EQ(s["recorded_est_position_rms_m"], sim["est_position_rms_m"]);
  EXPECT_EQ(s["est_position_rms_m"], sim["est_position_rms_m"]);
  EXPECT_EQ(s["est_heading_rms_deg"], sim["est_heading_rms_deg"]);
  EXPECT_EQ(s["est_slip_rms"], sim["est_slip_rms"]);
  // The same controller on the same estimate, open loop: the recorded commands again.
  EXPECT_EQ(s["throttle_diff_rms"].get<double>(), 0.0);
  EXPECT_EQ(s["gear_differs"].get<long>(), 0);
}

// A derated mission (65 deg C, a hot transmission on a climb): the recorded temperatures are
// replayed to the health monitor, so the replayed commands are the recorded, derated ones.
TEST_F(Recording, ReplayOfADeratedMissionGivesItsCommandsAgain) {
  const std::string scenario =
      std::string(VCM_SOURCE_DIR) + "/config/scenarios/health/hot_climb.yaml";
  const Result r =
      run("sim --quiet --map truth --scenario '" + scenario + "' --out rec --record rec.mcap");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto sim = nlohmann::json::parse(slurp(dir_ / "rec" / "summary.json"));
  ASSERT_GT(sim["derating_s"].get<double>(), 30.0);
  const vcm::drivers::mcap::File f = vcm::drivers::mcap::read_file((dir_ / "rec.mcap").string());
  ASSERT_NE(f.channel("/vcm/health"), nullptr);
  const Result rp = run("replay rec.mcap --out rep");
  ASSERT_EQ(rp.code, 0) << rp.err;
  const auto s = nlohmann::json::parse(slurp(dir_ / "rep" / "summary.json"));
  EXPECT_TRUE(s["estimate_identical"].get<bool>()) << s.dump(2);
  EXPECT_EQ(s["throttle_diff_rms"].get<double>(), 0.0) << s.dump(2);
}

TEST_F(Recording, ReplayWithAnotherEstimatorIsScoredOnTheRecordedTruth) {
  record();
  const Result r = run("replay rec.mcap --estimator noslip --out rep");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto s = nlohmann::json::parse(slurp(dir_ / "rep" / "summary.json"));
  EXPECT_FALSE(s["estimate_identical"].get<bool>());
  EXPECT_EQ(s["estimator"], "noslip");
  EXPECT_EQ(s["recorded_estimator"], "slip");
  ASSERT_TRUE(s["est_position_rms_m"].is_number()) << s.dump(2);
  EXPECT_NE(s["est_position_rms_m"], s["recorded_est_position_rms_m"]);
  EXPECT_GT(s["est_position_rms_m"].get<double>(), 0.0);
  EXPECT_LT(s["est_position_rms_m"].get<double>(), 50.0);
  // Its controller saw another estimate: its commands are not the recorded ones.
  EXPECT_GT(s["throttle_diff_rms"].get<double>(), 0.0);
}

TEST_F(Recording, BadRecordingsExitTwoNamingTheFile) {
  record();
  const std::string bytes = slurp(dir_ / "rec.mcap");
  std::ofstream(dir_ / "cut.mcap", std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  Result r = run("replay cut.mcap --out rep");
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("cut.mcap"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("offset"), std::string::npos) << r.err;
  r = run("replay missing.mcap --out rep");
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("missing.mcap"), std::string::npos) << r.err;
  r = run("replay rec.mcap --estimator kalman --out rep");
  EXPECT_EQ(r.code, 2) << r.err;
  r = run("sim --quiet --map truth --record-camera-hz -1 --record x.mcap --out o");
  EXPECT_EQ(r.code, 2) << r.err;
  r = run("sim --quiet --map truth --record /nonexistent/dir/x.mcap --out o");
  EXPECT_NE(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("/nonexistent/dir/x.mcap"), std::string::npos) << r.err;
}

TEST_F(Recording, AConfigFolderWithoutFoxglovesSchemasIsABadInput) {
  // A copy of config/ without mcap/: the recording cannot write foxglove.* schemas.
  fs::copy(fs::path(VCM_SOURCE_DIR) / "config", dir_ / "config", fs::copy_options::recursive);
  fs::remove_all(dir_ / "config" / "mcap");
  const std::string env = "VCM_CONFIG_DIR='" + (dir_ / "config").string() + "' ";
  ASSERT_EQ(std::system((env + "true").c_str()), 0);
  const std::string cmd = "cd '" + dir_.string() + "' && " + env +
                          "'" VCM_BINARY
                          "' sim --quiet --map truth --record x.mcap --out o > out.txt 2> err.txt";
  const int st = std::system(cmd.c_str());
  ASSERT_TRUE(WIFEXITED(st));
  EXPECT_EQ(WEXITSTATUS(st), 2);
  const std::string err = slurp(dir_ / "err.txt");
  EXPECT_NE(err.find("foxglove.Log.json"), std::string::npos) << err;
  // Without --record the same folder runs.
  const std::string plain = "cd '" + dir_.string() + "' && " + env +
                            "'" VCM_BINARY "' sim --quiet --map truth --out p > /dev/null 2>&1";
  EXPECT_EQ(std::system(plain.c_str()), 0);
}

}  // namespace
