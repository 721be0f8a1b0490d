#include "vcm/estimation/estimator.hpp"

namespace vcm::estimation {

const char* to_string(EstimatorStatus s) {
  switch (s) {
    case EstimatorStatus::kUninitialised:
      return "uninitialised";
    case EstimatorStatus::kOk:
      return "ok";
    case EstimatorStatus::kDegraded:
      return "degraded";
    case EstimatorStatus::kLost:
      return "lost";
  }
  return "?";
}

}  // namespace vcm::estimation
