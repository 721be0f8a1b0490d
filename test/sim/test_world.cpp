// World: hills, attitude conventions, soil regions, moving obstacles, clearance, rasterisation.
#include <cmath>
#include <limits>
#include <stdexcept>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "vcm/core/units.hpp"
#include "vcm/sim/world.hpp"

namespace vcm::sim {
namespace {

WorldSpec one_hill() {
  WorldSpec s;
  s.size_m = Vec2(200.0, 200.0);
  s.hills.push_back({100.0, 100.0, 6.0, 40.0});
  return s;
}

TEST(World, HillElevationProfile) {
  const World w(one_hill());
  EXPECT_NEAR(w.elevation(Vec2(100, 100)), 6.0, 1e-12);
  EXPECT_NEAR(w.elevation(Vec2(120, 100)), 3.0, 1e-12);  // r = R/2
  EXPECT_NEAR(w.elevation(Vec2(100, 70)), 0.5 * 6.0 * (1 + std::cos(kPi * 30 / 40)), 1e-12);
  EXPECT_EQ(w.elevation(Vec2(140.0, 100.0)), 0.0);
  EXPECT_EQ(w.elevation(Vec2(10.0, 10.0)), 0.0);
  // Hills add; a negative height is a hollow.
  WorldSpec two = one_hill();
  two.hills.push_back({110.0, 100.0, -2.0, 10.0});
  EXPECT_NEAR(World(two).elevation(Vec2(110, 100)), w.elevation(Vec2(110, 100)) - 2.0, 1e-12);
}

TEST(World, GradientMatchesFiniteDifference) {
  WorldSpec spec = one_hill();
  spec.hills.push_back({130.0, 90.0, -3.0, 25.0});
  const World w(spec);
  const double h = 1e-5;
  for (const Vec2& p :
       {Vec2(85, 92), Vec2(120, 100), Vec2(131, 95), Vec2(100, 135.5), Vec2(70.2, 80.1)}) {
    const Vec2 g = w.elevation_gradient(p);
    const double gx = (w.elevation(p + Vec2(h, 0)) - w.elevation(p - Vec2(h, 0))) / (2 * h);
    const double gy = (w.elevation(p + Vec2(0, h)) - w.elevation(p - Vec2(0, h))) / (2 * h);
    EXPECT_NEAR(g.x(), gx, 1e-7) << p.transpose();
    EXPECT_NEAR(g.y(), gy, 1e-7) << p.transpose();
  }
  EXPECT_EQ(w.elevation_gradient(Vec2(100, 100)), Vec2::Zero());  // summit
  // Steepest slope of the cosine bump at r = R/2: h pi / (2 R).
  EXPECT_NEAR(World(one_hill()).elevation_gradient(Vec2(80, 100)).x(), 6.0 * kPi / 80.0, 1e-12);
}

TEST(World, AttitudeSignConventions) {
  const World w(one_hill());
  const double slope = 6.0 * kPi / 80.0;  // at (80, 100) the hill rises towards +x
  double roll = 1.0, pitch = 1.0;
  // Facing east, uphill: nose up -> negative pitch; level sideways.
  w.attitude({80.0, 100.0, 0.0}, &roll, &pitch);
  EXPECT_NEAR(pitch, -std::atan(slope), 1e-12);
  EXPECT_NEAR(roll, 0.0, 1e-12);
  // Facing west, downhill: nose down -> positive pitch.
  w.attitude({80.0, 100.0, kPi}, &roll, &pitch);
  EXPECT_NEAR(pitch, std::atan(slope), 1e-12);
  // Facing north, the hill on the right: right side up -> negative roll.
  w.attitude({80.0, 100.0, 0.5 * kPi}, &roll, &pitch);
  EXPECT_NEAR(roll, -std::asin(slope / std::sqrt(1 + slope * slope)), 1e-12);
  EXPECT_NEAR(pitch, 0.0, 1e-12);
  // Facing south, the hill on the left: left side up -> positive roll.
  w.attitude({80.0, 100.0, -0.5 * kPi}, &roll, &pitch);
  EXPECT_NEAR(roll, std::asin(slope / std::sqrt(1 + slope * slope)), 1e-12);
  // Diagonal: body z equals the terrain normal.
  const Pose2 pose{85.0, 93.0, 0.7};
  w.attitude(pose, &roll, &pitch);
  const Vec2 g = w.elevation_gradient(Vec2(pose.x, pose.y));
  const Eigen::Vector3d n = Eigen::Vector3d(-g.x(), -g.y(), 1.0).normalized();
  const Eigen::Matrix3d r = (Eigen::AngleAxisd(pose.yaw, Eigen::Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
                                .toRotationMatrix();
  EXPECT_NEAR((r.col(2) - n).norm(), 0.0, 1e-12);
  // surface() is elevation() + attitude() in one pass.
  double roll2 = 0.0, pitch2 = 0.0;
  EXPECT_NEAR(w.surface(pose, &roll2, &pitch2), w.elevation(Vec2(pose.x, pose.y)), 1e-12);
  EXPECT_NEAR(roll2, roll, 1e-12);
  EXPECT_NEAR(pitch2, pitch, 1e-12);
}

TEST(World, SoilRegionsLaterWins) {
  WorldSpec s;
  s.default_soil = "sandy_loam";
  s.regions.push_back({"mud", {Vec2(10, 10), Vec2(30, 10), Vec2(30, 30), Vec2(10, 30)}});
  s.regions.push_back({"asphalt", {Vec2(20, 20), Vec2(40, 20), Vec2(40, 40)}});  // triangle
  const World w(s);
  EXPECT_EQ(w.soil_at(Vec2(5, 5)).name, "sandy_loam");
  EXPECT_EQ(w.soil_at(Vec2(15, 15)).name, "mud");
  EXPECT_EQ(w.soil_at(Vec2(29, 21)).name, "asphalt");  // in both: the later one
  EXPECT_EQ(w.soil_at(Vec2(21, 29)).name, "mud");      // in the square, above the triangle
  EXPECT_EQ(w.soil_at(Vec2(39, 30)).name, "asphalt");
  EXPECT_EQ(w.soil_at(Vec2(31, 39)).name, "sandy_loam");  // in the triangle's box only
}

TEST(World, BadSpecsThrow) {
  WorldSpec unknown;
  unknown.default_soil = "lava";
  EXPECT_THROW(World{unknown}, std::invalid_argument);
  WorldSpec region;
  region.regions.push_back({"peat", {Vec2(0, 0), Vec2(1, 0), Vec2(1, 1)}});
  EXPECT_THROW(World{region}, std::invalid_argument);
  WorldSpec degenerate;
  degenerate.polygons.push_back({{Vec2(0, 0), Vec2(1, 1), Vec2(2, 2)}});
  EXPECT_THROW(World{degenerate}, std::invalid_argument);
  WorldSpec two_points;
  two_points.regions.push_back({"mud", {Vec2(0, 0), Vec2(1, 1)}});
  EXPECT_THROW(World{two_points}, std::invalid_argument);
  WorldSpec size;
  size.size_m = Vec2(0.0, 10.0);
  EXPECT_THROW(World{size}, std::invalid_argument);
  WorldSpec hill;
  hill.hills.push_back({0.0, 0.0, 1.0, 0.0});
  EXPECT_THROW(World{hill}, std::invalid_argument);
  WorldSpec moving;
  moving.moving.push_back({1.0, {}, 1.0, true});
  EXPECT_THROW(World{moving}, std::invalid_argument);
}

WorldSpec movers() {
  WorldSpec s;
  // Loop around a 10 m square (perimeter 40 m) at 2 m/s: period 20 s.
  s.moving.push_back({1.0, {Vec2(0, 0), Vec2(10, 0), Vec2(10, 10), Vec2(0, 10)}, 2.0, true});
  // Ping-pong along an L (20 m) at 1 m/s: period 40 s.
  s.moving.push_back({0.5, {Vec2(0, 0), Vec2(10, 0), Vec2(10, 10)}, 1.0, false});
  // A parked one.
  s.moving.push_back({0.5, {Vec2(7, 7)}, 3.0, true});
  return s;
}

void expect_vec(const Vec2& a, const Vec2& b) {
  EXPECT_NEAR(a.x(), b.x(), 1e-9);
  EXPECT_NEAR(a.y(), b.y(), 1e-9);
}

TEST(World, MovingObstacleLoopClosesBackToTheFirstPoint) {
  const World w(movers());
  expect_vec(w.moving_position(0, 0.0), Vec2(0, 0));
  expect_vec(w.moving_position(0, 2.5), Vec2(5, 0));
  expect_vec(w.moving_position(0, 7.5), Vec2(10, 5));
  expect_vec(w.moving_position(0, 12.5), Vec2(5, 10));
  expect_vec(w.moving_position(0, 17.5), Vec2(0, 5));  // on the closing segment
  expect_vec(w.moving_position(0, 20.0), Vec2(0, 0));
  expect_vec(w.moving_position(0, 47.5), Vec2(10, 5));  // two periods later
  expect_vec(w.moving_position(0, -2.5), Vec2(0, 5));   // before t = 0
  expect_vec(w.moving_velocity(0, 2.5), Vec2(2, 0));
  expect_vec(w.moving_velocity(0, 7.5), Vec2(0, 2));
  expect_vec(w.moving_velocity(0, 17.5), Vec2(0, -2));
}

TEST(World, MovingObstaclePingPong) {
  const World w(movers());
  expect_vec(w.moving_position(1, 5.0), Vec2(5, 0));
  expect_vec(w.moving_position(1, 15.0), Vec2(10, 5));
  expect_vec(w.moving_position(1, 20.0), Vec2(10, 10));  // far end
  expect_vec(w.moving_position(1, 25.0), Vec2(10, 5));   // coming back
  expect_vec(w.moving_position(1, 35.0), Vec2(5, 0));
  expect_vec(w.moving_position(1, 40.0), Vec2(0, 0));
  expect_vec(w.moving_velocity(1, 15.0), Vec2(0, 1));
  expect_vec(w.moving_velocity(1, 25.0), Vec2(0, -1));
  expect_vec(w.moving_velocity(1, 35.0), Vec2(-1, 0));
  expect_vec(w.moving_position(2, 123.0), Vec2(7, 7));
  expect_vec(w.moving_velocity(2, 123.0), Vec2(0, 0));
  EXPECT_THROW(w.moving_position(3, 0.0), std::out_of_range);
}

TEST(World, ClearanceToCircles) {
  WorldSpec s;
  s.circles.push_back({Vec2(10, 0), 1.0});
  const World w(s);
  const Footprint fp{6.5, 3.1};
  EXPECT_NEAR(w.clearance({0, 0, 0}, fp, 0.0), 10 - 3.25 - 1.0, 1e-12);
  EXPECT_NEAR(w.clearance({0, 0, 0.5 * kPi}, fp, 0.0), 10 - 1.55 - 1.0, 1e-12);  // rotated
  EXPECT_NEAR(w.clearance({0, 0, kPi}, fp, 0.0), 10 - 3.25 - 1.0, 1e-12);
  // Nearest point is a corner: the footprint at (4.75, -3.55) has its corner at (8, -2), the
  // circle's centre (10, 0) is (2, 2) away from it.
  EXPECT_NEAR(w.clearance({4.75, -3.55, 0.0}, fp, 0.0), std::hypot(2.0, 2.0) - 1.0, 1e-12);
  // Rotated by 45 degrees: the nearest feature is the corner (a, -b) of the footprint, at
  // ((a + b) cos 45, (a - b) cos 45) in the world.
  const double h = std::sqrt(0.5);
  EXPECT_NEAR(w.clearance({0, 0, 0.25 * kPi}, fp, 0.0),
              std::hypot(10 - (3.25 + 1.55) * h, (3.25 - 1.55) * h) - 1.0, 1e-12);
  EXPECT_EQ(w.clearance({8, 0, 0.3}, fp, 0.0), 0.0);
  EXPECT_TRUE(w.in_collision({8, 0, 0.3}, fp, 0.0));
  EXPECT_FALSE(w.in_collision({0, 0, 0.0}, fp, 0.0));
  EXPECT_EQ(World(WorldSpec{}).clearance({5, 5, 0}, fp, 0.0),
            std::numeric_limits<double>::infinity());
}

TEST(World, ClearanceToPolygons) {
  const Footprint fp{6.5, 3.1};
  WorldSpec s;
  s.polygons.push_back({{Vec2(8, -2), Vec2(12, -2), Vec2(12, 2), Vec2(8, 2)}});
  const World w(s);
  EXPECT_NEAR(w.clearance({0, 0, 0}, fp, 0.0), 8 - 3.25, 1e-12);
  EXPECT_NEAR(w.clearance({0, 0, 0.5 * kPi}, fp, 0.0), 8 - 1.55, 1e-12);
  // Rotated 45 degrees: the corner (3.394, 0) is nearest to the edge x = 8.
  EXPECT_NEAR(w.clearance({0, 0, 0.25 * kPi}, fp, 0.0), 8 - (3.25 + 1.55) * std::sqrt(0.5), 1e-12);
  // Edge to edge: the footprint's lower edge y = 3.5 above the square's top edge y = 2.
  EXPECT_NEAR(w.clearance({8.0 - 1.0, 2.0 + 1.55 + 1.5, 0.0}, fp, 0.0), 1.5, 1e-12);
  // Corner to corner: footprint corner at (6, 4) vs polygon corner (8, 2).
  EXPECT_NEAR(w.clearance({6.0 - 3.25, 4.0 + 1.55, 0.0}, fp, 0.0), std::hypot(2.0, 2.0), 1e-12);
  EXPECT_EQ(w.clearance({6, 0, 0}, fp, 0.0), 0.0);  // overlapping edges
  // Containment either way, without any edge crossing.
  WorldSpec big;
  big.polygons.push_back({{Vec2(-50, -50), Vec2(50, -50), Vec2(50, 50), Vec2(-50, 50)}});
  EXPECT_EQ(World(big).clearance({0, 0, 0.4}, fp, 0.0), 0.0);
  WorldSpec small;
  small.polygons.push_back({{Vec2(0.1, 0.1), Vec2(0.5, 0.1), Vec2(0.3, 0.4)}});
  EXPECT_EQ(World(small).clearance({0, 0, 0.4}, fp, 0.0), 0.0);
  // A concave polygon (U shape) with the vehicle in the notch: nearest is the inner wall.
  WorldSpec u;
  u.polygons.push_back({{Vec2(-10, -10), Vec2(10, -10), Vec2(10, 10), Vec2(6, 10), Vec2(6, -6),
                         Vec2(-6, -6), Vec2(-6, 10), Vec2(-10, 10)}});
  EXPECT_NEAR(World(u).clearance({0, 2, 0}, fp, 0.0), 6 - 3.25, 1e-12);
}

TEST(World, ClearanceToMovingObstaclesDependsOnTime) {
  const World w(movers());
  const Footprint fp{2.0, 2.0};
  // Obstacle 0 at t = 2.5 is at (5, 0) r = 1; obstacle 1 at (2.5, 0) r = 0.5 at t = 2.5;
  // obstacle 2 parked at (7, 7). Footprint at (5, -5): distance to obstacle 0 = 5 - 1 - 1 = 3.
  EXPECT_NEAR(w.clearance({5, -5, 0}, fp, 2.5), std::min(3.0, std::hypot(1.5, 4.0) - 0.5), 1e-9);
  // At t = 0 both start at the origin: distance from (5,-5) box to (0,0) is hypot(4,4).
  EXPECT_NEAR(w.clearance({5, -5, 0}, fp, 0.0), std::hypot(4.0, 4.0) - 1.0, 1e-9);
}

TEST(World, StaticObstacleMapCells) {
  WorldSpec s;
  s.size_m = Vec2(20, 10);
  s.circles.push_back({Vec2(5.5, 5.5), 1.0});
  s.polygons.push_back({{Vec2(12, 2), Vec2(15, 2), Vec2(15, 4), Vec2(12, 4)}});
  s.moving.push_back({2.0, {Vec2(17.5, 7.5)}, 0.0, true});
  const World w(s);
  const GridMap m = w.static_obstacle_map(1.0);
  EXPECT_EQ(m.width(), 20);
  EXPECT_EQ(m.height(), 10);
  EXPECT_TRUE(m.occupied(5, 5));
  EXPECT_TRUE(m.occupied(4, 5));
  EXPECT_TRUE(m.occupied(6, 5));
  EXPECT_TRUE(m.occupied(5, 4));
  EXPECT_TRUE(m.occupied(5, 6));
  EXPECT_FALSE(m.occupied(4, 4));  // centre at 1.41 m
  EXPECT_FALSE(m.occupied(7, 5));
  for (int c = 12; c <= 14; ++c) {
    for (int r = 2; r <= 3; ++r) EXPECT_TRUE(m.occupied(c, r)) << c << "," << r;
  }
  EXPECT_FALSE(m.occupied(15, 2));
  EXPECT_FALSE(m.occupied(11, 3));
  EXPECT_FALSE(m.occupied(12, 4));
  EXPECT_FALSE(m.occupied(17, 7));  // moving obstacles are not rasterised
  int occupied = 0;
  for (int r = 0; r < m.height(); ++r) {
    for (int c = 0; c < m.width(); ++c) occupied += m.occupied(c, r) ? 1 : 0;
  }
  EXPECT_EQ(occupied, 5 + 6);
  const GridMap fine = w.static_obstacle_map(0.3);
  EXPECT_EQ(fine.width(), 67);  // ceil(20 / 0.3)
  EXPECT_THROW(w.static_obstacle_map(0.0), std::invalid_argument);
}

TEST(World, Contains) {
  const World w(one_hill());
  EXPECT_TRUE(w.contains(Vec2(0, 0)));
  EXPECT_TRUE(w.contains(Vec2(200, 200)));
  EXPECT_FALSE(w.contains(Vec2(-0.1, 5)));
  EXPECT_FALSE(w.contains(Vec2(5, 200.1)));
}

}  // namespace
}  // namespace vcm::sim
