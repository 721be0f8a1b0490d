#include "vcm/drivers/nmea_writer.hpp"

#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "vcm/core/units.hpp"

namespace vcm::drivers {
namespace {

constexpr long long kCentisecondsPerDay = 8640000;
constexpr double kMpsPerKnot = 1852.0 / 3600.0;  // the reader's conversion

// Days since 1970-01-01 of a proleptic Gregorian date, and back (H. Hinnant's algorithms).
long long days_from_civil(int y, int m, int d) {
  y -= m <= 2;
  const long long era = (y >= 0 ? y : y - 399) / 400;
  const long long yoe = y - era * 400;
  const long long doy = (153 * (m + (m > 2 ? -3 : 9)) + 2) / 5 + d - 1;
  const long long doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
  return era * 146097 + doe - 719468;
}

void civil_from_days(long long z, int* y, int* m, int* d) {
  z += 719468;
  const long long era = (z >= 0 ? z : z - 146096) / 146097;
  const long long doe = z - era * 146097;
  const long long yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
  const long long doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
  const long long mp = (5 * doy + 2) / 153;
  *d = static_cast<int>(doy - (153 * mp + 2) / 5 + 1);
  *m = static_cast<int>(mp < 10 ? mp + 3 : mp - 9);
  *y = static_cast<int>(yoe + era * 400 + (*m <= 2));
}

// "YYYY-MM-DD" (1980..2079: two-digit years in RMC) to days since 1970; false otherwise.
bool parse_date(const std::string& s, long long* days) {
  int y = 0, m = 0, d = 0;
  char tail = 0;
  if (s.size() != 10 || s[4] != '-' || s[7] != '-' ||
      std::sscanf(s.c_str(), "%4d-%2d-%2d%c", &y, &m, &d, &tail) != 3) {
    return false;
  }
  if (y < 1980 || y > 2079 || m < 1 || m > 12 || d < 1 || d > 31) return false;
  const long long z = days_from_civil(y, m, d);
  int y2 = 0, m2 = 0, d2 = 0;
  civil_from_days(z, &y2, &m2, &d2);
  if (y2 != y || m2 != m || d2 != d) return false;  // 2025-02-30
  *days = z;
  return true;
}

// Degrees as [d]ddmm.mmmmmmmm and its hemisphere letter; rounded on the 1e-8 minute grid.
void angle(double deg, int deg_digits, char positive, char negative, std::string* out) {
  const long long units = std::llround(std::abs(deg) * 60.0 * 1e8);
  const long long per_deg = 60LL * 100000000LL;
  char buf[40];
  std::snprintf(buf, sizeof buf, "%0*lld%02lld.%08lld,%c", deg_digits, units / per_deg,
                (units % per_deg) / 100000000LL, units % 100000000LL,
                deg < 0.0 && units > 0 ? negative : positive);
  *out += buf;
}

void finite(double v, const char* field) {
  if (!std::isfinite(v)) {
    throw std::invalid_argument(std::string("NmeaWriter: fix.") + field + " is not finite");
  }
}

std::string sentence(const std::string& body) {
  char tail[8];
  std::snprintf(tail, sizeof tail, "*%02X\r\n", nmea_checksum(body));
  return "$" + body + tail;
}

}  // namespace

void NmeaWriterOptions::validate() const {
  try {
    LocalTangentPlane(datum_lat_deg, datum_lon_deg);
  } catch (const std::invalid_argument&) {
    throw std::invalid_argument(
        "NmeaWriterOptions.datum_lat_deg and datum_lon_deg: the latitude must be in (-90, 90) "
        "and the longitude finite");
  }
  if (!(std::isfinite(utc_start_s) && utc_start_s >= 0.0 && utc_start_s < 86400.0)) {
    throw std::invalid_argument("NmeaWriterOptions.utc_start_s must be in [0, 86400)");
  }
  if (talker.size() != 2 || talker[0] < 'A' || talker[0] > 'Z' || talker[1] < 'A' ||
      talker[1] > 'Z') {
    throw std::invalid_argument("NmeaWriterOptions.talker must be two upper-case letters, not '" +
                                talker + "'");
  }
  if (satellites < 0 || satellites > 99) {
    throw std::invalid_argument("NmeaWriterOptions.satellites must be in [0, 99]");
  }
  long long days = 0;
  if (!parse_date(utc_date, &days)) {
    throw std::invalid_argument(
        "NmeaWriterOptions.utc_date must be a date YYYY-MM-DD in 1980..2079, not '" + utc_date +
        "'");
  }
  if (!std::isfinite(altitude_m)) {
    throw std::invalid_argument("NmeaWriterOptions.altitude_m must be finite");
  }
}

NmeaWriter::NmeaWriter(const NmeaWriterOptions& options)
    : opt_((options.validate(), options)), plane_(opt_.datum_lat_deg, opt_.datum_lon_deg) {}

std::string NmeaWriter::epoch(const GnssFix& fix) const {
  finite(fix.t, "t");
  finite(fix.x, "x");
  finite(fix.y, "y");
  finite(fix.sigma_m, "sigma_m");
  finite(fix.hdop, "hdop");
  finite(fix.speed_mps, "speed_mps");
  finite(fix.course, "course");
  if (fix.sigma_m < 0.0 || fix.hdop < 0.0 || fix.speed_mps < 0.0) {
    throw std::invalid_argument("NmeaWriter: fix.sigma_m, hdop and speed_mps must be >= 0");
  }
  const double utc = opt_.utc_start_s + fix.t;
  if (std::abs(utc) > 1e12) throw std::invalid_argument("NmeaWriter: fix.t out of range");
  const long long cs = std::llround(utc * 100.0);
  long long day = cs / kCentisecondsPerDay;
  long long tod = cs % kCentisecondsPerDay;
  if (tod < 0) {
    tod += kCentisecondsPerDay;
    --day;
  }
  char time[16];
  std::snprintf(time, sizeof time, "%02lld%02lld%02lld.%02lld", tod / 360000, tod / 6000 % 60,
                tod / 100 % 60, tod % 100);
  long long start_day = 0;
  parse_date(opt_.utc_date, &start_day);
  int y = 0, mo = 0, d = 0;
  civil_from_days(start_day + day, &y, &mo, &d);
  char date[8];
  std::snprintf(date, sizeof date, "%02d%02d%02d", d, mo, y % 100);

  const bool none = fix.kind == FixKind::kNone;
  std::string pos;  // lat,N,lon,E
  if (none) {
    pos = ",,,";
  } else {
    double lat = 0.0, lon = 0.0;
    plane_.to_geodetic(Vec2(fix.x, fix.y), &lat, &lon);
    angle(lat, 2, 'N', 'S', &pos);
    pos += ',';
    angle(lon, 3, 'E', 'W', &pos);
  }
  int quality = 0;
  char mode = 'N';
  switch (fix.kind) {
    case FixKind::kGps:
      quality = 1;
      mode = 'A';
      break;
    case FixKind::kDgps:
      quality = 2;
      mode = 'D';
      break;
    case FixKind::kRtkFixed:
      quality = 4;
      mode = 'R';
      break;
    case FixKind::kRtkFloat:
      quality = 5;
      mode = 'F';
      break;
    case FixKind::kNone:
      break;
  }
  const std::string& tk = opt_.talker;
  char buf[160];
  std::string out;
  if (none) {
    std::snprintf(buf, sizeof buf, "%sGGA,%s,%s,0,00,,,M,,M,,", tk.c_str(), time, pos.c_str());
  } else {
    std::snprintf(buf, sizeof buf, "%sGGA,%s,%s,%d,%02d,%.2f,%.3f,M,0.000,M,,", tk.c_str(), time,
                  pos.c_str(), quality, opt_.satellites, fix.hdop, opt_.altitude_m);
  }
  out += sentence(buf);

  char velocity[40] = ",";  // speed [kn], true course [deg]: empty without a velocity
  if (!none && fix.has_velocity) {
    double course = std::fmod(90.0 - rad_to_deg(fix.course), 360.0);
    if (course < 0.0) course += 360.0;
    long long c = std::llround(course * 100.0);
    if (c >= 36000) c -= 36000;
    std::snprintf(velocity, sizeof velocity, "%.3f,%lld.%02lld", fix.speed_mps / kMpsPerKnot,
                  c / 100, c % 100);
  }
  std::snprintf(buf, sizeof buf, "%sRMC,%s,%c,%s,%s,%s,,,%c", tk.c_str(), time, none ? 'V' : 'A',
                pos.c_str(), velocity, date, mode);
  out += sentence(buf);
  if (none) return out;

  const double s = fix.sigma_m;
  std::snprintf(buf, sizeof buf, "%sGST,%s,%.3f,%.3f,%.3f,0.0,%.3f,%.3f,%.3f", tk.c_str(), time, s,
                s, s, s, s, 2.0 * s);
  out += sentence(buf);
  return out;
}

}  // namespace vcm::drivers
