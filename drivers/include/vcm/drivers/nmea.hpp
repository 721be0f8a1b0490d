// NMEA 0183 from a GNSS receiver (serial port or log) into GnssFix messages.
//
// Framing follows gpsd's: the byte stream is cut into lines at CR, LF or CRLF; a line starting
// with '#' is a comment (log files); within a line, each '$' starts a new candidate, so only the
// last one can be complete: a sentence must run from its '$' to the end of the line as
// "$<address>,<fields>*HH" with HH the XOR of every byte between '$' and '*' (upper- or
// lower-case hex) and nothing but blanks after it. Anything else is rejected and counted with
// its reason (bad checksum, no checksum, cut off by another '$'); nothing throws on bad input.
//
// Decoders read GGA (position, fix quality, satellites, HDOP), RMC (status, position, speed,
// course), GLL (position) and GST (position error 1-sigmas). A sentence with a good checksum but
// too few fields or an unparsable number decodes to nullopt with a reason.
//
// NmeaGnss assembles one GnssFix per epoch (the sentences that share a UTC time of day):
// position in the local ENU plane of a datum (x east, y north [m], WGS-84, tangent-plane
// approximation: below 1 mm error within 1 km of the datum, about 8 cm at 10 km), fix kind from
// GGA's quality (or RMC's mode when there is no GGA), HDOP, sigma_m from GST (the RMS of its
// latitude and longitude 1-sigmas) when the epoch has one, else 0 (the estimator then uses its
// per-kind sigma times HDOP); speed and course (ENU yaw = pi/2 - true course) from RMC above
// course_min_speed_mps. The time t of a fix is the UTC time of day relative to the first epoch
// (plus 86400 s per midnight crossed), plus time_offset_s. An epoch whose time is not after the
// previous one (a receiver's clock running backward) is dropped with a reason.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "vcm/core/sensor_messages.hpp"
#include "vcm/core/types.hpp"

namespace vcm::drivers {

/// One sentence with a good checksum.
struct NmeaSentence {
  std::string text;                 ///< as received, from '$' to the checksum, no line ending
  std::string talker;               ///< "GP", "GN", "BD", ...; "P" for proprietary ($P...)
  std::string type;                 ///< "GGA", "RMC", ...; the rest of the address if proprietary
  std::vector<std::string> fields;  ///< the comma-separated fields after the address
};

/// What an NmeaReader has seen.
struct NmeaCounts {
  size_t lines = 0;         ///< lines ended (comments and blank lines included)
  size_t sentences = 0;     ///< accepted
  size_t bad_checksum = 0;  ///< "*HH" present but not the XOR of the body
  size_t no_checksum = 0;   ///< no "*HH" at the end of the line
  size_t cut_off = 0;       ///< a '$' whose sentence another '$' interrupted
  size_t malformed = 0;     ///< a second '*', no address, or longer than NmeaReader::kMaxLine
  std::string last_reject;  ///< the reason of the last rejection, with the text
};

/// Streaming framer: push() any chunk of bytes (a serial read, a file's contents); complete
/// lines are framed at once, a partial line waits for the next chunk (finish() frames it).
class NmeaReader {
 public:
  /// Appends the sentences accepted from the lines this chunk completes.
  void push(std::string_view bytes, std::vector<NmeaSentence>* out);
  /// Frames what is left as a last line (end of file).
  void finish(std::vector<NmeaSentence>* out);
  const NmeaCounts& counts() const { return counts_; }
  /// Longer lines are dropped (counted malformed); NMEA 0183 allows 82 characters.
  static constexpr size_t kMaxLine = 256;

