// The scenario file (DESIGN.md section 3): every key optional, missing ones from the default
// scenario, unknown keys rejected with file, line and key. Degrees and km/h only in keys that say
// so; everything here is SI after loading.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "vcm/core/mission.hpp"
#include "vcm/core/types.hpp"
#include "vcm/sim/payloads.hpp"
#include "vcm/sim/sensors.hpp"
#include "vcm/sim/thermal.hpp"
#include "vcm/sim/vehicle_params.hpp"
#include "vcm/sim/world.hpp"

namespace vcm::app {

// The mission types are core's (the behaviours in planning/ take them).
using ::vcm::Behavior;
using ::vcm::Hint;
using ::vcm::kSemiAutonomousSpeedLimit;
using ::vcm::Mission;

/// A driver's press of a pedal or lever (scenario key `driver.presses`; `vcm vehicle` feeds it to
/// the drive-by-wire unit, which counts it as an override above its threshold).
struct PedalPress {
  double t = 0.0;               ///< start [s]
  double duration_s = 0.0;      ///< held this long [s]
  std::string pedal = "brake";  ///< throttle | brake (both levers) | brake_l | brake_r
  double level = 1.0;           ///< [0, 1]
};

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
  /// Key `thermal.initial_c`: temperatures at the start (a vehicle that has been working); the
  /// others start warmed up at idle in world.ambient_c.
  sim::ThermalInitial thermal_initial;
  std::vector<PedalPress> driver_presses;           ///< `vcm vehicle` only
  std::optional<OperatorStation> operator_station;  ///< `vcm drive --ocu`: a simulated link
  /// The pan-tilt head and switched loads (key `payloads:`; none without it).
  std::optional<sim::PayloadsParams> payloads;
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
