// The mission of a scenario file, as `vcm drive --mission FILE` reads it: `mission:` and
// `start:` (the operator's alignment: the declared start pose seeds the estimator's heading and
// begins the mission polyline), with `world.size_m` as the extent of a perceived map; every other
// key belongs to the simulated vehicle and is not read here. Missing keys come from the default
// scenario (config/scenarios/default.yaml).
#pragma once

#include <string>

#include <yaml-cpp/yaml.h>

#include "vcm/core/mission.hpp"
#include "vcm/core/types.hpp"

namespace vcm::app {

struct MissionFile {
  Mission mission;
  Pose2 start;
  Vec2 world_size_m{400.0, 300.0};
  std::string source;
};

/// Throws ConfigError ("FILE:LINE:COL: key: what") on a missing file, bad YAML, an unknown key or
/// a bad value in `mission:` or `start:`, and on a mission that needs waypoints and has none.
MissionFile load_mission_file(const std::string& path);

/// The scenario's `mission:` and `start:` blocks on top of *out (shared with the scenario
/// loader). Throw ConfigError with file, line and key.
void parse_mission(const YAML::Node& node, const std::string& file, Mission* out);
void parse_start(const YAML::Node& node, const std::string& file, Pose2* out);

}  // namespace vcm::app
