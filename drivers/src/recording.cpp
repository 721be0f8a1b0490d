#include "vcm/drivers/recording.hpp"

#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "vcm/core/validate.hpp"
#include "vcm/drivers/json_out.hpp"

namespace vcm::drivers {
namespace {

using nlohmann::json;

// A JSON Schema object of named properties, all required.
std::string object_schema(const std::string& title, const std::string& description,
                          const std::vector<std::pair<std::string, std::string>>& props) {
  json p = json::object();
  json req = json::array();
  for (const auto& [name, spec] : props) {
    p[name] = json::parse(spec);
    req.push_back(name);
  }
  json s = {{"title", title},
            {"description", description},
            {"type", "object"},
            {"properties", p},
            {"required", req}};
  return s.dump(2);
}

const std::map<std::string, std::string>& vcm_schemas() {
  static const std::map<std::string, std::string> schemas = [] {
    const std::string num = R"({"type": ["number", "null"]})";
    const std::string integer = R"({"type": "integer"})";
    const std::string boolean = R"({"type": "boolean"})";
    const std::string text = R"({"type": "string"})";
    auto n = [&](const std::string& d) {
      return R"({"type": ["number", "null"], "description": ")" + d + R"("})";
    };
    std::map<std::string, std::string> m;
    m["vcm.EncoderReading"] = object_schema(
        "vcm.EncoderReading", "Cumulative sprocket encoder counts of both tracks, sampled together",
        {{"t", n("time of validity [s]")}, {"left_counts", integer}, {"right_counts", integer}});
    m["vcm.HealthReading"] = object_schema(
        "vcm.HealthReading",
        "The vehicle's temperatures [deg C] as one frame or sensor gave them; null: not in it",
        {{"t", n("time of validity [s]")},
         {"coolant", n("engine coolant [deg C]")},
         {"transmission_oil", n("[deg C]")},
         {"brake_l", n("[deg C]")},
         {"brake_r", n("[deg C]")},
         {"electronics", n("the electronics box [deg C]")},
         {"computer", n("the computer's own [deg C]")},
         {"ambient", n("the air [deg C]")}});
    m["vcm.ImuReading"] = object_schema(
        "vcm.ImuReading",
        "IMU sample, body frame REP-103 (x forward, y left, z up), means over the interval ending "
        "at t",
        {{"t", n("time of validity [s]")},
         {"yaw_rate", n("z gyro [rad/s]")},
         {"roll", n("[rad], positive left side up")},
         {"pitch", n("[rad], positive nose down")},
         {"six_axis", boolean},
         {"roll_rate", n("x gyro [rad/s]")},
         {"pitch_rate", n("y gyro [rad/s]")},
         {"accel_x", n("specific force [m/s^2]")},
         {"accel_y", n("specific force [m/s^2]")},
         {"accel_z", n("specific force [m/s^2]")}});
    m["vcm.GnssFix"] =
        object_schema("vcm.GnssFix", "A GNSS fix as the receiver gave it, in the local ENU plane",
                      {{"t", n("time of validity, the receiver's epoch [s]")},
                       {"kind", R"({"enum": ["none", "gps", "dgps", "rtk_float", "rtk_fixed"]})"},
                       {"x", n("east [m]")},
                       {"y", n("north [m]")},
                       {"sigma_m", n("1-sigma horizontal error estimate [m]")},
                       {"hdop", num},
                       {"has_velocity", boolean},
                       {"speed_mps", n("ground speed [m/s]")},
                       {"course", n("course over ground, ENU yaw convention [rad]")}});
    m["vcm.DbwFeedback"] = object_schema(
        "vcm.DbwFeedback", "The drive-by-wire unit's report",
        {{"t", n("[s]")},
         {"gear", R"({"type": "integer", "description": "-1 reverse, 0 neutral, 1 forward"})"},
         {"ok", boolean},
         {"fault", text},
         {"enabled", boolean},
         {"override_active", boolean}});
    m["vcm.Command"] = object_schema(
        "vcm.Command", "The drive-by-wire command sent at a control step (fractions in [0, 1])",
        {{"t", n("the control step [s]")},
         {"throttle", num},
         {"brake_l", num},
         {"brake_r", num},
         {"gear", R"({"type": "integer", "description": "-1 reverse, 0 neutral, 1 forward"})"}});
    m["vcm.Estimate"] =
        object_schema("vcm.Estimate",
                      "The estimator's state at a control step (world ENU, body REP-103, SI units)",
                      {{"step_t", n("the control step [s]")},
                       {"t", n("time of validity [s]")},
                       {"x", num},
                       {"y", num},
                       {"yaw", num},
                       {"vx", num},
                       {"vy", num},
                       {"wz", num},
                       {"roll", num},
                       {"pitch", num},
                       {"v_l", num},
                       {"v_r", num},
                       {"slip_l", num},
                       {"slip_r", num},
                       {"slip_s", num},
                       {"position_sigma_m", num},
                       {"valid", boolean},
                       {"status", text}});
    m["vcm.State"] = object_schema(
        "vcm.State", "The runtime's state at a control step (DESIGN.md section 6, and more)",
        {{"t", n("[s]")},
         {"mode", text},
         {"dbw_state", text},
         {"x", num},
         {"y", num},
         {"yaw", num},
         {"speed_mps", num},
         {"yaw_rate", num},
         {"slip_l", num},
         {"slip_r", num},
         {"speed_limit_mps", num},
         {"gnss_fix", text},
         {"event", text},
         {"controller_ran", boolean},
         {"ctrl_status", text},
         {"ctrl_ms", num},
         {"speed_sp", num},
         {"heading_sp", num},
         {"cross_track", num},
         {"heading_err", num}});
    m["vcm.Truth"] = object_schema(
        "vcm.Truth", "The simulated plant's true state at a control step (scoring only)",
        {{"t", n("[s]")},
         {"x", num},
         {"y", num},
         {"yaw", num},
         {"vx", num},
         {"vy", num},
         {"wz", num},
         {"slip_l", num},
         {"slip_r", num},
         {"scored", boolean}});
    return m;
  }();
  return schemas;
}

double get_num(const json& j, const char* key) {
  const auto it = j.find(key);
  if (it == j.end()) throw std::invalid_argument(std::string("missing field ") + key);
  if (it->is_null()) return std::nan("");
  if (!it->is_number()) throw std::invalid_argument(std::string("field ") + key + ": not a number");
  return it->get<double>();
}
bool get_bool(const json& j, const char* key) {
  const auto it = j.find(key);
  if (it == j.end() || !it->is_boolean()) {
    throw std::invalid_argument(std::string("field ") + key + ": missing or not a boolean");
  }
  return it->get<bool>();
}
int64_t get_int(const json& j, const char* key) {
  const auto it = j.find(key);
  if (it == j.end() || !it->is_number_integer()) {
    throw std::invalid_argument(std::string("field ") + key + ": missing or not an integer");
  }
  return it->get<int64_t>();
}
std::string get_str(const json& j, const char* key) {
  const auto it = j.find(key);
  if (it == j.end() || !it->is_string()) {
    throw std::invalid_argument(std::string("field ") + key + ": missing or not a string");
  }
  return it->get<std::string>();
}
json parse_object(const std::string& text) {
  json j = json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) throw std::invalid_argument("not a JSON object");
  return j;
}

// Messages handed to the recorder's thread at a time.
constexpr size_t kBatch = 512;

uint64_t to_ns(double t) {
  if (!(t > 0.0)) return 0;  // negative, zero and NaN
  if (t > 1.8e10) return uint64_t{18000000000} * 1000000000u;
  return static_cast<uint64_t>(std::llround(t * 1e9));
}

// The recording wrappers.
class RecDbw final : public DriveByWire {
 public:
  RecDbw(Recorder* r, DriveByWire* d) : r_(r), d_(d) {}
  void send(const DbwCommand& cmd) override { d_->send(cmd); }
  DbwFeedback feedback() const override {
    DbwFeedback f = d_->feedback();
    r_->record(f);
    return f;
  }
  void enable() override { d_->enable(); }
  void disable() override { d_->disable(); }

