#include "vcm/drivers/wire_devices.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

#include "vcm/core/validate.hpp"

namespace vcm::drivers {
namespace {

// Appends to a bounded queue: the oldest message goes when a reader fell behind.
template <class T>
void enqueue(std::vector<T>* q, T&& m, size_t max, long* dropped) {
  if (q->size() >= max) {
    q->erase(q->begin());
    ++*dropped;
  }
  q->push_back(std::move(m));
}

template <class T>
void drain_into(std::vector<T>* q, std::vector<T>* out) {
  for (auto& m : *q) out->push_back(std::move(m));
  q->clear();
}

}  // namespace

void WireOptions::validate() const {
  const check::Fields f("WireOptions");
  f.require(can.empty() || can.rfind("can://", 0) == 0 || can.rfind("udp://", 0) == 0, "can",
            "must be empty, can://IFACE or udp://HOST:PORT");
  f.require(check::positive(counts_per_rev), "counts_per_rev", "must be > 0");
  f.require(check::positive(sprocket_radius_m), "sprocket_radius_m", "must be > 0");
  f.require(check::nonnegative(can_latency_s), "can_latency_s", "must be >= 0");
  f.require(check::in_range(encoder_rate_hz, 1.0, 1000.0), "encoder_rate_hz",
            "must be in [1, 1000]");
  f.require(check::in_range(imu_rate_hz, 1.0, 1000.0), "imu_rate_hz", "must be in [1, 1000]");
  f.require(check::positive(connect_timeout_s), "connect_timeout_s", "must be > 0");
  f.require(check::in_range(repeat_hz, 1.0, 1000.0), "repeat_hz", "must be in [1, 1000]");
  f.require(check::positive(repeat_for_s), "repeat_for_s", "must be > 0");
  f.require(check::positive(report_timeout_s), "report_timeout_s", "must be > 0");
  f.require(max_queue >= 1, "max_queue", "must be >= 1");
  gnss.validate();
  if (!gnss_url.empty()) {
    try {
      (void)parse_gpsd_url(gnss_url);
    } catch (const std::invalid_argument& e) {
      f.fail("gnss_url", e.what());
    }
  }
}

class WireDevices::WireEncoders final : public Encoders {
 public:
  explicit WireEncoders(const WireOptions& o) : o_(o) { q.reserve(o.max_queue); }
  void read(std::vector<EncoderReading>* out) override { drain_into(&q, out); }
  double counts_per_rev() const override { return o_.counts_per_rev; }
  double sprocket_radius_m() const override { return o_.sprocket_radius_m; }
  std::vector<EncoderReading> q;

 private:
  const WireOptions& o_;
};

class WireDevices::WireImu final : public Imu {
 public:
  explicit WireImu(size_t max) { q.reserve(max); }
  void read(std::vector<ImuReading>* out) override { drain_into(&q, out); }
  std::vector<ImuReading> q;
};

class WireDevices::WireHealth final : public Health {
 public:
  void read(std::vector<HealthReading>* out) override { drain_into(&q, out); }
  std::vector<HealthReading> q;
};

class WireDevices::WireGnss final : public Gnss {
 public:
  void read(std::vector<GnssFix>* out) override { drain_into(&q, out); }
  std::vector<GnssFix> q;
};

class WireDevices::WireLaser final : public Laser {
 public:
  void read(std::vector<LaserScan>* out) override { drain_into(&q, out); }
  std::vector<LaserScan> q;
};

class WireDevices::WireStereo final : public StereoCamera {
 public:
  void read(std::vector<StereoFrame>* out) override { drain_into(&q, out); }
  std::vector<StereoFrame> q;
};

class WireDevices::WireVideo final : public VideoCamera {
 public:
  void read(std::vector<CompressedImage>* out) override { drain_into(&q, out); }
  std::vector<CompressedImage> q;
};

// ---- the drive-by-wire unit ----

void WireDbw::send(const DbwCommand& cmd) {
  if (!cmd.valid()) {
    throw std::invalid_argument(
        "DriveByWire::send: command out of range (throttle and brakes must be finite in "
        "[0, 1])");
  }
  owner_.cmd_ = cmd;
  owner_.cmd_t_ = owner_.clock_();
  owner_.send_command_frame(owner_.cmd_t_);
}

DbwFeedback WireDbw::feedback() const {
  DbwFeedback f;
  const double now = owner_.clock_();
  f.t = now;
  const auto& r = owner_.report_;
  if (!r) {
    f.ok = false;
    f.enabled = false;
    f.fault = "no report from the drive-by-wire unit yet";
    return f;
  }
  f.gear = r->gear;
  f.enabled = r->enabled;
  f.override_active = r->override_active;
  const double age = now - owner_.report_t_;
  if (age > owner_.opt_.report_timeout_s) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "no report from the drive-by-wire unit for %.0f ms", 1e3 * age);
    f.ok = false;
    f.fault = buf;
  } else if (r->fault != dbw::FaultCode::kNone) {
    f.ok = false;
    f.fault = std::string("drive-by-wire fault: ") + dbw::to_string(r->fault);
  } else if (r->override_active) {
    f.ok = false;
    f.fault = "driver override";
  } else if (!r->enabled) {
    f.ok = false;
    f.fault = "drive-by-wire disabled";
  }
  return f;
}

