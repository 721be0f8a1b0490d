// The NMEA stream Gnss device (drivers/nmea_gnss.hpp): fixes stamped on the vehicle's clock,
// the cycle end learnt, a silence flushed, a failed source, through a real pipe.
#include "vcm/drivers/nmea_gnss.hpp"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <stdlib.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace vcm::drivers {
namespace {

std::string with_checksum(const std::string& body) {
  char buf[8];
  std::snprintf(buf, sizeof buf, "*%02X", nmea_checksum(body));
  return "$" + body + buf + "\r\n";
}

// A receiver at latitude 45, moving east at 2 m/s from longitude 10; epoch k at UTC
// 12:00:00 + 0.1 k. GGA then RMC (RMC ends the cycle), or GGA alone.
constexpr double kLat0 = 45.0, kLon0 = 10.0, kSpeed = 2.0;
double east_of(int k) {
  return kSpeed * 0.1 * k;
}
std::string epoch(int k, bool with_rmc = true) {
  const LocalTangentPlane plane(kLat0, kLon0);
  const double m_per_deg_east = plane.to_enu(kLat0, kLon0 + 1.0).x();
  const double lon = kLon0 + east_of(k) / m_per_deg_east;
  const double lon_min = (lon - 10.0) * 60.0;
  const double utc = 12 * 3600 + 0.1 * k;
  char t[16], body[160];
  std::snprintf(t, sizeof t, "%02d%02d%05.2f", static_cast<int>(utc / 3600),
                static_cast<int>(std::fmod(utc, 3600) / 60), std::fmod(utc, 60.0));
  std::snprintf(body, sizeof body, "GPGGA,%s,4500.0000000,N,010%010.7f,E,4,12,0.8,100.0,M,0,M,,", t,
                lon_min);
  std::string s = with_checksum(body);
  if (with_rmc) {
    std::snprintf(body, sizeof body, "GPRMC,%s,A,4500.0000000,N,010%010.7f,E,%.3f,90.0,171226,,,R",
                  t, lon_min, kSpeed * 3600.0 / 1852.0);
    s += with_checksum(body);
  }
  return s;
}

struct Pipe {
  int rd = -1, wr = -1;
  Pipe() {
    int fds[2];
    EXPECT_EQ(::pipe(fds), 0);
    rd = fds[0];
    wr = fds[1];
    ::fcntl(rd, F_SETFL, ::fcntl(rd, F_GETFL) | O_NONBLOCK);
  }
  ~Pipe() {
    if (rd >= 0) ::close(rd);
    close_writer();
  }
  void write(const std::string& s) const {
    ASSERT_EQ(::write(wr, s.data(), s.size()), static_cast<ssize_t>(s.size()));
  }
  void close_writer() {
    if (wr >= 0) ::close(wr);
    wr = -1;
  }
};

NmeaStreamOptions options(double latency) {
  NmeaStreamOptions o;
  o.fixes.datum_lat_deg = kLat0;
  o.fixes.datum_lon_deg = kLon0;
  o.latency_s = latency;
  return o;
}

TEST(NmeaStreamGnss, FixesCarryTheirTimeOfValidityOnTheVehicleClock) {
  Pipe p;
  double now = 0.0;
  NmeaStreamGnss dev(
      fd_source(p.rd), [&] { return now; }, options(0.07));
  std::vector<GnssFix> fixes;
  for (int k = 0; k < 30; ++k) {
    p.write(epoch(k));
    now = 100.0 + 0.1 * k + 0.07;  // epoch k is valid at vehicle time 100 + 0.1 k, 70 ms in transit
    const size_t before = fixes.size();
    dev.read(&fixes);
    if (k >= 2) {
      // The cycle end (RMC) is learnt from epochs 0 and 1: from then on each fix comes out with
      // its own epoch's bytes, not one epoch later. Epoch 1, emitted late when epoch 2 began,
      // comes with it, stamped with the offset epoch 2 gives; epoch 0 had no offset: dropped.
      ASSERT_EQ(fixes.size(), before + (k == 2 ? 2 : 1)) << k;
      if (k == 2) {
        EXPECT_NEAR(fixes[before].t, 100.1, 1e-6);
      }
      EXPECT_NEAR(fixes.back().t, 100.0 + 0.1 * k, 1e-6) << k;
      EXPECT_NEAR(fixes.back().x, east_of(k), 1e-3) << k;
      EXPECT_NEAR(fixes.back().y, 0.0, 1e-3);
      EXPECT_EQ(fixes.back().kind, FixKind::kRtkFixed);
      EXPECT_TRUE(fixes.back().has_velocity);
      EXPECT_NEAR(fixes.back().speed_mps, kSpeed, 1e-3);
      EXPECT_NEAR(fixes.back().course, 0.0, 1e-9);  // 90 deg true = east = ENU yaw 0
    }
  }
  EXPECT_EQ(dev.assembler().cycle_end(), "RMC");
  EXPECT_EQ(dev.unstamped(), 1u);
  EXPECT_EQ(fixes.size(), 29u);
  EXPECT_NEAR(dev.clock_offset_s(), 100.0, 1e-6);  // vehicle time - receiver time since start
  EXPECT_TRUE(dev.status().empty());
}

TEST(NmeaStreamGnss, JitterIsAbsorbedByTheSmallestDelaySeen) {
  Pipe p;
  double now = 0.0;
  NmeaStreamGnss dev(
      fd_source(p.rd), [&] { return now; }, options(0.05));
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> jitter(0.0, 0.04);
  double min_delay = INFINITY;
  std::vector<GnssFix> fixes;
  for (int k = 0; k < 200; ++k) {
    p.write(epoch(k));
    const double delay = 0.05 + jitter(rng);
    now = 100.0 + 0.1 * k + delay;
    const size_t before = fixes.size();
    dev.read(&fixes);
    if (k >= 2) min_delay = std::min(min_delay, delay);
    if (fixes.size() > before) {
      // Stamped late by the smallest delay so far beyond the configured latency, never early.
      EXPECT_NEAR(fixes.back().t - (100.0 + 0.1 * k), min_delay - 0.05, 1e-6) << k;
    }
  }
  EXPECT_LT(min_delay - 0.05, 0.002);  // after 200 epochs the offset is within 2 ms
}

TEST(NmeaStreamGnss, SplitSentencesAndASilenceFlush) {
  Pipe p;
  double now = 0.0;
  NmeaStreamGnss dev(
      fd_source(p.rd), [&] { return now; }, options(0.0));
  std::vector<GnssFix> fixes;
  for (int k = 0; k < 5; ++k) {
    const std::string e = epoch(k);
    p.write(e.substr(0, 17));  // cut inside the GGA
    now = 0.1 * k;
    dev.read(&fixes);
    p.write(e.substr(17));
    dev.read(&fixes);
  }
  ASSERT_EQ(fixes.size() + dev.unstamped(), 5u);
  // An epoch without its RMC (the learnt cycle end) waits; after flush_after_s of silence it
  // is emitted with the learnt offset.
  p.write(epoch(5, false));
  now = 0.5;
  const size_t before = fixes.size();
  dev.read(&fixes);
  EXPECT_EQ(fixes.size(), before);
  now = 0.5 + 0.3;
  dev.read(&fixes);
  EXPECT_EQ(fixes.size(), before);
  now = 0.5 + 0.6;
  dev.read(&fixes);
  ASSERT_EQ(fixes.size(), before + 1);
  EXPECT_NEAR(fixes.back().t, 0.5, 1e-6);
  EXPECT_FALSE(fixes.back().has_velocity);  // GGA only
}

TEST(NmeaStreamGnss, AClosedSourceMakesTheDeviceStaleWithAReason) {
  Pipe p;
  double now = 0.0;
  NmeaStreamGnss dev(
      fd_source(p.rd), [&] { return now; }, options(0.0));
  std::vector<GnssFix> fixes;
  for (int k = 0; k < 4; ++k) {
    p.write(epoch(k));
    now = 0.1 * k;
    dev.read(&fixes);
  }
  p.write(epoch(4, false));
  p.close_writer();
  now = 0.45;
  const size_t before = fixes.size();
  dev.read(&fixes);
  EXPECT_EQ(fixes.size(), before + 1);  // the last epoch is flushed, not lost
  EXPECT_NE(dev.status().find("failed or ended"), std::string::npos);
  dev.read(&fixes);
  EXPECT_EQ(fixes.size(), before + 1);
}

TEST(NmeaStreamGnss, BadOptionsAndEmptyCallablesThrow) {
  NmeaStreamOptions o;
  o.latency_s = -0.1;
  EXPECT_THROW(o.validate(), std::invalid_argument);
  o = NmeaStreamOptions{};
  o.flush_after_s = 0.0;
  EXPECT_THROW(o.validate(), std::invalid_argument);
  EXPECT_THROW(NmeaStreamGnss({}, [] { return 0.0; }), std::invalid_argument);
  EXPECT_THROW(NmeaStreamGnss([](char*, size_t) { return 0L; }, {}), std::invalid_argument);
}

TEST(NmeaStreamGnss, ARealLogThroughAPipe) {
  const std::string path = std::string(VCM_DATA_DIR) + "/nmea/nmea-rtk.log";
  if (!std::filesystem::exists(path)) {
    GTEST_SKIP() << "real data not found: " << path << " (set VCM_DATA_DIR)";
  }
  std::ifstream f(path, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  Pipe p;
  p.write(ss.str());
  p.close_writer();
  double now = 500.0;
  NmeaStreamGnss dev(
      fd_source(p.rd), [&] { return now; }, options(0.0));
  std::vector<GnssFix> fixes;
  dev.read(&fixes);
  EXPECT_EQ(fixes.size() + dev.unstamped(), 122u);
  EXPECT_EQ(dev.unstamped(), 0u);  // one read: the offset comes from its on-time fixes
  for (size_t i = 1; i < fixes.size(); ++i) EXPECT_GT(fixes[i].t, fixes[i - 1].t);
  ASSERT_FALSE(fixes.empty());
  EXPECT_LE(fixes.back().t, now + 1e-9);
  EXPECT_FALSE(dev.status().empty());  // the pipe ended
}

// A pseudo-terminal stands in for the receiver's serial port.
TEST(SerialPort, ReadsNmeaFromATty) {
  const int master = ::posix_openpt(O_RDWR | O_NOCTTY);
  if (master < 0 || ::grantpt(master) != 0 || ::unlockpt(master) != 0) {
    GTEST_SKIP() << "no pseudo-terminal on this machine";
  }
  const std::string slave = ::ptsname(master);
  const int fd = open_serial_port(slave, 115200);
  double now = 0.0;
  NmeaStreamGnss dev(
      fd_source(fd), [&] { return now; }, options(0.0));
  std::vector<GnssFix> fixes;
  for (int k = 0; k < 5; ++k) {
    const std::string e = epoch(k);
    ASSERT_EQ(::write(master, e.data(), e.size()), static_cast<ssize_t>(e.size()));
    ::usleep(20000);  // the tty delivers asynchronously
    now = 0.1 * k;
    dev.read(&fixes);
    ASSERT_EQ(dev.status(), "") << k;
  }
  for (int i = 0; i < 100 && fixes.size() + dev.unstamped() < 5; ++i) {
    ::usleep(10000);  // a loaded machine may deliver the last bytes later
    dev.read(&fixes);
  }
  EXPECT_EQ(fixes.size() + dev.unstamped(), 5u)
      << dev.counts().sentences << " sentences, " << dev.counts().last_reject;
  EXPECT_GE(fixes.size(), 3u);
  EXPECT_EQ(dev.counts().bad_checksum + dev.counts().no_checksum, 0u);
  ::close(fd);
  ::close(master);
}

TEST(SerialPort, ErrorsNameTheDeviceAndTheReason) {
  EXPECT_THROW(open_serial_port("/dev/null", 1234), std::invalid_argument);
  try {
    open_serial_port("/nonexistent/ttyUSB9", 9600);
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/ttyUSB9: cannot open"), std::string::npos)
        << e.what();
  }
  try {
    open_serial_port("/dev/null", 9600);  // opens, but is not a tty
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/dev/null: not a serial port"), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace vcm::drivers
