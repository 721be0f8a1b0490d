// The rectangle footprint (CollisionOptions::footprint = kRectangle): exact pose and sweep checks,
// conservative turns, against hand-made cases and the independent separating-axis checker, and
// the OMPL planners with it.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "planning/independent_check.hpp"
#include "vcm/planning/collision.hpp"
#include "vcm/planning/planner.hpp"

namespace {

using vcm::GridMap;
using vcm::Pose2;
using vcm::Vec2;
using vcm::planning::CollisionOptions;
using vcm::planning::Footprint;
using vcm::planning::GridCollisionChecker;
namespace vp = vcm::planning;

constexpr double kL = 6.5, kW = 3.1;  // tracked_15t

CollisionOptions rect() {
  CollisionOptions o;
  o.footprint = Footprint::kRectangle;
  o.length_m = kL;
  o.width_m = kW;
  return o;
}

// A corridor 5 cells wide (rows 3..7, y in [3, 8]) across a 30 x 11 map.
GridMap corridor() {
  GridMap m(30, 11, 1.0);
  for (int r = 0; r < 11; ++r) {
    for (int c = 0; c < 30; ++c) {
      if (r < 3 || r > 7) m.set(c, r, GridMap::kOccupied);
    }
  }
  return m;
}

TEST(Footprint, RectangleOptionsAreValidated) {
  CollisionOptions o = rect();
  o.length_m = 0.0;
  try {
    o.validate();
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("length_m"), std::string::npos) << e.what();
  }
  o = rect();
  o.width_m = std::nan("");
  EXPECT_THROW(o.validate(), std::invalid_argument);
  EXPECT_NO_THROW(rect().validate());
}

TEST(Footprint, RectangleDrivesAlongACorridorTheCircleCannotEnter) {
  const GridMap m = corridor();
  const GridCollisionChecker c(m, rect());
  EXPECT_NEAR(c.robot_radius(), 0.5 * std::hypot(kL, kW), 1e-12);
  EXPECT_TRUE(c.pose_free({15.0, 5.5, 0.0}));
  EXPECT_TRUE(c.pose_free({15.0, 5.5, M_PI}));
  EXPECT_FALSE(c.pose_free({15.0, 5.5, M_PI / 2}));
  EXPECT_FALSE(c.point_free({15.0, 5.5}));  // cannot turn on the spot here
  EXPECT_TRUE(c.segment_free({5.0, 5.5}, {25.0, 5.5}));
  EXPECT_FALSE(c.segment_free({5.0, 5.5}, {25.0, 7.0}));  // drifts into row 8
  EXPECT_FALSE(c.segment_free({1.0, 5.5}, {25.0, 5.5}));  // the rear leaves the map
  // Up to about 0.3 rad the rectangle fits the 5 m corridor, at 0.5 rad it does not.
  EXPECT_TRUE(c.turn_free({15.0, 5.5}, 0.0, 0.2));
  EXPECT_FALSE(c.turn_free({15.0, 5.5}, 0.0, 0.5));
  // The circumscribed circle does not fit at all.
  CollisionOptions circle;
  circle.robot_radius_m = c.robot_radius();
  const GridCollisionChecker cc(m, circle);
  EXPECT_FALSE(cc.segment_free({5.0, 5.5}, {25.0, 5.5}));
  // Path: a straight run is free, a kink needs a turn that does not fit.
  vcm::Path straight;
  straight.points = {{5.0, 5.5}, {15.0, 5.5}, {25.0, 5.5}};
  EXPECT_TRUE(c.path_free(straight));
  vcm::Path kink;
  kink.points = {{5.0, 5.5}, {15.0, 5.5}, {20.0, 6.0}, {25.0, 5.5}};
  EXPECT_TRUE(c.segment_free(kink.points[1], kink.points[2]));
  EXPECT_EQ(c.first_blocked_segment(kink), -1);  // 0.1 rad turns fit
  kink.points = {{5.0, 5.5}, {15.0, 5.5}, {15.0, 5.5 + 1e-3}, {25.0, 5.5}};
  EXPECT_EQ(c.first_blocked_segment(kink), 0);  // a 90 degree turn at (15, 5.5) does not
}

