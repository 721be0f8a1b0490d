// The estimator interface: sensor messages in, a VehicleState estimate out. Implementations never
// see the simulator; they get what a real vehicle's drivers give them.
#pragma once

#include <string>

#include "vcm/core/sensor_messages.hpp"
#include "vcm/core/types.hpp"

namespace vcm::estimation {

enum class EstimatorStatus {
  kUninitialised,  ///< no estimate yet (waiting for a first fix)
  kOk,
  kDegraded,  ///< usable but a sensor is stale (e.g. GNSS outage): dead reckoning
  kLost       ///< unusable: the runtime stops the vehicle
};
const char* to_string(EstimatorStatus s);

class Estimator {
 public:
  virtual ~Estimator() = default;
  virtual std::string name() const = 0;
  /// Measurements, in any order of arrival; each carries its own time of validity.
  virtual void add(const EncoderReading& m) = 0;
  virtual void add(const GnssFix& m) = 0;
  virtual void add(const ImuReading& m) = 0;
  /// Brings the estimate to time t [s] (predicts with the model, applies queued measurements).
  virtual void update(double t) = 0;
  virtual VehicleState estimate() const = 0;
  virtual EstimatorStatus status() const = 0;
  /// Human-readable reason for the current status (empty when kOk).
  virtual std::string status_reason() const { return {}; }
  virtual void reset() = 0;
};

}  // namespace vcm::estimation
