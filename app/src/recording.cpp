#include "vcm/app/recording.hpp"

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "vcm/core/error.hpp"
#include "vcm/core/units.hpp"

namespace vcm::app {
namespace {

using nlohmann::json;

json stamp(double t) {
  const double s = t > 0.0 ? t : 0.0;
  const auto ns = static_cast<uint64_t>(std::llround(s * 1e9));
  return {{"sec", ns / 1000000000u}, {"nsec", ns % 1000000000u}};
}

const char* dbw_state(const drivers::DbwFeedback& fb) {
  if (fb.override_active) return "override";
  if (!fb.ok) return "fault";
  return fb.enabled ? "enabled" : "disabled";
}

}  // namespace

void RecordOptions::validate() const {
  if (!(std::isfinite(camera_hz) && camera_hz >= 0.0 && camera_hz <= 100.0)) {
    throw ConfigError("--record-camera-hz must be in [0, 100] Hz");
  }
  if (!(std::isfinite(laser_hz) && laser_hz >= 0.0 && laser_hz <= 100.0)) {
    throw ConfigError("--record-laser-hz must be in [0, 100] Hz");
  }
  if (!(std::isfinite(datum_lat_deg) && std::abs(datum_lat_deg) < 89.0 &&
        std::isfinite(datum_lon_deg) && std::abs(datum_lon_deg) <= 180.0)) {
    throw ConfigError("record datum: latitude must be in (-89, 89) deg, longitude in [-180, 180]");
  }
}

std::string exact(double v) {
  return json(v).dump();
}

std::string mission_to_json(const Mission& m) {
  json wps = json::array();
  for (const Vec2& w : m.waypoints) wps.push_back({w.x(), w.y()});
  json hints = json::array();
  for (const Hint& h : m.hints) hints.push_back({h.t, h.heading, h.speed_mps});
  return json{{"behavior", to_string(m.behavior)},
              {"waypoints", wps},
              {"speed_mps", m.speed_mps},
              {"goal_tolerance_m", m.goal_tolerance_m},
              {"hints", hints}}
      .dump();
}

Mission mission_from_json(const std::string& text) {
  const json j = json::parse(text, nullptr, false);
  if (!j.is_object()) throw std::invalid_argument("mission: not a JSON object");
  Mission m;
  try {
    const std::string b = j.at("behavior").get<std::string>();
    if (b == "waypoints") {
      m.behavior = Behavior::kWaypoints;
    } else if (b == "path") {
      m.behavior = Behavior::kPath;
    } else if (b == "point") {
      m.behavior = Behavior::kPoint;
    } else if (b == "teleguide") {
      m.behavior = Behavior::kTeleguide;
    } else {
      throw std::invalid_argument("mission.behavior: unknown " + b);
    }
    for (const json& w : j.at("waypoints")) {
      m.waypoints.emplace_back(w.at(0).get<double>(), w.at(1).get<double>());
    }
    m.speed_mps = j.at("speed_mps").get<double>();
    m.goal_tolerance_m = j.at("goal_tolerance_m").get<double>();
    for (const json& h : j.at("hints")) {
      m.hints.push_back({h.at(0).get<double>(), h.at(1).get<double>(), h.at(2).get<double>()});
    }
  } catch (const json::exception& e) {
    throw std::invalid_argument(std::string("mission: ") + e.what());
  }
  m.validate();
  return m;
}

std::map<std::string, std::string> recording_metadata(const std::string& source,
                                                      const std::string& scenario,
                                                      const VehicleDescription& vehicle,
                                                      const drivers::Encoders& encoders,
                                                      const Mission& mission, const Pose2& start,
                                                      const AutonomyOptions& o) {
  std::map<std::string, std::string> md;
  md["source"] = source;
  md["scenario"] = scenario;
  md["controller"] = o.controller;
  md["solver"] = o.solver;
  md["estimator"] = o.estimator;
  md["estimator_config"] = o.estimator_config;
  md["laser_odometry"] = o.laser_odometry ? "true" : "false";
  md["map"] = o.map == MapSource::kPerceived ? "perceived" : "external";
  md["control_rate_hz"] = exact(o.control_rate_hz);
  md["encoder_counts_per_rev"] = exact(encoders.counts_per_rev());
  md["sprocket_radius_m"] = exact(encoders.sprocket_radius_m());
  md["vehicle"] = json{{"name", vehicle.name},
                       {"track_gauge_m", vehicle.track_gauge_m},
                       {"length_m", vehicle.length_m},
                       {"width_m", vehicle.width_m},
                       {"encoder_counts_per_rev", vehicle.encoder_counts_per_rev},
                       {"sprocket_radius_m", vehicle.sprocket_radius_m}}
                      .dump();
  md["mission"] = mission_to_json(mission);
  md["start"] = json{{"x", start.x}, {"y", start.y}, {"yaw", start.yaw}}.dump();
  return md;
}

std::string estimate_json(const StepRecord& r) {
  const VehicleState& e = r.estimate;
  return json{{"step_t", r.t},      {"t", e.t},
              {"x", e.pose.x},      {"y", e.pose.y},
              {"yaw", e.pose.yaw},  {"vx", e.vx},
              {"vy", e.vy},         {"wz", e.wz},
              {"roll", e.roll},     {"pitch", e.pitch},
              {"v_l", e.v_l},       {"v_r", e.v_r},
              {"slip_l", e.slip_l}, {"slip_r", e.slip_r},
              {"slip_s", e.slip_s}, {"position_sigma_m", e.position_sigma_m},
              {"valid", e.valid},   {"status", estimation::to_string(r.estimator_status)}}
      .dump();
}

StepRecorder::StepRecorder(const RecordOptions& options,
                           const std::map<std::string, std::string>& metadata)
    : opt_(options) {
  opt_.validate();
  drivers::RecorderOptions ro;
  ro.foxglove_schema_dir = config_dir() + "/mcap";
  ro.camera_hz = opt_.camera_hz;
  ro.laser_hz = opt_.laser_hz;
  rec_ = std::make_unique<drivers::Recorder>(opt_.path, ro);
  rec_->metadata("vcm.recording", metadata);
  // The local tangent plane at the datum (WGS-84 radii of curvature).
  constexpr double a = 6378137.0, e2 = 6.69437999014e-3;
  const double lat = opt_.datum_lat_deg * kPi / 180.0;
  const double s = std::sin(lat);
  const double w = std::sqrt(1.0 - e2 * s * s);
  m_per_deg_lat_ = a * (1.0 - e2) / (w * w * w) * kPi / 180.0;
  m_per_deg_lon_ = a / w * std::cos(lat) * kPi / 180.0;
  lat0_ = opt_.datum_lat_deg;
  lon0_ = opt_.datum_lon_deg;
  // The channels of every step, created now so that a short run still has them all; and the
  // Foxglove schemas read now, so that a config folder without them fails before the run.
  try {
    rec_->channel(drivers::kTopicEstimate, "vcm.Estimate");
    rec_->channel("/vcm/dbw/command", "vcm.Command");
    rec_->channel("/vcm/state", "vcm.State");
    rec_->channel("/vcm/log", "foxglove.Log");
    rec_->channel("/tf", "foxglove.FrameTransform");
    rec_->channel("/vcm/location", "foxglove.LocationFix");
    for (const char* s : {"foxglove.RawImage", "foxglove.PointCloud"}) {
      if (!std::ifstream(ro.foxglove_schema_dir + "/" + s + ".json")) {
        throw std::invalid_argument(ro.foxglove_schema_dir + "/" + s +
                                    ".json: Foxglove's schema not found");
      }
    }
  } catch (const std::invalid_argument& e) {
    throw ConfigError(std::string("--record: ") + e.what());
  }
}

StepRecorder::~StepRecorder() = default;

Devices StepRecorder::wrap(const Devices& d) {
  wrapped_ = drivers::wrap_for_recording(rec_.get(), d.dbw, d.encoders, d.gnss, d.imu, d.stereo,
                                         d.laser, d.health);
  Devices out = d;
  out.dbw = wrapped_.dbw.get();
  out.encoders = wrapped_.encoders.get();
  out.gnss = wrapped_.gnss.get();
  out.imu = wrapped_.imu.get();
  out.stereo = wrapped_.stereo.get();
  out.laser = wrapped_.laser.get();
  out.health = wrapped_.health.get();
  return out;
}

void StepRecorder::end_step(const StepRecord& r, const Autonomy& a, const std::string& event) {
  drivers::Recorder& rec = *rec_;
  const VehicleState& e = r.estimate;
  const double t = r.t;
  rec.write(rec.channel(drivers::kTopicEstimate, "vcm.Estimate"), t, e.t, estimate_json(r));
  const DbwCommand& c = r.command;
  rec.write(rec.channel("/vcm/dbw/command", "vcm.Command"), t, t,
            json{{"t", t},
                 {"throttle", c.throttle},
                 {"brake_l", c.brake_l},
                 {"brake_r", c.brake_r},
                 {"gear", static_cast<int>(c.gear)}}
                .dump());
  const std::optional<GnssFix>& fix = a.last_fix();
  rec.write(rec.channel("/vcm/state", "vcm.State"), t, t,
            json{{"t", t},
                 {"mode", to_string(r.decision.mode)},
                 {"dbw_state", dbw_state(r.feedback)},
                 {"x", e.pose.x},
                 {"y", e.pose.y},
                 {"yaw", e.pose.yaw},
                 {"speed_mps", e.vx},
                 {"yaw_rate", e.wz},
                 {"slip_l", e.slip_l},
                 {"slip_r", e.slip_r},
                 {"speed_limit_mps", r.speed_limit_mps},
                 {"gnss_fix", fix ? to_string(fix->kind) : "none"},
                 {"event", event},
                 {"controller_ran", r.controller_ran},
                 {"ctrl_status", control::to_string(r.control.status)},
                 {"ctrl_ms", r.control.time_ms},
                 {"speed_sp", r.guidance.setpoints.speed_mps},
                 {"heading_sp", r.guidance.setpoints.heading},
                 {"cross_track", r.guidance.cross_track_m},
                 {"heading_err", r.guidance.heading_error}}
                .dump());
  if (!event.empty()) {
    const bool warn = !r.decision.drive || r.control.status == control::ControlStatus::kException;
    rec.write(rec.channel("/vcm/log", "foxglove.Log"), t, t,
              json{{"timestamp", stamp(t)},
                   {"level", warn ? 3 : 2},
                   {"message", event},
                   {"name", "vcm"},
                   {"file", ""},
                   {"line", 0}}
                  .dump());
  }
  if (e.valid) {
    // ZYX (yaw, pitch, roll); REP-103: pitch about y (left) is nose down.
    const double cy = std::cos(0.5 * e.pose.yaw), sy = std::sin(0.5 * e.pose.yaw);
    const double cp = std::cos(0.5 * e.pitch), sp = std::sin(0.5 * e.pitch);
    const double cr = std::cos(0.5 * e.roll), sr = std::sin(0.5 * e.roll);
    const json q = {{"w", cr * cp * cy + sr * sp * sy},
                    {"x", sr * cp * cy - cr * sp * sy},
                    {"y", cr * sp * cy + sr * cp * sy},
                    {"z", cr * cp * sy - sr * sp * cy}};
    rec.write(rec.channel("/tf", "foxglove.FrameTransform"), t, e.t,
              json{{"timestamp", stamp(t)},
                   {"parent_frame_id", "world"},
                   {"child_frame_id", "base_link"},
                   {"translation", {{"x", e.pose.x}, {"y", e.pose.y}, {"z", 0.0}}},
                   {"rotation", q}}
                  .dump());
    const double var = e.position_sigma_m * e.position_sigma_m;
    rec.write(rec.channel("/vcm/location", "foxglove.LocationFix"), t, e.t,
              json{{"timestamp", stamp(t)},
                   {"frame_id", "base_link"},
                   {"latitude", lat0_ + e.pose.y / m_per_deg_lat_},
                   {"longitude", lon0_ + e.pose.x / m_per_deg_lon_},
                   {"altitude", 0.0},
                   {"position_covariance", {var, 0.0, 0.0, 0.0, var, 0.0, 0.0, 0.0, 0.0}},
                   {"position_covariance_type", 2}}
                  .dump());
  }
}

void StepRecorder::close() {
  rec_->close();
}

}  // namespace vcm::app
