#include "vcm/app/scenario.hpp"

#include <cmath>
#include <iostream>
#include <optional>
#include <stdexcept>
#include <utility>

#include "default_scenario_yaml.hpp"
#include "vcm/app/mission_file.hpp"
#include "vcm/core/units.hpp"
#include "vcm/core/yaml_config.hpp"

namespace vcm::app {
namespace {

FixKind parse_fix(const YAML::Node& n, const std::string& file, const std::string& path) {
  const std::string s = yaml_string(n, file, path);
  if (s == "rtk" || s == "rtk_fixed") return FixKind::kRtkFixed;
  if (s == "rtk_float") return FixKind::kRtkFloat;
  if (s == "dgps") return FixKind::kDgps;
  if (s == "gps") return FixKind::kGps;
  throw ConfigError(yaml_where(n, file, path) + ": unknown fix kind '" + s +
                    "' (expected rtk, rtk_float, dgps or gps)");
}

void check_soil(const YAML::Node& n, const std::string& file, const std::string& path,
                const std::string& soil) {
  try {
    (void)sim::soil_by_name(soil);
  } catch (const std::invalid_argument& e) {
    throw ConfigError(yaml_where(n, file, path) + ": " + e.what());
  }
}

void parse_world(const YAML::Node& node, const std::string& file, sim::WorldSpec* w) {
  YamlMap m(node, file, "world");
  if (YAML::Node n = m.take("size_m"); n.IsDefined()) {
    w->size_m = yaml_vec2(n, file, "world.size_m");
  }
  if (YAML::Node tn = m.take("terrain"); tn.IsDefined()) {
    YamlMap t(tn, file, "world.terrain");
    if (YAML::Node d = t.take("default"); d.IsDefined()) {
      w->default_soil = yaml_string(d, file, "world.terrain.default");
      check_soil(d, file, "world.terrain.default", w->default_soil);
    }
    if (YAML::Node rn = t.take("regions"); rn.IsDefined()) {
      if (!rn.IsSequence()) {
        throw ConfigError(yaml_where(rn, file, "world.terrain.regions") + ": expected a list");
      }
      w->regions.clear();
      for (size_t i = 0; i < rn.size(); ++i) {
        const std::string p = "world.terrain.regions[" + std::to_string(i) + "]";
        YamlMap r(rn[i], file, p);
        sim::SoilRegion reg;
        YAML::Node sn = r.take_required("soil");
        reg.soil = yaml_string(sn, file, p + ".soil");
        check_soil(sn, file, p + ".soil", reg.soil);
        YAML::Node pn = r.take_required("polygon");
        reg.polygon = yaml_points(pn, file, p + ".polygon");
        if (reg.polygon.size() < 3) {
          throw ConfigError(yaml_where(pn, file, p + ".polygon") +
                            ": a polygon needs at least 3 points");
        }
        r.finish();
        w->regions.push_back(std::move(reg));
      }
    }
    t.finish();
  }
  if (YAML::Node an = m.take("ambient_c"); an.IsDefined()) {
    w->ambient_c = yaml_double(an, file, "world.ambient_c");
    if (!(w->ambient_c >= -40.0 && w->ambient_c <= 65.0)) {
      throw ConfigError(yaml_where(an, file, "world.ambient_c") +
                        ": must be in [-40, 65] deg C (the vehicle is rated up to 65)");
    }
  }
  if (YAML::Node hn = m.take("hills"); hn.IsDefined()) {
    if (!hn.IsSequence())
      throw ConfigError(yaml_where(hn, file, "world.hills") + ": expected a list");
    w->hills.clear();
    for (size_t i = 0; i < hn.size(); ++i) {
      const std::string p = "world.hills[" + std::to_string(i) + "]";
      YamlMap h(hn[i], file, p);
      sim::Hill hill;
      hill.x = yaml_double(h.take_required("x"), file, p + ".x");
      hill.y = yaml_double(h.take_required("y"), file, p + ".y");
      hill.height_m = yaml_double(h.take_required("height_m"), file, p + ".height_m");
      YAML::Node rn = h.take_required("radius_m");
      hill.radius_m = yaml_double(rn, file, p + ".radius_m");
      if (hill.radius_m <= 0.0)
        throw ConfigError(yaml_where(rn, file, p + ".radius_m") + ": must be > 0");
      h.finish();
      w->hills.push_back(hill);
    }
  }
  if (YAML::Node on = m.take("obstacles"); on.IsDefined()) {
    if (!on.IsSequence()) {
      throw ConfigError(yaml_where(on, file, "world.obstacles") + ": expected a list");
    }
    w->circles.clear();
    w->polygons.clear();
    w->moving.clear();
    for (size_t i = 0; i < on.size(); ++i) {
      const std::string p = "world.obstacles[" + std::to_string(i) + "]";
      YamlMap o(on[i], file, p);
      if (o.has("path")) {  // moving
        sim::MovingObstacle mo;
        mo.path = yaml_points(o.take("path"), file, p + ".path");
        if (mo.path.empty())
          throw ConfigError(yaml_where(on[i], file, p + ".path") + ": empty path");
        o.get("radius_m", &mo.radius_m);
        o.get("speed_mps", &mo.speed_mps);
        o.get("loop", &mo.loop);
        if (mo.radius_m <= 0.0 || mo.speed_mps < 0.0) {
          throw ConfigError(yaml_where(on[i], file, p) +
                            ": radius_m must be > 0 and speed_mps >= 0");
        }
        o.finish();
        w->moving.push_back(std::move(mo));
      } else if (o.has("polygon")) {
        sim::PolygonObstacle po;
        YAML::Node pn = o.take("polygon");
        po.polygon = yaml_points(pn, file, p + ".polygon");
        if (po.polygon.size() < 3) {
          throw ConfigError(yaml_where(pn, file, p + ".polygon") +
                            ": a polygon needs at least 3 points");
        }
        o.finish();
        w->polygons.push_back(std::move(po));
      } else {
        sim::CircleObstacle c;
        c.center.x() = yaml_double(o.take_required("x"), file, p + ".x");
        c.center.y() = yaml_double(o.take_required("y"), file, p + ".y");
        YAML::Node rn = o.take_required("radius_m");
        c.radius_m = yaml_double(rn, file, p + ".radius_m");
        if (c.radius_m <= 0.0)
          throw ConfigError(yaml_where(rn, file, p + ".radius_m") + ": must be > 0");
        o.finish();
        w->circles.push_back(c);
      }
    }
  }
  m.finish();
}

// The error keys of sensors.gnss, each checked at its own line.
void parse_gnss_errors(YamlMap* g, const std::string& file, sim::GnssParams* p) {
  auto number = [&](const char* key, bool zero_ok, double* out) {
    YAML::Node n = g->take(key);
    if (!n.IsDefined()) return;
    const std::string path = std::string("sensors.gnss.") + key;
    const double v = yaml_double(n, file, path);
    if (!std::isfinite(v) || v < 0.0 || (!zero_ok && v == 0.0)) {
      throw ConfigError(yaml_where(n, file, path) + (zero_ok ? ": must be >= 0" : ": must be > 0"));
    }
    *out = v;
  };
  number("multipath_sigma_m", true, &p->multipath_sigma_m);
  number("multipath_tau_s", false, &p->multipath_tau_s);
  number("outlier_rate_per_h", true, &p->outlier_rate_per_h);
  number("outlier_m", true, &p->outlier_m);
  if (YAML::Node n = g->take("outlier_epochs"); n.IsDefined()) {
    const int v = yaml_int(n, file, "sensors.gnss.outlier_epochs");
    if (v < 1 || v > 100) {
      throw ConfigError(yaml_where(n, file, "sensors.gnss.outlier_epochs") +
                        ": must be in [1, 100]");
    }
    p->outlier_epochs = v;
  }
  if (YAML::Node n = g->take("reported_sigma_m"); n.IsDefined()) {
    if (n.IsScalar() && n.Scalar() == "truth") {
      p->reported_sigma_m.reset();
    } else {
      double v = 0.0;
      try {
        v = yaml_double(n, file, "sensors.gnss.reported_sigma_m");
      } catch (const ConfigError&) {
        throw ConfigError(yaml_where(n, file, "sensors.gnss.reported_sigma_m") +
                          ": expected a number > 0 [m] or 'truth'");
      }
      if (!(std::isfinite(v) && v > 0.0)) {
        throw ConfigError(yaml_where(n, file, "sensors.gnss.reported_sigma_m") +
                          ": must be > 0 (or 'truth')");
      }
      p->reported_sigma_m = v;
    }
  }
}

void parse_sensors(const YAML::Node& node, const std::string& file, Scenario* s) {
  YamlMap m(node, file, "sensors");
  if (YAML::Node gn = m.take("gnss"); gn.IsDefined()) {
    YamlMap g(gn, file, "sensors.gnss");
    g.get("rate_hz", &s->gnss.rate_hz);
    bool sigma_given = g.has("sigma_m");
    g.get("sigma_m", &s->gnss.sigma_m);
    if (YAML::Node f = g.take("fix"); f.IsDefined()) {
      s->gnss.fix = parse_fix(f, file, "sensors.gnss.fix");
      if (!sigma_given) s->gnss.sigma_m = sim::default_sigma_for_fix(s->gnss.fix);
    }
    // errors: ideal (white noise, the true sigma reported: the default) or honest (a real
    // receiver's errors for the fix, docs/PLANT.md); the keys below override either.
    std::string errors = "ideal";
    if (YAML::Node e = g.take("errors"); e.IsDefined()) {
      errors = e.IsScalar() ? e.Scalar() : std::string();
      if (errors != "ideal" && errors != "honest") {
        throw ConfigError(yaml_where(e, file, "sensors.gnss.errors") +
                          ": expected ideal or honest");
      }
    }
    if (errors == "honest") {
      const sim::GnssErrorDefaults d = sim::default_errors_for_fix(s->gnss.fix);
      s->gnss.multipath_sigma_m = d.multipath_sigma_m;
      s->gnss.multipath_tau_s = d.multipath_tau_s;
      s->gnss.reported_sigma_m = d.reported_sigma_m;
      s->gnss.outlier_rate_per_h = d.outlier_rate_per_h;
      s->gnss.outlier_m = d.outlier_m;
      s->gnss.outlier_epochs = d.outlier_epochs;
    }
    parse_gnss_errors(&g, file, &s->gnss);
    g.get("latency_s", &s->gnss.latency_s);
    if (YAML::Node on = g.take("outages"); on.IsDefined()) {
      if (!on.IsSequence()) {
        throw ConfigError(yaml_where(on, file, "sensors.gnss.outages") + ": expected a list");
      }
      s->gnss.outages.clear();
      for (size_t i = 0; i < on.size(); ++i) {
        const std::string p = "sensors.gnss.outages[" + std::to_string(i) + "]";
        const std::vector<double> v = yaml_doubles(on[i], file, p, 2);
        if (!(v[0] < v[1]))
          throw ConfigError(yaml_where(on[i], file, p) + ": expected [t0, t1] with t0 < t1");
        s->gnss.outages.emplace_back(v[0], v[1]);
      }
    }
    g.finish();
  }
  if (YAML::Node in = m.take("imu"); in.IsDefined()) {
    YamlMap i(in, file, "sensors.imu");
    static constexpr std::pair<const char*, double sim::ImuParams::*> kImuKeys[] = {
        {"rate_hz", &sim::ImuParams::rate_hz},
        {"gyro_noise_radps", &sim::ImuParams::gyro_noise_radps},
        {"gyro_bias_radps", &sim::ImuParams::gyro_bias_radps},
        {"gyro_bias_walk", &sim::ImuParams::gyro_bias_walk},
        {"gyro_scale_error", &sim::ImuParams::gyro_scale_error},
        {"gyro_vibration_per_mps", &sim::ImuParams::gyro_vibration_per_mps},
        {"accel_noise_mps2", &sim::ImuParams::accel_noise_mps2},
        {"accel_bias_mps2", &sim::ImuParams::accel_bias_mps2},
        {"accel_bias_walk", &sim::ImuParams::accel_bias_walk},
        {"accel_scale_error", &sim::ImuParams::accel_scale_error},
        {"accel_vibration_per_mps", &sim::ImuParams::accel_vibration_per_mps},
        {"attitude_noise_rad", &sim::ImuParams::attitude_noise_rad},
    };
    for (const auto& [key, field] : kImuKeys) i.get(key, &(s->imu.*field));
    i.get("six_axis", &s->imu.six_axis);
    i.finish();
  }
  if (YAML::Node en = m.take("encoders"); en.IsDefined()) {
    YamlMap e(en, file, "sensors.encoders");
    e.get("rate_hz", &s->encoders.rate_hz);
    e.get("counts_per_rev", &s->encoders.counts_per_rev);
    e.finish();
  }
  m.finish();
  auto check = [&](auto& params, const char* key) {
    try {
      params.validate();
    } catch (const std::invalid_argument& e) {
      throw ConfigError(yaml_where(node, file, std::string("sensors.") + key) + ": " + e.what());
    }
  };
  check(s->gnss, "gnss");
  check(s->imu, "imu");
  check(s->encoders, "encoders");
}

void parse_driver(const YAML::Node& node, const std::string& file, Scenario* s) {
  YamlMap m(node, file, "driver");
  if (YAML::Node pn = m.take("presses"); pn.IsDefined()) {
    if (!pn.IsSequence())
      throw ConfigError(yaml_where(pn, file, "driver.presses") + ": expected a list");
    s->driver_presses.clear();
    for (size_t i = 0; i < pn.size(); ++i) {
      const std::string p = "driver.presses[" + std::to_string(i) + "]";
      YamlMap pm(pn[i], file, p);
      PedalPress press;
      pm.get("t", &press.t);
      pm.get("duration_s", &press.duration_s);
      pm.get("pedal", &press.pedal);
      pm.get("level", &press.level);
      pm.finish();
      if (!(std::isfinite(press.t) && press.t >= 0.0))
        throw ConfigError(yaml_where(pn[i], file, p + ".t") + ": must be >= 0");
      if (!(std::isfinite(press.duration_s) && press.duration_s > 0.0))
        throw ConfigError(yaml_where(pn[i], file, p + ".duration_s") + ": must be > 0");
      if (!(press.level >= 0.0 && press.level <= 1.0))
        throw ConfigError(yaml_where(pn[i], file, p + ".level") + ": must be in [0, 1]");
      if (press.pedal != "throttle" && press.pedal != "brake" && press.pedal != "brake_l" &&
          press.pedal != "brake_r") {
        throw ConfigError(yaml_where(pn[i], file, p + ".pedal") + ": '" + press.pedal +
                          "': expected throttle|brake|brake_l|brake_r");
      }
      s->driver_presses.push_back(press);
    }
  }
  m.finish();
}

void parse_thermal(const YAML::Node& node, const std::string& file, sim::ThermalInitial* t) {
  YamlMap m(node, file, "thermal");
  if (YAML::Node in = m.take("initial_c"); in.IsDefined()) {
    YamlMap i(in, file, "thermal.initial_c");
    const std::pair<const char*, std::optional<double>*> keys[] = {
        {"coolant", &t->coolant_c},
        {"transmission_oil", &t->trans_oil_c},
        {"brake_l", &t->brake_l_c},
        {"brake_r", &t->brake_r_c},
        {"electronics", &t->electronics_c}};
    for (const auto& [key, dst] : keys) {
      if (YAML::Node v = i.take(key); v.IsDefined()) {
        const std::string p = std::string("thermal.initial_c.") + key;
        const double c = yaml_double(v, file, p);
        if (!(c >= -40.0 && c <= 400.0)) {
          throw ConfigError(yaml_where(v, file, p) + ": must be in [-40, 400] deg C");
        }
        *dst = c;
      }
    }
    i.finish();
  }
  m.finish();
}

// payloads: {pan_tilt: {...}, loads: [{name, current_a, limit_a, noise_a, trip_s, on, faults}]}
sim::PayloadsParams parse_payloads(const YAML::Node& node, const std::string& file) {
  YamlMap m(node, file, "payloads");
  sim::PayloadsParams p;
  if (YAML::Node hn = m.take("pan_tilt"); hn.IsDefined()) {
    YamlMap h(hn, file, "payloads.pan_tilt");
    h.get("fitted", &p.pan_tilt.fitted);
    h.get("pan_min_deg", &p.pan_tilt.pan_min_deg);
    h.get("pan_max_deg", &p.pan_tilt.pan_max_deg);
    h.get("tilt_min_deg", &p.pan_tilt.tilt_min_deg);
    h.get("tilt_max_deg", &p.pan_tilt.tilt_max_deg);
    h.get("max_rate_dps", &p.pan_tilt.max_rate_dps);
    h.get("time_constant_s", &p.pan_tilt.time_constant_s);
    h.get("pan_deg", &p.pan_tilt.pan_deg);
    h.get("tilt_deg", &p.pan_tilt.tilt_deg);
    h.finish();
    validate_from_yaml(p.pan_tilt, hn, file, "payloads.pan_tilt");
  }
  if (YAML::Node ln = m.take("loads"); ln.IsDefined()) {
    if (!ln.IsSequence()) {
      throw ConfigError(yaml_where(ln, file, "payloads.loads") + ": expected a list");
    }
    for (size_t i = 0; i < ln.size(); ++i) {
      const std::string path = "payloads.loads[" + std::to_string(i) + "]";
      YamlMap l(ln[i], file, path);
      sim::LoadParams lp;
      l.get("name", &lp.name);
      l.get("current_a", &lp.current_a);
      l.get("limit_a", &lp.limit_a);
      l.get("noise_a", &lp.noise_a);
      l.get("trip_s", &lp.trip_s);
      l.get("on", &lp.on);
      if (YAML::Node fn = l.take("faults"); fn.IsDefined()) {
        if (!fn.IsSequence()) {
          throw ConfigError(yaml_where(fn, file, path + ".faults") +
                            ": expected a list of [t0, t1, current_a]");
        }
        for (size_t k = 0; k < fn.size(); ++k) {
          const std::vector<double> v =
              yaml_doubles(fn[k], file, path + ".faults[" + std::to_string(k) + "]", 3);
          lp.faults.push_back({v[0], v[1], v[2]});
        }
      }
      l.finish();
      validate_from_yaml(lp, ln[i], file, path);
      p.loads.push_back(lp);
    }
  }
  m.finish();
  validate_from_yaml(p, node, file, "payloads");
  return p;
}

// Applies the YAML document on top of *s.
void apply(const YAML::Node& root, const std::string& file, Scenario* s) {
  if (!root.IsDefined() || root.IsNull()) return;
  YamlMap m(root, file, "");
  m.get("name", &s->name);
  if (YAML::Node n = m.take("seed"); n.IsDefined()) {
    const int seed = yaml_int(n, file, "seed");
    if (seed < 0) throw ConfigError(yaml_where(n, file, "seed") + ": must be >= 0");
    s->seed = static_cast<uint64_t>(seed);
  }
  if (YAML::Node n = m.take("duration_s"); n.IsDefined()) {
    s->duration_s = yaml_double(n, file, "duration_s");
    if (s->duration_s <= 0.0)
      throw ConfigError(yaml_where(n, file, "duration_s") + ": must be > 0");
  }
  if (YAML::Node n = m.take("control_rate_hz"); n.IsDefined()) {
    s->control_rate_hz = yaml_double(n, file, "control_rate_hz");
    if (!(s->control_rate_hz >= 1.0 && s->control_rate_hz <= 1000.0)) {
      throw ConfigError(yaml_where(n, file, "control_rate_hz") + ": must be in [1, 1000] Hz");
    }
  }
  if (YAML::Node vn = m.take("vehicle"); vn.IsDefined()) {
    if (vn.IsScalar()) {
      try {
        s->vehicle = sim::vehicle_preset(vn.Scalar());
      } catch (const std::invalid_argument& e) {
        throw ConfigError(yaml_where(vn, file, "vehicle") + ": " + e.what());
      }
    } else {
      s->vehicle = sim::vehicle_from_yaml(vn, file, "vehicle", sim::vehicle_preset("tracked_15t"));
    }
  }
  if (YAML::Node wn = m.take("world"); wn.IsDefined()) parse_world(wn, file, &s->world);
  if (YAML::Node sn = m.take("start"); sn.IsDefined()) parse_start(sn, file, &s->start);
  if (YAML::Node mn = m.take("mission"); mn.IsDefined()) parse_mission(mn, file, &s->mission);
  if (YAML::Node sn = m.take("sensors"); sn.IsDefined()) parse_sensors(sn, file, s);
  if (YAML::Node dn = m.take("driver"); dn.IsDefined()) parse_driver(dn, file, s);
  if (YAML::Node tn = m.take("thermal"); tn.IsDefined()) {
    parse_thermal(tn, file, &s->thermal_initial);
  }
  if (YAML::Node on = m.take("operator_station"); on.IsDefined()) {
    s->operator_station = parse_operator_station(on, file);
  }
  if (YAML::Node pn = m.take("payloads"); pn.IsDefined()) s->payloads = parse_payloads(pn, file);
  m.finish();
}

Scenario from_text(const std::string& text, const std::string& name, bool on_default) {
  Scenario s;
  if (on_default) s = default_scenario();
  apply(load_yaml_string(text, name), name, &s);
  s.source = name;
  s.validate();
  return s;
}

}  // namespace

void Scenario::validate() const {
  const std::string where = source.empty() ? std::string("scenario") : source;
  auto fail = [&](const std::string& what) { throw ConfigError(where + ": " + what); };
  if (!(world.size_m.x() > 0.0 && world.size_m.y() > 0.0)) fail("world.size_m must be > 0");
  auto inside = [&](const Vec2& p) {
    return p.x() >= 0.0 && p.y() >= 0.0 && p.x() <= world.size_m.x() && p.y() <= world.size_m.y();
  };
  if (!inside(Vec2(start.x, start.y))) fail("start lies outside the world (world.size_m)");
  const bool needs_waypoints = mission.behavior != Behavior::kTeleguide;
  if (needs_waypoints && mission.waypoints.empty()) {
    fail(std::string("mission.waypoints: behavior ") + to_string(mission.behavior) +
         " needs at least one waypoint");
  }
  for (size_t i = 0; i < mission.waypoints.size(); ++i) {
    if (!inside(mission.waypoints[i])) {
      fail("mission.waypoints[" + std::to_string(i) + "] lies outside the world (world.size_m)");
    }
  }
  if (mission.behavior == Behavior::kTeleguide && mission.hints.empty()) {
    fail("mission.hints: behavior teleguide needs at least one hint");
  }
  try {
    mission.validate();
  } catch (const std::invalid_argument& e) {
    fail(std::string("mission: ") + e.what());
  }
  try {
    vehicle.validate();
  } catch (const std::invalid_argument& e) {
    fail(std::string("vehicle: ") + e.what());
  }
}

Scenario default_scenario() {
  static const Scenario s = from_text(kDefaultScenarioYaml, "config/scenarios/default.yaml", false);
  return s;
}

Scenario load_scenario(const std::string& path) {
  const YAML::Node root = load_yaml_file(path);
  Scenario s = default_scenario();
  apply(root, path, &s);
  s.source = path;
  s.validate();
  return s;
}

Scenario load_scenario_string(const std::string& text, const std::string& name) {
  return from_text(text, name, true);
}

}  // namespace vcm::app