 private:
  void line(std::string_view text, std::vector<NmeaSentence>* out);
  std::string partial_;
  bool overlong_ = false;  ///< the current line passed kMaxLine: dropped at its end
  bool last_was_cr_ = false;
  NmeaCounts counts_;
};

/// Frames a whole text (a log file's contents): NmeaReader push + finish.
std::vector<NmeaSentence> nmea_sentences(std::string_view text, NmeaCounts* counts = nullptr);

/// The XOR of the bytes, as NMEA computes it over the body between '$' and '*'.
unsigned nmea_checksum(std::string_view body);

struct GgaData {
  double utc_s = 0.0;  ///< seconds since midnight UTC
  bool has_position = false;
  double lat_deg = 0.0, lon_deg = 0.0;  ///< north and east positive
  int quality = 0;  ///< 0 none, 1 GPS, 2 DGPS, 3 PPS, 4 RTK fixed, 5 RTK float, 6 dead reckoning
  int satellites = 0;
  double hdop = 0.0;  ///< 0 when empty
  double altitude_m = 0.0;
};

struct RmcData {
  double utc_s = 0.0;
  bool valid = false;  ///< status 'A'
  bool has_position = false;
  double lat_deg = 0.0, lon_deg = 0.0;
  bool has_velocity = false;
  double speed_mps = 0.0;   ///< from knots
  bool has_course = false;  ///< a course field in [0, 360] (receivers leave it empty at rest)
  double course_deg = 0.0;  ///< true course over ground, clockwise from north
  char mode = 0;  ///< NMEA 2.3 mode ('A' autonomous, 'D' differential, 'R' RTK, 'F' float, 'N',
                  ///< ...); 0 if absent
};

struct GllData {
  double utc_s = 0.0;
  bool valid = false;
  double lat_deg = 0.0, lon_deg = 0.0;
};

struct GstData {
  double utc_s = 0.0;
  double sigma_lat_m = 0.0, sigma_lon_m = 0.0, sigma_alt_m = 0.0;  ///< 1-sigma [m]
};

/// Decoders: nullopt (with *why set when given) for another sentence type, too few fields, no
/// time, or a field that is not a number where one is required.
std::optional<GgaData> decode_gga(const NmeaSentence& s, std::string* why = nullptr);
std::optional<RmcData> decode_rmc(const NmeaSentence& s, std::string* why = nullptr);
std::optional<GllData> decode_gll(const NmeaSentence& s, std::string* why = nullptr);
std::optional<GstData> decode_gst(const NmeaSentence& s, std::string* why = nullptr);

/// Latitude/longitude to the local ENU plane of a datum and back (WGS-84 radii at the datum).
class LocalTangentPlane {
 public:
  /// Throws std::invalid_argument for a latitude outside (-90, 90) or a non-finite value.
  LocalTangentPlane(double lat0_deg, double lon0_deg);
  /// East and north of the datum [m].
  Vec2 to_enu(double lat_deg, double lon_deg) const;
  /// The inverse of to_enu (the same radii): the latitude and longitude of a point east and
  /// north of the datum, the longitude in [-180, 180).
  void to_geodetic(const Vec2& enu, double* lat_deg, double* lon_deg) const;
  double lat0_deg() const { return lat0_; }
  double lon0_deg() const { return lon0_; }

 private:
  double lat0_, lon0_, m_per_rad_north_, m_per_rad_east_;
};

struct NmeaGnssOptions {
  /// The datum of the local plane; empty: the first fix's position.
  std::optional<double> datum_lat_deg, datum_lon_deg;
  double course_min_speed_mps = 0.5;  ///< below this a fix carries no speed and course
  double time_offset_s = 0.0;         ///< added to every fix's t
  /// Throws std::invalid_argument naming the field.
  void validate() const;
};

/// Sentences in, fixes out (one per epoch with a position and a fix kind other than none).
class NmeaGnss {
 public:
  explicit NmeaGnss(NmeaGnssOptions options = {});
  /// Adds a sentence; appends the fix of an epoch when its last sentence is seen: the cycle's
  /// last sentence type once learnt (two epochs), else the next epoch's first sentence.
  void add(const NmeaSentence& s, std::vector<GnssFix>* out);
  /// Appends the fix of the epoch in progress (end of input, or no sentence for a while).
  void flush(std::vector<GnssFix>* out);
  /// The learnt last sentence type of a cycle ("" until learnt).
  const std::string& cycle_end() const { return ender_; }
  /// The datum in use (set by the options or by the first fix).
  const std::optional<LocalTangentPlane>& plane() const { return plane_; }
  size_t dropped_epochs() const { return dropped_; }
  size_t undecodable() const { return undecodable_; }
  /// The reason of the last dropped epoch or undecodable sentence.
  const std::string& last_reason() const { return reason_; }

 private:
  struct Epoch {
    double utc_s = -1.0;
    std::optional<GgaData> gga;
    std::optional<RmcData> rmc;
    std::optional<GllData> gll;
    std::optional<GstData> gst;
  };
  NmeaGnssOptions opt_;
  Epoch epoch_;
  // The cycle's last sentence type, learnt as gpsd does: the type that ended two epochs in a
  // row; once known, an epoch is emitted on it instead of on the next epoch's first sentence.
  std::string last_type_, candidate_, ender_;
  int ender_votes_ = 0;
  double emitted_utc_ = -1.0;
  std::optional<LocalTangentPlane> plane_;
  bool have_time_ = false;
  double first_utc_ = 0.0, last_utc_ = 0.0, day_offset_ = 0.0;
  size_t dropped_ = 0, undecodable_ = 0;
  std::string reason_;
};

/// A log file's fixes: frames, decodes and assembles it. Throws std::runtime_error naming the
/// file when it cannot be read.
std::vector<GnssFix> read_nmea_log(const std::string& path, const NmeaGnssOptions& options = {},
                                   NmeaCounts* counts = nullptr);

}  // namespace vcm::drivers
