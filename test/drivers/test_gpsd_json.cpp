// gpsd's JSON reports (drivers/gpsd_json.hpp): TPV, SKY and GST parsed from fixed lines, bad
// lines reported and never thrown, and the reports turned into fixes as NmeaGnss does.
#include "vcm/drivers/gpsd_json.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "vcm/core/units.hpp"

namespace vcm::drivers {
namespace {

// From skytraq-dgps.log.chk (gpsd's regression output).
const char* kTpv =
    R"({"class":"TPV","status":2,"mode":3,"time":"2016-04-07T21:31:21.000Z","ept":0.005,)"
    R"("lat":44.068826440,"lon":-121.314475755,"altHAE":1082.2370,"altMSL":1102.5370,)"
    R"("alt":1102.5370,"epv":12.650,"track":122.7000,"magtrack":137.1185,"magvar":14.4,)"
    R"("speed":0.000,"geoidSep":-20.300,"eph":5.700,"sep":11.875})";
const char* kSky = R"({"class":"SKY","hdop":1.20,"pdop":2.50,"vdop":2.20,"uSat":7})";
const char* kGst =
    R"({"class":"GST","time":"2016-04-07T21:31:21.000Z","rms":16.100,"major":22.200,)"
    R"("minor":10.200,"orient":2.000,"lat":0.400,"lon":0.600,"alt":1.400})";

std::string tpv(const std::string& time, double lat, double lon, int mode, int status,
                double speed = 0.0, double track = 0.0) {
  char buf[320];
  std::snprintf(buf, sizeof buf,
                R"({"class":"TPV","device":"/dev/ttyACM0","mode":%d,"status":%d,"time":"%s",)"
                R"("lat":%.9f,"lon":%.9f,"speed":%.3f,"track":%.4f})",
                mode, status, time.c_str(), lat, lon, speed, track);
  return buf;
}

TEST(GpsdJson, ParsesTpvSkyAndGst) {
  const GpsdReport t = parse_gpsd_line(kTpv);
  ASSERT_EQ(t.kind, GpsdClass::kTpv) << t.error;
  EXPECT_EQ(t.tpv.mode, 3);
  EXPECT_EQ(t.tpv.status, 2);
  ASSERT_TRUE(t.tpv.time_s);
  EXPECT_DOUBLE_EQ(*t.tpv.time_s, 1460064681.0);  // date -u -d 2016-04-07T21:31:21Z +%s
  EXPECT_DOUBLE_EQ(*t.tpv.lat_deg, 44.068826440);
  EXPECT_DOUBLE_EQ(*t.tpv.lon_deg, -121.314475755);
  EXPECT_DOUBLE_EQ(*t.tpv.alt_m, 1082.2370);  // altHAE before alt
  EXPECT_DOUBLE_EQ(*t.tpv.eph_m, 5.7);
  EXPECT_FALSE(t.tpv.epx_m);
  EXPECT_DOUBLE_EQ(*t.tpv.track_deg, 122.7);
  EXPECT_DOUBLE_EQ(*t.tpv.speed_mps, 0.0);

  const GpsdReport s = parse_gpsd_line(kSky);
  ASSERT_EQ(s.kind, GpsdClass::kSky) << s.error;
  EXPECT_DOUBLE_EQ(*s.sky.hdop, 1.2);
  EXPECT_EQ(*s.sky.satellites_used, 7);
  // Without uSat, the satellites marked used are counted.
  const GpsdReport s2 = parse_gpsd_line(
      R"({"class":"SKY","satellites":[{"PRN":7,"used":false},{"PRN":30,"used":true},)"
      R"({"PRN":9,"used":true}]})");
  ASSERT_EQ(s2.kind, GpsdClass::kSky);
  EXPECT_EQ(*s2.sky.satellites_used, 2);
  EXPECT_FALSE(s2.sky.hdop);

  const GpsdReport g = parse_gpsd_line(std::string(kGst) + "\r");  // gpsd ends lines CR LF
  ASSERT_EQ(g.kind, GpsdClass::kGst) << g.error;
  EXPECT_DOUBLE_EQ(*g.gst.sigma_lat_m, 0.4);
  EXPECT_DOUBLE_EQ(*g.gst.sigma_lon_m, 0.6);

  const GpsdReport v = parse_gpsd_line(R"({"class":"VERSION","release":"3.22"})");
  EXPECT_EQ(v.kind, GpsdClass::kOther);
  EXPECT_EQ(v.class_name, "VERSION");
}

TEST(GpsdJson, BadLinesAreReportedWithTheirReasonAndNeverThrow) {
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"", "not JSON"},
      {"{", "not JSON"},
      {R"({"class":"TPV","lat":44.0)", "not JSON"},  // cut off
      {"[1,2]", "not a JSON object"},
      {R"({"mode":3})", "no class"},
      {R"({"class":3})", "no class"},
      {R"({"class":"TPV","lat":"44.0"})", "TPV: lat is not a number"},
      {R"({"class":"TPV","mode":"3"})", "TPV: mode is not an integer"},
      {R"({"class":"TPV","mode":2.5})", "TPV: mode is not an integer"},
      {R"({"class":"TPV","time":"yesterday"})", "TPV: time 'yesterday' is not"},
      {R"({"class":"TPV","time":12})", "TPV: time is not a string"},
      {R"({"class":"TPV","lat":95.0,"lon":0})", "TPV: lat outside"},
      {R"({"class":"SKY","hdop":[1]})", "SKY: hdop is not a number"},
      {R"({"class":"GST","lat":{}})", "GST: lat is not a number"},
      {"\x01\xff\xfe garbage", "not JSON"},
  };
  for (const auto& [line, why] : bad) {
    GpsdReport r;
    ASSERT_NO_THROW(r = parse_gpsd_line(line)) << line;
    EXPECT_EQ(r.kind, GpsdClass::kBad) << line;
    EXPECT_EQ(r.error.rfind(why, 0), 0u) << line << " -> " << r.error;
  }
  // Missing members are not errors: they are absent.
  const GpsdReport r = parse_gpsd_line(R"({"class":"TPV","mode":1})");
  ASSERT_EQ(r.kind, GpsdClass::kTpv);
  EXPECT_FALSE(r.tpv.time_s);
  EXPECT_FALSE(r.tpv.lat_deg);
  // null is absent too (gpsd writes no nulls, other servers may).
  const GpsdReport n = parse_gpsd_line(R"({"class":"TPV","mode":3,"lat":null})");
  ASSERT_EQ(n.kind, GpsdClass::kTpv);
  EXPECT_FALSE(n.tpv.lat_deg);
}

