// The NMEA writer: epochs written and read back through NmeaReader and NmeaGnss (and the stream
// device) give back the fixes; the local plane's inverse; options and bad fixes refused.
#include "vcm/drivers/nmea_writer.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "vcm/core/units.hpp"
#include "vcm/drivers/nmea_gnss.hpp"

namespace vcm::drivers {
namespace {

// Fixes every 0.1 s, moving, cycling through the kinds; HDOP on the writer's 0.01 grid.
std::vector<GnssFix> trajectory(int n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> pos(-2000.0, 2000.0), speed(0.8, 12.0), course(-kPi, kPi),
      sigma(0.005, 3.0);
  const FixKind kinds[] = {FixKind::kGps, FixKind::kDgps, FixKind::kRtkFloat, FixKind::kRtkFixed};
  std::vector<GnssFix> out;
  for (int k = 0; k < n; ++k) {
    GnssFix f;
    f.t = 0.1 * k;
    f.kind = kinds[k % 4];
    f.x = pos(rng);
    f.y = pos(rng);
    f.sigma_m = sigma(rng);
    f.hdop = static_cast<double>(50 + rng() % 400) / 100.0;
    f.has_velocity = k % 5 != 3;
    f.speed_mps = f.has_velocity ? speed(rng) : 0.0;
    f.course = f.has_velocity ? course(rng) : 0.0;
    out.push_back(f);
  }
  return out;
}

std::vector<GnssFix> read_back(const std::string& text, const NmeaWriterOptions& w,
                               NmeaCounts* counts = nullptr) {
  NmeaGnssOptions o;
  o.datum_lat_deg = w.datum_lat_deg;
  o.datum_lon_deg = w.datum_lon_deg;
  NmeaReader reader;
  std::vector<NmeaSentence> sentences;
  reader.push(text, &sentences);
  reader.finish(&sentences);
  if (counts) *counts = reader.counts();
  NmeaGnss gnss(o);
  std::vector<GnssFix> fixes;
  for (const auto& s : sentences) gnss.add(s, &fixes);
  gnss.flush(&fixes);
  return fixes;
}

double angle_diff(double a, double b) {
  return std::abs(wrap_angle(a - b));
}

void expect_same(const GnssFix& got, const GnssFix& want, double t0, int i) {
  EXPECT_NEAR(got.t, want.t - t0, 1e-6) << i;
  EXPECT_EQ(got.kind, want.kind) << i;
  EXPECT_NEAR(got.x, want.x, 1e-3) << i;
  EXPECT_NEAR(got.y, want.y, 1e-3) << i;
  EXPECT_NEAR(got.hdop, want.hdop, 1e-3) << i;
  EXPECT_NEAR(got.sigma_m, want.sigma_m, 1e-3) << i;
  ASSERT_EQ(got.has_velocity, want.has_velocity) << i;
  if (want.has_velocity) {
    EXPECT_NEAR(got.speed_mps * 3600.0 / 1852.0, want.speed_mps * 3600.0 / 1852.0, 1e-3) << i;
    EXPECT_LT(rad_to_deg(angle_diff(got.course, want.course)), 0.01) << i;
  }
}

TEST(NmeaWriter, TheLocalPlanesInverseIsExact) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-20000.0, 20000.0);
  for (const auto& [lat0, lon0] :
       {std::pair{45.0, 7.0}, {-33.9, 151.2}, {0.0, 0.0}, {64.1, -21.9}, {10.0, 179.99}}) {
    const LocalTangentPlane plane(lat0, lon0);
    for (int i = 0; i < 200; ++i) {
      const Vec2 p(u(rng), u(rng));
      double lat = 0.0, lon = 0.0;
      plane.to_geodetic(p, &lat, &lon);
      EXPECT_GE(lon, -180.0);
      EXPECT_LT(lon, 180.0);
      const Vec2 back = plane.to_enu(lat, lon);
      EXPECT_NEAR(back.x(), p.x(), 1e-8);
      EXPECT_NEAR(back.y(), p.y(), 1e-8);
    }
    double lat = 1.0, lon = 1.0;
    plane.to_geodetic(Vec2(0.0, 0.0), &lat, &lon);
    EXPECT_EQ(lat, lat0);
    EXPECT_EQ(lon, lon0);
  }
  // Across the antimeridian: 2 km east of 179.99 E is in the western hemisphere.
  const LocalTangentPlane plane(10.0, 179.99);
  double lat = 0.0, lon = 0.0;
  plane.to_geodetic(Vec2(2000.0, 0.0), &lat, &lon);
  EXPECT_LT(lon, -179.0);
}

