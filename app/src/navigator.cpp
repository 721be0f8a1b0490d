#include "vcm/app/navigator.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "vcm/core/error.hpp"
#include "vcm/core/units.hpp"
#include "vcm/planning/collision.hpp"
#include "vcm/planning/planner.hpp"

namespace vcm::app {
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

void require(bool ok, const char* field, const char* what) {
  if (!ok) throw std::invalid_argument(std::string("NavigatorOptions.") + field + ": " + what);
}

Vec2 at(const Pose2& p) {
  return Vec2(p.x, p.y);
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
  auto nonneg = [](double v) { return std::isfinite(v) && v >= 0.0; };
  auto pos = [](double v) { return std::isfinite(v) && v > 0.0; };
  require(nonneg(robot_radius_m), "robot_radius_m", "must be >= 0");
  require(nonneg(safety_margin_m), "safety_margin_m", "must be >= 0");
  require(pos(replan_period_s), "replan_period_s", "must be > 0");
  require(nonneg(prediction_horizon_s), "prediction_horizon_s", "must be >= 0");
  require(pos(plan_time_s), "plan_time_s", "must be > 0");
  require(pos(teleguide_lookahead_m), "teleguide_lookahead_m", "must be > 0");
}

Navigator::Navigator(const Scenario& scenario, const control::GuidanceOptions& guidance,
                     const NavigatorOptions& options)
    : scenario_(scenario), gopt_(guidance), opt_(options) {
  opt_.validate();
  gopt_.validate();
  if (scenario_.mission.behavior == Behavior::kTeleguide && scenario_.mission.hints.empty()) {
    throw ConfigError(scenario_.source + ": mission.hints: teleguide needs at least one hint");
  }
  if (scenario_.mission.behavior != Behavior::kTeleguide && scenario_.mission.waypoints.empty()) {
    throw ConfigError(scenario_.source + ": mission.waypoints: the mission needs a waypoint");
  }
  // Point seeking goes for the last waypoint only.
  gopt_.visit_vertices = scenario_.mission.behavior == Behavior::kWaypoints;
}

Navigator::~Navigator() = default;

const Path& Navigator::reference() const {
  static const Path kEmpty;
  return guidance_ ? guidance_->path() : kEmpty;
}

void Navigator::set_path(Path p) {
  guidance_ = std::make_unique<control::PathGuidance>(std::move(p), gopt_);
  have_path_ = true;
  last_segment_ = 0;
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
  const auto& w = scenario_.mission.waypoints;
  while (passed_waypoints_ < w.size() &&
         (p - w[passed_waypoints_]).norm() <= scenario_.mission.goal_tolerance_m) {
    ++passed_waypoints_;
  }
}

// The goals still ahead when leg `leg` (0 = start -> first waypoint) is the current one.
std::vector<Vec2> Navigator::goals_from(size_t leg) const {
  const auto& w = scenario_.mission.waypoints;
  if (scenario_.mission.behavior == Behavior::kPoint) return {w.back()};
  return std::vector<Vec2>(w.begin() + static_cast<long>(std::min(leg, w.size())), w.end());
}

// Builds the reference from `from` through the goals ahead: straight legs where they are free,
// planned legs where they are blocked.
bool Navigator::replan(double t, const Vec2& from, const ObstacleSnapshot& obs, std::string* why) {
  (void)obs;
  size_t leg = 0;
  if (guidance_ && scenario_.mission.behavior == Behavior::kWaypoints) {
    // Waypoints already passed stay passed: path vertex k >= 1 is waypoint (k - 1) only for the
    // mission polyline, so count the passed waypoints by position along the old reference.
    leg = passed_waypoints_;
  }
  const std::vector<Vec2> goals = goals_from(leg);
  Path p;
  p.points.push_back(from);
  if (guidance_ && !checker_->point_free(from)) {
    // Inside the safety margin (a small cross-track error near an obstacle): plan from the old
    // reference point, which is free, and join it first.
    const Vec2 r = remaining_path(from).points.front();
    if (checker_->point_free(r) && (r - from).norm() > 1e-3) p.points.push_back(r);
  }
  planning::PlannerOptions po;
  po.planner = "astar";
  po.time_limit_s = opt_.plan_time_s;
  for (const Vec2& g : goals) {
    const Vec2 a = p.points.back();
    if ((g - a).norm() < 1e-6) continue;
    if (checker_->segment_free(a, g)) {
      p.points.push_back(g);
      continue;
    }
    const planning::PlanResult r =
        planning::plan(*checker_, Pose2{a.x(), a.y(), 0.0}, Pose2{g.x(), g.y(), 0.0}, po);
    if (r.status != planning::PlanStatus::kSolved || r.path.points.size() < 2) {
      *why = std::string("no safe path to (") + std::to_string(g.x()) + ", " +
             std::to_string(g.y()) + "): " + planning::to_string(r.status) +
             (r.message.empty() ? "" : " (" + r.message + ")");
      return false;
    }
    for (size_t i = 1; i < r.path.points.size(); ++i) p.points.push_back(r.path.points[i]);
  }
  if (p.points.size() < 2) p.points.push_back(goals.empty() ? from : goals.back());
  ++replans_;
  next_check_t_ = t + opt_.replan_period_s;
  set_path(std::move(p));
  return true;
}

std::optional<std::string> Navigator::conflict(double t, const Vec2& p, double speed,
                                               const ObstacleSnapshot& obs) const {
  (void)t;
  if (obs.moving.empty() || !guidance_) return std::nullopt;
  const Path& path = guidance_->path();
  // Samples of the path ahead of the vehicle, with the time at which the vehicle gets there.
  const double v = std::max(speed, 1.0);
  const double reach = std::min(v * opt_.prediction_horizon_s, 60.0);
  double s = 0.0;
  Vec2 prev = p;
  size_t seg = 0;
  double best = path.points.empty() ? 0.0 : 1e300;
  // The segment nearest to p starts the walk.
  for (size_t i = 0; i + 1 < path.points.size(); ++i) {
    const Vec2 a = path.points[i], b = path.points[i + 1];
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
  for (size_t i = seg; i + 1 < path.points.size() && s < reach; ++i) {
    const Vec2 b = path.points[i + 1];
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
    planning::CollisionOptions co;
    co.robot_radius_m = opt_.robot_radius_m + opt_.safety_margin_m;
    co.unknown_is_occupied = false;
    if (!checker_map_ || !same_blocked(*checker_map_, *obs.map, co.occupied_threshold)) {
      checker_ = std::make_unique<planning::GridCollisionChecker>(*obs.map, co);
    }
    checker_map_ = obs.map;
    next_check_t_ = t;  // a new map: check the path against it now
  }
  const bool tele = scenario_.mission.behavior == Behavior::kTeleguide;
  std::string why;

  if (tele) {
    // The operator's hint in force.
    const auto& hints = scenario_.mission.hints;
    while (hint_ + 1 < hints.size() && hints[hint_ + 1].t <= t) {
      ++hint_;
      detour_ = false;
    }
    const Hint& h = hints[hint_];
    out.hint_heading = h.heading;
    const double speed = std::min(h.speed_mps, scenario_.mission.speed_mps);
    const bool last = hint_ + 1 == hints.size() && t >= h.t;
    if (last && h.speed_mps <= 0.0 && std::abs(est.vx) < 0.2) {
      out.state = NavState::kDone;
    }
    if (detour_ && guidance_) {
      out.guidance = guidance_->update(est.pose, est.vx);
      if (out.guidance.done) {
        detour_ = false;
        out.event = "detour done: back on the operator's heading";
      }
    }
    if (!detour_) {
      const Vec2 dir(std::cos(h.heading), std::sin(h.heading));
      const Vec2 ahead = p + opt_.teleguide_lookahead_m * dir;
      if (speed > 0.0 && checker_ && !checker_->segment_free(p, ahead)) {
        // Steer around: plan to the first free point beyond the obstacle along the heading.
        bool planned = false;
        for (double d = opt_.teleguide_lookahead_m; d < opt_.teleguide_lookahead_m + 80.0;
             d += 2.0) {
          const Vec2 g = p + d * dir;
          if (!checker_->point_free(g)) continue;
          planning::PlannerOptions po;
          po.planner = "astar";
          po.time_limit_s = opt_.plan_time_s;
          const planning::PlanResult r =
              planning::plan(*checker_, est.pose, Pose2{g.x(), g.y(), h.heading}, po);
          if (r.solved() && r.path.points.size() >= 2) {
            set_path(r.path);
            detour_ = true;
            planned = true;
            out.path_changed = true;
            ++replans_;
            out.event = "obstacle ahead on the operator's heading: detour planned";
            out.guidance = guidance_->update(est.pose, est.vx);
            break;
          }
        }
        if (!planned) {
          out.state = NavState::kNoPath;
          why = "obstacle ahead on the operator's heading and no detour";
        }
      }
      if (!detour_) {
        out.guidance = control::GuidanceOutput{};
        out.guidance.setpoints.heading = h.heading;
        out.guidance.setpoints.speed_mps = out.state == NavState::kNoPath ? 0.0 : speed;
        out.guidance.reference = p;
        out.guidance.path_heading = h.heading;
        out.guidance.heading_error = wrap_angle(h.heading - est.pose.yaw);
      }
    }
  } else {
    if (!have_path_ || (checker_ && t >= next_check_t_)) {
      const bool blocked =
          !have_path_ || (checker_ && checker_->first_blocked_segment(remaining_path(p)) >= 0);
      if (blocked) {
        if (!checker_) {
          // No map yet: the mission polyline as it is.
          Path m;
          m.points.push_back(p);
          for (const Vec2& g : goals_from(0)) m.points.push_back(g);
          set_path(std::move(m));
          out.path_changed = true;
        } else if (replan(t, p, obs, &why)) {
          out.path_changed = true;
          if (replans_ > 1) out.event = "path blocked: replanned";
        } else {
          have_path_ = false;
          out.state = NavState::kNoPath;
        }
      }
      next_check_t_ = t + opt_.replan_period_s;
    }
    if (have_path_) {
      out.guidance = guidance_->update(est.pose, est.vx);
      last_segment_ = out.guidance.segment;
      if (scenario_.mission.behavior == Behavior::kWaypoints) {
        update_passed_waypoints(p);
      }
      if (out.guidance.done) out.state = NavState::kDone;
    } else {
      out.guidance = control::GuidanceOutput{};
      out.guidance.setpoints.heading = est.pose.yaw;
      out.guidance.reference = p;
      out.state = NavState::kNoPath;
    }
  }

  // Yield to moving obstacles predicted on the way.
  if (out.state == NavState::kFollowing) {
    const double v_plan = std::max(out.guidance.setpoints.speed_mps, std::abs(est.vx));
    if (auto c = conflict(t, p, v_plan, obs)) {
      out.state = NavState::kYielding;
      why = *c;
    }
  }
  if (out.state == NavState::kYielding || out.state == NavState::kNoPath) {
    out.guidance.setpoints.speed_mps = 0.0;
  }
  if (out.state != last_state_) {
    if (out.state == NavState::kYielding) {
      out.event = "yielding: " + why;
    } else if (out.state == NavState::kNoPath) {
      out.event = out.event.empty() ? "controlled stop: " + why : out.event;
    } else if (last_state_ == NavState::kYielding || last_state_ == NavState::kNoPath) {
      out.event = (out.event.empty() ? "" : out.event + "; ") + "way clear: going on";
    }
  }
  last_state_ = out.state;
  return out;
}

}  // namespace vcm::app
