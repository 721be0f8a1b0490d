// Sensor messages as the drivers deliver them to the estimator, whatever the backend (simulator,
// real device, log replay). Times are the time of validity of the measurement [s] on the
// vehicle's clock; positions are in the local world frame (ENU, metres).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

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

/// IMU sample: body yaw rate (z up), the unit's roll and pitch (its inclinometers and filter)
/// and, from a 6-axis unit, the other two rates and the specific force on three axes. Body frame
/// REP-103 (x forward, y left, z up); each value is the mean over the sample interval ending at t.
struct ImuReading {
  double t = 0.0;
  double yaw_rate = 0.0;  ///< z gyro [rad/s]
  double roll = 0.0;      ///< [rad], positive left side up
  double pitch = 0.0;     ///< [rad], positive nose down
  /// The fields below hold a 6-axis unit's values; false: a yaw-rate gyro and AHRS only.
  bool six_axis = false;
  double roll_rate = 0.0;   ///< x gyro [rad/s]
  double pitch_rate = 0.0;  ///< y gyro [rad/s]
  /// Specific force (acceleration minus gravity) [m/s^2]: level and at rest (0, 0, +g); on a
  /// slope at rest, nose down by theta, accel_x = -g sin(theta).
  double accel_x = 0.0;
  double accel_y = 0.0;
  double accel_z = 0.0;
};

/// The vehicle's planar motion between two instants, measured over the ground (laser odometry:
/// the registration of consecutive scans): the pose of the level frame at t1 in the level frame
/// at t0 (x along the heading, y left) [m, m, rad], and the covariance of (dx, dy, dyaw),
/// row-major [m^2, m^2 rad, rad^2].
struct MotionDelta {
  double t0 = 0.0;
  double t1 = 0.0;
  double dx = 0.0;
  double dy = 0.0;
  double dyaw = 0.0;
  double cov[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
};

/// One return of a multi-beam laser scanner, in the scanner's stabilised frame: origin at the
/// scanner's optical centre, x along the vehicle's heading projected on the horizontal plane, y
/// left, z up (gravity); the mount compensates roll and pitch (REP-103 axes).
/// azimuth: counter-clockwise from x [rad]; elevation: above the horizontal [rad].
struct LaserReturn {
  float range_m = 0.0f;    ///< distance along the beam [m]; <= 0 or NaN: no return (dropout, sky)
  float azimuth = 0.0f;    ///< [rad]
  float elevation = 0.0f;  ///< [rad]
};

/// One revolution of a multi-beam laser scanner, every return taken at time t (the sweep's motion
/// distortion is not modelled). mount_* place the scanner's optical centre in the vehicle's level
/// frame (origin at the reference point on the ground, x along the heading, y left, z up) [m].
struct LaserScan {
  double t = 0.0;
  uint64_t seq = 0;  ///< the device's own sequence number (consecutive scans: +1)
  float max_range_m = 0.0f;
  double mount_x_m = 0.0;
  double mount_y_m = 0.0;
  double mount_z_m = 0.0;  ///< height of the optical centre above the ground at the reference point
  std::vector<LaserReturn> returns;  ///< beam-major or column-major: order carries no meaning
};

/// Pinhole intrinsics in pixels: u = fx X/Z + cx, v = fy Y/Z + cy in the camera's optical frame
/// (z forward along the optical axis, x right, y down). Pixel (0, 0) is the top-left pixel centre.
struct CameraIntrinsics {
  double fx = 0.0;
  double fy = 0.0;
  double cx = 0.0;
  double cy = 0.0;
};

/// A compressed camera image (the operator's video), as a camera or a frame grabber delivers it.
struct CompressedImage {
  double t = 0.0;
  uint64_t seq = 0;
  std::string format = "jpeg";  ///< the encoding of data (foxglove.CompressedImage's format)
  int width = 0;
  int height = 0;
  std::vector<uint8_t> data;  ///< the encoded image
};

/// A rectified stereo pair delivered by the frame grabber with one timestamp: both images have the
/// same size and intrinsics, rows are epipolar lines, and a left pixel (u, v) with disparity d
/// matches the right pixel (u - d, v); depth Z = fx baseline / d. The mount is stabilised (roll and
/// pitch compensated) and level: the left camera's optical frame has z along the vehicle's
/// heading (horizontal), x to the right, y down; the right camera sits baseline_m to the right of
/// the left one. mount_* place the left camera's optical centre in the vehicle's level frame
/// (as for LaserScan) [m]. Images are row-major, channels bytes per pixel (1 grey, 3 RGB).
struct StereoFrame {
  double t = 0.0;
  uint64_t seq = 0;
  int width = 0;
  int height = 0;
  int channels = 1;
  CameraIntrinsics intrinsics;
  double baseline_m = 0.0;
  double mount_x_m = 0.0;
  double mount_y_m = 0.0;
  double mount_z_m = 0.0;
  std::vector<uint8_t> left;   ///< width * height * channels bytes
  std::vector<uint8_t> right;  ///< likewise
};

/// The temperatures the vehicle's health monitor watches.
enum class HealthSensor : uint8_t {
  kCoolant,      ///< engine coolant
  kTransOil,     ///< transmission oil
  kBrakeL,       ///< left brake (disc)
  kBrakeR,       ///< right brake
  kElectronics,  ///< the electronics box (the drive-by-wire unit and the computer's enclosure)
  kComputer,     ///< the computer's own die, where Linux shows it (/sys/class/thermal)
};
constexpr size_t kHealthSensorCount = 6;
/// "coolant", "transmission_oil", "brake_l", "brake_r", "electronics", "computer".
const char* to_string(HealthSensor s);
/// False (and *out unchanged) for a name that is none of to_string's.
bool parse_health_sensor(const std::string& text, HealthSensor* out);

/// Temperatures sampled at t [deg C]; NaN for one that this reading does not carry (a frame on the
/// wire carries some of them, a computer without a thermal zone none).
struct HealthReading {
  double t = 0.0;
  std::array<double, kHealthSensorCount> temp_c;
  double ambient_c = std::numeric_limits<double>::quiet_NaN();  ///< the air around the vehicle, NaN
                                                                ///< when not measured
  HealthReading() { temp_c.fill(std::numeric_limits<double>::quiet_NaN()); }
  double& operator[](HealthSensor s) { return temp_c[static_cast<size_t>(s)]; }
  double operator[](HealthSensor s) const { return temp_c[static_cast<size_t>(s)]; }
};

}  // namespace vcm
