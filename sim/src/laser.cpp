// Column ray casting against the terrain and the extruded obstacles; the multi-beam laser.
#include "vcm/sim/laser.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "vcm/core/units.hpp"
#include "vcm/core/validate.hpp"

namespace vcm::sim {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// The messages are "Type.field must be ...", not check::Fields' "Type.field: ...".
using check::require;

struct Crossing {
  double s;
  HitKind kind;
  int index;
  double height;
  double base;  // terrain height at the crossing
  double surface;
  double cos_inc;
};

}  // namespace

void ObstacleHeights::validate() const {
  require(check::positive(circle_m), "ObstacleHeights.circle_m must be finite and > 0");
  require(check::positive(polygon_m), "ObstacleHeights.polygon_m must be finite and > 0");
  require(check::positive(moving_m), "ObstacleHeights.moving_m must be finite and > 0");
}

SceneCaster::SceneCaster(const World& world, const ObstacleHeights& heights, double max_range_m)
    : world_(world), heights_(heights), max_range_(max_range_m) {
  heights.validate();
  require(check::positive(max_range_m), "SceneCaster: max_range_m must be finite and > 0");
  for (const PolygonObstacle& p : world.spec().polygons) {
    std::vector<double> cum(1, 0.0);
    for (size_t i = 0; i < p.polygon.size(); ++i) {
      const Vec2& a = p.polygon[i];
      const Vec2& b = p.polygon[(i + 1) % p.polygon.size()];
      cum.push_back(cum.back() + (b - a).norm());
    }
    polygon_cumlen_.push_back(std::move(cum));
  }
}

void SceneCaster::prepare(const Vec2& origin, double t) {
  near_.clear();
  near_polygons_.clear();
  const WorldSpec& w = world_.spec();
  for (size_t i = 0; i < w.circles.size(); ++i) {
    const CircleObstacle& c = w.circles[i];
    if ((c.center - origin).norm() - c.radius_m > max_range_) continue;
    near_.push_back(
        {HitKind::kCircle, static_cast<int>(i), c.center, c.radius_m, heights_.circle_m});
  }
  for (size_t i = 0; i < w.moving.size(); ++i) {
    const Vec2 c = world_.moving_position(i, t);
    const double r = w.moving[i].radius_m;
    if ((c - origin).norm() - r > max_range_) continue;
    near_.push_back({HitKind::kMoving, static_cast<int>(i), c, r, heights_.moving_m});
  }
  for (size_t i = 0; i < w.polygons.size(); ++i) {
    double dmin = kInf;
    for (const Vec2& v : w.polygons[i].polygon) dmin = std::min(dmin, (v - origin).norm());
    // A vertex farther than max range plus the polygon's perimeter cannot have an edge in range.
    if (dmin - polygon_cumlen_[i].back() > max_range_) continue;
    near_polygons_.push_back(static_cast<int>(i));
  }
}

