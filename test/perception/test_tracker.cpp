// ObstacleTracker: clusters of laser obstacle points into constant-velocity tracks.
#include "vcm/perception/tracker.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "vcm/core/units.hpp"

namespace vcm::perception {
namespace {

// A laser observation at t from a sensor at `sensor` with, for each cylinder of radius r at a
// centre, the half of its surface that faces the sensor, 0.1 m apart on the arc, at three heights.
Observation scan_of(double t, const std::vector<Vec2>& centres, double r = 0.4,
                    const Vec2& sensor = Vec2::Zero()) {
  Observation o;
  o.source = Source::kLaser;
  o.t = t;
  o.beams = true;
  o.sensor_xy = sensor;
  for (const Vec2& c : centres) {
    const double facing = std::atan2(sensor.y() - c.y(), sensor.x() - c.x());
    for (double a = facing - kPi / 2; a <= facing + kPi / 2 + 1e-9; a += 0.1 / r) {
      for (float h : {0.5f, 1.0f, 1.5f}) {
        ClassifiedPoint p;
        p.x = static_cast<float>(c.x() + r * std::cos(a));
        p.y = static_cast<float>(c.y() + r * std::sin(a));
        p.h = h;
        p.cls = PointClass::kObstacle;
        o.points.push_back(p);
      }
    }
  }
  // Ground points around: never clustered.
  for (int i = 0; i < 50; ++i) {
    ClassifiedPoint g;
    g.x = static_cast<float>(i * 0.7);
    g.y = -3.0f;
    g.cls = PointClass::kGround;
    o.points.push_back(g);
  }
  return o;
}

TEST(ObstacleTracker, AWalkingPersonIsTrackedWithItsVelocity) {
  ObstacleTracker tr;
  for (int k = 0; k <= 20; ++k) {  // 2 s at 10 Hz, 1.5 m/s north-east
    const double t = 0.1 * k;
    tr.update(scan_of(t, {Vec2(10.0 + 1.2 * t, 5.0 + 0.9 * t)}));
  }
  const auto m = tr.moving(2.0);
  ASSERT_EQ(m.size(), 1u);
  EXPECT_NEAR(m[0].velocity.x(), 1.2, 0.1);
  EXPECT_NEAR(m[0].velocity.y(), 0.9, 0.1);
  // The centre, not the centroid of the visible half (0.25 m nearer the sensor).
  EXPECT_NEAR(m[0].position.x(), 10.0 + 2.4, 0.08);
  EXPECT_NEAR(m[0].position.y(), 5.0 + 1.8, 0.08);
  EXPECT_NEAR(m[0].radius_m, 0.4, 0.08);
  // Predicted ahead at its velocity (within max_age_s of the last update).
  const auto ahead = tr.moving(2.4);
  ASSERT_EQ(ahead.size(), 1u);
  EXPECT_NEAR(ahead[0].position.y() - m[0].position.y(), 0.4 * 0.9, 0.02);
}

TEST(ObstacleTracker, StaticObstaclesAreNotReportedAsMoving) {
  ObstacleTracker tr;
  for (int k = 0; k <= 30; ++k) tr.update(scan_of(0.1 * k, {Vec2(10, 5), Vec2(20, -4)}));
  EXPECT_EQ(tr.tracks().size(), 2u);
  EXPECT_TRUE(tr.moving(3.0).empty());
}

TEST(ObstacleTracker, ATreeSeenFromAPassingVehicleDoesNotMove) {
  // A tree of r 1.5 m 5 m beside the route, the sensor passing at 4 m/s: the visible half turns
  // with the bearing, so its centroid slides by up to 0.76 m/s round the tree.
  ObstacleTracker tr;
  size_t reported = 0;
  double fastest = 0.0;  // the track's largest speed estimate once confirmed
  for (int k = 0; k <= 100; ++k) {
    const double t = 0.1 * k;
    tr.update(scan_of(t, {Vec2(20.0, 5.0)}, 1.5, Vec2(4.0 * t, 0.0)));
    reported = std::max(reported, tr.moving(t).size());
    ASSERT_EQ(tr.tracks().size(), 1u);
    if (tr.tracks()[0].hits >= tr.options().min_hits) {
      fastest = std::max(fastest, tr.tracks()[0].velocity.norm());
    }
  }
  EXPECT_EQ(reported, 0u);
  // The centre is corrected for the view: the centroid alone would slide at up to 0.76 m/s.
  EXPECT_LT(fastest, 0.2);
}

TEST(ObstacleTracker, TwoMoversKeepTheirOwnTracks) {
  ObstacleTracker tr;
  for (int k = 0; k <= 20; ++k) {
    const double t = 0.1 * k;
    tr.update(scan_of(t, {Vec2(10.0 + 2.0 * t, 0.0), Vec2(10.0, 8.0 - 1.0 * t)}));
  }
  auto m = tr.moving(2.0);
  ASSERT_EQ(m.size(), 2u);
  if (m[0].velocity.x() < m[1].velocity.x()) std::swap(m[0], m[1]);
  EXPECT_NEAR(m[0].velocity.x(), 2.0, 0.1);
  EXPECT_NEAR(m[0].velocity.y(), 0.0, 0.1);
  EXPECT_NEAR(m[1].velocity.x(), 0.0, 0.1);
  EXPECT_NEAR(m[1].velocity.y(), -1.0, 0.1);
  EXPECT_NE(m[0].id, m[1].id);
}

TEST(ObstacleTracker, UnconfirmedAndVanishedTracksAreNotReported) {
  TrackerOptions o;
  o.min_hits = 12;  // max_age 0.5 s
  ObstacleTracker tr(o);
  for (int k = 0; k <= 10; ++k) tr.update(scan_of(0.1 * k, {Vec2(10.0 + 0.2 * k, 0)}));
  // 11 hits, moving at 2 m/s with a small sigma by now: only min_hits holds it back.
  ASSERT_EQ(tr.tracks().size(), 1u);
  EXPECT_GT(tr.tracks()[0].velocity.norm(), 4.0 * tr.tracks()[0].speed_sigma_mps);
  EXPECT_TRUE(tr.moving(1.0).empty());
  tr.update(scan_of(1.1, {Vec2(12.2, 0)}));
  ASSERT_EQ(tr.moving(1.1).size(), 1u);
  // Not updated for more than max_age_s: not reported any more, then dropped.
  EXPECT_TRUE(tr.moving(1.7).empty());
  for (int k = 12; k <= 17; ++k) tr.update(scan_of(0.1 * k, {}));  // gone for 0.6 s
  EXPECT_TRUE(tr.tracks().empty());
  tr.update(scan_of(2.0, {Vec2(5, 5)}));
  tr.reset();
  EXPECT_TRUE(tr.tracks().empty());
}

TEST(ObstacleTracker, WallsAndSparseNoiseAreNotClustered) {
  ObstacleTracker tr;
  Observation o;
  o.source = Source::kLaser;
  for (int i = 0; i < 200; ++i) {  // a 20 m wall
    ClassifiedPoint p;
    p.x = 15.0f;
    p.y = static_cast<float>(-10.0 + 0.1 * i);
    p.cls = PointClass::kObstacle;
    o.points.push_back(p);
  }
  for (int i = 0; i < 40; ++i) {  // 4 m of a wall's face: within max_radius_m, but thin
    ClassifiedPoint p;
    p.x = static_cast<float>(30.0 + 0.1 * i);
    p.y = static_cast<float>(8.0 + 0.01 * (i % 3));
    p.cls = PointClass::kObstacle;
    o.points.push_back(p);
  }
  ClassifiedPoint lone;  // one stray point
  lone.x = 5.0f;
  lone.y = 5.0f;
  lone.cls = PointClass::kObstacle;
  o.points.push_back(lone);
  tr.update(o);
  EXPECT_TRUE(tr.tracks().empty());
  // Stereo observations and older laser ones are ignored.
  Observation st = scan_of(1.0, {Vec2(3, 3)});
  st.source = Source::kStereo;
  tr.update(st);
  EXPECT_TRUE(tr.tracks().empty());
  tr.update(scan_of(2.0, {Vec2(3, 3)}));
  tr.update(scan_of(1.5, {Vec2(9, 9)}));
  EXPECT_EQ(tr.tracks().size(), 1u);
}

TEST(ObstacleTracker, BadOptionsAreNamed) {
  TrackerOptions o;
  o.gate_m = 0.0;
  try {
    ObstacleTracker t(o);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("gate_m"), std::string::npos);
  }
  o = {};
  o.min_hits = 0;
  EXPECT_THROW(ObstacleTracker{o}, std::invalid_argument);
}

}  // namespace
}  // namespace vcm::perception
