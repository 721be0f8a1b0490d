#include "vcm/sim/simulator.hpp"

#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <utility>

namespace vcm::sim {
namespace {

constexpr double kMaxPlantStep = 0.01;  // TrackedVehiclePlant::step accepts dt in (0, 0.01]
constexpr double kSnap = 1e-6;          // grid snapping tolerance, in physics steps

const SimulatorOptions& validated(const SimulatorOptions& o) {
  o.validate();
  return o;
}

}  // namespace

void SimulatorOptions::validate() const {
  if (!std::isfinite(physics_dt_s) || physics_dt_s <= 0.0 || physics_dt_s > kMaxPlantStep) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.17g", physics_dt_s);
    throw std::invalid_argument(
        std::string("SimulatorOptions.physics_dt_s must be in (0, 0.01], got ") + buf);
  }
  encoders.validate();
  gnss.validate();
  imu.validate();
  if (laser_enabled) laser.validate();
  if (stereo_enabled) stereo.validate();
  if (video_enabled) video.validate();
  if (payloads_enabled) payloads.validate();
  if (laser_enabled || stereo_enabled || video_enabled) obstacle_heights.validate();
  if (!(std::isfinite(ambient_c) && ambient_c >= -40.0 && ambient_c <= 65.0)) {
    throw std::invalid_argument("SimulatorOptions.ambient_c must be in [-40, 65] deg C");
  }
  thermal.validate();
  health.validate();
}

Simulator::Simulator(WorldSpec world, const VehicleParams& vehicle, const SimulatorOptions& options,
                     const Pose2& start)
    : options_(validated(options)),
      world_(std::make_unique<World>(std::move(world))),
      plant_(std::make_unique<TrackedVehiclePlant>(vehicle, *world_)),
      encoders_(options_.encoders, vehicle.sprocket_radius_m),
      gnss_(options_.gnss, Rng(options_.seed).split(SimulatorOptions::kGnssStream)),
      imu_(options_.imu, Rng(options_.seed).split(SimulatorOptions::kImuStream)),
      thermal_(options_.thermal, options_.ambient_c, options_.thermal_initial),
      health_(options_.health) {
  if (options_.laser_enabled) {
    laser_ = std::make_unique<LaserModel>(options_.laser, *world_, options_.obstacle_heights,
                                          Rng(options_.seed).split(SimulatorOptions::kLaserStream));
  }
  if (options_.stereo_enabled) {
    stereo_ = std::make_unique<StereoCameraModel>(
        options_.stereo, *world_, options_.obstacle_heights,
        Rng(options_.seed).split(SimulatorOptions::kStereoStream));
  }
  if (options_.video_enabled) {
    video_ = std::make_unique<VideoCameraModel>(
        options_.video, *world_, options_.obstacle_heights,
        Rng(options_.seed).split(SimulatorOptions::kVideoStream));
  }
  if (options_.payloads_enabled) {
    payloads_ = std::make_unique<PayloadsModel>(
        options_.payloads, Rng(options_.seed).split(SimulatorOptions::kPayloadStream));
  }
  plant_->reset(start, Gear::kNeutral, 0.0);
  t_start_ = plant_->state().t;
  update_sensors();
}

void Simulator::update_sensors() {
  const PlantState& s = plant_->state();
  encoders_.update(s);
  gnss_.update(s);
  imu_.update(s);
  if (laser_) laser_->update(s);
  if (stereo_) stereo_->update(s);
  if (payloads_) {
    payloads_->update(s.t);
    if (video_) video_->set_head(payloads_->head().pan, payloads_->head().tilt);
  }
  if (video_) video_->update(s);
  thermal_.update(s, plant_->params());
  health_.update(s, thermal_);
}

void Simulator::advance(double duration) {
  if (!std::isfinite(duration) || duration < 0.0) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.17g", duration);
    throw std::invalid_argument(
        std::string("Simulator::advance: duration must be finite and >= 0, got ") + buf);
  }
  const double dt = options_.physics_dt_s;
  const double target = now() + duration;
  const double snap = kSnap * dt;
  while (now() < target) {
    const double grid = t_start_ + static_cast<double>(steps_ + 1) * dt;
    double to;
    if (grid <= target + snap) {
      // The next grid point is reached; land on the target instead when it is (almost) there.
      to = grid >= target - snap ? target : grid;
      if (to - now() > kMaxPlantStep) to = grid;  // never exceed the plant's largest step
      ++steps_;
    } else {
      to = target;  // a short step off the grid; the next step returns to it
    }
    // The step length is taken as a difference of absolute times so that now() reaches `to`
    // exactly (t + (to - t) == to when the difference is exact, which holds for nearby values).
    const double before = now();
    const double h = to - before;
    if (h > 0.0) {
      plant_->step(h);
      if (!(now() > before)) {
        throw std::logic_error("Simulator::advance: the plant's time did not advance");
      }
      update_sensors();
    }
  }
}

}  // namespace vcm::sim
