// The estimator's tuning file (config/estimator/slip.yaml). Checks: only vcm::ConfigError on a
// bad file; accepted options are valid.
#include <exception>

#include "fuzz_common.hpp"
#include "vcm/core/error.hpp"
#include "vcm/estimation/estimator_config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = vcm::fuzz::write_scratch("estimator/slip.yaml", data, size);
  try {
    vcm::fuzz::require_valid(vcm::estimation::load_slip_estimator_options(path),
                             "estimator options");
  } catch (const vcm::ConfigError&) {
  } catch (const std::exception& e) {
    vcm::fuzz::unexpected(e);
  }
  return 0;
}