TEST(Footprint, TurnsAreCheckedTheShorterWayRound) {
  // A blocked cell that the rectangle at 0 and at 90 degrees misses, but at 45 degrees covers.
  GridMap m(25, 25, 1.0);
  m.set(12, 12, GridMap::kOccupied);
  const GridCollisionChecker c(m, rect());
  const Vec2 p(10.0, 10.0);
  ASSERT_TRUE(c.pose_free({p.x(), p.y(), 0.0}));
  ASSERT_TRUE(c.pose_free({p.x(), p.y(), M_PI / 2}));
  EXPECT_FALSE(c.pose_free({p.x(), p.y(), M_PI / 4}));
  EXPECT_FALSE(c.turn_free(p, 0.0, M_PI / 2));  // through +45 degrees
  EXPECT_TRUE(c.turn_free(p, 0.0, -M_PI / 2));  // through -45 degrees
  EXPECT_TRUE(c.turn_free(p, M_PI / 2, M_PI));  // through 135 degrees (= -45)
  EXPECT_FALSE(c.point_free(p));                // the full turn is blocked
  // The independent sampled turn agrees.
  EXPECT_FALSE(vcm::test::turn_violation(m, p, 0.0, M_PI / 2, kL, kW).empty());
  EXPECT_TRUE(vcm::test::turn_violation(m, p, 0.0, -M_PI / 2, kL, kW).empty());
  // Poses: turning at the start the wrong way round is caught.
  const std::vector<Pose2> bad = {{10.0, 10.0, 0.0}, {10.0, 15.0, M_PI / 2}};
  const std::vector<Pose2> good = {{10.0, 10.0, M_PI}, {10.0, 15.0, M_PI / 2}};  // via 135
  EXPECT_EQ(c.first_blocked_pose_segment(bad), 0);
  EXPECT_EQ(c.first_blocked_pose_segment(good), -1);
}

TEST(Footprint, AgreesWithTheIndependentSeparatingAxisChecker) {
  std::mt19937 rng(7);
  for (double res : {1.0, 0.4}) {
    // About the same number of blocked cells under a vehicle at both resolutions.
    GridMap m(static_cast<int>(60 / res), static_cast<int>(50 / res), res, Vec2(-3.0, 2.0));
    std::bernoulli_distribution blocked(0.03 * res * res);
    for (int r = 0; r < m.height(); ++r) {
      for (int col = 0; col < m.width(); ++col) {
        if (blocked(rng)) m.set(col, r, GridMap::kOccupied);
      }
    }
    const GridCollisionChecker c(m, rect());
    std::uniform_real_distribution<double> ux(m.origin().x(), m.origin().x() + m.width() * res);
    std::uniform_real_distribution<double> uy(m.origin().y(), m.origin().y() + m.height() * res);
    std::uniform_real_distribution<double> uyaw(-M_PI, M_PI);
    int free_poses = 0, free_sweeps = 0, free_turns = 0, blocked_turns = 0;
    for (int i = 0; i < 3000; ++i) {
      const Pose2 q{ux(rng), uy(rng), uyaw(rng)};
      const bool mine = c.pose_free(q);
      ASSERT_EQ(mine, vcm::test::box_violation(m, {q.x, q.y}, q.yaw, kL / 2, kW / 2).empty())
          << "res " << res << " pose " << q.x << " " << q.y << " " << q.yaw;
      free_poses += mine;
    }
    for (int i = 0; i < 2000; ++i) {
      const Vec2 a(ux(rng), uy(rng));
      const Vec2 b = a + Vec2(std::normal_distribution<double>(0.0, 4.0)(rng),
                              std::normal_distribution<double>(0.0, 4.0)(rng));
      const bool mine = c.segment_free(a, b);
      ASSERT_EQ(mine, vcm::test::sweep_violation(m, a, b, kL, kW).empty())
          << "res " << res << " " << a.transpose() << " -> " << b.transpose();
      free_sweeps += mine;
    }
    for (int i = 0; i < 600; ++i) {
      const Vec2 p(ux(rng), uy(rng));
      const double y0 = uyaw(rng), y1 = uyaw(rng);
      if (c.turn_free(p, y0, y1)) {
        // Conservative: free for the checker implies free at every sampled yaw.
        ASSERT_TRUE(vcm::test::turn_violation(m, p, y0, y1, kL, kW).empty());
        ++free_turns;
      } else {
        ++blocked_turns;
      }
    }
    // Not vacuous: both answers occur.
    EXPECT_GT(free_poses, 100);
    EXPECT_GT(free_sweeps, 50);
    EXPECT_GT(free_turns, 20);
    EXPECT_GT(blocked_turns, 20);
  }
}

