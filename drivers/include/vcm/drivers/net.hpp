// The transports of the wire (DESIGN.md section 6): CAN frames on SocketCAN (`can://IFACE`) or in
// UDP datagrams (`udp://HOST:PORT`, one frame per datagram in `struct can_frame` layout), and TCP
// byte streams for the GNSS receiver's NMEA and the sensor stream. Every socket is non-blocking:
// nothing here waits except the explicitly timed connect. IPv4 only.
//
// Errors: opening throws std::runtime_error naming the address and the system's reason (an
// address in use, no such interface, ...); std::invalid_argument for a malformed URL. Sending and
// receiving never throw: they return a status.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "vcm/drivers/dbw_codec.hpp"

namespace vcm::drivers {

/// HOST:PORT (HOST an IPv4 address or "localhost"). Throws std::invalid_argument naming what
/// was expected.
struct HostPort {
  std::string host = "127.0.0.1";
  uint16_t port = 0;
  static HostPort parse(const std::string& text);
  std::string str() const;
  /// The same host at port + offset (the devices beside the drive-by-wire port). Throws
  /// std::invalid_argument past 65535.
  HostPort plus(int offset) const;
};

enum class RecvStatus : uint8_t {
  kFrame,   ///< *frame holds a frame
  kNone,    ///< nothing waiting
  kBad,     ///< a datagram arrived that holds no frame (wrong size, extended id): dropped
  kFailed,  ///< the socket failed (see error())
};

/// Which end of a UDP link this is.
enum class UdpRole : uint8_t {
  kListen,   ///< bind HOST:PORT; reply to the address of the last datagram that held a frame
  kConnect,  ///< send to HOST:PORT from an ephemeral port; take datagrams from there only
};

/// A CAN bus endpoint.
class CanBus {
 public:
  virtual ~CanBus() = default;
  /// Sends one frame without blocking. False when it could not go now (no peer yet on a
  /// listening UDP end, a full buffer, an interface down); counted in send_failures().
  virtual bool send(const dbw::CanFrame& frame) = 0;
  /// Takes one waiting frame; *age_s (when given) gets how long ago the kernel received it [s].
  virtual RecvStatus receive(dbw::CanFrame* frame, double* age_s = nullptr) = 0;
  /// The descriptor to poll for input.
  virtual int fd() const = 0;
  virtual std::string describe() const = 0;
  long send_failures() const { return send_failures_; }
  /// The last socket error ("" if none).
  const std::string& error() const { return error_; }

 protected:
  long send_failures_ = 0;
  std::string error_;
};

/// `udp://HOST:PORT` or `can://IFACE`. Throws std::invalid_argument for another scheme or a
/// malformed address, std::runtime_error when the socket cannot be opened or bound.
std::unique_ptr<CanBus> open_can_bus(const std::string& url, UdpRole role);

/// True when a SocketCAN raw socket can be bound to `iface` here (for tests that need vcan).
bool socketcan_available(const std::string& iface);

/// A connected TCP stream (non-blocking).
class TcpStream {
 public:
  /// Connects to `to`, waiting at most timeout_s. Throws std::runtime_error naming the address
  /// and the reason (refused, timed out).
  static TcpStream connect(const HostPort& to, double timeout_s);
  explicit TcpStream(int fd = -1) : fd_(fd) {}
  ~TcpStream();
  TcpStream(TcpStream&& o) noexcept;
  TcpStream& operator=(TcpStream&& o) noexcept;
  TcpStream(const TcpStream&) = delete;
  TcpStream& operator=(const TcpStream&) = delete;

  bool open() const { return fd_ >= 0; }
  int fd() const { return fd_; }
  /// Reads what is waiting: the count, 0 for nothing now, -1 when the peer closed or the socket
  /// failed (the stream is closed then).
  long read_some(char* buf, size_t n);
  /// Writes all of it or nothing: false (nothing written) when the socket's buffer cannot take
  /// the whole message now (a slow reader: the caller drops the message), or the peer is gone
  /// (the stream is closed then). A message bigger than the buffer can ever hold is sent in
  /// part only when the buffer is empty, and the rest goes on later sends.
  bool write_all_or_drop(const void* data, size_t n);
  void close();

 private:
  int fd_ = -1;
  std::string pending_;  ///< the rest of a message larger than the socket's buffer
};

/// A listening TCP socket that serves one client at a time (a new client replaces the old one).
class TcpServer {
 public:
  /// Throws std::runtime_error naming the address and the reason.
  explicit TcpServer(const HostPort& at);
  ~TcpServer();
  TcpServer(const TcpServer&) = delete;
  TcpServer& operator=(const TcpServer&) = delete;
  /// Accepts a waiting client (true when one was accepted now).
  bool poll_accept();
  TcpStream& client() { return client_; }
  bool has_client() const { return client_.open(); }
  /// The port bound (useful with port 0).
  uint16_t port() const { return port_; }
  int fd() const { return fd_; }

 private:
  int fd_ = -1;
  uint16_t port_ = 0;
  TcpStream client_;
};

}  // namespace vcm::drivers
