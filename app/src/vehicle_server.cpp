#include "vcm/app/vehicle_server.hpp"

#include "stall_log_json.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "vcm/app/factories.hpp"
#include "vcm/app/recording.hpp"
#include "vcm/app/vehicle.hpp"
#include "vcm/core/error.hpp"
#include "vcm/core/events.hpp"
#include "vcm/core/path_tracker.hpp"
#include "vcm/core/units.hpp"
#include "vcm/core/validate.hpp"
#include "vcm/drivers/device_frames.hpp"
#include "vcm/drivers/payload_wire.hpp"
#include "vcm/drivers/recording.hpp"
#include "vcm/drivers/sensor_stream.hpp"
#include "vcm/drivers/sim_payloads.hpp"
#include "vcm/drivers/wire_devices.hpp"
#include "vcm/planning/map_io.hpp"
#include "vcm/sim/simulator.hpp"

namespace vcm::app {
namespace {

using Clock = std::chrono::steady_clock;
namespace dbw = drivers::dbw;

// The stereo pair at 5 Hz, as `vcm sim --map perceived` renders it.
constexpr double kStereoRateHz = 5.0;
constexpr double kRowPeriodS = 0.01;  // vehicle.csv

drivers::dbw::DriverInput driver_at(const std::vector<PedalPress>& presses, double t) {
  dbw::DriverInput in;
  for (const PedalPress& p : presses) {
    if (t < p.t || t >= p.t + p.duration_s) continue;
    if (p.pedal == "throttle") in.throttle = std::max(in.throttle, p.level);
    if (p.pedal == "brake" || p.pedal == "brake_l") in.brake_l = std::max(in.brake_l, p.level);
    if (p.pedal == "brake" || p.pedal == "brake_r") in.brake_r = std::max(in.brake_r, p.level);
  }
  return in;
}

}  // namespace

void VehicleServerOptions::validate() const {
  try {
    const check::Fields f("VehicleServerOptions");
    f.require(check::in_range(physics_dt_s, 1e-4, 0.005), "physics_dt_s",
              "must be in [0.0001, 0.005] s");
    f.require(check::positive(end_standstill_s), "end_standstill_s", "must be > 0");
    f.require(can.empty() || can.rfind("can://", 0) == 0, "can", "must be can://IFACE");
    unit.validate();
    nmea.validate();
  } catch (const std::invalid_argument& e) {
    throw ConfigError(e.what());
  }
  if (!record.path.empty()) record.validate();
}

std::string vehicle_summary_json(const VehicleSummary& v) {
  // The keys of vcm sim, then this side's; what only the module knows is null.
  nlohmann::ordered_json j = nlohmann::ordered_json::parse(summary_to_json(v.base));
  for (const char* k :
       {"controller", "solver", "estimator", "speed_rms_mps", "est_position_rms_m",
        "est_heading_rms_deg", "est_slip_rms", "ctrl_ms_p50", "ctrl_ms_p99", "ctrl_ms_max",
        "fallbacks", "exceptions", "holds", "speed_ratio_mean", "overspeed_share"}) {
    j[k] = nullptr;
  }
  j["watchdog_trips"] = v.watchdog_trips;
  j["frames_rejected"] = v.frames_rejected;
  j["dbw_faults"] = v.dbw_faults;
  j["overrides"] = v.overrides;
  j["enables"] = v.enables;
  j["commands_applied"] = v.commands_applied;
  j["resyncs"] = v.resyncs;
  j["stream_dropped"] = v.stream_dropped;
  j["nmea_dropped"] = v.nmea_dropped;
  j["loop_gap_ms_max"] = v.loop_gap_ms_max;
  j["loop_gap_max_t_s"] = v.loop_gap_max_t_s;
  j["clock_origin_s"] = v.clock_origin_s;
  put_stalls(v.stalls, &j);
  // The health monitor runs in the module (vcm drive: drive.json), not in this process.
  j["derating_s"] = nullptr;
  j["health_stops"] = nullptr;
  nlohmann::ordered_json tm = nlohmann::ordered_json::object();
  for (size_t i = 0; i < kHealthSensorCount; ++i) {
    const double c = v.temp_max_c[i];
    tm[to_string(static_cast<HealthSensor>(i))] =
        std::isfinite(c) ? nlohmann::ordered_json(c) : nlohmann::ordered_json(nullptr);
  }
  j["temp_max_c"] = tm;
  return j.dump(2) + "\n";
}

VehicleSummary run_vehicle(const Scenario& sc, const VehicleServerOptions& opt) {
  opt.validate();
  const auto setup0 = Clock::now();
  const uint64_t seed = opt.seed.value_or(sc.seed);

  // Scoring against the mission polyline.
  const bool tele = sc.mission.behavior == Behavior::kTeleguide;
  std::unique_ptr<PathTracker> scorer;
  if (!tele) {
    Path p;
    p.points.emplace_back(sc.start.x, sc.start.y);
    for (const Vec2& w : sc.mission.waypoints) p.points.push_back(w);
    PathTrackerOptions topt;
    topt.goal_tolerance_m = sc.mission.goal_tolerance_m;
    topt.visit_vertices = sc.mission.behavior == Behavior::kWaypoints;
    try {
      scorer = std::make_unique<PathTracker>(p, topt, "vehicle scoring");
    } catch (const std::invalid_argument& e) {
      throw ConfigError(sc.source + ": mission.waypoints: " + e.what());
    }
  }
  std::vector<Vec2> score_wps = sc.mission.waypoints;
  if (sc.mission.behavior == Behavior::kPoint) score_wps = {sc.mission.waypoints.back()};
  const double last_hint_t = tele && !sc.mission.hints.empty() ? sc.mission.hints.back().t : 0.0;

  sim::SimulatorOptions so;
  so.physics_dt_s = opt.physics_dt_s;
  so.seed = seed;
  so.encoders = sc.encoders;
  so.gnss = sc.gnss;
  so.imu = sc.imu;
  so.ambient_c = sc.world.ambient_c;
  so.thermal_initial = sc.thermal_initial;
  so.laser_enabled = opt.cameras;
  so.stereo_enabled = opt.cameras;
  so.stereo.rate_hz = kStereoRateHz;
  so.video_enabled = opt.video;
  so.payloads_enabled = sc.payloads.has_value();
  if (sc.payloads) so.payloads = *sc.payloads;
  sim::Simulator simulator(sc.world, sc.vehicle, so, sc.start);
  // The payloads (scenario key payloads:) behind their frames.
  std::unique_ptr<drivers::Payloads> payloads = drivers::make_sim_payloads(simulator);
  std::unique_ptr<drivers::PayloadWireServer> payload_wire;
  if (payloads) {
    payload_wire =
        std::make_unique<drivers::PayloadWireServer>(*payloads, drivers::PayloadWireOptions{});
  }
  std::vector<dbw::CanFrame> pframes;
  std::vector<std::string> payload_events;
  const sim::Footprint footprint = simulator.plant().footprint();

  // The wire.
  std::unique_ptr<drivers::CanBus> bus = drivers::open_can_bus(
      opt.can.empty() ? "udp://" + opt.listen.str() : opt.can, drivers::UdpRole::kListen);
  drivers::TcpServer nmea_srv(opt.listen.plus(drivers::kNmeaPortOffset));
  drivers::TcpServer stream_srv(opt.listen.plus(drivers::kSensorStreamPortOffset));
  const drivers::NmeaWriter nmea(opt.nmea);
  dbw::Unit unit(opt.unit);

  std::ofstream csv;
  if (!opt.out_dir.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(opt.out_dir, ec);
    if (ec) throw std::runtime_error(opt.out_dir + ": cannot create folder: " + ec.message());
    // The static obstacles as a surveyed prior map (`vcm drive --map DIR/prior_map.yaml`).
    planning::save_map_server(simulator.world().static_obstacle_map(0.5),
                              opt.out_dir + "/prior_map.yaml");
    csv.open(opt.out_dir + "/vehicle.csv", std::ios::binary);
    if (!csv) throw std::runtime_error(opt.out_dir + "/vehicle.csv: cannot write");
    csv << "t,x,y,yaw,vx,throttle,brake_l,brake_r,gear,dbw_state,cmd_age_ms,event,wz,slip_l,"
           "slip_r,gear_engaged,cross_track,clearance\n";
  }

  // The recording (--record): what the vehicle's sensors gave (before the wire), the command the
  // unit applied and the plant's true state at the vehicle.csv rows, the events.
  std::unique_ptr<drivers::Recorder> rec;
  uint16_t ch_applied = 0, ch_truth = 0, ch_tf = 0, ch_log = 0;
  if (!opt.record.path.empty()) {
    drivers::RecorderOptions ro;
    ro.foxglove_schema_dir = config_dir() + "/mcap";
    ro.camera_hz = opt.record.camera_hz;
    ro.laser_hz = opt.record.laser_hz;
    rec = std::make_unique<drivers::Recorder>(opt.record.path, ro);
    const VehicleDescription vd = describe(sc.vehicle, sc.name, sc.gnss);
    nlohmann::json veh = {{"name", vd.name},
                          {"track_gauge_m", vd.track_gauge_m},
                          {"length_m", vd.length_m},
                          {"width_m", vd.width_m},
                          {"encoder_counts_per_rev", vd.encoder_counts_per_rev},
                          {"sprocket_radius_m", vd.sprocket_radius_m},
                          {"gnss_errors_correlated", vd.gnss_errors_correlated}};
    rec->metadata(
        "vcm.recording",
        {{"source", "vehicle"},
         {"scenario", sc.name},
         {"seed", std::to_string(seed)},
         {"vehicle", veh.dump()},
         {"mission", mission_to_json(sc.mission)},
         {"start",
          nlohmann::json{{"x", sc.start.x}, {"y", sc.start.y}, {"yaw", sc.start.yaw}}.dump()},
         {"physics_dt_s", exact(opt.physics_dt_s)},
         {"wire", opt.can.empty() ? "udp://" + opt.listen.str() : opt.can}});
    try {
      ch_applied = rec->channel("/vcm/dbw/applied", "vcm.Command");
      ch_truth = rec->channel("/vcm/truth", "vcm.Truth");
      ch_tf = rec->channel("/tf", "foxglove.FrameTransform");
      ch_log = rec->channel("/vcm/log", "foxglove.Log");
    } catch (const std::invalid_argument& e) {
      throw ConfigError(std::string("--record: ") + e.what());
    }
  }

  VehicleSummary vs;
  vs.temp_max_c.fill(std::numeric_limits<double>::quiet_NaN());
  Summary& sum = vs.base;
  sum.scenario = sc.name;
  sum.seed = seed;
  sum.waypoints_total = static_cast<int>(score_wps.size());
  Rms xt_rms, head_rms;
  double xt_max = 0.0, min_clear = std::numeric_limits<double>::infinity();
  bool in_contact = false;
  size_t next_wp = 0;
  std::string reason, events;
  bool completed = false;
  double standing_since = -1.0;
  double next_row = 0.0, next_report = 0.0, next_progress = 0.0;
  uint8_t enc_counter = 0, imu_counter = 0, health_counter = 0;
  std::vector<EncoderReading> enc_buf;
  std::vector<ImuReading> imu_buf;
  std::vector<HealthReading> health_buf;
  std::vector<GnssFix> gnss_buf;
  std::vector<LaserScan> scan_buf;
  std::vector<StereoFrame> stereo_buf;
  std::vector<CompressedImage> video_buf;
  std::vector<uint8_t> record;
  long stream_dropped = 0, nmea_dropped = 0;
  const double dt = opt.physics_dt_s;

  // Frames received and waiting for the step of their arrival (the plant may lag the wall
  // clock after a slow step: each frame still meets the unit at its arrival time).
  struct Pending {
    double t;
    dbw::CanFrame f;
  };
  std::deque<Pending> pending;
  long bad_datagrams_waiting = 0;
  const auto wall0 = Clock::now();
  vs.clock_origin_s = std::chrono::duration<double>(wall0.time_since_epoch()).count();
  double prev_wall_t = 0.0;
  for (long k = 0;; ++k) {
    const double t = simulator.now();
    // 1. Frames that came in: to the unit, at the step of their arrival.
    const double wall_t = std::chrono::duration<double>(Clock::now() - wall0).count();
    if (1e3 * (wall_t - prev_wall_t) > vs.loop_gap_ms_max) {
      vs.loop_gap_ms_max = 1e3 * (wall_t - prev_wall_t);
      vs.loop_gap_max_t_s = prev_wall_t;
    }
    vs.stalls.note(prev_wall_t, 1e3 * (wall_t - prev_wall_t));
    prev_wall_t = wall_t;
    for (int i = 0; i < 1024; ++i) {
      dbw::CanFrame f;
      double age = 0.0;
      const drivers::RecvStatus st = bus->receive(&f, &age);
      if (st == drivers::RecvStatus::kNone || st == drivers::RecvStatus::kFailed) break;
      if (st == drivers::RecvStatus::kBad) {
        ++bad_datagrams_waiting;
        continue;
      }
      // A shared SocketCAN bus echoes the vehicle's own sensor frames: not the unit's.
      const bool own_payload_report = f.id == drivers::payload_frames::kPanTiltReportId ||
                                      f.id == drivers::payload_frames::kLoadReportId ||
                                      f.id == drivers::payload_frames::kLoadNameId;
      if (!opt.can.empty() &&
          (drivers::frames::is_device_id(f.id) || f.id == dbw::kReportId || own_payload_report)) {
        continue;
      }
      pending.push_back({wall_t - age, f});
    }
    for (; bad_datagrams_waiting > 0; --bad_datagrams_waiting) unit.note_bad_datagram();
    while (!pending.empty() && pending.front().t <= t + 1e-9) {
      // Payload frames to the payloads (the unit would count them as foreign).
      if (!(payload_wire && payload_wire->receive(pending.front().f, t))) {
        unit.receive(pending.front().f, t);
      }
      pending.pop_front();
    }
    if (nmea_srv.poll_accept()) join_event(&events, "GNSS client connected");
    if (stream_srv.poll_accept()) join_event(&events, "sensor stream client connected");
    // 2. The unit's tick and the plant.
    unit.tick(t, driver_at(sc.driver_presses, t));
    join_event(&events, unit.take_events());
    const DbwCommand applied = unit.applied();
    simulator.command(applied);
    const sim::PlantState before = simulator.truth();
    simulator.advance(dt);
    const sim::PlantState& tr = simulator.truth();
    const double now = simulator.now();
    sum.distance_m += std::hypot(tr.pose.x - before.pose.x, tr.pose.y - before.pose.y);

    // 3. The sensors onto the wire.
    if (rec) rec->set_step_time(now);
    enc_buf.clear();
    simulator.encoders().drain(now, &enc_buf);
    for (const EncoderReading& e : enc_buf) {
      if (rec) rec->record(e);
      enc_counter = static_cast<uint8_t>((enc_counter + 1) & 0x0F);
      bus->send(drivers::frames::encode(
          drivers::frames::encoder_counts(e.left_counts, e.right_counts, enc_counter)));
    }
    imu_buf.clear();
    simulator.imu().drain(now, &imu_buf);
    for (const ImuReading& m : imu_buf) {
      if (rec) rec->record(m);
      imu_counter = static_cast<uint8_t>((imu_counter + 1) & 0x0F);
      if (m.six_axis) {
        drivers::frames::ImuAccel a;
        a.x = m.accel_x;
        a.y = m.accel_y;
        a.z = m.accel_z;
        a.counter = imu_counter;
        bus->send(drivers::frames::encode(a));
        drivers::frames::ImuRates r;
        r.roll_rate = m.roll_rate;
        r.pitch_rate = m.pitch_rate;
        r.counter = imu_counter;
        bus->send(drivers::frames::encode(r));
      }
      drivers::frames::ImuSample s;
      s.yaw_rate = m.yaw_rate;
      s.roll = m.roll;
      s.pitch = m.pitch;
      s.counter = imu_counter;
      bus->send(drivers::frames::encode(s));
    }
    health_buf.clear();
    simulator.health().drain(now, &health_buf);
    for (const HealthReading& h : health_buf) {
      if (rec) rec->record(h);
      for (size_t i = 0; i < kHealthSensorCount; ++i) {
        if (std::isfinite(h.temp_c[i])) {
          vs.temp_max_c[i] = std::isfinite(vs.temp_max_c[i])
                                 ? std::max(vs.temp_max_c[i], h.temp_c[i])
                                 : h.temp_c[i];
        }
      }
      health_counter = static_cast<uint8_t>((health_counter + 1) & 0x0F);
      drivers::frames::HealthPowertrain p;
      p.coolant_c = h[HealthSensor::kCoolant];
      p.trans_oil_c = h[HealthSensor::kTransOil];
      p.electronics_c = h[HealthSensor::kElectronics];
      p.counter = health_counter;
      bus->send(drivers::frames::encode(p));
      drivers::frames::HealthBrakes b;
      b.brake_l_c = h[HealthSensor::kBrakeL];
      b.brake_r_c = h[HealthSensor::kBrakeR];
      b.ambient_c = h.ambient_c;
      b.counter = health_counter;
      bus->send(drivers::frames::encode(b));
    }
    gnss_buf.clear();
    simulator.gnss().drain(now, &gnss_buf);
    for (const GnssFix& g : gnss_buf) {
      if (rec) rec->record(g);
      const std::string text = nmea.epoch(g);
      // A client that has gone is not a slow one: only the latter's losses are drops.
      if (nmea_srv.has_client() && !nmea_srv.client().write_all_or_drop(text.data(), text.size()) &&
          nmea_srv.has_client()) {
        ++nmea_dropped;
      }
    }
    auto serve = [&](drivers::stream::Record&& r) {
      if (!stream_srv.has_client()) return;
      record.clear();
      drivers::stream::encode_record(r, &record);
      if (!stream_srv.client().write_all_or_drop(record.data(), record.size()) &&
          stream_srv.has_client()) {
        ++stream_dropped;
      }
    };
    if (opt.cameras) {
      scan_buf.clear();
      stereo_buf.clear();
      simulator.laser()->drain(now, &scan_buf);
      simulator.stereo()->drain(now, &stereo_buf);
      for (auto& s : scan_buf) {
        if (rec) rec->record(s);
        serve(std::move(s));
      }
      for (auto& s : stereo_buf) {
        if (rec) rec->record(s);
        serve(std::move(s));
      }
    }
    if (opt.video) {
      video_buf.clear();
      simulator.video()->drain(now, &video_buf);
      for (auto& v : video_buf) serve(std::move(v));
    }
    if (payload_wire) {
      pframes.clear();
      payload_wire->tick(now, &pframes);
      for (const dbw::CanFrame& f : pframes) bus->send(f);
      payload_events.clear();
      payloads->take_events(&payload_events);
      payload_wire->take_refusals(&payload_events);
      for (const std::string& e : payload_events) join_event(&events, e);
    }
    if (now >= next_report - 1e-9) {
      bus->send(unit.report_frame(tr.gear));
      next_report += opt.unit.report_period_s;
    }

    // 4. Scoring.
    const Vec2 tp(tr.pose.x, tr.pose.y);
    const double clearance = simulator.world().clearance(tr.pose, footprint, now);
    if (clearance <= 0.0 && !in_contact) ++sum.collisions;
    in_contact = clearance <= 0.0;
    min_clear = std::min(min_clear, clearance);
    PathProgress pr;
    if (scorer) pr = scorer->update(tr.pose);
    while (next_wp < score_wps.size()) {
      const bool near = (tp - score_wps[next_wp]).norm() <= sc.mission.goal_tolerance_m;
      const bool passed = sc.mission.behavior == Behavior::kPath &&
                          next_wp + 1 < score_wps.size() && pr.segment > next_wp;
      if (!(near || passed)) break;
      ++next_wp;
    }
    const bool standing = std::abs(tr.vx) < 0.1 && std::abs(tr.wz) < 0.05;
    if (!standing) {
      standing_since = -1.0;
    } else if (standing_since < 0.0) {
      standing_since = now;
    }
    const bool goals_done = next_wp == score_wps.size() && (!tele || now >= last_hint_t);
    if (!completed && goals_done) {
      completed = true;
      join_event(&events, tele ? "hints done" : "goal reached");
    }
    const bool metrics_on = !completed;
    if (metrics_on && scorer) {
      xt_rms.add(pr.cross_track_m);
      xt_max = std::max(xt_max, std::abs(pr.cross_track_m));
      head_rms.add(rad_to_deg(pr.heading_error));
    }
    // Done: standing, and the module has let go of the unit (or 5 s more have passed).
    const double stood = standing_since >= 0.0 ? now - standing_since : 0.0;
    const bool released = unit.state() != dbw::UnitState::kEnabled;
    if (completed && stood >= opt.end_standstill_s && (released || stood >= 5.0)) {
      reason = tele ? "hints done" : "goal reached";
    } else if (!simulator.world().contains(tp)) {
      reason = "left the world";
    } else if (now >= sc.duration_s - 1e-9) {
      char buf[160];
      if (completed) {
        std::snprintf(buf, sizeof buf, "duration over (%.1f s): still moving", sc.duration_s);
      } else if (next_wp < score_wps.size()) {
        std::snprintf(buf, sizeof buf, "timeout after %.1f s, %.1f m from the next waypoint",
                      sc.duration_s, (tp - score_wps[next_wp]).norm());
      } else {
        std::snprintf(buf, sizeof buf, "timeout after %.1f s", sc.duration_s);
      }
      reason = buf;
    } else if (opt.stop && opt.stop->load()) {
      reason = "stopped by a signal";
    }

    // 5. vehicle.csv and the recording: one row per 10 ms (events of the rows between are kept
    // for the next).
    if (rec && (now >= next_row - 1e-9 || !reason.empty())) {
      std::string ev = events;
      if (!reason.empty()) join_event(&ev, "end: " + reason);
      const VehicleState truth = truth_state(tr);
      const bool warn = unit.state() == dbw::UnitState::kFault;
      rec->post([now, applied, truth, scored = metrics_on, roll = tr.roll, pitch = tr.pitch, ev,
                 warn, ch_applied, ch_truth, ch_tf, ch_log](drivers::Recorder::Out& o) {
        append_command_json(now, applied, &o.text);
        o.write(ch_applied, now, now);
        append_truth_json(now, truth, scored, &o.text);
        o.write(ch_truth, now, now);
        append_transform_json(now, truth.pose, roll, pitch, &o.text);
        o.write(ch_tf, now, now);
        if (!ev.empty()) {
          append_log_json(now, warn ? 3 : 2, ev, &o.text);
          o.write(ch_log, now, now);
        }
      });
      if (!csv.is_open()) {
        events.clear();
        next_row += kRowPeriodS;
      }
    }
    if (csv.is_open() && (now >= next_row - 1e-9 || !reason.empty())) {
      if (!reason.empty()) join_event(&events, "end: " + reason);
      const double age = unit.command_age(now);
      char buf[512];
      std::snprintf(buf, sizeof buf, "%.3f,%.4f,%.4f,%.5f,%.4f,%.4f,%.4f,%.4f,%d,%s,%s,", now,
                    tr.pose.x, tr.pose.y, tr.pose.yaw, tr.vx, applied.throttle, applied.brake_l,
                    applied.brake_r, static_cast<int>(applied.gear), dbw::to_string(unit.state()),
                    std::isfinite(age) ? std::to_string(std::lround(1e3 * age)).c_str() : "");
      csv << buf;
      std::string ev = events;
      for (char& c : ev) {
        if (c == ',' || c == '\n') c = ';';
      }
      csv << ev;
      std::snprintf(buf, sizeof buf, ",%.5f,%.5f,%.5f,%d,%.4f,%.4f\n", tr.wz, tr.slip_l, tr.slip_r,
                    static_cast<int>(tr.gear), pr.cross_track_m, clearance);
      csv << buf;
      events.clear();
      next_row += kRowPeriodS;
    }
    if (!reason.empty()) break;
    if (opt.progress && now >= next_progress) {
      opt.progress(now, sc.duration_s);
      next_progress += 1.0;
    }

    // 6. Pace to the wall clock: wait for input or the next step's time.
    const auto due = wall0 + std::chrono::duration_cast<Clock::duration>(
                                 std::chrono::duration<double>(simulator.now()));
    if (due > Clock::now()) std::this_thread::sleep_until(due);
  }

  if (csv.is_open()) {
    csv.close();
    if (!csv) throw std::runtime_error(opt.out_dir + "/vehicle.csv: write error");
  }
  if (rec) rec->close();
  sum.completed = completed;
  sum.reason = reason;
  sum.sim_time_s = simulator.now();
  sum.waypoints_reached = static_cast<int>(next_wp);
  sum.cross_track_rms_m = xt_rms.value();
  if (xt_rms.count() > 0) sum.cross_track_max_m = xt_max;
  sum.heading_rms_deg = head_rms.value();
  if (std::isfinite(min_clear)) sum.min_clearance_m = min_clear;
  sum.wall_time_s = std::chrono::duration<double>(Clock::now() - setup0).count();
  const dbw::UnitCounters& c = unit.counters();
  vs.watchdog_trips = c.watchdog_trips;
  vs.frames_rejected = c.rejected + (payload_wire ? payload_wire->counts().rejected : 0);
  vs.dbw_faults = c.faults;
  vs.overrides = c.overrides;
  vs.enables = c.enables;
  vs.commands_applied = c.applied;
  vs.resyncs = c.resyncs;
  vs.stream_dropped = stream_dropped;
  vs.nmea_dropped = nmea_dropped;
  if (!opt.out_dir.empty()) {
    const std::string p = opt.out_dir + "/summary.json";
    std::ofstream f(p, std::ios::binary);
    f << vehicle_summary_json(vs);
    if (!f) throw std::runtime_error(p + ": write error");
  }
  return vs;
}

}  // namespace vcm::app