void SceneCaster::cast_column(const Eigen::Vector3d& origin, const Vec2& dir, const double* slopes,
                              int n, ColumnHit* out) const {
  const Vec2 o(origin.x(), origin.y());
  const double z0 = origin.z();
  // Obstacle sides crossed by the column's horizontal ray, nearest first.
  Crossing buf[32];
  int nc = 0;
  auto add = [&](const Crossing& c) {
    if (nc < 32) {
      buf[nc++] = c;
    } else {  // keep the 32 nearest
      int far = 0;
      for (int k = 1; k < nc; ++k)
        if (buf[k].s > buf[far].s) far = k;
      if (c.s < buf[far].s) buf[far] = c;
    }
  };
  for (const Candidate& c : near_) {
    const Vec2 oc = c.center - o;
    const double b = oc.dot(dir);
    const double q = oc.squaredNorm() - c.radius * c.radius;
    const double disc = b * b - q;
    if (disc < 0.0 || q <= 0.0) continue;  // missed, or the sensor is inside
    const double s = b - std::sqrt(disc);
    if (s <= 0.0 || s > max_range_) continue;
    const Vec2 p = o + s * dir;
    const Vec2 nrm = (p - c.center) / c.radius;
    const double ang = std::atan2(nrm.y(), nrm.x());
    add({s, c.kind, c.index, c.height, world_.elevation(p), ang * c.radius,
         std::fabs(nrm.dot(dir))});
  }
  const WorldSpec& w = world_.spec();
  for (int pi : near_polygons_) {
    const std::vector<Vec2>& poly = w.polygons[static_cast<size_t>(pi)].polygon;
    double best = kInf, surf = 0.0, cinc = 1.0;
    for (size_t i = 0; i < poly.size(); ++i) {
      const Vec2& a = poly[i];
      const Vec2 e = poly[(i + 1) % poly.size()] - a;
      const double den = dir.x() * e.y() - dir.y() * e.x();
      if (std::fabs(den) < 1e-12) continue;
      const Vec2 ao = a - o;
      const double s = (ao.x() * e.y() - ao.y() * e.x()) / den;
      const double u = (ao.x() * dir.y() - ao.y() * dir.x()) / den;
      if (s > 0.0 && s < best && u >= 0.0 && u <= 1.0) {
        best = s;
        const double len = e.norm();
        surf = polygon_cumlen_[static_cast<size_t>(pi)][i] + u * len;
        cinc = std::fabs(den) / len;
      }
    }
    if (best <= max_range_) {
      const Vec2 p = o + best * dir;
      add({best, HitKind::kPolygon, pi, heights_.polygon_m, world_.elevation(p), surf, cinc});
    }
  }
  std::sort(buf, buf + nc, [](const Crossing& a, const Crossing& b) { return a.s < b.s; });

  // Terrain: the first crossing of each ray. A steeper (lower) ray lies below a shallower one at
  // every s > 0, so it meets the terrain no later: with the rays ascending, the crossing moves
  // outwards monotonically along one height profile of the column.
  const bool flat = w.hills.empty();
  double s_prev = 0.0, t_prev = world_.elevation(o);
  double s_cur = s_prev, t_cur = t_prev;
  auto step = [&]() {
    s_prev = s_cur;
    t_prev = t_cur;
    s_cur = s_cur + 0.05 + 0.01 * s_cur;
    t_cur = world_.elevation(o + s_cur * dir);
  };
  if (!flat) step();
  for (int j = 0; j < n; ++j) {
    const double m = slopes[j];
    double s_hit = kInf, z_hit = 0.0;
    if (flat) {
      if (m < 0.0) {
        s_hit = z0 / -m;
        z_hit = 0.0;
      }
    } else {
      // Advance until the ray is at or below the terrain at s_cur.
      while (s_prev < max_range_ && z0 + m * s_cur > t_cur) step();
      if (s_prev < max_range_) {
        const double f0 = z0 + m * s_prev - t_prev;
        const double f1 = z0 + m * s_cur - t_cur;
        const double a = f0 > 0.0 && f0 - f1 > 0.0 ? f0 / (f0 - f1) : 0.0;
        s_hit = s_prev + a * (s_cur - s_prev);
        z_hit = z0 + m * s_hit;
      }
    }
    ColumnHit h;
    for (int k = 0; k < nc; ++k) {
      const Crossing& c = buf[k];
      if (c.s >= s_hit) break;
      const double z = z0 + m * c.s;
      if (z <= c.base + c.height && z >= c.base) {
        h.kind = c.kind;
        h.index = c.index;
        h.s = c.s;
        h.z = z;
        h.surface = c.surface;
        // Vertical side: the 3D incidence includes the ray's elevation.
        h.cos_incidence = c.cos_inc / std::sqrt(1.0 + m * m);
        break;
      }
    }
    if (h.kind == HitKind::kNone && s_hit <= max_range_) {
      h.kind = HitKind::kTerrain;
      h.s = s_hit;
      h.z = z_hit;
      h.cos_incidence = std::fabs(m) / std::sqrt(1.0 + m * m);  // flat-ground approximation
    }
    out[j] = h;
  }
}

