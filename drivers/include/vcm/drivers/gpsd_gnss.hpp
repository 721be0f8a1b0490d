// A Gnss device from gpsd over TCP (`gpsd://HOST:PORT`, default localhost:2947; HOST an IPv4
// address or localhost). On connecting it sends ?WATCH={"enable":true,"json":true} and reads
// the reports, one JSON object per line (gpsd_json.hpp turns them into fixes).
//
// read() never blocks: it drains what has arrived (at most max_bytes_per_read) and appends the
// fixes. A fix's t is the receiver's UTC mapped onto the vehicle's clock by the smallest
// (arrival - receiver time) seen so far, less latency_s, as NmeaStreamGnss does (nmea_gnss.hpp);
// with receiver_time it is the receiver's UTC [s since 1970-01-01] as is (logs, tests). Lines
// longer than max_line_bytes and lines that are not a report are counted and skipped.
//
// When gpsd goes away (closes, resets), read() returns nothing and status() says why; it tries
// again after retry_min_s, doubling the wait up to retry_max_s, each attempt without blocking,
// and sends the WATCH again once connected. The datum and the last fix time stay.
//
// Throws std::invalid_argument from the constructor on bad options or a malformed URL, and
// std::runtime_error when gpsd cannot be reached within connect_timeout_s, saying so:
// "gpsd://localhost:2947: connection refused: is gpsd running?".
#pragma once

#include <cstddef>
#include <functional>
#include <string>
#include <vector>

#include "vcm/drivers/devices.hpp"
#include "vcm/drivers/gpsd_json.hpp"
#include "vcm/drivers/net.hpp"

namespace vcm::drivers {

/// gpsd's default address.
constexpr int kGpsdDefaultPort = 2947;

/// `gpsd://HOST:PORT`, `gpsd://HOST` or `gpsd://` (localhost, port 2947). Throws
/// std::invalid_argument naming what was expected.
HostPort parse_gpsd_url(const std::string& url);

struct GpsdOptions {
  std::string url = "gpsd://localhost:2947";
  GpsdFixOptions fixes;            ///< datum, course threshold, device
  double latency_s = 0.05;         ///< the smallest delay from a fix's epoch to its report [s]
  bool receiver_time = false;      ///< t = the receiver's UTC, not the vehicle's clock
  double connect_timeout_s = 2.0;  ///< the first connection, in the constructor
  double retry_min_s = 0.1;        ///< the first wait before a reconnection [s]
  double retry_max_s = 5.0;        ///< the longest wait between attempts [s]
  size_t max_line_bytes = 65536;   ///< a longer report is dropped (a SKY of 60 satellites: 6 kB)
  size_t max_bytes_per_read = 1 << 20;  ///< bytes drained per read() at most
  /// Throws std::invalid_argument naming the field.
  void validate() const;
};

struct GpsdCounts {
  size_t lines = 0;
  size_t bad = 0;       ///< lines that are not a report (bad JSON, no class, a wrong type)
  size_t too_long = 0;  ///< lines over max_line_bytes, dropped
  size_t other = 0;     ///< reports of other classes (VERSION, DEVICES, WATCH, ERROR, ...)
  size_t connects = 0;  ///< connections made (the first included)
  size_t disconnects = 0;
  std::string last_bad;  ///< the reason of the last bad line
};

class GpsdGnss final : public Gnss {
 public:
  /// The vehicle's clock [s].
  using Clock = std::function<double()>;
  GpsdGnss(GpsdOptions options, Clock clock);
  ~GpsdGnss() override;
  GpsdGnss(const GpsdGnss&) = delete;
  GpsdGnss& operator=(const GpsdGnss&) = delete;

  void read(std::vector<GnssFix>* out) override;

  /// "" while connected to gpsd, else why not and when it tries again.
  const std::string& status() const { return status_; }
  bool connected() const { return state_ == State::kWatching; }
  /// The socket to poll for input (-1 while not connected).
  int fd() const { return state_ == State::kWatching ? fd_ : -1; }
  const GpsdCounts& counts() const { return counts_; }
  const GpsdFixes& fixes() const { return fixes_; }
  /// vehicle time - receiver time, learnt (NaN before the first fix).
  double clock_offset_s() const { return offset_ - first_utc_; }
  /// The address in the URL.
  const HostPort& address() const { return at_; }

 private:
  enum class State : unsigned char { kIdle, kConnecting, kWatching };
  void start_connect(double now);
  void check_connect(double now);
  void lost(const std::string& why, double now);
  bool send_watch();
  void line(std::string_view text, std::vector<GnssFix>* out);

  GpsdOptions opt_;
  Clock clock_;
  HostPort at_;
  GpsdFixes fixes_;
  State state_ = State::kIdle;
  int fd_ = -1;
  double retry_at_ = 0.0;
  double retry_wait_;
  GpsdLineBuffer lines_;
  std::vector<std::string> line_buf_;
  std::vector<char> buf_;
  std::vector<GnssFix> got_;
  double offset_;     ///< vehicle time - (receiver time - first_utc_)
  double first_utc_;  ///< the first fix's receiver time
  GpsdCounts counts_;
  std::string status_;
};

}  // namespace vcm::drivers