void WireDbw::enable() {
  // The unit takes an enable only after a zero-throttle command since the last disable. No
  // disable first: a latched fault must stay latched until someone clears it on purpose.
  owner_.cmd_ = DbwCommand::safe_stop(owner_.cmd_.gear);
  owner_.cmd_t_ = owner_.clock_();
  owner_.send_command_frame(owner_.cmd_t_);
  owner_.send_control(dbw::Enable{});
}

void WireDbw::disable() {
  owner_.send_control(dbw::Disable{});
}

// ---- the devices ----

WireDevices::WireDevices(const WireOptions& options, Clock clock)
    : opt_((options.validate(), options)),
      clock_(std::move(clock)),
      dbw_(*this),
      stream_offset_(std::numeric_limits<double>::quiet_NaN()) {
  if (!clock_) throw std::invalid_argument("WireDevices: a clock is needed");
  encoders_ = std::make_unique<WireEncoders>(opt_);
  enc_clock_.emplace(1.0 / opt_.encoder_rate_hz);
  imu_clock_.emplace(1.0 / opt_.imu_rate_hz);
  imu_ = std::make_unique<WireImu>(opt_.max_queue);
  health_ = std::make_unique<WireHealth>();
  gnss_q_ = std::make_unique<WireGnss>();
  bus_ =
      open_can_bus(opt_.can.empty() ? "udp://" + opt_.vehicle.str() : opt_.can, UdpRole::kConnect);
  if (opt_.gnss_url.empty()) {
    nmea_sock_ = TcpStream::connect(opt_.vehicle.plus(kNmeaPortOffset), opt_.connect_timeout_s);
    gnss_ = std::make_unique<NmeaStreamGnss>(
        [this](char* b, size_t n) { return nmea_sock_.read_some(b, n); }, clock_, opt_.gnss);
  } else {
    GpsdOptions g;
    g.url = opt_.gnss_url;
    g.fixes.datum_lat_deg = opt_.gnss.fixes.datum_lat_deg;
    g.fixes.datum_lon_deg = opt_.gnss.fixes.datum_lon_deg;
    g.fixes.course_min_speed_mps = opt_.gnss.fixes.course_min_speed_mps;
    g.latency_s = opt_.gnss.latency_s;
    g.connect_timeout_s = opt_.connect_timeout_s;
    gpsd_ = std::make_unique<GpsdGnss>(g, clock_);
  }
  if (opt_.sensor_stream) {
    stream_sock_ =
        TcpStream::connect(opt_.vehicle.plus(kSensorStreamPortOffset), opt_.connect_timeout_s);
    laser_ = std::make_unique<WireLaser>();
    stereo_ = std::make_unique<WireStereo>();
    video_ = std::make_unique<WireVideo>();
  }
  buf_.resize(1 << 16);
  // The first frame tells a listening unit where its module is: a zero-throttle command, which
  // a unit that is not enabled ignores (a disable would clear a latched fault).
  cmd_t_ = -1e9;
  send_command_frame(clock_());
}

