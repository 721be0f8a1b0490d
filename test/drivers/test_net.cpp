// The wire's transports (drivers/net.hpp) on loopback: HostPort, the UDP CAN bus's two roles and
// its kernel receive times, SocketCAN on a vcan interface when there is one, and the TCP stream
// and server with write_all_or_drop.
#include "vcm/drivers/net.hpp"

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace vcm::drivers {
namespace {

using Steady = std::chrono::steady_clock;

double since(Steady::time_point t0) {
  return std::chrono::duration<double>(Steady::now() - t0).count();
}

bool has(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

// The message of what f throws as E ("" and a failure when it throws nothing or another type).
template <class E, class F>
std::string thrown(F&& f) {
  try {
    f();
  } catch (const E& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "another exception: " << e.what();
    return "";
  }
  ADD_FAILURE() << "nothing thrown";
  return "";
}

sockaddr_in loopback(uint16_t port) {
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(port);
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  return a;
}

uint16_t local_port(int fd) {
  sockaddr_in a{};
  socklen_t len = sizeof a;
  EXPECT_EQ(getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len), 0);
  return ntohs(a.sin_port);
}

// A UDP port nothing is bound to now (bound at port 0 and released).
uint16_t free_udp_port() {
  const int fd = socket(AF_INET, SOCK_DGRAM, 0);
  const sockaddr_in a = loopback(0);
  EXPECT_EQ(bind(fd, reinterpret_cast<const sockaddr*>(&a), sizeof a), 0);
  const uint16_t p = local_port(fd);
  ::close(fd);
  return p;
}

// A plain UDP socket on an ephemeral loopback port, for raw datagrams.
struct RawUdp {
  int fd = -1;
  RawUdp() {
    fd = socket(AF_INET, SOCK_DGRAM, 0);
    const sockaddr_in a = loopback(0);
    EXPECT_EQ(bind(fd, reinterpret_cast<const sockaddr*>(&a), sizeof a), 0);
  }
  ~RawUdp() { ::close(fd); }
  void send_to(uint16_t port, const void* data, size_t n) const {
    const sockaddr_in a = loopback(port);
    EXPECT_EQ(sendto(fd, data, n, 0, reinterpret_cast<const sockaddr*>(&a), sizeof a),
              static_cast<ssize_t>(n));
  }
  // True when a datagram arrives within wait_s.
  bool got_something(double wait_s) const {
    pollfd p{fd, POLLIN, 0};
    return poll(&p, 1, static_cast<int>(wait_s * 1e3)) == 1;
  }
};

bool readable(int fd, double wait_s) {
  pollfd p{fd, POLLIN, 0};
  return poll(&p, 1, static_cast<int>(wait_s * 1e3)) == 1;
}

// The next frame within wait_s (kNone on time-out).
RecvStatus receive_within(CanBus& bus, dbw::CanFrame* f, double wait_s, double* age = nullptr) {
  const auto t0 = Steady::now();
  for (;;) {
    const RecvStatus st = bus.receive(f, age);
    if (st != RecvStatus::kNone || since(t0) > wait_s) return st;
    readable(bus.fd(), 0.01);
  }
}

dbw::CanFrame frame(uint32_t id, uint8_t dlc, uint8_t seed) {
  dbw::CanFrame f;
  f.id = id;
  f.dlc = dlc;
  for (uint8_t i = 0; i < dlc; ++i) f.data[i] = static_cast<uint8_t>(seed + 37 * i);
  return f;
}

void expect_same(const dbw::CanFrame& a, const dbw::CanFrame& b) {
  EXPECT_EQ(a.id, b.id);
  EXPECT_EQ(a.dlc, b.dlc);
  EXPECT_EQ(a.data, b.data);
}

std::string udp_url(uint16_t port) {
  return "udp://127.0.0.1:" + std::to_string(port);
}

// ---- HostPort ----

TEST(HostPort, ParsesGoodAddresses) {
  const HostPort a = HostPort::parse("127.0.0.1:47800");
  EXPECT_EQ(a.host, "127.0.0.1");
  EXPECT_EQ(a.port, 47800);
  EXPECT_EQ(a.str(), "127.0.0.1:47800");
  const HostPort l = HostPort::parse("localhost:1");
  EXPECT_EQ(l.host, "localhost");
  EXPECT_EQ(l.port, 1);
  EXPECT_EQ(HostPort::parse("10.1.2.3:65535").port, 65535);
  EXPECT_EQ(HostPort::parse("10.1.2.3:0").port, 0);
}

TEST(HostPort, RefusesMalformedAddressesSayingWhatWasExpected) {
  for (const std::string bad : {"127.0.0.1", "127.0.0.1:", ":47800", ""}) {
    const std::string m = thrown<std::invalid_argument>([&] { HostPort::parse(bad); });
    EXPECT_TRUE(has(m, "expected HOST:PORT")) << bad << ": " << m;
  }
  for (const std::string bad :
       {"127.0.0.1:65536", "127.0.0.1:99999", "127.0.0.1:123456", "127.0.0.1:http", "127.0.0.1:-1",
        "127.0.0.1:+80", "127.0.0.1:8 0"}) {
    const std::string m = thrown<std::invalid_argument>([&] { HostPort::parse(bad); });
    EXPECT_TRUE(has(m, "port must be a number in [0, 65535]")) << bad << ": " << m;
  }
  for (const std::string bad : {"vehicle:47800", "256.1.1.1:47800", "1.2.3:47800", "::1:47800"}) {
    const std::string m = thrown<std::invalid_argument>([&] { HostPort::parse(bad); });
    EXPECT_TRUE(has(m, "expected an IPv4 address or localhost")) << bad << ": " << m;
  }
}

TEST(HostPort, PlusStaysWithinThePorts) {
  const HostPort a = HostPort::parse("127.0.0.1:65533");
  EXPECT_EQ(a.plus(2).port, 65535);
  EXPECT_EQ(a.plus(2).host, "127.0.0.1");
  const std::string m = thrown<std::invalid_argument>([&] { a.plus(3); });
  EXPECT_TRUE(has(m, "127.0.0.1:65533")) << m;
  EXPECT_TRUE(has(m, "not a port")) << m;
  EXPECT_THROW(HostPort::parse("127.0.0.1:1").plus(-2), std::invalid_argument);
}

// ---- open_can_bus ----

TEST(NetCanBus, BadSchemeOrAddressIsInvalidArgument) {
  for (const std::string bad : {"tcp://127.0.0.1:1", "127.0.0.1:1", "udp:/127.0.0.1:1", ""}) {
    const std::string m =
        thrown<std::invalid_argument>([&] { open_can_bus(bad, UdpRole::kListen); });
    EXPECT_TRUE(has(m, "expected udp://HOST:PORT or can://IFACE")) << bad << ": " << m;
  }
  EXPECT_THROW(open_can_bus("udp://127.0.0.1", UdpRole::kConnect), std::invalid_argument);
  EXPECT_THROW(open_can_bus("can://", UdpRole::kConnect), std::invalid_argument);
}

TEST(NetCanBus, PortInUseIsRuntimeErrorNamingTheAddress) {
  const uint16_t port = free_udp_port();
  const auto first = open_can_bus(udp_url(port), UdpRole::kListen);
  const std::string m =
      thrown<std::runtime_error>([&] { open_can_bus(udp_url(port), UdpRole::kListen); });
  EXPECT_TRUE(has(m, "udp://127.0.0.1:" + std::to_string(port))) << m;
  // A plain socket on the port (another program) as well.
  RawUdp raw;
  const std::string r = thrown<std::runtime_error>(
      [&] { open_can_bus(udp_url(local_port(raw.fd)), UdpRole::kListen); });
  EXPECT_TRUE(has(r, std::to_string(local_port(raw.fd)))) << r;
}

TEST(NetCanBus, NoSuchInterfaceIsRuntimeError) {
  const std::string m =
      thrown<std::runtime_error>([] { open_can_bus("can://nosuchcan9", UdpRole::kConnect); });
  EXPECT_TRUE(has(m, "can://nosuchcan9")) << m;
  EXPECT_FALSE(socketcan_available("nosuchcan9"));
}

// ---- UDP ----

struct UdpPair {
  uint16_t port = free_udp_port();
  std::unique_ptr<CanBus> unit = open_can_bus(udp_url(port), UdpRole::kListen);
  std::unique_ptr<CanBus> module = open_can_bus(udp_url(port), UdpRole::kConnect);
};

TEST(NetUdp, ListeningEndLearnsItsPeerAndFramesRoundTripBothWays) {
  UdpPair p;
  EXPECT_NE(p.unit->describe().find("listening"), std::string::npos);
  // No peer yet: nothing can go, and that is counted.
  EXPECT_FALSE(p.unit->send(frame(0x063, 8, 1)));
  EXPECT_EQ(p.unit->send_failures(), 1);

  for (uint8_t k = 0; k < 20; ++k) {
    const dbw::CanFrame out = frame(0x100 + k, static_cast<uint8_t>(k % 9), k);
    ASSERT_TRUE(p.module->send(out));
    dbw::CanFrame in;
    ASSERT_EQ(receive_within(*p.unit, &in, 1.0), RecvStatus::kFrame);
    expect_same(in, out);

    const dbw::CanFrame back = frame(0x7FF - k, 8, static_cast<uint8_t>(200 + k));
    ASSERT_TRUE(p.unit->send(back));
    dbw::CanFrame got;
    ASSERT_EQ(receive_within(*p.module, &got, 1.0), RecvStatus::kFrame);
    expect_same(got, back);
  }
  EXPECT_EQ(p.unit->send_failures(), 1);
  EXPECT_EQ(p.module->send_failures(), 0);
  dbw::CanFrame none;
  EXPECT_EQ(p.unit->receive(&none), RecvStatus::kNone);
  EXPECT_EQ(p.module->receive(&none), RecvStatus::kNone);
}

TEST(NetUdp, WrongSizedDatagramIsBadAndNotTakenAsThePeer) {
  UdpPair p;
  RawUdp stranger;
  const uint8_t ten[10] = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10};
  stranger.send_to(p.port, ten, sizeof ten);
  dbw::CanFrame f;
  EXPECT_EQ(receive_within(*p.unit, &f, 1.0), RecvStatus::kBad);
  // Still no peer.
  EXPECT_FALSE(p.unit->send(frame(0x063, 8, 1)));

  ASSERT_TRUE(p.module->send(frame(0x062, 8, 2)));
  ASSERT_EQ(receive_within(*p.unit, &f, 1.0), RecvStatus::kFrame);
  // Garbage from elsewhere does not move the peer either; a 17-byte datagram neither.
  const uint8_t seventeen[17] = {};
  stranger.send_to(p.port, seventeen, sizeof seventeen);
  EXPECT_EQ(receive_within(*p.unit, &f, 1.0), RecvStatus::kBad);
  ASSERT_TRUE(p.unit->send(frame(0x063, 8, 3)));
  ASSERT_EQ(receive_within(*p.module, &f, 1.0), RecvStatus::kFrame);
  expect_same(f, frame(0x063, 8, 3));
  EXPECT_FALSE(stranger.got_something(0.05));
}

TEST(NetUdp, ConnectingEndIgnoresDatagramsFromAnotherAddress) {
  UdpPair p;
  ASSERT_TRUE(p.module->send(frame(0x062, 8, 1)));  // binds its ephemeral port
  const uint16_t module_port = local_port(p.module->fd());
  RawUdp stranger;
  const auto d = dbw::to_datagram(frame(0x063, 8, 9));
  stranger.send_to(module_port, d.data(), d.size());
  dbw::CanFrame f;
  EXPECT_EQ(receive_within(*p.module, &f, 1.0), RecvStatus::kBad);
  // The unit's own frames still come through.
  ASSERT_EQ(receive_within(*p.unit, &f, 1.0), RecvStatus::kFrame);
  ASSERT_TRUE(p.unit->send(frame(0x063, 8, 4)));
  ASSERT_EQ(receive_within(*p.module, &f, 1.0), RecvStatus::kFrame);
  expect_same(f, frame(0x063, 8, 4));
}

TEST(NetUdp, ReceiveAgeIsTheKernelsReceiveTime) {
  UdpPair p;
  ASSERT_TRUE(p.module->send(frame(0x062, 8, 1)));
  dbw::CanFrame f;
  double age = -1.0;
  ASSERT_EQ(receive_within(*p.unit, &f, 1.0, &age), RecvStatus::kFrame);
  EXPECT_GE(age, 0.0);
  EXPECT_LT(age, 0.05);

  // The kernel switches its receive timestamps on by deferred work after the first socket asks
  // for them; a frame that arrives before that is stamped when it is read. Probe until a frame
  // read 20 ms after it arrived shows it (at most 1 s), then measure.
  bool stamped = false;
  for (int i = 0; i < 50 && !stamped; ++i) {
    ASSERT_TRUE(p.module->send(frame(0x062, 8, 2)));
    ASSERT_TRUE(readable(p.unit->fd(), 1.0));
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    ASSERT_EQ(p.unit->receive(&f, &age), RecvStatus::kFrame);
    stamped = age >= 0.015;
  }
  ASSERT_TRUE(stamped) << "no kernel receive timestamps within 1 s";
  ASSERT_TRUE(p.module->send(frame(0x062, 8, 3)));
  ASSERT_TRUE(readable(p.unit->fd(), 1.0));
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  age = -1.0;
  ASSERT_EQ(p.unit->receive(&f, &age), RecvStatus::kFrame);
  EXPECT_GE(age, 0.15);
  EXPECT_LT(age, 2.0);
}

// ---- SocketCAN ----

// Deletes the vcan interface this test created, however the test ends.
struct CreatedVcan {
  bool created = false;
  ~CreatedVcan() {
    if (created) (void)std::system("ip link del vcantest0 > /dev/null 2>&1");
  }
};

TEST(NetSocketCan, FramesRoundTripOnVcan) {
  std::string iface = "vcan0";
  CreatedVcan cleanup;
  if (!socketcan_available(iface)) {
    iface = "vcantest0";
    if (!socketcan_available(iface)) {
      cleanup.created = std::system(
                            "ip link add dev vcantest0 type vcan > /dev/null 2>&1 && "
                            "ip link set up vcantest0 > /dev/null 2>&1") == 0;
    }
    if (!socketcan_available(iface)) {
      GTEST_SKIP() << "no vcan here: vcan0 is absent and vcantest0 could not be created "
                      "(no vcan kernel module or no permission)";
    }
  }
  const auto a = open_can_bus("can://" + iface, UdpRole::kConnect);
  const auto b = open_can_bus("can://" + iface, UdpRole::kConnect);
  EXPECT_EQ(a->describe(), "can://" + iface);
  for (uint8_t k = 0; k < 10; ++k) {
    const dbw::CanFrame out = frame(0x060 + k, static_cast<uint8_t>(k % 9), k);
    ASSERT_TRUE(a->send(out)) << a->error();
    dbw::CanFrame in;
    double age = -1.0;
    ASSERT_EQ(receive_within(*b, &in, 1.0, &age), RecvStatus::kFrame);
    expect_same(in, out);
    EXPECT_GE(age, 0.0);
    EXPECT_LT(age, 0.5);
  }
}

// ---- TCP ----

// A server on port 0 and a client connected to it, accepted.
struct TcpPair {
  TcpServer server{HostPort{"127.0.0.1", 0}};
  TcpStream client;
  TcpPair() {
    client = TcpStream::connect(HostPort{"127.0.0.1", server.port()}, 2.0);
    const auto t0 = Steady::now();
    while (!server.poll_accept() && since(t0) < 2.0) readable(server.fd(), 0.01);
  }
};

TEST(NetTcp, ConnectToNothingTimesOutNamingTheAddress) {
  uint16_t port;
  {
    TcpServer s(HostPort{"127.0.0.1", 0});
    port = s.port();
  }
  const auto t0 = Steady::now();
  const std::string m = thrown<std::runtime_error>([&] {
    TcpStream::connect(HostPort{"127.0.0.1", port}, 0.3);
  });
  const double took = since(t0);
  EXPECT_TRUE(has(m, "tcp://127.0.0.1:" + std::to_string(port))) << m;
  EXPECT_TRUE(has(m, "cannot connect")) << m;
  EXPECT_GE(took, 0.25);
  EXPECT_LT(took, 1.0);
}

TEST(NetTcp, ConnectToAListenerThatNeverAcceptsTimesOut) {
  // A listener whose accept queue is full drops the handshake: the connect must still end.
  const int l = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a = loopback(0);
  ASSERT_EQ(bind(l, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
  ASSERT_EQ(listen(l, 0), 0);
  const uint16_t port = local_port(l);
  a = loopback(port);
  std::vector<int> fill;
  for (int i = 0; i < 8; ++i) {
    const int c = socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK, 0);
    (void)::connect(c, reinterpret_cast<sockaddr*>(&a), sizeof a);
    fill.push_back(c);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  const auto t0 = Steady::now();
  const std::string m = thrown<std::runtime_error>([&] {
    TcpStream::connect(HostPort{"127.0.0.1", port}, 0.3);
  });
  const double took = since(t0);
  EXPECT_TRUE(has(m, "tcp://127.0.0.1:" + std::to_string(port))) << m;
  EXPECT_LT(took, 1.5);
  for (int c : fill) ::close(c);
  ::close(l);
}

TEST(NetTcp, ServerInUseIsRuntimeErrorNamingTheAddress) {
  TcpServer s(HostPort{"127.0.0.1", 0});
  const std::string m = thrown<std::runtime_error>([&] {
    TcpServer again(HostPort{"127.0.0.1", s.port()});
  });
  EXPECT_TRUE(has(m, "tcp://127.0.0.1:" + std::to_string(s.port()))) << m;
}

TEST(NetTcp, ServerAcceptsAndReadSomeSaysNothingOrClosed) {
  TcpPair p;
  ASSERT_NE(p.server.port(), 0);
  ASSERT_TRUE(p.server.has_client());
  ASSERT_TRUE(p.client.open());
  char buf[64];
  EXPECT_EQ(p.client.read_some(buf, sizeof buf), 0);
  EXPECT_EQ(p.server.client().read_some(buf, sizeof buf), 0);

  ASSERT_TRUE(p.server.client().write_all_or_drop("hello", 5));
  ASSERT_TRUE(readable(p.client.fd(), 1.0));
  EXPECT_EQ(p.client.read_some(buf, sizeof buf), 5);
  EXPECT_EQ(std::string(buf, 5), "hello");
  EXPECT_EQ(p.client.read_some(buf, sizeof buf), 0);

  p.server.client().close();
  EXPECT_FALSE(p.server.has_client());
  long r = 0;
  const auto t0 = Steady::now();
  while ((r = p.client.read_some(buf, sizeof buf)) == 0 && since(t0) < 1.0) {
    readable(p.client.fd(), 0.01);
  }
  EXPECT_EQ(r, -1);
  EXPECT_FALSE(p.client.open());
  EXPECT_EQ(p.client.read_some(buf, sizeof buf), -1);
  // A write to a closed stream is refused.
  EXPECT_FALSE(p.client.write_all_or_drop("x", 1));
}

TEST(NetTcp, NewClientReplacesTheOld) {
  TcpPair p;
  TcpStream second = TcpStream::connect(HostPort{"127.0.0.1", p.server.port()}, 2.0);
  const auto t0 = Steady::now();
  while (!p.server.poll_accept() && since(t0) < 2.0) readable(p.server.fd(), 0.01);
  ASSERT_TRUE(p.server.client().write_all_or_drop("2", 1));
  ASSERT_TRUE(readable(second.fd(), 1.0));
  char c = 0;
  EXPECT_EQ(second.read_some(&c, 1), 1);
  EXPECT_EQ(c, '2');
  // The first client was closed by the server.
  long r = 0;
  while ((r = p.client.read_some(&c, 1)) == 0 && since(t0) < 3.0) readable(p.client.fd(), 0.01);
  EXPECT_EQ(r, -1);
}

// Messages of kMsgSize bytes: a sequence number then bytes derived from it.
constexpr size_t kMsgSize = 1000;
std::vector<char> message(uint32_t seq, size_t size = kMsgSize) {
  std::vector<char> m(size);
  std::memcpy(m.data(), &seq, sizeof seq);
  for (size_t i = sizeof seq; i < size; ++i) m[i] = static_cast<char>((seq * 131 + i * 7) & 0xFF);
  return m;
}

void set_buffer(int fd, int opt, int bytes) {
  ASSERT_EQ(setsockopt(fd, SOL_SOCKET, opt, &bytes, sizeof bytes), 0);
}

// Reads what is waiting into *got.
void read_all(TcpStream& s, std::string* got) {
  char buf[65536];
  long n;
  while ((n = s.read_some(buf, sizeof buf)) > 0) got->append(buf, static_cast<size_t>(n));
}

TEST(NetTcp, WriteAllOrDropDropsWholeMessagesForAReaderThatDoesNotRead) {
  TcpPair p;
  TcpStream& w = p.server.client();
  set_buffer(w.fd(), SO_SNDBUF, 32 * 1024);
  set_buffer(p.client.fd(), SO_RCVBUF, 32 * 1024);

  std::vector<uint32_t> accepted;
  long dropped = 0;
  double slowest = 0.0;
  uint32_t seq = 0;
  const auto t0 = Steady::now();
  // The reader reads nothing: the writer must start dropping, and never block.
  while (since(t0) < 5.0 && dropped < 200) {
    const auto m = message(seq);
    const auto c0 = Steady::now();
    const bool ok = w.write_all_or_drop(m.data(), m.size());
    slowest = std::max(slowest, since(c0));
    if (ok)
      accepted.push_back(seq);
    else
      ++dropped;
    ASSERT_TRUE(w.open());
    ++seq;
  }
  EXPECT_EQ(dropped, 200);
  EXPECT_GT(accepted.size(), 10u);
  EXPECT_LT(slowest, 0.1);

  // Now the reader reads; zero-length writes push out the rest of an accepted message.
  std::string got;
  const size_t want = accepted.size() * kMsgSize;
  const auto t1 = Steady::now();
  while (got.size() < want && since(t1) < 5.0) {
    readable(p.client.fd(), 0.01);
    read_all(p.client, &got);
    w.write_all_or_drop(nullptr, 0);
  }
  readable(p.client.fd(), 0.05);
  read_all(p.client, &got);
  // Exactly the accepted messages, whole, in order: nothing of a dropped one.
  ASSERT_EQ(got.size(), want);
  for (size_t i = 0; i < accepted.size(); ++i) {
    const auto m = message(accepted[i]);
    ASSERT_EQ(std::memcmp(got.data() + i * kMsgSize, m.data(), kMsgSize), 0) << "message " << i;
  }
}

TEST(NetTcp, MessageLargerThanTheSendBufferGoesOverSeveralCalls) {
  TcpPair p;
  TcpStream& w = p.server.client();
  set_buffer(w.fd(), SO_SNDBUF, 32 * 1024);
  const auto big = message(7, 2u << 20);
  ASSERT_TRUE(w.write_all_or_drop(big.data(), big.size()));
  // A message after it waits for the rest of the big one: refused until that went.
  const auto small = message(8);
  std::string got;
  int refused = 0;
  bool sent_small = false;
  const auto t0 = Steady::now();
  while (!sent_small && since(t0) < 10.0) {
    readable(p.client.fd(), 0.01);
    read_all(p.client, &got);
    if (w.write_all_or_drop(small.data(), small.size()))
      sent_small = true;
    else
      ++refused;
  }
  ASSERT_TRUE(sent_small);
  EXPECT_GT(refused, 1);
  const auto t1 = Steady::now();
  while (got.size() < big.size() + small.size() && since(t1) < 5.0) {
    readable(p.client.fd(), 0.01);
    read_all(p.client, &got);
    w.write_all_or_drop(nullptr, 0);
  }
  ASSERT_EQ(got.size(), big.size() + small.size());
  EXPECT_EQ(std::memcmp(got.data(), big.data(), big.size()), 0);
  EXPECT_EQ(std::memcmp(got.data() + big.size(), small.data(), small.size()), 0);
}

}  // namespace
}  // namespace vcm::drivers
