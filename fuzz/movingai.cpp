// MovingAI benchmark files: the input as a .map and as a .scen. Checks: only vcm::ConfigError on
// a bad file; an accepted map has cells of 0 or 100 only, origin (0, 0) and 1 m cells, and once
// saved as a map_server map reads back with the same cells; an accepted problem's cells lie
// within its map's size.
#include <exception>
#include <string>

#include "fuzz_common.hpp"
#include "vcm/core/error.hpp"
#include "vcm/planning/map_io.hpp"

using vcm::fuzz::require;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = vcm::fuzz::write_scratch("fuzz.map", data, size);
  try {
    const vcm::GridMap map = vcm::planning::load_movingai_map(path);
    require(!map.empty() && map.resolution() == 1.0 && map.origin() == vcm::Vec2(0.0, 0.0),
            "a MovingAI map has 1 m cells from (0, 0)");
    for (const int8_t v : map.cells()) require(v == 0 || v == 100, "cells free or occupied");
    const std::string out = (vcm::fuzz::scratch_dir() / "saved.yaml").string();
    vcm::planning::save_map_server(map, out);
    const vcm::GridMap back = vcm::planning::load_map_server(out);
    require(
        back.width() == map.width() && back.height() == map.height() && back.cells() == map.cells(),
        "a saved map reads back its cells");
  } catch (const vcm::ConfigError&) {
  } catch (const std::exception& e) {
    vcm::fuzz::unexpected(e);
  }
  try {
    for (const auto& p : vcm::planning::load_movingai_scen(path)) {
      require(p.start_x >= 0 && p.start_x < p.map_width && p.goal_x >= 0 &&
                  p.goal_x < p.map_width && p.start_y >= 0 && p.start_y < p.map_height &&
                  p.goal_y >= 0 && p.goal_y < p.map_height,
              "a problem's cells lie within its map");
    }
  } catch (const vcm::ConfigError&) {
  } catch (const std::exception& e) {
    vcm::fuzz::unexpected(e);
  }
  return 0;
}
