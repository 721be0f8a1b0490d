// Map file formats: map_server YAML + PGM, MovingAI .map and .scen; malformed files are refused
// with file and line.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>

#include "vcm/core/error.hpp"
#include "vcm/planning/map_io.hpp"

namespace {

namespace fs = std::filesystem;
namespace vp = vcm::planning;
using vcm::GridMap;

class MapFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("vcm_mapio_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name, std::ios::binary) << text;
    return (dir_ / name).string();
  }
  // Expects a ConfigError whose message contains every fragment.
  template <typename F>
  void expect_error(F&& f, const std::vector<std::string>& fragments) {
    try {
      f();
      ADD_FAILURE() << "no ConfigError";
    } catch (const vcm::ConfigError& e) {
      for (const auto& frag : fragments) {
        EXPECT_NE(std::string(e.what()).find(frag), std::string::npos)
            << "'" << frag << "' not in: " << e.what();
      }
    }
  }
  fs::path dir_;
};

TEST_F(MapFiles, MapServerRoundTripKeepsCellsResolutionAndOrigin) {
  GridMap m(7, 5, 0.25, vcm::Vec2(-3.5, 12.0));
  std::mt19937 rng(3);
  for (int r = 0; r < 5; ++r) {
    for (int c = 0; c < 7; ++c) {
      const int k = static_cast<int>(rng() % 3);
      m.set(c, r, k == 0 ? GridMap::kFree : (k == 1 ? GridMap::kOccupied : GridMap::kUnknown));
    }
  }
  const std::string y = (dir_ / "m.yaml").string();
  vp::save_map_server(m, y);
  ASSERT_TRUE(fs::exists(dir_ / "m.pgm"));
  const GridMap back = vp::load_map_server(y);
  ASSERT_EQ(back.width(), 7);
  ASSERT_EQ(back.height(), 5);
  EXPECT_DOUBLE_EQ(back.resolution(), 0.25);
  EXPECT_DOUBLE_EQ(back.origin().x(), -3.5);
  EXPECT_DOUBLE_EQ(back.origin().y(), 12.0);
  for (int r = 0; r < 5; ++r) {
    for (int c = 0; c < 7; ++c) ASSERT_EQ(back.at(c, r), m.at(c, r)) << c << "," << r;
  }
}

TEST_F(MapFiles, MapServerP2RowsAreFlippedAndThresholdsApply) {
  // Image row 0 is the top: the black pixel at the top-left is GridMap cell (0, height-1).
  write("a.pgm", "P2\n# comment\n3 2\n255\n0 255 128\n255 254 255\n");
  const std::string y = write("a.yaml",
                              "image: a.pgm\nresolution: 0.5\norigin: [1.0, 2.0, 0.0]\n"
                              "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n");
  const GridMap m = vp::load_map_server(y);
  EXPECT_EQ(m.at(0, 1), GridMap::kOccupied);
  EXPECT_EQ(m.at(1, 1), GridMap::kFree);
  EXPECT_EQ(m.at(2, 1), GridMap::kUnknown);  // p = 0.498: between the thresholds
  EXPECT_EQ(m.at(0, 0), GridMap::kFree);
  EXPECT_EQ(m.at(1, 0), GridMap::kFree);
  // negate: 1 swaps black and white.
  const std::string yn = write("n.yaml",
                               "image: a.pgm\nresolution: 0.5\norigin: [1.0, 2.0, 0.0]\n"
                               "negate: 1\noccupied_thresh: 0.65\nfree_thresh: 0.196\n");
  const GridMap n = vp::load_map_server(yn);
  EXPECT_EQ(n.at(0, 1), GridMap::kFree);
  EXPECT_EQ(n.at(1, 1), GridMap::kOccupied);
}

TEST_F(MapFiles, MapServerMalformedFilesNameFileAndLine) {
  write("ok.pgm", "P5\n2 2\n255\n\xff\xff\xff\xff");
  const std::string unknown =
      write("u.yaml", "image: ok.pgm\nresolution: 0.5\norigin: [0, 0, 0]\ncolour: red\n");
  expect_error([&] { vp::load_map_server(unknown); }, {"u.yaml:4", "colour"});
  const std::string no_res = write("r.yaml", "image: ok.pgm\norigin: [0, 0, 0]\n");
  expect_error([&] { vp::load_map_server(no_res); }, {"r.yaml", "resolution"});
  const std::string bad_origin =
      write("o.yaml", "image: ok.pgm\nresolution: 0.5\norigin: [0, 0]\n");
  expect_error([&] { vp::load_map_server(bad_origin); }, {"o.yaml:3", "origin"});
  const std::string yaw = write("y.yaml", "image: ok.pgm\nresolution: 0.5\norigin: [0, 0, 0.3]\n");
  expect_error([&] { vp::load_map_server(yaw); }, {"y.yaml:3", "yaw"});
  write("short.pgm", "P5\n4 4\n255\n\xff\xff");
  const std::string shortimg =
      write("s.yaml", "image: short.pgm\nresolution: 0.5\norigin: [0, 0, 0]\n");
  expect_error([&] { vp::load_map_server(shortimg); }, {"short.pgm:3", "expected 16"});
  write("p2.pgm", "P2\n2 2\n255\n0 0\n0 x\n");
  const std::string p2 = write("p2.yaml", "image: p2.pgm\nresolution: 0.5\norigin: [0, 0, 0]\n");
  expect_error([&] { vp::load_map_server(p2); }, {"p2.pgm:5", "grey value"});
  write("p6.pgm", "P6\n2 2\n255\n");
  const std::string p6 = write("p6.yaml", "image: p6.pgm\nresolution: 0.5\norigin: [0, 0, 0]\n");
  expect_error([&] { vp::load_map_server(p6); }, {"p6.pgm:1", "P5 or P2"});
  const std::string missing =
      write("m.yaml", "image: nothere.pgm\nresolution: 0.5\norigin: [0, 0, 0]\n");
  expect_error([&] { vp::load_map_server(missing); }, {"nothere.pgm", "cannot open"});
}