 private:
  Recorder* r_;
  DriveByWire* d_;
};
class RecEncoders final : public Encoders {
 public:
  RecEncoders(Recorder* r, Encoders* d) : r_(r), d_(d) {}
  void read(std::vector<EncoderReading>* out) override {
    const size_t n = out->size();
    d_->read(out);
    for (size_t i = n; i < out->size(); ++i) r_->record((*out)[i]);
  }
  double counts_per_rev() const override { return d_->counts_per_rev(); }
  double sprocket_radius_m() const override { return d_->sprocket_radius_m(); }

 private:
  Recorder* r_;
  Encoders* d_;
};
template <class Device, class Msg>
class RecReader final : public Device {
 public:
  RecReader(Recorder* r, Device* d) : r_(r), d_(d) {}
  void read(std::vector<Msg>* out) override {
    const size_t n = out->size();
    d_->read(out);
    for (size_t i = n; i < out->size(); ++i) r_->record((*out)[i]);
  }

 private:
  Recorder* r_;
  Device* d_;
};

}  // namespace

void RecorderOptions::validate() const {
  const check::Fields f("RecorderOptions");
  f.require(!foxglove_schema_dir.empty(), "foxglove_schema_dir", "must name a folder");
  f.require(check::in_range(camera_hz, 0.0, 100.0), "camera_hz", "must be in [0, 100] Hz");
  f.require(check::in_range(laser_hz, 0.0, 100.0), "laser_hz", "must be in [0, 100] Hz");
  f.require(queue_messages >= 1, "queue_messages", "must be at least 1");
}

