// End-to-end tests through the `vcm` command (DESIGN.md section 3 contracts).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "vcm_command.hpp"

namespace {

namespace fs = std::filesystem;

using Result = vcm::testing::CommandResult;
using vcm::testing::slurp;

class Cli : public vcm::testing::VcmCommandTest {};

TEST_F(Cli, SimWithNoArgumentsCompletesTheDefaultMission) {
  const Result r = run("sim");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("completed"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("goal reached"), std::string::npos) << r.out;
  const auto j = nlohmann::json::parse(slurp(dir_ / "vcm-out" / "summary.json"));
  EXPECT_TRUE(j["completed"].get<bool>());
  EXPECT_EQ(j["scenario"], "default");
  EXPECT_EQ(j["controller"], "rule");
  EXPECT_EQ(j["waypoints_reached"], j["waypoints_total"]);
  EXPECT_TRUE(j["perception_precision"].is_number());  // DESIGN.md: --map perceived by default
  EXPECT_TRUE(fs::exists(dir_ / "vcm-out" / "log.csv"));
}

TEST_F(Cli, TwoRunsGiveIdenticalSummariesApartFromTimings) {
  ASSERT_EQ(run("sim --quiet --out a").code, 0);
  ASSERT_EQ(run("sim --quiet --out b").code, 0);
  auto ja = nlohmann::ordered_json::parse(slurp(dir_ / "a" / "summary.json"));
  auto jb = nlohmann::ordered_json::parse(slurp(dir_ / "b" / "summary.json"));
  for (const char* k : {"ctrl_ms_p50", "ctrl_ms_p99", "ctrl_ms_max", "wall_time_s",
                        "perception_ms_p50", "perception_ms_p99"}) {
    ASSERT_TRUE(ja.contains(k));
    ja.erase(k);
    jb.erase(k);
  }
  EXPECT_EQ(ja.dump(), jb.dump());
}

TEST_F(Cli, QuietPrintsNothingAndSeedOverrides) {
  const Result r = run("sim --quiet --map truth --seed 17 --out q");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(r.out.empty()) << r.out;
  EXPECT_TRUE(r.err.empty()) << r.err;
  const auto j = nlohmann::json::parse(slurp(dir_ / "q" / "summary.json"));
  EXPECT_EQ(j["seed"], 17);
}

TEST_F(Cli, ScenarioFileIsUsed) {
  const Result r = run("sim --quiet --map truth --scenario '" VCM_SOURCE_DIR
                       "/config/scenarios/mud_loop.yaml' --out m");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(slurp(dir_ / "m" / "summary.json"));
  EXPECT_EQ(j["scenario"], "mud_loop");
}

TEST_F(Cli, UnknownScenarioKeyExitsTwoWithFileLineAndKey) {
  write("bad.yaml", "name: bad\nmission:\n  speed_mps: 3\n  sped: 4\n");
  const Result r = run("sim --scenario bad.yaml");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("bad.yaml:4"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("mission.sped"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir_ / "vcm-out" / "summary.json"));
}

TEST_F(Cli, MalformedScenarioExitsTwoWithFileAndLine) {
  write("broken.yaml", "name: x\nworld: [1, 2\n");
  const Result r = run("sim --scenario broken.yaml");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("broken.yaml:"), std::string::npos) << r.err;
}

TEST_F(Cli, MissingScenarioFileExitsTwo) {
  const Result r = run("sim --scenario nope.yaml");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("nope.yaml"), std::string::npos) << r.err;
}

TEST_F(Cli, BadArgumentsExitTwo) {
  EXPECT_EQ(run("sim --controller lqr").code, 2);
  EXPECT_EQ(run("sim --no-such-flag").code, 2);
  EXPECT_EQ(run("sim --seed banana").code, 2);
  EXPECT_EQ(run("").code, 2);
  EXPECT_EQ(run("fly").code, 2);
}

