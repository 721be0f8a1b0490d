#include "vcm/app/runtime.hpp"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <vector>

#include "vcm/app/autonomy.hpp"
#include "vcm/app/controller_selector.hpp"
#include "vcm/app/factories.hpp"
#include "vcm/app/log_writer.hpp"
#include "vcm/core/error.hpp"
#include "vcm/core/events.hpp"
#include "vcm/core/path_tracker.hpp"
#include "vcm/core/units.hpp"
#include "vcm/drivers/sim_backend.hpp"
#include "vcm/perception/pipeline.hpp"
#include "vcm/perception/scoring.hpp"
#include "vcm/sim/simulator.hpp"

namespace vcm::app {
namespace {

using Clock = std::chrono::steady_clock;

// --map perceived: the stereo pair at 5 Hz instead of the camera's 10 Hz (the laser stays at
// 10 Hz): half the stereo work for every simulated second, and the laser alone marks an obstacle
// in one scan.
constexpr double kPerceivedStereoRateHz = 5.0;

}  // namespace

void RunOptions::validate() const {
  require_name("--controller", controller, controller_names(), built_controller_names());
  require_name("--estimator", estimator, estimator_names(), built_estimator_names());
  require_name("--map", map, {"truth", "perceived"}, {"truth", "perceived"});
  require_name("--solver", solver, {"ipopt", "nlopt"}, {"ipopt", "nlopt"});
  if (control_rate_hz &&
      !(std::isfinite(*control_rate_hz) && *control_rate_hz >= 1.0 && *control_rate_hz <= 1000.0)) {
    throw ConfigError("control_rate_hz must be in [1, 1000] Hz");
  }
  if (!(std::isfinite(physics_dt_s) && physics_dt_s > 0.0 && physics_dt_s <= 0.01)) {
    throw ConfigError("physics_dt_s must be in (0, 0.01] s");
  }
  record.validate();
}

RunOptions default_run_options() {
  return RunOptions{};
}

Summary run_mission(const Scenario& sc, const RunOptions& opt) {
  opt.validate();
  const auto wall0 = Clock::now();
  const uint64_t seed = opt.seed.value_or(sc.seed);

  // Scoring: the mission polyline (start, then the waypoints) scores `path` missions' waypoints.
  const bool tele = sc.mission.behavior == Behavior::kTeleguide;
  control::GuidanceOptions gopt;
  gopt.cruise_speed_mps = sc.mission.speed_mps;
  gopt.goal_tolerance_m = sc.mission.goal_tolerance_m;
  gopt.visit_vertices = sc.mission.behavior == Behavior::kWaypoints;
  const PathTrackerOptions topt = gopt.tracker_options();
  std::unique_ptr<PathTracker> mission_scorer, scorer;
  if (!tele) {
    Path mission_path;
    mission_path.points.emplace_back(sc.start.x, sc.start.y);
    for (const Vec2& w : sc.mission.waypoints) mission_path.points.push_back(w);
    try {
      mission_scorer = std::make_unique<PathTracker>(mission_path, topt, "PathGuidance");
    } catch (const std::invalid_argument& e) {
      throw ConfigError(sc.source + ": mission.waypoints: " + e.what());
    }
  }
  // Waypoints scored: all of them, the goal alone for point seeking.
  std::vector<Vec2> score_wps = sc.mission.waypoints;
  if (sc.mission.behavior == Behavior::kPoint) score_wps = {sc.mission.waypoints.back()};

  const double rate = opt.control_rate_hz.value_or(sc.control_rate_hz);
  // The rate itself is checked by AutonomyOptions::validate() (same message).
  if (opt.physics_dt_s > 1.0 / rate) {
    throw ConfigError("physics_dt_s must not exceed the control period 1/control_rate_hz");
  }

  // The simulated vehicle and its `sim` devices.
  sim::SimulatorOptions so;
  so.physics_dt_s = opt.physics_dt_s;
  so.seed = seed;
  so.encoders = sc.encoders;
  so.gnss = sc.gnss;
  so.imu = sc.imu;
  so.ambient_c = sc.world.ambient_c;
  so.thermal_initial = sc.thermal_initial;
  const bool perceived = opt.map == "perceived";
  if (perceived || opt.laser_odometry) so.laser_enabled = true;
  if (perceived) {
    so.stereo_enabled = true;
    so.stereo.rate_hz = kPerceivedStereoRateHz;
  }
  sim::Simulator simulator(sc.world, sc.vehicle, so, sc.start);
  drivers::SimDevices dev = drivers::make_sim_devices(simulator);
  if (perceived && (!dev.laser || !dev.stereo)) {
    throw std::logic_error("perceived map without the sensors");
  }

  // The vehicle-side runtime on those devices.
  AutonomyOptions ao;
  ao.controller = opt.controller;
  ao.solver = opt.solver;
  ao.estimator = opt.estimator == "truth" ? "slip" : opt.estimator;
  ao.estimator_config = opt.estimator_config;
  ao.laser_odometry = opt.laser_odometry;
  ao.map = perceived ? MapSource::kPerceived : MapSource::kExternal;
  ao.map_size_m = sc.world.size_m;
  ao.control_rate_hz = rate;
  ao.guidance = gopt;
  ao.health_config = opt.health_config;
  Devices devices{dev.dbw.get(),   dev.encoders.get(), dev.gnss.get(),  dev.imu.get(),
                  dev.laser.get(), dev.stereo.get(),   dev.health.get()};
  const VehicleDescription vehicle = describe(sc.vehicle, sc.name, sc.gnss);
  std::unique_ptr<StepRecorder> recorder;
  if (!opt.record.path.empty()) {
    AutonomyOptions md = ao;
    md.estimator = opt.estimator;  // "truth" stays truth: replay refuses it
    recorder = std::make_unique<StepRecorder>(
        opt.record,
        recording_metadata("sim", sc.name, vehicle, *dev.encoders, sc.mission, sc.start, md));
    recorder->recorder().channel("/vcm/truth", "vcm.Truth");  // there from the start
    devices = recorder->wrap(devices);
  }
  std::unique_ptr<Autonomy> autonomy;
  try {
    autonomy = std::make_unique<Autonomy>(
        devices, vehicle, sc.mission, sc.start, ao,
        opt.estimator == "truth" ? make_truth_oracle(simulator) : nullptr);
  } catch (const std::invalid_argument& e) {
    throw ConfigError(sc.source + ": " + e.what());
  }

  // --map truth: the simulator's static obstacles, and the moving ones at their true positions
  // and velocities (an oracle standing in for perception).
  auto truth_map = std::make_shared<GridMap>(simulator.world().static_obstacle_map(0.5));
  truth_map->compute_distance_field();
  std::shared_ptr<const GridMap> scored_map;
  double prec_sum = 0.0, rec_sum = 0.0;
  int prec_n = 0, rec_n = 0;
  const sim::Footprint footprint = simulator.plant().footprint();

  std::unique_ptr<LogWriter> log;
  if (!opt.out_dir.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(opt.out_dir, ec);
    if (ec) throw std::runtime_error(opt.out_dir + ": cannot create folder: " + ec.message());
    log = std::make_unique<LogWriter>(opt.out_dir + "/log.csv");
  }

  Summary sum;
  sum.scenario = sc.name;
  sum.controller = opt.controller;
  if (opt.controller == "mpc") sum.solver = opt.solver;
  sum.estimator = opt.estimator;
  sum.seed = seed;
  sum.waypoints_total = static_cast<int>(score_wps.size());

  const double dt = 1.0 / rate;
  const long steps_max = static_cast<long>(std::ceil(sc.duration_s * rate - 1e-9));
  std::vector<double> ctrl_ms;
  ctrl_ms.reserve(static_cast<size_t>(steps_max) + 1);
  Rms xt_rms, head_rms, speed_rms, est_pos_rms, est_head_rms, est_slip_rms;
  SpeedTracking speed_tracking;
  double xt_max = 0.0, min_clear = std::numeric_limits<double>::infinity();
  bool in_contact = false;
  size_t next_wp = 0;  // truth-scored waypoint progress
  control::ControlStatus prev_status = control::ControlStatus::kOk;
  const bool score_estimate = opt.estimator != "truth";
  double next_progress = 0.0;
  std::string reason;
  bool completed = false;

  for (long k = 0;; ++k) {
    const double t = k * dt;
    if (!perceived) {
      planning::ObstacleSnapshot obstacles;
      obstacles.map = truth_map;
      for (size_t i = 0; i < sc.world.moving.size(); ++i) {
        obstacles.moving.push_back({simulator.world().moving_position(i, t),
                                    simulator.world().moving_velocity(i, t),
                                    sc.world.moving[i].radius_m});
      }
      autonomy->set_obstacles(std::move(obstacles));
    }
    // 1. The vehicle-side step: read, estimate, behave, supervise, control, send.
    if (recorder) recorder->begin_step(t);
    const StepRecord& r = autonomy->step(t);
    const sim::PlantState& tr = simulator.truth();
    const VehicleState& est = r.estimate;
    const control::ControlOutput& out = r.control;

    // 2. Scoring against the truth.
    if (perceived) {
      // The snapshot the behaviours saw this step (the pipeline itself may be fusing the next
      // frames meanwhile).
      const std::shared_ptr<const GridMap>& snap = autonomy->obstacles().map;
      if (snap != scored_map) {
        scored_map = snap;
        // Score against the truth: static obstacles plus the moving ones at t.
        GridMap truth = *truth_map;
        for (size_t i = 0; i < sc.world.moving.size(); ++i) {
          truth.fill_disk(simulator.world().moving_position(i, t), sc.world.moving[i].radius_m);
        }
        const perception::GridScore gs =
            perception::score_grid(*snap, truth, Vec2(tr.pose.x, tr.pose.y));
        if (std::isfinite(gs.precision)) {
          prec_sum += gs.precision;
          ++prec_n;
        }
        if (std::isfinite(gs.recall)) {
          rec_sum += gs.recall;
          ++rec_n;
        }
      }
    }
    const Path& reference = autonomy->navigator().reference();
    if (r.nav.path_changed || (!scorer && !reference.empty())) {
      scorer = std::make_unique<PathTracker>(reference, topt, "PathGuidance");
    }
    PathProgress ref;
    if (scorer) ref = scorer->update(tr.pose);
    if (tele && r.nav.hint_heading)
      ref.heading_error = wrap_angle(*r.nav.hint_heading - tr.pose.yaw);
    const PathProgress mref = mission_scorer ? mission_scorer->update(tr.pose) : PathProgress{};
    const double clearance = simulator.world().clearance(tr.pose, footprint, t);
    if (clearance <= 0.0 && !in_contact) ++sum.collisions;
    in_contact = clearance <= 0.0;
    min_clear = std::min(min_clear, clearance);
    const Vec2 tp(tr.pose.x, tr.pose.y);
    while (next_wp < score_wps.size()) {
      const bool near = (tp - score_wps[next_wp]).norm() <= sc.mission.goal_tolerance_m;
      // Path following may cut an intermediate corner: it counts once the reference passes it.
      const bool passed = sc.mission.behavior == Behavior::kPath &&
                          next_wp + 1 < score_wps.size() && mref.segment > next_wp;
      if (!(near || passed)) break;
      ++next_wp;
    }
    const bool goals_done = next_wp == score_wps.size();
    if (goals_done && (!tele || r.nav.state == planning::NavState::kDone)) {
      completed = true;
      reason = tele ? "hints done" : "goal reached";
    } else if (!simulator.world().contains(tp)) {
      reason = "left the world";
    } else if (k >= steps_max) {
      char buf[160];
      if (goals_done) {
        std::snprintf(buf, sizeof buf, "timeout after %.1f s", sc.duration_s);
      } else {
        std::snprintf(buf, sizeof buf, "timeout after %.1f s, %.1f m from the next waypoint",
                      sc.duration_s, (tp - score_wps[next_wp]).norm());
      }
      reason = buf;
    }

    // 3. The controller's statuses and the step's events.
    std::string event = r.event;
    if (r.controller_ran) ctrl_ms.push_back(out.time_ms);  // a held step runs no controller
    if (out.status == control::ControlStatus::kFallback) ++sum.fallbacks;
    // An EXCEPTION counts once per episode, not once per control step.
    if (out.status == control::ControlStatus::kException && prev_status != out.status) {
      ++sum.exceptions;
    }
    if (out.status != prev_status || (out.status != control::ControlStatus::kOk &&
                                      out.status != control::ControlStatus::kStopped)) {
      join_event(&event, out.reason);
    }
    prev_status = out.status;

    // 4. Metrics and the log row.
    const bool active = reason.empty() || completed;
    const control::Setpoints& sp = r.guidance.setpoints;
    if (active) {
      if (!tele) {
        xt_rms.add(ref.cross_track_m);
        xt_max = std::max(xt_max, std::abs(ref.cross_track_m));
      }
      head_rms.add(rad_to_deg(ref.heading_error));
      speed_rms.add(sp.speed_mps - tr.vx);
      // Only while the vehicle is driven: a hold stands at guidance's (stale) setpoint.
      if (drives(r.decision.mode)) speed_tracking.add(sp.speed_mps, tr.vx);
      if (score_estimate && est.valid) {
        est_pos_rms.add(std::hypot(est.pose.x - tr.pose.x, est.pose.y - tr.pose.y));
        est_head_rms.add(rad_to_deg(wrap_angle(est.pose.yaw - tr.pose.yaw)));
        if (std::abs(tr.vx) > 1.0) {
          est_slip_rms.add(est.slip_l - tr.slip_l);
          est_slip_rms.add(est.slip_r - tr.slip_r);
        }
      }
    }
    if (log) {
      LogRow row;
      row.t = t;
      row.x = tr.pose.x;
      row.y = tr.pose.y;
      row.yaw = tr.pose.yaw;
      row.vx = tr.vx;
      row.wz = tr.wz;
      row.slip_l = tr.slip_l;
      row.slip_r = tr.slip_r;
      row.est_x = est.pose.x;
      row.est_y = est.pose.y;
      row.est_yaw = est.pose.yaw;
      row.est_slip_l = est.slip_l;
      row.est_slip_r = est.slip_r;
      row.throttle = r.command.throttle;
      row.brake_l = r.command.brake_l;
      row.brake_r = r.command.brake_r;
      row.gear = static_cast<int>(r.command.gear);
      row.ref_x = ref.reference.x();
      row.ref_y = ref.reference.y();
      row.cross_track = ref.cross_track_m;
      row.heading_err = ref.heading_error;
      row.speed_sp = sp.speed_mps;
      row.ctrl_ms = out.time_ms;
      row.vy = tr.vy;
      row.roll = tr.roll;
      row.pitch = tr.pitch;
      row.v_l = tr.v_l;
      row.v_r = tr.v_r;
      row.clearance = clearance;
      row.est_sigma = est.position_sigma_m;
      row.est_pose_cov = est.pose_cov;
      row.gear_engaged = static_cast<int>(tr.gear);
      row.ctrl_status = control::to_string(out.status);
      row.mode = to_string(r.decision.mode);
      row.speed_factor = r.speed_factor;
      row.throttle_ceiling = r.throttle_ceiling;
      const HealthStatus& hs = autonomy->health().status();
      row.temp_coolant = hs[HealthSensor::kCoolant].temp_c;
      row.temp_trans_oil = hs[HealthSensor::kTransOil].temp_c;
      row.temp_brake_l = hs[HealthSensor::kBrakeL].temp_c;
      row.temp_brake_r = hs[HealthSensor::kBrakeR].temp_c;
      row.temp_electronics = hs[HealthSensor::kElectronics].temp_c;
      row.event = event;
      if (!reason.empty()) join_event(&row.event, "end: " + reason);
      log->write(row);
    }
    if (recorder) {
      std::string ev = event;
      if (!reason.empty()) join_event(&ev, "end: " + reason);
      recorder->end_step(r, *autonomy, ev);
      recorder->write_truth(t, truth_state(tr), active && score_estimate);
    }
    if (!reason.empty()) break;
    if (opt.progress && t >= next_progress) {
      opt.progress(t, sc.duration_s);
      next_progress += 1.0;
    }

    // 5. Physics until the next control step.
    const double x0 = tr.pose.x, y0 = tr.pose.y;
    simulator.advance(dt);
    sum.distance_m += std::hypot(simulator.truth().pose.x - x0, simulator.truth().pose.y - y0);
  }

  if (log) log->close();
  if (recorder) recorder->close();
  sum.completed = completed;
  sum.reason = reason;
  sum.sim_time_s = simulator.now();
  sum.waypoints_reached = static_cast<int>(next_wp);
  sum.cross_track_rms_m = xt_rms.value();
  if (xt_rms.count() > 0) sum.cross_track_max_m = xt_max;
  sum.heading_rms_deg = head_rms.value();
  sum.speed_rms_mps = speed_rms.value();
  sum.speed_ratio_mean = speed_tracking.ratio_mean();
  sum.overspeed_share = speed_tracking.overspeed_share();
  if (std::isfinite(min_clear)) sum.min_clearance_m = min_clear;
  sum.est_position_rms_m = est_pos_rms.value();
  sum.est_heading_rms_deg = est_head_rms.value();
  sum.est_slip_rms = est_slip_rms.value();
  sum.ctrl_ms_p50 = percentile(ctrl_ms, 50.0);
  sum.ctrl_ms_p99 = percentile(ctrl_ms, 99.0);
  sum.ctrl_ms_max = percentile(ctrl_ms, 100.0);
  sum.holds = autonomy->supervisor().holds();
  sum.derating_s = autonomy->health().derating_s();
  sum.health_stops = autonomy->health().stops();
  if (const auto* sel = dynamic_cast<const SwitchingController*>(&autonomy->controller())) {
    sum.switches = sel->switches();
    double total = 0.0, mpc = 0.0;
    for (const auto& [name, s] : sel->drive_time_s()) {
      total += s;
      if (name.rfind("mpc:", 0) == 0) mpc += s;
    }
    if (total > 0.0) sum.auto_mpc_share = mpc / total;
  }
  if (const Autonomy::OdometryCounts* oc = autonomy->laser_odometry_counts()) {
    sum.laser_odometry_ok = oc->ok;
    sum.laser_odometry_degenerate = oc->degenerate;
    sum.laser_odometry_failed = oc->failed;
  }
  if (perceived) {
    if (prec_n > 0) sum.perception_precision = prec_sum / prec_n;
    if (rec_n > 0) sum.perception_recall = rec_sum / rec_n;
    const std::vector<double> pair_ms = autonomy->perception()->pair_ms();
    sum.perception_ms_p50 = percentile(pair_ms, 50.0);
    sum.perception_ms_p99 = percentile(pair_ms, 99.0);
  }
  sum.wall_time_s = std::chrono::duration<double>(Clock::now() - wall0).count();
  if (!opt.out_dir.empty()) {
    const std::string p = opt.out_dir + "/summary.json";
    std::ofstream f(p, std::ios::binary);
    f << summary_to_json(sum);
    if (!f) throw std::runtime_error(p + ": write error");
  }
  return sum;
}

}  // namespace vcm::app
