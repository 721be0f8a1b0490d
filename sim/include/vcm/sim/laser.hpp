// The simulated multi-beam laser scanner, and the column ray caster that it shares with the stereo
// camera (vcm/sim/stereo_camera.hpp).
//
// Scene: the World's terrain (hills) and its obstacles extruded to a height (WorldSpec gives only
// footprints; ObstacleHeights gives the heights the range sensors see): circles are vertical
// cylinders, polygons vertical prisms, moving obstacles cylinders placed at the sensor's sample
// time. An obstacle stands on the terrain under the point where a ray meets its side.
//
// Mount: the sensors sit on a stabilised (roll and pitch compensated) level mount. Simplification:
// the sensor's optical centre is placed at the reference point's ground position plus the level
// offsets (mount_x, mount_y along the heading and to the left, mount_z up), i.e. the mast is kept
// vertical too. A column is the vertical half-plane through the optical centre at one azimuth.
//
// Frames: world ENU; the sensor's stabilised frame has x along the heading projected on the
// horizontal plane, y left, z up (REP-103). Units SI; angles in rad except keys ending in _deg.
// Deterministic for a seed: every return draws the same number of random numbers whether or not it
// drops out. Throws std::invalid_argument on bad parameters (validate() names the field).
#pragma once

#include <cstdint>
#include <deque>
#include <vector>

#include "vcm/core/sensor_messages.hpp"
#include "vcm/sim/plant.hpp"
#include "vcm/sim/random.hpp"
#include "vcm/sim/sensors.hpp"
#include "vcm/sim/world.hpp"

namespace vcm::sim {

/// Heights [m] of the world's obstacles as the laser and the cameras see them.
struct ObstacleHeights {
  double circle_m = 4.0;   ///< static circles (trees, rocks)
  double polygon_m = 3.0;  ///< static polygons (buildings, walls)
  double moving_m = 1.8;   ///< moving circles (people, vehicles)
  void validate() const;
};

/// What a ray hit first.
enum class HitKind : uint8_t { kNone = 0, kTerrain = 1, kCircle = 2, kPolygon = 3, kMoving = 4 };

/// The first surface along one ray of a column.
struct ColumnHit {
  HitKind kind = HitKind::kNone;
  int index = -1;              ///< obstacle index in its WorldSpec list (-1 for terrain or none)
  double s = 0.0;              ///< horizontal distance from the optical centre [m]
  double z = 0.0;              ///< world height of the hit point [m]
  double surface = 0.0;        ///< obstacles: arc length along the side, for texturing [m]
  double cos_incidence = 1.0;  ///< |cos| between the ray and the surface normal
};

/// Casts the rays of vertical columns against the scene. Not thread-safe (prepare() changes it).
class SceneCaster {
 public:
  /// The world must outlive the caster. max_range_m: horizontal cut-off [m], > 0.
  SceneCaster(const World& world, const ObstacleHeights& heights, double max_range_m);
  /// Selects the obstacles within max range of `origin` and places the moving ones at time t.
  void prepare(const Vec2& origin, double t);
  /// Casts n rays from `origin` (x, y, z world) along the horizontal unit direction `dir`, ray j
  /// rising by slopes[j] metres per horizontal metre (tan of its elevation); slopes must be
  /// ascending. out[j] receives the first hit within the horizontal max range.
  void cast_column(const Eigen::Vector3d& origin, const Vec2& dir, const double* slopes, int n,
                   ColumnHit* out) const;

 private:
  struct Candidate {
    HitKind kind;
    int index;
    Vec2 center;  // circles
    double radius;
    double height;
  };
  const World& world_;
  ObstacleHeights heights_;
  double max_range_;
  std::vector<Candidate> near_;
  std::vector<int> near_polygons_;
  std::vector<std::vector<double>> polygon_cumlen_;  ///< arc length at each vertex
};

struct LaserParams {
  double rate_hz = 10.0;
  int beams = 32;                    ///< rows, elevations evenly spaced from min to max
  double elevation_min_deg = -25.0;  ///< lowest beam
  double elevation_max_deg = 10.0;   ///< highest beam
  int columns = 1024;                ///< azimuth steps over 360 degrees
  double max_range_m = 60.0;
  double min_range_m = 0.5;
  double range_sigma_m = 0.02;  ///< 1-sigma Gaussian range noise
  double dropout_prob = 0.02;   ///< probability that a return is lost
  double latency_s = 0.0;       ///< delivery delay after the time of validity
  double mount_x_m = 0.0;       ///< optical centre in the vehicle's level frame [m]
  double mount_y_m = 0.0;
  double mount_z_m = 2.5;
  void validate() const;
};

class LaserModel {
 public:
  /// The world must outlive the model.
  LaserModel(const LaserParams& p, const World& world, const ObstacleHeights& heights, Rng rng);
  /// Called every physics step; renders and queues a scan when one is due.
  void update(const PlantState& s);
  /// Moves the scans available at time t into out (appends).
  void drain(double t, std::vector<LaserScan>* out);
  /// Renders one scan of the truth state s now (draws from the model's random stream, advances
  /// its sequence number, queues nothing).
  LaserScan render(const PlantState& s);
  const LaserParams& params() const { return p_; }

 private:
  LaserParams p_;
  SceneCaster caster_;
  Rng rng_;
  uint64_t seq_ = 0;
  std::vector<double> slopes_;  ///< tan(elevation) per beam, ascending
  std::vector<double> elevations_;
  std::deque<LaserScan> queue_;
  SampleClock clock_;
};

}  // namespace vcm::sim
