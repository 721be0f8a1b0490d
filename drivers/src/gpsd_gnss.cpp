#include "vcm/drivers/gpsd_gnss.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <thread>

#include "vcm/core/validate.hpp"

namespace vcm::drivers {
namespace {

constexpr char kWatch[] = "?WATCH={\"enable\":true,\"json\":true}\n";

std::string reason(int err) {
  if (err == ECONNREFUSED) return "connection refused: is gpsd running?";
  if (err == ETIMEDOUT) return "timed out: is gpsd running and reachable?";
  std::string s = std::strerror(err);
  if (!s.empty()) s[0] = static_cast<char>(std::tolower(static_cast<unsigned char>(s[0])));
  return s;
}

sockaddr_in address_of(const HostPort& hp) {
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(hp.port);
  const std::string host = hp.host == "localhost" ? "127.0.0.1" : hp.host;
  if (inet_pton(AF_INET, host.c_str(), &a.sin_addr) != 1) {
    throw std::invalid_argument("'" + hp.host + "': expected an IPv4 address or localhost");
  }
  return a;
}

}  // namespace

HostPort parse_gpsd_url(const std::string& url) {
  const std::string scheme = "gpsd://";
  if (url.rfind(scheme, 0) != 0) {
    throw std::invalid_argument("'" + url +
                                "': expected gpsd://HOST:PORT (e.g. gpsd://localhost:2947)");
  }
  std::string rest = url.substr(scheme.size());
  if (!rest.empty() && rest.back() == '/') rest.pop_back();
  if (rest.empty()) rest = "localhost";
  if (rest.find(':') == std::string::npos) rest += ":" + std::to_string(kGpsdDefaultPort);
  try {
    return HostPort::parse(rest);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(url + ": " + e.what());
  }
}

void GpsdOptions::validate() const {
  const check::Fields f("GpsdOptions");
  (void)parse_gpsd_url(url);
  fixes.validate();
  f.require(check::in_range(latency_s, 0.0, 10.0), "latency_s", "must be in [0, 10] s");
  f.require(check::positive(connect_timeout_s), "connect_timeout_s", "must be > 0");
  f.require(check::positive(retry_min_s), "retry_min_s", "must be > 0");
  f.require(std::isfinite(retry_max_s) && retry_max_s >= retry_min_s, "retry_max_s",
            "must be finite and >= retry_min_s");
  f.require(max_line_bytes >= 256, "max_line_bytes", "must be >= 256");
  f.require(max_bytes_per_read >= 1, "max_bytes_per_read", "must be >= 1");
}

GpsdGnss::GpsdGnss(GpsdOptions options, Clock clock)
    : opt_((options.validate(), std::move(options))),
      clock_(std::move(clock)),
      at_(parse_gpsd_url(opt_.url)),
      fixes_(opt_.fixes),
      retry_wait_(opt_.retry_min_s),
      lines_(opt_.max_line_bytes),
      buf_(4096),
      offset_(NAN),
      first_utc_(NAN) {
  if (!clock_) throw std::invalid_argument("GpsdGnss: a clock is needed");
  // The first connection waits (up to connect_timeout_s), so that a gpsd that is not there is
  // an error at the start, not a silent GNSS outage.
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::duration<double>(opt_.connect_timeout_s);
  auto left_ms = [&] {
    return std::chrono::duration<double, std::milli>(deadline - std::chrono::steady_clock::now())
        .count();
  };
  for (;;) {
    start_connect(clock_());
    while (state_ == State::kConnecting) {
      pollfd p{fd_, POLLOUT, 0};
      (void)::poll(&p, 1, static_cast<int>(std::clamp(left_ms(), 0.0, 20.0)));
      check_connect(clock_());
      if (state_ == State::kConnecting && left_ms() <= 0.0) lost(reason(ETIMEDOUT), clock_());
    }
    if (state_ == State::kWatching) break;
    if (left_ms() <= 0.0)
      throw std::runtime_error(status_.substr(0, status_.find("; trying again")));
    std::this_thread::sleep_for(
        std::chrono::duration<double, std::milli>(std::min(50.0, std::max(0.0, left_ms()))));
  }
  retry_wait_ = opt_.retry_min_s;
}

GpsdGnss::~GpsdGnss() {
  if (fd_ >= 0) ::close(fd_);
}

void GpsdGnss::start_connect(double now) {
  const sockaddr_in addr = address_of(at_);
  fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd_ < 0) {
    lost(reason(errno), now);
    return;
  }
  state_ = State::kConnecting;
  if (::connect(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) == 0) {
    check_connect(now);
  } else if (errno != EINPROGRESS) {
    lost(reason(errno), now);
  }
}

