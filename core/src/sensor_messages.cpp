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

}  // namespace vcm
