// The simulated world: hills, soils by region, static and moving obstacles, clearance.
#include "vcm/sim/world.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "vcm/core/units.hpp"

namespace vcm::sim {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

bool finite(const Vec2& p) {
  return std::isfinite(p.x()) && std::isfinite(p.y());
}

double cross(const Vec2& a, const Vec2& b) {
  return a.x() * b.y() - a.y() * b.x();
}

double signed_area(const std::vector<Vec2>& poly) {
  double a = 0.0;
  for (size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) a += cross(poly[j], poly[i]);
  return 0.5 * a;
}

void check_polygon(const std::vector<Vec2>& poly, const std::string& what) {
  if (poly.size() < 3) {
    throw std::invalid_argument(what + ": a polygon needs at least 3 vertices, got " +
                                std::to_string(poly.size()));
  }
  for (const Vec2& p : poly) {
    if (!finite(p)) throw std::invalid_argument(what + ": polygon vertex is not finite");
  }
  if (!(std::fabs(signed_area(poly)) > 1e-12)) {
    throw std::invalid_argument(what + ": degenerate polygon (zero area)");
  }
}

/// Even-odd point-in-polygon test (the same rule as GridMap::fill_polygon).
bool point_in_polygon(const Vec2& q, const std::vector<Vec2>& poly) {
  bool inside = false;
  const size_t n = poly.size();
  for (size_t i = 0, j = n - 1; i < n; j = i++) {
    const Vec2& a = poly[i];
    const Vec2& b = poly[j];
    if ((a.y() > q.y()) != (b.y() > q.y()) &&
        q.x() < (b.x() - a.x()) * (q.y() - a.y()) / (b.y() - a.y()) + a.x()) {
      inside = !inside;
    }
  }
  return inside;
}

double point_segment_distance(const Vec2& p, const Vec2& a, const Vec2& b) {
  const Vec2 ab = b - a;
  const double len2 = ab.squaredNorm();
  double t = len2 > 0.0 ? (p - a).dot(ab) / len2 : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  return (p - (a + t * ab)).norm();
}

/// True when closed segments [a, b] and [c, d] share a point.
bool segments_intersect(const Vec2& a, const Vec2& b, const Vec2& c, const Vec2& d) {
  const double d1 = cross(b - a, c - a);
  const double d2 = cross(b - a, d - a);
  const double d3 = cross(d - c, a - c);
  const double d4 = cross(d - c, b - c);
  if (((d1 > 0 && d2 < 0) || (d1 < 0 && d2 > 0)) && ((d3 > 0 && d4 < 0) || (d3 < 0 && d4 > 0))) {
    return true;
  }
  // Collinear or touching cases are caught by the point-segment distances being 0.
  return false;
}

double segment_segment_distance(const Vec2& a, const Vec2& b, const Vec2& c, const Vec2& d) {
  if (segments_intersect(a, b, c, d)) return 0.0;
  return std::min(std::min(point_segment_distance(a, c, d), point_segment_distance(b, c, d)),
                  std::min(point_segment_distance(c, a, b), point_segment_distance(d, a, b)));
}

/// The footprint as an oriented rectangle.
struct Rect {
  Vec2 c;
  Vec2 u;    // body x (unit)
  Vec2 v;    // body y (unit)
  double a;  // half length
  double b;  // half width

  Vec2 corner(int k) const {
    static constexpr double sx[4] = {1, -1, -1, 1};
    static constexpr double sy[4] = {1, 1, -1, -1};
    return c + sx[k] * a * u + sy[k] * b * v;
  }
  /// Distance from a point to the solid rectangle (0 inside).
  double distance(const Vec2& p) const {
    const Vec2 d = p - c;
    const double dx = std::max(std::fabs(d.dot(u)) - a, 0.0);
    const double dy = std::max(std::fabs(d.dot(v)) - b, 0.0);
    return std::hypot(dx, dy);
  }
};

Rect make_rect(const Pose2& pose, const Footprint& fp) {
  const double c = std::cos(pose.yaw), s = std::sin(pose.yaw);
  return Rect{Vec2(pose.x, pose.y), Vec2(c, s), Vec2(-s, c), 0.5 * fp.length_m, 0.5 * fp.width_m};
}

double rect_polygon_distance(const Rect& r, const std::vector<Vec2>& poly) {
  // Containment either way means overlap.
  for (int k = 0; k < 4; ++k) {
    if (point_in_polygon(r.corner(k), poly)) return 0.0;
  }
  for (const Vec2& p : poly) {
    if (r.distance(p) <= 0.0) return 0.0;
  }
  double best = kInf;
  const size_t n = poly.size();
  for (int k = 0; k < 4; ++k) {
    const Vec2 a = r.corner(k), b = r.corner((k + 1) % 4);
    for (size_t i = 0, j = n - 1; i < n; j = i++) {
      best = std::min(best, segment_segment_distance(a, b, poly[j], poly[i]));
      if (best <= 0.0) return 0.0;
    }
  }
  return best;
}

}  // namespace

