// Vehicle files: the runtime's description (config/vehicles/NAME.yaml) and the same bytes as the
// simulator's parameter overrides (a scenario's `vehicle:` map). Checks: only vcm::ConfigError
// on a bad file; an accepted description is valid.
#include <exception>

#include "fuzz_common.hpp"
#include "vcm/app/vehicle.hpp"
#include "vcm/core/error.hpp"
#include "vcm/core/yaml_config.hpp"
#include "vcm/sim/vehicle_params.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = vcm::fuzz::write_scratch("vehicles/tracked_15t.yaml", data, size);
  try {
    vcm::fuzz::require_valid(vcm::app::load_vehicle_description(path), "vehicle description");
  } catch (const vcm::ConfigError&) {
  } catch (const std::exception& e) {
    vcm::fuzz::unexpected(e);
  }
  try {
    const YAML::Node node = vcm::load_yaml_file(path);
    vcm::sim::vehicle_from_yaml(node, path, "vehicle", vcm::sim::vehicle_preset("tracked_15t"));
  } catch (const vcm::ConfigError&) {
  } catch (const std::exception& e) {
    vcm::fuzz::unexpected(e);
  }
  return 0;
}
