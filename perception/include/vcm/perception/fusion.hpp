// Thread C: fusion of Observations into a log-odds occupancy grid over the world's extent, and
// the immutable GridMap snapshots handed to the planner and the controllers.
//
// Per frame, each grid cell receives at most one update, so that the weight of a frame does not
// depend on its point density: a cell with at least laser_min_hits obstacle points of a scan gets
// l_hit; a cell with at least stereo_min_hits obstacle points of a stereo frame, and at least
// stereo_hit_ratio times as many obstacle as ground points there, gets stereo_l_hit (less than
// the occupied threshold, so stereo alone needs two frames that agree: its mismatches rarely
// repeat); otherwise a cell with ground points, or (laser) crossed by a beam below clear_below_m
// above the ground, gets l_miss. Log-odds are clamped to [l_min, l_max].
// Moving obstacles: the laser is trusted over the history of a cell. A laser hit first raises L to
// at least laser_hit_floor (the free evidence of a cell that a moving obstacle has just entered is
// forgotten, so one scan marks it), and a laser miss first lowers L to at most laser_miss_ceiling
// (a cell that a moving obstacle has left, and that a beam now passes through low or ends on as
// ground, is unmarked by one scan). Stereo evidence stays additive (its mismatches must not
// overrule). With laser_hit_floor = l_min and laser_miss_ceiling = l_max the update is the plain
// clamped log-odds sum (a moving obstacle then needs up to 4 scans to be marked and 7 to clear).
// Snapshot: occupied (100) where L >= occupied_threshold, free (0) where L <= free_threshold,
// unknown (-1) in between and where never observed; its distance field is computed with
// unknown cells counted as free (unobserved ground is not an obstacle to the planner).
//
// Frames: world ENU; GridMap conventions of vcm/core/grid_map.hpp. Throws std::invalid_argument
// on bad options or a bad extent.
#pragma once

#include <cstdint>
#include <vector>

#include "vcm/core/grid_map.hpp"
#include "vcm/perception/stages.hpp"

namespace vcm::perception {

struct FusionOptions {
  double resolution_m = 0.5;
  double l_hit = 0.85;   ///< log-odds of one frame's obstacle evidence (p = 0.7)
  double l_miss = -0.4;  ///< one frame's free evidence (p = 0.4)
  double l_min = -2.0;
  double l_max = 3.5;
  double stereo_l_hit = 0.5;
  double stereo_hit_ratio = 1.0;
  double occupied_threshold = 0.8;  ///< one laser hit on an unobserved cell marks it
  double free_threshold = -0.3;
  int laser_min_hits = 1;        ///< obstacle points of a laser scan in a cell to count as a hit
  int stereo_min_hits = 2;       ///< obstacle points of a stereo frame in a cell
  double clear_below_m = 1.0;    ///< a laser beam clears the cells where it runs this low or lower
  double laser_hit_floor = 0.0;  ///< a laser hit raises L to at least this first, in [l_min, l_max]
  double laser_miss_ceiling = 0.8;  ///< a laser miss lowers L to at most this first, [l_min, l_max]
  bool distance_field = true;       ///< compute the snapshot's distance field
  void validate() const;
};

class OccupancyFusion {
 public:
  /// Grid of the extent [origin, origin + size] at options.resolution_m.
  OccupancyFusion(const FusionOptions& o, const Vec2& size_m, const Vec2& origin = Vec2::Zero());
  /// Applies one frame. Points outside the grid are ignored.
  void apply(const Observation& obs);
  /// The current grid as a GridMap (with its distance field when options.distance_field;
  /// `previous`'s field is reused when its occupied cells are the same).
  GridMap snapshot(const GridMap* previous = nullptr) const;
  /// Log-odds of a cell (0 = never observed). Throws std::out_of_range outside the grid.
  float log_odds(int col, int row) const;
  int width() const { return width_; }
  int height() const { return height_; }
  const FusionOptions& options() const { return o_; }

 private:
  FusionOptions o_;
  int width_ = 0, height_ = 0;
  Vec2 origin_;
  std::vector<float> l_;
  std::vector<uint8_t> seen_;
  // Per-frame scratch: stamp per cell, hits and free flags.
  std::vector<uint32_t> stamp_;
  std::vector<uint16_t> hits_;
  std::vector<uint16_t> ground_;
  std::vector<uint8_t> free_;
  std::vector<int> touched_;
  uint32_t frame_ = 0;
};

}  // namespace vcm::perception
