#include "vcm/drivers/gpsd_json.hpp"

#include <cmath>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "vcm/core/types.hpp"
#include "vcm/core/units.hpp"

namespace vcm::drivers {
namespace {

using nlohmann::json;

// A number member: nullopt when absent or null; false (and *why set) when of another type.
bool number(const json& o, const char* key, std::optional<double>* out, std::string* why) {
  const auto it = o.find(key);
  if (it == o.end() || it->is_null()) return true;
  if (!it->is_number()) {
    *why = std::string(key) + " is not a number";
    return false;
  }
  const double v = it->get<double>();
  if (!std::isfinite(v)) {
    *why = std::string(key) + " is not finite";
    return false;
  }
  *out = v;
  return true;
}

bool integer(const json& o, const char* key, int* out, std::string* why) {
  const auto it = o.find(key);
  if (it == o.end() || it->is_null()) return true;
  if (!it->is_number_integer() || it->get<int64_t>() < -1000000 || it->get<int64_t>() > 1000000) {
    *why = std::string(key) + " is not an integer";
    return false;
  }
  *out = static_cast<int>(it->get<int64_t>());
  return true;
}

bool text(const json& o, const char* key, std::string* out, std::string* why) {
  const auto it = o.find(key);
  if (it == o.end() || it->is_null()) return true;
  if (!it->is_string()) {
    *why = std::string(key) + " is not a string";
    return false;
  }
  *out = it->get<std::string>();
  return true;
}

bool time_member(const json& o, std::optional<double>* out, std::string* why) {
  const auto it = o.find("time");
  if (it == o.end() || it->is_null()) return true;
  std::string t;
  if (!text(o, "time", &t, why)) return false;
  *out = parse_gpsd_time(t);
  if (!*out) {
    *why = "time '" + t + "' is not YYYY-MM-DDTHH:MM:SS[.fff]Z";
    return false;
  }
  return true;
}

// Days since 1970-01-01 of a proleptic Gregorian date (H. Hinnant's days_from_civil).
int64_t days_from_civil(int64_t y, unsigned m, unsigned d) {
  y -= m <= 2;
  const int64_t era = (y >= 0 ? y : y - 399) / 400;
  const auto yoe = static_cast<unsigned>(y - era * 400);
  const unsigned doy = (153 * (m + (m > 2 ? -3 : 9)) + 2) / 5 + d - 1;
  const unsigned doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
  return era * 146097 + static_cast<int64_t>(doe) - 719468;
}

bool digits(std::string_view s, size_t at, size_t n, int* out) {
  if (at + n > s.size()) return false;
  int v = 0;
  for (size_t i = at; i < at + n; ++i) {
    if (s[i] < '0' || s[i] > '9') return false;
    v = v * 10 + (s[i] - '0');
  }
  *out = v;
  return true;
}

FixKind fix_kind(int status) {
  switch (status) {
    case 2:
      return FixKind::kDgps;
    case 3:
      return FixKind::kRtkFixed;
    case 4:
      return FixKind::kRtkFloat;
    case 5:  // dead reckoning only
    case 7:  // time only (surveyed-in position)
    case 8:  // simulated
      return FixKind::kNone;
    default:  // 0/1 plain GNSS, 6 GNSS + dead reckoning, 9 P(Y) code
      return FixKind::kGps;
  }
}

}  // namespace

std::optional<double> parse_gpsd_time(std::string_view s) {
  int y = 0, mo = 0, d = 0, h = 0, mi = 0, se = 0;
  if (s.size() < 20 || !digits(s, 0, 4, &y) || s[4] != '-' || !digits(s, 5, 2, &mo) ||
      s[7] != '-' || !digits(s, 8, 2, &d) || s[10] != 'T' || !digits(s, 11, 2, &h) ||
      s[13] != ':' || !digits(s, 14, 2, &mi) || s[16] != ':' || !digits(s, 17, 2, &se)) {
    return std::nullopt;
  }
  static constexpr int kDays[] = {31, 29, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
  if (mo < 1 || mo > 12 || d < 1 || d > kDays[mo - 1] || h > 23 || mi > 59 || se > 60) {
    return std::nullopt;
  }
  const bool leap = (y % 4 == 0 && y % 100 != 0) || y % 400 == 0;
  if (mo == 2 && d == 29 && !leap) return std::nullopt;
  size_t i = 19;
  double frac = 0.0;
  if (s[i] == '.') {
    ++i;
    double scale = 0.1;
    const size_t start = i;
    while (i < s.size() && s[i] >= '0' && s[i] <= '9' && i - start < 9) {
      frac += scale * (s[i] - '0');
      scale *= 0.1;
      ++i;
    }
    if (i == start) return std::nullopt;
  }
  if (i + 1 != s.size() || s[i] != 'Z') return std::nullopt;
  const int64_t days = days_from_civil(y, static_cast<unsigned>(mo), static_cast<unsigned>(d));
  return static_cast<double>(days * 86400 + h * 3600 + mi * 60 + se) + frac;
}

GpsdReport parse_gpsd_line(std::string_view line) {
  GpsdReport r;
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  json o = json::parse(line.begin(), line.end(), nullptr, /*allow_exceptions=*/false);
  if (o.is_discarded()) {
    r.error = "not JSON";
    return r;
  }
  if (!o.is_object()) {
    r.error = "not a JSON object";
    return r;
  }
  const auto cls = o.find("class");
  if (cls == o.end() || !cls->is_string()) {
    r.error = "no class";
    return r;
  }
  r.class_name = cls->get<std::string>();
  std::string why;
  bool ok = true;
  if (r.class_name == "TPV") {
    GpsdTpv& t = r.tpv;
    ok = text(o, "device", &t.device, &why) && integer(o, "mode", &t.mode, &why) &&
         integer(o, "status", &t.status, &why) && time_member(o, &t.time_s, &why) &&
         number(o, "lat", &t.lat_deg, &why) && number(o, "lon", &t.lon_deg, &why) &&
         number(o, "epx", &t.epx_m, &why) && number(o, "epy", &t.epy_m, &why) &&
         number(o, "eph", &t.eph_m, &why) && number(o, "track", &t.track_deg, &why) &&
         number(o, "speed", &t.speed_mps, &why);
    if (ok) {
      ok = number(o, "altHAE", &t.alt_m, &why);
      if (ok && !t.alt_m) ok = number(o, "alt", &t.alt_m, &why);
    }
    if (ok && t.lat_deg && !(std::abs(*t.lat_deg) < 90.0)) {
      ok = false;
      why = "lat outside (-90, 90)";
    }
    if (ok && t.lon_deg && !(std::abs(*t.lon_deg) <= 180.0)) {
      ok = false;
      why = "lon outside [-180, 180]";
    }
    r.kind = GpsdClass::kTpv;
  } else if (r.class_name == "SKY") {
    GpsdSky& s = r.sky;
    int used = -1;
    ok = text(o, "device", &s.device, &why) && number(o, "hdop", &s.hdop, &why) &&
         integer(o, "uSat", &used, &why);
    if (ok && used >= 0) s.satellites_used = used;
    const auto sats = o.find("satellites");
    if (ok && !s.satellites_used && sats != o.end() && sats->is_array()) {
      int n = 0;
      for (const json& sat : *sats) {
        if (sat.is_object()) {
          const auto u = sat.find("used");
          if (u != sat.end() && u->is_boolean() && u->get<bool>()) ++n;
        }
      }
      s.satellites_used = n;
    }
    r.kind = GpsdClass::kSky;
  } else if (r.class_name == "GST") {
    GpsdGst& g = r.gst;
    ok = text(o, "device", &g.device, &why) && time_member(o, &g.time_s, &why) &&
         number(o, "lat", &g.sigma_lat_m, &why) && number(o, "lon", &g.sigma_lon_m, &why);
    r.kind = GpsdClass::kGst;
  } else {
    r.kind = GpsdClass::kOther;
  }
  if (!ok) {
    r.kind = GpsdClass::kBad;
    r.error = r.class_name + ": " + why;
  }
  return r;
}

void GpsdLineBuffer::push(std::string_view bytes, std::vector<std::string>* out) {
  while (!bytes.empty()) {
    const size_t nl = bytes.find('\n');
    const std::string_view piece = bytes.substr(0, nl);
    if (!overlong_) {
      if (partial_.size() + piece.size() > max_) {
        overlong_ = true;
        partial_.clear();
      } else {
        partial_.append(piece);
      }
    }
    if (nl == std::string_view::npos) return;
    if (overlong_) {
      ++too_long_;
      overlong_ = false;
    } else {
      out->push_back(std::move(partial_));
      partial_.clear();
    }
    bytes.remove_prefix(nl + 1);
  }
}

void GpsdLineBuffer::clear() {
  partial_.clear();
  overlong_ = false;
}

void GpsdFixOptions::validate() const {
  if (datum_lat_deg.has_value() != datum_lon_deg.has_value()) {
    throw std::invalid_argument("GpsdFixOptions.datum_lat_deg and datum_lon_deg: give both");
  }
  if (datum_lat_deg && !(std::abs(*datum_lat_deg) < 90.0 && std::abs(*datum_lon_deg) <= 180.0)) {
    throw std::invalid_argument(
        "GpsdFixOptions.datum_lat_deg/lon_deg: outside (-90, 90)/[-180, 180]");
  }
  if (!(std::isfinite(course_min_speed_mps) && course_min_speed_mps >= 0.0)) {
    throw std::invalid_argument("GpsdFixOptions.course_min_speed_mps must be finite and >= 0");
  }
  if (!(std::isfinite(gst_max_age_s) && gst_max_age_s >= 0.0)) {
    throw std::invalid_argument("GpsdFixOptions.gst_max_age_s must be finite and >= 0");
  }
}

GpsdFixes::GpsdFixes(GpsdFixOptions options) : opt_((options.validate(), std::move(options))) {
  if (opt_.datum_lat_deg) plane_.emplace(*opt_.datum_lat_deg, *opt_.datum_lon_deg);
}

void GpsdFixes::reset_sky() {
  hdop_.reset();
  sats_.reset();
  gst_.reset();
}

void GpsdFixes::add(const GpsdReport& r, std::vector<GnssFix>* out) {
  const std::string& device = r.kind == GpsdClass::kTpv   ? r.tpv.device
                              : r.kind == GpsdClass::kSky ? r.sky.device
                                                          : r.gst.device;
  if (!opt_.device.empty() &&
      (r.kind == GpsdClass::kTpv || r.kind == GpsdClass::kSky || r.kind == GpsdClass::kGst) &&
      device != opt_.device) {
    ++counts_.other_device;
    return;
  }
  if (r.kind == GpsdClass::kSky) {
    ++counts_.sky;
    if (r.sky.hdop && *r.sky.hdop > 0.0) hdop_ = r.sky.hdop;
    if (r.sky.satellites_used) sats_ = r.sky.satellites_used;
    return;
  }
  if (r.kind == GpsdClass::kGst) {
    ++counts_.gst;
    const auto plausible = [](const std::optional<double>& s) {
      return s && *s >= 0.0 && *s < 1e6;
    };
    if (r.gst.time_s && plausible(r.gst.sigma_lat_m) && plausible(r.gst.sigma_lon_m)) gst_ = r.gst;
    return;
  }
  if (r.kind != GpsdClass::kTpv) return;
  ++counts_.tpv;
  const GpsdTpv& t = r.tpv;
  const FixKind kind = t.mode >= 2 ? fix_kind(t.status) : FixKind::kNone;
  if (kind == FixKind::kNone) {
    ++counts_.no_fix;
    counts_.last_reason = "TPV mode " + std::to_string(t.mode) + " status " +
                          std::to_string(t.status) + ": no position fix";
    return;
  }
  if (!t.time_s || !t.lat_deg || !t.lon_deg) {
    ++counts_.incomplete;
    counts_.last_reason = "TPV with a fix but no time, lat or lon";
    return;
  }
  if (have_t_ && std::abs(*t.time_s - last_t_) < 1e-6) {
    ++counts_.repeats;
    return;
  }
  if (have_t_ && *t.time_s < last_t_) {
    ++counts_.backward;
    counts_.last_reason = "TPV time is before the last fix's: the receiver's time went backward";
    return;
  }
  have_t_ = true;
  last_t_ = *t.time_s;
  if (!plane_) plane_.emplace(*t.lat_deg, *t.lon_deg);
  GnssFix f;
  f.t = *t.time_s;
  f.kind = kind;
  const Vec2 p = plane_->to_enu(*t.lat_deg, *t.lon_deg);
  f.x = p.x();
  f.y = p.y();
  f.hdop = hdop_ ? *hdop_ : 1.0;
  if (gst_ && *gst_->time_s <= f.t + 1e-6 && f.t - *gst_->time_s <= opt_.gst_max_age_s) {
    const double a = *gst_->sigma_lat_m, b = *gst_->sigma_lon_m;
    f.sigma_m = std::sqrt(0.5 * (a * a + b * b));
  }
  if (t.speed_mps && t.track_deg && *t.speed_mps > opt_.course_min_speed_mps &&
      *t.track_deg >= 0.0 && *t.track_deg <= 360.0) {
    f.has_velocity = true;
    f.speed_mps = *t.speed_mps;
    f.course = wrap_angle(kPi / 2.0 - deg_to_rad(*t.track_deg));
  }
  ++counts_.fixes;
  out->push_back(f);
}

}  // namespace vcm::drivers
