// The behaviours on their own: each behaviour, replanning around a blocked leg, yielding to a
// moving obstacle, the controlled stop without a path, and tele-guidance detours at many
// obstacle positions and hint timings. A simple vehicle (speed and turn-rate limited, no slip)
// drives what the navigator decides, so these tests need neither the simulator nor a controller.
#include "vcm/planning/navigator.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>

#include "vcm/core/units.hpp"
#include "vcm/planning/collision.hpp"

namespace vcm::planning {
namespace {

constexpr double kDt = 0.1;

// Guidance stand-in for the yielding prediction: the mission's speed.
Navigator::SpeedProfile cruise(double v) {
  return [v](const PathTracker&, const PathProgress&, const VehicleState&) { return v; };
}

std::shared_ptr<GridMap> open_map(double w = 200.0, double h = 120.0) {
  auto m = std::make_shared<GridMap>(static_cast<int>(w / 0.5), static_cast<int>(h / 0.5), 0.5);
  return m;
}

// A vehicle that turns at most 0.6 rad/s, accelerates at most 1 m/s^2 and has no slip.
struct ToyVehicle {
  Pose2 pose;
  double v = 0.0;
  VehicleState state(double t) const {
    VehicleState s;
    s.t = t;
    s.pose = pose;
    s.vx = v;
    s.valid = true;
    return s;
  }
  void drive(const Navigator& nav, const NavOutput& o, double cruise_mps) {
    double heading = o.heading, speed = o.speed_mps;
    if (o.follow_path) {
      const PathTracker& tr = *nav.tracker();
      const Vec2 la = tr.point_at(o.progress.s_m + 6.0);
      const Vec2 d = la - Vec2(pose.x, pose.y);
      heading = d.norm() > 1e-3 ? std::atan2(d.y(), d.x()) : o.progress.path_heading;
      speed = o.progress.done ? 0.0 : std::min(cruise_mps, 0.8 + o.progress.distance_to_goal_m);
    }
    if (o.stop) speed = 0.0;
    const double e = wrap_angle(heading - pose.yaw);
    if (std::abs(e) > 0.8) speed = std::min(speed, 1.0);  // turn first
    pose.yaw = wrap_angle(pose.yaw + std::clamp(e, -0.6 * kDt, 0.6 * kDt));
    v += std::clamp(speed - v, -1.0 * kDt, 1.0 * kDt);
    pose.x += v * std::cos(pose.yaw) * kDt;
    pose.y += v * std::sin(pose.yaw) * kDt;
  }
};

// Whether the vehicle's centre came within r of p at any step.
struct Trip {
  std::vector<NavOutput> out;
  std::vector<Pose2> poses;
  double min_clear = 1e9;
};

Trip drive(Navigator& nav, ToyVehicle& car, const ObstacleSnapshot& obs, double t_end,
           double cruise_mps, const std::vector<std::pair<Vec2, double>>& discs = {}) {
  Trip r;
  for (double t = 0.0; t < t_end; t += kDt) {
    ObstacleSnapshot o = obs;
    for (auto& m : o.moving) m.position += t * m.velocity;
    const NavOutput n = nav.update(t, car.state(t), o);
    if (std::getenv("NAV_DEBUG") && !n.event.empty())
      std::printf("%.1f (%.1f,%.1f) v=%.2f %s: %s\n", t, car.pose.x, car.pose.y, car.v,
                  to_string(n.state), n.event.c_str());
    r.out.push_back(n);
    r.poses.push_back(car.pose);
    for (const auto& d : discs) {
      r.min_clear =
          std::min(r.min_clear, (Vec2(car.pose.x, car.pose.y) - d.first).norm() - d.second);
    }
    if (n.state == NavState::kDone) break;
    car.drive(nav, n, cruise_mps);
  }
  return r;
}

Mission waypoints(std::vector<Vec2> w, Behavior b = Behavior::kWaypoints) {
  Mission m;
  m.behavior = b;
  m.waypoints = std::move(w);
  m.speed_mps = 4.0;
  m.goal_tolerance_m = 2.0;
  return m;
}

NavigatorOptions small_robot() {
  NavigatorOptions o;
  o.robot_radius_m = 2.0;
  o.safety_margin_m = 1.0;
  return o;
}

TEST(Navigator, RejectsBadOptionsAndMissions) {
  NavigatorOptions bad;
  bad.replan_period_s = 0.0;
  EXPECT_THROW(Navigator(waypoints({{10, 10}}), Pose2{}, bad, cruise(4)), std::invalid_argument);
  EXPECT_THROW(Navigator(waypoints({}), Pose2{}, {}, cruise(4)), std::invalid_argument);
  Mission tele;
  tele.behavior = Behavior::kTeleguide;
  EXPECT_THROW(Navigator(tele, Pose2{}, {}, cruise(4)), std::invalid_argument);
  EXPECT_THROW(Navigator(waypoints({{10, 10}}), Pose2{}, {}, nullptr), std::invalid_argument);
}

TEST(Navigator, WaypointsAreVisitedInOrderOnAnOpenMap) {
  Navigator nav(waypoints({{40, 10}, {40, 40}, {10, 40}}), Pose2{10, 10, 0}, small_robot(),
                cruise(4));
  ToyVehicle car{{10, 10, 0}};
  ObstacleSnapshot obs{open_map(), {}};
  const Trip r = drive(nav, car, obs, 120.0, 4.0);
  ASSERT_EQ(r.out.back().state, NavState::kDone);
  // Passed within the tolerance of every waypoint, in order.
  size_t next = 0;
  const std::vector<Vec2> w = {{40, 10}, {40, 40}, {10, 40}};
  for (const Pose2& p : r.poses) {
    if (next < w.size() && (Vec2(p.x, p.y) - w[next]).norm() <= 2.0 + 0.5) ++next;
  }
  EXPECT_EQ(next, 3u);
  EXPECT_EQ(nav.replans(), 1);  // the first plan only: every leg is free
}

TEST(Navigator, PathFollowingKeepsThePolyline) {
  Navigator nav(waypoints({{60, 10}, {60, 50}}, Behavior::kPath), Pose2{10, 10, 0}, small_robot(),
                cruise(4));
  ToyVehicle car{{10, 10, 0}};
  const Trip r = drive(nav, car, {open_map(), {}}, 120.0, 4.0);
  ASSERT_EQ(r.out.back().state, NavState::kDone);
  for (const NavOutput& o : r.out) {
    ASSERT_TRUE(o.follow_path);
    EXPECT_LT(std::abs(o.progress.cross_track_m), 4.0);
  }
}

TEST(Navigator, PointSeekingGoesForTheLastWaypointOnly) {
  Navigator nav(waypoints({{100, 100}, {60, 10}}, Behavior::kPoint), Pose2{10, 10, 0},
                small_robot(), cruise(4));
  ToyVehicle car{{10, 10, 0}};
  const Trip r = drive(nav, car, {open_map(), {}}, 120.0, 4.0);
  ASSERT_EQ(r.out.back().state, NavState::kDone);
  for (const Pose2& p : r.poses) EXPECT_LT(p.y, 20.0);  // never heads for (100, 100)
}

TEST(Navigator, ABlockedLegIsPlannedAroundAndANewBlockReplans) {
  auto map = open_map();
  map->fill_disk({40, 10}, 4.0);
  Navigator nav(waypoints({{80, 10}}), Pose2{10, 10, 0}, small_robot(), cruise(4));
  ToyVehicle car{{10, 10, 0}};
  ObstacleSnapshot obs{map, {}};
  Trip r = drive(nav, car, obs, 5.0, 4.0, {{{40, 10}, 4.0}});
  EXPECT_EQ(nav.replans(), 1);
  EXPECT_GT(nav.reference().points.size(), 2u);  // around the disc
  // A second obstacle appears on the planned path: a new map, replanned at once.
  auto map2 = std::make_shared<GridMap>(*map);
  map2->fill_disk({65, 10}, 4.0);
  obs.map = map2;
  bool replanned = false;
  for (double t = 5.0; t < 80.0; t += kDt) {
    const NavOutput n = nav.update(t, car.state(t), obs);
    if (std::getenv("NAV_DEBUG") && !n.event.empty()) std::printf("%.1f %s\n", t, n.event.c_str());
    replanned |= n.event.find("path blocked: replanned") != std::string::npos;
    r.min_clear = std::min({r.min_clear, (Vec2(car.pose.x, car.pose.y) - Vec2(40, 10)).norm() - 4.0,
                            (Vec2(car.pose.x, car.pose.y) - Vec2(65, 10)).norm() - 4.0});
    if (n.state == NavState::kDone) break;
    car.drive(nav, n, 4.0);
  }
  EXPECT_TRUE(replanned);
  EXPECT_GT(r.min_clear, 2.0);  // the robot radius: no contact
  EXPECT_LT((Vec2(car.pose.x, car.pose.y) - Vec2(80, 10)).norm(), 2.5);
}

TEST(Navigator, NoPathIsAControlledStopThatEndsWhenTheWayOpens) {
  auto walled = open_map();
  walled->fill_polygon({{30, 0}, {32, 0}, {32, 120}, {30, 120}});  // a wall across the map
  Navigator nav(waypoints({{80, 10}}), Pose2{10, 10, 0}, small_robot(), cruise(4));
  const VehicleState s = ToyVehicle{{10, 10, 0}}.state(0.0);
  NavOutput n = nav.update(0.0, s, {walled, {}});
  EXPECT_EQ(n.state, NavState::kNoPath);
  EXPECT_TRUE(n.stop);
  EXPECT_NE(n.event.find("controlled stop: no safe path"), std::string::npos) << n.event;
  // The wall goes: the next check plans.
  n = nav.update(2.0, s, {open_map(), {}});
  EXPECT_EQ(n.state, NavState::kFollowing);
  EXPECT_FALSE(n.stop);
  EXPECT_NE(n.event.find("way clear"), std::string::npos) << n.event;
}

TEST(Navigator, YieldsToAMovingObstacleCrossingAheadAndGoesOn) {
  Navigator nav(waypoints({{120, 50}}), Pose2{10, 50, 0}, small_robot(), cruise(4));
  ToyVehicle car{{10, 50, 0}};
  // Crosses the route northwards at x = 45, reaching it at about t = 10 s.
  ObstacleSnapshot obs{open_map(), {{Vec2(45, 30), Vec2(0, 2), 1.0}}};
  const Trip r = drive(nav, car, obs, 120.0, 4.0);
  bool yielded = false;
  for (size_t k = 0; k < r.out.size(); ++k) {
    if (r.out[k].state != NavState::kYielding) continue;
    yielded = true;
    EXPECT_TRUE(r.out[k].stop);
  }
  EXPECT_TRUE(yielded);
  ASSERT_EQ(r.out.back().state, NavState::kDone);
  // Never within the radii of the obstacle.
  for (size_t k = 0; k < r.poses.size(); ++k) {
    const Vec2 o = Vec2(45, 30) + (k * kDt) * Vec2(0, 2);
    EXPECT_GT((Vec2(r.poses[k].x, r.poses[k].y) - o).norm(), 2.0 + 1.0) << "step " << k;
  }
}

// Tele-guidance: the operator's first heading runs into an obstacle at distance `dist` (and
// lateral offset `off`); later hints change the heading every `period` seconds. The vehicle must
// never stand still for good while a hint asks it to move, and must not touch the obstacle.
struct TeleCase {
  double dist, off, radius, period, heading_deg;
};

class TeleguideDetours : public ::testing::TestWithParam<TeleCase> {};

TEST_P(TeleguideDetours, NeverStopsForGoodAndNeverTouches) {
  const TeleCase c = GetParam();
  const double h0 = deg_to_rad(c.heading_deg);
  const Vec2 start(200, 200);
  const Vec2 dir(std::cos(h0), std::sin(h0)), left(-dir.y(), dir.x());
  const Vec2 centre = start + c.dist * dir + c.off * left;
  auto map = open_map(400, 400);
  map->fill_disk(centre, c.radius);
  Mission m;
  m.behavior = Behavior::kTeleguide;
  m.speed_mps = 4.0;
  m.hints = {{0.0, h0, 4.0},
             {c.period, h0 + deg_to_rad(30), 4.0},
             {2 * c.period, h0 + deg_to_rad(180), 4.0},  // back past the obstacle
             {3 * c.period, h0, 0.0}};
  NavigatorOptions o;
  o.robot_radius_m = 3.6;
  o.safety_margin_m = 1.0;
  Navigator nav(m, Pose2{start.x(), start.y(), h0}, o, cruise(4));
  ToyVehicle car{{start.x(), start.y(), h0}};
  const Trip r = drive(nav, car, {map, {}}, 3 * c.period + 20.0, 4.0, {{centre, c.radius}});
  // Standing still (< 0.2 m/s) while the hint in force asks for 4 m/s: at most 5 s in a row.
  double still = 0.0, worst = 0.0;
  for (size_t k = 1; k < r.poses.size(); ++k) {
    const double t = k * kDt;
    const double moved =
        (Vec2(r.poses[k].x, r.poses[k].y) - Vec2(r.poses[k - 1].x, r.poses[k - 1].y)).norm();
    const bool asked = t < 3 * c.period;
    still = (asked && moved < 0.2 * kDt) ? still + kDt : 0.0;
    worst = std::max(worst, still);
  }
  EXPECT_LT(worst, 5.0) << "stood still for " << worst << " s";
  EXPECT_GT(r.min_clear, 3.6 - 0.5) << "came within the robot's radius of the obstacle";
  // It got past the obstacle along the first heading.
  double furthest = 0.0;
  for (const Pose2& p : r.poses) furthest = std::max(furthest, (Vec2(p.x, p.y) - start).dot(dir));
  EXPECT_GT(furthest, c.dist + c.radius);
  EXPECT_EQ(r.out.back().state, NavState::kDone);
}

INSTANTIATE_TEST_SUITE_P(
    Cases, TeleguideDetours,
    ::testing::Values(TeleCase{12, 0, 2, 20, 0},     // close ahead
                      TeleCase{30, 0, 2, 20, 0},     // just beyond the lookahead
                      TeleCase{40, 1.5, 3, 15, 90},  // far ahead, off the centre line
                      TeleCase{22, -2, 4, 25, 45},   // big, at the lookahead
                      TeleCase{35, 3, 2.5, 18, 200}, TeleCase{18, 0, 5, 22, -60}));

Mission one_hint(double heading, double speed = 4.0) {
  Mission m;
  m.behavior = Behavior::kTeleguide;
  m.speed_mps = 4.0;
  m.hints = {{0.0, heading, speed}};
  return m;
}

TEST(Navigator, TeleguideDetourEndsClearOfTheMarginByMoreThanTheTolerance) {
  // The detour is done within the goal tolerance of its end: the end must lie further than that
  // outside the inflated obstacle, or the vehicle finishes inside the margin and every plan from
  // there starts in collision.
  auto map = open_map();
  map->fill_disk({75, 60}, 3.0);
  NavigatorOptions o;
  o.robot_radius_m = 3.6;
  Navigator nav(one_hint(0.0), Pose2{60, 60, 0}, o, cruise(4));
  const NavOutput n = nav.update(0.0, ToyVehicle{{60, 60, 0}}.state(0.0), {map, {}});
  ASSERT_TRUE(n.follow_path) << n.event;
  const Vec2 end = nav.reference().points.back();
  EXPECT_GT(end.x(), 75.0);  // past the obstacle along the heading
  EXPECT_GT((end - Vec2(75, 60)).norm(), 3.0 + 3.6 + 1.0 + 2.0);
}

TEST(Navigator, TeleguideStandingInsideTheMarginStillFindsADetour) {
  // The vehicle stands 1 m inside the safety margin of an obstacle on the operator's heading (a
  // detour that ended close, or a stop): it must plan from the nearest free point, not stop for
  // good because its own position is not free.
  auto map = open_map();
  map->fill_disk({70, 60}, 2.0);
  NavigatorOptions o;
  o.robot_radius_m = 3.6;  // inflated radius 2 + 3.6 + 1 = 6.6 m; the vehicle is 5.6 m away
  Navigator nav(one_hint(0.0), Pose2{64.4, 60, 0}, o, cruise(4));
  const NavOutput n = nav.update(0.0, ToyVehicle{{64.4, 60, 0}}.state(0.0), {map, {}});
  EXPECT_NE(n.state, NavState::kNoPath) << n.event;
  ASSERT_TRUE(n.follow_path) << n.event;
  EXPECT_GT(nav.reference().points.back().x(), 72.0 + 4.6);
}

TEST(Navigator, WaypointReplanFromInsideTheMarginEscapesFirst) {
  // Stopped inside the margin of an obstacle that appeared on the leg: the replan starts at the
  // nearest free point instead of failing on an invalid start.
  auto map = open_map();
  Navigator nav(waypoints({{120, 60}}), Pose2{60, 60, 0}, small_robot(), cruise(4));
  nav.update(0.0, ToyVehicle{{60, 60, 0}}.state(0.0), {map, {}});
  auto blocked = std::make_shared<GridMap>(*map);
  blocked->fill_disk({64, 60}, 1.5);  // inflated 4.5 m: the vehicle 4 m away is inside
  const NavOutput n = nav.update(0.05, ToyVehicle{{60, 60, 0}}.state(0.05), {blocked, {}});
  EXPECT_NE(n.state, NavState::kNoPath) << n.event;
  EXPECT_TRUE(n.path_changed);
}

TEST(Navigator, TeleguideDetourIsPlannedAnewWhenANewMapBlocksIt) {
  // Perception sees more of an obstacle as the vehicle goes round it: a detour planned on the
  // first map that the next map blocks is planned again, clear of what is now known.
  auto first = open_map();
  first->fill_disk({75, 60}, 2.0);
  NavigatorOptions o;
  o.robot_radius_m = 3.6;
  Navigator nav(one_hint(0.0), Pose2{60, 60, 0}, o, cruise(4));
  NavOutput n = nav.update(0.0, ToyVehicle{{60, 60, 0}}.state(0.0), {first, {}});
  ASSERT_TRUE(n.follow_path) << n.event;
  const Path old = nav.reference();
  // The obstacle is a wall 24 m long, across the old detour.
  auto second = std::make_shared<GridMap>(*first);
  second->fill_polygon({{74, 48}, {76, 48}, {76, 72}, {74, 72}});
  n = nav.update(0.05, ToyVehicle{{60.2, 60, 0}}.state(0.05), {second, {}});
  EXPECT_NE(n.event.find("detour blocked: planned anew"), std::string::npos) << n.event;
  ASSERT_TRUE(n.follow_path);
  EXPECT_NE(nav.reference().points, old.points);
  CollisionOptions co;
  co.robot_radius_m = 3.6 + 1.0;
  co.unknown_is_occupied = false;
  const GridCollisionChecker check(*second, co);
  Path rest = nav.reference();
  rest.points.erase(rest.points.begin());  // the first point is the vehicle itself
  EXPECT_LT(check.first_blocked_segment(rest), 0) << "the new detour is clear of the wall";
}

TEST(Navigator, TeleguideHoldsTheHintWhenTheWayIsFree) {
  Mission m;
  m.behavior = Behavior::kTeleguide;
  m.speed_mps = 3.0;
  m.hints = {{0.0, 0.5, 5.0}};
  Navigator nav(m, Pose2{50, 50, 0}, small_robot(), cruise(3));
  const NavOutput n = nav.update(0.0, ToyVehicle{{50, 50, 0}}.state(0.0), {open_map(), {}});
  EXPECT_FALSE(n.follow_path);
  EXPECT_DOUBLE_EQ(n.heading, 0.5);
  EXPECT_DOUBLE_EQ(n.speed_mps, 3.0);  // the hint capped at the mission's speed
  ASSERT_TRUE(n.hint_heading);
  EXPECT_DOUBLE_EQ(*n.hint_heading, 0.5);
}

TEST(Navigator, ARevisionCountsEveryNewPath) {
  auto map = open_map();
  Navigator nav(waypoints({{80, 10}}), Pose2{10, 10, 0}, small_robot(), cruise(4));
  const VehicleState s = ToyVehicle{{10, 10, 0}}.state(0.0);
  nav.update(0.0, s, {map, {}});
  const uint64_t r0 = nav.revision();
  auto blocked = std::make_shared<GridMap>(*map);
  blocked->fill_disk({40, 10}, 3.0);
  const NavOutput n = nav.update(0.05, s, {blocked, {}});
  EXPECT_TRUE(n.path_changed);
  EXPECT_EQ(nav.revision(), r0 + 1);
}

}  // namespace
}  // namespace vcm::planning

namespace vcm::planning {
namespace {

TEST(Navigator, AHeadingOffTheMapStopsWithThatReason) {
  Mission m;
  m.behavior = Behavior::kTeleguide;
  m.speed_mps = 4.0;
  m.hints = {{0.0, 0.0, 4.0}};
  NavigatorOptions o;
  o.robot_radius_m = 2.0;
  Navigator nav(m, Pose2{190, 60, 0}, o, cruise(4));  // 10 m from the map's east edge
  const NavOutput n = nav.update(0.0, ToyVehicle{{190, 60, 0}}.state(0.0), {open_map(), {}});
  EXPECT_EQ(n.state, NavState::kNoPath);
  EXPECT_EQ(n.reason, "the operator's heading leads off the map");
}

}  // namespace
}  // namespace vcm::planning
