#include "vcm/planning/navigator.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "vcm/core/events.hpp"
#include "vcm/core/units.hpp"
#include "vcm/core/validate.hpp"
#include "vcm/planning/collision.hpp"
#include "vcm/planning/planner.hpp"

namespace vcm::planning {
namespace {

// Same geometry and the same blocked cells (value >= threshold; unknown cells are not blocked):
// a collision checker built on one is the checker of the other.
bool same_blocked(const GridMap& a, const GridMap& b, int threshold) {
  if (a.width() != b.width() || a.height() != b.height() || a.resolution() != b.resolution() ||
      a.origin() != b.origin()) {
    return false;
  }
  const std::vector<int8_t>& ca = a.cells();
  const std::vector<int8_t>& cb = b.cells();
  for (size_t i = 0; i < ca.size(); ++i) {
    if ((ca[i] >= threshold) != (cb[i] >= threshold)) return false;
  }
  return true;
}

Vec2 at(const Pose2& p) {
  return Vec2(p.x, p.y);
}

std::string point_str(const Vec2& g) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "(%.1f, %.1f)", g.x(), g.y());
  return buf;
}

}  // namespace

const char* to_string(NavState s) {
  switch (s) {
    case NavState::kFollowing:
      return "following";
    case NavState::kYielding:
      return "yielding";
    case NavState::kNoPath:
      return "no_path";
    case NavState::kDone:
      return "done";
  }
  return "?";
}

void NavigatorOptions::validate() const {
  const check::Fields f("NavigatorOptions");
  f.require(check::nonnegative(robot_radius_m), "robot_radius_m", "must be >= 0");
  f.require(check::nonnegative(safety_margin_m), "safety_margin_m", "must be >= 0");
  f.require(check::positive(replan_period_s), "replan_period_s", "must be > 0");
  f.require(check::nonnegative(prediction_horizon_s), "prediction_horizon_s", "must be >= 0");
  f.require(check::positive(plan_time_s), "plan_time_s", "must be > 0");
  f.require(check::positive(teleguide_lookahead_m), "teleguide_lookahead_m", "must be > 0");
  f.require(check::nonnegative(teleguide_clear_m), "teleguide_clear_m", "must be >= 0");
  f.require(check::nonnegative(escape_radius_m), "escape_radius_m", "must be >= 0");
  f.require(check::positive(search_window_m), "search_window_m", "must be > 0");
}

Navigator::Navigator(const Mission& mission, const Pose2& start, const NavigatorOptions& options,
                     SpeedProfile speed_profile)
    : mission_(mission), start_(start), opt_(options), speed_profile_(std::move(speed_profile)) {
  opt_.validate();
  mission_.validate();
  if (!speed_profile_) throw std::invalid_argument("Navigator: no speed profile given");
  topt_.goal_tolerance_m = mission_.goal_tolerance_m;
  topt_.search_window_m = opt_.search_window_m;
  // Waypoint navigation passes every vertex; point seeking goes for the last waypoint only.
  topt_.visit_vertices = mission_.behavior == Behavior::kWaypoints;
  topt_.validate();
}

Navigator::~Navigator() = default;

const Path& Navigator::reference() const {
  static const Path kEmpty;
  return tracker_ ? tracker_->path() : kEmpty;
}

void Navigator::set_path(Path p, bool joined_start) {
  tracker_ = std::make_unique<PathTracker>(std::move(p), topt_, "Navigator");
  ++revision_;
  have_path_ = true;
  last_segment_ = 0;
  joined_start_ = joined_start;
}

Path Navigator::remaining_path(const Vec2& p) const {
  // From the reference point (on the path, which was free when planned) rather than from the
  // vehicle, which may sit inside the safety margin after a small cross-track error.
  Path r;
  const Path& ref = reference();
  if (ref.points.size() >= 2) {
    const size_t i = std::min(last_segment_, ref.points.size() - 2);
    const Vec2 a = ref.points[i], b = ref.points[i + 1];
    const double l2 = (b - a).squaredNorm();
    const double u = l2 > 0 ? std::clamp((p - a).dot(b - a) / l2, 0.0, 1.0) : 0.0;
    r.points.push_back(a + u * (b - a));
  } else {
    r.points.push_back(p);
  }
  for (size_t i = last_segment_ + 1; i < ref.points.size(); ++i) r.points.push_back(ref.points[i]);
  if (r.points.size() < 2) r.points.push_back(p);
  return r;
}

