#include "vcm/sim/thermal.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace vcm::sim {
namespace {

void require(bool ok, const char* field, const char* what) {
  if (!ok) throw std::invalid_argument(std::string("ThermalParams.") + field + " " + what);
}

void positive(double v, const char* field) {
  require(std::isfinite(v) && v > 0.0, field, "must be finite and > 0");
}

void non_negative(double v, const char* field) {
  require(std::isfinite(v) && v >= 0.0, field, "must be finite and >= 0");
}

double check_initial(const std::optional<double>& v, double fallback, const char* name) {
  if (!v) return fallback;
  if (!(std::isfinite(*v) && *v >= -40.0 && *v <= 400.0)) {
    throw std::invalid_argument(std::string("ThermalModel: initial ") + name +
                                " temperature must be in [-40, 400] deg C");
  }
  return *v;
}

// One step of C dT/dt = Q - UA (T - Ta), exact for constant Q and UA over dt.
double relax(double temp, double q, double ua, double capacity, double ambient, double dt) {
  const double target = ambient + q / ua;
  return target + (temp - target) * std::exp(-ua * dt / capacity);
}

}  // namespace

void ThermalParams::validate() const {
  positive(coolant_capacity_j_per_k, "coolant_capacity_j_per_k");
  require(std::isfinite(coolant_heat_fraction) && coolant_heat_fraction >= 0.0 &&
              coolant_heat_fraction <= 1.0,
          "coolant_heat_fraction", "must be in [0, 1]");
  non_negative(engine_idle_heat_w, "engine_idle_heat_w");
  positive(radiator_ua_w_per_k, "radiator_ua_w_per_k");
  positive(coolant_bypass_ua_w_per_k, "coolant_bypass_ua_w_per_k");
  require(std::isfinite(thermostat_open_c) && std::isfinite(thermostat_full_c) &&
              thermostat_full_c > thermostat_open_c,
          "thermostat_full_c", "must be finite and above thermostat_open_c");
  positive(trans_capacity_j_per_k, "trans_capacity_j_per_k");
  require(std::isfinite(trans_efficiency) && trans_efficiency > 0.0 && trans_efficiency <= 1.0,
          "trans_efficiency", "must be in (0, 1]");
  non_negative(trans_churning_w, "trans_churning_w");
  positive(trans_cooler_ua_w_per_k, "trans_cooler_ua_w_per_k");
  positive(trans_bypass_ua_w_per_k, "trans_bypass_ua_w_per_k");
  require(std::isfinite(trans_thermostat_open_c) && std::isfinite(trans_thermostat_full_c) &&
              trans_thermostat_full_c > trans_thermostat_open_c,
          "trans_thermostat_full_c", "must be finite and above trans_thermostat_open_c");
  positive(brake_capacity_j_per_k, "brake_capacity_j_per_k");
  positive(brake_ua_w_per_k, "brake_ua_w_per_k");
  non_negative(brake_ua_per_mps_w_per_k, "brake_ua_per_mps_w_per_k");
  positive(electronics_capacity_j_per_k, "electronics_capacity_j_per_k");
  non_negative(electronics_heat_w, "electronics_heat_w");
  positive(electronics_ua_w_per_k, "electronics_ua_w_per_k");
}

ThermalModel::ThermalModel(const ThermalParams& p, double ambient_c, const ThermalInitial& initial)
    : p_(p), ambient_(ambient_c) {
  p_.validate();
  if (!(std::isfinite(ambient_c) && ambient_c >= -40.0 && ambient_c <= 65.0)) {
    throw std::invalid_argument("ThermalModel: ambient must be in [-40, 65] deg C");
  }
  // Warmed up at idle: the coolant held by its thermostat, the oil warm, the rest at their idle
  // equilibrium.
  coolant_ = check_initial(
      initial.coolant_c,
      std::max(0.5 * (p_.thermostat_open_c + p_.thermostat_full_c), ambient_ + 5.0), "coolant");
  trans_ = check_initial(initial.trans_oil_c, std::max(80.0, ambient_ + 15.0), "transmission oil");
  brake_[0] = check_initial(initial.brake_l_c, ambient_ + 5.0, "left brake");
  brake_[1] = check_initial(initial.brake_r_c, ambient_ + 5.0, "right brake");
  elec_ =
      check_initial(initial.electronics_c,
                    ambient_ + p_.electronics_heat_w / p_.electronics_ua_w_per_k, "electronics");
}

