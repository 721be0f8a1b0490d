#include "vcm/app/plan_command.hpp"

#include <cmath>
#include <fstream>
#include <sstream>
#include <vector>

#include <nlohmann/json.hpp>

#include "vcm/core/error.hpp"
#include "vcm/planning/map_io.hpp"
#include "vcm/planning/planner.hpp"
#include "vcm/sim/vehicle_params.hpp"

namespace vcm::app {
namespace {

struct PointArg {
  Pose2 pose;
  bool has_yaw = false;
};

PointArg parse_point(const std::string& flag, const std::string& text) {
  if (text.empty()) {
    throw ConfigError(flag + " is required (X,Y or X,Y,YAW_DEG in map coordinates)");
  }
  std::vector<double> v;
  std::stringstream ss(text);
  std::string tok;
  while (std::getline(ss, tok, ',')) {
    size_t pos = 0;
    double d = 0.0;
    try {
      d = std::stod(tok, &pos);
    } catch (const std::exception&) {
      pos = std::string::npos;
    }
    if (pos != tok.size() || !std::isfinite(d)) {
      throw ConfigError(flag + " '" + text + "': '" + tok + "' is not a number; expected X,Y or " +
                        "X,Y,YAW_DEG");
    }
    v.push_back(d);
  }
  if (!text.empty() && text.back() == ',') v.push_back(NAN);
  if (v.size() != 2 && v.size() != 3) {
    throw ConfigError(flag + " '" + text + "': expected X,Y or X,Y,YAW_DEG");
  }
  PointArg p;
  p.pose = {v[0], v[1], v.size() == 3 ? v[2] * M_PI / 180.0 : 0.0};
  p.has_yaw = v.size() == 3;
  return p;
}

}  // namespace

double default_robot_radius_m() {
  const sim::VehicleParams p = sim::vehicle_preset("tracked_15t");
  return 0.5 * std::hypot(p.length_m, p.width_m);
}

int run_plan_command(const PlanCommandOptions& o, std::ostream& out, std::ostream& err) {
  if (o.map.empty()) throw ConfigError("--map is required");
  const PointArg start = parse_point("--start", o.start);
  const PointArg goal = parse_point("--goal", o.goal);
  const std::vector<std::string> valid = {"rrtconnect", "rrtstar", "informedrrtstar", "bitstar",
                                          "prmstar"};
  bool known = false;
  for (const auto& n : valid) known = known || n == o.planner;
  if (!known) {
    throw ConfigError("--planner '" + o.planner +
                      "': expected rrtconnect, rrtstar, informedrrtstar, bitstar or prmstar");
  }
  if (!(std::isfinite(o.time_s) && o.time_s > 0.0)) {
    throw ConfigError("--time " + std::to_string(o.time_s) + ": expected seconds > 0");
  }
  const double radius = o.radius_m ? *o.radius_m : default_robot_radius_m();
  if (!(std::isfinite(radius) && radius >= 0.0)) {
    throw ConfigError("--radius " + std::to_string(radius) + ": expected metres >= 0 (0 = point)");
  }
  const GridMap map = planning::load_map(o.map);
  planning::CollisionOptions copt;
  copt.robot_radius_m = radius;
  const planning::GridCollisionChecker checker(map, copt);
  planning::PlannerOptions popt;
  popt.planner = o.planner;
  popt.time_limit_s = o.time_s;
  const planning::PlanResult r = planning::plan(checker, start.pose, goal.pose, popt);

  if (!o.out.empty()) {
    std::ofstream f(o.out, std::ios::binary);
    if (!f) throw ConfigError(o.out + ": cannot open for writing (--out)");
    const bool yaw = start.has_yaw || goal.has_yaw;
    f << (yaw ? "x,y,yaw\n" : "x,y\n");
    f.precision(10);
    if (r.solved()) {
      for (const Pose2& p : r.poses) {
        f << p.x << "," << p.y;
        if (yaw) f << "," << p.yaw;
        f << "\n";
      }
    }
    if (!f) throw std::runtime_error(o.out + ": write failed");
  }
  nlohmann::ordered_json j;
  j["solved"] = r.solved();
  j["planner"] = o.planner;
  if (r.solved()) {
    j["length_m"] = r.length_m;
  } else {
    j["length_m"] = nullptr;
  }
  j["time_ms"] = r.time_ms;
  out << j.dump() << "\n";
  err << "vcm plan: " << planning::to_string(r.status) << ": " << r.message << "\n";
  return 0;
}

}  // namespace vcm::app
