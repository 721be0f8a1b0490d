// The simulator: world + plant + sensors on one clock, stepped at a fixed physics rate.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "vcm/sim/plant.hpp"
#include "vcm/sim/sensors.hpp"
#include "vcm/sim/world.hpp"

namespace vcm::sim {

struct SimulatorOptions {
  double physics_dt_s = 0.001;  ///< fixed integration step
  uint64_t seed = 1;
  EncoderParams encoders;
  GnssParams gnss;
  ImuParams imu;
  /// Throws std::invalid_argument naming the bad field.
  void validate() const;
};

class Simulator {
 public:
  /// Throws std::invalid_argument on bad options or parameters.
  Simulator(WorldSpec world, const VehicleParams& vehicle, const SimulatorOptions& options,
            const Pose2& start);

  /// Advances simulated time by `duration` [s] in physics steps (the last step is shortened
  /// so that time lands exactly on now() + duration).
  void advance(double duration);
  double now() const { return plant_->state().t; }

  void command(const DbwCommand& cmd) { plant_->command(cmd); }

  const World& world() const { return *world_; }
  const TrackedVehiclePlant& plant() const { return *plant_; }
  const PlantState& truth() const { return plant_->state(); }

  EncoderModel& encoders() { return encoders_; }
  GnssModel& gnss() { return gnss_; }
  ImuModel& imu() { return imu_; }

 private:
  SimulatorOptions options_;
  std::unique_ptr<World> world_;
  std::unique_ptr<TrackedVehiclePlant> plant_;
  EncoderModel encoders_;
  GnssModel gnss_;
  ImuModel imu_;
};

}  // namespace vcm::sim
