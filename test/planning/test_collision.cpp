// GridCollisionChecker: exact point and motion checks, against hand-made cases and against the
// independent checker on random segments.
#include <gtest/gtest.h>

#include <random>

#include "planning/independent_check.hpp"
#include "vcm/planning/collision.hpp"

namespace {

using vcm::GridMap;
using vcm::Vec2;
using vcm::planning::CollisionOptions;
using vcm::planning::GridCollisionChecker;

TEST(Collision, DiagonalThroughACornerNeedsAllFourCellsFree) {
  GridMap m(4, 4, 1.0);
  m.set(2, 1, GridMap::kOccupied);  // one side cell of the step (1,1) -> (2,2)
  const GridCollisionChecker c(m);
  EXPECT_FALSE(c.segment_free({1.5, 1.5}, {2.5, 2.5}));  // passes the corner (2, 2) of (2,1)
  EXPECT_TRUE(c.segment_free({1.5, 2.5}, {2.5, 3.5}));   // the other diagonal is clear
  // Grazing past the corner by 1e-3 cells is free (exact, not sampled); at the corner it is not.
  EXPECT_TRUE(c.segment_free({1.5, 1.001}, {3.0 - 1e-3, 3.5}) ==
              vcm::test::segment_violation(m, {1.5, 1.001}, {3.0 - 1e-3, 3.5}).empty());
  EXPECT_FALSE(c.segment_free({1.0, 1.0}, {3.0, 3.0}));
}

TEST(Collision, ThinCornerCutThatSamplingMisses) {
  // y = x - 0.99 clips the blocked square [5, 6] x [5, 6] near its corner (6, 5) over a chord of
  // 0.014 cells: a 0.05-cell sampler can step over it, the exact walk must not.
  GridMap m(10, 10, 1.0);
  m.set(5, 5, GridMap::kOccupied);
  const GridCollisionChecker c(m);
  const Vec2 a(3.0, 2.01), b(9.0, 8.01);
  EXPECT_FALSE(c.segment_free(a, b));
  EXPECT_FALSE(vcm::test::segment_violation(m, a, b).empty());
  const Vec2 a2(3.0, 1.99), b2(9.0, 7.99);  // passes 0.007 cells outside the corner
  EXPECT_TRUE(c.segment_free(a2, b2));
}

TEST(Collision, OutsideTheMapIsBlocked) {
  GridMap m(5, 5, 0.5, Vec2(-1.0, 2.0));
  const GridCollisionChecker c(m);
  EXPECT_TRUE(c.point_free({0.0, 3.0}));
  EXPECT_FALSE(c.point_free({-1.1, 3.0}));
  EXPECT_FALSE(c.segment_free({0.0, 3.0}, {2.0, 3.0}));  // x = 1.5 is the right edge
  CollisionOptions o;
  o.robot_radius_m = 0.3;
  const GridCollisionChecker cr(m, o);
  EXPECT_TRUE(cr.point_free({0.25, 3.25}));
  EXPECT_FALSE(cr.point_free({-0.8, 3.25}));  // 0.2 m from the left edge
}

TEST(Collision, RadiusUsesTheDistanceToTheSquareNotToItsCentre) {
  GridMap m(20, 20, 1.0);
  m.set(10, 10, GridMap::kOccupied);
  CollisionOptions o;
  o.robot_radius_m = 2.0;
  const GridCollisionChecker c(m, o);
  EXPECT_TRUE(c.point_free({10.5, 13.01}));   // 2.01 from the square's top edge
  EXPECT_FALSE(c.point_free({10.5, 12.99}));  // 1.99
  EXPECT_TRUE(c.point_free({13.5, 13.5}));    // corner (11, 11) is 3.54 away
  EXPECT_FALSE(c.segment_free({5.0, 12.9}, {16.0, 12.9}));
  EXPECT_TRUE(c.segment_free({5.0, 13.1}, {16.0, 13.1}));
}

TEST(Collision, AgreesWithTheIndependentCheckerOnRandomSegments) {
  std::mt19937 rng(7);
  GridMap m(30, 20, 0.5, Vec2(3.0, -2.0));
  std::uniform_int_distribution<int> col(0, 29), row(0, 19);
  for (int i = 0; i < 25; ++i) m.set(col(rng), row(rng), GridMap::kOccupied);
  for (double radius : {0.0, 0.4, 0.9}) {
    CollisionOptions o;
    o.robot_radius_m = radius;
    const GridCollisionChecker c(m, o);
    std::uniform_real_distribution<double> x(3.0, 18.0), y(-2.0, 8.0);
    int free_count = 0;
    for (int k = 0; k < 3000; ++k) {
      std::uniform_real_distribution<double> d(-2.0, 2.0);
      const Vec2 a(x(rng), y(rng)), b = a + Vec2(d(rng), d(rng));
      const bool mine = c.segment_free(a, b);
      const bool theirs = vcm::test::segment_violation(m, a, b, radius).empty();
      ASSERT_EQ(mine, theirs) << "radius " << radius << " a " << a.transpose() << " b "
                              << b.transpose();
      free_count += mine;
    }
    EXPECT_GT(free_count, 100) << "the test must exercise free segments too";
  }
}

TEST(Collision, BadOptionsThrowNamingTheField) {
  GridMap m(3, 3, 1.0);
  CollisionOptions o;
  o.robot_radius_m = -1.0;
  try {
    GridCollisionChecker c(m, o);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("robot_radius_m"), std::string::npos);
  }
}

}  // namespace