void GpsdGnss::check_connect(double now) {
  if (state_ != State::kConnecting) return;
  pollfd p{fd_, POLLOUT, 0};
  const int r = ::poll(&p, 1, 0);
  if (r == 0) return;  // still in progress
  int err = 0;
  socklen_t len = sizeof err;
  if (r < 0) {
    err = errno;
  } else if (::getsockopt(fd_, SOL_SOCKET, SO_ERROR, &err, &len) < 0) {
    err = errno;
  }
  if (err != 0) {
    lost(reason(err), now);
    return;
  }
  const int one = 1;
  ::setsockopt(fd_, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  state_ = State::kWatching;
  if (!send_watch()) {
    lost(std::string("cannot send the WATCH: ") + reason(errno), now);
    return;
  }
  ++counts_.connects;
  status_.clear();
  retry_wait_ = opt_.retry_min_s;
  lines_.clear();
  fixes_.reset_sky();
}

bool GpsdGnss::send_watch() {
  const size_t n = sizeof kWatch - 1;
  const ssize_t w = ::send(fd_, kWatch, n, MSG_NOSIGNAL);
  return w == static_cast<ssize_t>(n);
}

void GpsdGnss::lost(const std::string& why, double now) {
  if (state_ == State::kWatching) ++counts_.disconnects;
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  state_ = State::kIdle;
  retry_at_ = now + retry_wait_;
  char wait[32];
  std::snprintf(wait, sizeof wait, "%g", retry_wait_);
  status_ = opt_.url + ": " + why + "; trying again in " + wait + " s";
  retry_wait_ = std::min(2.0 * retry_wait_, opt_.retry_max_s);
}

void GpsdGnss::read(std::vector<GnssFix>* out) {
  const double now = clock_();
  if (state_ == State::kIdle && now >= retry_at_) start_connect(now);
  if (state_ == State::kConnecting) check_connect(now);
  if (state_ != State::kWatching) return;
  got_.clear();
  size_t total = 0;
  while (total < opt_.max_bytes_per_read) {
    const size_t want = std::min(buf_.size(), opt_.max_bytes_per_read - total);
    const ssize_t n = ::recv(fd_, buf_.data(), want, 0);
    if (n == 0) {
      lost("connection closed by gpsd", now);
      break;
    }
    if (n < 0) {
      if (errno == EINTR) continue;
      if (errno != EAGAIN && errno != EWOULDBLOCK) lost(reason(errno), now);
      break;
    }
    total += static_cast<size_t>(n);
    line_buf_.clear();
    const size_t long_before = lines_.too_long();
    lines_.push(std::string_view(buf_.data(), static_cast<size_t>(n)), &line_buf_);
    counts_.too_long += lines_.too_long() - long_before;
    counts_.lines += lines_.too_long() - long_before;
    for (const std::string& l : line_buf_) line(l, &got_);
  }
  for (GnssFix f : got_) {
    if (!opt_.receiver_time) {
      // The smallest (arrival - receiver time) is the clock offset plus the smallest delay.
      // Receiver times are taken from the first fix's, to keep their precision.
      if (std::isnan(first_utc_)) first_utc_ = f.t;
      const double u = f.t - first_utc_;
      const double offset = now - u - opt_.latency_s;
      if (!(offset_ <= offset)) offset_ = offset;
      f.t = u + offset_;
    }
    out->push_back(f);
  }
}

void GpsdGnss::line(std::string_view text, std::vector<GnssFix>* out) {
  ++counts_.lines;
  if (text.find_first_not_of(" \t\r") == std::string_view::npos) return;
  const GpsdReport r = parse_gpsd_line(text);
  if (r.kind == GpsdClass::kBad) {
    ++counts_.bad;
    counts_.last_bad = r.error;
    return;
  }
  if (r.kind == GpsdClass::kOther) {
    ++counts_.other;
    return;
  }
  fixes_.add(r, out);
}

}  // namespace vcm::drivers
