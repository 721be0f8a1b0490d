// Grid map file formats (DESIGN.md section 3): ROS map_server YAML + PGM, MovingAI .map and .scen.
//
// Frames and units:
// - map_server: the map frame of the YAML (`origin` is the world pose of the lower-left pixel's
//   lower-left corner, metres; `resolution` in m/cell). Image row 0 is the TOP of the map, so the
//   readers flip rows: GridMap row r = image row (height - 1 - r), and row grows with y.
// - MovingAI: 1 cell = 1 m in the file's own coordinates, x = column, y = row (y grows DOWNWARDS
//   in the picture). GridMap origin (0, 0), resolution 1, GridMap row = MovingAI row, so cell
//   (c, r) covers [c, c+1) x [r, r+1) and (12.5, 30.5) is the centre of column 12, row 30.
//
// Every reader throws vcm::ConfigError on a missing or malformed file; the message reads
// "FILE:LINE: what was found; expected ...". Writers throw std::runtime_error when they cannot
// write.
#pragma once

#include <string>
#include <vector>

#include "vcm/core/grid_map.hpp"
#include "vcm/core/types.hpp"

namespace vcm::planning {

/// How map_server turns a pixel into occupancy (the YAML `mode` key; default trinary).
enum class MapServerMode { kTrinary, kScale, kRaw };

/// The YAML part of a map_server map.
struct MapServerInfo {
  std::string image;         ///< image path as written in the YAML (relative to the YAML)
  double resolution = 0.05;  ///< [m/cell]
  Pose2 origin;              ///< lower-left corner [m, m, rad]; yaw must be 0 to load
  bool negate = false;       ///< false: white (255) is free, black (0) is occupied
  double occupied_thresh = 0.65;
  double free_thresh = 0.196;
  MapServerMode mode = MapServerMode::kTrinary;
};

/// Reads a map_server YAML and its PGM image (P5 binary or P2 ASCII, maxval <= 255; comments
/// allowed). Occupancy p = (255 - v)/255 (v/255 with negate): p > occupied_thresh -> 100,
/// p < free_thresh -> 0, otherwise -1 unknown (trinary); `scale` keeps 1..99 in between; `raw`
/// takes the pixel value itself (0..100, larger -> unknown). Keys other than image, resolution,
/// origin, negate, occupied_thresh, free_thresh, mode are errors. A non-zero origin yaw is refused
/// (GridMap is axis-aligned). `info` receives the YAML values when not null.
GridMap load_map_server(const std::string& yaml_path, MapServerInfo* info = nullptr);

/// Writes `yaml_path` and a P5 PGM beside it (same stem, ".pgm"): free (0..49) -> 254,
/// occupied (>= 50) -> 0, unknown -> 205, with negate 0, occupied_thresh 0.65, free_thresh 0.196,
/// so that load_map_server() gives back the same cells (values reduced to 0 / 100 / -1).
void save_map_server(const GridMap& map, const std::string& yaml_path);

/// Reads a MovingAI .map (`type octile`, `height H`, `width W`, `map`, then H rows of W
/// characters). `.` `G` `S` -> free (0), `@` `O` `T` `W` -> occupied (100). CRLF line endings and a
/// missing final newline are accepted; trailing blank lines too.
GridMap load_movingai_map(const std::string& path);

/// One problem of a MovingAI .scen file. Cells are (column, row) of the .map.
struct ScenProblem {
  int line = 0;  ///< 1-based line in the .scen file
  int bucket = 0;
  std::string map;  ///< as written (a base name or a path)
  int map_width = 0;
  int map_height = 0;
  int start_x = 0;
  int start_y = 0;
  int goal_x = 0;
  int goal_y = 0;
  double optimal_length = 0.0;  ///< 8-connected, no corner cutting [cells = m]

  /// Cell centres in the map frame of load_movingai_map() [m].
  Vec2 start() const { return {start_x + 0.5, start_y + 0.5}; }
  Vec2 goal() const { return {goal_x + 0.5, goal_y + 0.5}; }
};

/// Reads a .scen file (`version 1` or `version 1.0`, then 9 tab-separated fields per line).
std::vector<ScenProblem> load_movingai_scen(const std::string& path);

/// By extension: ".yaml"/".yml" -> load_map_server, ".map" -> load_movingai_map; any other
/// extension is a ConfigError naming the valid ones.
GridMap load_map(const std::string& path);

}  // namespace vcm::planning
