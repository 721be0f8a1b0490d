// Scenario files (config/scenarios/*.yaml), as `vcm sim` loads them and as `vcm drive --mission`
// reads their mission. Checks: only vcm::ConfigError on a bad file; an accepted scenario is
// valid; a file accepted as a scenario is accepted as a mission file, with the same mission.
#include <exception>
#include <string>

#include "fuzz_common.hpp"
#include "vcm/app/mission_file.hpp"
#include "vcm/app/scenario.hpp"
#include "vcm/core/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  bool scenario_ok = false;
  vcm::app::Scenario s;
  try {
    s = vcm::app::load_scenario_string(text, "fuzz.yaml");
    scenario_ok = true;
    vcm::fuzz::require_valid(s, "scenario");
  } catch (const vcm::ConfigError&) {
  } catch (const std::exception& e) {
    vcm::fuzz::unexpected(e);
  }
  try {
    const std::string path = vcm::fuzz::write_scratch("scenario.yaml", data, size);
    const vcm::app::MissionFile m = vcm::app::load_mission_file(path);
    vcm::fuzz::require_valid(m.mission, "mission");
    if (scenario_ok) {
      vcm::fuzz::require(
          m.mission.waypoints == s.mission.waypoints && m.mission.behavior == s.mission.behavior,
          "the mission file reads the scenario's mission");
    }
  } catch (const vcm::ConfigError&) {
    vcm::fuzz::require(!scenario_ok, "a valid scenario is a valid mission file");
  } catch (const std::exception& e) {
    vcm::fuzz::unexpected(e);
  }
  return 0;
}
