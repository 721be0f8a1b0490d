// ROS map_server maps: the YAML, then a line "#PGM#", then the image's bytes (written beside the
// YAML as map.pgm, the name the seeds' `image:` gives). Checks: only vcm::ConfigError on a bad
// map; an accepted map has cells of 0, 100 or -1 in trinary mode, and once saved reads back
// with the same size, resolution, origin and cells (reduced to free, occupied, unknown).
#include <exception>
#include <string>

#include "fuzz_common.hpp"
#include "vcm/core/error.hpp"
#include "vcm/planning/map_io.hpp"

namespace {

using vcm::fuzz::require;

int8_t reduced(int8_t v) {
  return v < 0 ? -1 : (v >= 50 ? 100 : 0);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string in(reinterpret_cast<const char*>(data), size);
  const std::string sep = "\n#PGM#\n";
  const size_t cut = in.find(sep);
  const std::string yaml = in.substr(0, cut);
  const std::string pgm = cut == std::string::npos ? "" : in.substr(cut + sep.size());
  vcm::fuzz::write_scratch("map.pgm", pgm);
  const std::string path = vcm::fuzz::write_scratch("map.yaml", yaml);
  vcm::GridMap map;
  vcm::planning::MapServerInfo info;
  try {
    map = vcm::planning::load_map_server(path, &info);
  } catch (const vcm::ConfigError&) {
    return 0;
  } catch (const std::exception& e) {
    vcm::fuzz::unexpected(e);
  }
  try {
    require(!map.empty() && map.cells().size() == static_cast<size_t>(map.width()) *
                                                      static_cast<size_t>(map.height()),
            "an accepted map has width x height cells");
    for (const int8_t v : map.cells()) {
      require(v >= -1 && v <= 100, "cells in [-1, 100]");
      if (info.mode == vcm::planning::MapServerMode::kTrinary) {
        require(v == 0 || v == 100 || v == -1, "trinary cells are 0, 100 or -1");
      }
    }
    const std::string out = (vcm::fuzz::scratch_dir() / "saved.yaml").string();
    vcm::planning::save_map_server(map, out);
    const vcm::GridMap back = vcm::planning::load_map_server(out);
    require(back.width() == map.width() && back.height() == map.height() &&
                back.resolution() == map.resolution() && back.origin() == map.origin(),
            "a saved map reads back with its geometry");
    for (size_t i = 0; i < map.cells().size(); ++i) {
      require(back.cells()[i] == reduced(map.cells()[i]), "a saved map reads back its cells");
    }
  } catch (const std::exception& e) {
    vcm::fuzz::unexpected(e);
  }
  return 0;
}