namespace {

void encode(const EncoderReading& m, std::string* out) {
  JsonOut j(out);
  j.begin_object()
      .field("t", m.t)
      .field("left_counts", m.left_counts)
      .field("right_counts", m.right_counts)
      .end_object();
}
void encode(const ImuReading& m, std::string* out) {
  JsonOut j(out);
  j.begin_object()
      .field("t", m.t)
      .field("yaw_rate", m.yaw_rate)
      .field("roll", m.roll)
      .field("pitch", m.pitch)
      .field("six_axis", m.six_axis)
      .field("roll_rate", m.roll_rate)
      .field("pitch_rate", m.pitch_rate)
      .field("accel_x", m.accel_x)
      .field("accel_y", m.accel_y)
      .field("accel_z", m.accel_z)
      .end_object();
}
void encode(const HealthReading& m, std::string* out) {
  JsonOut j(out);
  j.begin_object().field("t", m.t);
  for (size_t i = 0; i < kHealthSensorCount; ++i) {
    j.field(to_string(static_cast<HealthSensor>(i)), m.temp_c[i]);
  }
  j.field("ambient", m.ambient_c).end_object();
}
void encode(const GnssFix& m, std::string* out) {
  JsonOut j(out);
  j.begin_object()
      .field("t", m.t)
      .field("kind", to_string(m.kind))
      .field("x", m.x)
      .field("y", m.y)
      .field("sigma_m", m.sigma_m)
      .field("hdop", m.hdop)
      .field("has_velocity", m.has_velocity)
      .field("speed_mps", m.speed_mps)
      .field("course", m.course)
      .end_object();
}
void encode(const DbwFeedback& m, std::string* out) {
  JsonOut j(out);
  j.begin_object()
      .field("t", m.t)
      .field("gear", static_cast<int>(m.gear))
      .field("ok", m.ok)
      .field("fault", m.fault)
      .field("enabled", m.enabled)
      .field("override_active", m.override_active)
      .end_object();
}

template <class M>
std::string encoded(const M& m) {
  std::string s;
  encode(m, &s);
  return s;
}

}  // namespace

std::string to_json(const EncoderReading& m) {
  return encoded(m);
}
std::string to_json(const ImuReading& m) {
  return encoded(m);
}
std::string to_json(const HealthReading& m) {
  return encoded(m);
}
std::string to_json(const GnssFix& m) {
  return encoded(m);
}
std::string to_json(const DbwFeedback& m) {
  return encoded(m);
}

