// Soil table and the Janosi-Hanamoto thrust law. Values and their sources: docs/PLANT.md.
#include "vcm/sim/soil.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "vcm/core/units.hpp"

namespace vcm::sim {
namespace {

// name, c [kPa], phi [deg], K [m], k_c [kN/m^(n+1)], k_phi [kN/m^(n+2)], n, mu_t, f_r.
struct SoilRow {
  const char* name;
  double c_kpa;
  double phi_deg;
  double k_m;
  double kc_kn;
  double kphi_kn;
  double n;
  double mu_t;
  double f_r;
};

// Rows 1-4 and 9: Wong (2008) as tabulated in TERRAMECHANICS.md (K and mu_t est.). Rows 5-8
// (mud, grass, gravel, asphalt) are engineering estimates; docs/PLANT.md gives the reasoning.
constexpr SoilRow kRows[] = {
    {"dry_sand", 1.04, 28.0, 0.010, 0.99, 1528.0, 1.1, 0.5, 0.10},
    {"sandy_loam", 1.72, 29.0, 0.025, 5.27, 1515.0, 0.7, 0.6, 0.07},
    {"clay", 4.14, 13.0, 0.025, 13.19, 692.0, 0.5, 0.6, 0.10},
    {"heavy_clay", 68.95, 34.0, 0.020, 12.70, 1556.0, 0.13, 0.8, 0.06},
    {"mud", 2.5, 12.0, 0.080, 16.0, 500.0, 0.7, 0.3, 0.15},
    {"grass", 3.0, 25.0, 0.030, 5.0, 1500.0, 0.7, 0.5, 0.06},
    {"gravel", 0.0, 38.0, 0.015, 0.0, 5000.0, 1.0, 0.6, 0.05},
    {"asphalt", 0.0, 38.66, 0.005, 0.0, 1.0e6, 1.0, 0.6, 0.03},
    {"snow", 1.03, 19.7, 0.040, 4.37, 197.0, 1.6, 0.4, 0.10},
};
constexpr size_t kNumSoils = sizeof(kRows) / sizeof(kRows[0]);

struct SoilTable {
  Soil soils[kNumSoils];
  SoilTable() {
    for (size_t i = 0; i < kNumSoils; ++i) {
      const SoilRow& r = kRows[i];
      Soil& s = soils[i];
      s.name = r.name;
      s.cohesion_pa = r.c_kpa * 1e3;
      s.friction_angle = deg_to_rad(r.phi_deg);
      s.shear_modulus_m = r.k_m;
      s.k_c = r.kc_kn * 1e3;
      s.k_phi = r.kphi_kn * 1e3;
      s.n = r.n;
      s.mu_t = r.mu_t;
      s.rolling_coeff = r.f_r;
    }
  }
};

const SoilTable& table() {
  static const SoilTable t;
  return t;
}

}  // namespace

const Soil& soil_by_name(const std::string& name) {
  const SoilTable& t = table();
  for (const Soil& s : t.soils) {
    if (s.name == name) return s;
  }
  std::string valid;
  for (const Soil& s : t.soils) valid += (valid.empty() ? "" : " ") + s.name;
  throw std::invalid_argument("unknown soil '" + name + "'; valid soils: " + valid);
}

std::vector<std::string> soil_names() {
  std::vector<std::string> names;
  names.reserve(kNumSoils);
  for (const Soil& s : table().soils) names.push_back(s.name);
  return names;
}

namespace {
double shear_fraction_over_x(double x) {
  // g(x)/x with g(x) = 1 - (1 - exp(-x))/x; the series avoids the cancellation at small x.
  if (x < 1e-3) return 0.5 - x / 6.0 + x * x / 24.0;
  return (x + std::expm1(-x)) / (x * x);
}

}  // namespace

double track_thrust_max(const Soil& soil, double w, double a) {
  return a * soil.cohesion_pa + std::max(w, 0.0) * std::tan(soil.friction_angle);
}

double track_thrust_per_slip(const Soil& soil, double s, double w, double a, double l) {
  const double x = std::fabs(s) * l / soil.shear_modulus_m;
  return track_thrust_max(soil, w, a) * (l / soil.shear_modulus_m) * shear_fraction_over_x(x);
}

double track_thrust(const Soil& soil, double s, double w, double a, double l) {
  return s * track_thrust_per_slip(soil, s, w, a, l);
}

}  // namespace vcm::sim
