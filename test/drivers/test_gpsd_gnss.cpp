// The gpsd Gnss device (drivers/gpsd_gnss.hpp): against a fake gpsd on loopback (the WATCH, lines
// split across reads, bad and over-long lines, the clock, reconnection, gpsd absent), and against
// gpsd itself fed by gpsfake with the receiver logs of VCM_DATA_DIR/nmea, whose fixes must match
// the TPV reports of gpsd's regression files (.chk) and of the same gpsd seen by another client,
// and the fixes of our NMEA reader on the same logs.
#include "vcm/drivers/gpsd_gnss.hpp"
#include "vcm/drivers/nmea.hpp"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace vcm::drivers {
namespace {

namespace fs = std::filesystem;
using Steady = std::chrono::steady_clock;

double since(Steady::time_point t0) {
  return std::chrono::duration<double>(Steady::now() - t0).count();
}

std::string tpv(int second, double lat, double lon, int mode = 3) {
  char buf[256];
  std::snprintf(
      buf, sizeof buf,
      R"({"class":"TPV","device":"/dev/ttyACM0","mode":%d,"time":"2026-12-24T12:00:%02d.000Z",)"
      R"("lat":%.9f,"lon":%.9f})",
      mode, second, lat, lon);
  return std::string(buf) + "\r\n";
}

// A fake gpsd: a loopback listener; the device connects to it.
struct FakeGpsd {
  TcpServer server{HostPort{"127.0.0.1", 0}};
  std::string url() const { return "gpsd://127.0.0.1:" + std::to_string(server.port()); }
  bool accept_within(double s) {
    const auto t0 = Steady::now();
    while (since(t0) < s) {
      if (server.poll_accept()) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return false;
  }
  // What the client sent within s seconds (up to want bytes).
  std::string received(size_t want, double s) {
    std::string got;
    char b[256];
    const auto t0 = Steady::now();
    while (got.size() < want && since(t0) < s) {
      const long n = server.client().read_some(b, sizeof b);
      if (n > 0) got.append(b, static_cast<size_t>(n));
      if (n < 0) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    return got;
  }
  void send(const std::string& s) {
    ASSERT_TRUE(server.client().write_all_or_drop(s.data(), s.size()));
  }
};

// Reads the device until `want` fixes have come or s seconds have passed.
std::vector<GnssFix> read_until(GpsdGnss& g, size_t want, double s) {
  std::vector<GnssFix> out;
  const auto t0 = Steady::now();
  while (out.size() < want && since(t0) < s) {
    g.read(&out);
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return out;
}

TEST(GpsdGnss, WatchesAndReadsLinesSplitAnyhowSkippingBadOnes) {
  FakeGpsd gpsd;
  double now = 100.0;
  GpsdOptions o;
  o.url = gpsd.url();
  o.fixes.datum_lat_deg = 45.0;
  o.fixes.datum_lon_deg = 10.0;
  o.latency_s = 0.0;
  o.max_line_bytes = 1024;
  GpsdGnss g(o, [&] { return now; });
  ASSERT_TRUE(gpsd.accept_within(2.0));
  EXPECT_EQ(gpsd.received(35, 2.0), "?WATCH={\"enable\":true,\"json\":true}\n");
  EXPECT_TRUE(g.connected());
  EXPECT_EQ(g.status(), "");

  // The greeting, a bad line, a line longer than max_line_bytes, then a TPV sent a byte at a
  // time with reads in between.
  gpsd.send(R"({"class":"VERSION","release":"3.22","proto_major":3,"proto_minor":14})"
            "\r\n{\"class\":\"TPV\",\"lat\":\r\n" +
            std::string("{\"class\":\"SKY\",\"x\":\"") + std::string(3000, 'a') + "\"}\r\n");
  std::vector<GnssFix> out;
  const std::string first = tpv(0, 45.0, 10.0);
  for (char c : first) {
    gpsd.send(std::string(1, c));
    std::this_thread::sleep_for(std::chrono::microseconds(300));
    g.read(&out);
  }
  if (out.empty()) out = read_until(g, 1, 2.0);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(g.counts().other, 1u);
  EXPECT_EQ(g.counts().bad, 1u);
  EXPECT_EQ(g.counts().last_bad, "not JSON");
  EXPECT_EQ(g.counts().too_long, 1u);
  EXPECT_NEAR(out[0].x, 0.0, 1e-9);
  // The first fix sets the offset: vehicle time = arrival.
  EXPECT_NEAR(out[0].t, 100.0, 1e-9);

  // Two fixes in one write, the second cut short. The first arrives 0.2 s later than the first
  // fix did after its epoch: the offset stays the smallest seen, its t is its epoch on that.
  now = 101.2;  // epoch 1 s later, arrival 1.2 s later: 0.2 s late
  const std::string two = tpv(1, 45.0001, 10.0) + tpv(2, 45.0002, 10.0);
  gpsd.send(two.substr(0, two.size() - 20));
  out = read_until(g, 1, 2.0);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_NEAR(out[0].t, 101.0, 1e-9);
  now = 101.9;  // epoch 2 s after the first, arrival 1.9 s: earlier than ever, the offset drops
  gpsd.send(two.substr(two.size() - 20));
  out = read_until(g, 1, 2.0);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_NEAR(out[0].t, 101.9, 1e-9);
  EXPECT_NEAR(out[0].y, 0.0002 * 111132.0, 0.5);  // 0.0002 deg north, about 22 m
  EXPECT_NEAR(g.clock_offset_s(), 101.9 - *parse_gpsd_time("2026-12-24T12:00:02.000Z"), 1e-6);
}

TEST(GpsdGnss, ReconnectsWithBackoffWhenGpsdGoesAwayAndWatchesAgain) {
  FakeGpsd gpsd;
  GpsdOptions o;
  o.url = gpsd.url();
  o.retry_min_s = 0.05;
  o.retry_max_s = 0.2;
  o.receiver_time = true;
  const auto t0 = Steady::now();
  GpsdGnss g(o, [&] { return since(t0); });
  ASSERT_TRUE(gpsd.accept_within(2.0));
  gpsd.send(tpv(0, 45.0, 10.0));
  ASSERT_EQ(read_until(g, 1, 2.0).size(), 1u);
  EXPECT_EQ(gpsd.received(35, 2.0), "?WATCH={\"enable\":true,\"json\":true}\n");

  // gpsd closes: the device says so and reads nothing.
  gpsd.server.client().close();
  std::vector<GnssFix> out;
  const auto t1 = Steady::now();
  while (g.connected() && since(t1) < 2.0) {
    g.read(&out);
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  ASSERT_FALSE(g.connected());
  EXPECT_NE(g.status().find("connection closed by gpsd"), std::string::npos) << g.status();
  EXPECT_EQ(g.counts().disconnects, 1u);
  // It comes back: the device reconnects by itself and sends the WATCH again.
  const auto t2 = Steady::now();
  bool accepted = false;
  while (!accepted && since(t2) < 3.0) {
    g.read(&out);
    accepted = gpsd.server.poll_accept();
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_TRUE(accepted);
  const auto t3 = Steady::now();
  while (!g.connected() && since(t3) < 2.0) {
    g.read(&out);
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  ASSERT_TRUE(g.connected());
  EXPECT_EQ(gpsd.received(35, 2.0), "?WATCH={\"enable\":true,\"json\":true}\n");
  gpsd.send(tpv(1, 45.0, 10.0));
  out = read_until(g, 1, 2.0);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_DOUBLE_EQ(out[0].t, *parse_gpsd_time("2026-12-24T12:00:01.000Z"));
  EXPECT_EQ(g.counts().connects, 2u);
  EXPECT_EQ(g.status(), "");
}

TEST(GpsdGnss, KeepsTryingWhileGpsdIsAwayWithGrowingWaits) {
  auto gpsd = std::make_unique<FakeGpsd>();
  const uint16_t port = gpsd->server.port();
  GpsdOptions o;
  o.url = gpsd->url();
  o.retry_min_s = 0.05;
  o.retry_max_s = 0.2;
  double now = 0.0;
  GpsdGnss g(o, [&] { return now; });
  ASSERT_TRUE(gpsd->accept_within(2.0));
  gpsd.reset();  // gpsd stops: listener and client gone
  std::vector<GnssFix> out;
  for (int i = 0; i < 200 && g.connected(); ++i) {
    g.read(&out);
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  ASSERT_FALSE(g.connected());
  // Each attempt is refused; the waits double up to retry_max_s.
  std::vector<std::string> seen;
  for (int i = 0; i < 60; ++i) {
    now += 0.05;
    g.read(&out);
    if (seen.empty() || seen.back() != g.status()) seen.push_back(g.status());
  }
  EXPECT_TRUE(out.empty());
  const std::string refused = "gpsd://127.0.0.1:" + std::to_string(port) +
                              ": connection refused: is gpsd running?; trying again in ";
  ASSERT_GE(seen.size(), 2u);
  EXPECT_EQ(seen.back(), refused + "0.2 s");
  bool saw_01 = false;
  for (const auto& s : seen) saw_01 = saw_01 || s == refused + "0.1 s";
  EXPECT_TRUE(saw_01);
}

TEST(GpsdGnss, SaysWhenGpsdIsNotThereAndRefusesBadUrls) {
  uint16_t port;
  {
    TcpServer s(HostPort{"127.0.0.1", 0});
    port = s.port();
  }
  GpsdOptions o;
  o.url = "gpsd://localhost:" + std::to_string(port);
  o.connect_timeout_s = 0.2;
  const auto t0 = Steady::now();
  try {
    GpsdGnss g(o, [] { return 0.0; });
    ADD_FAILURE() << "connected to nothing";
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()), "gpsd://localhost:" + std::to_string(port) +
                                         ": connection refused: is gpsd running?");
  }
  EXPECT_LT(since(t0), 1.0);

  EXPECT_EQ(parse_gpsd_url("gpsd://").str(), "localhost:2947");
  EXPECT_EQ(parse_gpsd_url("gpsd://10.1.2.3").str(), "10.1.2.3:2947");
  EXPECT_EQ(parse_gpsd_url("gpsd://127.0.0.1:3000").str(), "127.0.0.1:3000");
  for (const char* bad : {"localhost:2947", "tcp://localhost:2947", "gpsd://host.example:2947",
                          "gpsd://localhost:99999", "gpsd://localhost:x"}) {
    EXPECT_THROW(parse_gpsd_url(bad), std::invalid_argument) << bad;
  }
  GpsdOptions b;
  b.retry_max_s = 0.01;  // below retry_min_s
  EXPECT_THROW(b.validate(), std::invalid_argument);
  b = GpsdOptions{};
  b.url = "gpsd:/x";
  EXPECT_THROW(b.validate(), std::invalid_argument);
}

// ---- gpsd itself ----

bool have_program(const char* name) {
  const std::string cmd = std::string("command -v ") + name + " > /dev/null 2>&1";
  return std::system(cmd.c_str()) == 0;
}

uint16_t free_port() {
  TcpServer s(HostPort{"127.0.0.1", 0});
  return s.port();
}

// gpsfake in its own process group (so that it and its gpsd can be stopped together).
struct Gpsfake {
  pid_t pid = -1;
  Gpsfake(const std::string& log, uint16_t port, const fs::path& out) {
    pid = ::fork();
    if (pid == 0) {
      ::setpgid(0, 0);
      const int fd = ::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      ::dup2(fd, 1);
      const int null = ::open("/dev/null", O_WRONLY);
      ::dup2(null, 2);
      const std::string p = std::to_string(port);
      // -1: the log once; -p: gpsfake's own client prints what gpsd reports (our second view);
      // -q: quiet; -P: gpsd on this loopback port.
      ::execlp("gpsfake", "gpsfake", "-1", "-p", "-q", "-P", p.c_str(), log.c_str(),
               static_cast<char*>(nullptr));
      ::_exit(127);
    }
    if (pid > 0) ::setpgid(pid, pid);
  }
  bool running() {
    int st = 0;
    if (pid <= 0) return false;
    if (::waitpid(pid, &st, WNOHANG) == pid) {
      pid = -1;
      return false;
    }
    return true;
  }
  ~Gpsfake() {
    if (pid > 0) {
      ::kill(-pid, SIGTERM);
      int st = 0;
      ::waitpid(pid, &st, 0);
    }
  }
};

// The TPV reports of a file of gpsd output with a fix (mode >= 2 and a time, lat and lon).
struct Tpv {
  double t = 0.0;
  double lat = 0.0, lon = 0.0;
  int mode = 0, status = 0;
  int decimals = 9;  ///< of lat and lon as written
};
std::vector<Tpv> tpvs_with_fix(const fs::path& file) {
  std::vector<Tpv> out;
  std::ifstream in(file, std::ios::binary);
  std::string line;
  const std::regex lat_text(R"("lat":-?[0-9]+\.([0-9]+))");
  while (std::getline(in, line)) {
    if (line.rfind("{\"class\":\"TPV\"", 0) != 0) continue;
    const auto j = nlohmann::json::parse(line, nullptr, false);
    if (j.is_discarded() || !j.contains("time") || !j.contains("lat") || !j.contains("lon") ||
        j.value("mode", 0) < 2) {
      continue;
    }
    Tpv t;
    t.t = *parse_gpsd_time(j["time"].get<std::string>());
    t.lat = j["lat"].get<double>();
    t.lon = j["lon"].get<double>();
    t.mode = j["mode"].get<int>();
    t.status = j.value("status", 0);
    std::smatch m;
    if (std::regex_search(line, m, lat_text)) t.decimals = static_cast<int>(m[1].length());
    out.push_back(t);
  }
  return out;
}

// The fixes a client should make of gpsd's reports: the first TPV with a fix at each time later
// than the last one's (status 5, 7 and 8 are no position fix).
std::vector<Tpv> epochs(const std::vector<Tpv>& all) {
  std::vector<Tpv> out;
  for (const Tpv& t : all) {
    if (t.status == 5 || t.status == 7 || t.status == 8) continue;
    if (!out.empty() && !(t.t > out.back().t + 1e-6)) continue;
    out.push_back(t);
  }
  return out;
}

FixKind kind_of(int status) {
  return status == 2   ? FixKind::kDgps
         : status == 3 ? FixKind::kRtkFixed
         : status == 4 ? FixKind::kRtkFloat
                       : FixKind::kGps;
}

// gpsd dates a receiver's two-digit year or GPS week against the machine's clock, so the gpsd
// here may date an old log 1024 weeks (or a multiple) later than the gpsd that wrote the .chk:
// times are compared modulo 1024 weeks.
constexpr double kRollover = 1024.0 * 7 * 86400;
double mod_rollover(double t) {
  return std::fmod(t, kRollover);
}

TEST(GpsdGnss, FixesFromGpsfakeMatchGpsdsRegressionOutput) {
  const fs::path data = fs::path(VCM_DATA_DIR) / "nmea";
  if (!fs::is_directory(data)) GTEST_SKIP() << "no test data at " << data;
  if (!have_program("gpsd") && !fs::exists("/usr/sbin/gpsd")) {
    GTEST_SKIP() << "gpsd is not installed (scripts/dev installs Debian's gpsd)";
  }
  if (!have_program("gpsfake")) {
    GTEST_SKIP() << "gpsfake is not installed (scripts/dev installs Debian's gpsd-clients)";
  }
  const fs::path work = fs::temp_directory_path() / ("vcm_gpsfake_" + std::to_string(::getpid()));
  fs::create_directories(work);
  std::vector<fs::path> logs;
  for (const auto& e : fs::directory_iterator(data)) {
    if (e.path().extension() == ".log") logs.push_back(e.path());
  }
  std::sort(logs.begin(), logs.end());
  ASSERT_EQ(logs.size(), 10u);
  size_t total = 0, total_chk = 0, total_fixes = 0, total_nmea = 0;
  for (const fs::path& log : logs) {
    SCOPED_TRACE(log.filename().string());
    const uint16_t port = free_port();
    const fs::path pipe = work / (log.filename().string() + ".pipe");
    Gpsfake fake(log.string(), port, pipe);
    ASSERT_GT(fake.pid, 0);
    GpsdOptions o;
    o.url = "gpsd://127.0.0.1:" + std::to_string(port);
    o.receiver_time = true;
    o.connect_timeout_s = 10.0;  // gpsfake starts python, then gpsd
    const auto t0 = Steady::now();
    GpsdGnss g(o, [&] { return since(t0); });
    std::vector<GnssFix> got;
    // gpsfake ends once the log is fed (about 2 s); 60 s at most.
    while (fake.running() && since(t0) < 60.0) {
      g.read(&got);
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    EXPECT_FALSE(fake.running()) << "gpsfake did not end within 60 s";
    g.read(&got);
    ASSERT_TRUE(g.fixes().plane() || got.empty());

    // 1. The same gpsd, seen by gpsfake's own client: one fix per epoch, the same values.
    const std::vector<Tpv> seen = epochs(tpvs_with_fix(pipe));
    ASSERT_EQ(got.size(), seen.size());
    for (size_t i = 0; i < got.size(); ++i) {
      double lat = 0.0, lon = 0.0;
      g.fixes().plane()->to_geodetic(Vec2(got[i].x, got[i].y), &lat, &lon);
      EXPECT_NEAR(got[i].t, seen[i].t, 1e-6) << i;
      EXPECT_NEAR(lat, seen[i].lat, 1e-9) << i;
      EXPECT_NEAR(lon, seen[i].lon, 1e-9) << i;
      EXPECT_EQ(got[i].kind, kind_of(seen[i].status)) << i;
    }
    EXPECT_EQ(g.counts().bad, 0u) << g.counts().last_bad;

    // 2. gpsd's regression output (.chk), by time of validity modulo 1024 weeks: every fix with
    // an epoch there agrees to the .chk's precision in lat and lon, and in mode.
    // The .chk's epochs as a client keeps them (times only forward: bt451 joins its sessions
    // out of order, and the later ones are dropped).
    std::map<long long, std::vector<Tpv>> chk;
    const std::vector<Tpv> chk_tpvs = tpvs_with_fix(log.string() + ".chk");
    for (const Tpv& e : epochs(chk_tpvs)) {
      for (const Tpv& t : chk_tpvs) {
        if (std::abs(t.t - e.t) < 1e-6) chk[std::llround(mod_rollover(t.t) * 1000.0)].push_back(t);
      }
    }
    size_t matched = 0, unmatched = 0;
    for (const GnssFix& f : got) {
      const auto it = chk.find(std::llround(mod_rollover(f.t) * 1000.0));
      if (it == chk.end()) {
        ++unmatched;
        continue;
      }
      double lat = 0.0, lon = 0.0;
      g.fixes().plane()->to_geodetic(Vec2(f.x, f.y), &lat, &lon);
      bool any = false;
      for (const Tpv& c : it->second) {
        const double tol = 0.5 * std::pow(10.0, -c.decimals) + 1e-11;
        any = any || (std::abs(lat - c.lat) <= tol && std::abs(lon - c.lon) <= tol &&
                      f.kind == kind_of(c.status));
      }
      EXPECT_TRUE(any) << "fix at " << f.t << " differs from the .chk's TPV there";
      matched += any ? 1 : 0;
    }
    // gpsd 3.22 (Debian 12) and the gpsd that wrote the .chk files disagree on at most one
    // epoch per log: the date of a session joined after midnight's (bt451), where the time runs
    // backward (humminbird-M37), after a cut-off sentence (triton400).
    EXPECT_LE(unmatched, 1u);
    EXPECT_GE(matched + 1, chk.size());
    // 3. Our own NMEA reader on the same log (same datum): each gpsd fix has an NMEA fix at the
    // same place (1 mm) of the same kind, and where both have the receiver's GST, the same sigma.
    size_t same_as_nmea = 0, nmea_fixes = 0;
    if (g.fixes().plane()) {
      NmeaGnssOptions no;
      no.datum_lat_deg = g.fixes().plane()->lat0_deg();
      no.datum_lon_deg = g.fixes().plane()->lon0_deg();
      const std::vector<GnssFix> nmea = read_nmea_log(log.string(), no);
      nmea_fixes = nmea.size();
      for (const GnssFix& f : got) {
        bool any = false;
        for (const GnssFix& n : nmea) {
          any = any ||
                (std::abs(n.x - f.x) < 1e-3 && std::abs(n.y - f.y) < 1e-3 && n.kind == f.kind &&
                 (n.sigma_m == 0.0 || f.sigma_m == 0.0 || std::abs(n.sigma_m - f.sigma_m) < 1e-9));
        }
        same_as_nmea += any ? 1 : 0;
      }
    }
    // One differs in bt451: gpsd dates the epoch after its out-of-order join a day later, where
    // the NMEA reader, with times of day only, drops it as running backward.
    EXPECT_LE(got.size() - same_as_nmea, 1u);
    total_nmea += same_as_nmea;
    std::printf(
        "[ gpsfake  ] %-36s %3zu fixes, %3zu match the .chk's %3zu epochs; %3zu of them are "
        "among the NMEA reader's %3zu\n",
        log.filename().c_str(), got.size(), matched, chk.size(), same_as_nmea, nmea_fixes);
    total += matched;
    total_chk += chk.size();
    total_fixes += got.size();
  }
  std::printf(
      "[ gpsfake  ] %zu fixes; %zu of %zu .chk epochs matched; %zu among the NMEA reader's\n",
      total_fixes, total, total_chk, total_nmea);
  fs::remove_all(work);
}

}  // namespace
}  // namespace vcm::drivers
