// The rule-based controller's options file (config/controllers/rule.yaml and the calibration
// file it names). Checks: only vcm::ConfigError on a bad file; accepted options are valid.
#include <exception>

#include "fuzz_common.hpp"
#include "vcm/control/rule_controller.hpp"
#include "vcm/core/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  vcm::fuzz::copy_config("calibration/tracked_15t.yaml");
  const std::string path = vcm::fuzz::write_scratch("controllers/rule.yaml", data, size);
  try {
    vcm::fuzz::require_valid(vcm::control::load_rule_options(path), "rule options");
  } catch (const vcm::ConfigError&) {
  } catch (const std::exception& e) {
    vcm::fuzz::unexpected(e);
  }
  return 0;
}
