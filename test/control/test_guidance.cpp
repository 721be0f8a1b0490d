// Tests of PathGuidance (pure pursuit with a speed-scheduled lookahead, slowing before turns and
// at the goal) and closest_point_on_path. Expectations are worked by hand from the defaults of
// GuidanceOptions: cruise 5 m/s, lookahead 5 m + 1.2 s * |v| capped at 20 m, lateral accel
// 0.8 m/s^2, decel 0.6 m/s^2, min speed 0.8 m/s, goal tolerance 2 m, preview 40 m.
// Frames: world ENU, yaw CCW positive; cross-track positive LEFT of the path.
#include "vcm/control/guidance.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "vcm/core/units.hpp"

namespace vcm::control {
namespace {

constexpr double kTol = 1e-9;  // pure geometry: exact up to rounding

Path make_path(std::vector<Vec2> pts) {
  Path p;
  p.points = std::move(pts);
  return p;
}

Path straight(double length = 100.0) {
  return make_path({{0.0, 0.0}, {length, 0.0}});
}

// Along-path parameter [m] of a point lying on a path without overlaps.
double s_of(const Path& path, const Vec2& p) {
  double s = 0.0;
  closest_point_on_path(path, p, nullptr, &s, nullptr);
  return s;
}

// ---------------------------------------------------------------------------------------------
// Straight path: setpoints, cross-track sign, heading error.

TEST(PathGuidance, StraightPathOnTheLineGivesPathHeadingAndZeroCrossTrack) {
  PathGuidance g(straight(), GuidanceOptions{});
  const GuidanceOutput out = g.update(Pose2{10.0, 0.0, 0.0}, 3.0);
  EXPECT_NEAR(out.setpoints.heading, 0.0, kTol);
  EXPECT_NEAR(out.setpoints.curvature, 0.0, kTol);
  EXPECT_NEAR(out.cross_track_m, 0.0, kTol);
  EXPECT_NEAR(out.path_heading, 0.0, kTol);
  EXPECT_NEAR(out.heading_error, 0.0, kTol);
  EXPECT_NEAR(out.reference.x(), 10.0, kTol);
  EXPECT_NEAR(out.reference.y(), 0.0, kTol);
  EXPECT_NEAR(out.distance_to_goal_m, 90.0, kTol);
  EXPECT_EQ(out.segment, 0u);
  EXPECT_FALSE(out.done);
}

TEST(PathGuidance, DiagonalPathHeadingSetpointIsTheTangent) {
  // 3-4-5 triangle: heading atan2(4, 3); from (3, 4) at rest, lookahead 5 m -> (6, 8).
  PathGuidance g(make_path({{0.0, 0.0}, {30.0, 40.0}}), GuidanceOptions{});
  const double h = std::atan2(4.0, 3.0);
  const GuidanceOutput out = g.update(Pose2{3.0, 4.0, h}, 0.0);
  EXPECT_NEAR(out.setpoints.heading, h, kTol);
  EXPECT_NEAR(out.path_heading, h, kTol);
  EXPECT_NEAR(out.lookahead.x(), 6.0, kTol);
  EXPECT_NEAR(out.lookahead.y(), 8.0, kTol);
  EXPECT_NEAR(out.cross_track_m, 0.0, kTol);
  EXPECT_NEAR(out.distance_to_goal_m, 45.0, kTol);
}

TEST(PathGuidance, CrossTrackIsPositiveLeftOfThePath) {
  PathGuidance east(straight(), GuidanceOptions{});
  // Path runs +x: left is +y.
  EXPECT_NEAR(east.update(Pose2{10.0, 2.0, 0.0}, 0.0).cross_track_m, 2.0, kTol);
  EXPECT_NEAR(east.update(Pose2{10.0, -3.0, 0.0}, 0.0).cross_track_m, -3.0, kTol);
  // Path runs -x (west): left is -y, so y = +2 is 2 m to the RIGHT.
  PathGuidance west(make_path({{100.0, 0.0}, {0.0, 0.0}}), GuidanceOptions{});
  EXPECT_NEAR(west.update(Pose2{90.0, 2.0, kPi}, 0.0).cross_track_m, -2.0, kTol);
  EXPECT_NEAR(west.update(Pose2{90.0, -1.5, kPi}, 0.0).cross_track_m, 1.5, kTol);
}

TEST(PathGuidance, PursuitSteersBackTowardsThePath) {
  // 3 m right of an eastbound path at 5 m/s: L = 5 + 1.2*5 = 11 m, lookahead (21, 0) from the
  // reference (10, 0); heading setpoint atan2(3, 11) (left, CCW), pure-pursuit curvature
  // 2 y / d^2 = 2*3/130.
  PathGuidance g(straight(), GuidanceOptions{});
  const GuidanceOutput out = g.update(Pose2{10.0, -3.0, 0.0}, 5.0);
  EXPECT_NEAR(out.lookahead.x(), 21.0, kTol);
  EXPECT_NEAR(out.lookahead.y(), 0.0, kTol);
  EXPECT_NEAR(out.setpoints.heading, std::atan2(3.0, 11.0), kTol);
  EXPECT_NEAR(out.setpoints.curvature, 6.0 / 130.0, kTol);
}

TEST(PathGuidance, HeadingErrorIsWrappedPathHeadingMinusYaw) {
  PathGuidance east(straight(), GuidanceOptions{});
  EXPECT_NEAR(east.update(Pose2{10.0, 0.0, 0.3}, 0.0).heading_error, -0.3, kTol);
  EXPECT_NEAR(east.update(Pose2{10.0, 0.0, -0.5}, 0.0).heading_error, 0.5, kTol);
  // Westbound path (heading pi), yaw -3.0: pi + 3 wraps to 3 - pi = -0.1416 (not 6.14).
  PathGuidance west(make_path({{100.0, 0.0}, {0.0, 0.0}}), GuidanceOptions{});
  const GuidanceOutput w = west.update(Pose2{90.0, 0.0, -3.0}, 0.0);
  EXPECT_NEAR(std::abs(w.path_heading), kPi, kTol);
  EXPECT_NEAR(w.heading_error, 3.0 - kPi, 1e-12);
  // Yaw 3.0 on the same path: pi - 3 = +0.1416.
  EXPECT_NEAR(west.update(Pose2{90.0, 0.0, 3.0}, 0.0).heading_error, kPi - 3.0, 1e-12);
}

// ---------------------------------------------------------------------------------------------
// Lookahead scheduling.

TEST(PathGuidance, LookaheadDistanceIsScheduledOnSpeed) {
  PathGuidance g(straight(), GuidanceOptions{});
  struct Case {
    double speed, expected_x;
  };
  // L = clamp(5 + 1.2 |v|, 5, 20), measured from the reference (10, 0).
  const Case cases[] = {
      {0.0, 15.0},   // minimum
      {2.5, 18.0},   // 5 + 3
      {5.0, 21.0},   // 5 + 6
      {10.0, 27.0},  // 5 + 12
      {20.0, 30.0},  // 5 + 24 = 29 capped at 20
      {-5.0, 21.0},  // |v|: reversing looks as far
  };
  for (const Case& c : cases) {
    const GuidanceOutput out = g.update(Pose2{10.0, 0.0, 0.0}, c.speed);
    EXPECT_NEAR(out.lookahead.x(), c.expected_x, kTol) << "speed " << c.speed;
    EXPECT_NEAR(out.lookahead.y(), 0.0, kTol) << "speed " << c.speed;
  }
}

TEST(PathGuidance, LookaheadHonoursOptionsAndStopsAtTheGoal) {
  GuidanceOptions opt;
  opt.lookahead_min_m = 3.0;
  opt.lookahead_time_s = 2.0;
  opt.lookahead_max_m = 8.0;
  PathGuidance g(straight(), opt);
  EXPECT_NEAR(g.update(Pose2{10.0, 0.0, 0.0}, 1.0).lookahead.x(), 15.0, kTol);  // 3 + 2
  EXPECT_NEAR(g.update(Pose2{10.0, 0.0, 0.0}, 4.0).lookahead.x(), 18.0, kTol);  // 11 -> 8
  // Beyond the end of the path the lookahead is the goal.
  EXPECT_NEAR(g.update(Pose2{97.0, 0.0, 0.0}, 4.0).lookahead.x(), 100.0, kTol);
}

TEST(PathGuidance, LookaheadFollowsThePathAroundACorner) {
  // (6, 0) at 5 m/s on an L: s_ref = 6, s_la = 17 -> 7 m up the second leg: (10, 7).
  PathGuidance g(make_path({{0.0, 0.0}, {10.0, 0.0}, {10.0, 10.0}}), GuidanceOptions{});
  const GuidanceOutput out = g.update(Pose2{6.0, 0.0, 0.0}, 5.0);
  EXPECT_NEAR(out.lookahead.x(), 10.0, kTol);
  EXPECT_NEAR(out.lookahead.y(), 7.0, kTol);
  EXPECT_NEAR(out.setpoints.heading, std::atan2(7.0, 4.0), kTol);
  EXPECT_EQ(out.segment, 0u);
}

// ---------------------------------------------------------------------------------------------
// Speed setpoint.

TEST(PathGuidance, CruiseSpeedOnALongStraight) {
  GuidanceOptions opt;
  PathGuidance g(straight(1000.0), opt);
  for (double x : {0.0, 10.0, 500.0, 900.0}) {
    EXPECT_NEAR(g.update(Pose2{x, 0.0, 0.0}, 5.0).setpoints.speed_mps, opt.cruise_speed_mps, kTol)
        << "x " << x;
  }
  opt.cruise_speed_mps = 3.0;
  PathGuidance g3(straight(1000.0), opt);
  EXPECT_NEAR(g3.update(Pose2{10.0, 0.0, 0.0}, 3.0).setpoints.speed_mps, 3.0, kTol);
}

// Speed through a corner of angle `turn` with lookahead L, as documented in guidance.cpp: the
// pursuit cuts the corner on an arc of radius R = L / (2 sin(turn/2)) (at least 1 m), so
// v_turn = sqrt(a_lat R).
double v_turn(double L, double turn, double a_lat = 0.8) {
  const double r = std::max(1.0, 0.5 * L / std::sin(0.5 * turn));
  return std::sqrt(a_lat * r);
}

TEST(PathGuidance, SlowsBeforeASharpCorner) {
  GuidanceOptions opt;
  const Path path = make_path({{0.0, 0.0}, {100.0, 0.0}, {100.0, 100.0}});
  PathGuidance g(path, opt);
  // 80 m before the corner (beyond the 40 m preview) and 180 m from the goal: cruise.
  const double v_straight = g.update(Pose2{20.0, 0.0, 0.0}, 5.0).setpoints.speed_mps;
  EXPECT_NEAR(v_straight, 5.0, kTol);
  // 10 m before a 90 degree corner at 5 m/s: L = 11, R = 5.5/sin(45 deg) = 7.778 m,
  // v_turn^2 = 0.8*7.778 = 6.222, v = sqrt(6.222 + 2*0.6*10) = 4.269 m/s.
  const double v_corner = g.update(Pose2{90.0, 0.0, 0.0}, 5.0).setpoints.speed_mps;
  EXPECT_NEAR(v_corner, 4.2688, 1e-3);
  EXPECT_LT(v_corner, v_straight - 0.5);
  // At the vertex itself (yaw 0.8 rad keeps the pursuit angle below 45 degrees), v = v_turn.
  EXPECT_NEAR(g.update(Pose2{100.0, 0.0, 0.8}, 5.0).setpoints.speed_mps, 2.4945, 1e-3);
}

TEST(PathGuidance, CornerSpeedIsBoundedByTheBrakingCurve) {
  GuidanceOptions opt;
  const Path path = make_path({{0.0, 0.0}, {100.0, 0.0}, {100.0, 100.0}});
  for (double speed : {0.0, 2.0, 5.0}) {
    PathGuidance g(path, opt);
    const double L = opt.lookahead_min_m + opt.lookahead_time_s * speed;
    const double vt = v_turn(L, kPi / 2);
    double prev = std::numeric_limits<double>::infinity();
    for (double x = 50.0; x <= 99.5; x += 0.5) {
      const double d = 100.0 - x;
      const double v = g.update(Pose2{x, 0.0, 0.0}, speed).setpoints.speed_mps;
      EXPECT_LE(v, std::sqrt(vt * vt + 2.0 * opt.decel_mps2 * d) + 1e-9)
          << "x " << x << " speed " << speed;
      EXPECT_LE(v, prev + 1e-9) << "speed rises while approaching the corner, x " << x;
      prev = v;
    }
    // Within the last metre the corner limit is active (well below cruise).
    EXPECT_LT(prev, std::sqrt(vt * vt + 2.0 * opt.decel_mps2 * 0.5) + 1e-9);
    EXPECT_LT(prev, 0.8 * opt.cruise_speed_mps);
  }
}

TEST(PathGuidance, SharperCornersAreTakenSlower) {
  // Same distance (10 m) before a 30 and a 90 degree corner.
  const Path gentle = make_path({{0.0, 0.0}, {100.0, 0.0}, {200.0, 100.0 * std::tan(kPi / 6)}});
  const Path sharp = make_path({{0.0, 0.0}, {100.0, 0.0}, {100.0, 100.0}});
  PathGuidance a(gentle, GuidanceOptions{}), b(sharp, GuidanceOptions{});
  // 30 degrees at 5 m/s: R = 5.5/sin(15 deg) = 21.25 m, v = sqrt(0.8*21.25 + 12) = 5.39 -> cruise.
  EXPECT_NEAR(a.update(Pose2{90.0, 0.0, 0.0}, 5.0).setpoints.speed_mps, 5.0, kTol);
  EXPECT_LT(b.update(Pose2{90.0, 0.0, 0.0}, 5.0).setpoints.speed_mps, 4.5);
}

TEST(PathGuidance, SlowsForADenselySampledCurve) {
  // The same 90 degree turn as a quarter circle of radius 10 m sampled every 0.5 m (0.05 rad a
  // vertex), as a planner or smoother would hand it over. At the 0.8 m/s^2 lateral limit the arc
  // allows sqrt(0.8*10) = 2.83 m/s; even if the pursuit cut it on twice the radius,
  // sqrt(0.8*20) = 4 m/s. 5 m/s would be 2.5 m/s^2, three times the limit.
  Path path = make_path({{0.0, 0.0}});
  for (int i = 0; i <= 31; ++i) {
    const double th = std::min(0.05 * i, kPi / 2);
    path.points.emplace_back(100.0 + 10.0 * std::sin(th), 10.0 - 10.0 * std::cos(th));
  }
  path.points.emplace_back(110.0, 100.0);
  PathGuidance g(path, GuidanceOptions{});
  const double v_start = g.update(Pose2{100.0, 0.0, 0.0}, 5.0).setpoints.speed_mps;
  EXPECT_LE(v_start, 4.0) << "at the start of the arc";
  const double th = kPi / 4;
  const double v_mid =
      g.update(Pose2{100.0 + 10.0 * std::sin(th), 10.0 - 10.0 * std::cos(th), th}, 5.0)
          .setpoints.speed_mps;
  EXPECT_LE(v_mid, 4.0) << "in the middle of the arc";
}

TEST(PathGuidance, SlowsNearTheGoalAndStopsWithinTolerance) {
  GuidanceOptions opt;
  PathGuidance g(straight(), opt);
  // 5 m to go: sqrt(2*0.6*5) = 2.449 m/s.
  EXPECT_NEAR(g.update(Pose2{95.0, 0.0, 0.0}, 2.0).setpoints.speed_mps, std::sqrt(6.0), 1e-9);
  for (double x = 60.0; x < 97.95; x += 0.1) {
    const GuidanceOutput out = g.update(Pose2{x, 0.0, 0.0}, 2.0);
    const double d = 100.0 - x;
    const double brake_curve = std::sqrt(2.0 * opt.decel_mps2 * d);
    EXPECT_FALSE(out.done) << "x " << x;
    EXPECT_NEAR(out.distance_to_goal_m, d, 1e-9);
    if (brake_curve > opt.min_speed_mps) {
      EXPECT_LE(out.setpoints.speed_mps, brake_curve + 1e-9) << "x " << x;
    }
    EXPECT_GE(out.setpoints.speed_mps, opt.min_speed_mps - 1e-12) << "x " << x;
  }
  // Within 2 m of the final point but approaching it: not yet done, it drives on to half the
  // tolerance, so that an estimate's error does not leave the vehicle outside it.
  for (double x : {98.1, 98.5, 98.95}) {
    const GuidanceOutput out = g.update(Pose2{x, 0.0, 0.0}, 1.0);
    EXPECT_FALSE(out.done) << x;
    EXPECT_GE(out.setpoints.speed_mps, opt.min_speed_mps - 1e-12) << x;
  }
  // Within 1 m, or within 2 m with the goal abeam or behind: done, speed 0.
  for (const Pose2& p : {Pose2{99.05, 0.0, 0.0}, Pose2{99.9, 0.0, 0.0}, Pose2{101.0, 0.0, 0.0},
                         Pose2{100.0, 1.9, 0.0}, Pose2{100.3, -1.5, 0.0}}) {
    const GuidanceOutput out = g.update(p, 1.0);
    EXPECT_TRUE(out.done) << p.x << "," << p.y;
    EXPECT_EQ(out.setpoints.speed_mps, 0.0) << p.x << "," << p.y;
  }
  // 2.1 m beside the goal: not done, so it creeps at min speed.
  const GuidanceOutput beside = g.update(Pose2{100.0, 2.1, 0.0}, 1.0);
  EXPECT_FALSE(beside.done);
  EXPECT_NEAR(beside.setpoints.speed_mps, opt.min_speed_mps, kTol);
}

TEST(PathGuidance, MinSpeedFloorsTheGoalApproachUntilDone) {
  GuidanceOptions opt;
  opt.goal_tolerance_m = 0.2;
  PathGuidance g(straight(), opt);
  // 0.3 m to go: sqrt(2*0.6*0.3) = 0.6 < 0.8, floored at 0.8 while not done.
  const GuidanceOutput out = g.update(Pose2{99.7, 0.0, 0.0}, 0.5);
  EXPECT_FALSE(out.done);
  EXPECT_NEAR(out.setpoints.speed_mps, 0.8, kTol);
  EXPECT_TRUE(g.update(Pose2{99.95, 0.0, 0.0}, 0.5).done);
}

TEST(PathGuidance, LargePursuitAngleLimitsSpeed) {
  // Facing north on an eastbound path: pursuit angle -90 degrees -> at most max(min, 1) m/s.
  PathGuidance g(straight(), GuidanceOptions{});
  EXPECT_NEAR(g.update(Pose2{10.0, 0.0, kPi / 2}, 0.0).setpoints.speed_mps, 1.0, kTol);
  EXPECT_NEAR(g.update(Pose2{10.0, 0.0, 0.0}, 0.0).setpoints.speed_mps, 5.0, kTol);
}

// ---------------------------------------------------------------------------------------------
// Waypoint navigation (visit_vertices).

const Path& zigzag() {
  static const Path p =
      make_path({{0.0, 0.0}, {10.0, 0.0}, {10.0, 10.0}, {20.0, 10.0}, {20.0, 30.0}});
  return p;
}

TEST(PathGuidance, VisitVerticesLookaheadStopsAtTheNextVertex) {
  GuidanceOptions opt;
  opt.visit_vertices = true;
  PathGuidance g(zigzag(), opt);
  // (6, 0) at 5 m/s: L = 11 would reach (10, 7), but vertex 1 (10, 0) is not visited yet.
  GuidanceOutput out = g.update(Pose2{6.0, 0.0, 0.0}, 5.0);
  EXPECT_NEAR(out.lookahead.x(), 10.0, kTol);
  EXPECT_NEAR(out.lookahead.y(), 0.0, kTol);
  EXPECT_EQ(out.next_vertex, 1u);
  // Cutting the corner 2.12 m from the vertex (outside the 2 m tolerance): not visited, and the
  // reference stays at the end of the first segment, the target on the vertex.
  out = g.update(Pose2{11.5, 1.5, kPi / 2}, 2.0);
  EXPECT_EQ(out.next_vertex, 1u);
  EXPECT_EQ(g.vertices_visited(), 0u);
  EXPECT_EQ(out.segment, 0u);
  EXPECT_NEAR(out.lookahead.x(), 10.0, kTol);
  EXPECT_NEAR(out.lookahead.y(), 0.0, kTol);
  // 1.70 m from the vertex: visited; the reference moves to segment 1 at (10, 1.2) and the
  // lookahead 5 m on (at rest): (10, 6.2).
  out = g.update(Pose2{11.2, 1.2, kPi / 2}, 0.0);
  EXPECT_EQ(out.next_vertex, 2u);
  EXPECT_EQ(g.vertices_visited(), 1u);
  EXPECT_EQ(out.segment, 1u);
  EXPECT_NEAR(out.lookahead.x(), 10.0, kTol);
  EXPECT_NEAR(out.lookahead.y(), 6.2, kTol);
  // reset() forgets the visits.
  g.reset();
  EXPECT_EQ(g.vertices_visited(), 0u);
  EXPECT_EQ(g.update(Pose2{6.0, 0.0, 0.0}, 5.0).next_vertex, 1u);
}

TEST(PathGuidance, PathFollowingLookaheadCutsTheCorner) {
  PathGuidance g(zigzag(), GuidanceOptions{});  // visit_vertices = false
  GuidanceOutput out = g.update(Pose2{6.0, 0.0, 0.0}, 5.0);
  EXPECT_NEAR(out.lookahead.x(), 10.0, kTol);
  EXPECT_NEAR(out.lookahead.y(), 7.0, kTol);  // past vertex 1
  // 2.12 m off the vertex the reference is already on the second leg.
  out = g.update(Pose2{11.5, 1.5, kPi / 2}, 2.0);
  EXPECT_EQ(out.segment, 1u);
  EXPECT_GT(out.lookahead.y(), 1.5);
}

struct Drive {
  std::vector<GuidanceOutput> outs;
  std::vector<Pose2> poses;
};

// An ideal vehicle: turns instantly to the heading setpoint and moves at the speed setpoint.
Drive follow(PathGuidance& g, Pose2 pose, double dt = 0.1, int max_steps = 20000) {
  Drive r;
  double v = 0.0;
  for (int k = 0; k < max_steps; ++k) {
    const GuidanceOutput out = g.update(pose, v);
    r.outs.push_back(out);
    r.poses.push_back(pose);
    if (out.done) break;
    v = out.setpoints.speed_mps;
    pose.yaw = out.setpoints.heading;
    pose.x += v * dt * std::cos(pose.yaw);
    pose.y += v * dt * std::sin(pose.yaw);
  }
  return r;
}

double min_distance(const Drive& r, const Vec2& q) {
  double d = std::numeric_limits<double>::infinity();
  for (const Pose2& p : r.poses) d = std::min(d, std::hypot(p.x - q.x(), p.y - q.y()));
  return d;
}

TEST(PathGuidance, VisitVerticesPassesEveryVertexInOrder) {
  GuidanceOptions opt;
  opt.visit_vertices = true;
  const Path& path = zigzag();
  PathGuidance g(path, opt);
  const Drive r = follow(g, Pose2{0.0, 0.0, 0.0});
  ASSERT_TRUE(r.outs.back().done);
  // Every interior vertex is passed within the tolerance, and the final one reached.
  for (size_t i = 1; i < path.points.size(); ++i) {
    EXPECT_LE(min_distance(r, path.points[i]), opt.goal_tolerance_m + 1e-9) << "vertex " << i;
  }
  EXPECT_EQ(g.vertices_visited(), path.points.size() - 2);
  std::vector<double> cum(path.points.size(), 0.0);
  for (size_t i = 1; i < cum.size(); ++i) {
    cum[i] = cum[i - 1] + (path.points[i] - path.points[i - 1]).norm();
  }
  size_t prev_next = 1;
  for (size_t k = 0; k < r.outs.size(); ++k) {
    const GuidanceOutput& o = r.outs[k];
    // The lookahead never lies beyond the next unvisited vertex.
    EXPECT_LE(s_of(path, o.lookahead), cum[o.next_vertex] + 1e-9) << "step " << k;
    // next_vertex advances one at a time, and only when within tolerance of the vertex passed.
    EXPECT_GE(o.next_vertex, prev_next);
    EXPECT_LE(o.next_vertex, prev_next + 1);
    if (o.next_vertex > prev_next) {
      const Vec2& v = path.points[prev_next];
      EXPECT_LE(std::hypot(r.poses[k].x - v.x(), r.poses[k].y - v.y()), opt.goal_tolerance_m)
          << "step " << k;
    }
    prev_next = o.next_vertex;
  }
}

TEST(PathGuidance, PathFollowingDoesNotVisitCornersButVisitVerticesDoes) {
  GuidanceOptions follow_opt;
  GuidanceOptions visit_opt;
  visit_opt.visit_vertices = true;
  const Path& path = zigzag();
  PathGuidance gf(path, follow_opt), gv(path, visit_opt);
  const Drive rf = follow(gf, Pose2{0.0, 0.0, 0.0});
  const Drive rv = follow(gv, Pose2{0.0, 0.0, 0.0});
  ASSERT_TRUE(rf.outs.back().done);
  ASSERT_TRUE(rv.outs.back().done);
  // Pure pursuit with L >= 5 m cuts a 90 degree corner by well over the 2 m tolerance.
  EXPECT_GT(min_distance(rf, path.points[1]), visit_opt.goal_tolerance_m);
  EXPECT_LE(min_distance(rv, path.points[1]), visit_opt.goal_tolerance_m);
}

// ---------------------------------------------------------------------------------------------
// Progress along paths that come back near themselves.

// Out 50 m east, 4 m north, back 50 m west.
const Path& out_and_back() {
  static const Path p = make_path({{0.0, 0.0}, {50.0, 0.0}, {50.0, 4.0}, {0.0, 4.0}});
  return p;
}

TEST(PathGuidance, ProgressDoesNotJumpBackToAnEarlierLegNearby) {
  PathGuidance g(out_and_back(), GuidanceOptions{});
  // Drive exactly along the path to x = 30 on the return leg.
  for (double x = 0.0; x <= 50.0; x += 1.0) g.update(Pose2{x, 0.0, 0.0}, 2.0);
  for (double y = 0.0; y <= 4.0; y += 1.0) g.update(Pose2{50.0, y, kPi / 2}, 2.0);
  for (double x = 50.0; x >= 30.0; x -= 1.0) g.update(Pose2{x, 4.0, kPi}, 2.0);
  // 2.5 m right of the return leg, 1.5 m from the outbound leg.
  const Pose2 p{30.0, 1.5, kPi};
  // The global closest point is on the outbound leg (the fixture does test something) ...
  double lat = 0.0;
  EXPECT_EQ(closest_point_on_path(out_and_back(), Vec2(p.x, p.y), nullptr, nullptr, &lat), 0u);
  EXPECT_NEAR(lat, 1.5, kTol);
  // ... but guidance keeps its progress on the return leg: westbound, y = 1.5 is LEFT of it.
  const GuidanceOutput out = g.update(p, 2.0);
  EXPECT_EQ(out.segment, 2u);
  EXPECT_NEAR(out.reference.x(), 30.0, kTol);
  EXPECT_NEAR(out.reference.y(), 4.0, kTol);
  EXPECT_NEAR(out.cross_track_m, 2.5, kTol);
  EXPECT_NEAR(out.distance_to_goal_m, 30.0, kTol);
}

TEST(PathGuidance, ProgressDoesNotSkipAheadToALaterLegNearby) {
  PathGuidance g(out_and_back(), GuidanceOptions{});
  for (double x = 0.0; x <= 10.0; x += 1.0) g.update(Pose2{x, 0.0, 0.0}, 2.0);
  // Drifting 2.5 m left of the outbound leg at x = 10 puts the vehicle 1.5 m from the return
  // leg, which is 84 m further along the path. Skipping there would drop the whole out-and-back.
  const GuidanceOutput out = g.update(Pose2{10.0, 2.5, 0.0}, 2.0);
  EXPECT_EQ(out.segment, 0u);
  EXPECT_NEAR(out.cross_track_m, 2.5, kTol);
  EXPECT_NEAR(out.distance_to_goal_m, 94.0, kTol);
}

TEST(PathGuidance, ProgressIsMonotoneAroundAFigureEight) {
  // Lemniscate x = 25 sin t, y = 12.5 sin 2t for t in [0.5, 2 pi + 0.3] (147 m): right lobe
  // first, then through the crossing at the origin (t = pi, at right angles to the other pass),
  // around the left lobe (x down to -25) and back through the crossing (t = 2 pi). The two passes
  // of the crossing are one lobe (~73 m) apart along the path. Cruise 2 m/s keeps the pursuit's
  // corner cutting (tightest radius ~6 m) below 3 m, so the reference moves smoothly.
  Path path;
  const int n = 300;
  for (int i = 0; i <= n; ++i) {
    const double t = 0.5 + (2.0 * kPi - 0.2) * i / n;
    path.points.emplace_back(25.0 * std::sin(t), 12.5 * std::sin(2.0 * t));
  }
  GuidanceOptions opt;
  opt.cruise_speed_mps = 2.0;
  PathGuidance g(path, opt);
  const Vec2& p0 = path.points.front();
  const Vec2& p1 = path.points[1];
  const Drive r =
      follow(g, Pose2{p0.x(), p0.y(), std::atan2(p1.y() - p0.y(), p1.x() - p0.x())}, 0.05);
  ASSERT_TRUE(r.outs.back().done);
  const double total = path.length();
  double prev_s = 0.0;
  size_t prev_seg = 0;
  for (size_t k = 0; k < r.outs.size(); ++k) {
    const GuidanceOutput& o = r.outs[k];
    const double s = total - o.distance_to_goal_m;
    // At <= 2 m/s and 0.05 s a step the vehicle moves 0.1 m; the reference moves faster on the
    // inside of a curve, R/(R-e) <= 6.25/(6.25-3) times, but never back nor 0.5 m in one step.
    EXPECT_GE(s, prev_s - 1e-6) << "step " << k;
    EXPECT_LE(s, prev_s + 0.5) << "step " << k << " at " << r.poses[k].x << "," << r.poses[k].y;
    EXPECT_GE(o.segment, prev_seg) << "step " << k;
    prev_s = s;
    prev_seg = o.segment;
  }
  // Both lobes were driven.
  double min_x = 0.0, max_x = 0.0;
  for (const Pose2& p : r.poses) {
    min_x = std::min(min_x, p.x);
    max_x = std::max(max_x, p.x);
  }
  EXPECT_GT(max_x, 20.0);
  EXPECT_LT(min_x, -20.0) << "the left lobe was skipped";
}

TEST(PathGuidance, OutAndBackIsDrivenCompletely) {
  // A turnaround 12 m wide (a 4 m one is cut across by any pursuit with L >= 5 m, which moves the
  // reference over the end leg legitimately).
  const Path path = make_path({{0.0, 0.0}, {50.0, 0.0}, {50.0, 12.0}, {0.0, 12.0}});
  PathGuidance g(path, GuidanceOptions{});
  const Drive r = follow(g, Pose2{0.0, 0.0, 0.0}, 0.05);
  ASSERT_TRUE(r.outs.back().done);
  double prev_s = 0.0, prev_ct = 0.0;
  for (size_t k = 0; k < r.outs.size(); ++k) {
    const double s = 112.0 - r.outs[k].distance_to_goal_m;
    const double ct = std::abs(r.outs[k].cross_track_m);
    // The vehicle moves <= 5 m/s * 0.05 s = 0.25 m a step. Where the pursuit cuts a 90 degree
    // corner at e from both legs, the closest point jumps from e before the vertex to e after
    // it: 2e. So never back, and never more than 1 m + 2e at once (skipping to the return leg
    // would be ~60 m).
    EXPECT_GE(s, prev_s - 1e-6) << "step " << k;
    EXPECT_LE(s, prev_s + 1.0 + 2.0 * std::max(ct, prev_ct)) << "step " << k;
    prev_s = s;
    prev_ct = ct;
  }
  // It went out to the far end (not straight across to the goal 12 m away).
  double max_x = 0.0;
  for (const Pose2& p : r.poses) max_x = std::max(max_x, p.x);
  EXPECT_GT(max_x, 45.0);
}

// ---------------------------------------------------------------------------------------------
// Construction and options.

TEST(PathGuidance, RepeatedPointsAreDropped) {
  PathGuidance g(make_path({{0.0, 0.0}, {0.0, 0.0}, {10.0, 0.0}, {10.0, 0.0}, {10.0, 10.0}}),
                 GuidanceOptions{});
  EXPECT_EQ(g.path().points.size(), 3u);
  EXPECT_NEAR(g.update(Pose2{10.0, 5.0, kPi / 2}, 0.0).distance_to_goal_m, 5.0, kTol);
}

TEST(PathGuidance, ConstructorRejectsDegeneratePaths) {
  const GuidanceOptions opt;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_THROW(PathGuidance(Path{}, opt), std::invalid_argument);
  EXPECT_THROW(PathGuidance(make_path({{1.0, 2.0}}), opt), std::invalid_argument);
  EXPECT_THROW(PathGuidance(make_path({{1.0, 2.0}, {1.0, 2.0}, {1.0, 2.0}}), opt),
               std::invalid_argument);
  EXPECT_THROW(PathGuidance(make_path({{1.0, 2.0}, {1.0 + 1e-8, 2.0}}), opt),
               std::invalid_argument);
  EXPECT_THROW(PathGuidance(make_path({{0.0, 0.0}, {nan, 1.0}, {5.0, 5.0}}), opt),
               std::invalid_argument);
  EXPECT_THROW(PathGuidance(make_path({{0.0, 0.0}, {5.0, nan}}), opt), std::invalid_argument);
  EXPECT_THROW(PathGuidance(make_path({{0.0, 0.0}, {inf, 0.0}}), opt), std::invalid_argument);
  EXPECT_NO_THROW(PathGuidance(make_path({{0.0, 0.0}, {0.01, 0.0}}), opt));
}

template <typename F>
void expect_invalid_naming(F&& f, const std::string& field) {
  try {
    f();
    ADD_FAILURE() << "no exception for " << field;
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(field), std::string::npos)
        << "message '" << e.what() << "' does not name " << field;
  }
}

TEST(GuidanceOptions, DefaultsAreValid) {
  EXPECT_NO_THROW(GuidanceOptions{}.validate());
}

TEST(GuidanceOptions, ValidateNamesEachBadField) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  struct Bad {
    const char* field;
    void (*apply)(GuidanceOptions&, double);
    std::vector<double> values;
  };
  const std::vector<Bad> bad = {
      {"cruise_speed_mps",
       [](GuidanceOptions& o, double v) { o.cruise_speed_mps = v; },
       {-0.1, nan, inf}},
      {"lookahead_min_m",
       [](GuidanceOptions& o, double v) { o.lookahead_min_m = v; },
       {0.0, -1.0, nan}},
      {"lookahead_time_s",
       [](GuidanceOptions& o, double v) { o.lookahead_time_s = v; },
       {-0.1, nan, inf}},
      {"lookahead_max_m",
       [](GuidanceOptions& o, double v) { o.lookahead_max_m = v; },
       {4.9, 0.0, nan, inf}},  // 4.9 < lookahead_min_m = 5
      {"max_lateral_accel_mps2",
       [](GuidanceOptions& o, double v) { o.max_lateral_accel_mps2 = v; },
       {0.0, -1.0, nan, inf}},
      {"decel_mps2", [](GuidanceOptions& o, double v) { o.decel_mps2 = v; }, {0.0, -1.0, nan}},
      {"min_speed_mps",
       [](GuidanceOptions& o, double v) { o.min_speed_mps = v; },
       {-0.1, nan, inf}},
      {"goal_tolerance_m",
       [](GuidanceOptions& o, double v) { o.goal_tolerance_m = v; },
       {0.0, -2.0, nan}},
      {"preview_m", [](GuidanceOptions& o, double v) { o.preview_m = v; }, {-1.0, nan, inf}},
  };
  for (const Bad& b : bad) {
    for (double v : b.values) {
      GuidanceOptions o;
      b.apply(o, v);
      SCOPED_TRACE(std::string(b.field) + " = " + std::to_string(v));
      expect_invalid_naming([&] { o.validate(); }, std::string("GuidanceOptions.") + b.field);
      // The constructor validates too.
      expect_invalid_naming([&] { PathGuidance(straight(), o); }, b.field);
    }
  }
  // Boundary values that are allowed.
  GuidanceOptions ok;
  ok.cruise_speed_mps = 0.0;
  ok.lookahead_time_s = 0.0;
  ok.lookahead_max_m = ok.lookahead_min_m;
  ok.min_speed_mps = 0.0;
  ok.preview_m = 0.0;
  EXPECT_NO_THROW(ok.validate());
}