TEST_F(MapFiles, MovingAiCoordinatesAreColumnAndRowDownwards) {
  const std::string p = write("t.map", "type octile\r\nheight 2\r\nwidth 3\r\nmap\r\n.@.\r\nT.G");
  const GridMap m = vp::load_movingai_map(p);
  ASSERT_EQ(m.width(), 3);
  ASSERT_EQ(m.height(), 2);
  EXPECT_DOUBLE_EQ(m.resolution(), 1.0);
  EXPECT_EQ(m.at(1, 0), GridMap::kOccupied);  // column 1 of row 0 (the first map line)
  EXPECT_EQ(m.at(0, 1), GridMap::kOccupied);  // 'T'
  EXPECT_EQ(m.at(2, 1), GridMap::kFree);      // 'G'
  int c = -1, r = -1;
  ASSERT_TRUE(m.world_to_cell({1.5, 0.5}, &c, &r));
  EXPECT_EQ(c, 1);
  EXPECT_EQ(r, 0);
}

TEST_F(MapFiles, MovingAiMalformedFilesNameFileAndLine) {
  expect_error(
      [&] { vp::load_movingai_map(write("a.map", "type grid\nheight 1\nwidth 1\nmap\n.\n")); },
      {"a.map:1", "octile"});
  expect_error(
      [&] { vp::load_movingai_map(write("b.map", "type octile\nheight x\nwidth 1\nmap\n.\n")); },
      {"b.map:2", "height"});
  expect_error(
      [&] {
        vp::load_movingai_map(write("c.map", "type octile\nheight 2\nwidth 3\nmap\n...\n..\n"));
      },
      {"c.map:6", "expected 3"});
  expect_error(
      [&] {
        vp::load_movingai_map(write("d.map", "type octile\nheight 2\nwidth 2\nmap\n..\n.x\n"));
      },
      {"d.map:6", "column 2", "'x'"});
  expect_error(
      [&] { vp::load_movingai_map(write("e.map", "type octile\nheight 3\nwidth 1\nmap\n.\n.\n")); },
      {"e.map:7", "3 rows"});
  expect_error(
      [&] { vp::load_movingai_map(write("f.map", "type octile\nwidth 1\nheight 1\nmap\n.\n")); },
      {"f.map:2", "height"});
  expect_error(
      [&] { vp::load_movingai_map(write("g.map", "type octile\nheight 1\nwidth 1\nmap\n.\n.\n")); },
      {"g.map:6", "after the last"});
  expect_error([&] { vp::load_map(write("h.png", "")); }, {"h.png", ".yaml", ".map"});
}

TEST_F(MapFiles, ScenMalformedLinesNameFileAndLine) {
  const std::string ok = write("ok.scen", "version 1\n0\tx.map\t4\t4\t0\t1\t2\t3\t2.5\n");
  const auto s = vp::load_movingai_scen(ok);
  ASSERT_EQ(s.size(), 1u);
  EXPECT_EQ(s[0].line, 2);
  EXPECT_EQ(s[0].start_y, 1);
  EXPECT_DOUBLE_EQ(s[0].goal().y(), 3.5);
  expect_error([&] { vp::load_movingai_scen(write("a.scen", "version 2\n")); },
               {"a.scen:1", "version 1"});
  expect_error(
      [&] { vp::load_movingai_scen(write("b.scen", "version 1\n0\tx.map\t4\t4\t0\t1\t2\t3\n")); },
      {"b.scen:2", "9"});
  expect_error(
      [&] {
        vp::load_movingai_scen(write("c.scen", "version 1\n0\tx.map\t4\t4\t0\tq\t2\t3\t1\n"));
      },
      {"c.scen:2", "start_y"});
  expect_error(
      [&] {
        vp::load_movingai_scen(write("d.scen", "version 1\n0\tx.map\t4\t4\t0\t1\t9\t3\t1\n"));
      },
      {"d.scen:2", "outside"});
}

}  // namespace
