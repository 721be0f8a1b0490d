#include "vcm/app/health_monitor.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>

#include "vcm/core/validate.hpp"
#include "vcm/core/yaml_config.hpp"

namespace vcm::app {
namespace {

void join(std::string* to, const std::string& what) {
  if (what.empty()) return;
  if (!to->empty()) *to += "; ";
  *to += what;
}

double factor_at(double temp, const HealthThreshold& th, double at_limit) {
  const double x = std::clamp((temp - th.derate_c) / (th.limit_c - th.derate_c), 0.0, 1.0);
  return 1.0 - (1.0 - at_limit) * x;
}

HealthThreshold threshold(double derate, double limit, double hyst, double speed_at_limit,
                          double throttle_at_limit) {
  HealthThreshold t;
  t.watched = true;
  t.derate_c = derate;
  t.limit_c = limit;
  t.hysteresis_c = hyst;
  t.speed_factor_at_limit = speed_at_limit;
  t.throttle_at_limit = throttle_at_limit;
  return t;
}

}  // namespace

const char* to_string(HealthLevel l) {
  switch (l) {
    case HealthLevel::kAbsent:
      return "absent";
    case HealthLevel::kOk:
      return "ok";
    case HealthLevel::kDerating:
      return "derating";
    case HealthLevel::kOver:
      return "over";
    case HealthLevel::kStale:
      return "stale";
  }
  return "invalid";
}

void HealthTable::validate() const {
  const check::Fields f("HealthTable");
  f.require(check::positive(stale_s), "stale_s", "must be > 0 s");
  f.require(check::in_range(stale_speed_factor, 1e-3, 1.0), "stale_speed_factor",
            "must be in (0, 1]");
  for (size_t i = 0; i < kHealthSensorCount; ++i) {
    const HealthThreshold& t = sensors[i];
    if (!t.watched) continue;
    const std::string k = to_string(static_cast<HealthSensor>(i));
    f.require(check::in_range(t.derate_c, -40.0, 1000.0), k + ".derate_c",
              "must be in [-40, 1000] deg C");
    f.require(check::finite(t.limit_c) && t.limit_c > t.derate_c, k + ".limit_c",
              "must be above derate_c");
    f.require(check::nonnegative(t.hysteresis_c) && t.hysteresis_c < t.limit_c - t.derate_c,
              k + ".hysteresis_c", "must be >= 0 and below limit_c - derate_c");
    f.require(!t.resume_c || (check::finite(*t.resume_c) && *t.resume_c < t.limit_c),
              k + ".resume_c", "must be below limit_c");
    f.require(check::in_range(t.speed_factor_at_limit, 1e-3, 1.0), k + ".speed_factor_at_limit",
              "must be in (0, 1]");
    f.require(check::in_range(t.throttle_at_limit, 1e-3, 1.0), k + ".throttle_at_limit",
              "must be in (0, 1]");
  }
}

HealthTable default_health_table() {
  HealthTable t;
  t[HealthSensor::kCoolant] = threshold(103.0, 110.0, 3.0, 0.4, 0.6);
  t[HealthSensor::kTransOil] = threshold(115.0, 125.0, 4.0, 0.3, 0.7);
  t[HealthSensor::kBrakeL] = threshold(250.0, 400.0, 20.0, 0.15, 1.0);
  t[HealthSensor::kBrakeR] = threshold(250.0, 400.0, 20.0, 0.15, 1.0);
  t[HealthSensor::kElectronics] = threshold(80.0, 90.0, 2.0, 0.6, 1.0);
  t[HealthSensor::kComputer] = threshold(90.0, 100.0, 3.0, 0.6, 1.0);
  return t;
}

HealthTable load_health_table(const std::string& path) {
  const YAML::Node root = load_yaml_file(path);
  YamlMap m(root, path, "");
  HealthTable t;
  m.get("derating", &t.derating);
  m.get("stale_s", &t.stale_s);
  m.get("stale_speed_factor", &t.stale_speed_factor);
  const YAML::Node sn = m.take_required("sensors");
  m.finish();
  YamlMap s(sn, path, "sensors");
  for (size_t i = 0; i < kHealthSensorCount; ++i) {
    const std::string name = to_string(static_cast<HealthSensor>(i));
    if (!s.has(name)) continue;
    const YAML::Node n = s.take(name);
    YamlMap e(n, path, "sensors." + name);
    HealthThreshold& th = t.sensors[i];
    th.watched = true;
    if (!e.has("derate_c") || !e.has("limit_c")) {
      throw ConfigError(yaml_where(n, path, "sensors." + name) +
                        ": needs derate_c and limit_c [deg C]");
    }
    e.get("derate_c", &th.derate_c);
    e.get("limit_c", &th.limit_c);
    e.get("hysteresis_c", &th.hysteresis_c);
    if (e.has("resume_c")) {
      double r = 0.0;
      e.get("resume_c", &r);
      th.resume_c = r;
    }
    e.get("speed_factor_at_limit", &th.speed_factor_at_limit);
    e.get("throttle_at_limit", &th.throttle_at_limit);
    e.finish();
    try {
      t.validate();
    } catch (const std::invalid_argument& ex) {
      // The message names "HealthTable.<sensor>.<field>": point at that key's line.
      std::string what = ex.what();
      const std::string prefix = "HealthTable." + name + ".";
      if (what.rfind(prefix, 0) == 0) {
        const std::string field = what.substr(prefix.size(), what.find(':') - prefix.size());
        const YAML::Node fn = n[field];
        throw ConfigError(
            yaml_where(fn.IsDefined() ? fn : n, path, "sensors." + name + "." + field) +
            what.substr(what.find(':')));
      }
      throw ConfigError(path + ": " + what);
    }
  }
  s.finish();
  validate_from_yaml(t, root, path);
  return t;
}

HealthMonitor::HealthMonitor(const HealthTable& table) : table_(table) {
  table_.validate();
  play_.fill(std::numeric_limits<double>::quiet_NaN());
}

const HealthStatus& HealthMonitor::update(double t, const std::vector<HealthReading>& readings) {
  if (!std::isnan(last_t_) && st_.derated && t > last_t_) derating_s_ += t - last_t_;
  last_t_ = t;
  st_.event.clear();
  for (const HealthReading& r : readings) {
    for (size_t i = 0; i < kHealthSensorCount; ++i) {
      if (!std::isfinite(r.temp_c[i]) || !table_.sensors[i].watched) continue;
      st_.sensors[i].temp_c = r.temp_c[i];
      st_.sensors[i].seen_t = std::max(st_.sensors[i].seen_t, r.t);
    }
  }
  double speed = 1.0, throttle = 1.0;
  bool stop = false;
  std::string stop_reason;
  char buf[160];
  for (size_t i = 0; i < kHealthSensorCount; ++i) {
    const HealthThreshold& th = table_.sensors[i];
    HealthSensorStatus& s = st_.sensors[i];
    if (!th.watched || !std::isfinite(s.seen_t)) continue;
    const char* name = to_string(static_cast<HealthSensor>(i));
    const HealthLevel before = s.level;
    HealthLevel level;
    if (t - s.seen_t > table_.stale_s) {
      // Silent: derate; one that was past its limit when last heard stays stopped.
      if (before != HealthLevel::kStale) over_when_silent_[i] = before == HealthLevel::kOver;
      level = HealthLevel::kStale;
      s.speed_factor = table_.derating ? table_.stale_speed_factor : 1.0;
      s.throttle_ceiling = 1.0;
      if (before != HealthLevel::kStale) {
        std::snprintf(buf, sizeof buf, "health: %s not heard for %.1f s: speed limit x %.2f%s",
                      name, t - s.seen_t, s.speed_factor,
                      over_when_silent_[i] ? ", held (last heard past its limit)" : "");
        join(&st_.event, buf);
      }
      if (over_when_silent_[i]) {
        stop = true;
        std::snprintf(buf, sizeof buf, "%s not heard for %.1f s, last %.1f C past its limit %.1f C",
                      name, t - s.seen_t, s.temp_c, th.limit_c);
        join(&stop_reason, buf);
      }
    } else {
      // The play: the temperature the factors follow lags a fall by hysteresis_c.
      double& p = play_[i];
      if (std::isnan(p) || s.temp_c > p) p = s.temp_c;
      if (s.temp_c + th.hysteresis_c < p) p = s.temp_c + th.hysteresis_c;
      const bool was_over =
          before == HealthLevel::kOver || (before == HealthLevel::kStale && over_when_silent_[i]);
      over_when_silent_[i] = false;
      if (s.temp_c >= th.limit_c || (was_over && s.temp_c > th.resume())) {
        level = HealthLevel::kOver;
      } else if (p >= th.derate_c) {
        level = HealthLevel::kDerating;
      } else {
        level = HealthLevel::kOk;
      }
      s.speed_factor = table_.derating ? factor_at(p, th, th.speed_factor_at_limit) : 1.0;
      s.throttle_ceiling = table_.derating ? factor_at(p, th, th.throttle_at_limit) : 1.0;
      if (level != before) {
        if (level == HealthLevel::kOver && !was_over) {
          ++stops_;
          std::snprintf(buf, sizeof buf, "health: %s %.1f C at its limit %.1f C: stop", name,
                        s.temp_c, th.limit_c);
        } else if (level == HealthLevel::kOver) {
          std::snprintf(buf, sizeof buf, "health: %s heard again, %.1f C: still stopped", name,
                        s.temp_c);
        } else if (level == HealthLevel::kDerating) {
          std::snprintf(buf, sizeof buf, "health: %s %.1f C past %.1f C: derating%s", name,
                        s.temp_c, th.derate_c, table_.derating ? "" : " (switched off)");
        } else if (before == HealthLevel::kAbsent) {
          buf[0] = '\0';  // first reading, nothing to say
        } else {
          std::snprintf(buf, sizeof buf, "health: %s %.1f C: %s", name, s.temp_c,
                        level == HealthLevel::kOk ? "ok" : "derating");
        }
        join(&st_.event, buf);
      }
      if (level == HealthLevel::kOver) {
        stop = true;
        std::snprintf(buf, sizeof buf, "%s %.1f C past its limit %.1f C (resume at %.1f C)", name,
                      s.temp_c, th.limit_c, th.resume());
        join(&stop_reason, buf);
      }
    }
    s.level = level;
    speed = std::min(speed, s.speed_factor);
    throttle = std::min(throttle, s.throttle_ceiling);
  }
  st_.speed_factor = speed;
  st_.throttle_ceiling = throttle;
  st_.derated = speed < 1.0 || throttle < 1.0;
  st_.stop = stop;
  st_.stop_reason = stop ? "health: " + stop_reason : std::string();
  return st_;
}

std::optional<double> read_computer_temp_c(const std::string& root, std::string* why) {
  std::error_code ec;
  std::optional<double> hottest;
  int zones = 0;
  for (const auto& e : std::filesystem::directory_iterator(root, ec)) {
    if (e.path().filename().string().rfind("thermal_zone", 0) != 0) continue;
    ++zones;
    std::ifstream f(e.path() / "temp");
    long milli = 0;
    if (!(f >> milli)) continue;
    const double c = milli / 1000.0;
    if (std::isfinite(c) && c > -50.0 && c < 200.0 && (!hottest || c > *hottest)) hottest = c;
  }
  if (!hottest && why) {
    *why = ec           ? "not available: " + root + ": " + ec.message()
           : zones == 0 ? "not available: no thermal zone under " + root
                        : "not available: no readable temperature in the thermal zones of " + root;
  }
  return hottest;
}

std::string health_summary(const HealthStatus& s, std::string* state) {
  HealthLevel worst = HealthLevel::kOk;
  auto rank = [](HealthLevel l) {
    return l == HealthLevel::kOver       ? 3
           : l == HealthLevel::kStale    ? 2
           : l == HealthLevel::kDerating ? 1
                                         : 0;
  };
  for (const HealthSensorStatus& x : s.sensors) {
    if (rank(x.level) > rank(worst)) worst = x.level;
  }
  if (state) {
    *state = worst == HealthLevel::kOver ? "stop"
             : worst == HealthLevel::kOk ? "ok"
                                         : to_string(worst);
  }
  if (worst == HealthLevel::kOk) return "ok";
  std::string out = worst == HealthLevel::kOver ? "stop:" : std::string(to_string(worst)) + ":";
  char buf[64];
  for (size_t i = 0; i < kHealthSensorCount; ++i) {
    if (s.sensors[i].level != worst) continue;
    std::snprintf(buf, sizeof buf, " %s %.1f C", to_string(static_cast<HealthSensor>(i)),
                  s.sensors[i].temp_c);
    out += buf;
  }
  return out;
}

}  // namespace vcm::app
