#include "vcm/drivers/net.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/uio.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <ctime>
#include <stdexcept>

namespace vcm::drivers {
namespace {

std::string sys_error(int err) {
  return std::strerror(err);
}

void set_nonblocking(int fd) {
  const int flags = fcntl(fd, F_GETFL, 0);
  if (flags < 0 || fcntl(fd, F_SETFL, flags | O_NONBLOCK) < 0) {
    throw std::runtime_error("fcntl(O_NONBLOCK): " + sys_error(errno));
  }
}

sockaddr_in to_sockaddr(const HostPort& hp) {
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(hp.port);
  const std::string host = hp.host == "localhost" ? "127.0.0.1" : hp.host;
  if (inet_pton(AF_INET, host.c_str(), &a.sin_addr) != 1) {
    throw std::invalid_argument("'" + hp.host + "': expected an IPv4 address or localhost");
  }
  return a;
}

void enable_timestamps(int fd) {
  const int one = 1;
  setsockopt(fd, SOL_SOCKET, SO_TIMESTAMPNS, &one, sizeof one);
}

// recvmsg with the kernel's receive time: how long ago it came [s] in *age_s.
ssize_t recv_stamped(int fd, void* buf, size_t n, sockaddr_in* from, double* age_s) {
  iovec iov{buf, n};
  alignas(cmsghdr) char control[CMSG_SPACE(sizeof(timespec))];
  msghdr msg{};
  msg.msg_name = from;
  msg.msg_namelen = from ? sizeof(*from) : 0;
  msg.msg_iov = &iov;
  msg.msg_iovlen = 1;
  msg.msg_control = control;
  msg.msg_controllen = sizeof control;
  const ssize_t r = recvmsg(fd, &msg, MSG_DONTWAIT);
  if (r < 0 || !age_s) return r;
  *age_s = 0.0;
  for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c; c = CMSG_NXTHDR(&msg, c)) {
    if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SCM_TIMESTAMPNS) {
      timespec rx;
      std::memcpy(&rx, CMSG_DATA(c), sizeof rx);
      timespec now;
      clock_gettime(CLOCK_REALTIME, &now);
      const double age = static_cast<double>(now.tv_sec - rx.tv_sec) +
                         1e-9 * static_cast<double>(now.tv_nsec - rx.tv_nsec);
      // A clock step between the two readings must not give a nonsense age.
      *age_s = age > 0.0 && age < 1.0 ? age : 0.0;
    }
  }
  return r;
}

bool same_addr(const sockaddr_in& a, const sockaddr_in& b) {
  return a.sin_addr.s_addr == b.sin_addr.s_addr && a.sin_port == b.sin_port;
}

class UdpCanBus final : public CanBus {
 public:
  UdpCanBus(const HostPort& hp, UdpRole role) : role_(role), where_(hp) {
    const sockaddr_in addr = to_sockaddr(hp);
    fd_ = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    if (fd_ < 0) throw std::runtime_error("udp://" + hp.str() + ": socket: " + sys_error(errno));
    try {
      set_nonblocking(fd_);
      enable_timestamps(fd_);
      if (role == UdpRole::kListen) {
        // No SO_REUSEADDR: on UDP it would let a second listener share the port silently.
        if (bind(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) < 0) {
          throw std::runtime_error("udp://" + hp.str() + ": bind: " + sys_error(errno));
        }
      } else {
        peer_ = addr;
        have_peer_ = true;
      }
    } catch (...) {
      ::close(fd_);
      throw;
    }
  }
  ~UdpCanBus() override { ::close(fd_); }

  bool send(const dbw::CanFrame& f) override {
    if (!have_peer_) {
      ++send_failures_;
      return false;
    }
    const auto d = dbw::to_datagram(f);
    const ssize_t n = sendto(fd_, d.data(), d.size(), MSG_DONTWAIT,
                             reinterpret_cast<const sockaddr*>(&peer_), sizeof peer_);
    if (n != static_cast<ssize_t>(d.size())) {
      // A connecting end whose peer is not up yet gets ECONNREFUSED back: not fatal.
      if (n < 0) error_ = "sendto: " + sys_error(errno);
      ++send_failures_;
      return false;
    }
    return true;
  }

  RecvStatus receive(dbw::CanFrame* f, double* age_s) override {
    uint8_t buf[64];
    sockaddr_in from{};
    const ssize_t n = recv_stamped(fd_, buf, sizeof buf, &from, age_s);
    if (n < 0) {
      if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR || errno == ECONNREFUSED) {
        return RecvStatus::kNone;
      }
      error_ = "recvfrom: " + sys_error(errno);
      return RecvStatus::kFailed;
    }
    // A connecting end takes datagrams from its peer only.
    if (role_ == UdpRole::kConnect && !same_addr(from, peer_)) return RecvStatus::kBad;
    dbw::CanFrame frame;
    if (!dbw::from_datagram(buf, static_cast<size_t>(n), &frame)) return RecvStatus::kBad;
    if (role_ == UdpRole::kListen) {
      peer_ = from;
      have_peer_ = true;
    }
    *f = frame;
    return RecvStatus::kFrame;
  }

  int fd() const override { return fd_; }
  std::string describe() const override {
    return std::string("udp://") + where_.str() + (role_ == UdpRole::kListen ? " (listening)" : "");
  }

 private:
  int fd_ = -1;
  UdpRole role_;
  HostPort where_;
  sockaddr_in peer_{};
  bool have_peer_ = false;
};

