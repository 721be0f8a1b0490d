#include "vcm/app/recording.hpp"

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "vcm/core/error.hpp"
#include "vcm/core/units.hpp"
#include "vcm/drivers/json_out.hpp"

namespace vcm::app {
namespace {

using nlohmann::json;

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
  if (!(std::isfinite(map_hz) && map_hz >= 0.0 && map_hz <= 10.0)) {
    throw ConfigError("--record-map-hz must be in [0, 10] Hz");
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
                       {"sprocket_radius_m", vehicle.sprocket_radius_m},
                       {"gnss_errors_correlated", vehicle.gnss_errors_correlated}}
                      .dump();
  md["mission"] = mission_to_json(mission);
  md["start"] = json{{"x", start.x}, {"y", start.y}, {"yaw", start.yaw}}.dump();
  return md;
}

namespace {

void append_estimate(double step_t, const VehicleState& e, estimation::EstimatorStatus status,
                     std::string* out) {
  drivers::JsonOut j(out);
  j.begin_object()
      .field("step_t", step_t)
      .field("t", e.t)
      .field("x", e.pose.x)
      .field("y", e.pose.y)
      .field("yaw", e.pose.yaw)
      .field("vx", e.vx)
      .field("vy", e.vy)
      .field("wz", e.wz)
      .field("roll", e.roll)
      .field("pitch", e.pitch)
      .field("v_l", e.v_l)
      .field("v_r", e.v_r)
      .field("slip_l", e.slip_l)
      .field("slip_r", e.slip_r)
      .field("slip_s", e.slip_s)
      .field("position_sigma_m", e.position_sigma_m)
      .field("valid", e.valid)
      .field("status", estimation::to_string(status))
      .end_object();
}

}  // namespace

// What a step's messages need, copied from the step for the recorder's thread.
struct StepRecorder::StepFields {
  double t;
  VehicleState e;
  estimation::EstimatorStatus status;
  DbwCommand command;
  const char* mode;
  const char* dbw_state;
  double speed_limit_mps;
  const char* gnss_fix;
  bool controller_ran;
  const char* ctrl_status;
  double ctrl_ms;
  double speed_sp, heading_sp, cross_track, heading_err;
  bool warn;
};

std::string estimate_json(const StepRecord& r) {
  std::string s;
  append_estimate(r.t, r.estimate, r.estimator_status, &s);
  return s;
}

void append_command_json(double t, const DbwCommand& c, std::string* out) {
  drivers::JsonOut(out)
      .begin_object()
      .field("t", t)
      .field("throttle", c.throttle)
      .field("brake_l", c.brake_l)
      .field("brake_r", c.brake_r)
      .field("gear", static_cast<int>(c.gear))
      .end_object();
}

void append_truth_json(double t, const VehicleState& truth, bool scored, std::string* out) {
  drivers::JsonOut(out)
      .begin_object()
      .field("t", t)
      .field("x", truth.pose.x)
      .field("y", truth.pose.y)
      .field("yaw", truth.pose.yaw)
      .field("vx", truth.vx)
      .field("vy", truth.vy)
      .field("wz", truth.wz)
      .field("slip_l", truth.slip_l)
      .field("slip_r", truth.slip_r)
      .field("scored", scored)
      .end_object();
}

void append_log_json(double t, int level, const std::string& message, std::string* out) {
  drivers::JsonOut j(out);
  j.begin_object().key("timestamp");
  drivers::foxglove_time(&j, t);
  j.field("level", level)
      .field("message", message)
      .field("name", "vcm")
      .field("file", "")
      .field("line", 0)
      .end_object();
}

void append_grid_json(double t, const GridMap& map, std::string* out) {
  // Occupancy 0..100 as uint8, unknown (-1) as 255, one cell per map cell.
  std::vector<uint8_t> cells(map.cells().size());
  for (size_t i = 0; i < cells.size(); ++i) {
    const int8_t v = map.cells()[i];
    cells[i] = v < 0 ? 255 : static_cast<uint8_t>(std::min<int>(v, 100));
  }
  drivers::JsonOut j(out);
  j.begin_object().key("timestamp");
  drivers::foxglove_time(&j, t);
  j.field("frame_id", "world").key("pose").begin_object();
  j.key("position").begin_object();
  j.field("x", map.origin().x()).field("y", map.origin().y()).field("z", 0.0).end_object();
  j.key("orientation").begin_object();
  j.field("x", 0.0).field("y", 0.0).field("z", 0.0).field("w", 1.0).end_object();
  j.end_object();
  j.field("column_count", map.width()).key("cell_size").begin_object();
  j.field("x", map.resolution()).field("y", map.resolution()).end_object();
  j.field("row_stride", map.width()).field("cell_stride", 1).key("fields").begin_array();
  j.begin_object().field("name", "occupancy").field("offset", 0).field("type", 1).end_object();
  j.end_array().key("data").base64(cells.data(), cells.size()).end_object();
}

void append_path_json(double t, const std::vector<Vec2>& points, std::string* out) {
  drivers::JsonOut j(out);
  j.begin_object().key("timestamp");
  drivers::foxglove_time(&j, t);
  j.field("frame_id", "world").key("poses").begin_array();
  for (size_t i = 0; i < points.size(); ++i) {
    // Each pose faces the next point (the last one the previous segment's way).
    const Vec2 d = i + 1 < points.size() ? points[i + 1] - points[i]
                   : i > 0               ? points[i] - points[i - 1]
                                         : Vec2(1.0, 0.0);
    const double yaw = std::atan2(d.y(), d.x());
    j.begin_object().key("position").begin_object();
    j.field("x", points[i].x()).field("y", points[i].y()).field("z", 0.0).end_object();
    j.key("orientation").begin_object();
    j.field("x", 0.0)
        .field("y", 0.0)
        .field("z", std::sin(0.5 * yaw))
        .field("w", std::cos(0.5 * yaw))
        .end_object();
    j.end_object();
  }
  j.end_array().end_object();
}

void append_transform_json(double t, const Pose2& pose, double roll, double pitch,
                           std::string* out) {
  // ZYX (yaw, pitch, roll); REP-103: pitch about y (left) is nose down.
  const double cy = std::cos(0.5 * pose.yaw), sy = std::sin(0.5 * pose.yaw);
  const double cp = std::cos(0.5 * pitch), sp = std::sin(0.5 * pitch);
  const double cr = std::cos(0.5 * roll), sr = std::sin(0.5 * roll);
  drivers::JsonOut j(out);
  j.begin_object().key("timestamp");
  drivers::foxglove_time(&j, t);
  j.field("parent_frame_id", "world").field("child_frame_id", "base_link");
  j.key("translation").begin_object();
  j.field("x", pose.x).field("y", pose.y).field("z", 0.0).end_object();
  j.key("rotation").begin_object();
  j.field("x", sr * cp * cy - cr * sp * sy)
      .field("y", cr * sp * cy + sr * cp * sy)
      .field("z", cr * cp * sy - sr * sp * cy)
      .field("w", cr * cp * cy + sr * sp * sy)
      .end_object();
  j.end_object();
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
    ch_estimate_ = rec_->channel(drivers::kTopicEstimate, "vcm.Estimate");
    ch_command_ = rec_->channel("/vcm/dbw/command", "vcm.Command");
    ch_state_ = rec_->channel("/vcm/state", "vcm.State");
    ch_log_ = rec_->channel("/vcm/log", "foxglove.Log");
    ch_tf_ = rec_->channel("/tf", "foxglove.FrameTransform");
    ch_location_ = rec_->channel("/vcm/location", "foxglove.LocationFix");
    ch_map_ = rec_->channel("/vcm/map", "foxglove.Grid");
    ch_path_ = rec_->channel("/vcm/path", "foxglove.PosesInFrame");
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

StepRecorder::~StepRecorder() {
  rec_.reset();  // its last jobs use this object's channels: they run before it goes
}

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
  const std::optional<GnssFix>& fix = a.last_fix();
  StepFields f{r.t,
               r.estimate,
               r.estimator_status,
               r.command,
               to_string(r.decision.mode),
               dbw_state(r.feedback),
               r.speed_limit_mps,
               fix ? to_string(fix->kind) : "none",
               r.controller_ran,
               control::to_string(r.control.status),
               r.control.time_ms,
               r.guidance.setpoints.speed_mps,
               r.guidance.setpoints.heading,
               r.guidance.cross_track_m,
               r.guidance.heading_error,
               !r.decision.drive || r.control.status == control::ControlStatus::kException};
  rec_->post([this, f, event](drivers::Recorder::Out& o) { write_step(f, event, o); });

  // The planner's obstacle map when it has changed, at most map_hz; the reference path when
  // it has been replaced.
  const std::shared_ptr<const GridMap>& map = a.obstacles().map;
  if (map && map != last_map_ && opt_.map_hz > 0.0 &&
      r.t - last_map_t_ >= 1.0 / opt_.map_hz - 1e-9) {
    last_map_ = map;
    last_map_t_ = r.t;
    rec_->post([ch = ch_map_, t = r.t, map](drivers::Recorder::Out& o) {
      append_grid_json(t, *map, &o.text);
      o.write(ch, t, t);
    });
  }
  const planning::Navigator& nav = a.navigator();
  if ((!path_revision_ || nav.revision() != *path_revision_) && !nav.reference().empty()) {
    path_revision_ = nav.revision();
    rec_->post(
        [ch = ch_path_, t = r.t, points = nav.reference().points](drivers::Recorder::Out& o) {
          append_path_json(t, points, &o.text);
          o.write(ch, t, t);
        });
  }
}

void StepRecorder::write_step(const StepFields& f, const std::string& event,
                              drivers::Recorder::Out& o) const {
  const VehicleState& e = f.e;
  const double t = f.t;
  append_estimate(t, e, f.status, &o.text);
  o.write(ch_estimate_, t, e.t);

  append_command_json(t, f.command, &o.text);
  o.write(ch_command_, t, t);

  drivers::JsonOut(&o.text)
      .begin_object()
      .field("t", t)
      .field("mode", f.mode)
      .field("dbw_state", f.dbw_state)
      .field("x", e.pose.x)
      .field("y", e.pose.y)
      .field("yaw", e.pose.yaw)
      .field("speed_mps", e.vx)
      .field("yaw_rate", e.wz)
      .field("slip_l", e.slip_l)
      .field("slip_r", e.slip_r)
      .field("speed_limit_mps", f.speed_limit_mps)
      .field("gnss_fix", f.gnss_fix)
      .field("event", event)
      .field("controller_ran", f.controller_ran)
      .field("ctrl_status", f.ctrl_status)
      .field("ctrl_ms", f.ctrl_ms)
      .field("speed_sp", f.speed_sp)
      .field("heading_sp", f.heading_sp)
      .field("cross_track", f.cross_track)
      .field("heading_err", f.heading_err)
      .end_object();
  o.write(ch_state_, t, t);

  if (!event.empty()) {
    append_log_json(t, f.warn ? 3 : 2, event, &o.text);
    o.write(ch_log_, t, t);
  }
  if (e.valid) {
    append_transform_json(t, e.pose, e.roll, e.pitch, &o.text);
    o.write(ch_tf_, t, e.t);

    const double var = e.position_sigma_m * e.position_sigma_m;
    drivers::JsonOut l(&o.text);
    l.begin_object().key("timestamp");
    drivers::foxglove_time(&l, t);
    l.field("frame_id", "base_link")
        .field("latitude", lat0_ + e.pose.y / m_per_deg_lat_)
        .field("longitude", lon0_ + e.pose.x / m_per_deg_lon_)
        .field("altitude", 0.0)
        .key("position_covariance")
        .begin_array();
    for (int i = 0; i < 9; ++i) l.value(i == 0 || i == 4 ? var : 0.0);
    l.end_array().field("position_covariance_type", 2).end_object();
    o.write(ch_location_, t, e.t);
  }
}

void StepRecorder::write_truth(double t, const VehicleState& truth, bool scored) {
  if (!ch_truth_) ch_truth_ = rec_->channel("/vcm/truth", "vcm.Truth");
  rec_->post([ch = *ch_truth_, t, truth, scored](drivers::Recorder::Out& o) {
    append_truth_json(t, truth, scored, &o.text);
    o.write(ch, t, t);
  });
}

void StepRecorder::close() {
  rec_->close();
}

}  // namespace vcm::app
