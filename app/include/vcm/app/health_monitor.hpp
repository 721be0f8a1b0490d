// The health monitor: the vehicle's temperatures against a table of thresholds, and what the
// supervisor and the speed governor do about them.
//
// Per sensor (engine coolant, transmission oil, each brake, the electronics box, the computer):
//   derating   from derate_c the mode's speed limit is scaled by a factor that falls linearly to
//              speed_factor_at_limit at limit_c, and the throttle by one that falls to
//              throttle_at_limit (less speed on a climb is less power, on a descent less brake
//              power). The factor follows the temperature with play: it falls as soon as the
//              temperature rises and comes back only once the temperature is hysteresis_c
//              lower than the one that set it, so the limit recovers with that hysteresis.
//   stop       at limit_c: a controlled stop (the supervisor's HOLD) with the reason, held until
//              the temperature is back at resume_c (default derate_c).
//   stale      a sensor heard once and then not for stale_s: the speed factor drops to
//              stale_speed_factor (not knowing the temperature, drive gently); it is not a stop,
//              unless the sensor was past its limit when it fell silent (then the stop holds
//              until it is heard again at resume_c or below).
// A sensor never heard is "absent": not watched (a computer without a thermal zone).
// With `derating: false` the factors stay 1 and only the stops remain.
// Units: deg C, s. Times on the vehicle's clock.
#pragma once

#include <array>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "vcm/core/sensor_messages.hpp"

namespace vcm::app {

struct HealthThreshold {
  bool watched = false;  ///< in the table
  double derate_c = 0.0;
  double limit_c = 0.0;
  double hysteresis_c = 2.0;
  std::optional<double> resume_c;      ///< after a stop; default derate_c
  double speed_factor_at_limit = 0.5;  ///< (0, 1]
  double throttle_at_limit = 1.0;      ///< (0, 1]; 1: the throttle is not derated
  double resume() const { return resume_c ? *resume_c : derate_c; }
};

struct HealthTable {
  bool derating = true;
  double stale_s = 5.0;
  double stale_speed_factor = 0.5;
  std::array<HealthThreshold, kHealthSensorCount> sensors;
  HealthThreshold& operator[](HealthSensor s) { return sensors[static_cast<size_t>(s)]; }
  const HealthThreshold& operator[](HealthSensor s) const {
    return sensors[static_cast<size_t>(s)];
  }
  /// Throws std::invalid_argument naming the sensor and the field ("HealthTable.coolant.limit_c:
  /// must be above derate_c").
  void validate() const;
};

/// The tracked_15t table (the same as config/health/tracked_15t.yaml).
HealthTable default_health_table();

/// Reads a table (keys: derating, stale_s, stale_speed_factor, sensors: {NAME: {derate_c,
/// limit_c, hysteresis_c, resume_c, speed_factor_at_limit, throttle_at_limit}}); sensors not
/// named are not watched. Throws ConfigError "FILE:LINE:COL: key: what" on a bad file.
HealthTable load_health_table(const std::string& path);

enum class HealthLevel { kAbsent, kOk, kDerating, kOver, kStale };
/// "absent", "ok", "derating", "over", "stale".
const char* to_string(HealthLevel l);

struct HealthSensorStatus {
  HealthLevel level = HealthLevel::kAbsent;
  double temp_c = std::numeric_limits<double>::quiet_NaN();  ///< newest reading
  double seen_t = -std::numeric_limits<double>::infinity();  ///< when it was read [s]
  double speed_factor = 1.0;
  double throttle_ceiling = 1.0;
};

struct HealthStatus {
  double speed_factor = 1.0;      ///< on the mode's speed limit, (0, 1]
  double throttle_ceiling = 1.0;  ///< the largest throttle allowed, (0, 1]
  bool derated = false;           ///< a factor below 1
  bool stop = false;              ///< a temperature at its limit: hold
  std::string stop_reason;        ///< which and how hot
  std::string event;              ///< this update's changes of level, "; "-joined
  std::array<HealthSensorStatus, kHealthSensorCount> sensors;
  const HealthSensorStatus& operator[](HealthSensor s) const {
    return sensors[static_cast<size_t>(s)];
  }
};

class HealthMonitor {
 public:
  /// Throws std::invalid_argument on a bad table.
  explicit HealthMonitor(const HealthTable& table = default_health_table());
  /// The readings that arrived by t (t non-decreasing); non-finite temperatures are skipped.
  const HealthStatus& update(double t, const std::vector<HealthReading>& readings);
  const HealthStatus& status() const { return st_; }
  const HealthTable& table() const { return table_; }
  /// Time spent derated so far [s], and the stops made.
  double derating_s() const { return derating_s_; }
  int stops() const { return stops_; }

 private:
  HealthTable table_;
  HealthStatus st_;
  std::array<double, kHealthSensorCount> play_;              ///< the temperature the factor follows
  std::array<bool, kHealthSensorCount> over_when_silent_{};  ///< went stale while past its limit
  double last_t_ = std::numeric_limits<double>::quiet_NaN();
  double derating_s_ = 0.0;
  int stops_ = 0;
};

/// The computer's own temperature where Linux shows it: the hottest of
/// ROOT/thermal_zone*/temp (millidegrees C). nullopt with the reason in *why when there is none.
/// Never throws.
std::optional<double> read_computer_temp_c(const std::string& root = "/sys/class/thermal",
                                           std::string* why = nullptr);

/// One line for an operator: "ok", or the level and the sensors at it ("derating:
/// transmission_oil 118.2 C"); the level ("ok", "derating", "stale", "stop") into *state.
std::string health_summary(const HealthStatus& s, std::string* state);

}  // namespace vcm::app
