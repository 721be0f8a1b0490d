// Fusion into the grid, stage by stage on simulated frames with known answers: a wall at a known
// range, a slope, a person-sized cylinder, a moving obstacle that leaves; the scorer.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <utility>

#include "vcm/perception/fusion.hpp"
#include "vcm/perception/scoring.hpp"
#include "vcm/perception/stages.hpp"
#include "vcm/sim/laser.hpp"
#include "vcm/sim/stereo_camera.hpp"

namespace vcm::perception {
namespace {

sim::PlantState state(const sim::World& w, double x, double y, double yaw, double t = 0.0) {
  sim::PlantState s;
  s.t = t;
  s.pose = {x, y, yaw};
  s.z = w.elevation(Vec2(x, y));
  return s;
}

/// n laser scans and (when stereo) stereo frames from one pose, fused.
OccupancyFusion perceive(const sim::World& w, const Pose2& pose, int n, bool stereo,
                         const FusionOptions& fo = {}) {
  OccupancyFusion f(fo, w.spec().size_m);
  sim::LaserModel laser(sim::LaserParams{}, w, sim::ObstacleHeights{}, sim::Rng(2));
  sim::StereoCameraModel cam(sim::StereoCameraParams{}, w, sim::ObstacleHeights{}, sim::Rng(3));
  for (int k = 0; k < n; ++k) {
    const sim::PlantState s = state(w, pose.x, pose.y, pose.yaw, 0.1 * k);
    f.apply(process_laser(laser.render(s), pose, LaserOptions{}));
    if (stereo) f.apply(process_stereo(cam.render(s), pose, StereoOptions{}));
  }
  return f;
}

int8_t cell(const GridMap& m, double x, double y) {
  int c = 0, r = 0;
  EXPECT_TRUE(m.world_to_cell(Vec2(x, y), &c, &r));
  return m.at(c, r);
}

TEST(Fusion, WallAtKnownRangeIsOccupiedWithFreeSpaceBeforeIt) {
  sim::WorldSpec ws;
  ws.size_m = {100, 100};
  ws.polygons.push_back({{Vec2(30, 40), Vec2(31, 40), Vec2(31, 60), Vec2(30, 60)}});
  sim::World w(ws);
  const GridMap m = perceive(w, Pose2{10, 50, 0}, 3, true).snapshot();
  for (double y = 44.25; y <= 56; y += 0.5) {
    EXPECT_EQ(cell(m, 30.25, y), GridMap::kOccupied) << "wall face at x = 30, y = " << y;
  }
  int free = 0, n = 0;
  for (double x = 15.25; x < 29.0; x += 0.5) {
    for (double y = 47.25; y <= 53; y += 0.5) {
      ++n;
      free += cell(m, x, y) == GridMap::kFree;
      EXPECT_NE(cell(m, x, y), GridMap::kOccupied) << x << ", " << y;
    }
  }
  EXPECT_GT(free, 0.95 * n) << "the ground before the wall is seen free";
  // Behind the wall nothing is seen.
  for (double x = 32.25; x < 40; x += 0.5) EXPECT_EQ(cell(m, x, 50.25), GridMap::kUnknown);
}

TEST(Fusion, StereoAloneSeesTheWall) {
  sim::WorldSpec ws;
  ws.size_m = {100, 100};
  ws.polygons.push_back({{Vec2(30, 40), Vec2(31, 40), Vec2(31, 60), Vec2(30, 60)}});
  sim::World w(ws);
  OccupancyFusion f(FusionOptions{}, ws.size_m);
  sim::StereoCameraModel cam(sim::StereoCameraParams{}, w, sim::ObstacleHeights{}, sim::Rng(3));
  const Pose2 pose{10, 50, 0};
  f.apply(process_stereo(cam.render(state(w, 10, 50, 0)), pose, StereoOptions{}));
  // One stereo frame is not enough (stereo_l_hit < occupied_threshold) ...
  EXPECT_NE(cell(f.snapshot(), 30.25, 50.25), GridMap::kOccupied);
  f.apply(process_stereo(cam.render(state(w, 10, 50, 0, 0.1)), pose, StereoOptions{}));
  // ... two are: the wall's face 18 m from the camera, within its field of view (y 45..55 here).
  const GridMap m = f.snapshot();
  int occ = 0, n = 0;
  for (double y = 45.25; y <= 55; y += 0.5, ++n) occ += cell(m, 30.25, y) == GridMap::kOccupied;
  EXPECT_GE(occ, n - 1);
  for (double x = 16.25; x < 29.0; x += 0.5) EXPECT_NE(cell(m, x, 50.25), GridMap::kOccupied);
}

TEST(Fusion, HillSlopeIsNotAnObstacle) {
  sim::WorldSpec ws;
  ws.size_m = {200, 200};
  ws.hills.push_back({100, 100, 6.0, 40.0});  // max slope 0.24 (13 degrees)
  sim::World w(ws);
  for (const Pose2& pose : {Pose2{75, 100, 0.0}, Pose2{100, 80, 1.2}}) {
    const GridMap m = perceive(w, pose, 3, true).snapshot();
    int occupied = 0, free = 0;
    for (int r = 0; r < m.height(); ++r)
      for (int c = 0; c < m.width(); ++c) {
        occupied += m.at(c, r) == GridMap::kOccupied;
        free += m.at(c, r) == GridMap::kFree;
      }
    EXPECT_EQ(occupied, 0) << "pose " << pose.x << ", " << pose.y;
    EXPECT_GT(free, 2000);
  }
}

TEST(Fusion, PersonSizedCylinderIsAnObstacle) {
  sim::WorldSpec ws;
  ws.size_m = {100, 100};
  ws.moving.push_back({0.3, {Vec2(22, 53)}, 0.0, false});  // a person standing still
  sim::World w(ws);
  const GridMap m = perceive(w, Pose2{10, 50, 0}, 3, true).snapshot();
  int near = 0;
  for (double x = 21.25; x <= 23; x += 0.5)
    for (double y = 52.25; y <= 54; y += 0.5) near += cell(m, x, y) == GridMap::kOccupied;
  EXPECT_GE(near, 1);
  int elsewhere = 0;
  for (int r = 0; r < m.height(); ++r)
    for (int c = 0; c < m.width(); ++c)
      if (m.at(c, r) == GridMap::kOccupied && (m.cell_center(c, r) - Vec2(22, 53)).norm() > 1.0)
        ++elsewhere;
  EXPECT_EQ(elsewhere, 0);
}

// A person (r 0.5 m) standing at (25, 50) for 5 scans, then gone: the laser scans of the empty
// world see the ground there again. Returns the number of empty scans until the cell is no
// longer occupied and until it is free (50 = never).
std::pair<int, int> scans_to_clear(const FusionOptions& fo) {
  sim::WorldSpec with, without;
  with.size_m = without.size_m = {100, 100};
  with.moving.push_back({0.5, {Vec2(25, 50)}, 0.0, false});
  sim::World w1(with), w0(without);
  OccupancyFusion f(fo, with.size_m);
  sim::LaserModel l1(sim::LaserParams{}, w1, sim::ObstacleHeights{}, sim::Rng(2));
  sim::LaserModel l0(sim::LaserParams{}, w0, sim::ObstacleHeights{}, sim::Rng(2));
  const Pose2 pose{10, 50, 0};
  for (int k = 0; k < 5; ++k) f.apply(process_laser(l1.render(state(w1, 10, 50, 0)), pose, {}));
  EXPECT_EQ(cell(f.snapshot(), 24.75, 50.25), GridMap::kOccupied);
  int unmarked = 50, freed = 50;
  for (int k = 1; k <= 50 && freed == 50; ++k) {
    f.apply(process_laser(l0.render(state(w0, 10, 50, 0)), pose, {}));
    const int8_t v = cell(f.snapshot(), 24.75, 50.25);
    if (v != GridMap::kOccupied && unmarked == 50) unmarked = k;
    if (v == GridMap::kFree) freed = k;
  }
  return {unmarked, freed};
}

// The reverse: 5 scans of the empty world (the ground at (25, 50) seen free, L at l_min), then the
// person steps in. Returns the number of scans until the cell is occupied (50 = never).
int scans_to_mark(const FusionOptions& fo) {
  sim::WorldSpec with, without;
  with.size_m = without.size_m = {100, 100};
  with.moving.push_back({0.5, {Vec2(25, 50)}, 0.0, false});
  sim::World w1(with), w0(without);
  OccupancyFusion f(fo, with.size_m);
  sim::LaserModel l1(sim::LaserParams{}, w1, sim::ObstacleHeights{}, sim::Rng(2));
  sim::LaserModel l0(sim::LaserParams{}, w0, sim::ObstacleHeights{}, sim::Rng(2));
  const Pose2 pose{10, 50, 0};
  for (int k = 0; k < 5; ++k) f.apply(process_laser(l0.render(state(w0, 10, 50, 0)), pose, {}));
  EXPECT_EQ(cell(f.snapshot(), 24.75, 50.25), GridMap::kFree);
  for (int k = 1; k <= 50; ++k) {
    f.apply(process_laser(l1.render(state(w1, 10, 50, 0)), pose, {}));
    if (cell(f.snapshot(), 24.75, 50.25) == GridMap::kOccupied) return k;
  }
  return 50;
}

FusionOptions plain_log_odds_sum() {
  FusionOptions fo;
  fo.laser_hit_floor = fo.l_min;
  fo.laser_miss_ceiling = fo.l_max;
  return fo;
}

TEST(Fusion, MovingObstacleThatLeavesIsCleared) {
  // Default: the first scan that sees the ground there unmarks the cell (L from at most 0.8 down
  // by 0.4); free (L <= -0.3) after 3 scans.
  const auto [unmarked, freed] = scans_to_clear(FusionOptions{});
  EXPECT_EQ(unmarked, 1);
  EXPECT_LE(freed, 3);
  // The plain clamped sum (from l_max 3.5 at -0.4 a scan) keeps a trail for 7 scans (0.7 s: 2 m
  // behind an obstacle at 3 m/s): what made the trails in moving_obstacles.
  const auto [unmarked_sum, freed_sum] = scans_to_clear(plain_log_odds_sum());
  EXPECT_EQ(unmarked_sum, 7);
  EXPECT_EQ(freed_sum, 10);
}

TEST(Fusion, MovingObstacleThatEntersAFreeCellIsMarkedByOneScan) {
  EXPECT_EQ(scans_to_mark(FusionOptions{}), 1);
  // The plain sum needs 4 scans from l_min -2 at +0.85 a scan (the obstacle's leading edge was
  // missed in moving_obstacles).
  EXPECT_EQ(scans_to_mark(plain_log_odds_sum()), 4);
}

TEST(Fusion, RejectsLaserFloorAndCeilingOutsideTheClamp) {
  FusionOptions fo;
  fo.laser_hit_floor = fo.l_min - 0.1;
  EXPECT_THROW(fo.validate(), std::invalid_argument);
  fo = FusionOptions{};
  fo.laser_miss_ceiling = fo.l_max + 0.1;
  EXPECT_THROW(fo.validate(), std::invalid_argument);
}

TEST(Scoring, PrecisionAndRecallAgainstTheTruth) {
  GridMap truth(100, 100, 0.5);
  truth.fill_disk(Vec2(30, 25), 1.0);
  truth.fill_polygon({Vec2(10, 10), Vec2(15, 10), Vec2(15, 15), Vec2(10, 15)});
  const Vec2 veh(25, 25);
  GridScore s = score_grid(truth, truth, veh);
  EXPECT_DOUBLE_EQ(s.precision, 1.0);
  EXPECT_DOUBLE_EQ(s.recall, 1.0);
  GridMap empty(100, 100, 0.5);
  s = score_grid(empty, truth, veh);
  EXPECT_TRUE(std::isnan(s.precision));
  EXPECT_EQ(s.recall, 0.0);
  GridMap phantom = truth, only(100, 100, 0.5);
  phantom.fill_disk(Vec2(20, 35), 1.0);  // an obstacle that is not there
  only.fill_disk(Vec2(20, 35), 1.0);
  int phantom_cells = 0;
  for (int8_t v : only.cells()) phantom_cells += v == GridMap::kOccupied;
  s = score_grid(phantom, truth, veh);
  EXPECT_EQ(s.perceived - s.true_positive, phantom_cells);
  EXPECT_NEAR(s.precision, 1.0 - static_cast<double>(phantom_cells) / s.perceived, 1e-12);
  EXPECT_DOUBLE_EQ(s.recall, 1.0);
  // Visible-only recall ignores the building's interior and the tree's far side: seeing only the
  // near faces is full recall.
  ScoreOptions all;
  all.visible_only = false;
  EXPECT_GT(score_grid(truth, truth, veh).truth, 0);
  EXPECT_LT(score_grid(truth, truth, veh).truth, score_grid(truth, truth, veh, all).truth);
  EXPECT_THROW(score_grid(GridMap(10, 10, 0.5), truth, veh), std::invalid_argument);
}

}  // namespace
}  // namespace vcm::perception
