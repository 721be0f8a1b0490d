#include "vcm/app/identify.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "vcm/control/rule_controller.hpp"
#include "vcm/sim/plant.hpp"
#include "vcm/sim/soil.hpp"
#include "vcm/sim/vehicle_params.hpp"

namespace vcm::app {
namespace {

const IdentifyResult& result() {
  static const IdentifyResult r = identify_calibration(IdentifyOptions{});
  return r;
}

// Steady speed of a fresh plant at a constant throttle on flat sandy loam.
double steady(double throttle) {
  sim::WorldSpec ws;
  ws.size_m = {20000.0, 200.0};
  ws.default_soil = "sandy_loam";
  const sim::World w(ws);
  sim::TrackedVehiclePlant p(sim::vehicle_preset("tracked_15t"), w);
  p.reset({10.0, 100.0, 0.0}, Gear::kForward);
  p.command({throttle, 0.0, 0.0, Gear::kForward});
  for (int i = 0; i < 150000; ++i) p.step(0.001);
  return p.state().vx;
}

TEST(Identify, TablesAreMonotoneFromTheDeadBandToFull) {
  const IdentifyResult& r = result();
  EXPECT_TRUE(r.throttle.increasing());
  EXPECT_TRUE(r.brake.increasing());
  EXPECT_DOUBLE_EQ(r.throttle.x().front(), 0.0);
  EXPECT_DOUBLE_EQ(r.throttle(1.0), 1.0);
  EXPECT_DOUBLE_EQ(r.brake(1.0), 1.0);
  // The throttle dead-band of the drive (0.05) plus what rolling resistance takes: the vehicle
  // does not move below it, so a zero demand maps at least to the drive's dead-band.
  EXPECT_GE(r.throttle(0.0), 0.05);
  EXPECT_LT(r.throttle(0.0), 0.3);
  EXPECT_GE(r.brake(0.0), 0.05 - 1e-12);  // the brake's dead-band
}

TEST(Identify, ThrottleTableLinearisesSteadySpeed) {
  const IdentifyResult& r = result();
  const double v_top = r.steady_speed_mps.back();
  for (double demand : {0.3, 0.5, 0.8}) {
    SCOPED_TRACE(demand);
    // Steady speed within 2 % of top speed of the demanded fraction.
    EXPECT_NEAR(steady(r.throttle(demand)), demand * v_top, 0.02 * v_top);
  }
}

TEST(Identify, FileRoundTripsAndMatchesTheShippedTables) {
  const IdentifyOptions o;
  const std::string yaml = calibration_yaml(result(), o);
  const std::string path = ::testing::TempDir() + "/vcm_identify_cal.yaml";
  std::ofstream(path) << yaml;
  control::RuleControllerOptions ro;
  control::load_calibration(path, &ro);
  ASSERT_TRUE(ro.throttle_table && ro.brake_table);
  EXPECT_EQ(ro.throttle_table->x().size(), result().throttle.x().size());
  EXPECT_NEAR((*ro.brake_table)(0.5), result().brake(0.5), 1e-3);
  // config/calibration/tracked_15t.yaml is this tool's output, not hand-edited.
  std::ifstream f(std::string(VCM_SOURCE_DIR) + "/config/calibration/tracked_15t.yaml");
  std::stringstream ss;
  ss << f.rdbuf();
  EXPECT_EQ(ss.str(), yaml)
      << "regenerate with: vcm identify --out config/calibration/tracked_15t.yaml";
}

TEST(Identify, BadOptionsNameTheField) {
  IdentifyOptions o;
  o.throttle_steps = 2;
  try {
    o.validate();
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("throttle_steps"), std::string::npos);
  }
  o = IdentifyOptions{};
  o.soil = "lava";
  EXPECT_THROW(o.validate(), std::invalid_argument);
}

}  // namespace
}  // namespace vcm::app

