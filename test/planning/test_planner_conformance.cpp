// One conformance suite for every planner (TEST_P): the same fixtures, every returned path checked
// by the independent checker of independent_check.hpp.
#include <gtest/gtest.h>

#include <random>

#include "planning/independent_check.hpp"
#include "vcm/planning/planner.hpp"

namespace {

namespace vp = vcm::planning;
using vcm::GridMap;
using vcm::Pose2;
using vcm::Vec2;

constexpr double kRes = 0.5;
const Vec2 kOrigin(-3.0, 2.0);

Vec2 cell(const GridMap& m, int c, int r) {
  return m.cell_center(c, r);
}

GridMap open_field() {
  return GridMap(40, 30, kRes, kOrigin);
}

// A wall across the middle with a one-cell door.
GridMap narrow_passage() {
  GridMap m(40, 30, kRes, kOrigin);
  for (int r = 0; r < 30; ++r) {
    if (r != 7) m.set(20, r, GridMap::kOccupied);
  }
  return m;
}

// A perfect maze with one-cell corridors (randomised depth-first search, fixed seed).
GridMap maze() {
  const int n = 12;  // rooms per side
  GridMap m(2 * n + 1, 2 * n + 1, kRes, kOrigin, GridMap::kOccupied);
  std::mt19937 rng(11);
  std::vector<int> seen(n * n, 0), stack{0};
  seen[0] = 1;
  m.set(1, 1, GridMap::kFree);
  while (!stack.empty()) {
    const int cur = stack.back(), cx = cur % n, cy = cur / n;
    std::vector<int> next;
    const int dx[4] = {1, -1, 0, 0}, dy[4] = {0, 0, 1, -1};
    for (int k = 0; k < 4; ++k) {
      const int nx = cx + dx[k], ny = cy + dy[k];
      if (nx >= 0 && ny >= 0 && nx < n && ny < n && !seen[ny * n + nx]) next.push_back(k);
    }
    if (next.empty()) {
      stack.pop_back();
      continue;
    }
    const int k = next[rng() % next.size()];
    const int nx = cx + dx[k], ny = cy + dy[k];
    m.set(2 * cx + 1 + dx[k], 2 * cy + 1 + dy[k], GridMap::kFree);
    m.set(2 * nx + 1, 2 * ny + 1, GridMap::kFree);
    seen[ny * n + nx] = 1;
    stack.push_back(ny * n + nx);
  }
  return m;
}

GridMap no_solution() {
  GridMap m(40, 30, kRes, kOrigin);
  for (int r = 0; r < 30; ++r) m.set(20, r, GridMap::kOccupied);
  return m;
}

class PlannerConformance : public ::testing::TestWithParam<std::string> {
 protected:
  vp::PlanResult run(const GridMap& m, const Vec2& s, const Vec2& g, double radius = 0.0,
                     double turning_radius = 0.0) {
    vp::CollisionOptions co;
    co.robot_radius_m = radius;
    const vp::GridCollisionChecker checker(m, co);
    vp::PlannerOptions o;
    o.planner = GetParam();
    o.time_limit_s = 0.5;
    o.seed = 1;
    o.min_turning_radius_m = turning_radius;
    const vp::PlanResult r = vp::plan(checker, {s.x(), s.y(), 0.3}, {g.x(), g.y(), -1.0}, o);
    EXPECT_EQ(r.planner, GetParam());
    EXPECT_LE(r.time_ms, 1000.0 * o.time_limit_s + 1000.0) << "budget not enforced";
    return r;
  }
  void expect_valid(const GridMap& m, const vp::PlanResult& r, const Vec2& s, const Vec2& g,
                    double radius = 0.0) {
    ASSERT_EQ(r.status, vp::PlanStatus::kSolved) << r.message;
    const std::string v = vcm::test::path_violation(m, r.path, s, g, radius);
    EXPECT_TRUE(v.empty()) << v;
    EXPECT_GE(r.length_m, (g - s).norm() - 1e-9);
    EXPECT_NEAR(r.path.length(), r.length_m, 1e-6 * r.length_m + 1e-9);
    ASSERT_EQ(r.poses.size(), r.path.points.size());
    EXPECT_DOUBLE_EQ(r.poses.front().yaw, 0.3);
    EXPECT_DOUBLE_EQ(r.poses.back().yaw, -1.0);
  }
};

TEST_P(PlannerConformance, OpenField) {
  const GridMap m = open_field();
  const Vec2 s = cell(m, 1, 1), g = cell(m, 38, 28);
  const vp::PlanResult r = run(m, s, g);
  expect_valid(m, r, s, g);
  EXPECT_LT(r.length_m, 1.02 * (g - s).norm()) << "an open field is crossed nearly straight";
}

TEST_P(PlannerConformance, NarrowPassage) {
  const GridMap m = narrow_passage();
  const Vec2 s = cell(m, 3, 25), g = cell(m, 36, 25);
  const vp::PlanResult r = run(m, s, g);
  expect_valid(m, r, s, g);
  // It must go through the door at row 7 (y in [5.5, 6.0]).
  bool through_door = false;
  for (size_t i = 0; i + 1 < r.path.points.size(); ++i) {
    const Vec2 a = r.path.points[i], b = r.path.points[i + 1];
    const double xw = kOrigin.x() + 20 * kRes;
    if ((a.x() - xw) * (b.x() - xw) <= 0 && a.x() != b.x()) {
      const double y = a.y() + (xw - a.x()) * (b.y() - a.y()) / (b.x() - a.x());
      through_door = through_door || (y > kOrigin.y() + 7 * kRes && y < kOrigin.y() + 8 * kRes);
    }
  }
  EXPECT_TRUE(through_door);
}

TEST_P(PlannerConformance, Maze) {
  const GridMap m = maze();
  const Vec2 s = cell(m, 1, 1), g = cell(m, 23, 23);
  const vp::PlanResult r = run(m, s, g);
  expect_valid(m, r, s, g);
}

TEST_P(PlannerConformance, NoSolution) {
  const GridMap m = no_solution();
  const vp::PlanResult r = run(m, cell(m, 3, 3), cell(m, 36, 20));
  EXPECT_EQ(r.status, vp::PlanStatus::kNoPath) << r.message;
  EXPECT_FALSE(r.has_path());
}

TEST_P(PlannerConformance, StartInAnObstacle) {
  const GridMap m = narrow_passage();
  const vp::PlanResult r = run(m, cell(m, 20, 3), cell(m, 36, 20));
  EXPECT_EQ(r.status, vp::PlanStatus::kInvalidStart) << r.message;
  EXPECT_FALSE(r.has_path());
}

TEST_P(PlannerConformance, GoalInAnObstacle) {
  const GridMap m = narrow_passage();
  const vp::PlanResult r = run(m, cell(m, 3, 3), cell(m, 20, 12));
  EXPECT_EQ(r.status, vp::PlanStatus::kInvalidGoal) << r.message;
  const vp::PlanResult out = run(m, cell(m, 3, 3), Vec2(100.0, 100.0));
  EXPECT_EQ(out.status, vp::PlanStatus::kInvalidGoal) << "outside the map";
}

TEST_P(PlannerConformance, RobotRadiusKeepsClearOfTheWall) {
  const GridMap m = narrow_passage();  // the door is one cell (0.5 m): a 0.6 m disc cannot pass
  const double radius = 0.6;
  const vp::PlanResult r = run(m, cell(m, 3, 25), cell(m, 36, 25), radius);
  EXPECT_EQ(r.status, vp::PlanStatus::kNoPath) << r.message;
  const GridMap f = open_field();
  const Vec2 s = cell(f, 5, 5), g = cell(f, 34, 24);
  const vp::PlanResult ok = run(f, s, g, radius);
  expect_valid(f, ok, s, g, radius);
}

INSTANTIATE_TEST_SUITE_P(AllPlanners, PlannerConformance,
                         ::testing::Values("rrtconnect", "rrtstar", "informedrrtstar", "bitstar",
                                           "prmstar", "astar"),
                         [](const auto& info) { return info.param; });

TEST(PlannerCurved, ReedsSheppPathIsValidAndKeepsTheTurningRadius) {
  const GridMap m = narrow_passage();
  const vp::GridCollisionChecker checker(m);
  vp::PlannerOptions o;
  o.min_turning_radius_m = 1.0;
  o.time_limit_s = 1.0;
  o.seed = 1;
  const Vec2 s = cell(m, 3, 25), g = cell(m, 36, 25);
  const vp::PlanResult r = vp::plan(checker, {s.x(), s.y(), 0.0}, {g.x(), g.y(), M_PI / 2}, o);
  ASSERT_EQ(r.status, vp::PlanStatus::kSolved) << r.message;
  const std::string v = vcm::test::path_violation(m, r.path, s, g);
  EXPECT_TRUE(v.empty()) << v;
  EXPECT_NEAR(r.poses.back().yaw, M_PI / 2, 1e-6);
  // Heading changes by at most arc / radius between poses. The poses are spread evenly by arc
  // length (at most about 2 L / (N - 1) apart; a step over a cusp moves little in the plane but
  // as much along the curve), so the bound uses the arc step, not the chord.
  ASSERT_GT(r.poses.size(), 10u);
  const double arc_step = 2.0 * r.length_m / (r.poses.size() - 1);
  for (size_t i = 1; i < r.poses.size(); ++i) {
    const double dy = std::remainder(r.poses[i].yaw - r.poses[i - 1].yaw, 2 * M_PI);
    EXPECT_LE(std::abs(dy), arc_step / 1.0 + 1e-6) << "pose " << i;
  }
}

TEST(PlannerOptions, ValidateNamesTheField) {
  vp::PlannerOptions o;
  o.planner = "dijkstra";
  try {
    o.validate();
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("planner"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("rrtconnect"), std::string::npos);
  }
  o = {};
  o.time_limit_s = 0.0;
  EXPECT_THROW(o.validate(), std::invalid_argument);
  o = {};
  o.guide_sample_fraction = 1.5;
  EXPECT_THROW(o.validate(), std::invalid_argument);
  const GridMap m = open_field();
  EXPECT_THROW(vp::plan(m, {NAN, 0, 0}, {1, 1, 0}), std::invalid_argument);
}

TEST(PlannerGuidance, PlainSamplingIsStillExactlyChecked) {
  // Without grid guidance the OMPL planner runs alone; a solved path must still pass the
  // independent checker, and an unsolvable problem ends in timeout (nothing proves no_path).
  const GridMap m = narrow_passage();
  const vp::GridCollisionChecker checker(m);
  vp::PlannerOptions o;
  o.guidance = vp::Guidance::kNone;
  o.time_limit_s = 0.3;
  const Vec2 s = cell(m, 3, 25), g = cell(m, 36, 25);
  const vp::PlanResult r = vp::plan(checker, {s.x(), s.y(), 0}, {g.x(), g.y(), 0}, o);
  if (r.status == vp::PlanStatus::kSolved) {
    EXPECT_EQ(r.source, "ompl");
    EXPECT_TRUE(vcm::test::path_violation(m, r.path, s, g).empty());
  } else {
    EXPECT_TRUE(r.status == vp::PlanStatus::kTimeout || r.status == vp::PlanStatus::kApproximate)
        << vp::to_string(r.status);
  }
  const GridMap w = no_solution();
  const vp::GridCollisionChecker cw(w);
  const vp::PlanResult none =
      vp::plan(cw, {s.x(), s.y(), 0}, {cell(w, 36, 20).x(), cell(w, 36, 20).y(), 0}, o);
  EXPECT_NE(none.status, vp::PlanStatus::kSolved);
  EXPECT_NE(none.status, vp::PlanStatus::kNoPath);
}

}  // namespace