void Navigator::update_passed_waypoints(const Vec2& p) {
  const auto& w = mission_.waypoints;
  while (passed_waypoints_ < w.size() &&
         (p - w[passed_waypoints_]).norm() <= mission_.goal_tolerance_m) {
    ++passed_waypoints_;
  }
}

// The goals still ahead when leg `leg` (0 = start -> first waypoint) is the current one.
std::vector<Vec2> Navigator::goals_from(size_t leg) const {
  const auto& w = mission_.waypoints;
  if (mission_.behavior == Behavior::kPoint) return {w.back()};
  return std::vector<Vec2>(w.begin() + static_cast<long>(std::min(leg, w.size())), w.end());
}

bool Navigator::blocked_ahead(const Vec2& p) const {
  // On the joining leg of a plan that had to start inside the margin (vehicle -> the nearest free
  // point), the check starts at the end of that leg: the leg itself is inside the margin.
  if (joined_start_ && last_segment_ == 0 && reference().points.size() >= 2) {
    Path rest;
    rest.points.assign(reference().points.begin() + 1, reference().points.end());
    if (rest.points.size() < 2) return false;
    return checker_->first_blocked_segment(rest) >= 0;
  }
  return checker_->first_blocked_segment(remaining_path(p)) >= 0;
}

std::optional<Vec2> Navigator::free_start(const Vec2& p) const {
  if (checker_->point_free(p)) return p;
  // Rings of growing radius, 16 directions each, east first and counter-clockwise: the first
  // free point is the nearest one at that ring's resolution, found the same way every run.
  for (double r = 0.5; r <= opt_.escape_radius_m + 1e-9; r += 0.5) {
    for (int k = 0; k < 16; ++k) {
      const double a = k * (2.0 * kPi / 16.0);
      const Vec2 q = p + r * Vec2(std::cos(a), std::sin(a));
      if (checker_->point_free(q)) return q;
    }
  }
  return std::nullopt;
}

// Builds the reference from `from` through the goals ahead: straight legs where they are free,
// planned legs where they are blocked.
bool Navigator::replan(double t, const Vec2& from, std::string* why) {
  size_t leg = 0;
  if (tracker_ && mission_.behavior == Behavior::kWaypoints) {
    // Waypoints already passed stay passed: path vertex k >= 1 is waypoint (k - 1) only for the
    // mission polyline, so count the passed waypoints by position along the old reference.
    leg = passed_waypoints_;
  }
  std::vector<Vec2> goals = goals_from(leg);
  if (tracker_ && mission_.behavior == Behavior::kPath) {
    // Path following: on through the rest of the old reference, not from its start again.
    const Path rest = remaining_path(from);
    goals.assign(rest.points.begin() + 1, rest.points.end());
  }
  Path p;
  p.points.push_back(from);
  bool joined = false;
  if (!checker_->point_free(from)) {
    // Inside the safety margin (a small cross-track error near an obstacle, or a stop beside
    // one): plan from the old reference point when it is free, else from the nearest free
    // point, and join it first.
    std::optional<Vec2> r;
    if (tracker_) {
      const Vec2 q = remaining_path(from).points.front();
      if (checker_->point_free(q)) r = q;
    }
    if (!r) r = free_start(from);
    if (r && (*r - from).norm() > 1e-3) {
      p.points.push_back(*r);
      joined = true;
    }
  }
  PlannerOptions po;
  po.planner = "astar";
  po.time_limit_s = opt_.plan_time_s;
  for (const Vec2& g : goals) {
    const Vec2 a = p.points.back();
    if ((g - a).norm() < 1e-6) continue;
    if (checker_->segment_free(a, g)) {
      p.points.push_back(g);
      continue;
    }
    const PlanResult r = plan(*checker_, Pose2{a.x(), a.y(), 0.0}, Pose2{g.x(), g.y(), 0.0}, po);
    if (r.status != PlanStatus::kSolved || r.path.points.size() < 2) {
      *why = std::string("no safe path to (") + std::to_string(g.x()) + ", " +
             std::to_string(g.y()) + "): " + to_string(r.status) +
             (r.message.empty() ? "" : " (" + r.message + ")");
      return false;
    }
    for (size_t i = 1; i < r.path.points.size(); ++i) p.points.push_back(r.path.points[i]);
  }
  if (p.points.size() < 2) p.points.push_back(goals.empty() ? from : goals.back());
  ++replans_;
  next_check_t_ = t + opt_.replan_period_s;
  set_path(std::move(p), joined);
  return true;
}

