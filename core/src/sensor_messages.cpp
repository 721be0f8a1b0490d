#include "vcm/core/sensor_messages.hpp"

namespace vcm {

const char* to_string(FixKind k) {
  switch (k) {
    case FixKind::kNone:
      return "none";
    case FixKind::kGps:
      return "gps";
    case FixKind::kDgps:
      return "dgps";
    case FixKind::kRtkFloat:
      return "rtk_float";
    case FixKind::kRtkFixed:
      return "rtk_fixed";
  }
  return "invalid";
}

bool parse_fix_kind(const std::string& text, FixKind* out) {
  for (FixKind k :
       {FixKind::kNone, FixKind::kGps, FixKind::kDgps, FixKind::kRtkFloat, FixKind::kRtkFixed}) {
    if (text == to_string(k)) {
      *out = k;
      return true;
    }
  }
  return false;
}

const char* to_string(HealthSensor s) {
  switch (s) {
    case HealthSensor::kCoolant:
      return "coolant";
    case HealthSensor::kTransOil:
      return "transmission_oil";
    case HealthSensor::kBrakeL:
      return "brake_l";
    case HealthSensor::kBrakeR:
      return "brake_r";
    case HealthSensor::kElectronics:
      return "electronics";
    case HealthSensor::kComputer:
      return "computer";
  }
  return "invalid";
}

bool parse_health_sensor(const std::string& text, HealthSensor* out) {
  for (size_t i = 0; i < kHealthSensorCount; ++i) {
    const auto s = static_cast<HealthSensor>(i);
    if (text == to_string(s)) {
      *out = s;
      return true;
    }
  }
  return false;
}

}  // namespace vcm
