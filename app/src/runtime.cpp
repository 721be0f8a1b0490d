#include "vcm/app/runtime.hpp"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <vector>

#include "vcm/app/factories.hpp"
#include "vcm/app/log_writer.hpp"
#include "vcm/app/navigator.hpp"
#include "vcm/control/guidance.hpp"
#include "vcm/core/error.hpp"
#include "vcm/core/units.hpp"
#include "vcm/drivers/sim_backend.hpp"
#include "vcm/estimation/estimator.hpp"
#include "vcm/perception/pipeline.hpp"
#include "vcm/perception/scoring.hpp"
#include "vcm/sim/simulator.hpp"

namespace vcm::app {
namespace {

using Clock = std::chrono::steady_clock;

// --map perceived: the stereo pair at 5 Hz instead of the camera's 10 Hz (the laser stays at
// 10 Hz). Rendering a pair costs about 85 ms and matching it about 60 ms on this machine, so at
// 10 Hz a mission runs slower than real time; the laser alone marks an obstacle in one scan.
constexpr double kPerceivedStereoRateHz = 5.0;

void require_one_of(const std::string& flag, const std::string& v,
                    const std::vector<std::string>& valid, const std::vector<std::string>& built) {
  auto in = [](const std::string& x, const std::vector<std::string>& set) {
    for (const auto& s : set) {
      if (s == x) return true;
    }
    return false;
  };
  auto join = [](const std::vector<std::string>& set) {
    std::string out;
    for (const auto& s : set) out += (out.empty() ? "" : "|") + s;
    return out;
  };
  if (!in(v, valid)) {
    throw ConfigError(flag + " " + v + ": unknown value (expected " + join(valid) + ")");
  }
  if (!in(v, built)) {
    throw NotBuiltError(flag + " " + v +
                        " is not built yet (available in this build: " + join(built) + ")");
  }
}

}  // namespace

void RunOptions::validate() const {
  require_one_of("--controller", controller, controller_names(), built_controller_names());
  require_one_of("--estimator", estimator, estimator_names(), built_estimator_names());
  require_one_of("--map", map, {"truth", "perceived"}, {"truth", "perceived"});
  require_one_of("--solver", solver, {"ipopt", "nlopt"}, {"ipopt", "nlopt"});
  if (control_rate_hz &&
      !(std::isfinite(*control_rate_hz) && *control_rate_hz >= 1.0 && *control_rate_hz <= 1000.0)) {
    throw ConfigError("control_rate_hz must be in [1, 1000] Hz");
  }
  if (!(std::isfinite(physics_dt_s) && physics_dt_s > 0.0 && physics_dt_s <= 0.01)) {
    throw ConfigError("physics_dt_s must be in (0, 0.01] s");
  }
}

RunOptions default_run_options() {
  return RunOptions{};
}

Summary run_mission(const Scenario& sc, const RunOptions& opt) {
  opt.validate();
  const auto wall0 = Clock::now();
  const uint64_t seed = opt.seed.value_or(sc.seed);

  // The mission polyline (start, then the waypoints): scores `path` missions' waypoints.
  Path mission_path;
  mission_path.points.emplace_back(sc.start.x, sc.start.y);
  for (const Vec2& w : sc.mission.waypoints) mission_path.points.push_back(w);
  control::GuidanceOptions gopt;
  gopt.cruise_speed_mps = sc.mission.speed_mps;
  gopt.goal_tolerance_m = sc.mission.goal_tolerance_m;
  gopt.visit_vertices = sc.mission.behavior == Behavior::kWaypoints;
  const bool tele = sc.mission.behavior == Behavior::kTeleguide;
  std::unique_ptr<control::PathGuidance> mission_scorer, scorer;
  try {
    if (!tele) mission_scorer = std::make_unique<control::PathGuidance>(mission_path, gopt);
  } catch (const std::invalid_argument& e) {
    throw ConfigError(sc.source + ": mission.waypoints: " + e.what());
  }
  NavigatorOptions nopt;
  nopt.robot_radius_m = std::hypot(0.5 * sc.vehicle.length_m, 0.5 * sc.vehicle.width_m);
  Navigator navigator(sc, gopt, nopt);
  // Waypoints scored: all of them, the goal alone for point seeking.
  std::vector<Vec2> score_wps = sc.mission.waypoints;
  if (sc.mission.behavior == Behavior::kPoint) score_wps = {sc.mission.waypoints.back()};

  sim::SimulatorOptions so;
  so.physics_dt_s = opt.physics_dt_s;
  so.seed = seed;
  so.encoders = sc.encoders;
  so.gnss = sc.gnss;
  so.imu = sc.imu;
  const bool perceived = opt.map == "perceived";
  if (perceived) {
    so.laser_enabled = true;
    so.stereo_enabled = true;
    so.stereo.rate_hz = kPerceivedStereoRateHz;
  }
  sim::Simulator simulator(sc.world, sc.vehicle, so, sc.start);
  drivers::SimDevices dev = drivers::make_sim_devices(simulator);
  std::unique_ptr<estimation::Estimator> estimator_ptr = make_estimator(opt, sc, simulator);
  estimation::Estimator& estimator = *estimator_ptr;
  std::unique_ptr<control::Controller> controller = make_controller(opt, sc);

  // --map truth: the simulator's static obstacles, and the moving ones at their true positions
  // and velocities (an oracle standing in for perception).
  auto truth_map = std::make_shared<GridMap>(simulator.world().static_obstacle_map(0.5));
  truth_map->compute_distance_field();
  ObstacleSnapshot obstacles;
  obstacles.map = truth_map;
  // --map perceived: the laser and the stereo pair into the pipeline's grid; the navigator and
  // the controllers read that grid (moving obstacles appear in it and are planned around), and
  // the navigator also yields to the moving obstacles that thread C tracks. Before the first
  // snapshot: the pipeline's all-unknown grid (the sensors sample at the start time, so the
  // first snapshot exists at the first control step).
  std::unique_ptr<perception::Pipeline> pipe;
  std::vector<LaserScan> scan_buf;
  std::vector<StereoFrame> stereo_buf;
  uint64_t scored_fused = 0;
  double prec_sum = 0.0, rec_sum = 0.0;
  int prec_n = 0, rec_n = 0;
  if (perceived) {
    if (!dev.laser || !dev.stereo) throw std::logic_error("perceived map without the sensors");
    pipe = std::make_unique<perception::Pipeline>(perception::PipelineOptions{}, sc.world.size_m);
    obstacles.map = pipe->latest();
  }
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

  const double rate = opt.control_rate_hz.value_or(sc.control_rate_hz);
  if (opt.physics_dt_s > 1.0 / rate) {
    throw ConfigError("physics_dt_s must not exceed the control period 1/control_rate_hz");
  }
  const double dt = 1.0 / rate;
  const long steps_max = static_cast<long>(std::ceil(sc.duration_s * rate - 1e-9));
  std::vector<EncoderReading> enc_buf;
  std::vector<GnssFix> gnss_buf;
  std::vector<ImuReading> imu_buf;
  std::vector<double> ctrl_ms;
  ctrl_ms.reserve(static_cast<size_t>(steps_max) + 1);
  Rms xt_rms, head_rms, speed_rms, est_pos_rms, est_head_rms, est_slip_rms;
  double xt_max = 0.0, min_clear = std::numeric_limits<double>::infinity();
  bool in_contact = false;
  size_t next_wp = 0;  // truth-scored waypoint progress
  control::ControlStatus prev_status = control::ControlStatus::kOk;
  const bool score_estimate = opt.estimator != "truth";
  double next_progress = 0.0;
  std::string reason;
  bool completed = false;
  bool est_recovering = false;  // reset after a loss, stopped until the estimate is valid again

  for (long k = 0;; ++k) {
    const double t = k * dt;
    // 1. Sensors -> estimator.
    enc_buf.clear();
    gnss_buf.clear();
    imu_buf.clear();
    dev.encoders->read(&enc_buf);
    dev.gnss->read(&gnss_buf);
    dev.imu->read(&imu_buf);
    for (const auto& m : enc_buf) estimator.add(m);
    for (const auto& m : gnss_buf) estimator.add(m);
    for (const auto& m : imu_buf) estimator.add(m);
    estimator.update(t);
    // A lost estimate stops the vehicle (step 4) and the filter starts over from the next good
    // GNSS fix; once per loss, so a sensor that stays stale keeps it stopped, not resetting.
    std::string est_event;
    if (estimator.status() == estimation::EstimatorStatus::kLost && !est_recovering) {
      est_event = "estimate lost (" + estimator.status_reason() +
                  "): stopping; re-initialising from the next GNSS fix";
      estimator.reset();
      if (pipe) pipe->reset_tracks();  // their positions are in the lost estimate's frame
      est_recovering = true;
    } else if (est_recovering && estimator.estimate().valid) {
      est_event = "estimate re-initialised from GNSS: going on";
      est_recovering = false;
    }
    const VehicleState est = estimator.estimate();
    const sim::PlantState& tr = simulator.truth();

    // 2. Behaviour and guidance on the estimate.
    obstacles.moving.clear();
    if (pipe) {
      // The frames of this control step with the estimate (deterministic: fused before the
      // navigator runs). Without a valid estimate the frames are not pushed.
      scan_buf.clear();
      stereo_buf.clear();
      dev.laser->read(&scan_buf);
      dev.stereo->read(&stereo_buf);
      if (est.valid) {
        for (auto& f : scan_buf) pipe->push(std::move(f), est.pose);
        for (auto& f : stereo_buf) pipe->push(std::move(f), est.pose);
      }
      pipe->wait();
      if (pipe->fused() != scored_fused) {
        scored_fused = pipe->fused();
        // The pipeline's immutable snapshot itself, shared (no copy): unknown cells stay unknown;
        // its distance field (for the MPC) counts them as free, and so does the navigator.
        const std::shared_ptr<const GridMap> snap = pipe->latest();
        obstacles.map = snap;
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
      // The tracked moving obstacles, predicted to now (none while no frames are fused for
      // longer than the tracker's max_age_s, e.g. without a valid estimate).
      for (const perception::Track& m : pipe->moving(t)) {
        obstacles.moving.push_back({m.position, m.velocity, m.radius_m});
      }
    } else {
      for (size_t i = 0; i < sc.world.moving.size(); ++i) {
        obstacles.moving.push_back({simulator.world().moving_position(i, t),
                                    simulator.world().moving_velocity(i, t),
                                    sc.world.moving[i].radius_m});
      }
    }
    NavOutput nav;
    control::GuidanceOutput& g = nav.guidance;
    if (est.valid) nav = navigator.update(t, est, obstacles);
    if (nav.path_changed || (!scorer && !navigator.reference().empty())) {
      scorer = std::make_unique<control::PathGuidance>(navigator.reference(), gopt);
    }

    // 3. Scoring against the truth.
    control::GuidanceOutput ref;
    if (scorer) ref = scorer->update(tr.pose, tr.vx);
    if (tele && nav.hint_heading) ref.heading_error = wrap_angle(*nav.hint_heading - tr.pose.yaw);
    const control::GuidanceOutput mref =
        mission_scorer ? mission_scorer->update(tr.pose, tr.vx) : control::GuidanceOutput{};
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
    if (goals_done && (!tele || nav.state == NavState::kDone)) {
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

    // 4. Control.
    control::ControlInput in;
    in.t = t;
    in.dt = dt;
    in.state = est;
    in.engaged_gear = dev.dbw->feedback().gear;
    in.path = &navigator.reference();
    in.map = obstacles.map.get();
    in.setpoints = g.setpoints;
    LogRow row;
    row.event = nav.event;
    if (!est_event.empty()) row.event += (row.event.empty() ? "" : "; ") + est_event;
    const auto c0 = Clock::now();
    control::ControlOutput out = controller->update(in);
    const double ms = std::chrono::duration<double, std::milli>(Clock::now() - c0).count();
    ctrl_ms.push_back(ms);
    if (estimator.status() == estimation::EstimatorStatus::kLost || est_recovering) {
      out.command = DbwCommand::safe_stop(in.engaged_gear);
      out.status = control::ControlStatus::kSafeStop;
      out.reason = (est_recovering ? "estimate re-initialising: " : "estimate lost: ") +
                   estimator.status_reason();
    }
    if (!out.command.valid()) {
      ++sum.exceptions;
      out.reason = "controller " + controller->name() + " returned an invalid command";
      out.command = DbwCommand::safe_stop(in.engaged_gear);
      out.status = control::ControlStatus::kSafeStop;
    }
    if (out.status == control::ControlStatus::kFallback) ++sum.fallbacks;
    // An EXCEPTION counts once per episode, not once per control step.
    if (out.status == control::ControlStatus::kException && prev_status != out.status) {
      ++sum.exceptions;
    }
    if (out.status != prev_status || (out.status != control::ControlStatus::kOk &&
                                      out.status != control::ControlStatus::kStopped)) {
      if (!out.reason.empty()) row.event += (row.event.empty() ? "" : "; ") + out.reason;
    }
    prev_status = out.status;
    dev.dbw->send(out.command);

    // 4. Metrics and the log row.
    const bool active = reason.empty() || completed;
    if (active) {
      if (!tele) {
        xt_rms.add(ref.cross_track_m);
        xt_max = std::max(xt_max, std::abs(ref.cross_track_m));
      }
      head_rms.add(rad_to_deg(ref.heading_error));
      speed_rms.add(g.setpoints.speed_mps - tr.vx);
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
      row.throttle = out.command.throttle;
      row.brake_l = out.command.brake_l;
      row.brake_r = out.command.brake_r;
      row.gear = static_cast<int>(out.command.gear);
      row.ref_x = ref.reference.x();
      row.ref_y = ref.reference.y();
      row.cross_track = ref.cross_track_m;
      row.heading_err = ref.heading_error;
      row.speed_sp = g.setpoints.speed_mps;
      row.ctrl_ms = ms;
      row.vy = tr.vy;
      row.roll = tr.roll;
      row.pitch = tr.pitch;
      row.v_l = tr.v_l;
      row.v_r = tr.v_r;
      row.clearance = clearance;
      row.gear_engaged = static_cast<int>(tr.gear);
      row.ctrl_status = control::to_string(out.status);
      if (!reason.empty()) row.event += (row.event.empty() ? "" : "; ") + ("end: " + reason);
      log->write(row);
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
  sum.completed = completed;
  sum.reason = reason;
  sum.sim_time_s = simulator.now();
  sum.waypoints_reached = static_cast<int>(next_wp);
  sum.cross_track_rms_m = xt_rms.value();
  if (xt_rms.count() > 0) sum.cross_track_max_m = xt_max;
  sum.heading_rms_deg = head_rms.value();
  sum.speed_rms_mps = speed_rms.value();
  if (std::isfinite(min_clear)) sum.min_clearance_m = min_clear;
  sum.est_position_rms_m = est_pos_rms.value();
  sum.est_heading_rms_deg = est_head_rms.value();
  sum.est_slip_rms = est_slip_rms.value();
  sum.ctrl_ms_p50 = percentile(ctrl_ms, 50.0);
  sum.ctrl_ms_p99 = percentile(ctrl_ms, 99.0);
  sum.ctrl_ms_max = percentile(ctrl_ms, 100.0);
  if (pipe) {
    if (prec_n > 0) sum.perception_precision = prec_sum / prec_n;
    if (rec_n > 0) sum.perception_recall = rec_sum / rec_n;
    const std::vector<double> pair_ms = pipe->pair_ms();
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