void LaserParams::validate() const {
  require(check::positive(rate_hz) && rate_hz <= 100.0, "LaserParams.rate_hz must be in (0, 100]");
  require(beams >= 1 && beams <= 256, "LaserParams.beams must be in [1, 256]");
  require(check::finite(elevation_min_deg) && check::finite(elevation_max_deg) &&
              elevation_min_deg > -89.0 && elevation_max_deg < 89.0 &&
              (elevation_min_deg < elevation_max_deg ||
               (beams == 1 && elevation_min_deg == elevation_max_deg)),
          "LaserParams.elevation_min_deg < elevation_max_deg, both in (-89, 89)");
  require(columns >= 1 && columns <= 8192, "LaserParams.columns must be in [1, 8192]");
  require(check::positive(max_range_m), "LaserParams.max_range_m must be finite and > 0");
  require(check::nonnegative(min_range_m) && min_range_m < max_range_m,
          "LaserParams.min_range_m must be in [0, max_range_m)");
  require(check::nonnegative(range_sigma_m), "LaserParams.range_sigma_m must be finite and >= 0");
  require(check::nonnegative(dropout_prob) && dropout_prob < 1.0,
          "LaserParams.dropout_prob must be in [0, 1)");
  require(check::nonnegative(latency_s), "LaserParams.latency_s must be >= 0");
  require(check::finite(mount_x_m) && check::finite(mount_y_m) && check::positive(mount_z_m),
          "LaserParams.mount_x_m, mount_y_m finite and mount_z_m > 0");
}

LaserModel::LaserModel(const LaserParams& p, const World& world, const ObstacleHeights& heights,
                       Rng rng)
    : p_((p.validate(), p)), caster_(world, heights, p.max_range_m), rng_(rng), clock_(p.rate_hz) {
  for (int j = 0; j < p_.beams; ++j) {
    const double f = p_.beams > 1 ? static_cast<double>(j) / (p_.beams - 1) : 0.0;
    const double el =
        (p_.elevation_min_deg + f * (p_.elevation_max_deg - p_.elevation_min_deg)) * kPi / 180.0;
    elevations_.push_back(el);
    slopes_.push_back(std::tan(el));
  }
}

LaserScan LaserModel::render(const PlantState& s) {
  LaserScan scan;
  scan.t = s.t;
  scan.seq = seq_++;
  scan.max_range_m = static_cast<float>(p_.max_range_m);
  scan.mount_x_m = p_.mount_x_m;
  scan.mount_y_m = p_.mount_y_m;
  scan.mount_z_m = p_.mount_z_m;
  const double cy = std::cos(s.pose.yaw), sy = std::sin(s.pose.yaw);
  const Vec2 o2(s.pose.x + cy * p_.mount_x_m - sy * p_.mount_y_m,
                s.pose.y + sy * p_.mount_x_m + cy * p_.mount_y_m);
  const Eigen::Vector3d o(o2.x(), o2.y(), s.z + p_.mount_z_m);
  caster_.prepare(o2, s.t);
  std::vector<ColumnHit> hits(static_cast<size_t>(p_.beams));
  scan.returns.reserve(static_cast<size_t>(p_.beams) * static_cast<size_t>(p_.columns));
  for (int c = 0; c < p_.columns; ++c) {
    const double az = 2.0 * kPi * c / p_.columns;  // in the sensor frame
    const Vec2 dir(std::cos(s.pose.yaw + az), std::sin(s.pose.yaw + az));
    caster_.cast_column(o, dir, slopes_.data(), p_.beams, hits.data());
    for (int j = 0; j < p_.beams; ++j) {
      const double noise = rng_.normal() * p_.range_sigma_m;
      const bool drop = rng_.uniform() < p_.dropout_prob;
      LaserReturn r;
      r.azimuth = static_cast<float>(az > kPi ? az - 2.0 * kPi : az);
      r.elevation = static_cast<float>(elevations_[static_cast<size_t>(j)]);
      const ColumnHit& h = hits[static_cast<size_t>(j)];
      double range = h.kind == HitKind::kNone ? 0.0 : h.s / std::cos(elevations_[j]) + noise;
      if (drop || range < p_.min_range_m || range > p_.max_range_m) range = 0.0;
      r.range_m = static_cast<float>(range);
      scan.returns.push_back(r);
    }
  }
  return scan;
}

void LaserModel::update(const PlantState& s) {
  if (!clock_.due(s.t)) return;
  queue_.push_back(render(s));
}

void LaserModel::drain(double t, std::vector<LaserScan>* out) {
  while (!queue_.empty() && queue_.front().t + p_.latency_s <= t + SampleClock::kTolerance) {
    out->push_back(std::move(queue_.front()));
    queue_.pop_front();
  }
}

}  // namespace vcm::sim