void ThermalModel::update(const PlantState& s, const VehicleParams& vehicle) {
  if (!started_) {
    started_ = true;
    t_ = s.t;
    return;
  }
  const double dt = s.t - t_;
  if (dt < 0.0) throw std::invalid_argument("ThermalModel::update: time went back");
  t_ = s.t;
  if (dt == 0.0) return;
  // Sprocket power: the differential gives each sprocket half the drive torque.
  const double sprocket_w = std::max(0.0, 0.5 * s.drive_torque * (s.omega_l + s.omega_r));
  engine_power_ = sprocket_w / p_.trans_efficiency;
  const double open = std::clamp(
      (coolant_ - p_.thermostat_open_c) / (p_.thermostat_full_c - p_.thermostat_open_c), 0.0, 1.0);
  coolant_ = relax(coolant_, p_.engine_idle_heat_w + p_.coolant_heat_fraction * engine_power_,
                   p_.coolant_bypass_ua_w_per_k + open * p_.radiator_ua_w_per_k,
                   p_.coolant_capacity_j_per_k, ambient_, dt);
  const double trans_open =
      std::clamp((trans_ - p_.trans_thermostat_open_c) /
                     (p_.trans_thermostat_full_c - p_.trans_thermostat_open_c),
                 0.0, 1.0);
  trans_ = relax(trans_, p_.trans_churning_w + (1.0 - p_.trans_efficiency) * engine_power_,
                 p_.trans_bypass_ua_w_per_k + trans_open * p_.trans_cooler_ua_w_per_k,
                 p_.trans_capacity_j_per_k, ambient_, dt);
  const double speed = std::hypot(s.vx, s.vy);
  const double ua_brake = p_.brake_ua_w_per_k + p_.brake_ua_per_mps_w_per_k * speed;
  const double omega[2] = {s.omega_l, s.omega_r};
  const double torque[2] = {s.brake_torque_l, s.brake_torque_r};
  for (int i = 0; i < 2; ++i) {
    // The friction torque is the capacity while the sprocket turns (the plant's regularised
    // friction: capacity x tanh(omega / omega_eps)); its power is torque x |omega|.
    const double eps = std::max(vehicle.brake_min_speed_radps, 1e-9);
    brake_power_[i] = torque[i] * std::tanh(std::abs(omega[i]) / eps) * std::abs(omega[i]);
    brake_[i] =
        relax(brake_[i], brake_power_[i], ua_brake, p_.brake_capacity_j_per_k, ambient_, dt);
  }
  elec_ = relax(elec_, p_.electronics_heat_w, p_.electronics_ua_w_per_k,
                p_.electronics_capacity_j_per_k, ambient_, dt);
}

double ThermalModel::temperature(HealthSensor h) const {
  switch (h) {
    case HealthSensor::kCoolant:
      return coolant_;
    case HealthSensor::kTransOil:
      return trans_;
    case HealthSensor::kBrakeL:
      return brake_[0];
    case HealthSensor::kBrakeR:
      return brake_[1];
    case HealthSensor::kElectronics:
      return elec_;
    case HealthSensor::kComputer:
      break;
  }
  return std::numeric_limits<double>::quiet_NaN();
}

void HealthSensorParams::validate() const {
  if (!(std::isfinite(rate_hz) && rate_hz > 0.0 && rate_hz <= 100.0)) {
    throw std::invalid_argument("HealthSensorParams.rate_hz must be in (0, 100]");
  }
  if (!(std::isfinite(resolution_c) && resolution_c > 0.0 && resolution_c <= 10.0)) {
    throw std::invalid_argument("HealthSensorParams.resolution_c must be in (0, 10]");
  }
}

HealthSensorModel::HealthSensorModel(const HealthSensorParams& p) : p_(p) {
  p_.validate();
}

void HealthSensorModel::update(const PlantState& s, const ThermalModel& thermal) {
  const double period = 1.0 / p_.rate_hz;
  if (!started_) {
    started_ = true;
    next_t_ = s.t;
  }
  if (s.t + 1e-9 < next_t_) return;
  HealthReading r;
  r.t = s.t;
  for (size_t i = 0; i < kHealthSensorCount; ++i) {
    const double v = thermal.temperature(static_cast<HealthSensor>(i));
    r.temp_c[i] = std::isnan(v) ? v : std::round(v / p_.resolution_c) * p_.resolution_c;
  }
  r.ambient_c = std::round(thermal.ambient_c() / p_.resolution_c) * p_.resolution_c;
  queue_.push_back(r);
  while (next_t_ <= s.t + 1e-9) next_t_ += period;
}

void HealthSensorModel::drain(double t, std::vector<HealthReading>* out) {
  while (!queue_.empty() && queue_.front().t <= t + 1e-9) {
    out->push_back(queue_.front());
    queue_.pop_front();
  }
}

}  // namespace vcm::sim
