// The simulator: world + plant + sensors on one clock, stepped at a fixed physics rate.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "vcm/sim/laser.hpp"
#include "vcm/sim/payloads.hpp"
#include "vcm/sim/plant.hpp"
#include "vcm/sim/sensors.hpp"
#include "vcm/sim/stereo_camera.hpp"
#include "vcm/sim/thermal.hpp"
#include "vcm/sim/video_camera.hpp"
#include "vcm/sim/world.hpp"

namespace vcm::sim {

/// Random streams: the GNSS uses Rng(seed).split(kGnssStream), the IMU split(kImuStream), the
/// laser split(kLaserStream), the stereo camera split(kStereoStream), the video camera
/// split(kVideoStream), the payloads split(kPayloadStream).
struct SimulatorOptions {
  static constexpr uint64_t kGnssStream = 1;
  static constexpr uint64_t kImuStream = 2;
  static constexpr uint64_t kLaserStream = 3;
  static constexpr uint64_t kStereoStream = 4;
  static constexpr uint64_t kVideoStream = 5;
  static constexpr uint64_t kPayloadStream = 6;
  double physics_dt_s = 0.001;  ///< fixed integration step, in (0, 0.01]
  uint64_t seed = 1;
  EncoderParams encoders;
  GnssParams gnss;
  ImuParams imu;
  /// The perception sensors cost simulation time (ray casting), so they are off unless enabled.
  bool laser_enabled = false;
  LaserParams laser;
  bool stereo_enabled = false;
  StereoCameraParams stereo;
  bool video_enabled = false;  ///< the operator's JPEG video (the left camera)
  VideoCameraParams video;
  /// The pan-tilt head (the video camera follows it) and the switched loads.
  bool payloads_enabled = false;
  PayloadsParams payloads;
  ObstacleHeights obstacle_heights;  ///< what the laser and the cameras see of the obstacles
  /// The vehicle's temperatures (world.ambient_c of the scenario) and their sensors.
  double ambient_c = 25.0;
  ThermalParams thermal;
  ThermalInitial thermal_initial;
  HealthSensorParams health;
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
  /// The steps lie on the fixed grid t_start + n*physics_dt_s (n an integer, so no drift); a
  /// target off the grid adds one short step, and a target within 1e-6 physics steps of a grid
  /// point moves that point onto it. After every step each sensor's update(truth()) is called
  /// (and once at construction, so the sensors sample at the start time too).
  /// Throws std::invalid_argument unless duration is finite and >= 0.
  void advance(double duration);
  /// Number of completed steps on the physics grid since the start.
  uint64_t physics_steps() const { return steps_; }
  double now() const { return plant_->state().t; }

  void command(const DbwCommand& cmd) { plant_->command(cmd); }

  const World& world() const { return *world_; }
  const TrackedVehiclePlant& plant() const { return *plant_; }
  const PlantState& truth() const { return plant_->state(); }

  EncoderModel& encoders() { return encoders_; }
  GnssModel& gnss() { return gnss_; }
  ImuModel& imu() { return imu_; }
  /// nullptr unless enabled in the options.
  LaserModel* laser() { return laser_.get(); }
  StereoCameraModel* stereo() { return stereo_.get(); }
  VideoCameraModel* video() { return video_.get(); }
  const ThermalModel& thermal() const { return thermal_; }
  HealthSensorModel& health() { return health_; }
  PayloadsModel* payloads() { return payloads_.get(); }

 private:
  SimulatorOptions options_;
  std::unique_ptr<World> world_;
  std::unique_ptr<TrackedVehiclePlant> plant_;
  EncoderModel encoders_;
  GnssModel gnss_;
  ImuModel imu_;
  std::unique_ptr<LaserModel> laser_;
  std::unique_ptr<StereoCameraModel> stereo_;
  std::unique_ptr<VideoCameraModel> video_;
  ThermalModel thermal_;
  HealthSensorModel health_;
  std::unique_ptr<PayloadsModel> payloads_;
  double t_start_ = 0.0;  ///< origin of the physics grid
  uint64_t steps_ = 0;    ///< grid points reached
  void update_sensors();
};

}  // namespace vcm::sim
