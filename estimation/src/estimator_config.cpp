#include "vcm/estimation/estimator_config.hpp"

#include "vcm/core/error.hpp"
#include "vcm/core/yaml_config.hpp"

namespace vcm::estimation {
namespace {

// One table of the tunable fields, used by the loader and by slip_estimator_tuning alike.
template <class Options>
struct Key {
  const char* key;
  double Options::*field;
};

constexpr Key<SlipEkfOptions> kFilterKeys[] = {
    {"position_noise", &SlipEkfOptions::position_noise},
    {"position_noise_per_speed", &SlipEkfOptions::position_noise_per_speed},
    {"slip_mean_walk", &SlipEkfOptions::slip_mean_walk},
    {"slip_mean_walk_with_accel", &SlipEkfOptions::slip_mean_walk_with_accel},
    {"slip_mean_walk_per_accel", &SlipEkfOptions::slip_mean_walk_per_accel},
    {"slip_accel_deadband", &SlipEkfOptions::slip_accel_deadband},
    {"slip_mean_walk_per_slip", &SlipEkfOptions::slip_mean_walk_per_slip},
    {"slip_diff_walk", &SlipEkfOptions::slip_diff_walk},
    {"slip_turn_rise", &SlipEkfOptions::slip_turn_rise},
    {"slip_turn_rise_min_slip", &SlipEkfOptions::slip_turn_rise_min_slip},
    {"slip_track_accel_walk", &SlipEkfOptions::slip_track_accel_walk},
    {"side_slip_walk", &SlipEkfOptions::side_slip_walk},
    {"slip_mean_walk_per_accel_dr", &SlipEkfOptions::slip_mean_walk_per_accel_dr},
    {"slip_track_accel_walk_dr", &SlipEkfOptions::slip_track_accel_walk_dr},
    {"side_slip_walk_dr", &SlipEkfOptions::side_slip_walk_dr},
    {"gyro_noise_density", &SlipEkfOptions::gyro_noise_density},
    {"gyro_bias_walk", &SlipEkfOptions::gyro_bias_walk},
    {"attitude_walk", &SlipEkfOptions::attitude_walk},
    {"accel_noise_density", &SlipEkfOptions::accel_noise_density},
    {"accel_vibration_density_per_mps", &SlipEkfOptions::accel_vibration_density_per_mps},
    {"accel_bias_walk", &SlipEkfOptions::accel_bias_walk},
    {"initial_accel_bias_sigma_mps2", &SlipEkfOptions::initial_accel_bias_sigma_mps2},
    {"accel_bias_max_mps2", &SlipEkfOptions::accel_bias_max_mps2},
    {"speed_link_sigma_mps", &SlipEkfOptions::speed_link_sigma_mps},
    {"lateral_accel_model_sigma_mps2", &SlipEkfOptions::lateral_accel_model_sigma_mps2},
    {"gyro_sigma_radps", &SlipEkfOptions::gyro_sigma_radps},
    {"yaw_rate_model_sigma_radps", &SlipEkfOptions::yaw_rate_model_sigma_radps},
    {"attitude_sigma_rad", &SlipEkfOptions::attitude_sigma_rad},
    {"gnss_velocity_sigma_mps", &SlipEkfOptions::gnss_velocity_sigma_mps},
    {"sigma_gps_m", &SlipEkfOptions::sigma_gps_m},
    {"sigma_dgps_m", &SlipEkfOptions::sigma_dgps_m},
    {"sigma_rtk_float_m", &SlipEkfOptions::sigma_rtk_float_m},
    {"sigma_rtk_fixed_m", &SlipEkfOptions::sigma_rtk_fixed_m},
    {"gnss_sigma_floor_m", &SlipEkfOptions::gnss_sigma_floor_m},
    {"gnss_bias_fraction", &SlipEkfOptions::gnss_bias_fraction},
    {"gnss_bias_tau_s", &SlipEkfOptions::gnss_bias_tau_s},
    {"slip_min", &SlipEkfOptions::slip_min},
    {"slip_max", &SlipEkfOptions::slip_max},
    {"side_slip_max", &SlipEkfOptions::side_slip_max},
    {"gyro_bias_max_radps", &SlipEkfOptions::gyro_bias_max_radps},
    {"attitude_max_rad", &SlipEkfOptions::attitude_max_rad},
    {"slip_hold_speed_mps", &SlipEkfOptions::slip_hold_speed_mps},
    {"free_track_speed_mps", &SlipEkfOptions::free_track_speed_mps},
    {"free_track_ratio", &SlipEkfOptions::free_track_ratio},
    {"free_track_slide_slip", &SlipEkfOptions::free_track_slide_slip},
    {"gate_probability", &SlipEkfOptions::gate_probability},
    {"initial_yaw_sigma_rad", &SlipEkfOptions::initial_yaw_sigma_rad},
    {"course_yaw_sigma_rad", &SlipEkfOptions::course_yaw_sigma_rad},
    {"initial_slip_sigma", &SlipEkfOptions::initial_slip_sigma},
    {"initial_side_slip_sigma", &SlipEkfOptions::initial_side_slip_sigma},
    {"initial_gyro_bias_sigma_radps", &SlipEkfOptions::initial_gyro_bias_sigma_radps},
    {"initial_attitude_sigma_rad", &SlipEkfOptions::initial_attitude_sigma_rad},
    {"max_step_s", &SlipEkfOptions::max_step_s},
};

constexpr Key<SlipEstimatorOptions> kEstimatorKeys[] = {
    {"history_s", &SlipEstimatorOptions::history_s},
    {"max_lookahead_s", &SlipEstimatorOptions::max_lookahead_s},
    {"gnss_timeout_s", &SlipEstimatorOptions::gnss_timeout_s},
    {"encoder_timeout_s", &SlipEstimatorOptions::encoder_timeout_s},
    {"imu_timeout_s", &SlipEstimatorOptions::imu_timeout_s},
    {"lost_position_sigma_m", &SlipEstimatorOptions::lost_position_sigma_m},
    {"lost_yaw_sigma_rad", &SlipEstimatorOptions::lost_yaw_sigma_rad},
    {"max_track_speed_mps", &SlipEstimatorOptions::max_track_speed_mps},
    {"accel_filter_s", &SlipEstimatorOptions::accel_filter_s},
    {"free_track_choice_horizon_s", &SlipEstimatorOptions::free_track_choice_horizon_s},
    {"track_heading_distance_m", &SlipEstimatorOptions::track_heading_distance_m},
    {"max_motion_interval_s", &SlipEstimatorOptions::max_motion_interval_s},
    {"link_window_s", &SlipEstimatorOptions::link_window_s},
    {"link_change_sigmas", &SlipEstimatorOptions::link_change_sigmas},
    {"link_boost", &SlipEstimatorOptions::link_boost},
};

}  // namespace

SlipEstimatorOptions slip_estimator_options_from_yaml(const YAML::Node& node,
                                                      const std::string& file,
                                                      SlipEstimatorOptions o) {
  YamlMap m(node, file, "");
  for (const auto& k : kFilterKeys) m.get(k.key, &(o.ekf.*k.field));
  for (const auto& k : kEstimatorKeys) m.get(k.key, &(o.*k.field));
  m.get("project_on_slope", &o.ekf.project_on_slope);
  m.get("free_track_by_gnss", &o.ekf.free_track_by_gnss);
  m.get("use_accelerometers", &o.ekf.use_accelerometers);
  m.get("gate_force_after", &o.ekf.gate_force_after);
  if (YAML::Node n = m.take("max_messages"); n.IsDefined()) {
    const int v = yaml_int(n, file, "max_messages");
    if (v < 16) {
      throw ConfigError(yaml_where(n, file, "max_messages") + ": expected an integer >= 16, got " +
                        std::to_string(v));
    }
    o.max_messages = static_cast<size_t>(v);
  }
  m.finish();
  validate_from_yaml(o, node, file);
  return o;
}

SlipEstimatorOptions load_slip_estimator_options(const std::string& path) {
  return slip_estimator_options_from_yaml(load_yaml_file(path), path);
}

std::map<std::string, double> slip_estimator_tuning(const SlipEstimatorOptions& o) {
  std::map<std::string, double> t;
  for (const auto& k : kFilterKeys) t[k.key] = o.ekf.*k.field;
  for (const auto& k : kEstimatorKeys) t[k.key] = o.*k.field;
  t["project_on_slope"] = o.ekf.project_on_slope ? 1.0 : 0.0;
  t["free_track_by_gnss"] = o.ekf.free_track_by_gnss ? 1.0 : 0.0;
  t["use_accelerometers"] = o.ekf.use_accelerometers ? 1.0 : 0.0;
  t["gate_force_after"] = o.ekf.gate_force_after;
  t["max_messages"] = static_cast<double>(o.max_messages);
  return t;
}

}  // namespace vcm::estimation
