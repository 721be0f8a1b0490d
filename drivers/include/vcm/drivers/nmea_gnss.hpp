// A Gnss device over an NMEA 0183 byte stream: a serial port, a socket to a receiver, a pipe.
//
// read() drains what the source has now (it must not block), frames and assembles it
// (nmea.hpp) and stamps each fix on the vehicle's clock. The receiver's epochs are UTC; the
// vehicle's clock is not. The offset between them is learnt as the smallest (arrival time -
// receiver time) seen so far, which is the receiver's clock offset plus the smallest transport
// delay; latency_s (the receiver's and the link's known delay at its smallest) is subtracted, so
// that a fix's t is its time of validity on the vehicle's clock, and the estimator re-applies it
// from there (slip_estimator.hpp). An epoch is emitted when its cycle ends (learnt after two
// epochs; the fixes before that are dropped, having no offset yet), or when no sentence has come
// for flush_after_s (stamped with the offset learnt so far).
//
// A source that fails (returns -1) makes the device stale: read() returns nothing more and
// status() says why; the estimator's GNSS time-out then makes it dead reckon. Throws
// std::invalid_argument from the constructor on bad options or an empty source or clock.
#pragma once

#include <cstddef>
#include <functional>
#include <string>
#include <vector>

#include "vcm/drivers/devices.hpp"
#include "vcm/drivers/nmea.hpp"

namespace vcm::drivers {

struct NmeaStreamOptions {
  NmeaGnssOptions fixes;       ///< datum, course threshold (time_offset_s is learnt, not used)
  double latency_s = 0.05;     ///< the smallest delay from a fix's epoch to its last byte [s]
  double flush_after_s = 0.5;  ///< emit the epoch in progress after this long without a sentence
  size_t max_bytes_per_read = 65536;  ///< bytes drained per read() at most
  /// Throws std::invalid_argument naming the field.
  void validate() const;
};

class NmeaStreamGnss final : public Gnss {
 public:
  /// Reads up to n bytes into buf without blocking: the count (0: nothing now), or -1 when the
  /// source has failed or ended.
  using Source = std::function<long(char* buf, size_t n)>;
  /// The vehicle's clock [s].
  using Clock = std::function<double()>;

  NmeaStreamGnss(Source source, Clock clock, NmeaStreamOptions options = {});
  void read(std::vector<GnssFix>* out) override;

  /// "" while the source works, else why it stopped.
  const std::string& status() const { return status_; }
  const NmeaCounts& counts() const { return reader_.counts(); }
  const NmeaGnss& assembler() const { return gnss_; }
  /// vehicle time - receiver time, learnt (NaN until the first fix on the end of its cycle).
  double clock_offset_s() const { return offset_; }
  /// Fixes dropped because no offset was known yet (the first one or two epochs).
  size_t unstamped() const { return unstamped_; }

 private:
  Source source_;
  Clock clock_;
  NmeaStreamOptions opt_;
  NmeaReader reader_;
  NmeaGnss gnss_;
  std::vector<char> buf_;
  std::vector<NmeaSentence> sentences_;
  std::vector<GnssFix> fixes_;
  std::vector<char> on_time_;  ///< per fix of fixes_: emitted on its cycle's end
  double last_input_ = 0.0;
  double offset_;
  size_t unstamped_ = 0;
  std::string status_;
};

/// A Source over a file descriptor opened non-blocking (a serial port, a pipe, a socket). The
/// descriptor stays the caller's to close.
NmeaStreamGnss::Source fd_source(int fd);

/// Opens a serial port (a tty: /dev/ttyUSB0, /dev/ttyS0, a pty) for reading NMEA: raw 8N1, no
/// flow control, non-blocking, at `baud` (4800, 9600, 19200, 38400, 57600, 115200, 230400 or
/// 460800). Returns the descriptor (the caller closes it). Throws std::invalid_argument for
/// another baud rate and std::runtime_error naming the device and the system's reason when it
/// cannot be opened or configured (not a tty, no permission, ...).
int open_serial_port(const std::string& device, int baud);

}  // namespace vcm::drivers
