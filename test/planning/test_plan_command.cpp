// `vcm plan` end to end through the binary (DESIGN.md section 3).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "planning/independent_check.hpp"
#include "vcm/planning/map_io.hpp"
#include "vcm_command.hpp"

namespace {

namespace fs = std::filesystem;

using Result = vcm::testing::CommandResult;
using vcm::testing::slurp;

class PlanCommand : public vcm::testing::VcmCommandTest {
 protected:
  void SetUp() override {
    VcmCommandTest::SetUp();
    // 20 x 10 cells of 0.5 m, a wall at column 10 with a door at row 2.
    vcm::GridMap m(20, 10, 0.5, vcm::Vec2(1.0, -2.0));
    for (int r = 0; r < 10; ++r) {
      if (r != 2) m.set(10, r, vcm::GridMap::kOccupied);
    }
    map_ = m;
    vcm::planning::save_map_server(m, (dir_ / "m.yaml").string());
    std::ofstream(dir_ / "t.map") << "type octile\nheight 3\nwidth 4\nmap\n....\n.@@.\n....\n";
  }
  Result run(const std::string& args) const { return VcmCommandTest::run("plan " + args); }
  vcm::GridMap map_;
};

TEST_F(PlanCommand, SolvedPrintsOneJsonLineAndWritesTheCsv) {
  const Result r = run("--map m.yaml --start 2.25,1.25 --goal 10.25,1.25 --radius 0 --out p.csv");
  ASSERT_EQ(r.code, 0) << r.err;
  ASSERT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j.size(), 4u) << r.out;
  EXPECT_TRUE(j.at("solved").get<bool>());
  EXPECT_EQ(j.at("planner"), "rrtconnect");
  EXPECT_GT(j.at("length_m").get<double>(), 8.0);
  EXPECT_GE(j.at("time_ms").get<double>(), 0.0);
  std::istringstream csv(slurp(dir_ / "p.csv"));
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line, "x,y");
  vcm::Path p;
  while (std::getline(csv, line)) {
    double x, y;
    char comma;
    std::istringstream ls(line);
    ASSERT_TRUE(ls >> x >> comma >> y) << line;
    p.points.emplace_back(x, y);
  }
  EXPECT_NEAR(p.length(), j.at("length_m").get<double>(), 1e-6);
  EXPECT_TRUE(vcm::test::path_violation(map_, p, {2.25, 1.25}, {10.25, 1.25}).empty());
}

TEST_F(PlanCommand, YawGivesAThreeColumnCsvAndMovingAiMapsWork) {
  const Result r =
      run("--map t.map --start 0.5,1.5,90 --goal 3.5,1.5 --radius 0 --planner "
          "bitstar --time 0.2 --out q.csv");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(nlohmann::json::parse(r.out).at("solved").get<bool>()) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out).at("planner"), "bitstar");
  const std::string csv = slurp(dir_ / "q.csv");
  EXPECT_EQ(csv.substr(0, 8), "x,y,yaw\n");
  EXPECT_NE(csv.find("0.5,1.5,1.57079"), std::string::npos) << csv;
}

TEST_F(PlanCommand, NotSolvedStillExitsZero) {
  // The default radius (the 15 t vehicle, 3.6 m) does not fit into this 5 m x 10 m map.
  const Result r = run("--map m.yaml --start 2.25,1.25 --goal 10.25,1.25 --out p.csv");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_FALSE(j.at("solved").get<bool>());
  EXPECT_TRUE(j.at("length_m").is_null());
  EXPECT_NE(r.err.find("invalid_start"), std::string::npos) << r.err;
  EXPECT_EQ(slurp(dir_ / "p.csv"), "x,y\n");
}

TEST_F(PlanCommand, BadArgumentsAndFilesExitTwo) {
  Result r = run("--map m.yaml --goal 10.25,1.25");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--start"), std::string::npos) << r.err;
  r = run("--map m.yaml --start 2.25,1.25 --goal 10.25,1.25 --planner dijkstra");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--planner"), std::string::npos) << r.err;
  r = run("--map m.yaml --start 2.25 --goal 10.25,1.25");
  EXPECT_EQ(r.code, 2);
  r = run("--map m.yaml --start 2.25,1.25 --goal 10.25,1.25 --time -1");
  EXPECT_EQ(r.code, 2);
  r = run("--map m.yaml --start 2.25,1.25 --goal 10.25,1.25 --radius -2");
  EXPECT_EQ(r.code, 2);
  std::ofstream(dir_ / "bad.map") << "type octile\nheight 2\nwidth 2\nmap\n..\n.?\n";
  r = run("--map bad.map --start 0.5,0.5 --goal 1.5,0.5");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("bad.map:6"), std::string::npos) << r.err;
  r = run("--map nothere.yaml --start 0.5,0.5 --goal 1.5,0.5");
  EXPECT_EQ(r.code, 2);
  r = run("--start 0.5,0.5 --goal 1.5,0.5");
  EXPECT_EQ(r.code, 2);
}

}  // namespace