WireDevices::~WireDevices() = default;

Encoders& WireDevices::encoders() {
  return *encoders_;
}
Gnss& WireDevices::gnss() {
  return *gnss_q_;
}
Health& WireDevices::health() {
  return *health_;
}

Imu& WireDevices::imu() {
  return *imu_;
}
Laser* WireDevices::laser() {
  return laser_.get();
}
StereoCamera* WireDevices::stereo() {
  return stereo_.get();
}
VideoCamera* WireDevices::video() {
  return video_.get();
}

void WireDevices::fds(std::vector<int>* out) const {
  out->clear();
  out->push_back(bus_->fd());
  if (nmea_sock_.open()) out->push_back(nmea_sock_.fd());
  if (gpsd_ && gpsd_->fd() >= 0) out->push_back(gpsd_->fd());
  if (stream_sock_.open()) out->push_back(stream_sock_.fd());
}

double WireDevices::next_send_due() const {
  const double next = last_tx_ + 1.0 / opt_.repeat_hz;
  return next - cmd_t_ <= opt_.repeat_for_s ? next : std::numeric_limits<double>::infinity();
}

double WireDevices::report_age(double t) const {
  return report_ ? t - report_t_ : std::numeric_limits<double>::infinity();
}

std::string WireDevices::stream_status() const {
  if (gnss_ && !gnss_->status().empty()) return "GNSS stream: " + gnss_->status();
  if (gpsd_ && !gpsd_->status().empty()) return "GNSS: " + gpsd_->status();
  return stream_down_;
}

void WireDevices::send_command_frame(double now) {
  dbw::Command c;
  c.throttle = cmd_.throttle;
  c.brake_l = cmd_.brake_l;
  c.brake_r = cmd_.brake_r;
  c.gear = cmd_.gear;
  cmd_counter_ = static_cast<uint8_t>((cmd_counter_ + 1) & 0x0F);
  c.counter = cmd_counter_;
  if (bus_->send(dbw::encode(c)))
    ++counts_.commands_sent;
  else
    ++counts_.send_failures;
  last_tx_ = now;
}

void WireDevices::send_control(const dbw::Message& m) {
  ctl_counter_ = static_cast<uint8_t>((ctl_counter_ + 1) & 0x0F);
  dbw::Message msg = m;
  if (auto* e = std::get_if<dbw::Enable>(&msg)) e->counter = ctl_counter_;
  if (auto* d = std::get_if<dbw::Disable>(&msg)) d->counter = ctl_counter_;
  if (!bus_->send(dbw::encode(msg))) ++counts_.send_failures;
}

bool WireDevices::send_frame(const dbw::CanFrame& f) {
  return bus_->send(f);  // failures counted by the bus
}