TEST(NmeaWriter, EpochsReadBackAsTheFixes) {
  NmeaWriterOptions w;
  w.datum_lat_deg = 45.123;
  w.datum_lon_deg = 7.654;
  const NmeaWriter writer(w);
  const std::vector<GnssFix> in = trajectory(200, 3);
  std::string text;
  for (const GnssFix& f : in) text += writer.epoch(f);
  NmeaCounts counts;
  const std::vector<GnssFix> out = read_back(text, w, &counts);
  EXPECT_EQ(counts.sentences, 3u * in.size());  // every checksum good
  EXPECT_EQ(counts.bad_checksum + counts.no_checksum + counts.malformed + counts.cut_off, 0u);
  ASSERT_EQ(out.size(), in.size());
  for (size_t i = 0; i < in.size(); ++i) expect_same(out[i], in[i], in[0].t, static_cast<int>(i));
}

TEST(NmeaWriter, SouthernAndWesternHemispheresAndANonZeroStart) {
  NmeaWriterOptions w;
  w.datum_lat_deg = -0.001;  // the equator and the prime meridian within the plane
  w.datum_lon_deg = 0.001;
  w.utc_start_s = 100.0;
  w.talker = "GN";
  const NmeaWriter writer(w);
  std::vector<GnssFix> in = trajectory(40, 5);
  for (auto& f : in) f.t += 5.0;
  std::string text;
  for (const GnssFix& f : in) text += writer.epoch(f);
  EXPECT_NE(text.find(",S,"), std::string::npos);
  EXPECT_NE(text.find(",N,"), std::string::npos);
  EXPECT_NE(text.find(",W,"), std::string::npos);
  EXPECT_NE(text.find(",E,"), std::string::npos);
  EXPECT_EQ(text.rfind("$GNGGA,000145.00,", 0), 0u) << text.substr(0, 40);
  const std::vector<GnssFix> out = read_back(text, w);
  ASSERT_EQ(out.size(), in.size());
  for (size_t i = 0; i < in.size(); ++i) expect_same(out[i], in[i], in[0].t, static_cast<int>(i));
}

TEST(NmeaWriter, TheSentencesAsAReceiverSendsThem) {
  NmeaWriterOptions w;
  w.utc_date = "2026-03-14";
  const NmeaWriter writer(w);
  GnssFix f;
  f.t = 3723.456;  // 13:02:03.46
  f.kind = FixKind::kRtkFixed;
  f.sigma_m = 0.012;
  f.hdop = 0.7;
  f.has_velocity = true;
  f.speed_mps = 1852.0 / 3600.0;  // 1 knot
  f.course = 0.0;                 // east: 90 degrees true
  const std::vector<NmeaSentence> s = nmea_sentences(writer.epoch(f));
  ASSERT_EQ(s.size(), 3u);
  EXPECT_EQ(s[0].text.substr(0, 50), "$GPGGA,130203.46,4500.00000000,N,00700.00000000,E,");
  EXPECT_EQ(s[0].fields[5], "4");
  EXPECT_EQ(s[0].fields[6], "12");
  EXPECT_EQ(s[0].fields[7], "0.70");
  EXPECT_EQ(s[1].type, "RMC");
  EXPECT_EQ(s[1].fields[1], "A");
  EXPECT_EQ(s[1].fields[6], "1.000");
  EXPECT_EQ(s[1].fields[7], "90.00");
  EXPECT_EQ(s[1].fields[8], "140326");
  EXPECT_EQ(s[1].fields[11], "R");
  EXPECT_EQ(s[2].type, "GST");
  EXPECT_EQ(s[2].fields[5], "0.012");
  EXPECT_EQ(s[2].fields[6], "0.012");
  const std::string text = writer.epoch(f);
  for (size_t at = 0; (at = text.find('$', at)) != std::string::npos; ++at) {
    EXPECT_EQ(text.substr(text.find('*', at) + 3, 2), "\r\n");
  }
  // Heading north (yaw pi/2) is course 0; a yaw just below pi/2 is just below 360, never 360.
  f.course = kPi / 2.0;
  EXPECT_EQ(nmea_sentences(writer.epoch(f))[1].fields[7], "0.00");
  f.course = kPi / 2.0 + deg_to_rad(0.001);
  EXPECT_EQ(nmea_sentences(writer.epoch(f))[1].fields[7], "0.00");
  f.course = kPi / 2.0 + deg_to_rad(0.5);
  EXPECT_EQ(nmea_sentences(writer.epoch(f))[1].fields[7], "359.50");
  // At rest: empty speed and course.
  f.has_velocity = false;
  const NmeaSentence rmc = nmea_sentences(writer.epoch(f))[1];
  EXPECT_EQ(rmc.fields[6], "");
  EXPECT_EQ(rmc.fields[7], "");
  // Each kind's GGA quality and RMC mode.
  const std::pair<FixKind, std::pair<const char*, const char*>> kinds[] = {
      {FixKind::kGps, {"1", "A"}},
      {FixKind::kDgps, {"2", "D"}},
      {FixKind::kRtkFixed, {"4", "R"}},
      {FixKind::kRtkFloat, {"5", "F"}}};
  for (const auto& [kind, codes] : kinds) {
    f.kind = kind;
    const std::vector<NmeaSentence> k = nmea_sentences(writer.epoch(f));
    EXPECT_EQ(k[0].fields[5], codes.first);
    EXPECT_EQ(k[1].fields[11], codes.second);
  }
}

