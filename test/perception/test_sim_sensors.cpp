// The simulated laser scanner and stereo camera: geometry, noise, determinism, simulator and
// driver plumbing.
#include <gtest/gtest.h>

#include <cmath>

#include "vcm/drivers/sim_backend.hpp"
#include "vcm/sim/laser.hpp"
#include "vcm/sim/simulator.hpp"
#include "vcm/sim/stereo_camera.hpp"
#include "vcm/sim/vehicle_params.hpp"

namespace vcm::sim {
namespace {

PlantState at(double x, double y, double yaw, double t = 0.0) {
  PlantState s;
  s.t = t;
  s.pose = {x, y, yaw};
  return s;
}

TEST(SimLaser, FlatGroundRangesFollowTheBeamElevation) {
  World world(WorldSpec{});
  LaserParams p;
  LaserModel laser(p, world, ObstacleHeights{}, Rng(5));
  const LaserScan scan = laser.render(at(100, 100, 0.4));
  ASSERT_EQ(scan.returns.size(), static_cast<size_t>(p.beams * p.columns));
  int down = 0, dropped = 0, up_returns = 0;
  for (const LaserReturn& r : scan.returns) {
    if (r.elevation >= 0.0f) {
      up_returns += r.range_m > 0.0f;
      continue;
    }
    const double expect = p.mount_z_m / std::sin(-r.elevation);
    if (expect > p.max_range_m) continue;
    ++down;
    if (!(r.range_m > 0.0f)) {
      ++dropped;
      continue;
    }
    EXPECT_NEAR(r.range_m, expect, 5 * p.range_sigma_m);
  }
  EXPECT_EQ(up_returns, 0) << "flat empty world: beams at or above the horizon see nothing";
  const double rate = static_cast<double>(dropped) / down;
  EXPECT_NEAR(rate, p.dropout_prob, 0.01);
}

TEST(SimLaser, SeesACylinderAtItsRangeAndIsDeterministic) {
  WorldSpec ws;
  ws.circles.push_back({Vec2(60, 50), 1.0});
  World world(ws);
  LaserParams p;
  p.range_sigma_m = 0.0;
  p.dropout_prob = 0.0;
  p.elevation_min_deg = -10;
  p.elevation_max_deg = 0;
  p.beams = 11;  // 1 degree apart, the top one level
  LaserModel laser(p, world, ObstacleHeights{}, Rng(5));
  const LaserScan scan = laser.render(at(50, 50, 0.0));
  // Azimuth 0 (column 0), level beam: the cylinder's side at 9 m.
  bool found = false;
  for (const LaserReturn& r : scan.returns) {
    if (r.azimuth == 0.0f && r.elevation == 0.0f) {
      EXPECT_NEAR(r.range_m, 9.0, 1e-6);
      found = true;
    }
  }
  EXPECT_TRUE(found);
  LaserParams q;
  LaserModel a(q, world, ObstacleHeights{}, Rng(9)), b(q, world, ObstacleHeights{}, Rng(9)),
      c(q, world, ObstacleHeights{}, Rng(10));
  const LaserScan sa = a.render(at(50, 50, 0.1)), sb = b.render(at(50, 50, 0.1)),
                  sc = c.render(at(50, 50, 0.1));
  int differ = 0;
  for (size_t i = 0; i < sa.returns.size(); ++i) {
    ASSERT_EQ(sa.returns[i].range_m, sb.returns[i].range_m);
    differ += sa.returns[i].range_m != sc.returns[i].range_m;
  }
  EXPECT_GT(differ, 1000) << "another seed gives other noise";
}

TEST(SimStereo, RendersTexturedGroundAndObstaclesDeterministically) {
  WorldSpec ws;
  ws.polygons.push_back({{Vec2(60, 45), Vec2(62, 45), Vec2(62, 55), Vec2(60, 55)}});
  World world(ws);
  StereoCameraParams p;
  StereoCameraModel a(p, world, ObstacleHeights{}, Rng(1)), b(p, world, ObstacleHeights{}, Rng(1));
  const StereoFrame fa = a.render(at(50, 50, 0.0)), fb = b.render(at(50, 50, 0.0));
  ASSERT_EQ(fa.left.size(), static_cast<size_t>(p.width * p.height));
  EXPECT_EQ(fa.left, fb.left);
  EXPECT_EQ(fa.right, fb.right);
  EXPECT_NE(fa.left, fa.right);
  // The sky row 0 is texture-less (noise only); the ground rows are textured.
  auto row_std = [&](int v) {
    double s = 0, s2 = 0;
    for (int u = 0; u < p.width; ++u) {
      const double g = fa.left[static_cast<size_t>(v) * p.width + u];
      s += g;
      s2 += g * g;
    }
    const double m = s / p.width;
    return std::sqrt(s2 / p.width - m * m);
  };
  EXPECT_LT(row_std(0), 3 * p.noise_dn);
  EXPECT_GT(row_std(p.height - 20), 10.0);
  EXPECT_EQ(fa.seq, 0u);
  EXPECT_EQ(a.render(at(50, 50, 0.0)).seq, 1u);
}

TEST(SimSensors, SimulatorAndDriversDeliverScansAndFramesWhenEnabled) {
  WorldSpec ws;
  ws.size_m = {100, 100};
  SimulatorOptions so;
  so.laser_enabled = true;
  so.stereo_enabled = true;
  so.stereo.width = 64;
  so.stereo.height = 48;
  so.stereo.fx = so.stereo.fy = 40;
  so.stereo.cx = 31.5;
  so.stereo.cy = 15;
  Simulator sim(ws, VehicleParams{}, so, Pose2{50, 50, 0});
  drivers::SimDevices dev = drivers::make_sim_devices(sim);
  ASSERT_TRUE(dev.laser);
  ASSERT_TRUE(dev.stereo);
  sim.advance(0.35);
  std::vector<LaserScan> scans;
  std::vector<StereoFrame> frames;
  dev.laser->read(&scans);
  dev.stereo->read(&frames);
  ASSERT_EQ(scans.size(), 4u);  // t = 0, 0.1, 0.2, 0.3
  ASSERT_EQ(frames.size(), 4u);
  for (size_t i = 0; i < 4; ++i) {
    EXPECT_NEAR(scans[i].t, 0.1 * i, 1e-9);
    EXPECT_EQ(scans[i].t, frames[i].t) << "the frame grabber and the laser share the clock";
    EXPECT_EQ(scans[i].seq, i);
  }
  SimulatorOptions off;
  Simulator plain(ws, VehicleParams{}, off, Pose2{50, 50, 0});
  EXPECT_EQ(plain.laser(), nullptr);
  EXPECT_EQ(plain.stereo(), nullptr);
  EXPECT_FALSE(drivers::make_sim_devices(plain).laser);
  so.laser.beams = 0;
  EXPECT_THROW(Simulator(ws, VehicleParams{}, so, Pose2{50, 50, 0}), std::invalid_argument);
}

}  // namespace
}  // namespace vcm::sim