// ---------------------------------------------------------------------------------------------
// closest_point_on_path.

TEST(ClosestPointOnPath, ProjectsOnTheNearestSegment) {
  const Path path = make_path({{0.0, 0.0}, {10.0, 0.0}, {10.0, 10.0}});
  Vec2 q;
  double s = 0.0, lat = 0.0;
  // Beside the first leg, to its left.
  EXPECT_EQ(closest_point_on_path(path, Vec2(5.0, 2.0), &q, &s, &lat), 0u);
  EXPECT_NEAR(q.x(), 5.0, kTol);
  EXPECT_NEAR(q.y(), 0.0, kTol);
  EXPECT_NEAR(s, 5.0, kTol);
  EXPECT_NEAR(lat, 2.0, kTol);
  // East of the northbound leg: right of it.
  EXPECT_EQ(closest_point_on_path(path, Vec2(12.0, 5.0), &q, &s, &lat), 1u);
  EXPECT_NEAR(q.x(), 10.0, kTol);
  EXPECT_NEAR(q.y(), 5.0, kTol);
  EXPECT_NEAR(s, 15.0, kTol);
  EXPECT_NEAR(lat, -2.0, kTol);
  // Before the start: the start point, distance 5 (3-4-5), right of the path.
  EXPECT_EQ(closest_point_on_path(path, Vec2(-3.0, -4.0), &q, &s, &lat), 0u);
  EXPECT_NEAR(q.norm(), 0.0, kTol);
  EXPECT_NEAR(s, 0.0, kTol);
  EXPECT_NEAR(lat, -5.0, kTol);
  // Beyond the end: the end point, 5 sqrt 2 away, right of the last leg.
  EXPECT_EQ(closest_point_on_path(path, Vec2(15.0, 15.0), &q, &s, &lat), 1u);
  EXPECT_NEAR(q.x(), 10.0, kTol);
  EXPECT_NEAR(q.y(), 10.0, kTol);
  EXPECT_NEAR(s, 20.0, kTol);
  EXPECT_NEAR(lat, -5.0 * std::sqrt(2.0), kTol);
  // Null outputs are allowed.
  EXPECT_EQ(closest_point_on_path(path, Vec2(9.0, 8.0), nullptr, nullptr, nullptr), 1u);
}