TEST(NmeaWriter, TimesWrapAtMidnightAndTheDateAdvances) {
  NmeaWriterOptions w;
  w.utc_start_s = 86399.0;
  w.utc_date = "2024-02-28";
  const NmeaWriter writer(w);
  std::vector<GnssFix> in = trajectory(30, 7);  // 23:59:59.0 to 00:00:01.9
  std::string text;
  for (const GnssFix& f : in) text += writer.epoch(f);
  const std::vector<NmeaSentence> s = nmea_sentences(text);
  EXPECT_EQ(s.front().fields[0], "235959.00");
  EXPECT_EQ(s[1].fields[8], "280224");
  EXPECT_EQ(s[s.size() - 3].fields[0], "000001.90");
  EXPECT_EQ(s[s.size() - 2].fields[8], "290224");  // a leap year
  const std::vector<GnssFix> out = read_back(text, w);
  ASSERT_EQ(out.size(), in.size());
  for (size_t i = 0; i < in.size(); ++i) expect_same(out[i], in[i], in[0].t, static_cast<int>(i));
  // A whole day later on 2023-12-31: the next year.
  w.utc_date = "2023-12-31";
  GnssFix f = in[0];
  f.t = 1.0;
  EXPECT_EQ(nmea_sentences(NmeaWriter(w).epoch(f))[1].fields[8], "010124");
}

TEST(NmeaWriter, AFixOfKindNoneIsWrittenAsNoFix) {
  NmeaWriterOptions w;
  const NmeaWriter writer(w);
  std::vector<GnssFix> in = trajectory(10, 9);
  GnssFix none = in[4];
  none.kind = FixKind::kNone;
  std::string text;
  for (size_t i = 0; i < in.size(); ++i) text += writer.epoch(i == 4 ? none : in[i]);
  const std::vector<NmeaSentence> lone = nmea_sentences(writer.epoch(none));
  ASSERT_EQ(lone.size(), 2u);  // no GST
  EXPECT_EQ(lone[0].fields[1], "");
  EXPECT_EQ(lone[0].fields[5], "0");
  EXPECT_EQ(lone[1].fields[1], "V");
  EXPECT_EQ(lone[1].fields[2], "");
  EXPECT_EQ(lone[1].fields[6], "");
  EXPECT_EQ(lone[1].fields[11], "N");
  // The reader emits no fix for it; the others come through.
  const std::vector<GnssFix> out = read_back(text, w);
  ASSERT_EQ(out.size(), in.size() - 1);
  for (size_t i = 0, j = 0; i < in.size(); ++i) {
    if (i == 4) continue;
    expect_same(out[j++], in[i], in[0].t, static_cast<int>(i));
  }
}