std::optional<std::string> Navigator::conflict(const Vec2& p, double speed,
                                               const ObstacleSnapshot& obs) const {
  if (obs.moving.empty()) return std::nullopt;
  const double v = std::max(speed, 1.0);
  const double reach = std::min(v * opt_.prediction_horizon_s, 60.0);
  // The way ahead: the reference path, or (holding a heading) the straight line along it.
  Path ray;
  const Path* path = &reference();
  if (!detour_ && mission_.behavior == Behavior::kTeleguide) {
    const double h = mission_.hints[hint_].heading;
    ray.points = {p, p + (reach + 1.0) * Vec2(std::cos(h), std::sin(h))};
    path = &ray;
  }
  if (path->points.size() < 2) return std::nullopt;
  // Samples of the path ahead of the vehicle, with the time at which the vehicle gets there.
  double s = 0.0;
  Vec2 prev = p;
  size_t seg = 0;
  double best = 1e300;
  // The segment nearest to p starts the walk.
  for (size_t i = 0; i + 1 < path->points.size(); ++i) {
    const Vec2 a = path->points[i], b = path->points[i + 1];
    const double l2 = (b - a).squaredNorm();
    const double u = l2 > 0 ? std::clamp((p - a).dot(b - a) / l2, 0.0, 1.0) : 0.0;
    const double d = (p - (a + u * (b - a))).norm();
    if (d < best) {
      best = d;
      seg = i;
      prev = a + u * (b - a);
    }
  }
  const double clear = opt_.robot_radius_m + opt_.safety_margin_m;
  for (size_t i = seg; i + 1 < path->points.size() && s < reach; ++i) {
    const Vec2 b = path->points[i + 1];
    const double len = (b - prev).norm();
    for (double u = 0.0; u < len && s + u < reach; u += 1.0) {
      const Vec2 q = prev + (len > 0 ? u / len : 0.0) * (b - prev);
      const double along = s + u;
      if (along < opt_.robot_radius_m) continue;  // what is beside the vehicle now: not ahead
      const double tau = along / v;
      for (size_t k = 0; k < obs.moving.size(); ++k) {
        const TrackedObstacle& o = obs.moving[k];
        // Closest approach of the obstacle to q within [tau - 2 s, tau + 2 s] (arrival spread).
        for (double dt = std::max(0.0, tau - 2.0); dt <= tau + 2.0; dt += 0.5) {
          if ((o.position + dt * o.velocity - q).norm() < o.radius_m + clear) {
            char buf[160];
            std::snprintf(buf, sizeof buf,
                          "moving obstacle %zu predicted on the path %.0f m ahead in %.1f s", k,
                          along, dt);
            return std::string(buf);
          }
        }
      }
    }
    s += len;
    prev = b;
  }
  return std::nullopt;
}