TEST(GpsdJson, ParsesGpsdTimesAndRefusesOthers) {
  EXPECT_DOUBLE_EQ(*parse_gpsd_time("1970-01-01T00:00:00Z"), 0.0);
  EXPECT_DOUBLE_EQ(*parse_gpsd_time("2000-01-01T00:00:00.000Z"), 946684800.0);
  EXPECT_DOUBLE_EQ(*parse_gpsd_time("2024-02-29T23:59:59Z"), 1709251199.0);
  EXPECT_NEAR(*parse_gpsd_time("2007-04-08T09:53:05.802Z") - 1176025985.0, 0.802, 1e-6);
  for (const char* s :
       {"2023-02-29T00:00:00Z", "2024-13-01T00:00:00Z", "2024-01-32T00:00:00Z",
        "2024-01-01T24:00:00Z", "2024-01-01T00:00:00", "2024-01-01T00:00:00+01:00",
        "2024-01-01 00:00:00Z", "2024-01-01T00:00:00.Z", "24-01-01T00:00:00Z", ""}) {
    EXPECT_FALSE(parse_gpsd_time(s)) << s;
  }
}

TEST(GpsdFixes, MakesOneFixPerEpochInTheLocalFrameWithTheNmeaConventions) {
  GpsdFixOptions o;
  o.datum_lat_deg = 45.0;
  o.datum_lon_deg = 10.0;
  GpsdFixes f(o);
  std::vector<GnssFix> out;
  const LocalTangentPlane plane(45.0, 10.0);
  f.add(parse_gpsd_line(R"({"class":"SKY","hdop":0.8,"uSat":12})"), &out);
  f.add(parse_gpsd_line(R"({"class":"GST","time":"2026-12-24T12:00:00.000Z","lat":0.3,"lon":0.4})"),
        &out);
  f.add(parse_gpsd_line(tpv("2026-12-24T12:00:00.000Z", 45.001, 10.002, 3, 3, 2.0, 90.0)), &out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].kind, FixKind::kRtkFixed);
  EXPECT_DOUBLE_EQ(out[0].t, *parse_gpsd_time("2026-12-24T12:00:00.000Z"));
  const Vec2 p = plane.to_enu(45.001, 10.002);
  EXPECT_NEAR(out[0].x, p.x(), 1e-6);
  EXPECT_NEAR(out[0].y, p.y(), 1e-6);
  EXPECT_GT(out[0].x, 150.0);  // 0.002 deg of longitude at 45 N: 157 m east
  EXPECT_GT(out[0].y, 110.0);  // 0.001 deg of latitude: 111 m north
  EXPECT_DOUBLE_EQ(out[0].hdop, 0.8);
  EXPECT_NEAR(out[0].sigma_m, std::sqrt(0.5 * (0.09 + 0.16)), 1e-12);
  ASSERT_TRUE(out[0].has_velocity);
  EXPECT_DOUBLE_EQ(out[0].speed_mps, 2.0);
  EXPECT_NEAR(out[0].course, 0.0, 1e-12);  // due east: ENU yaw 0
  EXPECT_EQ(*f.satellites_used(), 12);

  // gpsd's update of the same epoch is not a second fix.
  f.add(parse_gpsd_line(tpv("2026-12-24T12:00:00.000Z", 45.001, 10.002, 3, 3, 2.0, 90.0)), &out);
  EXPECT_EQ(out.size(), 1u);
  EXPECT_EQ(f.counts().repeats, 1u);

  // Next epoch: slow (no course), DGPS, heading north; the GST is 1 s old (still used).
  f.add(parse_gpsd_line(tpv("2026-12-24T12:00:01.000Z", 45.001, 10.002, 2, 2, 0.3, 0.0)), &out);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[1].kind, FixKind::kDgps);
  EXPECT_FALSE(out[1].has_velocity);
  EXPECT_GT(out[1].sigma_m, 0.0);
  // Two seconds on, the GST is too old: sigma_m 0, the estimator's own then.
  f.add(parse_gpsd_line(tpv("2026-12-24T12:00:03.000Z", 45.001, 10.002, 3, 4, 5.0, 0.0)), &out);
  ASSERT_EQ(out.size(), 3u);
  EXPECT_EQ(out[2].kind, FixKind::kRtkFloat);
  EXPECT_EQ(out[2].sigma_m, 0.0);
  EXPECT_NEAR(out[2].course, kPi / 2.0, 1e-12);  // due north

  // Time running backward: dropped with a reason.
  f.add(parse_gpsd_line(tpv("2026-12-24T12:00:02.000Z", 45.0, 10.0, 3, 1)), &out);
  EXPECT_EQ(out.size(), 3u);
  EXPECT_EQ(f.counts().backward, 1u);
  EXPECT_NE(f.counts().last_reason.find("backward"), std::string::npos);
}