World::World(WorldSpec spec) : spec_(std::move(spec)) {
  if (!(std::isfinite(spec_.size_m.x()) && std::isfinite(spec_.size_m.y()) &&
        spec_.size_m.x() > 0.0 && spec_.size_m.y() > 0.0)) {
    std::ostringstream os;
    os << "WorldSpec.size_m = [" << spec_.size_m.x() << ", " << spec_.size_m.y()
       << "]: both must be finite and > 0";
    throw std::invalid_argument(os.str());
  }
  default_soil_ = &soil_by_name(spec_.default_soil);
  for (size_t i = 0; i < spec_.regions.size(); ++i) {
    const SoilRegion& r = spec_.regions[i];
    const std::string what = "WorldSpec.regions[" + std::to_string(i) + "]";
    region_soils_.push_back(&soil_by_name(r.soil));
    check_polygon(r.polygon, what);
    std::array<double, 4> box{kInf, kInf, -kInf, -kInf};
    for (const Vec2& p : r.polygon) {
      box[0] = std::min(box[0], p.x());
      box[1] = std::min(box[1], p.y());
      box[2] = std::max(box[2], p.x());
      box[3] = std::max(box[3], p.y());
    }
    region_boxes_.push_back(box);
  }
  for (size_t i = 0; i < spec_.hills.size(); ++i) {
    const Hill& h = spec_.hills[i];
    if (!(std::isfinite(h.x) && std::isfinite(h.y) && std::isfinite(h.height_m) &&
          std::isfinite(h.radius_m) && h.radius_m > 0.0)) {
      throw std::invalid_argument("WorldSpec.hills[" + std::to_string(i) +
                                  "]: x, y, height_m must be finite and radius_m > 0");
    }
  }
  for (size_t i = 0; i < spec_.circles.size(); ++i) {
    const CircleObstacle& c = spec_.circles[i];
    if (!(finite(c.center) && std::isfinite(c.radius_m) && c.radius_m > 0.0)) {
      throw std::invalid_argument("WorldSpec.circles[" + std::to_string(i) +
                                  "]: centre must be finite and radius_m > 0");
    }
  }
  for (size_t i = 0; i < spec_.polygons.size(); ++i) {
    check_polygon(spec_.polygons[i].polygon, "WorldSpec.polygons[" + std::to_string(i) + "]");
  }
  for (size_t i = 0; i < spec_.moving.size(); ++i) {
    const MovingObstacle& m = spec_.moving[i];
    const std::string what = "WorldSpec.moving[" + std::to_string(i) + "]";
    if (m.path.empty()) throw std::invalid_argument(what + ": path needs at least 1 point");
    if (!(std::isfinite(m.radius_m) && m.radius_m > 0.0)) {
      throw std::invalid_argument(what + ": radius_m must be finite and > 0");
    }
    if (!(std::isfinite(m.speed_mps) && m.speed_mps >= 0.0)) {
      throw std::invalid_argument(what + ": speed_mps must be finite and >= 0");
    }
    std::vector<double> cum(1, 0.0);
    for (size_t k = 0; k < m.path.size(); ++k) {
      if (!finite(m.path[k])) throw std::invalid_argument(what + ": path point is not finite");
      if (k > 0) cum.push_back(cum.back() + (m.path[k] - m.path[k - 1]).norm());
    }
    if (m.loop && m.path.size() > 1)
      cum.push_back(cum.back() + (m.path.front() - m.path.back()).norm());
    moving_cumlen_.push_back(std::move(cum));
  }
}