bool Navigator::plan_detour(double t, const VehicleState& est, double h, std::string* why) {
  const Vec2 p = at(est.pose);
  const Vec2 dir(std::cos(h), std::sin(h));
  // Where the way along the heading is blocked first: from there on, the first free point (plus
  // teleguide_clear_m) is the detour's goal, so the detour leads around the whole obstacle, not
  // to a point in front of it.
  double d_block = opt_.teleguide_lookahead_m;
  bool seen_free = false;
  for (double d = 0.0; d <= opt_.teleguide_lookahead_m + 1e-9; d += 0.5) {
    const bool f = checker_->point_free(p + d * dir);
    if (f) {
      seen_free = true;
    } else if (seen_free) {
      d_block = d;
      break;
    }
  }
  const std::optional<Vec2> from = free_start(p);
  if (!from) {
    *why = "obstacle ahead on the operator's heading, and no free point within " +
           std::to_string(opt_.escape_radius_m) + " m to plan a detour from";
    return false;
  }
  PlannerOptions po;
  po.planner = "astar";
  po.time_limit_s = opt_.plan_time_s;
  const double d_max = d_block + 80.0;
  int attempts = 0;
  std::string last_fail;
  bool off_map = false;
  for (double d = d_block; d <= d_max && attempts < 8; d += 0.5) {
    int col = 0, row = 0;
    if (checker_map_ && !checker_map_->world_to_cell(p + d * dir, &col, &row)) {
      off_map = attempts == 0;  // the map ends before anything free beyond the block
      break;
    }
    if (!checker_->point_free(p + d * dir)) continue;
    const Vec2 g = p + (d + opt_.teleguide_clear_m) * dir;
    if (!checker_->point_free(g)) continue;
    ++attempts;
    const PlanResult r =
        plan(*checker_, Pose2{from->x(), from->y(), est.pose.yaw}, Pose2{g.x(), g.y(), h}, po);
    if (r.solved() && r.path.points.size() >= 2) {
      Path path;
      const bool joined = (*from - p).norm() > 1e-3;
      if (joined) path.points.push_back(p);
      for (const Vec2& q : r.path.points) path.points.push_back(q);
      set_path(std::move(path), joined);
      detour_ = true;
      ++replans_;
      next_check_t_ = t + opt_.replan_period_s;
      return true;
    }
    last_fail = point_str(g) + ": " + to_string(r.status);
  }
  if (off_map) {
    *why = "the operator's heading leads off the map";
    return false;
  }
  *why = "obstacle ahead on the operator's heading and no detour" +
         (last_fail.empty() ? std::string() : " (last try " + last_fail + ")");
  return false;
}

void Navigator::teleguide(double t, const VehicleState& est, NavOutput* out, std::string* why) {
  const Vec2 p = at(est.pose);
  const auto& hints = mission_.hints;
  while (hint_ + 1 < hints.size() && hints[hint_ + 1].t <= t) {
    ++hint_;
    detour_ = false;
    retry_t_ = t;  // a new heading: look again now
  }
  const Hint& h = hints[hint_];
  out->hint_heading = h.heading;
  const double speed = std::min(h.speed_mps, mission_.speed_mps);
  const bool last = hint_ + 1 == hints.size() && t >= h.t;
  if (last && h.speed_mps <= 0.0 && std::abs(est.vx) < 0.2) out->state = NavState::kDone;
  if (detour_ && tracker_) {
    out->progress = tracker_->update(est.pose);
    last_segment_ = out->progress.segment;
    if (out->progress.done) {
      detour_ = false;
      out->event = "detour done: back on the operator's heading";
    } else if (checker_ && t >= next_check_t_) {
      // The rest of the detour against the latest map (perception sees more of the obstacle as
      // the vehicle goes round it): planned anew when it is blocked.
      next_check_t_ = t + opt_.replan_period_s;
      if (blocked_ahead(p)) {
        detour_ = false;
        if (plan_detour(t, est, h.heading, why)) {
          out->path_changed = true;
          out->event = "detour blocked: planned anew";
          out->progress = tracker_->update(est.pose);
          last_segment_ = out->progress.segment;
          out->follow_path = true;
          return;
        }
        out->state = NavState::kNoPath;
        out->follow_path = false;
        out->heading = h.heading;
        out->speed_mps = 0.0;
        return;
      }
      out->follow_path = true;
    } else {
      out->follow_path = true;
    }
  }
  if (detour_) return;
  const Vec2 dir(std::cos(h.heading), std::sin(h.heading));
  const Vec2 ahead = p + opt_.teleguide_lookahead_m * dir;
  bool blocked = false;
  if (speed != 0.0 && checker_ && t >= retry_t_) {
    // From the vehicle, or (inside the margin of something beside it) from the first free point
    // along the heading within its radius.
    std::optional<Vec2> q;
    for (double d = 0.0; d <= opt_.robot_radius_m + 1e-9; d += 0.5) {
      if (checker_->point_free(p + d * dir)) {
        q = p + d * dir;
        break;
      }
    }
    blocked = !q || !checker_->segment_free(*q, ahead);
  }
  if (blocked) {
    if (plan_detour(t, est, h.heading, why)) {
      out->path_changed = true;
      join_event(&out->event, "obstacle ahead on the operator's heading: detour planned");
      out->progress = tracker_->update(est.pose);
      last_segment_ = out->progress.segment;
      out->follow_path = true;
      return;
    }
    out->state = NavState::kNoPath;
    retry_t_ = t + opt_.replan_period_s;  // the next try (or at once on a new map)
  } else if (speed != 0.0 && checker_ && t < retry_t_) {
    out->state = NavState::kNoPath;  // still blocked as far as we know: wait for the next try
  }
  out->follow_path = false;
  out->heading = h.heading;
  out->speed_mps = out->state == NavState::kNoPath ? 0.0 : speed;
}

