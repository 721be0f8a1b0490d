// The `wire` backend: the vehicle's devices as the vehicle control module meets them on the wire
// (DESIGN.md section 6; ports and layouts in docs/DRIVERS.md).
//
//   CAN bus (udp://HOST:PORT or can://IFACE): drive-by-wire commands out; the unit's reports,
//       the encoders and the IMU in; each frame stamped at its arrival (the kernel's receive
//       time) on the module's clock
//   tcp://HOST:PORT+1  the GNSS receiver's NMEA 0183 (NmeaStreamGnss), or instead a gpsd
//       (gnss_url gpsd://HOST:PORT, GpsdGnss: the vehicle's receiver behind gpsd)
//   tcp://HOST:PORT+2  the sensor stream: laser scans, stereo pairs, video (sensor_stream.hpp),
//       device times mapped onto the module's clock by the smallest arrival - device time seen
//
// The drive-by-wire side: send() keeps the newest command and sends it as a command frame with
// the next counter; pump() repeats it at repeat_hz while it is younger than repeat_for_s (so one
// lost frame does not trip the unit's watchdog, and a control loop that stops sending lets it
// trip). enable() sends a zero-throttle command and an enable (never a disable: a latched fault
// is cleared only by disable(), on purpose). The first frame sent is a zero-throttle command, so
// that a listening unit learns the module's address. feedback() is the last report: ok only when a
// report came within report_timeout_s and it says enabled, no override and no fault.
//
// pump() receives and repeats: call it often (the drive loop does, between its control steps);
// it never blocks. After construction nothing throws but send() on a command that is not
// valid() (the DriveByWire contract); bad frames and records are counted (counts()).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "vcm/drivers/dbw_codec.hpp"
#include "vcm/drivers/device_frames.hpp"
#include "vcm/drivers/devices.hpp"
#include "vcm/drivers/gpsd_gnss.hpp"
#include "vcm/drivers/net.hpp"
#include "vcm/drivers/nmea_gnss.hpp"
#include "vcm/drivers/sample_clock.hpp"
#include "vcm/drivers/sensor_stream.hpp"

namespace vcm::drivers {

/// The ports beside the drive-by-wire address (docs/DRIVERS.md).
constexpr int kNmeaPortOffset = 1;
constexpr int kSensorStreamPortOffset = 2;

struct WireOptions {
  /// The simulated receiver's delay (0.1 s); the datum is the caller's.
  static NmeaStreamOptions default_gnss() {
    NmeaStreamOptions o;
    o.latency_s = 0.1;
    return o;
  }
  HostPort vehicle = HostPort::parse("127.0.0.1:47800");  ///< the drive-by-wire UDP address
  /// The CAN frames elsewhere than UDP at `vehicle`: "can://IFACE" or "udp://HOST:PORT" (a
  /// gateway, a test's fault proxy); "" for `vehicle`.
  std::string can;
  double counts_per_rev = 4096.0;  ///< the encoders' resolution
  double sprocket_radius_m = 0.35;
  double can_latency_s = 0.0;  ///< subtracted from a CAN frame's arrival: its time of validity
  /// The encoders' and the IMU's sample rates: their frames are timed by their counters at these
  /// rates (sample_clock.hpp), not by when they happen to arrive [Hz].
  double encoder_rate_hz = 50.0;
  double imu_rate_hz = 100.0;
  NmeaStreamOptions gnss = default_gnss();  ///< datum and the receiver's smallest latency
  /// Where the fixes come from: "" the NMEA stream at vehicle port + 1; "gpsd://HOST:PORT" a
  /// gpsd (with the datum, course threshold and latency of `gnss`).
  std::string gnss_url;
  bool sensor_stream = true;  ///< connect to the laser / stereo / video stream
  double connect_timeout_s = 5.0;
  /// Command frames per second: 200 Hz, so that a burst of 8 or more lost frames (past the
  /// counter's window of 7) is recovered within 85 ms, before the unit's 100 ms watchdog.
  double repeat_hz = 200.0;
  double repeat_for_s = 0.06;     ///< a command is repeated this long after send() at most
  double report_timeout_s = 0.1;  ///< no report this long: feedback() not ok
  size_t max_queue = 4096;        ///< per device; the oldest go when a reader falls behind
  /// Throws std::invalid_argument naming the field.
  void validate() const;
};

struct WireCounts {
  long frames_in = 0;
  long frames_rejected = 0;  ///< bad datagrams, CRC, length, counters that did not advance
  long frames_foreign = 0;   ///< identifiers nobody here reads (not counted as rejected)
  long commands_sent = 0;
  long send_failures = 0;
  long reports = 0;
  long records = 0;
  long records_rejected = 0;
  long gnss_fixes = 0;        ///< fixes from the NMEA stream or gpsd
  long dropped = 0;           ///< queued messages dropped because a reader fell behind
  long clock_mismatches = 0;  ///< samples timed by their arrival: the device's rate is not ours
  std::string last_reject;
};

/// The drive-by-wire unit as the module sees it.
class WireDbw : public DriveByWire {
 public:
  void send(const DbwCommand& cmd) override;
  DbwFeedback feedback() const override;
  void enable() override;
  void disable() override;