double World::elevation(const Vec2& p) const {
  double z = 0.0;
  for (const Hill& h : spec_.hills) {
    const double dx = p.x() - h.x, dy = p.y() - h.y;
    const double r2 = dx * dx + dy * dy;
    if (r2 >= h.radius_m * h.radius_m) continue;
    z += 0.5 * h.height_m * (1.0 + std::cos(kPi * std::sqrt(r2) / h.radius_m));
  }
  return z;
}

Vec2 World::elevation_gradient(const Vec2& p) const {
  Vec2 g = Vec2::Zero();
  for (const Hill& h : spec_.hills) {
    const double dx = p.x() - h.x, dy = p.y() - h.y;
    const double r2 = dx * dx + dy * dy;
    if (r2 >= h.radius_m * h.radius_m || r2 <= 0.0) continue;
    const double r = std::sqrt(r2);
    // dz/dr = -(h pi / 2R) sin(pi r / R); grad z = dz/dr * (p - c)/r.
    const double dzdr = -0.5 * h.height_m * kPi / h.radius_m * std::sin(kPi * r / h.radius_m);
    g.x() += dzdr * dx / r;
    g.y() += dzdr * dy / r;
  }
  return g;
}

void World::attitude(const Pose2& pose, double* roll, double* pitch) const {
  attitude_from_gradient(elevation_gradient(Vec2(pose.x, pose.y)), pose.yaw, roll, pitch);
}

void attitude_from_gradient(const Vec2& g, double yaw, double* roll, double* pitch) {
  const double c = std::cos(yaw), s = std::sin(yaw);
  const double s_fwd = g.x() * c + g.y() * s;    // dz per metre along the heading
  const double s_left = -g.x() * s + g.y() * c;  // dz per metre to the left
  // Body z = terrain normal; with R = Rz(yaw) Ry(pitch) Rx(roll) this gives exactly:
  if (pitch) *pitch = -std::atan(s_fwd);  // uphill ahead -> nose up -> negative
  if (roll) *roll = std::asin(s_left / std::sqrt(1.0 + s_fwd * s_fwd + s_left * s_left));
}

double World::surface(const Pose2& pose, double* roll, double* pitch) const {
  double z = 0.0;
  Vec2 g = Vec2::Zero();
  for (const Hill& h : spec_.hills) {
    const double dx = pose.x - h.x, dy = pose.y - h.y;
    const double r2 = dx * dx + dy * dy;
    if (r2 >= h.radius_m * h.radius_m) continue;
    const double r = std::sqrt(r2);
    const double arg = kPi * r / h.radius_m;
    z += 0.5 * h.height_m * (1.0 + std::cos(arg));
    if (r > 0.0) {
      const double dzdr = -0.5 * h.height_m * kPi / h.radius_m * std::sin(arg);
      g.x() += dzdr * dx / r;
      g.y() += dzdr * dy / r;
    }
  }
  attitude_from_gradient(g, pose.yaw, roll, pitch);
  return z;
}

const Soil& World::soil_at(const Vec2& p) const {
  for (size_t i = spec_.regions.size(); i-- > 0;) {
    const std::array<double, 4>& b = region_boxes_[i];
    if (p.x() < b[0] || p.y() < b[1] || p.x() > b[2] || p.y() > b[3]) continue;
    if (point_in_polygon(p, spec_.regions[i].polygon)) return *region_soils_[i];
  }
  return *default_soil_;
}

namespace {

/// Position and unit direction at arc length d along an open polyline with cumulative lengths.
void along(const std::vector<Vec2>& path, const std::vector<double>& cum, double d, Vec2* pos,
           Vec2* dir) {
  const size_t nseg = cum.size() - 1;
  // First segment whose end lies beyond d (a zero-length segment is skipped).
  size_t k = static_cast<size_t>(std::upper_bound(cum.begin() + 1, cum.end(), d) - cum.begin());
  k = std::min(k, nseg) - 1;  // segment index in [0, nseg)
  const Vec2& a = path[k];
  const Vec2& b = path[(k + 1) % path.size()];
  const double len = cum[k + 1] - cum[k];
  const double t = len > 0.0 ? std::clamp((d - cum[k]) / len, 0.0, 1.0) : 0.0;
  *pos = a + t * (b - a);
  *dir = len > 0.0 ? Vec2((b - a) / len) : Vec2(Vec2::Zero());
}

}  // namespace

