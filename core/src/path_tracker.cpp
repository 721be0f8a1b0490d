#include "vcm/core/path_tracker.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "vcm/core/units.hpp"
#include "vcm/core/validate.hpp"

namespace vcm {
namespace {}  // namespace

void PathTrackerOptions::validate() const {
  const check::Fields f("PathTrackerOptions");
  f.require(check::positive(goal_tolerance_m), "goal_tolerance_m", "must be > 0");
  f.require(check::positive(search_window_m), "search_window_m", "must be > 0");
  f.require(arrive_fraction > 0.0 && arrive_fraction <= 1.0, "arrive_fraction",
            "must be in (0, 1]");
}

PathTracker::PathTracker(Path path, const PathTrackerOptions& options, const char* who)
    : path_(std::move(path)), opt_(options) {
  opt_.validate();
  std::vector<Vec2> pts;
  for (const Vec2& p : path_.points) {
    if (!p.allFinite())
      throw std::invalid_argument(std::string(who) + ": path point is not finite");
    if (pts.empty() || (p - pts.back()).norm() > 1e-6) pts.push_back(p);
  }
  if (pts.size() < 2) {
    throw std::invalid_argument(std::string(who) + ": the path needs at least 2 distinct points");
  }
  path_.points = std::move(pts);
  cumlen_.assign(path_.points.size(), 0.0);
  for (size_t i = 1; i < path_.points.size(); ++i) {
    cumlen_[i] = cumlen_[i - 1] + (path_.points[i] - path_.points[i - 1]).norm();
  }
}

void PathTracker::reset() {
  segment_ = 0;
  next_vertex_ = 1;
  s_ref_ = 0.0;
}

Vec2 PathTracker::point_at(double s) const {
  if (s <= 0.0) return path_.points.front();
  if (s >= cumlen_.back()) return path_.points.back();
  const size_t i = static_cast<size_t>(std::upper_bound(cumlen_.begin(), cumlen_.end(), s) -
                                       cumlen_.begin());  // cumlen_[i-1] <= s < cumlen_[i]
  const double u = (s - cumlen_[i - 1]) / (cumlen_[i] - cumlen_[i - 1]);
  return path_.points[i - 1] + u * (path_.points[i] - path_.points[i - 1]);
}

PathProgress PathTracker::update(const Pose2& pose) {
  const Vec2 p(pose.x, pose.y);
  const size_t nseg = path_.points.size() - 1;
  if (opt_.visit_vertices) {
    while (next_vertex_ + 1 < path_.points.size() &&
           (p - path_.points[next_vertex_]).norm() <= opt_.goal_tolerance_m) {
      ++next_vertex_;
    }
  }
  const size_t seg_end = opt_.visit_vertices ? next_vertex_ : nseg;
  const size_t i0 = segment_ > 0 ? segment_ - 1 : 0;
  const double s_window = s_ref_ + opt_.search_window_m;
  double best = std::numeric_limits<double>::infinity();
  size_t best_i = segment_;
  double best_u = 0.0;
  for (size_t i = i0; i < seg_end; ++i) {
    const Vec2& a = path_.points[i];
    const Vec2& b = path_.points[i + 1];
    const double u = project_on_segment(a, b, p);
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

  PathProgress out;
  out.segment = best_i;
  out.next_vertex = next_vertex_;
  out.reference = a + best_u * (b - a);
  out.path_heading = std::atan2(tangent.y(), tangent.x());
  out.heading_error = wrap_angle(out.path_heading - pose.yaw);
  out.cross_track_m = (cross2(tangent, p - out.reference) >= 0.0 ? 1.0 : -1.0) * std::sqrt(best);
  out.s_m = cumlen_[best_i] + best_u * (b - a).norm();
  s_ref_ = out.s_m;
  out.distance_to_goal_m = std::max(0.0, cumlen_.back() - out.s_m);
  const double dist_goal_direct = (p - path_.points.back()).norm();
  out.done = dist_goal_direct <= opt_.goal_tolerance_m &&
             out.distance_to_goal_m <= 2.0 * opt_.goal_tolerance_m &&
             (dist_goal_direct <= opt_.arrive_fraction * opt_.goal_tolerance_m ||
              out.distance_to_goal_m <= 1e-6);
  return out;
}

}  // namespace vcm