void WireDevices::on_frame(const dbw::CanFrame& f, double t) {
  ++counts_.frames_in;
  auto reject = [&](const std::string& why) {
    ++counts_.frames_rejected;
    counts_.last_reject = why;
  };
  if (f.id == dbw::kReportId) {
    const dbw::Decoded d = dbw::decode(f);
    if (d.status != dbw::DecodeStatus::kOk) return reject("report: " + d.reason);
    const auto& r = std::get<dbw::Report>(d.message);
    // After a silence longer than the counter's window the sequence starts over.
    const bool resync = t - report_t_ > opt_.report_timeout_s;
    if (have_report_counter_ && !resync && !dbw::counter_advanced(report_counter_, r.counter)) {
      return reject("report: counter did not advance");
    }
    have_report_counter_ = true;
    report_counter_ = r.counter;
    report_ = r;
    report_t_ = t;
    ++counts_.reports;
    return;
  }
  if (!frames::is_device_id(f.id)) {
    if (listener_ && listener_(f, t)) return;
    ++counts_.frames_foreign;
    return;
  }
  const frames::DeviceDecoded d = frames::decode_device(f);
  if (d.status != dbw::DecodeStatus::kOk) return reject(d.reason);
  if (const auto* e = std::get_if<frames::EncoderCounts>(&d.message)) {
    if (have_enc_counter_ && !dbw::counter_advanced(enc_counter_, e->counter)) {
      return reject("encoders: counter did not advance");
    }
    const int adv = have_enc_counter_ ? (e->counter - enc_counter_) & 15 : 1;
    have_enc_counter_ = true;
    enc_counter_ = e->counter;
    EncoderReading m;
    m.t = enc_clock_->stamp(adv, t) - opt_.can_latency_s;
    counts_.clock_mismatches = enc_clock_->mismatches() + imu_clock_->mismatches();
    m.left_counts = left_.update(e->left);
    m.right_counts = right_.update(e->right);
    enqueue(&encoders_->q, std::move(m), opt_.max_queue, &counts_.dropped);
  } else if (const auto* s = std::get_if<frames::ImuSample>(&d.message)) {
    if (have_imu_counter_ && !dbw::counter_advanced(imu_counter_, s->counter)) {
      return reject("IMU: counter did not advance");
    }
    const int adv = have_imu_counter_ ? (s->counter - imu_counter_) & 15 : 1;
    have_imu_counter_ = true;
    imu_counter_ = s->counter;
    ImuReading m;
    m.t = imu_clock_->stamp(adv, t) - opt_.can_latency_s;
    counts_.clock_mismatches = enc_clock_->mismatches() + imu_clock_->mismatches();
    m.yaw_rate = s->yaw_rate;
    m.roll = s->roll;
    m.pitch = s->pitch;
    // A 6-axis sample: its two other frames came first with the same counter.
    if (have_imu_accel_ && have_imu_rates_ && imu_accel_.counter == s->counter &&
        imu_rates_.counter == s->counter) {
      m.six_axis = true;
      m.accel_x = imu_accel_.x;
      m.accel_y = imu_accel_.y;
      m.accel_z = imu_accel_.z;
      m.roll_rate = imu_rates_.roll_rate;
      m.pitch_rate = imu_rates_.pitch_rate;
    }
    have_imu_accel_ = have_imu_rates_ = false;
    enqueue(&imu_->q, std::move(m), opt_.max_queue, &counts_.dropped);
  } else if (const auto* a = std::get_if<frames::ImuAccel>(&d.message)) {
    // Joined with the next 0x071 of its counter.
    if (have_accel_counter_ && !dbw::counter_advanced(accel_counter_, a->counter)) {
      return reject("IMU specific force: counter did not advance");
    }
    have_accel_counter_ = true;
    accel_counter_ = a->counter;
    imu_accel_ = *a;
    have_imu_accel_ = true;
  } else if (const auto* r = std::get_if<frames::ImuRates>(&d.message)) {
    if (have_rates_counter_ && !dbw::counter_advanced(rates_counter_, r->counter)) {
      return reject("IMU rates: counter did not advance");
    }
    have_rates_counter_ = true;
    rates_counter_ = r->counter;
    imu_rates_ = *r;
    have_imu_rates_ = true;
  } else if (const auto* h = std::get_if<frames::HealthPowertrain>(&d.message)) {
    if (have_health_counter_[0] && !dbw::counter_advanced(health_counter_[0], h->counter)) {
      return reject("health (powertrain): counter did not advance");
    }
    have_health_counter_[0] = true;
    health_counter_[0] = h->counter;
    HealthReading m;
    m.t = t - opt_.can_latency_s;
    m[HealthSensor::kCoolant] = h->coolant_c;
    m[HealthSensor::kTransOil] = h->trans_oil_c;
    m[HealthSensor::kElectronics] = h->electronics_c;
    enqueue(&health_->q, std::move(m), opt_.max_queue, &counts_.dropped);
  } else if (const auto* b = std::get_if<frames::HealthBrakes>(&d.message)) {
    if (have_health_counter_[1] && !dbw::counter_advanced(health_counter_[1], b->counter)) {
      return reject("health (brakes): counter did not advance");
    }
    have_health_counter_[1] = true;
    health_counter_[1] = b->counter;
    HealthReading m;
    m.t = t - opt_.can_latency_s;
    m[HealthSensor::kBrakeL] = b->brake_l_c;
    m[HealthSensor::kBrakeR] = b->brake_r_c;
    m.ambient_c = b->ambient_c;
    enqueue(&health_->q, std::move(m), opt_.max_queue, &counts_.dropped);
  }
}