namespace vcm::app {
namespace {

// The plant's own curve for straight driving: both tracks at one slip, half the weight each.
struct PlantCurve {
  double mu, k, fr, l;
  explicit PlantCurve(const std::string& soil_name) {
    const sim::Soil& s = sim::soil_by_name(soil_name);
    const sim::VehicleParams p = sim::vehicle_preset("tracked_15t");
    const double w = p.mass_kg * 9.81, a = p.track_width_m * p.contact_length_m;
    mu = sim::track_thrust_max(s, w, 2.0 * a) / w;  // 2 A c + W tan(phi)
    k = s.shear_modulus_m;
    fr = s.rolling_coeff;
    l = p.contact_length_m;
  }
  double traction(double i) const {
    ThrustSlipFit f;
    f.mu = mu;
    f.shear_modulus_m = k;
    f.contact_length_m = l;
    return f.traction(i);
  }
};

TEST(ThrustSlip, TheFitRecoversACurveFromItsOwnSamples) {
  ThrustSlipFit truth;
  truth.mu = 0.3;
  truth.shear_modulus_m = 0.05;
  truth.contact_length_m = 3.8;
  std::vector<double> vg, vl, vr, a;
  for (int k = 0; k < 400; ++k) {
    const double i = -0.3 + 0.8 * k / 399.0, v = 3.0;
    const double g = i >= 0.0 ? v * (1.0 - i) : v;  // the slip's own definition
    const double t = i >= 0.0 ? v : v * (1.0 + i);
    vg.push_back(g);
    vl.push_back(t);
    vr.push_back(t);
    a.push_back(9.81 * (truth.traction(i) - 0.12));
  }
  const ThrustSlipFit f = fit_thrust_slip(vg, vl, vr, a, 3.8);
  EXPECT_NEAR(f.mu, 0.3, 1e-4);
  EXPECT_NEAR(f.shear_modulus_m, 0.05, 1e-4);
  EXPECT_NEAR(f.rolling_coeff, 0.12, 1e-5);
  EXPECT_LT(f.rms_mps2, 1e-5);
  EXPECT_NEAR(f.slip_min, -0.3, 1e-9);
  EXPECT_NEAR(f.slip_max, 0.5, 1e-9);
}

TEST(ThrustSlip, BadSeriesAndNoExcitationAreRefused) {
  const std::vector<double> v(100, 3.0), a(100, 0.0);
  EXPECT_THROW(fit_thrust_slip(v, v, std::vector<double>(99, 3.0), a, 3.8), std::invalid_argument);
  EXPECT_THROW(fit_thrust_slip(v, v, v, a, 0.0), std::invalid_argument);
  try {
    fit_thrust_slip(v, v, v, a, 3.8);  // steady driving at one slip
    FAIL() << "no excitation must be refused";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("no excitation"), std::string::npos) << e.what();
  }
  EXPECT_THROW(fit_thrust_slip(std::vector<double>(100, 0.5), v, v, a, 3.8),  // too slow
               std::runtime_error);
}

// The traction coefficient's error over the slips covered, and f_r's: 0.005 of the weight
// without noise; with GNSS-like velocity noise on mud 0.03 (the pivot decision turns on
// differences of 0.3 in traction use). On sandy loam the slips the vehicle reaches (0.03) are
// the size of that noise's slip error, and the fit fails there (docs/MPC.md).
struct SoilCase {
  std::string soil;
  double noise_mps;
  double tol_traction, tol_fr;
  double rms_min, rms_max;  ///< the acceleration residual: the noise is in the data, or not
};

class ThrustSlipOnSoil : public ::testing::TestWithParam<SoilCase> {};

TEST_P(ThrustSlipOnSoil, TheManoeuvreIdentifiesThePlantsCurve) {
  IdentifyOptions o;
  o.soil = GetParam().soil;
  o.speed_noise_mps = GetParam().noise_mps;
  const ThrustSlipFit f = identify_thrust_slip(o);
  const PlantCurve p(GetParam().soil);
  double worst = 0.0;
  for (int k = 0; k <= 50; ++k) {
    const double i = f.slip_min + (f.slip_max - f.slip_min) * k / 50.0;
    worst = std::max(worst, std::abs(f.traction(i) - p.traction(i)));
  }
  std::printf(
      "%s: mu %.4f (plant %.4f), K %.4f m (%.4f), f_r %.4f (%.4f), slips [%.4f, %.4f], "
      "%ld samples, rms %.4f m/s^2, worst traction error %.4f\n",
      GetParam().soil.c_str(), f.mu, p.mu, f.shear_modulus_m, p.k, f.rolling_coeff, p.fr,
      f.slip_min, f.slip_max, f.samples, f.rms_mps2, worst);
  EXPECT_LT(worst, GetParam().tol_traction);
  EXPECT_NEAR(f.rolling_coeff, p.fr, GetParam().tol_fr);
  EXPECT_GE(f.rms_mps2, GetParam().rms_min);
  EXPECT_LE(f.rms_mps2, GetParam().rms_max);
}

INSTANTIATE_TEST_SUITE_P(Soils, ThrustSlipOnSoil,
                         ::testing::Values(SoilCase{"mud", 0.0, 0.005, 0.005, 0.0, 0.1},
                                           SoilCase{"sandy_loam", 0.0, 0.005, 0.005, 0.0, 0.1},
                                           SoilCase{"mud", 0.05, 0.03, 0.01, 0.3, 2.0}));

}  // namespace
}  // namespace vcm::app
