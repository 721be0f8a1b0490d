// Unit conversions and angle helpers. Degrees and km/h appear only at the edges.
#pragma once

#include <cmath>

namespace vcm {

constexpr double kPi = 3.14159265358979323846;
constexpr double kGravity = 9.80665;  ///< [m/s^2]

constexpr double deg_to_rad(double deg) {
  return deg * kPi / 180.0;
}
constexpr double rad_to_deg(double rad) {
  return rad * 180.0 / kPi;
}
constexpr double kmh_to_mps(double kmh) {
  return kmh / 3.6;
}
constexpr double mps_to_kmh(double mps) {
  return mps * 3.6;
}

/// Wraps an angle to (-pi, pi].
inline double wrap_angle(double a) {
  a = std::fmod(a + kPi, 2.0 * kPi);
  if (a <= 0.0) a += 2.0 * kPi;
  return a - kPi;
}

inline double clamp01(double v) {
  return v < 0.0 ? 0.0 : (v > 1.0 ? 1.0 : v);
}

}  // namespace vcm