// Two rooms joined by a corridor 5 cells wide and 24 long: the tracked_15t rectangle drives
// through, its circumscribed circle (7.2 m) cannot.
GridMap two_rooms() {
  GridMap m(60, 21, 1.0);
  for (int r = 0; r < 21; ++r) {
    for (int c = 0; c < 60; ++c) {
      const bool room = r >= 1 && r <= 19 && ((c >= 1 && c <= 17) || (c >= 42 && c <= 58));
      const bool hall = r >= 8 && r <= 12 && c >= 18 && c <= 41;
      if (!room && !hall) m.set(c, r, GridMap::kOccupied);
    }
  }
  return m;
}

class RectanglePlanners : public ::testing::TestWithParam<std::string> {};

TEST_P(RectanglePlanners, DriveThroughTheCorridorAndPassTheIndependentCheck) {
  const GridMap m = two_rooms();
  const GridCollisionChecker c(m, rect());
  const Pose2 start{9.5, 10.5, M_PI / 2}, goal{50.5, 10.5, 0.0};
  vp::PlannerOptions o;
  o.planner = GetParam();
  o.time_limit_s = 2.0;
  o.seed = 3;
  const vp::PlanResult r = vp::plan(c, start, goal, o);
  ASSERT_EQ(r.status, vp::PlanStatus::kSolved) << r.message;
  ASSERT_EQ(r.poses.size(), r.path.points.size());
  EXPECT_EQ(vcm::test::pose_path_violation(m, r.poses, start, goal, kL, kW), "");
  EXPECT_EQ(c.first_blocked_pose_segment(r.poses), -1);
  EXPECT_GT(r.length_m, 40.9);
  // The circumscribed circle has no way through.
  CollisionOptions circle;
  circle.robot_radius_m = c.robot_radius();
  const vp::PlanResult rc = vp::plan(GridCollisionChecker(m, circle), start, goal, o);
  EXPECT_EQ(rc.status, vp::PlanStatus::kNoPath) << rc.message;
}

TEST_P(RectanglePlanners, OmplOwnPathWithoutTheGridCandidate) {
  const GridMap m = two_rooms();
  const GridCollisionChecker c(m, rect());
  const Pose2 start{6.5, 6.5, 0.3}, goal{50.5, 12.5, M_PI};
  vp::PlannerOptions o;
  o.planner = GetParam();
  o.time_limit_s = 2.0;
  o.guide_candidate = false;
  o.seed = 5;
  const vp::PlanResult r = vp::plan(c, start, goal, o);
  ASSERT_EQ(r.status, vp::PlanStatus::kSolved) << r.message;
  EXPECT_EQ(r.source, "ompl");
  EXPECT_EQ(vcm::test::pose_path_violation(m, r.poses, start, goal, kL, kW), "");
}

INSTANTIATE_TEST_SUITE_P(Ompl, RectanglePlanners,
                         ::testing::Values("rrtconnect", "rrtstar", "informedrrtstar", "bitstar",
                                           "prmstar"));

TEST(Footprint, RectangleMisuseThrows) {
  const GridMap m = two_rooms();
  const GridCollisionChecker c(m, rect());
  vp::PlannerOptions o;
  o.planner = "astar";
  EXPECT_THROW(vp::plan(c, {9.5, 10.5, 0.0}, {50.5, 10.5, 0.0}, o), std::invalid_argument);
  o.planner = "rrtconnect";
  o.min_turning_radius_m = 5.0;
  EXPECT_THROW(vp::plan(c, {9.5, 10.5, 0.0}, {50.5, 10.5, 0.0}, o), std::invalid_argument);
}

TEST(Footprint, StartPoseIsCheckedAtItsYaw) {
  const GridMap m = two_rooms();
  const GridCollisionChecker c(m, rect());
  vp::PlannerOptions o;
  o.time_limit_s = 0.5;
  // In the corridor across it: invalid; along it: valid (the vehicle can drive out).
  EXPECT_EQ(vp::plan(c, {30.0, 10.5, M_PI / 2}, {50.5, 10.5, 0.0}, o).status,
            vp::PlanStatus::kInvalidStart);
  const vp::PlanResult r = vp::plan(c, {30.0, 10.5, 0.0}, {50.5, 10.5, 0.0}, o);
  EXPECT_EQ(r.status, vp::PlanStatus::kSolved) << r.message;
  EXPECT_EQ(
      vcm::test::pose_path_violation(m, r.poses, {30.0, 10.5, 0.0}, {50.5, 10.5, 0.0}, kL, kW), "");
}

}  // namespace
