#include "vcm/app/mission_file.hpp"

#include <cmath>
#include <iostream>

#include "default_scenario_yaml.hpp"
#include "vcm/core/error.hpp"
#include "vcm/core/units.hpp"
#include "vcm/core/yaml_config.hpp"

namespace vcm::app {

Behavior parse_behavior(const YAML::Node& n, const std::string& file, const std::string& path) {
  const std::string s = yaml_string(n, file, path);
  if (s == "waypoints") return Behavior::kWaypoints;
  if (s == "path") return Behavior::kPath;
  if (s == "point") return Behavior::kPoint;
  if (s == "teleguide") return Behavior::kTeleguide;
  throw ConfigError(yaml_where(n, file, path) + ": unknown behavior '" + s +
                    "' (expected waypoints, path, point or teleguide)");
}

namespace {

// The mission, start and world size of one document on top of *out; other keys skipped.
void apply(const YAML::Node& root, const std::string& file, MissionFile* out) {
  if (!root.IsDefined() || root.IsNull()) return;
  if (!root.IsMap()) throw ConfigError(yaml_where(root, file, "") + ": expected a mapping");
  if (const YAML::Node w = root["world"]; w.IsDefined() && w.IsMap()) {
    if (const YAML::Node sz = w["size_m"]; sz.IsDefined()) {
      const std::vector<double> v = yaml_doubles(sz, file, "world.size_m", 2);
      out->world_size_m = Vec2(v[0], v[1]);
    }
  }
  if (const YAML::Node sn = root["start"]; sn.IsDefined()) parse_start(sn, file, &out->start);
  if (const YAML::Node on = root["operator_station"]; on.IsDefined()) {
    out->station = parse_operator_station(on, file);
  }
  if (const YAML::Node mn = root["mission"]; mn.IsDefined()) {
    parse_mission(mn, file, &out->mission);
  }
}

}  // namespace

void parse_mission(const YAML::Node& node, const std::string& file, Mission* mi) {
  YamlMap m(node, file, "mission");
  if (YAML::Node n = m.take("behavior"); n.IsDefined()) {
    mi->behavior = parse_behavior(n, file, "mission.behavior");
  }
  if (YAML::Node n = m.take("waypoints"); n.IsDefined()) {
    mi->waypoints = yaml_points(n, file, "mission.waypoints");
  }
  if (YAML::Node n = m.take("speed_mps"); n.IsDefined()) {
    mi->speed_mps = yaml_double(n, file, "mission.speed_mps");
    if (mi->speed_mps <= 0.0) {
      throw ConfigError(yaml_where(n, file, "mission.speed_mps") + ": must be > 0");
    }
    if (mi->speed_mps > kSemiAutonomousSpeedLimit + 1e-9) {
      std::cerr << "vcm: warning: " << yaml_where(n, file, "mission.speed_mps") << ": "
                << mi->speed_mps << " m/s capped at the semi-autonomous limit of 20 km/h ("
                << kSemiAutonomousSpeedLimit << " m/s)\n";
      mi->speed_mps = kSemiAutonomousSpeedLimit;
    }
  }
  if (YAML::Node n = m.take("goal_tolerance_m"); n.IsDefined()) {
    mi->goal_tolerance_m = yaml_double(n, file, "mission.goal_tolerance_m");
    if (mi->goal_tolerance_m <= 0.0) {
      throw ConfigError(yaml_where(n, file, "mission.goal_tolerance_m") + ": must be > 0");
    }
  }
  if (YAML::Node hn = m.take("hints"); hn.IsDefined()) {
    if (!hn.IsSequence())
      throw ConfigError(yaml_where(hn, file, "mission.hints") + ": expected a list");
    mi->hints.clear();
    for (size_t i = 0; i < hn.size(); ++i) {
      const std::string p = "mission.hints[" + std::to_string(i) + "]";
      const std::vector<double> v = yaml_doubles(hn[i], file, p, 3);
      if (!(v[2] >= 0.0)) {
        throw ConfigError(yaml_where(hn[i], file, p) +
                          ": speed_mps must be >= 0 (tele-guidance never drives backwards)");
      }
      mi->hints.push_back({v[0], deg_to_rad(v[1]), v[2]});
    }
  }
  m.finish();
}

void parse_start(const YAML::Node& node, const std::string& file, Pose2* start) {
  YamlMap st(node, file, "start");
  st.get("x", &start->x);
  st.get("y", &start->y);
  if (YAML::Node y = st.take("yaw_deg"); y.IsDefined()) {
    start->yaw = wrap_angle(deg_to_rad(yaml_double(y, file, "start.yaw_deg")));
  }
  st.finish();
}

OperatorStation parse_operator_station(const YAML::Node& node, const std::string& file) {
  YamlMap m(node, file, "operator_station");
  OperatorStation st;
  m.get("x", &st.position.x());
  m.get("y", &st.position.y());
  m.get("video_range_m", &st.video_range_m);
  m.get("data_range_m", &st.data_range_m);
  m.finish();
  if (!(st.data_range_m > 0.0 && st.video_range_m > 0.0 && st.video_range_m <= st.data_range_m)) {
    throw ConfigError(yaml_where(node, file, "operator_station") +
                      ": needs 0 < video_range_m <= data_range_m");
  }
  return st;
}

namespace {
void require_targets(const Mission& m, const std::string& where) {
  if (m.behavior != Behavior::kTeleguide && m.waypoints.empty()) {
    throw ConfigError(where + ": mission.waypoints: behavior " +
                      std::string(to_string(m.behavior)) + " needs at least one waypoint");
  }
  if (m.behavior == Behavior::kTeleguide && m.hints.empty()) {
    throw ConfigError(where + ": mission.hints: behavior teleguide needs at least one hint");
  }
}
}  // namespace

Mission parse_operator_mission(const std::string& json_text) {
  const std::string name = "operator mission";
  Mission m;
  m.waypoints.clear();
  parse_mission(load_yaml_string(json_text, name), name, &m);
  require_targets(m, name);
  if (m.waypoints.size() > kMaxOperatorPoints || m.hints.size() > kMaxOperatorPoints) {
    throw ConfigError(name + ": more than " + std::to_string(kMaxOperatorPoints) +
                      " waypoints or hints");
  }
  try {
    m.validate();
  } catch (const std::invalid_argument& e) {
    throw ConfigError(name + ": " + e.what());
  }
  return m;
}

MissionFile load_mission_file(const std::string& path) {
  MissionFile mf;
  apply(load_yaml_string(kDefaultScenarioYaml, "config/scenarios/default.yaml"),
        "config/scenarios/default.yaml", &mf);
  apply(load_yaml_file(path), path, &mf);
  mf.source = path;
  require_targets(mf.mission, path);
  try {
    mf.mission.validate();
  } catch (const std::invalid_argument& e) {
    throw ConfigError(path + ": mission: " + e.what());
  }
  return mf;
}

}  // namespace vcm::app