EncoderReading encoder_reading_from_json(const std::string& text) {
  const json j = parse_object(text);
  EncoderReading m;
  m.t = get_num(j, "t");
  m.left_counts = get_int(j, "left_counts");
  m.right_counts = get_int(j, "right_counts");
  return m;
}
ImuReading imu_reading_from_json(const std::string& text) {
  const json j = parse_object(text);
  ImuReading m;
  m.t = get_num(j, "t");
  m.yaw_rate = get_num(j, "yaw_rate");
  m.roll = get_num(j, "roll");
  m.pitch = get_num(j, "pitch");
  m.six_axis = get_bool(j, "six_axis");
  m.roll_rate = get_num(j, "roll_rate");
  m.pitch_rate = get_num(j, "pitch_rate");
  m.accel_x = get_num(j, "accel_x");
  m.accel_y = get_num(j, "accel_y");
  m.accel_z = get_num(j, "accel_z");
  return m;
}
HealthReading health_reading_from_json(const std::string& text) {
  const json j = parse_object(text);
  HealthReading m;
  m.t = get_num(j, "t");
  for (size_t i = 0; i < kHealthSensorCount; ++i) {
    m.temp_c[i] = get_num(j, to_string(static_cast<HealthSensor>(i)));
  }
  m.ambient_c = get_num(j, "ambient");
  return m;
}
GnssFix gnss_fix_from_json(const std::string& text) {
  const json j = parse_object(text);
  GnssFix m;
  m.t = get_num(j, "t");
  const std::string kind = get_str(j, "kind");
  if (!parse_fix_kind(kind, &m.kind)) throw std::invalid_argument("field kind: unknown " + kind);
  m.x = get_num(j, "x");
  m.y = get_num(j, "y");
  m.sigma_m = get_num(j, "sigma_m");
  m.hdop = get_num(j, "hdop");
  m.has_velocity = get_bool(j, "has_velocity");
  m.speed_mps = get_num(j, "speed_mps");
  m.course = get_num(j, "course");
  return m;
}
DbwFeedback dbw_feedback_from_json(const std::string& text) {
  const json j = parse_object(text);
  DbwFeedback m;
  m.t = get_num(j, "t");
  const int64_t g = get_int(j, "gear");
  if (g < -1 || g > 1) throw std::invalid_argument("field gear: not -1, 0 or 1");
  m.gear = static_cast<Gear>(g);
  m.ok = get_bool(j, "ok");
  m.fault = get_str(j, "fault");
  m.enabled = get_bool(j, "enabled");
  m.override_active = get_bool(j, "override_active");
  return m;
}

const std::string& vcm_schema(const std::string& name) {
  const auto& s = vcm_schemas();
  const auto it = s.find(name);
  if (it == s.end()) throw std::invalid_argument("no vcm schema " + name);
  return it->second;
}

Recorder::Recorder(const std::string& path, RecorderOptions options)
    : opt_((options.validate(), std::move(options))), w_(path, [&] {
        mcap::WriterOptions w;
        w.chunk_size_bytes = opt_.chunk_size_bytes;
        return w;
      }()) {
  if (opt_.thread) thread_ = std::thread([this] { thread_main(); });
}

Recorder::~Recorder() {
  if (!closed_) {
    try {
      close();
    } catch (...) {
      // Reported only through close().
    }
  }
  stop_thread();
}

uint16_t Recorder::channel(const std::string& topic, const std::string& schema) {
  std::lock_guard<std::mutex> lk(file_mutex_);
  return channel_locked(topic, schema);
}

uint16_t Recorder::channel_locked(const std::string& topic, const std::string& schema) {
  const auto it = channels_.find(topic);
  if (it != channels_.end()) return it->second;
  auto s = schemas_.find(schema);
  if (s == schemas_.end()) {
    std::string text;
    if (schema.rfind("foxglove.", 0) == 0) {
      const std::string p = opt_.foxglove_schema_dir + "/" + schema + ".json";
      std::ifstream in(p, std::ios::binary);
      if (!in) throw std::invalid_argument(p + ": Foxglove's schema " + schema + " not found");
      text.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    } else {
      text = vcm_schema(schema);
    }
    s = schemas_.emplace(schema, w_.add_schema(schema, "jsonschema", text)).first;
  }
  const uint16_t id = w_.add_channel(topic, "json", s->second);
  channels_.emplace(topic, id);
  return id;
}

uint16_t Recorder::cached_channel(const char* topic, const char* schema) {
  for (const auto& [t, id] : cached_) {
    if (t == topic) return id;
  }
  const uint16_t id = channel_locked(topic, schema);
  cached_.emplace_back(topic, id);
  return id;
}

void Recorder::Out::write(uint16_t ch, double log_time_s, double publish_time_s) {
  rec_->w_.write(ch, to_ns(log_time_s), to_ns(publish_time_s), text);
  text.clear();
}