void Navigator::follow(double t, const VehicleState& est, NavOutput* out, std::string* why) {
  const Vec2 p = at(est.pose);
  // Without a path the plan is retried at the next check (every replan_period_s, or at once on
  // a new map), not at every step.
  if ((!have_path_ && (!tried_ || t >= next_check_t_)) ||
      (have_path_ && checker_ && (t >= next_check_t_ || force_check_))) {
    tried_ = true;
    force_check_ = false;
    const bool blocked = !have_path_ || (checker_ && blocked_ahead(p));
    if (blocked) {
      if (!checker_) {
        // No map yet: the mission polyline as it is.
        Path m;
        m.points.push_back(p);
        for (const Vec2& g : goals_from(0)) m.points.push_back(g);
        set_path(std::move(m));
        out->path_changed = true;
      } else if (replan(t, p, why)) {
        out->path_changed = true;
        if (replans_ > 1) out->event = "path blocked: replanned";
      } else {
        have_path_ = false;
        out->state = NavState::kNoPath;
      }
    }
    next_check_t_ = t + opt_.replan_period_s;
  }
  if (have_path_) {
    out->progress = tracker_->update(est.pose);
    out->follow_path = true;
    last_segment_ = out->progress.segment;
    if (mission_.behavior == Behavior::kWaypoints) update_passed_waypoints(p);
    if (out->progress.done) out->state = NavState::kDone;
  } else {
    out->follow_path = false;
    out->heading = est.pose.yaw;
    out->speed_mps = 0.0;
    out->state = NavState::kNoPath;
  }
}

NavOutput Navigator::update(double t, const VehicleState& est, const ObstacleSnapshot& obs) {
  NavOutput out;
  const Vec2 p = at(est.pose);
  if (obs.map && obs.map != checker_map_) {
    // Unknown cells (perception: not seen yet, behind obstacles, beyond the sensors' range) are
    // free, like every cell of the truth map, which has none; blocking them would block every
    // plan. The sensors see about 40 m ahead, far more than the stopping distance at 20 km/h, and
    // the path is rechecked against every new snapshot, so an obstacle that appears is planned
    // around. Perception publishes a snapshot per frame and most change no blocked cell: the
    // checker (which depends on the blocked cells alone) is rebuilt only when one changed.
    CollisionOptions co;
    co.robot_radius_m = opt_.robot_radius_m + opt_.safety_margin_m;
    co.unknown_is_occupied = false;
    if (!checker_map_ || !same_blocked(*checker_map_, *obs.map, co.occupied_threshold)) {
      checker_ = std::make_unique<GridCollisionChecker>(*obs.map, co);
    }
    checker_map_ = obs.map;
    next_check_t_ = t;  // a new map: check the path against it now
    retry_t_ = t;
  }
  std::string why;
  if (mission_.behavior == Behavior::kTeleguide) {
    teleguide(t, est, &out, &why);
  } else {
    follow(t, est, &out, &why);
  }

  // Yield to moving obstacles predicted on the way.
  if (out.state == NavState::kFollowing && !obs.moving.empty()) {
    const double v_sp =
        out.follow_path ? speed_profile_(*tracker_, out.progress, est) : out.speed_mps;
    if (auto c = conflict(p, std::max(v_sp, std::abs(est.vx)), obs)) {
      out.state = NavState::kYielding;
      why = *c;
    }
  }
  out.stop = out.state == NavState::kYielding || out.state == NavState::kNoPath;
  if (out.stop) out.reason = why;
  if (out.state != last_state_) {
    if (out.state == NavState::kYielding) {
      out.event = "yielding: " + why;
    } else if (out.state == NavState::kNoPath) {
      join_event(&out.event, "controlled stop: " + why);
    } else if (last_state_ == NavState::kYielding || last_state_ == NavState::kNoPath) {
      join_event(&out.event, "way clear: going on");
    }
  }
  last_state_ = out.state;
  return out;
}

}  // namespace vcm::planning
