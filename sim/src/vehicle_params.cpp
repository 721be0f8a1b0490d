// VehicleParams: validation, the tracked_15t preset and YAML overrides. Values: docs/PLANT.md.
#include "vcm/sim/vehicle_params.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

#include "vcm/core/yaml_config.hpp"

namespace vcm::sim {
namespace {

enum class Range { kPositive, kNonNegative, kFraction };  // > 0, >= 0, [0, 1)

struct Field {
  const char* name;
  double VehicleParams::*member;
  Range range;
};

// Every numeric field, in declaration order: the one table that validate() and the YAML reader
// share, so that a new field cannot be forgotten in one of them.
constexpr Field kFields[] = {
    {"mass_kg", &VehicleParams::mass_kg, Range::kPositive},
    {"yaw_inertia", &VehicleParams::yaw_inertia, Range::kPositive},
    {"length_m", &VehicleParams::length_m, Range::kPositive},
    {"width_m", &VehicleParams::width_m, Range::kPositive},
    {"cg_height_m", &VehicleParams::cg_height_m, Range::kNonNegative},
    {"track_gauge_m", &VehicleParams::track_gauge_m, Range::kPositive},
    {"track_width_m", &VehicleParams::track_width_m, Range::kPositive},
    {"contact_length_m", &VehicleParams::contact_length_m, Range::kPositive},
    {"sprocket_radius_m", &VehicleParams::sprocket_radius_m, Range::kPositive},
    {"sprocket_inertia", &VehicleParams::sprocket_inertia, Range::kPositive},
    {"engine_power_w", &VehicleParams::engine_power_w, Range::kPositive},
    {"max_drive_torque_nm", &VehicleParams::max_drive_torque_nm, Range::kPositive},
    {"top_speed_mps", &VehicleParams::top_speed_mps, Range::kPositive},
    {"reverse_speed_mps", &VehicleParams::reverse_speed_mps, Range::kPositive},
    {"throttle_lag_s", &VehicleParams::throttle_lag_s, Range::kNonNegative},
    {"throttle_deadband", &VehicleParams::throttle_deadband, Range::kFraction},
    {"driveline_drag_nm_per_radps", &VehicleParams::driveline_drag_nm_per_radps,
     Range::kNonNegative},
    {"shift_max_speed_mps", &VehicleParams::shift_max_speed_mps, Range::kPositive},
    {"max_brake_torque_nm", &VehicleParams::max_brake_torque_nm, Range::kPositive},
    {"brake_lag_s", &VehicleParams::brake_lag_s, Range::kNonNegative},
    {"brake_deadband", &VehicleParams::brake_deadband, Range::kFraction},
    {"brake_hysteresis", &VehicleParams::brake_hysteresis, Range::kFraction},
    {"slip_min_speed_mps", &VehicleParams::slip_min_speed_mps, Range::kPositive},
    {"friction_min_speed_mps", &VehicleParams::friction_min_speed_mps, Range::kPositive},
    {"brake_min_speed_radps", &VehicleParams::brake_min_speed_radps, Range::kPositive},
};

[[noreturn]] void bad(const char* field, double value, const std::string& what) {
  std::ostringstream os;
  os << "VehicleParams." << field << " = " << value << ": " << what;
  throw std::invalid_argument(os.str());
}

}  // namespace

void VehicleParams::validate() const {
  if (name.empty()) throw std::invalid_argument("VehicleParams.name: must not be empty");
  for (const Field& f : kFields) {
    const double v = this->*f.member;
    if (!std::isfinite(v)) bad(f.name, v, "must be finite");
    switch (f.range) {
      case Range::kPositive:
        if (!(v > 0.0)) bad(f.name, v, "must be > 0");
        break;
      case Range::kNonNegative:
        if (!(v >= 0.0)) bad(f.name, v, "must be >= 0");
        break;
      case Range::kFraction:
        if (!(v >= 0.0 && v < 1.0)) bad(f.name, v, "must be in [0, 1)");
        break;
    }
  }
  // Geometry that the plant relies on.
  if (track_width_m >= track_gauge_m) {
    bad("track_width_m", track_width_m,
        "must be < track_gauge_m (" + std::to_string(track_gauge_m) + "), the tracks overlap");
  }
  if (contact_length_m > length_m) {
    bad("contact_length_m", contact_length_m,
        "must be <= length_m (" + std::to_string(length_m) + ")");
  }
  if (track_gauge_m + track_width_m > width_m + 1e-9) {
    bad("width_m", width_m,
        "must be >= track_gauge_m + track_width_m (" +
            std::to_string(track_gauge_m + track_width_m) + ")");
  }
}

VehicleParams vehicle_preset(const std::string& name) {
  if (name == "tracked_15t") {
    VehicleParams p;  // the in-class defaults are the tracked_15t preset
    p.name = "tracked_15t";
    return p;
  }
  throw std::invalid_argument("unknown vehicle preset '" + name + "'; valid presets: tracked_15t");
}

VehicleParams vehicle_from_yaml(const YAML::Node& node, const std::string& file,
                                const std::string& path, VehicleParams base) {
  YamlMap m(node, file, path);
  m.get("name", &base.name);
  for (const Field& f : kFields) m.get(f.name, &(base.*f.member));
  m.finish();
  try {
    base.validate();
  } catch (const std::invalid_argument& e) {
    // Point at the offending key when it came from this map, else at the map itself.
    const std::string what = e.what();
    for (const Field& f : kFields) {
      const std::string prefix = std::string("VehicleParams.") + f.name + " ";
      if (what.compare(0, prefix.size(), prefix) == 0 && node.IsMap() && node[f.name]) {
        throw ConfigError(yaml_where(node[f.name], file, m.child_path(f.name)) + ": " + what);
      }
    }
    throw ConfigError(yaml_where(node, file, path) + ": " + what);
  }
  return base;
}

}  // namespace vcm::sim
