// Sensor messages as the drivers deliver them to the estimator, whatever the backend (simulator,
// real device, log replay). Times are the time of validity of the measurement [s] on the
// vehicle's clock; positions are in the local world frame (ENU, metres).
#pragma once

#include <cstdint>
#include <string>

namespace vcm {

/// Cumulative sprocket encoder counts of both tracks, sampled together.
struct EncoderReading {
  double t = 0.0;
  int64_t left_counts = 0;
  int64_t right_counts = 0;
};

/// GNSS fix kinds, best last (the order is used for comparisons).
enum class FixKind : uint8_t { kNone = 0, kGps = 1, kDgps = 2, kRtkFloat = 3, kRtkFixed = 4 };
/// "none", "gps", "dgps", "rtk_float", "rtk_fixed" (the scenario file's names); "invalid" for a
/// value outside the enum.
const char* to_string(FixKind k);
/// The inverse of to_string; false (and *out unchanged) for any other text.
bool parse_fix_kind(const std::string& text, FixKind* out);

/// One GNSS position (and, when has_velocity, ground speed and course) solution.
struct GnssFix {
  double t = 0.0;  ///< time of validity (the receiver's epoch), before any latency
  FixKind kind = FixKind::kNone;
  double x = 0.0;        ///< east [m]
  double y = 0.0;        ///< north [m]
  double sigma_m = 0.0;  ///< receiver's 1-sigma horizontal error estimate [m]
  double hdop = 1.0;
  bool has_velocity = false;
  double speed_mps = 0.0;  ///< horizontal ground speed [m/s]
  double course = 0.0;     ///< course over ground, ENU yaw convention [rad]
};

/// IMU sample: body yaw rate (z up) and the AHRS roll and pitch.
struct ImuReading {
  double t = 0.0;
  double yaw_rate = 0.0;  ///< [rad/s]
  double roll = 0.0;      ///< [rad], positive left side up
  double pitch = 0.0;     ///< [rad], positive nose down
};

}  // namespace vcm
