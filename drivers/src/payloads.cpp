#include "vcm/drivers/payloads.hpp"

#include <cmath>
#include <cstdio>

#include "vcm/core/validate.hpp"

namespace vcm::drivers {
namespace {

constexpr double kDeg = 180.0 / M_PI;

PayloadResult out_of_range(const char* field, double v, double lo, double hi, bool open_lo) {
  char buf[160];
  std::snprintf(buf, sizeof buf, "%s %.1f deg%s outside %s%.1f, %.1f] deg%s", field, v * kDeg,
                field[0] == 'r' ? "/s" : "", open_lo ? "(" : "[", lo * kDeg, hi * kDeg,
                field[0] == 'r' ? "/s" : "");
  return {PayloadStatus::kOutOfRange, buf};
}

}  // namespace

void PanTiltLimits::validate() const {
  const check::Fields f("PanTiltLimits");
  f.require(check::in_range(pan_min_rad, -M_PI, 0.0), "pan_min_rad", "must be in [-pi, 0]");
  f.require(check::in_range(pan_max_rad, 0.0, M_PI), "pan_max_rad", "must be in [0, pi]");
  f.require(check::in_range(tilt_min_rad, -M_PI / 2, 0.0), "tilt_min_rad", "must be in [-pi/2, 0]");
  f.require(check::in_range(tilt_max_rad, 0.0, M_PI / 2), "tilt_max_rad", "must be in [0, pi/2]");
  f.require(check::positive(max_rate_rad_s) && max_rate_rad_s <= M_PI, "max_rate_rad_s",
            "must be in (0, pi]");
}

const char* to_string(PayloadStatus s) {
  switch (s) {
    case PayloadStatus::kOk:
      return "ok";
    case PayloadStatus::kOutOfRange:
      return "out of range";
    case PayloadStatus::kUnknownLoad:
      return "unknown load";
    case PayloadStatus::kFaulted:
      return "fault latched";
    case PayloadStatus::kNotAvailable:
      return "not available";
  }
  return "?";
}

PayloadResult check_limits(const PanTiltCommand& c, const PanTiltLimits& l) {
  if (!check::in_range(c.pan_rad, l.pan_min_rad, l.pan_max_rad)) {
    return out_of_range("pan", c.pan_rad, l.pan_min_rad, l.pan_max_rad, false);
  }
  if (!check::in_range(c.tilt_rad, l.tilt_min_rad, l.tilt_max_rad)) {
    return out_of_range("tilt", c.tilt_rad, l.tilt_min_rad, l.tilt_max_rad, false);
  }
  if (!check::positive(c.rate_rad_s) || c.rate_rad_s > l.max_rate_rad_s + 1e-9) {
    return out_of_range("rate", c.rate_rad_s, 0.0, l.max_rate_rad_s, true);
  }
  return {};
}

}  // namespace vcm::drivers
