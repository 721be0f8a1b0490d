// Soil parameters for the track-terrain interaction (Janosi-Hanamoto shear, Bekker sinkage,
// skid-steer lateral resistance, rolling resistance). Values and their sources: docs/PLANT.md.
#pragma once

#include <string>
#include <vector>

namespace vcm::sim {

struct Soil {
  std::string name;
  double cohesion_pa = 0.0;       ///< c [Pa]
  double friction_angle = 0.0;    ///< phi [rad]
  double shear_modulus_m = 0.01;  ///< K, shear deformation modulus [m]
  double k_c = 0.0;               ///< Bekker cohesive modulus [N/m^(n+1)]
  double k_phi = 0.0;             ///< Bekker frictional modulus [N/m^(n+2)]
  double n = 1.0;                 ///< Bekker sinkage exponent [-]
  double mu_t = 0.5;              ///< coefficient of lateral resistance (spot turn) [-]
  double rolling_coeff = 0.05;    ///< f_r, motion resistance / normal load [-]
};

/// The soils of the scenario schema: dry_sand sandy_loam clay heavy_clay mud grass gravel asphalt
/// snow. Throws std::invalid_argument naming the valid names on an unknown name.
const Soil& soil_by_name(const std::string& name);
/// All soil names, in table order.
std::vector<std::string> soil_names();

/// Janosi-Hanamoto thrust of one track [N] for a signed slip s in [-1, 1] (positive driving,
/// negative braking skid), normal load w [N], contact area a [m^2] and contact length l [m]:
/// F = sign(s) (A c + W tan phi) (1 - K/(|s| L) (1 - exp(-|s| L / K))), continuous at s = 0.
double track_thrust(const Soil& soil, double s, double w, double a, double l);

/// Saturation thrust A c + W tan(phi) [N] (the value of track_thrust at |s| = 1 is below it by the
/// factor 1 - K/L (1 - exp(-L/K))). A negative load counts as 0.
double track_thrust_max(const Soil& soil, double w, double a);

/// track_thrust(s) / s [N], the secant slope of the thrust law: finite and positive at s = 0,
/// where it tends to (A c + W tan phi) L / (2 K). Used by the plant's implicit integrator.
double track_thrust_per_slip(const Soil& soil, double s, double w, double a, double l);

}  // namespace vcm::sim
