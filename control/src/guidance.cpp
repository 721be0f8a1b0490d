#include "vcm/control/guidance.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "vcm/core/units.hpp"
#include "vcm/core/validate.hpp"

namespace vcm::control {
namespace {}  // namespace

void GuidanceOptions::validate() const {
  const check::Fields f("GuidanceOptions");
  auto require = [&](bool ok, const char* field, const char* what) { f.require(ok, field, what); };
  auto pos = [](double v) { return check::positive(v); };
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
    const double u = project_on_segment(a, b, p);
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

PathTrackerOptions GuidanceOptions::tracker_options() const {
  PathTrackerOptions t;
  t.goal_tolerance_m = goal_tolerance_m;
  t.visit_vertices = visit_vertices;
  t.search_window_m = lookahead_max_m;
  return t;
}

PathGuidance::PathGuidance(Path path, const GuidanceOptions& options)
    : opt_((options.validate(), options)),
      tracker_(std::move(path), opt_.tracker_options(), "PathGuidance") {}

GuidanceOutput PathGuidance::update(const Pose2& pose, double speed) {
  const PathProgress pr = tracker_.update(pose);
  return pursue(tracker_, pr, pose, speed, opt_);
}

GuidanceOutput pursue(const PathTracker& tracker, const PathProgress& pr, const Pose2& pose,
                      double speed, const GuidanceOptions& opt) {
  const Path& path = tracker.path();
  const std::vector<double>& cumlen = tracker.cumulative_length();
  const Vec2 p(pose.x, pose.y);
  const size_t nseg = path.points.size() - 1;
  const size_t best_i = pr.segment;
  const double s_ref = pr.s_m;
  const double total = cumlen.back();

  GuidanceOutput out;
  out.segment = pr.segment;
  out.next_vertex = pr.next_vertex;
  out.reference = pr.reference;
  out.path_heading = pr.path_heading;
  out.heading_error = pr.heading_error;
  out.cross_track_m = pr.cross_track_m;
  out.distance_to_goal_m = pr.distance_to_goal_m;
  out.done = pr.done;

  // Lookahead point at s_ref + L along the path (the goal when beyond its end).
  const double L = std::clamp(opt.lookahead_min_m + opt.lookahead_time_s * std::abs(speed),
                              opt.lookahead_min_m, opt.lookahead_max_m);
  double s_la = std::min(total, s_ref + L);
  if (opt.visit_vertices) s_la = std::min(s_la, cumlen[pr.next_vertex]);
  size_t k = best_i;
  while (k + 1 < nseg && cumlen[k + 1] < s_la) ++k;
  const double seg_len = cumlen[k + 1] - cumlen[k];
  const double u_la = seg_len > 0.0 ? std::clamp((s_la - cumlen[k]) / seg_len, 0.0, 1.0) : 1.0;
  out.lookahead = path.points[k] + u_la * (path.points[k + 1] - path.points[k]);
  const Vec2 to_la = out.lookahead - p;
  out.setpoints.heading = to_la.norm() > 1e-3 ? std::atan2(to_la.y(), to_la.x()) : out.path_heading;
  // Pure-pursuit curvature: 2 sin(alpha) / distance.
  const double alpha = wrap_angle(out.setpoints.heading - pose.yaw);
  out.setpoints.curvature = to_la.norm() > 1e-3 ? 2.0 * std::sin(alpha) / to_la.norm() : 0.0;

  // Speed: cruise, limited by the turns ahead and by stopping at the goal. The radius at each
  // vertex ahead is that of the circle through the path points one lookahead before and after
  // it: the arc the pursuit flies through a sharp corner, and the true radius of a densely
  // sampled curve.
  double v = opt.cruise_speed_mps;
  for (size_t j = best_i + 1; j < nseg; ++j) {
    const double dist = cumlen[j] - s_ref;
    if (dist > opt.preview_m) break;
    const Vec2 pa = tracker.point_at(cumlen[j] - L);
    const Vec2& pb = path.points[j];
    const Vec2 pc = tracker.point_at(cumlen[j] + L);
    const double ab = (pb - pa).norm(), bc = (pc - pb).norm(), ca = (pa - pc).norm();
    const double area2 = std::abs(cross2(pb - pa, pc - pa));         // twice the triangle's area
    if (ab < 1e-6 || bc < 1e-6 || area2 < 1e-9 * ab * bc) continue;  // straight
    const double radius = std::max(1.0, ab * bc * ca / (2.0 * area2));
    const double v_turn = std::sqrt(opt.max_lateral_accel_mps2 * radius);
    v = std::min(v, std::sqrt(v_turn * v_turn + 2.0 * opt.decel_mps2 * std::max(0.0, dist)));
  }
  v = std::min(v, std::sqrt(2.0 * opt.decel_mps2 * out.distance_to_goal_m));
  if (!out.done) v = std::max(v, std::min(opt.min_speed_mps, opt.cruise_speed_mps));
  // A large heading error: turn first, slowly.
  if (std::abs(alpha) > deg_to_rad(45.0)) v = std::min(v, std::max(opt.min_speed_mps, 1.0));
  out.setpoints.speed_mps = out.done ? 0.0 : v;
  return out;
}

}  // namespace vcm::control
