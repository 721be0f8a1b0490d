// gpsd's JSON protocol (gpsd_json(5)): one report object per line. parse_gpsd_line() reads the
// classes a GNSS fix needs (TPV, SKY, GST) and names the others; GpsdFixes turns the reports into
// GnssFix messages the way NmeaGnss does for NMEA sentences (nmea.hpp): position in the local
// ENU plane of a datum (WGS-84 tangent plane, LocalTangentPlane), fix kind from TPV's mode and
// status, HDOP from the last SKY, sigma_m from the receiver's GST 1-sigmas, speed and course from
// TPV's speed and track above course_min_speed_mps (ENU yaw = pi/2 - true course).
//
// gpsd's epx/epy/eph are parsed but not used for sigma_m: without a GST from the receiver gpsd
// makes them up from the DOPs and a guessed range error, and the NMEA backend leaves sigma_m 0
// then too (the estimator uses its per-kind sigma times HDOP).
//
// Nothing here throws on bad input: a line that is not a JSON object, has no class, or has a
// field of the wrong type is reported as kBad with the reason. Throws std::invalid_argument only
// for bad options.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "vcm/core/sensor_messages.hpp"
#include "vcm/drivers/nmea.hpp"

namespace vcm::drivers {

/// A time-position-velocity report.
struct GpsdTpv {
  std::string device;
  int mode = 0;    ///< 0 not seen, 1 no fix, 2 2D, 3 3D
  int status = 0;  ///< 0/1 plain, 2 DGPS, 3 RTK fixed, 4 RTK float, 5 dead reckoning only,
                   ///< 6 GNSS + dead reckoning, 7 time only, 8 simulated, 9 P(Y)
  std::optional<double> time_s;                ///< UTC [s since 1970-01-01] from "time"
  std::optional<double> lat_deg, lon_deg;      ///< north and east positive
  std::optional<double> alt_m;                 ///< "altHAE" (WGS-84), else "alt" [m]
  std::optional<double> epx_m, epy_m, eph_m;   ///< gpsd's error estimates [m]
  std::optional<double> track_deg, speed_mps;  ///< course over ground (true north, clockwise)
};

/// A sky view report: the satellites and the dilution of precision.
struct GpsdSky {
  std::string device;
  std::optional<double> hdop;
  /// "uSat", else the count of satellites with "used": true (nullopt without either).
  std::optional<int> satellites_used;
};

/// A pseudorange noise report: the receiver's own 1-sigma errors.
struct GpsdGst {
  std::string device;
  std::optional<double> time_s;
  std::optional<double> sigma_lat_m, sigma_lon_m;  ///< "lat", "lon" [m]
};

enum class GpsdClass : unsigned char { kTpv, kSky, kGst, kOther, kBad };

struct GpsdReport {
  GpsdClass kind = GpsdClass::kBad;
  std::string class_name;  ///< the "class" member ("" when kBad before it was read)
  GpsdTpv tpv;             ///< when kTpv
  GpsdSky sky;             ///< when kSky
  GpsdGst gst;             ///< when kGst
  std::string error;       ///< when kBad: why
};

/// Parses one line (without its newline; a trailing CR is ignored).
GpsdReport parse_gpsd_line(std::string_view line);

/// Cuts a byte stream into lines at LF (the CR of gpsd's CR LF is left for the parser, which
/// ignores it). A line longer than max_bytes is dropped whole and counted, so that a stream
/// without line ends cannot grow the buffer.
class GpsdLineBuffer {
 public:
  explicit GpsdLineBuffer(size_t max_bytes = 65536) : max_(max_bytes) {}
  /// Appends the lines this chunk completes (without their LF); a partial line waits.
  void push(std::string_view bytes, std::vector<std::string>* out);
  /// Forgets the partial line (a new connection).
  void clear();
  size_t too_long() const { return too_long_; }

 private:
  size_t max_;
  std::string partial_;
  bool overlong_ = false;
  size_t too_long_ = 0;
};

/// "YYYY-MM-DDTHH:MM:SS[.fff]Z" (gpsd's time format) to seconds since 1970-01-01 UTC; nullopt
/// for anything else (a field out of range, another zone).
std::optional<double> parse_gpsd_time(std::string_view text);

struct GpsdFixOptions {
  /// The datum of the local plane; empty: the first fix's position.
  std::optional<double> datum_lat_deg, datum_lon_deg;
  double course_min_speed_mps = 0.5;  ///< below this a fix carries no speed and course
  double gst_max_age_s = 1.5;         ///< a GST older than this (before the fix) is not used
  /// Only reports of this device ("": any).
  std::string device;
  /// Throws std::invalid_argument naming the field.
  void validate() const;
};

/// What GpsdFixes did with the TPV reports.
struct GpsdFixCounts {
  size_t tpv = 0, sky = 0, gst = 0;
  size_t fixes = 0;
  size_t no_fix = 0;        ///< mode below 2, or a status without a position fix (5, 7, 8)
  size_t incomplete = 0;    ///< mode 2 or 3 without time, lat or lon
  size_t repeats = 0;       ///< another TPV of an epoch already emitted (gpsd's updates)
  size_t backward = 0;      ///< a time before the last fix's: dropped
  size_t other_device = 0;  ///< reports of another device than GpsdFixOptions::device
  std::string last_reason;  ///< why the last TPV gave no fix
};

/// Reports in, fixes out: one per epoch (the first TPV with a fix at a new time). The fixes' t
/// is the receiver's UTC [s since 1970-01-01]; GpsdGnss maps it onto the vehicle's clock.
class GpsdFixes {
 public:
  explicit GpsdFixes(GpsdFixOptions options = {});
  void add(const GpsdReport& r, std::vector<GnssFix>* out);
  /// Forgets the last sky view and GST (a new connection); the datum and the last time stay.
  void reset_sky();
  const GpsdFixCounts& counts() const { return counts_; }
  const std::optional<LocalTangentPlane>& plane() const { return plane_; }
  /// The last SKY's satellites used (nullopt before one).
  std::optional<int> satellites_used() const { return sats_; }

 private:
  GpsdFixOptions opt_;
  std::optional<LocalTangentPlane> plane_;
  std::optional<double> hdop_;
  std::optional<int> sats_;
  std::optional<GpsdGst> gst_;
  double last_t_ = -1.0;
  bool have_t_ = false;
  GpsdFixCounts counts_;
};

}  // namespace vcm::drivers
