#include "vcm/app/stall_log.hpp"

#include <cmath>
#include <stdexcept>

namespace vcm::app {

StallLog::StallLog(double threshold_ms) : threshold_ms_(threshold_ms) {
  if (!(std::isfinite(threshold_ms) && threshold_ms > 0.0)) {
    throw std::invalid_argument("StallLog: threshold_ms must be > 0 ms");
  }
  kept_.reserve(kMaxKept);
}

}  // namespace vcm::app
