#include "vcm/drivers/nmea.hpp"

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "vcm/core/units.hpp"

namespace vcm::drivers {
namespace {

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  return -1;
}

std::vector<std::string> split_fields(std::string_view body) {
  std::vector<std::string> out;
  size_t start = 0;
  for (;;) {
    const size_t comma = body.find(',', start);
    out.emplace_back(
        body.substr(start, comma == std::string_view::npos ? body.npos : comma - start));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return out;
}

// A whole field as a plain decimal number ([-]digits[.digits]); nullopt otherwise (strtod
// alone would take blanks, '+', exponents and hex).
std::optional<double> number(const std::string& f) {
  if (f.empty()) return std::nullopt;
  for (size_t i = 0; i < f.size(); ++i) {
    const char c = f[i];
    if (!((c >= '0' && c <= '9') || c == '.' || (c == '-' && i == 0))) return std::nullopt;
  }
  char* end = nullptr;
  const double v = std::strtod(f.c_str(), &end);
  if (end != f.c_str() + f.size() || !std::isfinite(v)) return std::nullopt;
  return v;
}

// "hhmmss.ss" -> seconds since midnight.
std::optional<double> utc_seconds(const std::string& f) {
  if (f.size() < 6) return std::nullopt;
  for (int i = 0; i < 6; ++i) {
    if (f[i] < '0' || f[i] > '9') return std::nullopt;
  }
  const int h = (f[0] - '0') * 10 + (f[1] - '0');
  const int m = (f[2] - '0') * 10 + (f[3] - '0');
  double s = (f[4] - '0') * 10 + (f[5] - '0');
  if (f.size() > 6) {
    const std::optional<double> frac = number("0" + f.substr(6));
    if (!frac || f[6] != '.') return std::nullopt;
    s += *frac;
  }
  if (h > 23 || m > 59 || s >= 61.0) return std::nullopt;
  return h * 3600.0 + m * 60.0 + s;
}

// "ddmm.mmmm" (deg_digits = 2) or "dddmm.mmmm" (3) with its hemisphere letter -> degrees.
std::optional<double> angle(const std::string& f, const std::string& hemi, int deg_digits,
                            char positive, char negative) {
  const size_t dot = f.find('.');
  const size_t int_len = dot == std::string::npos ? f.size() : dot;
  if (int_len < 3 || int_len > static_cast<size_t>(deg_digits) + 2) return std::nullopt;
  const std::optional<double> deg = number(f.substr(0, int_len - 2));
  const std::optional<double> min = number(f.substr(int_len - 2));
  if (!deg || !min || *min < 0.0 || *min >= 60.0 || *deg < 0.0) return std::nullopt;
  const double v = *deg + *min / 60.0;
  if (hemi.size() != 1) return std::nullopt;
  if (hemi[0] == positive) return v;
  if (hemi[0] == negative) return -v;
  return std::nullopt;
}

template <class T>
std::optional<T> fail(std::string* why, const NmeaSentence& s, const std::string& what) {
  if (why) *why = s.type + ": " + what + " in '" + s.text + "'";
  return std::nullopt;
}

// Latitude and longitude from fields i..i+3; both empty: no position (not an error).
bool position(const NmeaSentence& s, size_t i, bool* has, double* lat, double* lon,
              std::string* why) {
  const auto& f = s.fields;
  *has = false;
  if (f[i].empty() && f[i + 2].empty()) return true;
  const std::optional<double> la = angle(f[i], f[i + 1], 2, 'N', 'S');
  const std::optional<double> lo = angle(f[i + 2], f[i + 3], 3, 'E', 'W');
  // The poles are refused too: no local tangent plane is defined there.
  if (!la || !lo || std::abs(*la) >= 90.0 || std::abs(*lo) > 180.0) {
    fail<int>(why, s, "bad latitude or longitude");
    return false;
  }
  *has = true;
  *lat = *la;
  *lon = *lo;
  return true;
}

// The checks every decoder makes: the type, at least min_fields fields, a time in field
// time_field. Returns the time, or nullopt with *why set.
std::optional<double> header(const NmeaSentence& s, const char* type, size_t min_fields,
                             size_t time_field, std::string* why) {
  if (s.type != type) return fail<double>(why, s, std::string("expected a ") + type + " sentence");
  if (s.fields.size() < min_fields) {
    return fail<double>(why, s, "fewer than " + std::to_string(min_fields) + " fields");
  }
  const std::optional<double> t = utc_seconds(s.fields[time_field]);
  if (!t) return fail<double>(why, s, "no time");
  return t;
}

}  // namespace

unsigned nmea_checksum(std::string_view body) {
  unsigned c = 0;
  for (const char ch : body) c ^= static_cast<unsigned char>(ch);
  return c;
}

void NmeaReader::push(std::string_view bytes, std::vector<NmeaSentence>* out) {
  for (const char c : bytes) {
    if (c == '\n' && last_was_cr_) {
      last_was_cr_ = false;
      continue;
    }
    last_was_cr_ = c == '\r';
    if (c == '\r' || c == '\n') {
      if (overlong_) {
        ++counts_.lines;
        ++counts_.malformed;
        counts_.last_reject = "line longer than " + std::to_string(kMaxLine) + " characters";
      } else {
        line(partial_, out);
      }
      partial_.clear();
      overlong_ = false;
    } else if (partial_.size() < kMaxLine) {
      partial_.push_back(c);
    } else {
      overlong_ = true;  // a stream without line ends: drop the line, bounded memory
    }
  }
}

void NmeaReader::finish(std::vector<NmeaSentence>* out) {
  if (!partial_.empty() && !overlong_) line(partial_, out);
  partial_.clear();
  overlong_ = false;
  last_was_cr_ = false;
}

void NmeaReader::line(std::string_view text, std::vector<NmeaSentence>* out) {
  ++counts_.lines;
  if (text.empty() || text[0] == '#') return;
  const size_t last = text.rfind('$');
  if (last == std::string_view::npos) return;  // noise without a sentence start
  for (size_t i = text.find('$'); i < last; i = text.find('$', i + 1)) {
    ++counts_.cut_off;
    counts_.last_reject = "cut off by another '$': " + std::string(text.substr(i, last - i));
  }
  std::string_view s = text.substr(last);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  auto reject = [&](size_t* counter, const std::string& why) {
    ++*counter;
    counts_.last_reject = why + ": " + std::string(s);
  };
  if (s.size() < 4 || s[s.size() - 3] != '*' || hex_value(s[s.size() - 2]) < 0 ||
      hex_value(s[s.size() - 1]) < 0) {
    reject(&counts_.no_checksum, "no checksum");
    return;
  }
  const std::string_view body = s.substr(1, s.size() - 4);
  const unsigned given = hex_value(s[s.size() - 2]) * 16 + hex_value(s[s.size() - 1]);
  if (body.find('*') != std::string_view::npos || body.empty() || body[0] == ',') {
    reject(&counts_.malformed, "malformed");
    return;
  }
  if (nmea_checksum(body) != given) {
    reject(&counts_.bad_checksum, "bad checksum");
    return;
  }
  NmeaSentence n;
  n.text = std::string(s);
  std::vector<std::string> parts = split_fields(body);
  const std::string& address = parts.front();
  if (address[0] == 'P') {
    n.talker = "P";
    n.type = address.substr(1);
  } else {
    n.talker = address.substr(0, std::min<size_t>(2, address.size()));
    n.type = address.size() > 2 ? address.substr(2) : "";
  }
  n.fields.assign(parts.begin() + 1, parts.end());
  ++counts_.sentences;
  out->push_back(std::move(n));
}

std::vector<NmeaSentence> nmea_sentences(std::string_view text, NmeaCounts* counts) {
  NmeaReader r;
  std::vector<NmeaSentence> out;
  r.push(text, &out);
  r.finish(&out);
  if (counts) *counts = r.counts();
  return out;
}

std::optional<GgaData> decode_gga(const NmeaSentence& s, std::string* why) {
  const std::optional<double> t = header(s, "GGA", 9, 0, why);
  if (!t) return std::nullopt;
  const auto& f = s.fields;
  GgaData g;
  g.utc_s = *t;
  if (!position(s, 1, &g.has_position, &g.lat_deg, &g.lon_deg, why)) return std::nullopt;
  const std::optional<double> q = number(f[5]);
  g.quality = q && *q >= 0.0 && *q <= 9.0 ? static_cast<int>(*q) : 0;
  const std::optional<double> sats = number(f[6]);
  g.satellites = sats && *sats >= 0.0 && *sats <= 999.0 ? static_cast<int>(*sats) : 0;
  g.hdop = number(f[7]).value_or(0.0);
  g.altitude_m = number(f[8]).value_or(0.0);
  return g;
}

std::optional<RmcData> decode_rmc(const NmeaSentence& s, std::string* why) {
  const std::optional<double> t = header(s, "RMC", 9, 0, why);
  if (!t) return std::nullopt;
  const auto& f = s.fields;
  RmcData r;
  r.utc_s = *t;
  r.valid = f[1] == "A";
  if (!position(s, 2, &r.has_position, &r.lat_deg, &r.lon_deg, why)) return std::nullopt;
  const std::optional<double> kn = number(f[6]);
  if (kn && *kn >= 0.0) {
    r.has_velocity = true;
    r.speed_mps = *kn * 1852.0 / 3600.0;
    const std::optional<double> course = number(f[7]);
    r.has_course = course && *course >= 0.0 && *course <= 360.0;
    r.course_deg = r.has_course ? *course : 0.0;
  }
  if (f.size() > 11 && f[11].size() == 1) r.mode = f[11][0];
  return r;
}

std::optional<GllData> decode_gll(const NmeaSentence& s, std::string* why) {
  const std::optional<double> t = header(s, "GLL", 5, 4, why);
  if (!t) return std::nullopt;
  const auto& f = s.fields;
  GllData g;
  g.utc_s = *t;
  bool has = false;
  if (!position(s, 0, &has, &g.lat_deg, &g.lon_deg, why)) return std::nullopt;
  g.valid = has && (f.size() < 6 || f[5] == "A");
  return g;
}

std::optional<GstData> decode_gst(const NmeaSentence& s, std::string* why) {
  const std::optional<double> t = header(s, "GST", 8, 0, why);
  if (!t) return std::nullopt;
  const auto& f = s.fields;
  GstData g;
  g.utc_s = *t;
  const std::optional<double> la = number(f[5]), lo = number(f[6]);
  if (!la || !lo || *la < 0.0 || *lo < 0.0) {
    return fail<GstData>(why, s, "no latitude or longitude error");
  }
  g.sigma_lat_m = *la;
  g.sigma_lon_m = *lo;
  g.sigma_alt_m = number(f[7]).value_or(0.0);
  return g;
}

LocalTangentPlane::LocalTangentPlane(double lat0_deg, double lon0_deg)
    : lat0_(lat0_deg), lon0_(lon0_deg) {
  if (!std::isfinite(lat0_deg) || !std::isfinite(lon0_deg) || std::abs(lat0_deg) >= 90.0) {
    throw std::invalid_argument(
        "LocalTangentPlane: datum latitude must be in (-90, 90) and the "
        "longitude finite");
  }
  constexpr double a = 6378137.0;          // WGS-84 semi-major axis [m]
  constexpr double e2 = 6.69437999014e-3;  // first eccentricity squared
  const double sl = std::sin(deg_to_rad(lat0_deg));
  const double w = std::sqrt(1.0 - e2 * sl * sl);
  m_per_rad_north_ = a * (1.0 - e2) / (w * w * w);           // meridional radius M
  m_per_rad_east_ = a / w * std::cos(deg_to_rad(lat0_deg));  // N cos(lat)
}

Vec2 LocalTangentPlane::to_enu(double lat_deg, double lon_deg) const {
  double dlon = lon_deg - lon0_;
  if (dlon > 180.0) dlon -= 360.0;
  if (dlon < -180.0) dlon += 360.0;
  return Vec2(deg_to_rad(dlon) * m_per_rad_east_, deg_to_rad(lat_deg - lat0_) * m_per_rad_north_);
}

void LocalTangentPlane::to_geodetic(const Vec2& enu, double* lat_deg, double* lon_deg) const {
  *lat_deg = lat0_ + rad_to_deg(enu.y() / m_per_rad_north_);
  double lon = lon0_ + rad_to_deg(enu.x() / m_per_rad_east_);
  if (lon >= 180.0) lon -= 360.0;
  if (lon < -180.0) lon += 360.0;
  *lon_deg = lon;
}

void NmeaGnssOptions::validate() const {
  if (datum_lat_deg.has_value() != datum_lon_deg.has_value()) {
    throw std::invalid_argument(
        "NmeaGnssOptions.datum_lat_deg and datum_lon_deg: give both or "
        "neither");
  }
  if (datum_lat_deg) LocalTangentPlane(*datum_lat_deg, *datum_lon_deg);
  if (!(std::isfinite(course_min_speed_mps) && course_min_speed_mps >= 0.0)) {
    throw std::invalid_argument("NmeaGnssOptions.course_min_speed_mps must be finite and >= 0");
  }
  if (!std::isfinite(time_offset_s)) {
    throw std::invalid_argument("NmeaGnssOptions.time_offset_s must be finite");
  }
}

NmeaGnss::NmeaGnss(NmeaGnssOptions options) : opt_((options.validate(), std::move(options))) {
  if (opt_.datum_lat_deg) plane_.emplace(*opt_.datum_lat_deg, *opt_.datum_lon_deg);
}

void NmeaGnss::add(const NmeaSentence& s, std::vector<GnssFix>* out) {
  std::string why;
  std::optional<double> utc;
  Epoch part;
  if (s.type == "GGA") {
    if ((part.gga = decode_gga(s, &why))) utc = part.gga->utc_s;
  } else if (s.type == "RMC") {
    if ((part.rmc = decode_rmc(s, &why))) utc = part.rmc->utc_s;
  } else if (s.type == "GLL") {
    if ((part.gll = decode_gll(s, &why))) utc = part.gll->utc_s;
  } else if (s.type == "GST") {
    if ((part.gst = decode_gst(s, &why))) utc = part.gst->utc_s;
  } else {
    return;  // satellites, proprietary, ...: framed, not used
  }
  if (!utc) {
    ++undecodable_;
    reason_ = why;
    return;
  }
  if (emitted_utc_ >= 0.0 && std::abs(*utc - emitted_utc_) < 1e-6) {
    // More of an epoch already emitted: the learnt cycle end was wrong; learn it again.
    ender_.clear();
    ender_votes_ = 0;
    return;
  }
  if (epoch_.utc_s < 0.0 || std::abs(*utc - epoch_.utc_s) >= 1e-6) {
    // A new epoch: the previous one's last sentence type votes for the cycle's end.
    if (epoch_.utc_s >= 0.0) {
      ender_votes_ = last_type_ == candidate_ ? ender_votes_ + 1 : 1;
      candidate_ = last_type_;
      if (ender_votes_ >= 2) ender_ = candidate_;
    }
    flush(out);
    epoch_.utc_s = *utc;
  }
  if (part.gga) epoch_.gga = part.gga;
  if (part.rmc) epoch_.rmc = part.rmc;
  if (part.gll) epoch_.gll = part.gll;
  if (part.gst) epoch_.gst = part.gst;
  last_type_ = s.type;
  if (!ender_.empty() && s.type == ender_) {
    emitted_utc_ = epoch_.utc_s;
    flush(out);
  }
}

void NmeaGnss::flush(std::vector<GnssFix>* out) {
  const Epoch e = epoch_;
  epoch_ = Epoch{};
  if (e.utc_s < 0.0) return;
  bool has = false;
  double lat = 0.0, lon = 0.0;
  FixKind kind = FixKind::kNone;
  if (e.gga && e.gga->has_position) {
    has = true;
    lat = e.gga->lat_deg;
    lon = e.gga->lon_deg;
    switch (e.gga->quality) {
      case 1:
      case 3:
        kind = FixKind::kGps;
        break;
      case 2:
        kind = FixKind::kDgps;
        break;
      case 4:
        kind = FixKind::kRtkFixed;
        break;
      case 5:
        kind = FixKind::kRtkFloat;
        break;
      default:
        kind = FixKind::kNone;  // 0 none, 6 dead reckoning, 7 manual, 8 simulator
    }
  } else if (!e.gga && e.rmc && e.rmc->valid && e.rmc->has_position) {
    has = true;
    lat = e.rmc->lat_deg;
    lon = e.rmc->lon_deg;
    switch (e.rmc->mode) {
      case 0:  // NMEA 2.2 and older: no mode field
      case 'A':
        kind = FixKind::kGps;
        break;
      case 'D':
        kind = FixKind::kDgps;
        break;
      case 'R':
        kind = FixKind::kRtkFixed;
        break;
      case 'F':
        kind = FixKind::kRtkFloat;
        break;
      default:
        kind = FixKind::kNone;  // 'E' estimated, 'N' not valid, 'M' manual, 'S' simulator
    }
  } else if (!e.gga && !e.rmc && e.gll && e.gll->valid) {
    has = true;
    lat = e.gll->lat_deg;
    lon = e.gll->lon_deg;
    kind = FixKind::kGps;
  }
  if (!has || kind == FixKind::kNone) return;

  // Time: relative to the first fix, across midnight, strictly increasing.
  if (!have_time_) {
    have_time_ = true;
    first_utc_ = last_utc_ = e.utc_s;
  } else {
    double day = day_offset_;
    if (e.utc_s + day < last_utc_ - 43200.0) day += 86400.0;  // midnight crossed
    const double t = e.utc_s + day;
    if (!(t > last_utc_)) {
      ++dropped_;
      std::ostringstream os;
      os << "epoch at UTC " << e.utc_s << " s is not after the previous one (" << last_utc_ - day
         << " s): the receiver's time went backward; fix dropped";
      reason_ = os.str();
      return;
    }
    day_offset_ = day;
    last_utc_ = t;
  }
  if (!plane_) plane_.emplace(lat, lon);
  GnssFix f;
  f.t = last_utc_ - first_utc_ + opt_.time_offset_s;
  f.kind = kind;
  const Vec2 p = plane_->to_enu(lat, lon);
  f.x = p.x();
  f.y = p.y();
  f.hdop = e.gga && e.gga->hdop > 0.0 ? e.gga->hdop : 1.0;
  if (e.gst) {
    f.sigma_m = std::sqrt(
        0.5 * (e.gst->sigma_lat_m * e.gst->sigma_lat_m + e.gst->sigma_lon_m * e.gst->sigma_lon_m));
  }
  if (e.rmc && e.rmc->valid && e.rmc->has_velocity && e.rmc->has_course &&
      e.rmc->speed_mps > opt_.course_min_speed_mps) {
    f.has_velocity = true;
    f.speed_mps = e.rmc->speed_mps;
    f.course = wrap_angle(kPi / 2.0 - deg_to_rad(e.rmc->course_deg));
  }
  out->push_back(f);
}

std::vector<GnssFix> read_nmea_log(const std::string& path, const NmeaGnssOptions& options,
                                   NmeaCounts* counts) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot read the NMEA log");
  std::stringstream ss;
  ss << in.rdbuf();
  NmeaCounts c;
  const std::vector<NmeaSentence> sentences = nmea_sentences(ss.str(), &c);
  if (counts) *counts = c;
  NmeaGnss g(options);
  std::vector<GnssFix> fixes;
  for (const auto& s : sentences) g.add(s, &fixes);
  g.flush(&fixes);
  return fixes;
}

}  // namespace vcm::drivers