Vec2 World::moving_position(size_t i, double t) const {
  if (i >= spec_.moving.size()) {
    throw std::out_of_range("moving obstacle " + std::to_string(i) + " of " +
                            std::to_string(spec_.moving.size()));
  }
  const MovingObstacle& m = spec_.moving[i];
  const std::vector<double>& cum = moving_cumlen_[i];
  const double total = cum.back();
  if (m.path.size() == 1 || !(total > 0.0)) return m.path.front();
  const double period = m.loop ? total : 2.0 * total;
  double d = std::fmod(m.speed_mps * t, period);
  if (d < 0.0) d += period;
  if (!m.loop && d > total) d = period - d;
  Vec2 pos, dir;
  along(m.path, cum, d, &pos, &dir);
  return pos;
}

Vec2 World::moving_velocity(size_t i, double t) const {
  if (i >= spec_.moving.size()) {
    throw std::out_of_range("moving obstacle " + std::to_string(i) + " of " +
                            std::to_string(spec_.moving.size()));
  }
  const MovingObstacle& m = spec_.moving[i];
  const std::vector<double>& cum = moving_cumlen_[i];
  const double total = cum.back();
  if (m.path.size() == 1 || !(total > 0.0)) return Vec2::Zero();
  const double period = m.loop ? total : 2.0 * total;
  double d = std::fmod(m.speed_mps * t, period);
  if (d < 0.0) d += period;
  double sign = 1.0;
  if (!m.loop && d > total) {
    d = period - d;
    sign = -1.0;
  }
  Vec2 pos, dir;
  // On the way back a vertex belongs to the segment before it: look just behind.
  along(m.path, cum, sign > 0.0 ? d : std::max(d - 1e-12 * total, 0.0), &pos, &dir);
  return sign * m.speed_mps * dir;
}

double World::clearance(const Pose2& pose, const Footprint& fp, double t) const {
  const Rect r = make_rect(pose, fp);
  double best = kInf;
  for (const CircleObstacle& c : spec_.circles) {
    best = std::min(best, r.distance(c.center) - c.radius_m);
  }
  for (size_t i = 0; i < spec_.moving.size(); ++i) {
    best = std::min(best, r.distance(moving_position(i, t)) - spec_.moving[i].radius_m);
  }
  const double reach = std::hypot(r.a, r.b);
  for (const PolygonObstacle& p : spec_.polygons) {
    if (best <= 0.0) break;
    // Cheap lower bound first: distance from the rectangle's circumcircle to the polygon's box.
    double xmin = kInf, ymin = kInf, xmax = -kInf, ymax = -kInf;
    for (const Vec2& q : p.polygon) {
      xmin = std::min(xmin, q.x());
      ymin = std::min(ymin, q.y());
      xmax = std::max(xmax, q.x());
      ymax = std::max(ymax, q.y());
    }
    const double bx = std::max({xmin - r.c.x(), 0.0, r.c.x() - xmax});
    const double by = std::max({ymin - r.c.y(), 0.0, r.c.y() - ymax});
    if (std::hypot(bx, by) - reach >= best) continue;
    best = std::min(best, rect_polygon_distance(r, p.polygon));
  }
  return std::max(best, 0.0);
}

bool World::contains(const Vec2& p) const {
  return p.x() >= 0.0 && p.y() >= 0.0 && p.x() <= spec_.size_m.x() && p.y() <= spec_.size_m.y();
}

GridMap World::static_obstacle_map(double resolution) const {
  if (!(std::isfinite(resolution) && resolution > 0.0)) {
    throw std::invalid_argument("static_obstacle_map: resolution must be finite and > 0, got " +
                                std::to_string(resolution));
  }
  const int w = static_cast<int>(std::ceil(spec_.size_m.x() / resolution - 1e-9));
  const int h = static_cast<int>(std::ceil(spec_.size_m.y() / resolution - 1e-9));
  GridMap map(std::max(w, 1), std::max(h, 1), resolution, Vec2::Zero(), GridMap::kFree);
  for (const CircleObstacle& c : spec_.circles) map.fill_disk(c.center, c.radius_m);
  for (const PolygonObstacle& p : spec_.polygons) map.fill_polygon(p.polygon);
  return map;
}

}  // namespace vcm::sim
