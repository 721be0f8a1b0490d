#include "vcm/app/identify.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "vcm/control/rule_controller.hpp"
#include "vcm/sim/plant.hpp"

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