class SocketCanBus final : public CanBus {
 public:
  explicit SocketCanBus(const std::string& iface) : iface_(iface) {
    if (iface.empty() || iface.size() >= IFNAMSIZ) {
      throw std::invalid_argument("can://" + iface + ": expected an interface name (e.g. can0)");
    }
    fd_ = socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW);
    if (fd_ < 0) throw std::runtime_error("can://" + iface + ": socket: " + sys_error(errno));
    ifreq ifr{};
    std::strncpy(ifr.ifr_name, iface.c_str(), IFNAMSIZ - 1);
    if (ioctl(fd_, SIOCGIFINDEX, &ifr) < 0) {
      const int err = errno;
      ::close(fd_);
      throw std::runtime_error("can://" + iface + ": no such interface: " + sys_error(err));
    }
    sockaddr_can addr{};
    addr.can_family = AF_CAN;
    addr.can_ifindex = ifr.ifr_ifindex;
    if (bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) < 0) {
      const int err = errno;
      ::close(fd_);
      throw std::runtime_error("can://" + iface + ": bind: " + sys_error(err));
    }
    try {
      set_nonblocking(fd_);
      enable_timestamps(fd_);
    } catch (...) {
      ::close(fd_);
      throw;
    }
  }
  ~SocketCanBus() override { ::close(fd_); }

  bool send(const dbw::CanFrame& f) override {
    can_frame cf{};
    cf.can_id = f.id & CAN_SFF_MASK;
    cf.can_dlc = f.dlc;
    std::memcpy(cf.data, f.data.data(), 8);
    const ssize_t n = ::write(fd_, &cf, sizeof cf);
    if (n != static_cast<ssize_t>(sizeof cf)) {
      if (n < 0) error_ = "write: " + sys_error(errno);
      ++send_failures_;
      return false;
    }
    return true;
  }

  RecvStatus receive(dbw::CanFrame* f, double* age_s) override {
    can_frame cf{};
    const ssize_t n = recv_stamped(fd_, &cf, sizeof cf, nullptr, age_s);
    if (n < 0) {
      if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) return RecvStatus::kNone;
      error_ = "read: " + sys_error(errno);
      return RecvStatus::kFailed;
    }
    if (n != static_cast<ssize_t>(sizeof cf) ||
        (cf.can_id & (CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_ERR_FLAG)) || cf.can_dlc > 8) {
      return RecvStatus::kBad;
    }
    f->id = cf.can_id & CAN_SFF_MASK;
    f->dlc = cf.can_dlc;
    f->data = {};
    std::memcpy(f->data.data(), cf.data, cf.can_dlc);
    return RecvStatus::kFrame;
  }

  int fd() const override { return fd_; }
  std::string describe() const override { return "can://" + iface_; }

 private:
  int fd_ = -1;
  std::string iface_;
};

}  // namespace

HostPort HostPort::parse(const std::string& text) {
  const size_t colon = text.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 == text.size()) {
    throw std::invalid_argument("'" + text + "': expected HOST:PORT (e.g. 127.0.0.1:47800)");
  }
  HostPort hp;
  hp.host = text.substr(0, colon);
  const std::string port = text.substr(colon + 1);
  if (port.find_first_not_of("0123456789") != std::string::npos || port.size() > 5 ||
      std::stol(port) > 65535) {
    throw std::invalid_argument("'" + text + "': the port must be a number in [0, 65535]");
  }
  hp.port = static_cast<uint16_t>(std::stol(port));
  (void)to_sockaddr(hp);  // checks the host
  return hp;
}

std::string HostPort::str() const {
  return host + ":" + std::to_string(port);
}

HostPort HostPort::plus(int offset) const {
  const long p = static_cast<long>(port) + offset;
  if (p < 0 || p > 65535) {
    throw std::invalid_argument(str() + ": port + " + std::to_string(offset) + " is not a port");
  }
  HostPort hp = *this;
  hp.port = static_cast<uint16_t>(p);
  return hp;
}

std::unique_ptr<CanBus> open_can_bus(const std::string& url, UdpRole role) {
  if (url.rfind("udp://", 0) == 0) {
    return std::make_unique<UdpCanBus>(HostPort::parse(url.substr(6)), role);
  }
  if (url.rfind("can://", 0) == 0) return std::make_unique<SocketCanBus>(url.substr(6));
  throw std::invalid_argument("'" + url + "': expected udp://HOST:PORT or can://IFACE");
}

bool socketcan_available(const std::string& iface) {
  try {
    SocketCanBus bus(iface);
    return true;
  } catch (const std::exception&) {
    return false;
  }
}

// ---- TCP ----