TEST(NmeaWriter, NonFiniteAndNegativeFieldsThrow) {
  const NmeaWriter writer;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  GnssFix good;
  good.kind = FixKind::kGps;
  EXPECT_NO_THROW(writer.epoch(good));
  for (double GnssFix::*field : {&GnssFix::t, &GnssFix::x, &GnssFix::y, &GnssFix::sigma_m,
                                 &GnssFix::hdop, &GnssFix::speed_mps, &GnssFix::course}) {
    for (const double bad : {nan, inf, -inf}) {
      GnssFix f = good;
      f.*field = bad;
      EXPECT_THROW(writer.epoch(f), std::invalid_argument);
    }
  }
  GnssFix neg = good;
  neg.sigma_m = -0.1;
  EXPECT_THROW(writer.epoch(neg), std::invalid_argument);
  neg = good;
  neg.speed_mps = -1.0;
  EXPECT_THROW(writer.epoch(neg), std::invalid_argument);
}

TEST(NmeaWriter, OptionsValidationNamesTheField) {
  auto error_of = [](void (*change)(NmeaWriterOptions&)) {
    NmeaWriterOptions o;
    change(o);
    try {
      NmeaWriter w(o);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(error_of([](NmeaWriterOptions& o) { o.datum_lat_deg = 90.0; }).find("datum_lat_deg"),
            std::string::npos);
  EXPECT_NE(error_of([](NmeaWriterOptions& o) { o.datum_lon_deg = NAN; }).find("datum_lon_deg"),
            std::string::npos);
  EXPECT_NE(error_of([](NmeaWriterOptions& o) { o.utc_start_s = 86400.0; }).find("utc_start_s"),
            std::string::npos);
  EXPECT_NE(error_of([](NmeaWriterOptions& o) { o.utc_start_s = -1.0; }).find("utc_start_s"),
            std::string::npos);
  EXPECT_NE(error_of([](NmeaWriterOptions& o) { o.talker = "gp"; }).find("talker"),
            std::string::npos);
  EXPECT_NE(error_of([](NmeaWriterOptions& o) { o.talker = "GPS"; }).find("talker"),
            std::string::npos);
  EXPECT_NE(error_of([](NmeaWriterOptions& o) { o.satellites = 100; }).find("satellites"),
            std::string::npos);
  EXPECT_NE(error_of([](NmeaWriterOptions& o) { o.utc_date = "2025-02-29"; }).find("utc_date"),
            std::string::npos);
  EXPECT_NE(error_of([](NmeaWriterOptions& o) { o.utc_date = "25-01-01"; }).find("utc_date"),
            std::string::npos);
  EXPECT_NE(error_of([](NmeaWriterOptions& o) { o.altitude_m = INFINITY; }).find("altitude_m"),
            std::string::npos);
  EXPECT_EQ(error_of([](NmeaWriterOptions&) {}), "");
}

TEST(NmeaWriter, ThroughTheStreamDevice) {
  NmeaWriterOptions w;
  const NmeaWriter writer(w);
  const std::vector<GnssFix> in = trajectory(50, 11);
  std::string pending;
  double now = 0.0;
  NmeaStreamOptions o;
  o.fixes.datum_lat_deg = w.datum_lat_deg;
  o.fixes.datum_lon_deg = w.datum_lon_deg;
  o.latency_s = 0.05;
  NmeaStreamGnss dev(
      [&](char* buf, size_t n) {
        const size_t k = std::min(n, pending.size());
        pending.copy(buf, k);
        pending.erase(0, k);
        return static_cast<long>(k);
      },
      [&] { return now; }, o);
  std::vector<GnssFix> out;
  for (const GnssFix& f : in) {
    pending += writer.epoch(f);
    now = 500.0 + f.t + 0.05;  // valid at 500 + t on the vehicle's clock
    dev.read(&out);
  }
  EXPECT_EQ(dev.unstamped(), 1u);  // the first epoch, before any offset
  ASSERT_EQ(out.size(), in.size() - 1);
  for (size_t i = 0; i < out.size(); ++i) {
    GnssFix want = in[i + 1];
    want.t += 500.0;
    expect_same(out[i], want, 0.0, static_cast<int>(i + 1));
  }
  EXPECT_EQ(dev.assembler().cycle_end(), "GST");
}

}  // namespace
}  // namespace vcm::drivers
