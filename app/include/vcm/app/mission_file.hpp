// The mission of a scenario file, as `vcm drive --mission FILE` reads it: `mission:` and
// `start:` (the operator's alignment: the declared start pose seeds the estimator's heading and
// begins the mission polyline), with `world.size_m` as the extent of a perceived map; every other
// key belongs to the simulated vehicle and is not read here. Missing keys come from the default
// scenario (config/scenarios/default.yaml).
#pragma once

#include <optional>
#include <string>

#include <yaml-cpp/yaml.h>

#include "vcm/core/mission.hpp"
#include "vcm/core/types.hpp"

namespace vcm::app {

struct MissionFile {
  Mission mission;
  Pose2 start;
  Vec2 world_size_m{400.0, 300.0};
  std::optional<OperatorStation> station;  ///< operator_station: a simulated operator link
  std::string source;
};

/// Throws ConfigError ("FILE:LINE:COL: key: what") on a missing file, bad YAML, an unknown key or
/// a bad value in `mission:` or `start:`, and on a mission that needs waypoints and has none.
MissionFile load_mission_file(const std::string& path);

/// The scenario's `mission:` and `start:` blocks on top of *out (shared with the scenario
/// loader). Throw ConfigError with file, line and key.
void parse_mission(const YAML::Node& node, const std::string& file, Mission* out);
void parse_start(const YAML::Node& node, const std::string& file, Pose2* out);
/// A behaviour's name (waypoints, path, point, teleguide). Throws ConfigError with file, line
/// and key on another.
Behavior parse_behavior(const YAML::Node& n, const std::string& file, const std::string& path);
/// operator_station: {x, y, video_range_m, data_range_m}.
OperatorStation parse_operator_station(const YAML::Node& node, const std::string& file);

/// The most waypoints (or hints) an operator's mission may have.
constexpr size_t kMaxOperatorPoints = 1000;

/// A mission the operator sent (JSON text of the scenario's mission keys) on top of the
/// default Mission. Throws ConfigError naming the key ("operator mission:1:2: mission.waypoints:
/// ...") and, as load_mission_file, a mission that needs waypoints or hints and has none.
Mission parse_operator_mission(const std::string& json_text);

}  // namespace vcm::app