void Recorder::write(uint16_t ch, double log_time_s, double publish_time_s, std::string_view text) {
  post([ch, log_time_s, publish_time_s, copy = std::string(text)](Out& o) {
    o.text = copy;
    o.write(ch, log_time_s, publish_time_s);
  });
}

void Recorder::post(Job job) {
  if (closed_) throw std::logic_error("Recorder: post after close");
  pending_.push_back(std::move(job));
  if (!opt_.thread || pending_.size() >= kBatch) commit();
}

void Recorder::run_jobs(std::vector<Job>* jobs) {
  std::vector<Job> run;
  run.swap(*jobs);
  std::lock_guard<std::mutex> lk(file_mutex_);
  for (Job& j : run) {
    out_.text.clear();
    j(out_);
  }
  run.clear();
  if (jobs->empty()) jobs->swap(run);  // keeps the capacity
}

void Recorder::commit() {
  if (pending_.empty()) return;
  if (!opt_.thread) {
    run_jobs(&pending_);
    return;
  }
  std::unique_lock<std::mutex> lk(queue_mutex_);
  if (!error_.empty()) throw std::runtime_error(error_);
  if (!queue_.empty() && queue_.size() + pending_.size() > opt_.queue_messages) {
    ++waits_;
    space_.wait(lk, [&] {
      return queue_.empty() || queue_.size() + pending_.size() <= opt_.queue_messages ||
             !error_.empty();
    });
    if (!error_.empty()) throw std::runtime_error(error_);
  }
  if (queue_.empty()) {
    queue_.swap(pending_);
  } else {
    for (Job& j : pending_) queue_.push_back(std::move(j));
    pending_.clear();
  }
  if (idle_) ready_.notify_one();  // a wake-up is a system call: only when it sleeps
}

void Recorder::thread_main() {
  std::vector<Job> batch;
  for (;;) {
    {
      std::unique_lock<std::mutex> lk(queue_mutex_);
      idle_ = true;
      ready_.wait(lk, [&] { return !queue_.empty() || stop_; });
      idle_ = false;
      if (queue_.empty()) return;  // stopped, everything written
      batch.swap(queue_);
      space_.notify_all();
    }
    std::string error;
    try {
      run_jobs(&batch);
    } catch (const std::exception& e) {
      error = e.what();
    }
    batch.clear();
    if (!error.empty()) {
      std::lock_guard<std::mutex> lk(queue_mutex_);
      if (error_.empty()) error_ = error;
      stop_ = true;
      queue_.clear();
      space_.notify_all();
      return;
    }
  }
}

void Recorder::stop_thread() {
  if (!thread_.joinable()) return;
  {
    std::lock_guard<std::mutex> lk(queue_mutex_);
    stop_ = true;
  }
  ready_.notify_one();
  thread_.join();
}

void Recorder::metadata(const std::string& name, const std::map<std::string, std::string>& md) {
  post([this, name, md](Out&) { w_.add_metadata(name, md); });
}

void Recorder::close() {
  if (closed_) return;
  commit();
  closed_ = true;
  stop_thread();
  {
    std::lock_guard<std::mutex> lk(queue_mutex_);
    if (!error_.empty()) throw std::runtime_error(error_);
  }
  std::lock_guard<std::mutex> lk(file_mutex_);
  w_.close();
}

uint64_t Recorder::message_count() const {
  std::lock_guard<std::mutex> lk(file_mutex_);
  return w_.message_count();
}

uint64_t Recorder::bytes_written() const {
  std::lock_guard<std::mutex> lk(file_mutex_);
  return w_.bytes_written();
}

template <class Msg>
void Recorder::record_device(const Msg& m, const char* topic, const char* schema) {
  post([m, t = step_t_, topic, schema](Out& o) {
    encode(m, &o.text);
    o.write(o.rec_->cached_channel(topic, schema), t, m.t);
  });
}

