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
  // A real receiver (errors: honest): its errors correlated in time, as the config says.
  sim::GnssParams honest;
  honest.multipath_sigma_m = 0.4;
  const VehicleDescription sim =
      describe(sim::vehicle_preset("tracked_15t"), "tracked_15t", honest);
  EXPECT_EQ(cfg.name, sim.name);
  EXPECT_DOUBLE_EQ(cfg.track_gauge_m, sim.track_gauge_m);
  EXPECT_DOUBLE_EQ(cfg.length_m, sim.length_m);
  EXPECT_DOUBLE_EQ(cfg.width_m, sim.width_m);
  EXPECT_DOUBLE_EQ(cfg.sprocket_radius_m, sim.sprocket_radius_m);
  // The simulated encoders' resolution (the wire does not carry it).
  EXPECT_DOUBLE_EQ(cfg.encoder_counts_per_rev, sim::EncoderParams{}.counts_per_rev);
  EXPECT_TRUE(cfg.gnss_errors_correlated);
  EXPECT_EQ(cfg.gnss_errors_correlated, sim.gnss_errors_correlated);
  // The simulator's ideal receiver (white errors, the true sigma reported) has none.
  sim::GnssParams ideal;
  ideal.multipath_sigma_m = 0.0;
  EXPECT_FALSE(
      describe(sim::vehicle_preset("tracked_15t"), "tracked_15t", ideal).gnss_errors_correlated);
}

}  // namespace
}  // namespace vcm::app
