// The scenario file (DESIGN.md section 3): every key optional, missing ones from the default
// scenario, unknown keys rejected with file, line and key. Degrees and km/h only in keys that say
// so; everything here is SI after loading.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "vcm/core/types.hpp"
#include "vcm/sim/sensors.hpp"
#include "vcm/sim/vehicle_params.hpp"
#include "vcm/sim/world.hpp"

namespace vcm::app {

enum class Behavior { kWaypoints, kPath, kPoint, kTeleguide };
const char* to_string(Behavior b);

/// One tele-guidance hint: from time t on, hold heading and speed.
struct Hint {
  double t = 0.0;
  double heading = 0.0;  ///< [rad] (yaw convention; the file gives heading_deg)
  double speed_mps = 0.0;
};

struct Mission {
  Behavior behavior = Behavior::kWaypoints;
  std::vector<Vec2> waypoints;
  double speed_mps = 5.0;  ///< capped at kSemiAutonomousSpeedLimit
  double goal_tolerance_m = 2.0;
  std::vector<Hint> hints;
};

/// 20 km/h, the semi-autonomous speed limit.
constexpr double kSemiAutonomousSpeedLimit = 20.0 / 3.6;

struct Scenario {
  std::string name = "default";
  uint64_t seed = 1;
  double duration_s = 600.0;
  double control_rate_hz = 20.0;  ///< rate of the control loop (extension of the schema)
  sim::VehicleParams vehicle;     ///< preset tracked_15t plus overrides
  sim::WorldSpec world;
  Pose2 start;
  Mission mission;
  sim::EncoderParams encoders;
  sim::GnssParams gnss;
  sim::ImuParams imu;
  std::string source;  ///< file it came from ("built-in" for the default)

  /// Throws ConfigError naming the first inconsistent field (e.g. a waypoint outside the world).
  void validate() const;
};

/// The built-in default scenario (the same as config/scenarios/default.yaml).
Scenario default_scenario();

/// Loads a scenario file on top of the default. Throws ConfigError ("FILE:LINE:COL: key: what")
/// on a missing file, a syntax error, an unknown key, a wrong type or an invalid value.
Scenario load_scenario(const std::string& path);
/// Same, from YAML text; `name` stands for the file in messages.
Scenario load_scenario_string(const std::string& text, const std::string& name);

}  // namespace vcm::app
