// The vehicle description in config/ and the simulator's preset describe the same vehicle.
#include <gtest/gtest.h>

#include "vcm/app/factories.hpp"
#include "vcm/sim/sensors.hpp"
#include "vcm/sim/vehicle_params.hpp"

namespace vcm::app {
namespace {

TEST(VehicleDescription, ConfigMatchesTheSimulatedPreset) {
  const VehicleDescription cfg =
      load_vehicle_description(std::string(VCM_SOURCE_DIR) + "/config/vehicles/tracked_15t.yaml");
  const VehicleDescription sim = describe(sim::vehicle_preset("tracked_15t"), "tracked_15t");
  EXPECT_EQ(cfg.name, sim.name);
  EXPECT_DOUBLE_EQ(cfg.track_gauge_m, sim.track_gauge_m);
  EXPECT_DOUBLE_EQ(cfg.length_m, sim.length_m);
  EXPECT_DOUBLE_EQ(cfg.width_m, sim.width_m);
  EXPECT_DOUBLE_EQ(cfg.sprocket_radius_m, sim.sprocket_radius_m);
  // The simulated encoders' resolution (the wire does not carry it).
  EXPECT_DOUBLE_EQ(cfg.encoder_counts_per_rev, sim::EncoderParams{}.counts_per_rev);
}

}  // namespace
}  // namespace vcm::app
