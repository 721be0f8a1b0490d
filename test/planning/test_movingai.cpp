// The MovingAI benchmark maps in ../shared/data/movingai (VCM_DATA_DIR): reader checks against
// the data README, the grid search against every .scen optimum, and a subset of problems solved
// by the OMPL planner with every path checked independently.
#include <gtest/gtest.h>

#include <filesystem>

#include "planning/independent_check.hpp"
#include "vcm/planning/grid_search.hpp"
#include "vcm/planning/map_io.hpp"
#include "vcm/planning/planner.hpp"

namespace {

namespace fs = std::filesystem;
namespace vp = vcm::planning;
using vcm::GridMap;

fs::path data_dir() {
  return fs::path(VCM_DATA_DIR) / "movingai";
}

#define REQUIRE_DATA()                                                                \
  if (!fs::exists(data_dir() / "arena.map")) {                                        \
    GTEST_SKIP() << "MovingAI data not found at " << data_dir()                       \
                 << " (set the CMake cache variable VCM_DATA_DIR to ../shared/data)"; \
  }

struct Counts {
  const char* name;
  int width, height, free, blocked;
};

const Counts kMaps[] = {
    {"Berlin_0_256", 256, 256, 48147, 17389},
    {"maze512-1-0", 512, 512, 131071, 131073},
    {"8room_000", 512, 512, 206642, 54913 + 589},
    {"random512-10-0", 512, 512, 235900, 26214 + 30},
    {"arena", 49, 49, 2054, 347},
    {"den312d", 65, 81, 2445, 255 + 2565},
};

TEST(MovingAi, SizesAndCellCountsMatchTheDataReadme) {
  REQUIRE_DATA();
  for (const Counts& c : kMaps) {
    SCOPED_TRACE(c.name);
    const GridMap m = vp::load_movingai_map((data_dir() / (std::string(c.name) + ".map")).string());
    EXPECT_EQ(m.width(), c.width);
    EXPECT_EQ(m.height(), c.height);
    int free = 0, blocked = 0;
    for (int r = 0; r < m.height(); ++r) {
      for (int col = 0; col < m.width(); ++col) (m.occupied(col, r) ? blocked : free)++;
    }
    EXPECT_EQ(free, c.free);
    EXPECT_EQ(blocked, c.blocked);
  }
}

TEST(MovingAi, Den312dIsNotTransposed) {
  REQUIRE_DATA();
  // Every .scen start and goal is a free cell (data README): with width and height swapped,
  // cells with x >= 65 or y >= 81 would not even exist.
  const GridMap m = vp::load_movingai_map((data_dir() / "den312d.map").string());
  ASSERT_EQ(m.width(), 65);
  ASSERT_EQ(m.height(), 81);
  const auto scen = vp::load_movingai_scen((data_dir() / "den312d.map.scen").string());
  ASSERT_EQ(scen.size(), 320u);
  int max_y = 0;
  for (const auto& p : scen) {
    EXPECT_FALSE(m.occupied(p.start_x, p.start_y)) << "line " << p.line;
    EXPECT_FALSE(m.occupied(p.goal_x, p.goal_y)) << "line " << p.line;
    EXPECT_EQ(p.map_width, 65);
    EXPECT_EQ(p.map_height, 81);
    max_y = std::max({max_y, p.start_y, p.goal_y});
  }
  EXPECT_GE(max_y, 65) << "some problem must use a row that exists only untransposed";
}

// The grid search reproduces the .scen optimum (8-connected, no corner cutting), which checks the
// reader, the coordinate convention and the corner rule together.
TEST(MovingAi, GridSearchMatchesEveryScenOptimum) {
  REQUIRE_DATA();
  for (const Counts& c : kMaps) {
    SCOPED_TRACE(c.name);
    const std::string base = (data_dir() / c.name).string();
    const GridMap m = vp::load_movingai_map(base + ".map");
    const vp::GridCollisionChecker checker(m);
    const auto scen = vp::load_movingai_scen(base + ".map.scen");
    const size_t stride = scen.size() > 400 ? 25 : 1;  // all of arena and den312d
    int n = 0;
    for (size_t i = 0; i < scen.size(); i += stride) {
      const auto& p = scen[i];
      const vp::GridSearchResult g = vp::grid_astar(checker, p.start(), p.goal());
      ASSERT_TRUE(g.found) << "line " << p.line;
      ASSERT_NEAR(g.cost_m, p.optimal_length, 1e-3 + 1e-4 * p.optimal_length) << "line " << p.line;
      ++n;
    }
    EXPECT_GT(n, 10);
  }
}

TEST(MovingAi, ScenSubsetSolvedWithIndependentlyValidPaths) {
  REQUIRE_DATA();
  for (const Counts& c : kMaps) {
    SCOPED_TRACE(c.name);
    const std::string base = (data_dir() / c.name).string();
    const GridMap m = vp::load_movingai_map(base + ".map");
    const vp::GridCollisionChecker checker(m);
    const auto scen = vp::load_movingai_scen(base + ".map.scen");
    const size_t stride = std::max<size_t>(10, scen.size() / 8);
    for (size_t i = stride / 2; i < scen.size(); i += stride) {
      const auto& p = scen[i];
      vp::PlannerOptions o;  // rrtconnect, 1 s, grid guidance
      o.seed = 1;
      const vp::PlanResult r =
          vp::plan(checker, {p.start().x(), p.start().y(), 0}, {p.goal().x(), p.goal().y(), 0}, o);
      ASSERT_EQ(r.status, vp::PlanStatus::kSolved) << "line " << p.line << ": " << r.message;
      const std::string v = vcm::test::path_violation(m, r.path, p.start(), p.goal());
      ASSERT_TRUE(v.empty()) << "line " << p.line << ": " << v;
      EXPECT_NEAR(r.length_m, r.path.length(), 1e-9);
      // Lower bounds: the straight line; and any-angle paths beat the 8-connected optimum by at
      // most 1 - 1/1.0824 = 7.6 % in the open, more where one-cell corridors zig-zag (a staircase
      // corridor: sqrt(2) instead of 2 per step; the bench measured 0.81 on maze512-1-0), so 0.7
      // catches a wrong scale or a path through walls without rejecting legal any-angle paths.
      // Upper bound: the shortcut grid path never exceeds that optimum.
      EXPECT_GE(r.length_m, (p.goal() - p.start()).norm() - 1e-9) << "line " << p.line;
      EXPECT_GE(r.length_m, 0.70 * p.optimal_length) << "line " << p.line;
      EXPECT_LE(r.length_m, p.optimal_length * (1 + 1e-4) + 1e-3) << "line " << p.line;
    }
  }
}

}  // namespace