double WireDevices::stream_time(double device_t, double now) {
  const double off = now - device_t;
  if (std::isnan(stream_offset_) || off < stream_offset_) stream_offset_ = off;
  return device_t + stream_offset_;
}

void WireDevices::on_record(stream::Record&& r, double now) {
  ++counts_.records;
  constexpr size_t kFrames = 8;  // camera frames waiting at most
  if (auto* s = std::get_if<LaserScan>(&r)) {
    s->t = stream_time(s->t, now);
    enqueue(&laser_->q, std::move(*s), kFrames, &counts_.dropped);
  } else if (auto* p = std::get_if<StereoFrame>(&r)) {
    p->t = stream_time(p->t, now);
    enqueue(&stereo_->q, std::move(*p), kFrames, &counts_.dropped);
  } else if (auto* v = std::get_if<CompressedImage>(&r)) {
    v->t = stream_time(v->t, now);
    enqueue(&video_->q, std::move(*v), kFrames, &counts_.dropped);
  }
}

void WireDevices::pump() {
  const double now = clock_();
  // The CAN frames, each at its kernel receive time.
  for (int i = 0; i < 4096; ++i) {
    dbw::CanFrame f;
    double age = 0.0;
    const RecvStatus st = bus_->receive(&f, &age);
    if (st == RecvStatus::kNone || st == RecvStatus::kFailed) break;
    if (st == RecvStatus::kBad) {
      ++counts_.frames_rejected;
      counts_.last_reject = "a datagram that holds no CAN frame";
      continue;
    }
    on_frame(f, now - age);
  }
  // The receiver's sentences, stamped as they come.
  fix_buf_.clear();
  if (gnss_) gnss_->read(&fix_buf_);
  if (gpsd_) gpsd_->read(&fix_buf_);
  counts_.gnss_fixes += static_cast<long>(fix_buf_.size());
  for (auto& fx : fix_buf_) enqueue(&gnss_q_->q, std::move(fx), opt_.max_queue, &counts_.dropped);
  // The sensor stream.
  if (stream_sock_.open()) {
    for (int i = 0; i < 64; ++i) {
      const long n = stream_sock_.read_some(buf_.data(), buf_.size());
      if (n < 0) {
        stream_down_ = "sensor stream closed by the vehicle";
        break;
      }
      if (n == 0) break;
      records_.clear();
      const size_t bad_before = deframer_.counts().bad_crc + deframer_.counts().bad_header +
                                deframer_.counts().too_long + deframer_.counts().malformed;
      deframer_.push(std::string_view(buf_.data(), static_cast<size_t>(n)), &records_);
      const size_t bad_after = deframer_.counts().bad_crc + deframer_.counts().bad_header +
                               deframer_.counts().too_long + deframer_.counts().malformed;
      counts_.records_rejected += static_cast<long>(bad_after - bad_before);
      for (auto& r : records_) on_record(std::move(r), now);
    }
  }
  // The newest command again, while it is fresh.
  const double period = 1.0 / opt_.repeat_hz;
  if (now - cmd_t_ <= opt_.repeat_for_s && now - last_tx_ >= period - 1e-4) {
    send_command_frame(now);
  }
  counts_.send_failures = bus_->send_failures();
}

}  // namespace vcm::drivers
