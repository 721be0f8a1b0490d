#include "vcm/control/controller.hpp"

namespace vcm::control {

const char* to_string(ControlStatus s) {
  switch (s) {
    case ControlStatus::kOk:
      return "ok";
    case ControlStatus::kStopped:
      return "stopped";
    case ControlStatus::kSafeStop:
      return "safe_stop";
    case ControlStatus::kException:
      return "exception";
    case ControlStatus::kFallback:
      return "fallback";
  }
  return "?";
}

}  // namespace vcm::control
