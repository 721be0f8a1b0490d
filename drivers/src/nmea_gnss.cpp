#include "vcm/drivers/nmea_gnss.hpp"

#include <fcntl.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <stdexcept>

namespace vcm::drivers {

void NmeaStreamOptions::validate() const {
  fixes.validate();
  if (!(std::isfinite(latency_s) && latency_s >= 0.0 && latency_s < 10.0)) {
    throw std::invalid_argument("NmeaStreamOptions.latency_s must be in [0, 10) s");
  }
  if (!(std::isfinite(flush_after_s) && flush_after_s > 0.0)) {
    throw std::invalid_argument("NmeaStreamOptions.flush_after_s must be finite and > 0");
  }
  if (max_bytes_per_read < 1) {
    throw std::invalid_argument("NmeaStreamOptions.max_bytes_per_read must be >= 1");
  }
}

NmeaStreamGnss::NmeaStreamGnss(Source source, Clock clock, NmeaStreamOptions options)
    : source_(std::move(source)),
      clock_(std::move(clock)),
      opt_((options.validate(), std::move(options))),
      gnss_(opt_.fixes),
      buf_(std::min<size_t>(opt_.max_bytes_per_read, 4096)),
      offset_(NAN) {
  if (!source_ || !clock_) throw std::invalid_argument("NmeaStreamGnss: empty source or clock");
}

void NmeaStreamGnss::read(std::vector<GnssFix>* out) {
  if (!status_.empty()) return;
  const double now = clock_();
  sentences_.clear();
  fixes_.clear();
  size_t total = 0;
  while (total < opt_.max_bytes_per_read) {
    const long n = source_(buf_.data(), std::min(buf_.size(), opt_.max_bytes_per_read - total));
    if (n < 0) {
      status_ = "GNSS source failed or ended";
      reader_.finish(&sentences_);
      break;
    }
    if (n == 0) break;
    reader_.push(std::string_view(buf_.data(), static_cast<size_t>(n)), &sentences_);
    total += static_cast<size_t>(n);
  }
  if (!sentences_.empty()) last_input_ = now;
  // A fix emitted on the learnt end of its cycle arrives with the transport delay only: those
  // set the offset. Others (before the cycle end is learnt, or flushed after a silence) arrive
  // late by up to an epoch: stamped with the offset learnt so far, or dropped before there is one.
  on_time_.clear();
  for (const NmeaSentence& s : sentences_) {
    const size_t before = fixes_.size();
    gnss_.add(s, &fixes_);
    on_time_.resize(fixes_.size(), 0);
    if (fixes_.size() > before && s.type == gnss_.cycle_end()) on_time_.back() = 1;
  }
  if (!status_.empty() || (sentences_.empty() && now - last_input_ > opt_.flush_after_s)) {
    gnss_.flush(&fixes_);
    on_time_.resize(fixes_.size(), 0);
  }
  for (size_t i = 0; i < fixes_.size(); ++i) {
    // The smallest (arrival - receiver time) is the clock offset plus the smallest delay.
    const double offset = now - fixes_[i].t - opt_.latency_s;
    if (on_time_[i] && !(offset_ <= offset)) offset_ = offset;
  }
  for (GnssFix f : fixes_) {
    if (std::isnan(offset_)) {
      ++unstamped_;
      continue;
    }
    f.t += offset_;
    out->push_back(f);
  }
}

NmeaStreamGnss::Source fd_source(int fd) {
  return [fd](char* buf, size_t n) -> long {
    for (;;) {
      const ssize_t r = ::read(fd, buf, n);
      if (r > 0) return static_cast<long>(r);
      if (r == 0) return -1;  // end of file or the other end closed
      if (errno == EINTR) continue;
      if (errno == EAGAIN || errno == EWOULDBLOCK) return 0;
      return -1;
    }
  };
}

int open_serial_port(const std::string& device, int baud) {
  speed_t speed = 0;
  switch (baud) {
    case 4800:
      speed = B4800;
      break;
    case 9600:
      speed = B9600;
      break;
    case 19200:
      speed = B19200;
      break;
    case 38400:
      speed = B38400;
      break;
    case 57600:
      speed = B57600;
      break;
    case 115200:
      speed = B115200;
      break;
    case 230400:
      speed = B230400;
      break;
    case 460800:
      speed = B460800;
      break;
    default:
      throw std::invalid_argument(device + ": baud rate " + std::to_string(baud) +
                                  " (expected 4800, 9600, 19200, 38400, 57600, 115200, 230400 or "
                                  "460800)");
  }
  const int fd = ::open(device.c_str(), O_RDONLY | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) throw std::runtime_error(device + ": cannot open: " + std::strerror(errno));
  termios tio{};
  if (::tcgetattr(fd, &tio) != 0) {
    const std::string why = std::strerror(errno);
    ::close(fd);
    throw std::runtime_error(device + ": not a serial port: " + why);
  }
  ::cfmakeraw(&tio);
  tio.c_cflag |= CLOCAL | CREAD;
  tio.c_cflag &= ~(CSTOPB | PARENB | CRTSCTS);
  tio.c_iflag &= ~(IXON | IXOFF | IXANY);
  // VMIN 1 with O_NONBLOCK: no data is EAGAIN (fd_source's 0) and 0 bytes is a hang-up, as on a
  // pipe (VMIN 0 would make both read 0).
  tio.c_cc[VMIN] = 1;
  tio.c_cc[VTIME] = 0;
  if (::cfsetispeed(&tio, speed) != 0 || ::cfsetospeed(&tio, speed) != 0 ||
      ::tcsetattr(fd, TCSANOW, &tio) != 0) {
    const std::string why = std::strerror(errno);
    ::close(fd);
    throw std::runtime_error(device + ": cannot configure: " + why);
  }
  return fd;
}

}  // namespace vcm::drivers
