// GnssFix -> NMEA 0183 sentences, as a receiver sends them: one epoch as GGA (position, quality,
// satellites, HDOP), RMC (status, position, speed in knots, true course, NMEA 2.3 mode letter)
// and GST (the latitude and longitude 1-sigmas), each "$<talker><type>,...*HH\r\n". The reader of
// nmea.hpp decodes them back: positions within 1 mm (8 decimals of a minute), speed within 0.001
// knot, course within 0.01 degree, sigma within 0.001 m. The epoch's UTC time of day is
// utc_start_s + fix.t, wrapping at midnight, printed to the centisecond (fix times are taken on
// that grid: a writer is for receivers that report at 100 Hz or less).
#pragma once

#include <string>

#include "vcm/core/sensor_messages.hpp"
#include "vcm/drivers/nmea.hpp"

namespace vcm::drivers {

struct NmeaWriterOptions {
  double datum_lat_deg = 45.0;  ///< the local plane's origin (x, y = 0, 0)
  double datum_lon_deg = 7.0;
  double utc_start_s = 43200.0;         ///< UTC time of day of fix.t = 0 [s], in [0, 86400)
  std::string talker = "GP";            ///< two upper-case letters
  int satellites = 12;                  ///< GGA's satellites in use
  std::string utc_date = "2025-01-01";  ///< RMC's date at fix.t = 0 (YYYY-MM-DD)
  double altitude_m = 0.0;              ///< GGA's altitude above mean sea level [m]
  /// Throws std::invalid_argument naming the field.
  void validate() const;
};

class NmeaWriter {
 public:
  /// Throws std::invalid_argument on bad options.
  explicit NmeaWriter(const NmeaWriterOptions& options = {});
  /// The epoch's sentences (GGA, RMC, GST in that order), CRLF-terminated. A fix of kind kNone
  /// gives GGA quality 0 and RMC status V with empty position fields, no GST. Throws
  /// std::invalid_argument on a non-finite field, or a negative sigma, HDOP or speed.
  std::string epoch(const GnssFix& fix) const;
  const NmeaWriterOptions& options() const { return opt_; }

 private:
  NmeaWriterOptions opt_;
  LocalTangentPlane plane_;
};

}  // namespace vcm::drivers
