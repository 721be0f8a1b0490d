// NMEA 0183 framing, decoding and fix assembly (drivers/nmea.hpp), on synthetic sentences and
// on the gpsd regression logs in ../shared/data/nmea against gpsd's expected output (.chk).
#include "vcm/drivers/nmea.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace vcm::drivers {
namespace {

const std::vector<std::string> kLogs = {"bt451",       "gp-320fw-2019-04-07-coldboot",
                                        "haicom-305N", "humminbird-M37",
                                        "iTrek",       "nl2008u",
                                        "nmea-rtk",    "skytraq-dgps",
                                        "triton400",   "ublox-f9p-hpnmea"};

std::string log_path(const std::string& name) {
  return std::string(VCM_DATA_DIR) + "/nmea/" + name + ".log";
}

#define REQUIRE_DATA(path)                                                      \
  if (!std::filesystem::exists(path)) {                                         \
    GTEST_SKIP() << "real data not found: " << (path) << " (set VCM_DATA_DIR)"; \
  }

std::string slurp(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// gpsd's expected output: each accepted sentence, then the JSON reports it set off.
struct ChkEntry {
  std::string sentence;
  std::vector<nlohmann::json> reports;
};
std::vector<ChkEntry> read_chk(const std::string& path) {
  std::vector<ChkEntry> out;
  std::istringstream in(slurp(path));
  std::string line;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    if (line[0] == '$' || line[0] == '!') {
      out.push_back({line, {}});
    } else if (line[0] == '{' && !out.empty()) {
      out.back().reports.push_back(nlohmann::json::parse(line));
    }
  }
  return out;
}

NmeaSentence one(const std::string& text) {
  NmeaCounts c;
  const std::vector<NmeaSentence> v = nmea_sentences(text + "\r\n", &c);
  EXPECT_EQ(v.size(), 1u) << text << " rejected: " << c.last_reject;
  return v.empty() ? NmeaSentence{} : v.front();
}

std::string with_checksum(const std::string& body) {
  char buf[8];
  std::snprintf(buf, sizeof buf, "*%02X", nmea_checksum(body));
  return "$" + body + buf;
}

// --- Framing --------------------------------------------------------------------------------

TEST(NmeaFraming, TheTextbookGgaHasChecksum47) {
  EXPECT_EQ(nmea_checksum("GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,"), 0x47u);
  const NmeaSentence s = one("$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*47");
  EXPECT_EQ(s.talker, "GP");
  EXPECT_EQ(s.type, "GGA");
  ASSERT_EQ(s.fields.size(), 14u);
  EXPECT_EQ(s.fields[0], "123519");
  EXPECT_EQ(s.fields[13], "");
}

TEST(NmeaFraming, RejectsWhatGpsdRejectsAndCountsWhy) {
  const std::string good = with_checksum("GPRMC,235949.00,V,0000.0000,N,00000.0000,E,,,161206,,,N");
  const std::string text = "# a comment $GPXXX,1*00\n" +                 // comment
                           good.substr(0, good.size() - 2) + "00\r\n" +  // bad checksum
                           "$GPGGA,1,2,3\n" +                            // no checksum
                           with_checksum("GPGSA,A,1,,") + good + "\r" +  // run together
                           "$GPGSA,A,1*1E0,*4E\n" +                      // two '*'
                           good + "  \n" +                               // trailing blanks
                           "garbage without a start\n";
  NmeaCounts c;
  const std::vector<NmeaSentence> v = nmea_sentences(text, &c);
  ASSERT_EQ(v.size(), 2u);
  EXPECT_EQ(v[0].text, good);
  EXPECT_EQ(v[1].text, good);
  EXPECT_EQ(c.sentences, 2u);
  EXPECT_EQ(c.bad_checksum, 1u);
  EXPECT_EQ(c.no_checksum, 1u);
  EXPECT_EQ(c.cut_off, 1u);
  EXPECT_EQ(c.malformed, 1u);
  EXPECT_EQ(c.lines, 7u);
}

TEST(NmeaFraming, LowerCaseHexAndProprietaryAddresses) {
  std::string s = with_checksum("PSTI,030,1");
  s[s.size() - 1] = static_cast<char>(std::tolower(s[s.size() - 1]));
  s[s.size() - 2] = static_cast<char>(std::tolower(s[s.size() - 2]));
  const NmeaSentence p = one(s);
  EXPECT_EQ(p.talker, "P");
  EXPECT_EQ(p.type, "STI");
}

TEST(NmeaFraming, ChunksGiveTheSameSentencesAsTheWholeText) {
  const std::string path = log_path("gp-320fw-2019-04-07-coldboot");
  REQUIRE_DATA(path);
  const std::string text = slurp(path);
  const std::vector<NmeaSentence> whole = nmea_sentences(text);
  for (const size_t chunk : {size_t{1}, size_t{7}, size_t{64}}) {
    NmeaReader r;
    std::vector<NmeaSentence> v;
    for (size_t i = 0; i < text.size(); i += chunk) r.push(text.substr(i, chunk), &v);
    r.finish(&v);
    ASSERT_EQ(v.size(), whole.size()) << chunk;
    for (size_t i = 0; i < v.size(); ++i) EXPECT_EQ(v[i].text, whole[i].text) << chunk;
  }
}

// Every log: the accepted sentences are exactly those gpsd accepted, in order.
TEST(NmeaFraming, AcceptsExactlyTheSentencesGpsdAcceptsOnEveryLog) {
  for (const auto& name : kLogs) {
    const std::string path = log_path(name);
    REQUIRE_DATA(path);
    SCOPED_TRACE(name);
    NmeaCounts c;
    const std::vector<NmeaSentence> mine = nmea_sentences(slurp(path), &c);
    const std::vector<ChkEntry> chk = read_chk(path + ".chk");
    ASSERT_EQ(mine.size(), chk.size()) << "last rejected: " << c.last_reject;
    for (size_t i = 0; i < mine.size(); ++i) ASSERT_EQ(mine[i].text, chk[i].sentence) << i;
  }
}

TEST(NmeaFraming, TheGarbledLogsRejectionsAreTheReadmesCounts) {
  const std::string path = log_path("gp-320fw-2019-04-07-coldboot");
  REQUIRE_DATA(path);
  NmeaCounts c;
  nmea_sentences(slurp(path), &c);
  EXPECT_EQ(c.sentences, 91u);  // README: 86 whole lines + 5 recovered from run-together lines
  EXPECT_GT(c.bad_checksum + c.no_checksum + c.cut_off + c.malformed, 0u);
}

// --- Decoders against gpsd's reports -------------------------------------------------------

struct Position {
  double lat = 0.0, lon = 0.0;
};
std::optional<Position> position_of(const NmeaSentence& s) {
  if (const auto g = decode_gga(s); g && g->has_position) return Position{g->lat_deg, g->lon_deg};
  if (const auto r = decode_rmc(s); r && r->has_position) return Position{r->lat_deg, r->lon_deg};
  if (const auto l = decode_gll(s); l && l->valid) return Position{l->lat_deg, l->lon_deg};
  return std::nullopt;
}

TEST(NmeaDecode, PositionSpeedCourseStatusHdopAndGstMatchGpsd) {
  int positions = 0, speeds = 0, statuses = 0, hdops = 0, gsts = 0;
  for (const auto& name : kLogs) {
    const std::string path = log_path(name);
    REQUIRE_DATA(path);
    SCOPED_TRACE(name);
    const std::vector<ChkEntry> chk = read_chk(path + ".chk");
    std::optional<Position> last_pos;
    std::optional<RmcData> last_rmc;
    std::optional<GgaData> last_gga;
    for (const ChkEntry& e : chk) {
      const NmeaSentence s = one(e.sentence);
      if (auto p = position_of(s)) last_pos = p;
      if (auto r = decode_rmc(s)) last_rmc = r;
      const std::optional<GgaData> gga = decode_gga(s);
      if (gga) last_gga = gga;
      for (const nlohmann::json& j : e.reports) {
        SCOPED_TRACE(e.sentence);
        const std::string cls = j.value("class", "");
        if (cls == "TPV" && j.contains("lat") && j.contains("lon") && j.value("mode", 0) >= 2) {
          ASSERT_TRUE(last_pos.has_value());
          EXPECT_NEAR(last_pos->lat, j["lat"].get<double>(), 1e-8);  // gpsd prints 9 decimals
          EXPECT_NEAR(last_pos->lon, j["lon"].get<double>(), 1e-8);
          ++positions;
        }
        if (cls == "TPV" && j.contains("speed") && s.type == "RMC") {
          ASSERT_TRUE(last_rmc && last_rmc->has_velocity);
          EXPECT_NEAR(last_rmc->speed_mps, j["speed"].get<double>(), 1e-3);
          if (j.contains("track")) {
            EXPECT_NEAR(last_rmc->course_deg, j["track"].get<double>(), 1e-4);
          }
          ++speeds;
        }
        if (cls == "TPV" && j.contains("status") && last_gga && last_gga->has_position) {
          // gpsd's status: 2 DGPS, 3 RTK fixed, 4 RTK float.
          const int q = last_gga->quality;
          const int want = q == 2 ? 2 : q == 4 ? 3 : q == 5 ? 4 : -1;
          EXPECT_EQ(j["status"].get<int>(), want) << "quality " << q;
          ++statuses;
        }
        if (cls == "SKY" && j.contains("hdop") && gga) {
          EXPECT_NEAR(gga->hdop, j["hdop"].get<double>(), 1e-6);
          ++hdops;
        }
        if (cls == "GST" && j.contains("lat") && s.type == "GST") {
          const std::optional<GstData> g = decode_gst(s);
          ASSERT_TRUE(g.has_value());
          EXPECT_NEAR(g->sigma_lat_m, j["lat"].get<double>(), 1e-3);
          EXPECT_NEAR(g->sigma_lon_m, j["lon"].get<double>(), 1e-3);
          ++gsts;
        }
      }
    }
  }
  std::printf("compared with gpsd: %d positions, %d speeds, %d statuses, %d hdops, %d GSTs\n",
              positions, speeds, statuses, hdops, gsts);
  // Every report of the ten logs that carries one of these (counted when written).
  EXPECT_EQ(positions, 682);
  EXPECT_EQ(speeds, 247);
  EXPECT_EQ(statuses, 282);
  EXPECT_EQ(hdops, 355);
  EXPECT_EQ(gsts, 96);
}

TEST(NmeaDecode, MalformedSentencesWithGoodChecksumsDecodeToNothing) {
  std::string why;
  EXPECT_FALSE(decode_gga(one(with_checksum("GPGGA,030130")), &why));
  EXPECT_NE(why.find("fewer than 9 fields"), std::string::npos) << why;
  EXPECT_FALSE(decode_rmc(one(with_checksum("GPRMC,x,A,4807.038,N,01131.000,E,1,2,3")), &why));
  EXPECT_NE(why.find("no time"), std::string::npos) << why;
  EXPECT_FALSE(
      decode_gga(one(with_checksum("GPGGA,123519,48x7.038,N,01131.000,E,1,08,0.9,545.4")), &why));
  EXPECT_NE(why.find("latitude"), std::string::npos) << why;
  EXPECT_FALSE(decode_gst(one(with_checksum("GPGGA,123519,,,,,0,00,,,M,,M,,")), &why));
  EXPECT_NE(why.find("expected a GST sentence"), std::string::npos) << why;
}

TEST(NmeaDecode, OddNumbersAndThePolesAreRefusedNotThrown) {
  std::string why;
  // Exponent, '+', negative minutes, a pole: refused with a reason.
  EXPECT_FALSE(
      decode_gga(one(with_checksum("GPGGA,123519,48e1.038,N,01131.000,E,1,08,0.9,545.4")), &why));
  EXPECT_FALSE(
      decode_gga(one(with_checksum("GPGGA,123519,+4807.038,N,01131.000,E,1,08,0.9,545.4")), &why));
  EXPECT_FALSE(
      decode_gga(one(with_checksum("GPGGA,123519,48-7.038,N,01131.000,E,1,08,0.9,545.4")), &why));
  EXPECT_FALSE(
      decode_gga(one(with_checksum("GPGGA,123519,9000.000,N,01131.000,E,1,08,0.9,545.4")), &why));
  EXPECT_NE(why.find("latitude"), std::string::npos) << why;
  // A satellite count beyond any receiver's: 0, not an overflowing cast.
  const auto g =
      decode_gga(one(with_checksum("GPGGA,123519,4807.038,N,01131.000,E,1,1e20,0.9,545.4")));
  ASSERT_TRUE(g.has_value());
  EXPECT_EQ(g->satellites, 0);
  // A pole fix through the assembler: dropped, nothing thrown.
  NmeaGnss asm_;
  std::vector<GnssFix> fixes;
  EXPECT_NO_THROW({
    asm_.add(one(with_checksum("GPGGA,123519,9000.000,N,01131.000,E,1,08,0.9,545.4")), &fixes);
    asm_.flush(&fixes);
  });
  EXPECT_TRUE(fixes.empty());
}

TEST(NmeaDecode, ASpeedWithoutACourseGivesNoVelocity) {
  const auto r =
      decode_rmc(one(with_checksum("GPRMC,123519,A,4807.038,N,01131.000,E,5.0,,230394,,")));
  ASSERT_TRUE(r.has_value());
  EXPECT_TRUE(r->has_velocity);
  EXPECT_FALSE(r->has_course);
  NmeaGnss g;
  std::vector<GnssFix> fixes;
  g.add(one(with_checksum("GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,")),
        &fixes);
  g.add(one(with_checksum("GPRMC,123519,A,4807.038,N,01131.000,E,5.0,,230394,,")), &fixes);
  g.flush(&fixes);
  ASSERT_EQ(fixes.size(), 1u);
  EXPECT_FALSE(fixes[0].has_velocity);  // 2.6 m/s but no course: not heading north
}

TEST(NmeaFraming, AnEndlessLineIsDroppedWithBoundedMemory) {
  NmeaReader r;
  std::vector<NmeaSentence> out;
  r.push(std::string(100000, 'A'), &out);
  r.push("\r\n" + with_checksum("GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4") + "\r\n",
         &out);
  ASSERT_EQ(out.size(), 1u);  // the next sentence is framed as usual
  EXPECT_EQ(r.counts().malformed, 1u);
  EXPECT_NE(r.counts().last_reject.find("longer than"), std::string::npos);
}

TEST(NmeaDecode, HemispheresAndHighPrecisionMinutes) {
  const auto g = decode_gga(one(with_checksum(
      "GNGGA,132819.60,4134.49795459,S,09345.03431408,W,4,10,0.9,278.161,M,-31.442,M,6.6,0133")));
  ASSERT_TRUE(g.has_value());
  EXPECT_NEAR(g->lat_deg, -(41.0 + 34.49795459 / 60.0), 1e-12);
  EXPECT_NEAR(g->lon_deg, -(93.0 + 45.03431408 / 60.0), 1e-12);
  EXPECT_EQ(g->quality, 4);
  EXPECT_NEAR(g->utc_s, 13 * 3600 + 28 * 60 + 19.6, 1e-9);
  EXPECT_DOUBLE_EQ(g->hdop, 0.9);
}

// --- Local plane and fix assembly -----------------------------------------------------------

TEST(LocalTangentPlane, OneDegreeAt45DegreesIsTheWgs84Arc) {
  const LocalTangentPlane p(45.0, 10.0);
  const Vec2 north = p.to_enu(46.0, 10.0), east = p.to_enu(45.0, 11.0);
  // WGS-84 at 45 deg: meridional radius 6367381.8 m, prime vertical 6388838.3 m.
  EXPECT_NEAR(north.y(), 6367381.8 * M_PI / 180.0, 0.5);
  EXPECT_NEAR(east.x(), 6388838.3 * std::cos(M_PI / 4) * M_PI / 180.0, 0.5);
  EXPECT_NEAR(north.x(), 0.0, 1e-9);
  EXPECT_NEAR(p.to_enu(45.0, -170.0 + 360.0 - 180.0).x(), p.to_enu(45.0, 10.0).x(), 1e-9);
  EXPECT_THROW(LocalTangentPlane(90.0, 0.0), std::invalid_argument);
}

TEST(NmeaGnss, OptionsNeedBothDatumCoordinates) {
  NmeaGnssOptions o;
  o.datum_lat_deg = 45.0;
  EXPECT_THROW(o.validate(), std::invalid_argument);
  o.datum_lon_deg = 10.0;
  EXPECT_NO_THROW(o.validate());
  o.course_min_speed_mps = -1.0;
  EXPECT_THROW(NmeaGnss{o}, std::invalid_argument);
}

TEST(NmeaGnss, RtkLogGivesOneFixPerEpochWithItsKindSigmaAndVelocity) {
  const std::string path = log_path("nmea-rtk");
  REQUIRE_DATA(path);
  const std::vector<GnssFix> fixes = read_nmea_log(path);
  int dgps = 0, rtk = 0;
  for (const GnssFix& f : fixes) {
    dgps += f.kind == FixKind::kDgps;
    rtk += f.kind == FixKind::kRtkFixed;
  }
  EXPECT_EQ(dgps, 104);  // README: GGA quality 2 x104 and 4 x18
  EXPECT_EQ(rtk, 18);
  ASSERT_EQ(fixes.size(), 122u);
  EXPECT_EQ(fixes[0].t, 0.0);
  EXPECT_NEAR(fixes[0].x, 0.0, 1e-9);
  EXPECT_NEAR(fixes[0].y, 0.0, 1e-9);
  for (size_t i = 1; i < fixes.size(); ++i) {
    EXPECT_GT(fixes[i].t, fixes[i - 1].t);
    EXPECT_LT(std::hypot(fixes[i].x - fixes[i - 1].x, fixes[i].y - fixes[i - 1].y), 5.0);
  }
  EXPECT_DOUBLE_EQ(fixes[0].hdop, 0.9);
  EXPECT_EQ(fixes[0].sigma_m, 0.0);     // no GST in this log: the estimator's per-kind sigma
  EXPECT_FALSE(fixes[0].has_velocity);  // 0.148 kn is below the course threshold
}

TEST(NmeaGnss, GstGivesTheFixItsSigma) {
  const std::string path = log_path("skytraq-dgps");
  REQUIRE_DATA(path);
  const std::vector<GnssFix> fixes = read_nmea_log(path);
  ASSERT_EQ(fixes.size(), 96u);  // README: 96 epochs at 1 Hz
  for (const GnssFix& f : fixes) {
    EXPECT_EQ(f.kind, FixKind::kDgps);
    EXPECT_GT(f.sigma_m, 0.0);
  }
  EXPECT_NEAR(fixes.back().t - fixes.front().t, 95.0, 1e-6);
}

TEST(NmeaGnss, TimeRunningBackwardDropsTheFixWithAReason) {
  const std::string path = log_path("humminbird-M37");
  REQUIRE_DATA(path);
  NmeaGnss g;
  std::vector<GnssFix> fixes;
  for (const auto& s : nmea_sentences(slurp(path))) g.add(s, &fixes);
  g.flush(&fixes);
  EXPECT_GE(g.dropped_epochs(), 1u);
  EXPECT_NE(g.last_reason().find("backward"), std::string::npos) << g.last_reason();
  ASSERT_FALSE(fixes.empty());
  for (size_t i = 1; i < fixes.size(); ++i) EXPECT_GT(fixes[i].t, fixes[i - 1].t);
  // A powerboat at 5.1-5.3 kn: 2.6-2.7 m/s, heading given.
  int moving = 0;
  for (const GnssFix& f : fixes) {
    if (!f.has_velocity) continue;
    ++moving;
    EXPECT_NEAR(f.speed_mps, 2.675, 0.06);
  }
  EXPECT_GT(moving, 0);
}

// A walker (README: 5 m west, 10 m south, then back): once HDOP has settled (<= 1.3), speeds
// are a walking pace and the track runs south, then north again.
TEST(NmeaGnss, WalkerLogGivesWalkingSpeedsAndTheReversal) {
  const std::string path = log_path("haicom-305N");
  REQUIRE_DATA(path);
  const std::vector<GnssFix> fixes = read_nmea_log(path);
  double y_start = NAN, y_min = INFINITY, y_end = NAN;
  int walking = 0;
  for (const GnssFix& f : fixes) {
    if (f.hdop > 1.3) continue;
    if (std::isnan(y_start)) y_start = f.y;
    y_min = std::min(y_min, f.y);
    y_end = f.y;
    if (f.has_velocity) {
      EXPECT_GE(f.speed_mps, 0.5);
      EXPECT_LE(f.speed_mps, 2.0);
      ++walking;
    }
  }
  EXPECT_GT(walking, 20);
  EXPECT_GT(y_start - y_min, 8.0);
  EXPECT_GT(y_end - y_min, 8.0);
}

TEST(NmeaGnss, GarbledLogGivesOnlyUsableFixes) {
  for (const char* name : {"gp-320fw-2019-04-07-coldboot", "iTrek", "triton400", "bt451"}) {
    const std::string path = log_path(name);
    REQUIRE_DATA(path);
    SCOPED_TRACE(name);
    const std::vector<GnssFix> fixes = read_nmea_log(path);
    for (const GnssFix& f : fixes) {
      EXPECT_NE(f.kind, FixKind::kNone);
      EXPECT_TRUE(std::isfinite(f.x) && std::isfinite(f.y) && std::isfinite(f.t));
      EXPECT_LT(std::hypot(f.x, f.y), 50e3);  // no fix from a garbage coordinate
    }
  }
}

TEST(NmeaGnss, LearnsTheCycleEndAndRelearnsItWhenWrong) {
  auto gga = [](int k) {
    char b[96];
    std::snprintf(b, sizeof b, "GPGGA,1200%02d.00,4500.000,N,01000.000,E,1,08,0.9,1.0,M,0,M,,", k);
    return one(with_checksum(b));
  };
  auto rmc = [](int k) {
    char b[96];
    std::snprintf(b, sizeof b, "GPRMC,1200%02d.00,A,4500.000,N,01000.000,E,0.0,0.0,171226,,,A", k);
    return one(with_checksum(b));
  };
  auto gst = [](int k) {
    char b[64];
    std::snprintf(b, sizeof b, "GPGST,1200%02d.00,1.0,1.0,1.0,0.0,0.8,0.6,1.5", k);
    return one(with_checksum(b));
  };
  NmeaGnss g;
  std::vector<GnssFix> fixes;
  for (int k = 0; k < 3; ++k) {
    g.add(gga(k), &fixes);
    g.add(rmc(k), &fixes);
  }
  EXPECT_EQ(g.cycle_end(), "RMC");
  EXPECT_EQ(fixes.size(), 3u);  // epoch 2 emitted on its RMC, not on epoch 3's first sentence
  // The receiver adds a GST after the RMC: the epoch was emitted too early; learn again.
  g.add(gga(3), &fixes);
  g.add(rmc(3), &fixes);
  g.add(gst(3), &fixes);
  EXPECT_EQ(g.cycle_end(), "");
  for (int k = 4; k < 7; ++k) {
    g.add(gga(k), &fixes);
    g.add(rmc(k), &fixes);
    g.add(gst(k), &fixes);
  }
  EXPECT_EQ(g.cycle_end(), "GST");
  ASSERT_EQ(fixes.size(), 7u);
  EXPECT_EQ(fixes[3].sigma_m, 0.0);  // epoch 3 went out before its GST
  EXPECT_NEAR(fixes[6].sigma_m, std::sqrt(0.5 * (0.64 + 0.36)), 1e-12);
  for (size_t i = 0; i < fixes.size(); ++i) EXPECT_NEAR(fixes[i].t, static_cast<double>(i), 1e-9);
}

TEST(NmeaGnss, MissingLogNamesTheFile) {
  try {
    read_nmea_log("/nonexistent/x.log");
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/x.log"), std::string::npos);
  }
}

}  // namespace
}  // namespace vcm::drivers