 private:
  friend class WireDevices;
  explicit WireDbw(class WireDevices& owner) : owner_(owner) {}
  class WireDevices& owner_;
};

class WireDevices {
 public:
  using Clock = std::function<double()>;
  /// Opens the bus and connects the streams (waiting up to connect_timeout_s for the vehicle).
  /// Throws std::invalid_argument on bad options, std::runtime_error naming the address and the
  /// reason when the vehicle cannot be reached.
  WireDevices(const WireOptions& options, Clock clock);
  ~WireDevices();
  WireDevices(const WireDevices&) = delete;
  WireDevices& operator=(const WireDevices&) = delete;

  /// Receives what has arrived, repeats the command when due. Never blocks.
  void pump();
  /// When the next repeat of the command is due on the clock (infinity when none is).
  double next_send_due() const;
  /// The descriptors to poll for input now (the bus, the streams still open), into *out.
  void fds(std::vector<int>* out) const;

  DriveByWire& dbw() { return dbw_; }
  Encoders& encoders();
  Gnss& gnss();
  Imu& imu();
  /// The temperatures of the vehicle's controllers (0x074, 0x075): each frame one reading with
  /// the three temperatures it carries, stamped at its arrival.
  Health& health();
  Laser* laser();          ///< null without the sensor stream
  StereoCamera* stereo();  ///< likewise
  VideoCamera* video();    ///< likewise

  /// The last report (nullopt before the first).
  const std::optional<dbw::Report>& last_report() const { return report_; }
  double report_age(double t) const;
  const WireCounts& counts() const { return counts_; }
  /// "" while the streams are up, else which one went down and why.
  std::string stream_status() const;
  const WireOptions& options() const { return opt_; }
  /// Frames of identifiers read by nobody here go to `listener` first (a payload backend); those
  /// it takes (it returns true) are not counted as foreign. t: the frame's time on the clock.
  void set_frame_listener(std::function<bool(const dbw::CanFrame&, double t)> listener) {
    listener_ = std::move(listener);
  }
  /// Sends another device's frame on the bus; false when the send failed.
  bool send_frame(const dbw::CanFrame& f);

 private:
  friend class WireDbw;
  class WireEncoders;
  class WireImu;
  class WireHealth;
  class WireGnss;
  class WireLaser;
  class WireStereo;
  class WireVideo;

  void send_command_frame(double now);
  void send_control(const dbw::Message& m);
  void on_frame(const dbw::CanFrame& f, double t);
  void on_record(stream::Record&& r, double now);
  double stream_time(double device_t, double now);

  WireOptions opt_;
  Clock clock_;
  std::unique_ptr<CanBus> bus_;
  TcpStream nmea_sock_;
  TcpStream stream_sock_;
  std::unique_ptr<NmeaStreamGnss> gnss_;
  std::unique_ptr<GpsdGnss> gpsd_;
  stream::StreamDeframer deframer_;
  WireDbw dbw_;
  std::unique_ptr<WireEncoders> encoders_;
  std::unique_ptr<WireImu> imu_;
  std::unique_ptr<WireHealth> health_;
  std::unique_ptr<WireGnss> gnss_q_;
  std::vector<GnssFix> fix_buf_;
  std::unique_ptr<WireLaser> laser_;
  std::unique_ptr<WireStereo> stereo_;
  std::unique_ptr<WireVideo> video_;

  // Drive-by-wire state.
  DbwCommand cmd_ = DbwCommand::safe_stop();
  double cmd_t_ = -1e9;    ///< when send() last gave a command [s]
  double last_tx_ = -1e9;  ///< when a command frame last went out [s]
  uint8_t cmd_counter_ = 0;
  uint8_t ctl_counter_ = 0;
  std::optional<dbw::Report> report_;
  double report_t_ = -1e9;
  bool have_report_counter_ = false;
  uint8_t report_counter_ = 0;
  bool have_enc_counter_ = false;
  uint8_t enc_counter_ = 0;
  bool have_imu_counter_ = false;
  uint8_t imu_counter_ = 0;
  bool have_accel_counter_ = false, have_rates_counter_ = false;
  uint8_t accel_counter_ = 0, rates_counter_ = 0;
  bool have_health_counter_[2] = {false, false};
  uint8_t health_counter_[2] = {0, 0};
  bool have_imu_accel_ = false, have_imu_rates_ = false;  ///< awaiting their 0x071
  frames::ImuAccel imu_accel_;
  frames::ImuRates imu_rates_;
  frames::CountUnwrapper left_, right_;
  std::optional<SampleClock> enc_clock_, imu_clock_;
  double stream_offset_;  ///< module time - device time, smallest seen (NaN before the first)
  std::string stream_down_;
  WireCounts counts_;
  std::function<bool(const dbw::CanFrame&, double)> listener_;
  std::vector<stream::Record> records_;
  std::vector<char> buf_;
};

}  // namespace vcm::drivers
