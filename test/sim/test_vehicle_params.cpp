// VehicleParams: validation naming the field, the preset, YAML overrides with file and line.
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

#include "vcm/core/error.hpp"
#include "vcm/core/yaml_config.hpp"
#include "vcm/sim/vehicle_params.hpp"

namespace vcm::sim {
namespace {

struct NumericField {
  const char* name;
  double VehicleParams::*member;
  bool zero_ok;   // 0 is a valid value
  bool fraction;  // must be < 1
};

const NumericField kFields[] = {
    {"mass_kg", &VehicleParams::mass_kg, false, false},
    {"yaw_inertia", &VehicleParams::yaw_inertia, false, false},
    {"length_m", &VehicleParams::length_m, false, false},
    {"width_m", &VehicleParams::width_m, false, false},
    {"cg_height_m", &VehicleParams::cg_height_m, true, false},
    {"track_gauge_m", &VehicleParams::track_gauge_m, false, false},
    {"track_width_m", &VehicleParams::track_width_m, false, false},
    {"contact_length_m", &VehicleParams::contact_length_m, false, false},
    {"sprocket_radius_m", &VehicleParams::sprocket_radius_m, false, false},
    {"sprocket_inertia", &VehicleParams::sprocket_inertia, false, false},
    {"engine_power_w", &VehicleParams::engine_power_w, false, false},
    {"max_drive_torque_nm", &VehicleParams::max_drive_torque_nm, false, false},
    {"top_speed_mps", &VehicleParams::top_speed_mps, false, false},
    {"reverse_speed_mps", &VehicleParams::reverse_speed_mps, false, false},
    {"throttle_lag_s", &VehicleParams::throttle_lag_s, true, false},
    {"throttle_deadband", &VehicleParams::throttle_deadband, true, true},
    {"driveline_drag_nm_per_radps", &VehicleParams::driveline_drag_nm_per_radps, true, false},
    {"shift_max_speed_mps", &VehicleParams::shift_max_speed_mps, false, false},
    {"max_brake_torque_nm", &VehicleParams::max_brake_torque_nm, false, false},
    {"brake_lag_s", &VehicleParams::brake_lag_s, true, false},
    {"brake_deadband", &VehicleParams::brake_deadband, true, true},
    {"brake_hysteresis", &VehicleParams::brake_hysteresis, true, true},
    {"slip_min_speed_mps", &VehicleParams::slip_min_speed_mps, false, false},
    {"friction_min_speed_mps", &VehicleParams::friction_min_speed_mps, false, false},
    {"brake_min_speed_radps", &VehicleParams::brake_min_speed_radps, false, false},
};

std::string validate_message(const VehicleParams& p) {
  try {
    p.validate();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(VehicleParams, DefaultsAreTheValidPreset) {
  const VehicleParams p = vehicle_preset("tracked_15t");
  EXPECT_NO_THROW(p.validate());
  EXPECT_EQ(p.name, "tracked_15t");
  EXPECT_DOUBLE_EQ(p.mass_kg, 15000.0);
  EXPECT_DOUBLE_EQ(p.track_gauge_m, 2.5);
}

TEST(VehicleParams, UnknownPresetNamesTheValidOnes) {
  try {
    vehicle_preset("tracked_40t");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("tracked_15t"), std::string::npos);
  }
}

TEST(VehicleParams, ValidateRejectsEachBadFieldByName) {
  for (const NumericField& f : kFields) {
    SCOPED_TRACE(f.name);
    const std::vector<double> bad = {std::numeric_limits<double>::quiet_NaN(),
                                     std::numeric_limits<double>::infinity(), -1.0};
    for (double v : bad) {
      VehicleParams p;
      p.*f.member = v;
      const std::string msg = validate_message(p);
      EXPECT_NE(msg.find(std::string("VehicleParams.") + f.name), std::string::npos)
          << "value " << v << " gave '" << msg << "'";
    }
    VehicleParams zero;
    zero.*f.member = 0.0;
    if (f.zero_ok) {
      EXPECT_EQ(validate_message(zero), "");
    } else {
      EXPECT_NE(validate_message(zero).find(f.name), std::string::npos);
    }
    if (f.fraction) {
      VehicleParams one;
      one.*f.member = 1.0;
      EXPECT_NE(validate_message(one).find(f.name), std::string::npos);
    }
  }
}

TEST(VehicleParams, ValidateRejectsInconsistentGeometry) {
  VehicleParams p;
  p.track_width_m = 2.6;  // wider than the gauge
  p.width_m = 6.0;
  EXPECT_NE(validate_message(p).find("track_width_m"), std::string::npos);
  VehicleParams q;
  q.contact_length_m = 7.0;  // longer than the hull
  EXPECT_NE(validate_message(q).find("contact_length_m"), std::string::npos);
  VehicleParams r;
  r.width_m = 2.0;  // narrower than the tracks
  EXPECT_NE(validate_message(r).find("width_m"), std::string::npos);
  VehicleParams n;
  n.name = "";
  EXPECT_NE(validate_message(n).find("name"), std::string::npos);
}

TEST(VehicleParams, YamlOverridesOnTopOfThePreset) {
  const YAML::Node node = load_yaml_string(
      "mass_kg: 12000\ntop_speed_mps: 10.5\nname: light\nbrake_hysteresis: 0\n", "veh.yaml");
  const VehicleParams p =
      vehicle_from_yaml(node, "veh.yaml", "vehicle", vehicle_preset("tracked_15t"));
  EXPECT_EQ(p.name, "light");
  EXPECT_DOUBLE_EQ(p.mass_kg, 12000.0);
  EXPECT_DOUBLE_EQ(p.top_speed_mps, 10.5);
  EXPECT_DOUBLE_EQ(p.brake_hysteresis, 0.0);
  EXPECT_DOUBLE_EQ(p.track_gauge_m, 2.5);  // untouched
}

TEST(VehicleParams, EveryFieldIsAYamlKey) {
  for (const NumericField& f : kFields) {
    VehicleParams base;
    // A nearby value that keeps the geometry consistent (the hull may only grow).
    const std::string name = f.name;
    const double scale = (name == "width_m" || name == "length_m") ? 1.01 : 0.99;
    const double v = f.fraction ? 0.02 : base.*f.member * scale;
    const YAML::Node node =
        load_yaml_string(std::string(f.name) + ": " + std::to_string(v) + "\n", "k.yaml");
    const VehicleParams p = vehicle_from_yaml(node, "k.yaml", "vehicle", base);
    EXPECT_NEAR(p.*f.member, v, 1e-6) << f.name;
  }
}

TEST(VehicleParams, UnknownYamlKeyFailsWithFileAndLine) {
  const YAML::Node node = load_yaml_string("mass_kg: 12000\n\nmass_tonnes: 12\n", "veh.yaml");
  try {
    vehicle_from_yaml(node, "veh.yaml", "vehicle", VehicleParams{});
    FAIL() << "no throw";
  } catch (const ConfigError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("veh.yaml:3"), std::string::npos) << what;
    EXPECT_NE(what.find("mass_tonnes"), std::string::npos) << what;
  }
}

TEST(VehicleParams, BadYamlValueFailsAtItsLine) {
  const YAML::Node node = load_yaml_string("top_speed_mps: 10\nmass_kg: -5\n", "veh.yaml");
  try {
    vehicle_from_yaml(node, "veh.yaml", "vehicle", VehicleParams{});
    FAIL() << "no throw";
  } catch (const ConfigError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("veh.yaml:2"), std::string::npos) << what;
    EXPECT_NE(what.find("mass_kg"), std::string::npos) << what;
  }
  const YAML::Node wrong_type = load_yaml_string("mass_kg: heavy\n", "veh.yaml");
  EXPECT_THROW(vehicle_from_yaml(wrong_type, "veh.yaml", "vehicle", VehicleParams{}), ConfigError);
}

}  // namespace
}  // namespace vcm::sim
