#include "vcm/app/autonomy.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "vcm/core/error.hpp"
#include "vcm/core/events.hpp"
#include "vcm/core/units.hpp"
#include "vcm/perception/laser_odometry.hpp"
#include "vcm/perception/pipeline.hpp"

namespace vcm::app {
namespace {}  // namespace

void AutonomyOptions::validate() const {
  require_name("--controller", controller, controller_names(), built_controller_names());
  require_name("--solver", solver, {"ipopt", "nlopt"}, {"ipopt", "nlopt"});
  require_name("--estimator", estimator, {"slip", "noslip"}, {"slip", "noslip"});
  if (!(std::isfinite(control_rate_hz) && control_rate_hz >= 1.0 && control_rate_hz <= 1000.0)) {
    throw ConfigError("control_rate_hz must be in [1, 1000] Hz");
  }
  if (!(std::isfinite(estimate_retry_s) && estimate_retry_s > 0.0)) {
    throw ConfigError("estimate_retry_s must be > 0 s");
  }
  if (!(std::isfinite(teleop_speed_limit_mps) && teleop_speed_limit_mps > 0.0 &&
        teleop_speed_limit_mps <= kTeleopSpeedLimit + 1e-9)) {
    throw ConfigError("teleop_speed_limit_mps must be in (0, 16.67] m/s (60 km/h)");
  }
  if (!(std::isfinite(teleop_max_yaw_rate) && teleop_max_yaw_rate > 0.0)) {
    throw ConfigError("teleop_max_yaw_rate must be > 0 rad/s");
  }
  if (!(std::isfinite(teleop_max_lead_rad) && teleop_max_lead_rad > 0.0 &&
        teleop_max_lead_rad < 1.5)) {
    throw ConfigError("teleop_max_lead_rad must be in (0, 1.5) rad");
  }
  if (!(std::isfinite(governor_margin_mps) && governor_margin_mps >= 0.0)) {
    throw ConfigError("governor_margin_mps must be >= 0 m/s");
  }
  if (!(std::isfinite(map_max_age_s) && map_max_age_s > 0.0)) {
    throw ConfigError("map_max_age_s must be > 0 s");
  }
  if (map == MapSource::kPerceived && !(map_size_m.allFinite() && map_size_m.minCoeff() > 0.0)) {
    throw ConfigError("map_size_m must be > 0 on both axes");
  }
  try {
    supervisor.validate();
    guidance.validate();
    navigator.validate();
  } catch (const std::invalid_argument& e) {
    throw ConfigError(e.what());
  }
}

Autonomy::Autonomy(const Devices& devices, const VehicleDescription& vehicle,
                   const Mission& mission, const Pose2& start, AutonomyOptions options,
                   std::unique_ptr<estimation::Estimator> estimator,
                   std::unique_ptr<control::Controller> controller)
    : dev_(devices),
      vehicle_(vehicle),
      opt_(std::move(options)),
      sup_((opt_.validate(), opt_.supervisor), opt_.start_mode),
      health_(load_health_table(opt_.health_config.empty()
                                    ? config_dir() + "/health/tracked_15t.yaml"
                                    : opt_.health_config)) {
  health_buf_.reserve(64);
  vehicle_.validate();
  if (!dev_.dbw || !dev_.encoders || !dev_.gnss || !dev_.imu) {
    throw std::invalid_argument(
        "Autonomy: the drive-by-wire unit, encoders, GNSS and IMU are needed");
  }
  if (opt_.map == MapSource::kPerceived && (!dev_.laser || !dev_.stereo)) {
    throw std::invalid_argument(
        "Autonomy: the perceived map needs the laser and the stereo camera");
  }
  // AUTO's speed limit (DESIGN.md section 6: 20 km/h), whatever the mission asks.
  Mission m = mission;
  m.speed_mps = std::min(m.speed_mps, kSemiAutonomousSpeedLimit);
  opt_.guidance.cruise_speed_mps = m.speed_mps;
  opt_.guidance.goal_tolerance_m = mission.goal_tolerance_m;
  opt_.guidance.visit_vertices = mission.behavior == Behavior::kWaypoints;
  opt_.navigator.search_window_m = opt_.guidance.lookahead_max_m;
  if (opt_.navigator_radius_from_vehicle) {
    opt_.navigator.robot_radius_m = vehicle_.circumscribed_radius_m();
  }
  start_ = start;
  est_ = estimator ? std::move(estimator)
                   : make_estimator(opt_.estimator, vehicle_, *dev_.encoders, start.yaw,
                                    opt_.estimator_config);
  ctrl_ =
      controller ? std::move(controller) : make_controller(opt_.controller, opt_.solver, vehicle_);
  if (opt_.supervisor.teleop_enabled)
    teleop_ctrl_ = make_teleop_controller(opt_.teleop_speed_limit_mps);
  const control::GuidanceOptions gopt = opt_.guidance;
  auto profile = [gopt](const PathTracker& tr, const PathProgress& pr, const VehicleState& est) {
    return control::pursue(tr, pr, est.pose, est.vx, gopt).setpoints.speed_mps;
  };
  nav_ = std::make_unique<planning::Navigator>(m, start, opt_.navigator, profile);
  if (opt_.laser_odometry && dev_.laser) {
    odo_ = std::make_unique<perception::LaserOdometry>(perception::LaserOdometryOptions{});
  }
  if (opt_.map == MapSource::kPerceived) {
    pipe_ = std::make_unique<perception::Pipeline>(perception::PipelineOptions{}, opt_.map_size_m);
    // Before the first snapshot: the pipeline's all-unknown grid.
    obstacles_.map = pipe_->latest();
  }
}

Autonomy::~Autonomy() = default;

void Autonomy::set_mission(const Mission& mission) {
  Mission m = mission;
  m.speed_mps = std::min(m.speed_mps, kSemiAutonomousSpeedLimit);
  m.validate();
  const VehicleState est = est_->estimate();
  const Pose2 from = est.valid ? est.pose : start_;
  control::GuidanceOptions g = opt_.guidance;
  g.cruise_speed_mps = m.speed_mps;
  g.goal_tolerance_m = m.goal_tolerance_m;
  g.visit_vertices = m.behavior == Behavior::kWaypoints;
  g.validate();
  auto profile = [g](const PathTracker& tr, const PathProgress& pr, const VehicleState& e) {
    return control::pursue(tr, pr, e.pose, e.vx, g).setpoints.speed_mps;
  };
  auto nav = std::make_unique<planning::Navigator>(m, from, opt_.navigator, profile);
  // Nothing above changed a member: the new mission takes over only now.
  opt_.guidance = g;
  nav_ = std::move(nav);
  ctrl_->restart();
}

void Autonomy::set_obstacles(planning::ObstacleSnapshot snapshot) {
  if (opt_.map != MapSource::kExternal) {
    throw std::logic_error("Autonomy::set_obstacles: the map is perceived, not given");
  }
  obstacles_ = std::move(snapshot);
}

void Autonomy::read_sensors(double t) {
  enc_buf_.clear();
  gnss_buf_.clear();
  imu_buf_.clear();
  dev_.encoders->read(&enc_buf_);
  dev_.gnss->read(&gnss_buf_);
  dev_.imu->read(&imu_buf_);
  // The temperatures: the vehicle's (with the runtime's own added since the last step).
  if (dev_.health) dev_.health->read(&health_buf_);
  join_event(&rec_.event, health_.update(t, health_buf_).event);
  health_buf_.clear();
  scan_buf_.clear();
  if (dev_.laser && (odo_ || pipe_)) dev_.laser->read(&scan_buf_);
  // A message stamped in the future beyond the tolerance is refused here: the estimator would
  // hold it until then, and the stream's freshness must not count it.
  long refused = 0;
  for (const auto& m : enc_buf_) {
    if (sup_.saw(Stream::kEncoders, m.t, t))
      est_->add(m);
    else
      ++refused;
  }
  for (const auto& m : gnss_buf_) {
    if (sup_.saw(Stream::kGnss, m.t, t)) {
      est_->add(m);
      if (!last_fix_ || m.t >= last_fix_->t) last_fix_ = m;
    } else
      ++refused;
  }
  for (const auto& m : imu_buf_) {
    if (sup_.saw(Stream::kImu, m.t, t))
      est_->add(m);
    else
      ++refused;
  }
  // Laser odometry: each scan against the one before, the estimate's motion as the guess.
  if (odo_) {
    const VehicleState e = est_->estimate();
    for (const LaserScan& s : scan_buf_) {
      std::optional<Eigen::Vector3d> guess;
      const double dt = s.t - last_scan_t_;
      if (e.valid && dt > 0.0 && dt < 1.0) guess = Eigen::Vector3d(e.vx, e.vy, e.wz) * dt;
      last_scan_t_ = s.t;
      const perception::LaserOdometryResult r = odo_->add(s, guess);
      const bool ok = r.status == perception::LaserOdometryStatus::kOk;
      if (ok) {
        ++odo_counts_.ok;
        MotionDelta d;
        d.t0 = r.t0;
        d.t1 = r.t1;
        d.dx = r.dx;
        d.dy = r.dy;
        d.dyaw = r.dyaw;
        for (int i = 0; i < 9; ++i) d.cov[i] = r.covariance(i / 3, i % 3);
        est_->add(d);
      } else if (r.status == perception::LaserOdometryStatus::kDegenerate) {
        ++odo_counts_.degenerate;
      } else if (r.status != perception::LaserOdometryStatus::kFirstScan) {
        ++odo_counts_.failed;
      }
      // Once per episode: the estimator then relies on the rest.
      if (!ok && odo_was_ok_ && r.status != perception::LaserOdometryStatus::kFirstScan) {
        join_event(&rec_.event, std::string("laser odometry: ") + perception::to_string(r.status) +
                                    " (" + r.reason + ")");
      }
      if (ok) odo_was_ok_ = true;
      if (!ok && r.status != perception::LaserOdometryStatus::kFirstScan) odo_was_ok_ = false;
    }
  }
  // Logged once per episode of refusals (the supervisor counts every one).
  if (refused > 0 && !refusing_) {
    join_event(&rec_.event,
               std::to_string(refused) +
                   " sensor message(s) refused: time of validity not finite or in the future");
  }
  refusing_ = refused > 0;
}

void Autonomy::perceive(double t, const VehicleState& est) {
  // The frames of this control step with the estimate (deterministic: fused before the
  // behaviours run). Without a valid estimate the frames are not pushed.
  stereo_buf_.clear();
  dev_.stereo->read(&stereo_buf_);  // the scans were read with the other sensors
  // Each frame with the pose at its own time: the estimate taken back along its velocity and
  // yaw rate (a frame that waited for this step was taken up to a period earlier; a static tree
  // placed with the pose of now would seem to move).
  auto pose_at = [&](double tf) {
    const double dt = std::clamp(est.t - tf, 0.0, 0.5);
    if (dt == 0.0) return est.pose;
    const double yaw = est.pose.yaw - est.wz * dt;
    const double mid = 0.5 * (yaw + est.pose.yaw);
    const double c = std::cos(mid), sn = std::sin(mid);
    Pose2 p = est.pose;
    p.x -= (est.vx * c - est.vy * sn) * dt;
    p.y -= (est.vx * sn + est.vy * c) * dt;
    p.yaw = wrap_angle(yaw);
    return p;
  };
  if (opt_.perception_wait) {
    if (est.valid) {
      for (auto& f : scan_buf_) {
        const Pose2 at = pose_at(f.t);
        pipe_->push(std::move(f), at);
      }
      for (auto& f : stereo_buf_) {
        const Pose2 at = pose_at(f.t);
        pipe_->push(std::move(f), at);
      }
    }
    pipe_->wait();
  } else if (est.valid && perception_error_.empty()) {
    // On the wall clock: never wait for a busy stage; a failed one freezes the map.
    try {
      for (auto& f : scan_buf_) {
        const Pose2 at = pose_at(f.t);
        pipe_->try_push(std::move(f), at);
      }
      for (auto& f : stereo_buf_) {
        const Pose2 at = pose_at(f.t);
        pipe_->try_push(std::move(f), at);
      }
    } catch (const std::exception& e) {
      perception_error_ = e.what();
      join_event(&rec_.event, "perception failed (" + perception_error_ + "): the map is frozen");
    }
  }
  // The pipeline's immutable snapshot itself, shared (no copy): unknown cells stay unknown; its
  // distance field (for the MPC) counts them as free, and so does the navigator.
  obstacles_.map = pipe_->latest();
  // The tracked moving obstacles, predicted to now (none while no frames are fused for longer
  // than the tracker's max_age_s, e.g. without a valid estimate).
  obstacles_.moving.clear();
  for (const perception::Track& m : pipe_->moving(t)) {
    obstacles_.moving.push_back({m.position, m.velocity, m.radius_m});
  }
}

const StepRecord& Autonomy::step(double t) {
  rec_ = StepRecord{};
  rec_.t = t;
  const double dt = 1.0 / opt_.control_rate_hz;
  // 1. Sensors -> estimator.
  read_sensors(t);
  est_->update(t);
  // A lost estimate holds the vehicle and the filter starts over from the next good GNSS fix;
  // once per loss, so a sensor that stays stale keeps the vehicle held, not resetting at every
  // step; if it is lost again before it was ever valid (a blown covariance, a sensor still
  // stale), it is reset again every estimate_retry_s.
  const bool lost = est_->status() == estimation::EstimatorStatus::kLost;
  std::string lost_reason;
  const bool retry = lost && est_recovering_ && t - est_reset_t_ >= opt_.estimate_retry_s;
  if ((lost && !est_recovering_) || retry) {
    lost_reason = est_->status_reason();
    join_event(&rec_.event, std::string(retry ? "estimate still lost (" : "estimate lost (") +
                                lost_reason +
                                "): stopping; re-initialising from the next GNSS fix");
    est_->reset();
    if (pipe_) pipe_->reset_tracks();  // their positions are in the lost estimate's frame
    est_recovering_ = true;
    est_reset_t_ = t;
  } else if (est_recovering_ && est_->estimate().valid) {
    join_event(&rec_.event, "estimate re-initialised from GNSS: going on");
    est_recovering_ = false;
  }
  const VehicleState est = est_->estimate();
  rec_.estimate = est;
  rec_.estimator_status = est_->status();

  // 2. Perception, behaviour and guidance on the estimate.
  if (pipe_) perceive(t, est);
  planning::NavOutput& nav = rec_.nav;
  control::GuidanceOutput& g = rec_.guidance;
  if (est.valid) {
    nav = nav_->update(t, est, obstacles_);
    rec_.nav_ran = true;
    if (nav.follow_path) {
      g = control::pursue(*nav_->tracker(), nav.progress, est.pose, est.vx, opt_.guidance);
    } else {
      g.setpoints.heading = nav.heading;
      g.setpoints.speed_mps = nav.speed_mps;
      g.reference = Vec2(est.pose.x, est.pose.y);
      g.path_heading = nav.heading;
      g.heading_error = wrap_angle(nav.heading - est.pose.yaw);
    }
    if (nav.stop) g.setpoints.speed_mps = 0.0;
    join_event(&rec_.event, nav.event);
  }

  // 3. The supervisor decides, before any controller runs.
  SupervisorInput si;
  si.t = t;
  si.estimate_valid = est.valid;
  si.estimate_lost = lost || est_recovering_;
  si.estimate_reason = !lost_reason.empty() ? lost_reason : est_->status_reason();
  if (est_recovering_ && !lost) si.estimate_reason = "re-initialising: " + si.estimate_reason;
  si.speed_mps = est.valid ? est.vx : 0.0;
  si.no_path = rec_.nav_ran && nav.state == planning::NavState::kNoPath;
  si.no_path_reason = nav.reason;
  // The fault of the controller that drives the mode driven, or held on the way to.
  const Mode target = drives(sup_.mode()) ? sup_.mode() : sup_.requested();
  si.controller_fault =
      target == Mode::kTeleop && teleop_ctrl_ ? teleop_ctrl_->fault() : ctrl_->fault();
  const drivers::DbwFeedback fb = dev_.dbw->feedback();
  rec_.feedback = fb;
  si.dbw_ok = fb.ok;
  si.dbw_override = fb.override_active;
  si.dbw_reason = fb.fault;
  if (pipe_ && !opt_.perception_wait) {
    const double newest = pipe_->latest_t();
    char buf[96];
    if (!perception_error_.empty()) {
      si.map_ok = false;
      si.map_reason = "perceived map frozen: perception failed (" + perception_error_ + ")";
    } else if (!(t - newest <= opt_.map_max_age_s)) {
      si.map_ok = false;
      if (std::isnan(newest)) {
        si.map_reason = "no perceived map yet";
      } else {
        std::snprintf(buf, sizeof buf,
                      "perceived map stale: newest frame %.2f s old (limit %.2f s)", t - newest,
                      opt_.map_max_age_s);
        si.map_reason = buf;
      }
    }
  }
  const HealthStatus& hs = health_.status();
  si.health_stop = hs.stop;
  si.health_reason = hs.stop_reason;
  rec_.speed_factor = hs.speed_factor;
  rec_.throttle_ceiling = hs.throttle_ceiling;
  si.teleop_age_s = t - op_.teleop_t;
  si.link_watched = op_.link_watched;
  si.link_age_s = t - op_.heard_t;
  rec_.decision = sup_.decide(si);
  const SupervisorDecision& d = rec_.decision;
  join_event(&rec_.event, d.event);

  // 4. Control, or the hold.
  const Gear engaged = fb.gear;
  if (!(d.drive && d.mode == Mode::kTeleop)) teleop_active_ = false;
  if (d.drive && d.mode == Mode::kTeleop && teleop_ctrl_) {
    // The operator's fractions: a speed, and a heading setpoint that turns at the asked yaw
    // rate (never more than teleop_max_lead_rad ahead of the yaw) and stays where it is when
    // the turn is let go.
    if (d.restart_controller || !teleop_active_) {  // entering TELEOP
      teleop_ctrl_->restart();
      teleop_heading_ = est.pose.yaw;
      teleop_active_ = true;
      teleop_turning_ = false;
    }
    const double wz = op_.turn * opt_.teleop_max_yaw_rate;
    const bool turning = std::abs(op_.turn) > 0.02;
    if (teleop_turning_ && !turning) {
      // Let go: hold the heading the vehicle reaches as its turn dies out, not the lead.
      teleop_heading_ = wrap_angle(est.pose.yaw + est.wz * 0.3);
    }
    teleop_turning_ = turning;
    teleop_heading_ = wrap_angle(teleop_heading_ + wz * dt);
    const double lead = wrap_angle(teleop_heading_ - est.pose.yaw);
    if (std::abs(lead) > opt_.teleop_max_lead_rad) {
      teleop_heading_ = wrap_angle(est.pose.yaw + std::copysign(opt_.teleop_max_lead_rad, lead));
    }
    control::ControlInput in;
    in.t = t;
    in.dt = dt;
    in.state = est;
    in.engaged_gear = engaged;
    in.map = obstacles_.map.get();
    in.setpoints.speed_mps = op_.drive * opt_.teleop_speed_limit_mps * hs.speed_factor;
    // The controllers take the heading of the direction of travel: backwards, the tail's.
    in.setpoints.heading = op_.drive < 0.0 ? wrap_angle(teleop_heading_ + kPi) : teleop_heading_;
    in.setpoints.curvature = std::abs(est.vx) > 0.5 ? wz / est.vx : 0.0;
    g.setpoints = in.setpoints;
    g.reference = Vec2(est.pose.x, est.pose.y);
    g.heading_error = wrap_angle(teleop_heading_ - est.pose.yaw);
    g.cross_track_m = 0.0;
    rec_.control = teleop_ctrl_->update(in);
    rec_.controller_ran = true;
  } else if (d.drive) {
    if (d.restart_controller) ctrl_->restart();
    control::ControlInput in;
    in.t = t;
    in.dt = dt;
    in.state = est;
    in.engaged_gear = engaged;
    // Holding a heading (tele-guidance) there is no path to track: not the last detour's.
    in.path = nav.follow_path ? &nav_->reference() : nullptr;
    in.path_revision = nav_->revision();
    in.progress = nav.follow_path ? &nav.progress : nullptr;
    in.map = obstacles_.map.get();
    in.setpoints = g.setpoints;
    {
      // The setpoint below the (derated) limit by the governor's margin: a controller asked
      // for more would be cut by the governor at every step, throttle full and off in turn.
      const double cap = std::max(
          0.0, kSemiAutonomousSpeedLimit * hs.speed_factor - 1.5 * opt_.governor_margin_mps);
      in.setpoints.speed_mps = std::clamp(in.setpoints.speed_mps, -cap, cap);
      g.setpoints.speed_mps = in.setpoints.speed_mps;
    }
    in.behavior = nav_->mission().behavior;
    rec_.control = ctrl_->update(in);
    rec_.controller_ran = true;
    join_event(&rec_.event, rec_.control.event);
  } else {
    rec_.control = control::ControlOutput::safe(engaged, control::ControlStatus::kSafeStop,
                                                std::string(to_string(d.mode)) + ": " + d.reason);
  }
  rec_.command = rec_.control.command;
  // The speed governor: the mode's limit holds whatever the controller asks. It looks ahead by
  // the acceleration (the estimate lags, and a throttle cut takes a moment).
  const double accel = std::isfinite(prev_vx_) && est.valid ? (est.vx - prev_vx_) / dt : 0.0;
  prev_vx_ = est.valid ? est.vx : NAN;
  accel_ += 0.3 * (accel - accel_);
  if (d.drive) {
    const double limit =
        (d.mode == Mode::kTeleop ? opt_.teleop_speed_limit_mps : kSemiAutonomousSpeedLimit) *
        hs.speed_factor;
    rec_.speed_limit_mps = limit;
    if (rec_.command.throttle > hs.throttle_ceiling) {
      rec_.command.throttle = hs.throttle_ceiling;
      rec_.governed = true;
    }
    const double v =
        std::abs(est.vx) + std::max(0.0, est.vx >= 0.0 ? accel_ : -accel_) * kGovernorLookaheadS;
    if (v > limit - opt_.governor_margin_mps && rec_.command.throttle > 0.0) {
      rec_.command.throttle = 0.0;
      rec_.governed = true;
    }
    // Brakes from just below the limit (a descent keeps the vehicle going with no throttle).
    const double brake_from = limit - 0.25 * opt_.governor_margin_mps;
    if (v > brake_from) {
      const double b = std::min(1.0, 0.15 + 2.0 * (v - brake_from));
      rec_.command.brake_l = std::max(rec_.command.brake_l, b);
      rec_.command.brake_r = std::max(rec_.command.brake_r, b);
      rec_.governed = true;
    }
  }
  dev_.dbw->send(rec_.command);
  return rec_;
}

}  // namespace vcm::app