// VCM_CONFIG_DIR points the runtime at a copy of config/; its estimator/slip.yaml is the tuning.
TEST_F(Cli, EstimatorTuningComesFromTheConfigFolder) {
  const fs::path cfg = dir_ / "cfg";
  fs::copy(VCM_SOURCE_DIR "/config", cfg, fs::copy_options::recursive);
  struct EnvGuard {
    explicit EnvGuard(const std::string& v) { ::setenv("VCM_CONFIG_DIR", v.c_str(), 1); }
    ~EnvGuard() { ::unsetenv("VCM_CONFIG_DIR"); }
  } env(cfg.string());
  auto heading_rms = [&](const std::string& out) {
    const Result r = run("sim --quiet --map truth --out " + out);
    EXPECT_EQ(r.code, 0) << r.err;
    return nlohmann::json::parse(slurp(dir_ / out / "summary.json"))["est_heading_rms_deg"]
        .get<double>();
  };
  const double shipped = heading_rms("a");
  // A side slip that barely walks separates yaw from the GNSS course sooner (docs/ESTIMATOR.md).
  std::ofstream(cfg / "estimator" / "slip.yaml")
      << "side_slip_walk: 0.0003\ninitial_side_slip_sigma: 0.003\n";
  const double tuned = heading_rms("b");
  EXPECT_LT(tuned, 0.8 * shipped) << "shipped " << shipped;
  std::ofstream(cfg / "estimator" / "slip.yaml") << "free_track_ratio: 1.5\n";
  const Result bad = run("sim --quiet --map truth --out c");
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("estimator/slip.yaml"), std::string::npos) << bad.err;
  EXPECT_NE(bad.err.find("free_track_ratio"), std::string::npos) << bad.err;
  EXPECT_FALSE(fs::exists(dir_ / "c" / "summary.json"));
}

TEST_F(Cli, MapPerceivedRunsAndReportsPerception) {
  // A 15 m drive past a tree: the perception keys are numbers; with --map truth, null.
  write("p.yaml",
        "name: p\nduration_s: 15\nworld: {size_m: [60, 40], terrain: {default: sandy_loam, "
        "regions: []}, hills: [], obstacles: [{x: 18, y: 26, radius_m: 1.0}]}\n"
        "start: {x: 5, y: 20, yaw_deg: 0}\n"
        "mission: {behavior: waypoints, waypoints: [[20, 20]], speed_mps: 4}\n");
  const char* keys[] = {"perception_precision", "perception_recall", "perception_ms_p50",
                        "perception_ms_p99"};
  Result r = run("sim --quiet --scenario p.yaml --map perceived --out per");
  ASSERT_EQ(r.code, 0) << r.err;
  auto j = nlohmann::json::parse(slurp(dir_ / "per" / "summary.json"));
  EXPECT_TRUE(j["completed"].get<bool>()) << j.dump();
  for (const char* k : keys) EXPECT_TRUE(j[k].is_number()) << k << " " << j.dump();
  r = run("sim --quiet --scenario p.yaml --map truth --out tru");
  ASSERT_EQ(r.code, 0) << r.err;
  j = nlohmann::json::parse(slurp(dir_ / "tru" / "summary.json"));
  for (const char* k : keys) EXPECT_TRUE(j.contains(k) && j[k].is_null()) << k;
  EXPECT_EQ(run("sim --map lidar").code, 2);
}

TEST_F(Cli, MissingArgumentsOfTrialAndPlanExitTwoNamingThem) {
  Result r = run("trial --out x");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--scenarios"), std::string::npos) << r.err;
  r = run("trial --scenarios a.yaml --out x");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--controllers"), std::string::npos) << r.err;
  r = run("trial --scenarios nope.yaml --controllers pid --out x");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("nope.yaml"), std::string::npos) << r.err;
  r = run("trial --scenarios nope.yaml --controllers pid --seeds 3-1 --out x");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--seeds"), std::string::npos) << r.err;
}

TEST_F(Cli, HelpExitsZero) {
  const Result r = run("sim --help");
  EXPECT_EQ(r.code, 0);
  EXPECT_NE(r.out.find("--scenario"), std::string::npos);
}

}  // namespace

namespace {

TEST_F(Cli, IdentifyThrustSlipWritesTheSoilsCurve) {
  const Result r = run("identify --thrust-slip --soil mud --out ts.yaml");
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string y = slurp(dir_ / "ts.yaml");
  EXPECT_NE(y.find("thrust_slip:"), std::string::npos) << y;
  EXPECT_NE(y.find("soil: mud"), std::string::npos) << y;
  const size_t at = y.find("\n  mu: ");
  ASSERT_NE(at, std::string::npos) << y;
  EXPECT_NEAR(std::stod(y.substr(at + 7)), 0.29, 0.005) << y;  // the plant's mud
  const Result bad = run("identify --thrust-slip --speed-noise -1");
  EXPECT_EQ(bad.code, 2) << bad.err;
  EXPECT_NE(bad.err.find("speed_noise_mps"), std::string::npos) << bad.err;
}

}  // namespace