void Recorder::record(const EncoderReading& m) {
  record_device(m, kTopicEncoders, "vcm.EncoderReading");
}
void Recorder::record(const ImuReading& m) {
  record_device(m, kTopicImu, "vcm.ImuReading");
}
void Recorder::record(const HealthReading& m) {
  record_device(m, kTopicHealth, "vcm.HealthReading");
}
void Recorder::record(const GnssFix& m) {
  record_device(m, kTopicGnss, "vcm.GnssFix");
}
void Recorder::record(const DbwFeedback& m) {
  record_device(m, kTopicDbwFeedback, "vcm.DbwFeedback");
}
void Recorder::record(const StereoFrame& m) {
  if (opt_.camera_hz <= 0.0 || m.t - last_camera_t_ < 1.0 / opt_.camera_hz - 1e-9) return;
  if (m.channels != 1 && m.channels != 3) return;
  last_camera_t_ = m.t;
  post([t = step_t_, stamp = m.t, width = m.width, height = m.height, channels = m.channels,
        left = m.left](Out& o) {
    JsonOut j(&o.text);
    j.begin_object().key("timestamp");
    foxglove_time(&j, stamp);
    j.field("frame_id", "camera_left")
        .field("width", width)
        .field("height", height)
        .field("encoding", channels == 1 ? "mono8" : "rgb8")
        .field("step", width * channels)
        .key("data")
        .base64(left.data(), left.size())
        .end_object();
    o.write(o.rec_->cached_channel(kTopicCamera, "foxglove.RawImage"), t, stamp);
  });
}

void Recorder::record(const LaserScan& m) {
  if (opt_.laser_hz <= 0.0 || m.t - last_laser_t_ < 1.0 / opt_.laser_hz - 1e-9) return;
  last_laser_t_ = m.t;
  post([t = step_t_, m](Out& o) {
    std::vector<uint8_t>& buf = o.rec_->buf_;
    constexpr size_t kStride = 12;
    buf.resize(m.returns.size() * kStride);
    size_t n = 0;
    for (const LaserReturn& r : m.returns) {
      if (!(r.range_m > 0.0f)) continue;  // no return
      const float ce = std::cos(r.elevation);
      const float v[3] = {r.range_m * ce * std::cos(r.azimuth),
                          r.range_m * ce * std::sin(r.azimuth), r.range_m * std::sin(r.elevation)};
      std::memcpy(buf.data() + n * kStride, v, kStride);  // little-endian hosts
      ++n;
    }
    JsonOut j(&o.text);
    j.begin_object().key("timestamp");
    foxglove_time(&j, m.t);
    j.field("frame_id", "laser").key("pose").begin_object();
    j.key("position").begin_object();
    j.field("x", m.mount_x_m).field("y", m.mount_y_m).field("z", m.mount_z_m).end_object();
    j.key("orientation").begin_object();
    j.field("x", 0.0).field("y", 0.0).field("z", 0.0).field("w", 1.0).end_object();
    j.end_object();
    j.field("point_stride", kStride).key("fields").begin_array();
    const char* names[3] = {"x", "y", "z"};
    for (int i = 0; i < 3; ++i) {
      j.begin_object().field("name", names[i]).field("offset", 4 * i).field("type", 7).end_object();
    }
    j.end_array()
        .key("data")
        .base64(buf.data(), n * kStride)
        .field("seq", m.seq)
        .field("max_range_m", m.max_range_m)
        .end_object();
    o.write(o.rec_->cached_channel(kTopicLaser, "foxglove.PointCloud"), t, m.t);
  });
}

void foxglove_time(JsonOut* j, double t_s) {
  const uint64_t ns = to_ns(t_s);
  j->begin_object().field("sec", ns / 1000000000u).field("nsec", ns % 1000000000u).end_object();
}

RecordingDevices wrap_for_recording(Recorder* rec, DriveByWire* dbw, Encoders* enc, Gnss* gnss,
                                    Imu* imu, StereoCamera* stereo, Laser* laser, Health* health) {
  RecordingDevices d;
  if (dbw) d.dbw = std::make_unique<RecDbw>(rec, dbw);
  if (enc) d.encoders = std::make_unique<RecEncoders>(rec, enc);
  if (gnss) d.gnss = std::make_unique<RecReader<Gnss, GnssFix>>(rec, gnss);
  if (imu) d.imu = std::make_unique<RecReader<Imu, ImuReading>>(rec, imu);
  if (stereo) d.stereo = std::make_unique<RecReader<StereoCamera, StereoFrame>>(rec, stereo);
  if (laser) d.laser = std::make_unique<RecReader<Laser, LaserScan>>(rec, laser);
  if (health) d.health = std::make_unique<RecReader<Health, HealthReading>>(rec, health);
  return d;
}

}  // namespace vcm::drivers
