// The MPC's options file (config/controllers/mpc.yaml, with the calibration file and the
// fallback's rule.yaml it names). Checks: only vcm::ConfigError on a bad file; accepted options
// are valid.
#include <exception>

#include "fuzz_common.hpp"
#include "vcm/core/error.hpp"
#include "vcm/mpc/mpc_controller.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  vcm::fuzz::copy_config("calibration/tracked_15t.yaml");
  vcm::fuzz::copy_config("controllers/rule.yaml");
  const std::string path = vcm::fuzz::write_scratch("controllers/mpc.yaml", data, size);
  try {
    vcm::fuzz::require_valid(vcm::mpc::load_mpc_options(path), "MPC options");
  } catch (const vcm::ConfigError&) {
  } catch (const std::exception& e) {
    vcm::fuzz::unexpected(e);
  }
  return 0;
}
