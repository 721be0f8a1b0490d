// gpsd's JSON reports: the line buffer, the parser and the fix assembler. Checks that any
// chunking of the stream gives the same lines, that no line passes the buffer's bound, that a
// parsed report's values are in range (finite numbers, latitude and longitude on the globe, a
// time that formats back to itself), that a bad line is a reason and never a throw, and that the
// fixes have finite positions, a kind other than none and strictly increasing times.
#include <cmath>
#include <cstdio>
#include <exception>
#include <string>
#include <string_view>
#include <vector>

#include "fuzz_common.hpp"
#include "vcm/drivers/gpsd_json.hpp"

namespace {

using namespace vcm::drivers;
using vcm::fuzz::require;

constexpr size_t kMaxLine = 512;

void finite_or_absent(const std::optional<double>& v, const char* what) {
  require(!v || std::isfinite(*v), what);
}

// The time back in gpsd's format, to the millisecond.
std::string format_time(double t) {
  const long long total_ms = std::llround(t * 1000.0);
  const long long whole = total_ms / 1000;
  const int ms = static_cast<int>(total_ms % 1000);
  long long days = whole / 86400;
  const long long sec = whole % 86400;
  // H. Hinnant's civil_from_days.
  days += 719468;
  const long long era = (days >= 0 ? days : days - 146096) / 146097;
  const long long doe = days - era * 146097;
  const long long yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
  const long long doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
  const long long mp = (5 * doy + 2) / 153;
  const long long d = doy - (153 * mp + 2) / 5 + 1;
  const long long m = mp < 10 ? mp + 3 : mp - 9;
  const long long y = yoe + era * 400 + (m <= 2);
  char buf[64];
  std::snprintf(buf, sizeof buf, "%04lld-%02lld-%02lldT%02lld:%02lld:%02lld.%03dZ", y, m, d,
                sec / 3600, sec / 60 % 60, sec % 60, ms);
  return buf;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    const std::string_view text(reinterpret_cast<const char*>(data), size);
    GpsdLineBuffer whole(kMaxLine);
    std::vector<std::string> lines;
    whole.push(text, &lines);

    // The same bytes in chunks whose lengths come from the input itself.
    GpsdLineBuffer chunked(kMaxLine);
    std::vector<std::string> chunk_lines;
    size_t at = 0;
    while (at < size) {
      const size_t n = std::min<size_t>(size - at, 1 + data[at] % 29);
      chunked.push(text.substr(at, n), &chunk_lines);
      at += n;
    }
    require(chunk_lines == lines && chunked.too_long() == whole.too_long(),
            "lines do not depend on the chunking");

    GpsdFixes fixes;
    std::vector<vcm::GnssFix> out;
    for (const std::string& line : lines) {
      require(line.size() <= kMaxLine, "no line longer than the bound");
      require(line.find('\n') == std::string::npos, "a line holds no LF");
      const GpsdReport r = parse_gpsd_line(line);
      if (r.kind == GpsdClass::kBad) {
        require(!r.error.empty(), "a bad line has a reason");
        continue;
      }
      require(!r.class_name.empty() || r.kind == GpsdClass::kOther, "a report has a class");
      if (r.kind == GpsdClass::kTpv) {
        const GpsdTpv& t = r.tpv;
        finite_or_absent(t.time_s, "TPV time finite");
        finite_or_absent(t.alt_m, "TPV alt finite");
        finite_or_absent(t.speed_mps, "TPV speed finite");
        finite_or_absent(t.track_deg, "TPV track finite");
        require(!t.lat_deg || std::abs(*t.lat_deg) < 90.0, "TPV lat in (-90, 90)");
        require(!t.lon_deg || std::abs(*t.lon_deg) <= 180.0, "TPV lon in [-180, 180]");
        if (t.time_s && *t.time_s >= 0.0 && *t.time_s < 253402300800.0) {
          const auto again = parse_gpsd_time(format_time(*t.time_s));
          require(again && std::abs(*again - *t.time_s) < 1e-3, "a TPV time formats back");
        }
      } else if (r.kind == GpsdClass::kSky) {
        finite_or_absent(r.sky.hdop, "SKY hdop finite");
        require(!r.sky.satellites_used || *r.sky.satellites_used >= 0, "SKY satellites >= 0");
      } else if (r.kind == GpsdClass::kGst) {
        finite_or_absent(r.gst.sigma_lat_m, "GST lat finite");
        finite_or_absent(r.gst.sigma_lon_m, "GST lon finite");
      }
      fixes.add(r, &out);
    }
    for (size_t i = 0; i < out.size(); ++i) {
      const vcm::GnssFix& f = out[i];
      require(std::isfinite(f.x) && std::isfinite(f.y) && std::isfinite(f.t), "finite fix");
      require(std::isfinite(f.sigma_m) && f.sigma_m >= 0.0, "sigma finite and >= 0");
      require(f.kind != vcm::FixKind::kNone, "no fix of kind none");
      require(i == 0 || f.t > out[i - 1].t, "fix times strictly increase");
      require(!f.has_velocity || (std::isfinite(f.speed_mps) && std::isfinite(f.course)),
              "velocity finite");
    }
    require(out.size() == fixes.counts().fixes, "counts.fixes is the number made");
  } catch (const std::exception& e) {
    vcm::fuzz::unexpected(e);
  }
  return 0;
}
