// The PID baseline's options file (config/controllers/pid.yaml and the calibration
// file it names). Checks: only vcm::ConfigError on a bad file; accepted options are valid.
#include <exception>

#include "fuzz_common.hpp"
#include "vcm/control/pid_controller.hpp"
#include "vcm/core/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  vcm::fuzz::copy_config("calibration/tracked_15t.yaml");
  const std::string path = vcm::fuzz::write_scratch("controllers/pid.yaml", data, size);
  try {
    vcm::fuzz::require_valid(vcm::control::load_pid_options(path), "PID options");
  } catch (const vcm::ConfigError&) {
  } catch (const std::exception& e) {
    vcm::fuzz::unexpected(e);
  }
  return 0;
}