TcpStream TcpStream::connect(const HostPort& to, double timeout_s) {
  const sockaddr_in addr = to_sockaddr(to);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  std::string last = "timed out";
  do {
    const int fd = socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
    if (fd < 0) throw std::runtime_error("tcp://" + to.str() + ": socket: " + sys_error(errno));
    // Non-blocking, so that a listener that never answers (its backlog full) cannot hold us
    // past the deadline.
    int err = 0;
    if (::connect(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) < 0) err = errno;
    if (err == EINPROGRESS) {
      const double left =
          std::chrono::duration<double>(deadline - std::chrono::steady_clock::now()).count();
      pollfd p{fd, POLLOUT, 0};
      const int r = poll(&p, 1, left > 0.0 ? static_cast<int>(std::ceil(left * 1e3)) : 0);
      if (r == 0) {
        err = ETIMEDOUT;
      } else if (r < 0) {
        err = errno;
      } else {
        socklen_t len = sizeof err;
        if (getsockopt(fd, SOL_SOCKET, SO_ERROR, &err, &len) < 0) err = errno;
      }
    }
    if (err == 0) {
      const int one = 1;
      setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
      return TcpStream(fd);
    }
    last = sys_error(err);
    ::close(fd);
    if (std::chrono::steady_clock::now() >= deadline) break;
    // Not listening yet: try again shortly, until the deadline.
    if (std::chrono::steady_clock::now() < deadline) usleep(20000);
  } while (std::chrono::steady_clock::now() < deadline);
  throw std::runtime_error("tcp://" + to.str() + ": cannot connect: " + last);
}

TcpStream::~TcpStream() {
  close();
}

TcpStream::TcpStream(TcpStream&& o) noexcept : fd_(o.fd_), pending_(std::move(o.pending_)) {
  o.fd_ = -1;
}

TcpStream& TcpStream::operator=(TcpStream&& o) noexcept {
  if (this != &o) {
    close();
    fd_ = o.fd_;
    pending_ = std::move(o.pending_);
    o.fd_ = -1;
  }
  return *this;
}

void TcpStream::close() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  pending_.clear();
}

long TcpStream::read_some(char* buf, size_t n) {
  if (fd_ < 0) return -1;
  if (n == 0) return 0;
  const ssize_t r = ::recv(fd_, buf, n, MSG_DONTWAIT);
  if (r > 0) return r;
  if (r < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) return 0;
  close();
  return -1;
}

bool TcpStream::write_all_or_drop(const void* data, size_t n) {
  if (fd_ < 0) return false;
  // The rest of an earlier oversized message goes first; a new message waits for it.
  while (!pending_.empty()) {
    const ssize_t w = ::send(fd_, pending_.data(), pending_.size(), MSG_DONTWAIT | MSG_NOSIGNAL);
    if (w < 0) {
      if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) return false;
      close();
      return false;
    }
    pending_.erase(0, static_cast<size_t>(w));
  }
  int unsent = 0, bufsize = 0;
  socklen_t len = sizeof bufsize;
  ioctl(fd_, TIOCOUTQ, &unsent);
  getsockopt(fd_, SOL_SOCKET, SO_SNDBUF, &bufsize, &len);
  const bool fits = static_cast<long>(n) <= static_cast<long>(bufsize) - unsent;
  if (!fits && unsent > 0) return false;  // a slow reader: drop this message
  const char* p = static_cast<const char*>(data);
  size_t done = 0;
  while (done < n) {
    const ssize_t w = ::send(fd_, p + done, n - done, MSG_DONTWAIT | MSG_NOSIGNAL);
    if (w < 0) {
      if (errno == EINTR) continue;
      if (errno == EAGAIN || errno == EWOULDBLOCK) break;
      close();
      return false;
    }
    done += static_cast<size_t>(w);
  }
  if (done < n) pending_.assign(p + done, n - done);
  return true;
}

TcpServer::TcpServer(const HostPort& at) {
  const sockaddr_in addr = to_sockaddr(at);
  fd_ = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd_ < 0) throw std::runtime_error("tcp://" + at.str() + ": socket: " + sys_error(errno));
  const int one = 1;
  setsockopt(fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  if (bind(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) < 0 || listen(fd_, 4) < 0) {
    const int err = errno;
    ::close(fd_);
    throw std::runtime_error("tcp://" + at.str() + ": " + sys_error(err));
  }
  try {
    set_nonblocking(fd_);
  } catch (...) {
    ::close(fd_);
    throw;
  }
  sockaddr_in bound{};
  socklen_t len = sizeof bound;
  getsockname(fd_, reinterpret_cast<sockaddr*>(&bound), &len);
  port_ = ntohs(bound.sin_port);
}

TcpServer::~TcpServer() {
  if (fd_ >= 0) ::close(fd_);
}

bool TcpServer::poll_accept() {
  const int c = accept4(fd_, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
  if (c < 0) return false;
  const int one = 1;
  setsockopt(c, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  client_ = TcpStream(c);
  return true;
}

}  // namespace vcm::drivers
