// `vcm plan` (DESIGN.md section 3): plan one path on a grid map file and report it.
#pragma once

#include <optional>
#include <ostream>
#include <string>

namespace vcm::app {

struct PlanCommandOptions {
  std::string map;    ///< .yaml/.yml (ROS map_server) or .map (MovingAI)
  std::string start;  ///< "X,Y" or "X,Y,YAW_DEG" in map coordinates [m, m, deg]; required
  std::string goal;   ///< as start; required
  std::string planner = "rrtconnect";
  double time_s = 1.0;             ///< wall-time budget [s]
  std::optional<double> radius_m;  ///< robot radius [m]; default default_robot_radius_m()
  std::string out;                 ///< CSV path (x,y or x,y,yaw); empty: no file
};

/// The tracked_15t preset's circumscribed radius, hypot(length_m, width_m) / 2 [m].
double default_robot_radius_m();

/// Loads the map, plans, writes the CSV (header only when not solved) and prints one JSON line
/// {"solved", "planner", "length_m" (null when not solved), "time_ms"} on `out`, and a line with
/// the status and message on `err`. Returns 0 (also when not solved). Throws vcm::ConfigError on
/// bad arguments or map files (the message names the flag, or the file and line).
int run_plan_command(const PlanCommandOptions& options, std::ostream& out, std::ostream& err);

}  // namespace vcm::app
