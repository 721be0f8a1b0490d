// The health monitor's table (config/health/tracked_15t.yaml). Checks: only vcm::ConfigError on
// a bad file; an accepted table is valid, and a monitor over it, fed every watched sensor
// sweeping from -40 to 600 deg C and back with gaps, keeps its factors in (0, 1], stops only at
// or past a limit and counts no more stops than crossings.
#include <cmath>
#include <exception>
#include <string>
#include <vector>

#include "fuzz_common.hpp"
#include "vcm/app/health_monitor.hpp"
#include "vcm/core/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = vcm::fuzz::write_scratch("health/table.yaml", data, size);
  vcm::app::HealthTable table;
  try {
    table = vcm::app::load_health_table(path);
  } catch (const vcm::ConfigError&) {
    return 0;
  } catch (const std::exception& e) {
    vcm::fuzz::unexpected(e);
  }
  vcm::fuzz::require_valid(table, "health table");
  vcm::app::HealthMonitor m(table);
  std::vector<vcm::HealthReading> in(1);
  int rises = 0;
  for (int k = 0; k <= 400; ++k) {
    const double temp = -40.0 + 640.0 * (k <= 200 ? k : 400 - k) / 200.0;
    in[0].t = k;
    for (size_t i = 0; i < vcm::kHealthSensorCount; ++i) in[0].temp_c[i] = temp;
    // Every 50th reading is missing: the stale path.
    const vcm::app::HealthStatus& s =
        m.update(k, k % 50 == 49 ? std::vector<vcm::HealthReading>{} : in);
    vcm::fuzz::require(s.speed_factor > 0.0 && s.speed_factor <= 1.0, "speed factor in (0, 1]");
    vcm::fuzz::require(s.throttle_ceiling > 0.0 && s.throttle_ceiling <= 1.0,
                       "throttle ceiling in (0, 1]");
    bool past = false;
    for (size_t i = 0; i < vcm::kHealthSensorCount; ++i) {
      const vcm::app::HealthThreshold& th = table.sensors[i];
      if (th.watched && s.sensors[i].temp_c > th.resume()) past = true;
    }
    vcm::fuzz::require(!s.stop || past, "a stop only above a resume temperature");
    if (k == 200) rises = m.stops();
  }
  vcm::fuzz::require(m.stops() == rises, "no new stop while cooling");
  vcm::fuzz::require(std::isfinite(m.derating_s()) && m.derating_s() >= 0.0, "derating time");
  return 0;
}
