#include "vcm/core/types.hpp"

#include <cmath>

namespace vcm {

const char* to_string(Gear g) {
  switch (g) {
    case Gear::kReverse:
      return "R";
    case Gear::kNeutral:
      return "N";
    case Gear::kForward:
      return "F";
  }
  return "?";
}

bool DbwCommand::valid() const {
  auto ok = [](double v) { return std::isfinite(v) && v >= 0.0 && v <= 1.0; };
  const bool gear_ok = gear == Gear::kReverse || gear == Gear::kNeutral || gear == Gear::kForward;
  return ok(throttle) && ok(brake_l) && ok(brake_r) && gear_ok;
}

double Path::length() const {
  double len = 0.0;
  for (size_t i = 1; i < points.size(); ++i) len += (points[i] - points[i - 1]).norm();
  return len;
}

}  // namespace vcm