TEST(ClosestPointOnPath, SearchesAllSegments) {
  // Unlike PathGuidance::update there is no progress window: the globally closest leg wins.
  Vec2 q;
  double s = 0.0;
  EXPECT_EQ(closest_point_on_path(out_and_back(), Vec2(30.0, 2.5), &q, &s, nullptr), 2u);
  EXPECT_NEAR(q.y(), 4.0, kTol);
  EXPECT_NEAR(s, 74.0, kTol);  // 50 + 4 + 20
  EXPECT_EQ(closest_point_on_path(out_and_back(), Vec2(30.0, 1.5), &q, &s, nullptr), 0u);
  EXPECT_NEAR(s, 30.0, kTol);
}

TEST(ClosestPointOnPath, RepeatedPointsDoNotBreakTheLateralSign) {
  // A raw path with a repeated first point: the zero-length segment has no tangent; (0, -1) is
  // 1 m to the RIGHT of the eastbound path.
  const Path path = make_path({{0.0, 0.0}, {0.0, 0.0}, {10.0, 0.0}});
  double lat = 0.0;
  closest_point_on_path(path, Vec2(0.0, -1.0), nullptr, nullptr, &lat);
  EXPECT_NEAR(lat, -1.0, kTol);
  closest_point_on_path(path, Vec2(0.0, 1.0), nullptr, nullptr, &lat);
  EXPECT_NEAR(lat, 1.0, kTol);
}

TEST(ClosestPointOnPath, RejectsAPathWithoutASegment) {
  double lat = 0.0;
  EXPECT_THROW(closest_point_on_path(Path{}, Vec2(0.0, 0.0), nullptr, nullptr, &lat),
               std::invalid_argument);
  EXPECT_THROW(
      closest_point_on_path(make_path({{1.0, 1.0}}), Vec2(0.0, 0.0), nullptr, nullptr, &lat),
      std::invalid_argument);
  EXPECT_THROW(closest_point_on_path(make_path({{1.0, 1.0}, {1.0, 1.0}}), Vec2(0.0, 0.0), nullptr,
                                     nullptr, &lat),
               std::invalid_argument);
}

}  // namespace
}  // namespace vcm::control