TEST(GpsdFixes, NoFixModesAndIncompleteReportsGiveNoFix) {
  GpsdFixes f;
  std::vector<GnssFix> out;
  f.add(parse_gpsd_line(tpv("2026-12-24T12:00:00.000Z", 45.0, 10.0, 1, 0)), &out);    // mode 1
  f.add(parse_gpsd_line(tpv("2026-12-24T12:00:00.500Z", 45.0, 10.0, 0, 0)), &out);    // unknown
  f.add(parse_gpsd_line(tpv("2026-12-24T12:00:01.000Z", 45.0, 10.0, 3, 5)), &out);    // DR only
  f.add(parse_gpsd_line(tpv("2026-12-24T12:00:02.000Z", 45.0, 10.0, 3, 7)), &out);    // time only
  f.add(parse_gpsd_line(tpv("2026-12-24T12:00:03.000Z", 45.0, 10.0, 3, 8)), &out);    // simulated
  f.add(parse_gpsd_line(R"({"class":"TPV","mode":3,"lat":45.0,"lon":10.0})"), &out);  // no time
  f.add(parse_gpsd_line(R"({"class":"TPV","mode":3,"time":"2026-12-24T12:00:04Z"})"), &out);
  EXPECT_TRUE(out.empty());
  EXPECT_EQ(f.counts().no_fix, 5u);
  EXPECT_EQ(f.counts().incomplete, 2u);
  EXPECT_FALSE(f.plane());  // no datum from a report without a fix
  // The first fix sets the datum: it is at the origin, plain GNSS, HDOP 1 without a SKY.
  f.add(parse_gpsd_line(tpv("2026-12-24T12:00:05.000Z", 45.0, 10.0, 3, 0)), &out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].kind, FixKind::kGps);
  EXPECT_NEAR(out[0].x, 0.0, 1e-9);
  EXPECT_NEAR(out[0].y, 0.0, 1e-9);
  EXPECT_DOUBLE_EQ(out[0].hdop, 1.0);
}

TEST(GpsdFixes, KeepsToOneDeviceWhenAsked) {
  GpsdFixOptions o;
  o.device = "/dev/ttyACM0";
  GpsdFixes f(o);
  std::vector<GnssFix> out;
  std::string other = tpv("2026-12-24T12:00:00.000Z", 45.0, 10.0, 3, 0);
  other.replace(other.find("ttyACM0"), 7, "ttyUSB1");
  f.add(parse_gpsd_line(other), &out);
  EXPECT_TRUE(out.empty());
  EXPECT_EQ(f.counts().other_device, 1u);
  f.add(parse_gpsd_line(tpv("2026-12-24T12:00:00.000Z", 45.0, 10.0, 3, 0)), &out);
  EXPECT_EQ(out.size(), 1u);
  GpsdFixOptions bad;
  bad.datum_lat_deg = 45.0;
  EXPECT_THROW(bad.validate(), std::invalid_argument);
  bad.datum_lon_deg = 10.0;
  bad.course_min_speed_mps = -1.0;
  EXPECT_THROW(bad.validate(), std::invalid_argument);
}

}  // namespace
}  // namespace vcm::drivers
