// ObstacleTracker: clusters of laser obstacle points into constant-velocity tracks.
#include "vcm/perception/tracker.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "vcm/core/units.hpp"

namespace vcm::perception {
namespace {

// A laser observation at t with the visible half of a cylinder of radius r at (cx, cy), seen from
// the origin side (points facing -x), 0.1 m apart on the arc and three heights.
Observation scan_of(double t, const std::vector<Vec2>& centres, double r = 0.4) {
  Observation o;
  o.source = Source::kLaser;
  o.t = t;
  o.beams = true;
  for (const Vec2& c : centres) {
    for (double a = kPi / 2; a <= 3 * kPi / 2 + 1e-9; a += 0.1 / r) {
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
  // Ground points everywhere around: never clustered.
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
  // The centroid of the visible half lies 2r/pi = 0.25 m towards the sensor (-x).
  EXPECT_NEAR(m[0].position.x(), 10.0 + 2.4 - 0.25, 0.1);
  EXPECT_NEAR(m[0].position.y(), 5.0 + 1.8, 0.1);
  EXPECT_GT(m[0].radius_m, 0.3);
  // Predicted ahead at its velocity.
  EXPECT_NEAR(tr.moving(3.0)[0].position.y() - m[0].position.y(), 0.9, 0.1);
}

TEST(ObstacleTracker, StaticObstaclesAreNotReportedAsMoving) {
  ObstacleTracker tr;
  for (int k = 0; k <= 30; ++k) tr.update(scan_of(0.1 * k, {Vec2(10, 5), Vec2(20, -4)}));
  EXPECT_EQ(tr.tracks().size(), 2u);
  EXPECT_TRUE(tr.moving(3.0).empty());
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
  ObstacleTracker tr;  // min_hits 4, max_age 0.5 s
  tr.update(scan_of(0.0, {Vec2(10, 0)}));
  tr.update(scan_of(0.1, {Vec2(10.2, 0)}));
  EXPECT_TRUE(tr.moving(0.1).empty());  // two hits only
  for (int k = 2; k <= 10; ++k) tr.update(scan_of(0.1 * k, {Vec2(10.0 + 0.2 * k, 0)}));
  ASSERT_EQ(tr.moving(1.0).size(), 1u);
  for (int k = 11; k <= 17; ++k) tr.update(scan_of(0.1 * k, {}));  // gone for 0.7 s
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
