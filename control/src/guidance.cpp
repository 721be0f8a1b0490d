#include "vcm/control/guidance.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "vcm/core/units.hpp"

namespace vcm::control {
namespace {

void require(bool ok, const char* field, const std::string& what) {
  if (!ok) throw std::invalid_argument(std::string("GuidanceOptions.") + field + ": " + what);
}

// Projection of p on segment [a, b]: parameter in [0, 1].
double project(const Vec2& a, const Vec2& b, const Vec2& p) {
  const Vec2 d = b - a;
  const double l2 = d.squaredNorm();
  if (l2 <= 0.0) return 0.0;
  return std::clamp((p - a).dot(d) / l2, 0.0, 1.0);
}

double cross2(const Vec2& a, const Vec2& b) {
  return a.x() * b.y() - a.y() * b.x();
}

}  // namespace

void GuidanceOptions::validate() const {
  auto pos = [](double v) { return std::isfinite(v) && v > 0.0; };
  require(std::isfinite(cruise_speed_mps) && cruise_speed_mps >= 0.0, "cruise_speed_mps",
          "must be finite and >= 0");
  require(pos(lookahead_min_m), "lookahead_min_m", "must be > 0");
  require(std::isfinite(lookahead_time_s) && lookahead_time_s >= 0.0, "lookahead_time_s",
          "must be >= 0");
  require(pos(lookahead_max_m) && lookahead_max_m >= lookahead_min_m, "lookahead_max_m",
          "must be >= lookahead_min_m");
  require(pos(max_lateral_accel_mps2), "max_lateral_accel_mps2", "must be > 0");
  require(pos(decel_mps2), "decel_mps2", "must be > 0");
  require(std::isfinite(min_speed_mps) && min_speed_mps >= 0.0, "min_speed_mps", "must be >= 0");
  require(pos(goal_tolerance_m), "goal_tolerance_m", "must be > 0");
  require(std::isfinite(preview_m) && preview_m >= 0.0, "preview_m", "must be >= 0");
}

size_t closest_point_on_path(const Path& path, const Vec2& p, Vec2* point, double* s,
                             double* lateral) {
  if (!p.allFinite()) throw std::invalid_argument("closest_point_on_path: the point is not finite");
  double best = std::numeric_limits<double>::infinity();
  size_t best_i = 0;
  double acc = 0.0, best_s = 0.0;
  bool found = false;
  Vec2 best_pt = Vec2::Zero();
  for (size_t i = 0; i + 1 < path.points.size(); ++i) {
    const Vec2& a = path.points[i];
    const Vec2& b = path.points[i + 1];
    const double seg = (b - a).norm();
    // A zero-length segment has no tangent (its lateral sign would be arbitrary); its point is
    // also the end of a neighbouring segment, which is searched instead.
    if (!(seg > 0.0)) continue;
    const double u = project(a, b, p);
    const Vec2 q = a + u * (b - a);
    const double d = (p - q).squaredNorm();
    if (d < best) {
      found = true;
      best = d;
      best_i = i;
      best_pt = q;
      best_s = acc + u * seg;
    }
    acc += seg;
  }
  if (!found) {
    throw std::invalid_argument("closest_point_on_path: the path needs at least 2 distinct points");
  }
  if (point) *point = best_pt;
  if (s) *s = best_s;
  if (lateral) {
    const Vec2 t = path.points[best_i + 1] - path.points[best_i];
    const double sign = cross2(t, p - best_pt) >= 0.0 ? 1.0 : -1.0;
    *lateral = sign * std::sqrt(best);
  }
  return best_i;
}

PathGuidance::PathGuidance(Path path, const GuidanceOptions& options)
    : path_(std::move(path)), opt_(options) {
  opt_.validate();
  // Drop repeated points: a zero-length segment has no tangent.
  std::vector<Vec2> pts;
  for (const Vec2& p : path_.points) {
    if (!p.allFinite()) throw std::invalid_argument("PathGuidance: path point is not finite");
    if (pts.empty() || (p - pts.back()).norm() > 1e-6) pts.push_back(p);
  }
  if (pts.size() < 2) {
    throw std::invalid_argument("PathGuidance: the path needs at least 2 distinct points");
  }
  path_.points = std::move(pts);
  cumlen_.assign(path_.points.size(), 0.0);
  for (size_t i = 1; i < path_.points.size(); ++i) {
    cumlen_[i] = cumlen_[i - 1] + (path_.points[i] - path_.points[i - 1]).norm();
  }
}

Vec2 PathGuidance::point_at(double s) const {
  if (s <= 0.0) return path_.points.front();
  if (s >= cumlen_.back()) return path_.points.back();
  const size_t i = static_cast<size_t>(std::upper_bound(cumlen_.begin(), cumlen_.end(), s) -
                                       cumlen_.begin());  // cumlen_[i-1] <= s < cumlen_[i]
  const double u = (s - cumlen_[i - 1]) / (cumlen_[i] - cumlen_[i - 1]);
  return path_.points[i - 1] + u * (path_.points[i] - path_.points[i - 1]);
}

GuidanceOutput PathGuidance::update(const Pose2& pose, double speed) {
  const Vec2 p(pose.x, pose.y);
  const size_t nseg = path_.points.size() - 1;
  if (opt_.visit_vertices) {
    while (next_vertex_ + 1 < path_.points.size() &&
           (p - path_.points[next_vertex_]).norm() <= opt_.goal_tolerance_m) {
      ++next_vertex_;
    }
  }
  // Waypoint navigation never searches past the segment that ends at the next vertex to visit.
  const size_t seg_end = opt_.visit_vertices ? next_vertex_ : nseg;
  // Search from one segment back to segments starting within lookahead_max_m of the previous
  // reference, so that a later pass of the path that comes near (loops, out-and-back, figure
  // eights) is not taken for progress.
  const size_t i0 = segment_ > 0 ? segment_ - 1 : 0;
  const double s_window = s_ref_ + opt_.lookahead_max_m;
  double best = std::numeric_limits<double>::infinity();
  size_t best_i = segment_;
  double best_u = 0.0;
  for (size_t i = i0; i < seg_end; ++i) {
    const Vec2& a = path_.points[i];
    const Vec2& b = path_.points[i + 1];
    const double u = project(a, b, p);
    const double d = (p - (a + u * (b - a))).squaredNorm();
    if (d < best - 1e-9) {
      best = d;
      best_i = i;
      best_u = u;
    }
    if (i + 1 < seg_end && cumlen_[i + 1] > s_window) break;
  }
  segment_ = best_i;
  const Vec2& a = path_.points[best_i];
  const Vec2& b = path_.points[best_i + 1];
  const Vec2 tangent = (b - a).normalized();

  GuidanceOutput out;
  out.segment = best_i;
  out.next_vertex = next_vertex_;
  out.reference = a + best_u * (b - a);
  out.path_heading = std::atan2(tangent.y(), tangent.x());
  out.heading_error = wrap_angle(out.path_heading - pose.yaw);
  out.cross_track_m = (cross2(tangent, p - out.reference) >= 0.0 ? 1.0 : -1.0) * std::sqrt(best);
  const double s_ref = cumlen_[best_i] + best_u * (b - a).norm();
  s_ref_ = s_ref;
  const double total = cumlen_.back();
  out.distance_to_goal_m = std::max(0.0, total - s_ref);
  const double dist_goal_direct = (p - path_.points.back()).norm();
  out.done = dist_goal_direct <= opt_.goal_tolerance_m &&
             out.distance_to_goal_m <= 2.0 * opt_.goal_tolerance_m;

  // Lookahead point at s_ref + L along the path (the goal when beyond its end).
  const double L = std::clamp(opt_.lookahead_min_m + opt_.lookahead_time_s * std::abs(speed),
                              opt_.lookahead_min_m, opt_.lookahead_max_m);
  double s_la = std::min(total, s_ref + L);
  if (opt_.visit_vertices) s_la = std::min(s_la, cumlen_[next_vertex_]);
  out.next_vertex = next_vertex_;
  size_t k = best_i;
  while (k + 1 < nseg && cumlen_[k + 1] < s_la) ++k;
  const double seg_len = cumlen_[k + 1] - cumlen_[k];
  const double u_la = seg_len > 0.0 ? std::clamp((s_la - cumlen_[k]) / seg_len, 0.0, 1.0) : 1.0;
  out.lookahead = path_.points[k] + u_la * (path_.points[k + 1] - path_.points[k]);
  const Vec2 to_la = out.lookahead - p;
  out.setpoints.heading = to_la.norm() > 1e-3 ? std::atan2(to_la.y(), to_la.x()) : out.path_heading;
  // Pure-pursuit curvature: 2 sin(alpha) / distance.
  const double alpha = wrap_angle(out.setpoints.heading - pose.yaw);
  out.setpoints.curvature = to_la.norm() > 1e-3 ? 2.0 * std::sin(alpha) / to_la.norm() : 0.0;

  // Speed: cruise, limited by the turns ahead and by stopping at the goal. The radius at each
  // vertex ahead is that of the circle through the path points one lookahead before and after
  // it: the arc the pursuit flies through a sharp corner, and the true radius of a densely
  // sampled curve.
  double v = opt_.cruise_speed_mps;
  for (size_t j = best_i + 1; j < nseg; ++j) {
    const double dist = cumlen_[j] - s_ref;
    if (dist > opt_.preview_m) break;
    const Vec2 pa = point_at(cumlen_[j] - L);
    const Vec2& pb = path_.points[j];
    const Vec2 pc = point_at(cumlen_[j] + L);
    const double ab = (pb - pa).norm(), bc = (pc - pb).norm(), ca = (pa - pc).norm();
    const double area2 = std::abs(cross2(pb - pa, pc - pa));         // twice the triangle's area
    if (ab < 1e-6 || bc < 1e-6 || area2 < 1e-9 * ab * bc) continue;  // straight
    const double radius = std::max(1.0, ab * bc * ca / (2.0 * area2));
    const double v_turn = std::sqrt(opt_.max_lateral_accel_mps2 * radius);
    v = std::min(v, std::sqrt(v_turn * v_turn + 2.0 * opt_.decel_mps2 * std::max(0.0, dist)));
  }
  v = std::min(v, std::sqrt(2.0 * opt_.decel_mps2 * out.distance_to_goal_m));
  if (!out.done) v = std::max(v, std::min(opt_.min_speed_mps, opt_.cruise_speed_mps));
  // A large heading error: turn first, slowly.
  if (std::abs(alpha) > deg_to_rad(45.0)) v = std::min(v, std::max(opt_.min_speed_mps, 1.0));
  out.setpoints.speed_mps = out.done ? 0.0 : v;
  return out;
}

}  // namespace vcm::control
