// The simulated world: soils by region, smooth hills (elevation), static obstacles (circles,
// polygons) and moving obstacles on paths. World frame ENU, origin at the lower-left corner of the
// world's extent; metres, seconds.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "vcm/core/grid_map.hpp"
#include "vcm/core/types.hpp"
#include "vcm/sim/soil.hpp"

namespace vcm::sim {

/// A smooth bump: z = h (1 + cos(pi r / R)) / 2 for r < R, else 0 (C1-continuous).
struct Hill {
  double x = 0.0;
  double y = 0.0;
  double height_m = 0.0;  ///< may be negative (a hollow)
  double radius_m = 1.0;
};

struct SoilRegion {
  std::string soil;
  std::vector<Vec2> polygon;
};

struct CircleObstacle {
  Vec2 center = Vec2::Zero();
  double radius_m = 0.5;
};

struct PolygonObstacle {
  std::vector<Vec2> polygon;  ///< simple polygon, either orientation, >= 3 vertices
};

/// A circle moving along a polyline at constant speed; with loop the path closes back to its
/// first point, else it goes back and forth.
struct MovingObstacle {
  double radius_m = 1.0;
  std::vector<Vec2> path;  ///< >= 1 point
  double speed_mps = 1.0;
  bool loop = true;
};

struct WorldSpec {
  Vec2 size_m{400.0, 300.0};
  std::string default_soil = "sandy_loam";
  std::vector<SoilRegion> regions;  ///< later regions win where they overlap
  std::vector<Hill> hills;
  std::vector<CircleObstacle> circles;
  std::vector<PolygonObstacle> polygons;
  std::vector<MovingObstacle> moving;
  double ambient_c = 25.0;  ///< the air temperature [deg C], in [-40, 65]
};

/// Pitch (positive nose down) and roll (positive left side up) [rad] of a body with heading `yaw`
/// resting on a plane of gradient grad = (dz/dx, dz/dy): with s_f, s_l the slopes ahead and to the
/// left, pitch = -atan(s_f), roll = asin(s_l / sqrt(1 + s_f^2 + s_l^2)) (exact for R = Rz Ry Rx).
void attitude_from_gradient(const Vec2& grad, double yaw, double* roll, double* pitch);

/// Oriented rectangle footprint of the vehicle, centred on its reference point.
struct Footprint {
  double length_m = 6.5;
  double width_m = 3.1;
};

class World {
 public:
  /// Throws std::invalid_argument on an unknown soil, a degenerate polygon or a bad size.
  explicit World(WorldSpec spec);

  const WorldSpec& spec() const { return spec_; }

  /// Terrain elevation z(x, y) [m] and its gradient (dz/dx, dz/dy).
  double elevation(const Vec2& p) const;
  Vec2 elevation_gradient(const Vec2& p) const;
  /// Pitch (positive nose down) and roll (positive left side up) [rad] of a vehicle at `pose`
  /// resting on the terrain plane under its reference point.
  void attitude(const Pose2& pose, double* roll, double* pitch) const;
  /// Elevation under the pose's reference point and attitude() in one pass over the hills;
  /// returns z [m]. Same values as elevation() and attitude().
  double surface(const Pose2& pose, double* roll, double* pitch) const;

  /// Soil under a point.
  const Soil& soil_at(const Vec2& p) const;

  /// Centre of moving obstacle i at time t [s].
  Vec2 moving_position(size_t i, double t) const;
  /// Velocity of moving obstacle i at time t [m/s].
  Vec2 moving_velocity(size_t i, double t) const;

  /// Smallest distance [m] between the footprint at `pose` and any obstacle (static or moving
  /// at time t); 0 when they touch or overlap; +inf in an empty world.
  double clearance(const Pose2& pose, const Footprint& fp, double t) const;
  /// True when the footprint touches any obstacle at time t.
  bool in_collision(const Pose2& pose, const Footprint& fp, double t) const {
    return clearance(pose, fp, t) <= 0.0;
  }
  /// True when the point lies inside the world's extent.
  bool contains(const Vec2& p) const;

  /// Static obstacles rasterised into a grid of the world's extent (cells whose centre lies
  /// inside an obstacle are occupied). Moving obstacles are not included.
  GridMap static_obstacle_map(double resolution) const;

 private:
  WorldSpec spec_;
  std::vector<const Soil*> region_soils_;
  const Soil* default_soil_;
  std::vector<std::vector<double>> moving_cumlen_;   ///< cumulative lengths of each closed path
  std::vector<std::array<double, 4>> region_boxes_;  ///< xmin, ymin, xmax, ymax per region
};

}  // namespace vcm::sim
